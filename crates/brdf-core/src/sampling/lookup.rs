//! Nearest-cell lookup of a local-frame direction pair, equal to [`BrdfTable::eval`] but with
//! one libm call instead of seven: the reference reader's two Rodrigues rotations
//! are replaced by the half-vector frame built from `h`'s own components (`cos φh = hx/ρ`,
//! `sin θh = √((1−hz)(1+hz))`).
//!
//! θh is computed from the same bits as the reference (`acos` of the same normalised `h`), so its
//! bin is always the reference's. θd and φd differ from the reference's by a few ulps of the
//! difference vector, i.e. by at most ~1e-11 rad when `sin θd ≥ 1e-4`, plus the error of the
//! polynomial `acos`/angle (5e-8 rad); a pair whose θd or φd lies within that (plus 1e-7) of a
//! bin edge (in bin units), or with `sin θd < 1e-4` (φd ill-conditioned), is handed to
//! [`BrdfTable::eval`] itself. The result is therefore bit-identical to
//! `BrdfTable::eval` (checked against it on random pairs and on sampled pairs in the tests).

use super::{HalfGeometry, fastmath};
use crate::merl::Grid;
use crate::table::{BrdfTable, CellSource};
use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, PI};

/// Distance to a bin edge (bin units) below which the reference computation decides.
const EDGE_GUARD: f64 = 1e-7;
/// `sin θd` below which φd is left to the reference computation.
const SIN_THETA_D_GUARD: f64 = 1e-4;

/// Outcome of the fast index computation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FastCell {
    /// The flat index the reference lookup reads.
    Cell(usize),
    /// The reference lookup gives 0 (below a horizon, degenerate or non-finite).
    Zero,
    /// Too close to a bin edge to decide without the reference computation.
    Ambiguous,
}

/// `clamp_index` of the grid (floor, clamped to `[0, n−1]`, NaN and negatives to 0).
#[inline]
fn clamp_floor(x: f64, n: usize) -> usize {
    if x.is_nan() || x <= 0.0 {
        return 0;
    }
    if x >= (n - 1) as f64 {
        n - 1
    } else {
        // Truncation is the floor for x > 0 (and needs no libm call without SSE4.1).
        x as usize
    }
}

/// Whether `t ≥ 0` lies within `tol` of an integer (NaN: no).
#[inline]
fn near_integer(t: f64, tol: f64) -> bool {
    let f = t - (t as u64) as f64;
    f < tol || f > 1.0 - tol
}

/// The flat cell index `BrdfTable::eval(wi_local, wo_local)` reads on `grid` (see the module
/// docs), or why it cannot be told cheaply.
#[inline]
pub(crate) fn fast_cell(grid: Grid, wi_local: DVec3, wo_local: DVec3) -> FastCell {
    // `lookup_angles` and `half_diff_from_dirs`, in their order.
    if wi_local.z <= 0.0 || wo_local.z <= 0.0 {
        return FastCell::Zero;
    }
    if !wi_local.is_finite() || !wo_local.is_finite() {
        return FastCell::Zero;
    }
    let (Some(wi), Some(wo)) = (wi_local.try_normalize(), wo_local.try_normalize()) else {
        return FastCell::Zero;
    };
    let Some(h) = (wi + wo).try_normalize() else {
        return FastCell::Zero;
    };
    let hz = h.z.clamp(-1.0, 1.0);
    let theta_h_idx = grid.theta_h_index(hz.acos());
    let rho = (h.x * h.x + h.y * h.y).sqrt();
    if rho <= 0.0 {
        return FastCell::Ambiguous;
    }
    let (cp, sp) = (h.x / rho, h.y / rho);
    let (ct, st) = (hz, ((1.0 - hz) * (1.0 + hz)).sqrt());
    // wi rotated by −φh about the normal, then by −θh about the bitangent.
    let tx = wi.x * cp + wi.y * sp;
    let ty = wi.y * cp - wi.x * sp;
    let tz = wi.z;
    let dx = tx * ct - tz * st;
    let dy = ty;
    let dz = tz * ct + tx * st;
    let sin_d = (dx * dx + dy * dy).sqrt();
    if sin_d < SIN_THETA_D_GUARD {
        return FastCell::Ambiguous;
    }
    // Polynomial θd and folded φd (φd < 0 → φd + π is the angle of −(dx, dy)); their error
    // widens the guard.
    let scale_d = grid.theta_d_res as f64 / FRAC_PI_2;
    let scale_p = grid.phi_d_res as f64 / PI;
    let td = fastmath::acos_approx(dz) * scale_d;
    let (fx, fy) = if dy < 0.0 { (-dx, -dy) } else { (dx, dy) };
    let tp = fastmath::angle_approx(fx, fy) * scale_p;
    if near_integer(td, EDGE_GUARD + fastmath::ACOS_ERR * scale_d)
        || near_integer(tp, EDGE_GUARD + fastmath::ANGLE_ERR * scale_p)
    {
        return FastCell::Ambiguous;
    }
    let theta_d_idx = clamp_floor(td, grid.theta_d_res);
    let phi_d_idx = clamp_floor(tp, grid.phi_d_res);
    FastCell::Cell(phi_d_idx + grid.phi_d_res * (theta_d_idx + grid.theta_d_res * theta_h_idx))
}

