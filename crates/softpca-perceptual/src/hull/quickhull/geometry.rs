//! Geometry shared by the facet graph and the refit: the dimension as a constant or a value, dot
//! products, the normalising frame, joggling, Gram–Schmidt, the initial simplex and the
//! hyperplane through `d` points.

use super::tolerances::{MAX_DIM, RANK_TOL};

/// Facets (or points) per block of the blocked loops of the graph and the refit (`Qh::assign`).
pub(super) const LANES: usize = 4;
use crate::hull::error::HullError;
use rand::{Rng, SeedableRng};

/// The dimension `d`: a constant ([`Fixed`]) or a run-time value ([`Dynamic`]).
pub(super) trait Dim: Copy {
    fn get(self) -> usize;
}

#[derive(Clone, Copy)]
pub(super) struct Fixed<const D: usize>;

impl<const D: usize> Dim for Fixed<D> {
    #[inline(always)]
    fn get(self) -> usize {
        D
    }
}

#[derive(Clone, Copy)]
pub(super) struct Dynamic(pub(super) usize);

impl Dim for Dynamic {
    #[inline(always)]
    fn get(self) -> usize {
        self.0
    }
}

/// `Σ a_k·b_k` in index order (the same floating-point operations at every length; lengths 4–6
/// are unrolled, the hull's dimensions in practice).
#[inline(always)]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    #[inline(always)]
    fn fixed<const N: usize>(a: &[f64], b: &[f64]) -> Option<f64> {
        let a: &[f64; N] = a.try_into().ok()?;
        let b: &[f64; N] = b.try_into().ok()?;
        Some(a.iter().zip(b).map(|(u, v)| u * v).sum())
    }
    let fast = match a.len() {
        5 => fixed::<5>(a, b),
        4 => fixed::<4>(a, b),
        6 => fixed::<6>(a, b),
        _ => None,
    };
    fast.unwrap_or_else(|| a.iter().zip(b).map(|(u, v)| u * v).sum())
}

