//! The data mappings of Nielsen et al.'s pipeline (data README, "How pcL is built", steps 2–3), and
//! the fast `exp`/`ln` used in the tight loops of projection and reconstruction.
//!
//! - cosine map: `c = clip(cos θi · cos θo, 0.01, 1)`, multiplied into the data;
//! - log-relative map: `m = ln((x·c + ε) / (median + ε))`, ε = 0.001;
//! - inverse: `x = (exp(m)·(median + ε) − ε) / c`.
//!
//! The basis folds `ln(median + ε)` and the per-direction mean into one offset, so in the hot loops
//! the centred mapped value is `ln(x·c + ε) − offset` and the inverse is `(exp(a + offset) − ε)/c`.

use brdf_core::coords::dirs_from_angles;
use brdf_core::merl::CellAngles;
use brdf_core::merl::Grid;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};

/// ε of the log-relative mapping.
pub const LOG_EPS: f64 = 0.001;
/// Lower clip of the cosine map.
pub const COS_CLIP_MIN: f64 = 0.01;
/// Upper clip of the cosine map.
pub const COS_CLIP_MAX: f64 = 1.0;

/// Which angles of a cell the cosine map is evaluated at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum CellAngleRule {
    /// The lower corner (the angles the tables are tabulated at, `Grid::cell_angles`).
    #[default]
    LowerCorner,
    /// The centre of the cell in bin space (`(i + ½)` on every axis).
    Centre,
}

/// Angles of a cell under a [`CellAngleRule`].
pub fn cell_angles(grid: Grid, flat: usize, rule: CellAngleRule) -> CellAngles {
    let cell = grid.cell(flat);
    match rule {
        CellAngleRule::LowerCorner => grid.cell_angles(cell),
        CellAngleRule::Centre => {
            let u = (cell.theta_h_idx as f64 + 0.5) / grid.theta_h_res as f64;
            CellAngles {
                theta_h_rad: u * u * FRAC_PI_2,
                theta_d_rad: (cell.theta_d_idx as f64 + 0.5) / grid.theta_d_res as f64 * FRAC_PI_2,
                phi_d_rad: (cell.phi_d_idx as f64 + 0.5) / grid.phi_d_res as f64 * PI,
            }
        }
    }
}

/// The cosine map of one cell: `clip(cos θi · cos θo, 0.01, 1)` at the cell's angles.
pub fn cosine_map(grid: Grid, flat: usize, rule: CellAngleRule) -> f64 {
    let (wi, wo) = dirs_from_angles(cell_angles(grid, flat, rule));
    (wi.z * wo.z).clamp(COS_CLIP_MIN, COS_CLIP_MAX)
}

/// Log-relative mapping of one value: `ln((x·c + ε)/(median + ε))`.
#[inline]
pub fn log_relative(x: f64, cos_map: f64, median: f64) -> f64 {
    ((x * cos_map + LOG_EPS) / (median + LOG_EPS)).ln()
}

/// Inverse of [`log_relative`]: `(exp(m)·(median + ε) − ε)/c`, clamped to be non-negative.
#[inline]
pub fn inverse_log_relative(m: f64, cos_map: f64, median: f64) -> f64 {
    ((m.exp() * (median + LOG_EPS) - LOG_EPS) / cos_map).max(0.0)
}

/// Fast `exp` for `f32` (range reduction by `ln 2` plus a degree-6 Taylor polynomial; relative
/// error < 3e-7 against `f64::exp` — 2.4e-7 measured over [−80, 79], i.e. about 2 ulp — where the
/// result is a normal float; the input is clamped to [−87, 80], so the result stays finite even
/// after scaling by 1/c ≤ 100). Branch-free, so loops over it vectorize (the reconstruction runs
/// it 16 lanes wide under AVX-512).
#[inline(always)]
pub fn fast_exp(x: f32) -> f32 {
    const LOG2_E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    const MAGIC: f32 = 12_582_912.0; // 1.5 · 2^23: adding it rounds to an integer
    let x = x.clamp(-87.0, 80.0);
    let r = x * LOG2_E + MAGIC;
    let n = r - MAGIC;
    let g = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + g * (1.0
            + g * (0.5
                + g * (1.0 / 6.0 + g * (1.0 / 24.0 + g * (1.0 / 120.0 + g * (1.0 / 720.0))))));
    let ni = (r.to_bits() as i32).wrapping_sub(0x4B40_0000);
    let scale = f32::from_bits(((ni + 127) << 23) as u32);
    p * scale
}

/// Fast `exp` for `f64` (range reduction by `ln 2` in two parts plus a degree-13 Taylor
/// polynomial on |g| ≤ ln 2 / 2; relative error below 1e-15 against `f64::exp` where the result
/// is normal). Inputs below −708 give 0 and above 709 are clamped there. Branch-free, so loops
/// over it vectorize ([`exp_in_place`]).
#[inline(always)]
pub fn fast_exp_f64(x: f64) -> f64 {
    const LOG2_E: f64 = std::f64::consts::LOG2_E;
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52: adding it rounds to an integer
    const C: [f64; 14] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let xc = x.clamp(-708.0, 709.0);
    let r = xc * LOG2_E + MAGIC;
    let n = r - MAGIC;
    let g = (xc - n * LN2_HI) - n * LN2_LO;
    let mut p = C[13];
    for c in C[..13].iter().rev() {
        p = p * g + c;
    }
    let ni = (r.to_bits() as i64).wrapping_sub(MAGIC.to_bits() as i64);
    let scale = f64::from_bits((ni.wrapping_add(1023) << 52) as u64);
    if x < -708.0 { 0.0 } else { p * scale }
}