/// The RGB of cell `flat` (0 for an invalid cell), from `rgb` (the table's values interleaved
/// per cell, one cache line instead of three) when given, else from the table.
#[inline]
fn read_cell<S: CellSource + ?Sized>(table: &S, rgb: Option<&[[f32; 3]]>, flat: usize) -> [f32; 3] {
    match rgb {
        Some(v) => {
            let c = v[flat];
            if c[0] < 0.0 { [0.0; 3] } else { c }
        }
        None => table.cell_value(flat).unwrap_or([0.0; 3]),
    }
}

/// The table's values interleaved per cell (`[r, g, b]`, an invalid cell's `r` negative).
///
/// On Linux the buffer is advised to transparent huge pages before it is filled: a sample
/// reads one random cell of a 17.5 MB array, and with 4 KB pages most such reads also miss the
/// TLB (measured on this project's machine: a dependent random read took ~500 ns with 4 KB
/// pages, ~400 ns with 2 MB ones). Where the kernel has no huge pages it is a no-op.
pub(crate) fn interleave(table: &BrdfTable) -> Vec<[f32; 3]> {
    let v = table.values();
    let n = v.len() / 3;
    let mut out: Vec<[f32; 3]> = Vec::with_capacity(n);
    advise_huge_pages(&mut out);
    out.extend((0..n).map(|i| [v[i], v[n + i], v[2 * n + i]]));
    out
}