/// Centre of the bounding box and the largest deviation from it.
pub(super) fn frame(x: &[f64], n: usize, d: usize) -> (Vec<f64>, f64) {
    let mut lo = vec![f64::INFINITY; d];
    let mut hi = vec![f64::NEG_INFINITY; d];
    for p in x.chunks_exact(d).take(n) {
        for k in 0..d {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let centre: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect();
    let scale = lo
        .iter()
        .zip(&hi)
        .map(|(a, b)| 0.5 * (b - a))
        .fold(0.0, f64::max);
    (centre, scale)
}

pub(super) fn joggle(y: &[f64], amp: f64, seed: u64) -> Vec<f64> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    y.iter()
        .map(|v| v + amp * rng.gen_range(-1.0..1.0))
        .collect()
}

/// `r` minus its projection onto the orthonormal rows of `q` (row-major, `r.len()` columns),
/// twice, for orthogonality to working precision.
pub(super) fn orthogonalise(r: &mut [f64], q: &[f64]) {
    let d = r.len();
    for _ in 0..2 {
        for qi in q.chunks_exact(d) {
            let c = dot(r, qi);
            for (a, b) in r.iter_mut().zip(qi) {
                *a -= c * b;
            }
        }
    }
}

/// Appends `r` (orthogonalised against the rows of `q`) to `q` as a unit row; returns its length
/// before normalising (0: `r` lies in the span, nothing appended).
pub(super) fn push_orthonormal(q: &mut Vec<f64>, r: &mut [f64]) -> f64 {
    orthogonalise(r, q);
    let len = dot(r, r).sqrt();
    if len > 0.0 && len.is_finite() {
        q.extend(r.iter().map(|v| v / len));
        len
    } else {
        0.0
    }
}

/// d + 1 affinely independent points, each the farthest from the span of those before it.
pub(super) fn initial_simplex(y: &[f64], n: usize, d: usize) -> Result<Vec<usize>, HullError> {
    let pt = |i: usize| &y[i * d..(i + 1) * d];
    let norm2 = |p: &[f64]| dot(p, p);
    let first = (0..n)
        .max_by(|&a, &b| norm2(pt(a)).total_cmp(&norm2(pt(b))))
        .unwrap_or(0);
    let mut chosen = vec![first];
    let mut q: Vec<f64> = Vec::with_capacity(d * d);
    let mut r = vec![0.0; d];
    for k in 1..=d {
        let mut best = (0usize, -1.0f64);
        for i in 0..n {
            for (rk, (a, b)) in r.iter_mut().zip(pt(i).iter().zip(pt(first))) {
                *rk = a - b;
            }
            orthogonalise(&mut r, &q);
            let len = norm2(&r).sqrt();
            if len > best.1 {
                best = (i, len);
            }
        }
        if best.1 < RANK_TOL {
            return Err(HullError::Degenerate {
                dim: d,
                affine_dim: k - 1,
            });
        }
        for (rk, (a, b)) in r.iter_mut().zip(pt(best.0).iter().zip(pt(first))) {
            *rk = a - b;
        }
        push_orthonormal(&mut q, &mut r);
        chosen.push(best.0);
    }
    Ok(chosen)
}

/// The hyperplane through the `d` points `verts` of `pts` (`d ≤ MAX_DIM`), by Gaussian
/// elimination with complete pivoting on the edge vectors `v_k − v_0`: writes the unit normal
/// (either orientation) and returns the offset (mean of `normal · v`) and the width, the smallest
/// pivot (≈ the smallest height of the simplex; 0 if degenerate).
pub(super) fn hyperplane<Dm: Dim>(
    pts: &[f64],
    dm: Dm,
    verts: &[u32],
    normal: &mut [f64],
    m: &mut Vec<f64>,
) -> (f64, f64) {
    let d = dm.get();
    let pt = |i: u32| &pts[i as usize * d..(i as usize + 1) * d];
    let rows = d - 1;
    m.clear();
    let p0 = pt(verts[0]);
    for &v in &verts[1..] {
        m.extend(pt(v).iter().zip(p0).map(|(a, b)| a - b));
    }
    let mut col: [usize; MAX_DIM] = std::array::from_fn(|i| i);
    let mut width = f64::INFINITY;
    for k in 0..rows {
        let (mut pr, mut pc, mut best) = (k, k, 0.0f64);
        for r in k..rows {
            for c in k..d {
                let v = m[r * d + col[c]].abs();
                if v > best {
                    (pr, pc, best) = (r, c, v);
                }
            }
        }
        if best == 0.0 {
            return (0.0, 0.0);
        }
        width = width.min(best);
        if pr != k {
            for c in 0..d {
                m.swap(k * d + c, pr * d + c);
            }
        }
        col.swap(k, pc);
        let piv = m[k * d + col[k]];
        for r in k + 1..rows {
            let f = m[r * d + col[k]] / piv;
            if f != 0.0 {
                for c in k..d {
                    m[r * d + col[c]] -= f * m[k * d + col[c]];
                }
            }
        }
    }
    // Free variable: the last column; back-substitute the pivots.
    normal.iter_mut().for_each(|a| *a = 0.0);
    normal[col[rows]] = 1.0;
    for k in (0..rows).rev() {
        let s: f64 = (k + 1..d).map(|c| m[k * d + col[c]] * normal[col[c]]).sum();
        normal[col[k]] = -s / m[k * d + col[k]];
    }
    let len = dot(normal, normal).sqrt();
    if len == 0.0 || !len.is_finite() {
        return (0.0, 0.0);
    }
    normal.iter_mut().for_each(|a| *a /= len);
    let offset = verts.iter().map(|&v| dot(normal, pt(v))).sum::<f64>() / verts.len() as f64;
    (offset, width)
}