/// [`fast_exp_f64`] of every element of `v`, in place, as wide as the CPU allows (the same
/// bits on every instruction set: the arithmetic is the same, only the lanes differ).
pub fn exp_in_place(v: &mut [f64]) {
    use crate::basis::isa::Isa;
    match Isa::detect() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX-512F, AVX2 and FMA are available (detected at run time).
        Isa::Avx512 => unsafe { exp_in_place_avx512(v) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX2 and FMA are available (detected at run time).
        Isa::Avx2 => unsafe { exp_in_place_avx2(v) },
        _ => exp_in_place_portable(v),
    }
}

#[inline(always)]
fn exp_in_place_portable(v: &mut [f64]) {
    for x in v.iter_mut() {
        *x = fast_exp_f64(*x);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn exp_in_place_avx2(v: &mut [f64]) {
    exp_in_place_portable(v)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn exp_in_place_avx512(v: &mut [f64]) {
    exp_in_place_portable(v)
}

/// Fast natural logarithm for positive normal `f32` (mantissa reduction to [√½, √2) and an
/// atanh series; absolute error ≤ 1e-7). Inputs ≤ 0 or subnormal give garbage: callers add ε first.
#[inline(always)]
pub fn fast_ln(x: f32) -> f32 {
    const LN2: f32 = std::f32::consts::LN_2;
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xff) as i32 - 127;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    // Move m from [1, 2) into [√½, √2).
    let big = m > std::f32::consts::SQRT_2;
    let m = if big { m * 0.5 } else { m };
    let e = if big { e + 1 } else { e };
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let series =
        2.0 * s * (1.0 + s2 * (1.0 / 3.0 + s2 * (1.0 / 5.0 + s2 * (1.0 / 7.0 + s2 / 9.0))));
    e as f32 * LN2 + series
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_matches_std() {
        let mut worst = 0.0f64;
        let mut x = -80.0f32;
        while x < 79.0 {
            let want = (x as f64).exp();
            let got = fast_exp(x) as f64;
            worst = worst.max(((got - want) / want).abs());
            x += 0.001_37;
        }
        assert!(worst < 3e-7, "worst relative error {worst}");
    }

    #[test]
    fn fast_exp_f64_matches_std() {
        let mut worst = 0.0f64;
        let mut x = -707.0f64;
        while x < 708.0 {
            let want = x.exp();
            let got = fast_exp_f64(x);
            worst = worst.max(((got - want) / want).abs());
            x += 0.013_7;
        }
        assert!(worst < 1e-15, "worst relative error {worst}");
        for x in [-1e-300, 0.0, 1e-300, 1e-9, -0.3466, 0.3466] {
            assert!(((fast_exp_f64(x) - x.exp()) / x.exp()).abs() < 1e-15, "{x}");
        }
        assert_eq!(fast_exp_f64(-709.0), 0.0);
        assert_eq!(fast_exp_f64(f64::NEG_INFINITY), 0.0);
        assert!(fast_exp_f64(1e6).is_finite());
        assert!(fast_exp_f64(f64::NAN).is_nan());
    }

    /// The slice form gives the scalar form's bits, whatever width the CPU runs it at.
    #[test]
    fn exp_in_place_is_the_scalar_exp() {
        let xs: Vec<f64> = (0..37).map(|i| -40.0 + 2.3 * i as f64).collect();
        let mut v = xs.clone();
        exp_in_place(&mut v);
        for (x, e) in xs.iter().zip(&v) {
            assert_eq!(e.to_bits(), fast_exp_f64(*x).to_bits(), "{x}");
        }
    }

    #[test]
    fn fast_ln_matches_std() {
        let mut worst = 0.0f64;
        let mut x = 1e-4f32;
        while x < 1e4 {
            let want = (x as f64).ln();
            let got = fast_ln(x) as f64;
            worst = worst.max((got - want).abs() / want.abs().max(1.0));
            x *= 1.000_37;
        }
        assert!(worst < 5e-7, "worst error {worst}");
    }

    #[test]
    fn log_relative_inverts() {
        for &(x, c, med) in &[(0.3, 0.5, 0.1), (0.0, 0.01, 0.02), (120.0, 0.9, 3.0)] {
            let m = log_relative(x, c, med);
            let back = inverse_log_relative(m, c, med);
            assert!(
                (back - x).abs() <= 1e-9 * x.max(1.0),
                "{x} -> {m} -> {back}"
            );
        }
    }

    #[test]
    fn cosine_map_is_clipped_and_one_at_normal_incidence() {
        let g = Grid::COARSE;
        // Cell 0: θh = θd = 0 → wi = wo = normal.
        assert!((cosine_map(g, 0, CellAngleRule::LowerCorner) - 1.0).abs() < 1e-12);
        for flat in (0..g.cell_count()).step_by(101) {
            for rule in [CellAngleRule::LowerCorner, CellAngleRule::Centre] {
                let c = cosine_map(g, flat, rule);
                assert!((COS_CLIP_MIN..=COS_CLIP_MAX).contains(&c));
            }
        }
    }
}