/// Ask the kernel to back the 2 MB-aligned part of `v`'s allocation with huge pages (a hint:
/// the result is ignored).
#[cfg(target_os = "linux")]
fn advise_huge_pages<T>(v: &mut Vec<T>) {
    const HUGE: usize = 1 << 21;
    const MADV_HUGEPAGE: i32 = 14;
    unsafe extern "C" {
        fn madvise(addr: *mut std::ffi::c_void, len: usize, advice: i32) -> i32;
    }
    let start = v.as_mut_ptr() as usize;
    let len = v.capacity() * std::mem::size_of::<T>();
    let first = start.div_ceil(HUGE) * HUGE;
    let end = (start + len) / HUGE * HUGE;
    if end > first {
        // SAFETY: the range lies inside `v`'s own allocation (rounded inwards to whole huge
        // pages), and MADV_HUGEPAGE changes neither its contents nor its validity.
        unsafe {
            madvise(first as *mut std::ffi::c_void, end - first, MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise_huge_pages<T>(_v: &mut Vec<T>) {}

/// Exactly `table.eval(wi_local, wo_local)` (nearest cell, invalid cells 0), faster.
#[inline]
pub(crate) fn eval_nearest<S: CellSource + ?Sized>(
    table: &S,
    wi_local: DVec3,
    wo_local: DVec3,
) -> [f32; 3] {
    eval_nearest_in(table, None, wi_local, wo_local)
}

/// [`eval_nearest`], reading the values from `rgb` ([`interleave`]) when given.
#[inline]
pub(crate) fn eval_nearest_in<S: CellSource + ?Sized>(
    table: &S,
    rgb: Option<&[[f32; 3]]>,
    wi_local: DVec3,
    wo_local: DVec3,
) -> [f32; 3] {
    match fast_cell(table.grid(), wi_local, wo_local) {
        FastCell::Cell(flat) => read_cell(table, rgb, flat),
        FastCell::Zero => [0.0; 3],
        FastCell::Ambiguous => table.eval_nearest(wo_local, wi_local),
    }
}

/// The cell of a tabulated sample from its half-vector geometry, when the sampler's θh bins are
/// the grid's (`cos_hi ≥ cos θh ≥ cos_lo` are the edges of its θh bin): no normalisation and
/// two transcendental calls. In wo's azimuthal frame the reference's difference vector of `wi`
/// is `2(wo·h)ẑ − R(wo)` with `R(wo) = (so·cp·ct − co·st, −so·sp, ·)`, so
/// `θd = acos(wo·h)` and `φd = atan2(so·sp, co·st − so·cp·ct)`.
///
/// The reference computes its frame from `acos` of the rounded `h.z`, which tilts it by up to
/// ~3e-16/sin θh; with the other roundings the angles agree within
/// `3e-15·(1 + 1/sin θh)/sin θd` rad. Pairs within 30× that of a θd or φd edge, within 1e-12 of
/// a θh edge in cos θh, or with θh < 1e-5 or sin θd < 1e-4 are left to the reference
/// computation ([`FastCell::Ambiguous`]).
#[inline]
pub(crate) fn sampled_cell(grid: Grid, g: &HalfGeometry, cos_hi: f64, cos_lo: f64) -> FastCell {
    let (ct, st) = (g.cos_theta_h, g.sin_theta_h);
    let i = g.theta_h_bin;
    let n_h = grid.theta_h_res;
    if 1.0 - ct < 5e-11 || (i > 0 && cos_hi - ct < 1e-12) || (i + 1 < n_h && ct - cos_lo < 1e-12) {
        return FastCell::Ambiguous;
    }
    let (so, co) = (g.sin_theta_o, g.cos_theta_o);
    let dx = co * st - so * g.cos_phi * ct;
    let dy = so * g.sin_phi;
    let sin_d = (dx * dx + dy * dy).sqrt();
    if sin_d < SIN_THETA_D_GUARD {
        return FastCell::Ambiguous;
    }
    let err_rad = 1e-13 * (st + 1.0) / (st * sin_d);
    let scale_d = grid.theta_d_res as f64 / FRAC_PI_2;
    let td = fastmath::acos_coarse(g.wo_dot_h) * scale_d;
    // φd < 0 → φd + π, the angle of −(dx, dy) (no branch: the sign is a coin flip).
    let (fx, fy) = (dx * 1f64.copysign(dy), dy.abs());
    let scale_p = grid.phi_d_res as f64 / PI;
    let tp = fastmath::angle_coarse(fx, fy) * scale_p;
    // The coarse polynomials' errors widen the guard: about 1 % of the pairs (those within
    // 1e-4 rad of a θd edge or 2e-5 rad of a φd edge) go to the reference computation.
    if near_integer(
        td,
        (err_rad + fastmath::ACOS_COARSE_ERR) * scale_d + EDGE_GUARD,
    ) || near_integer(
        tp,
        (err_rad + fastmath::ANGLE_COARSE_ERR) * scale_p + EDGE_GUARD,
    ) {
        return FastCell::Ambiguous;
    }
    let theta_d_idx = clamp_floor(td, grid.theta_d_res);
    let phi_d_idx = clamp_floor(tp, grid.phi_d_res);
    FastCell::Cell(phi_d_idx + grid.phi_d_res * (theta_d_idx + grid.theta_d_res * i))
}

/// `table.eval(wi_local, wo_local)` of a pair whose half vector's geometry `g` is known (a
/// tabulated sample, a build point): [`sampled_cell`] when the θh bins `cos_edges` are the
/// table grid's, else (and when ambiguous) [`eval_nearest`].
#[inline]
pub(crate) fn eval_with_geometry<S: CellSource + ?Sized>(
    table: &S,
    rgb: Option<&[[f32; 3]]>,
    g: &HalfGeometry,
    cos_edges: &[f64],
    wi_local: DVec3,
    wo_local: DVec3,
) -> [f32; 3] {
    let grid = table.grid();
    let i = g.theta_h_bin;
    let fast = if cos_edges.len() == grid.theta_h_res + 1 && i + 1 < cos_edges.len() {
        sampled_cell(grid, g, cos_edges[i], cos_edges[i + 1])
    } else {
        FastCell::Ambiguous
    };
    match fast {
        FastCell::Cell(flat) => read_cell(table, rgb, flat),
        FastCell::Zero => [0.0; 3],
        FastCell::Ambiguous => eval_nearest_in(table, rgb, wi_local, wo_local),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coords::dir_from_spherical;
    use crate::sampling::rng::SplitMix64;

    /// The fast index equals the reference reader's cell on random pairs (MERL and coarse
    /// grids), including pairs built to lie on cell edges, and is rarely ambiguous.
    #[test]
    fn fast_cell_is_the_reference_cell() {
        for grid in [Grid::MERL, Grid::COARSE] {
            let table = BrdfTable::constant(grid, [0.1; 3], None);
            let mut rng = SplitMix64::new(11);
            let (mut ambiguous, n) = (0usize, 300_000usize);
            for k in 0..n {
                let (wi, wo) = if k % 3 == 0 {
                    // On edges: canonical directions of cell corners, rotated in φ.
                    let flat = (rng.next_f64() * grid.cell_count() as f64) as usize;
                    let a = grid.cell_angles(grid.cell(flat.min(grid.cell_count() - 1)));
                    let (wi, wo) = crate::coords::dirs_from_angles(a);
                    let r = rng.next_f64() * std::f64::consts::TAU;
                    let (s, c) = r.sin_cos();
                    let rot = |v: DVec3| DVec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z);
                    (rot(wi), rot(wo))
                } else {
                    let wi = dir_from_spherical(rng.next_f64() * 1.6, rng.next_f64() * 7.0);
                    let wo = dir_from_spherical(rng.next_f64() * 1.6, rng.next_f64() * 7.0);
                    (wi * (0.5 + rng.next_f64()), wo)
                };
                let reference = table.lookup(wi, wo).filter(|_| wi.z > 0.0 && wo.z > 0.0);
                match fast_cell(grid, wi, wo) {
                    FastCell::Cell(flat) => {
                        assert_eq!(Some(flat), reference.map(|l| l.flat_index), "{wi} {wo}");
                    }
                    FastCell::Zero => assert!(reference.is_none(), "{wi} {wo}"),
                    FastCell::Ambiguous => ambiguous += 1,
                }
            }
            // Corner pairs sit on edges by construction; random pairs almost never do.
            assert!(ambiguous <= n / 3 + n / 1000, "{ambiguous} of {n}");
        }
    }
}
