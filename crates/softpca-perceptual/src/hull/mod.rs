//! The convex hull of the training coordinates of a basis as linear constraints `A·x ≤ b`
//! (Serrano et al.'s editor keeps edits inside it; paper §6).
//!
//! The hull is computed by a pure-Rust general-dimension Quickhull ([`quickhull`]: joggled input,
//! facets refit to the unperturbed points and checked against all of them; its docs give the
//! tolerance strategy) and kept as its facet hyperplanes: unit outward normals `a_i` and offsets
//! `b_i`, one per distinct hyperplane, so membership is `max_i (a_i·x − b_i) ≤ tol`. On points in
//! general position (the training sets) the facets are the simplicial facets Qhull's triangulated
//! output (`Qt`) gives; with the optional cargo feature `qhull`, `ConvexHull::build_qhull` builds
//! the same type with Qhull itself, for comparison (it needs libclang to build).
//!
//! Two ways back into the hull for a point outside it:
//! - [`ConvexHull::project`]: the Euclidean projection (closest point of the hull), by the dual
//!   active-set method of Goldfarb & Idnani for `min ½‖y − x‖²` subject to `A·y ≤ b`: from `x`,
//!   the most violated facet joins the working set (at most `dim` facets, dropping one whose
//!   multiplier would turn negative) until none is violated; each step is one pass over the
//!   facets and a `dim`-sized orthogonalisation, and the result is exact (KKT) to round-off. If
//!   the iteration cap is reached or round-off leaves a violation above the tolerance, the result
//!   is retracted toward the centroid — so it is always inside;
//! - [`ConvexHull::retract`]: the exact intersection of the segment centroid → x with the boundary
//!   (one pass over the facets), optionally a margin inside.
//!
//! ```
//! use softpca_perceptual::hull::ConvexHull;
//! // The unit cube's corners in 3-D.
//! let pts: Vec<Vec<f64>> = (0..8).map(|i| (0..3).map(|d| ((i >> d) & 1) as f64).collect()).collect();
//! let h = ConvexHull::build(&pts).unwrap();
//! assert!(h.contains(&[0.5, 0.5, 0.5], 1e-9));
//! assert!(!h.contains(&[1.5, 0.5, 0.5], 1e-9));
//! let p = h.project(&[1.5, 0.5, 0.5]);
//! assert!((p.point[0] - 1.0).abs() < 1e-6 && (p.point[1] - 0.5).abs() < 1e-6);
//! ```

#[cfg(test)]
#[cfg(feature = "train")]
mod brute_force_tests;
mod error;
#[cfg(feature = "train")]
pub mod quickhull;

pub use error::HullError;

use serde::{Deserialize, Serialize};

/// A convex polytope `{x : A·x ≤ b}` from the hull of a point set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConvexHull {
    dim: usize,
    /// `m × dim` row-major unit outward normals.
    normals: Vec<f64>,
    /// `m` offsets: facet i is `normals_i · x = offsets_i`.
    offsets: Vec<f64>,
    /// Mean of the input points (strictly inside for a full-dimensional hull).
    centroid: Vec<f64>,
    /// Indices (into the input) of the hull's vertices, ascending.
    vertices: Vec<usize>,
    /// Number of input points.
    n_points: usize,
    /// Seconds the build took.
    #[serde(default)]
    build_seconds: f64,
}

/// The result of [`ConvexHull::project`].
#[derive(Clone, Debug, PartialEq)]
pub struct Projection {
    /// The point inside the hull.
    pub point: Vec<f64>,
    /// Euclidean distance moved.
    pub distance: f64,
    /// Whether the input was already inside (then `point` is the input).
    pub was_inside: bool,
    /// Steps of the active-set method.
    pub sweeps: usize,
    /// Whether the final centroid retraction was needed to remove a residual violation.
    pub retracted: bool,
}

impl ConvexHull {
    /// Default membership tolerance. Every input point satisfies every facet within
    /// `quickhull::FACET_TOL` times the coordinate range (≈ 1e-10 on the training sets).
    pub const TOLERANCE: f64 = 1e-9;

    #[cfg(feature = "train")]
    /// Builds the hull of `points` (all rows the same dimension ≥ 2, at least dim + 1 points,
    /// full-dimensional; duplicates and points on facets are fine).
    pub fn build(points: &[Vec<f64>]) -> Result<ConvexHull, HullError> {
        let (dim, flat, centroid) = Self::check_input(points)?;
        let t0 = std::time::Instant::now();
        let f = quickhull::hull(&flat, points.len(), dim)?;
        let build_seconds = t0.elapsed().as_secs_f64();
        let hull = ConvexHull {
            dim,
            normals: f.normals,
            offsets: f.offsets,
            centroid,
            vertices: f.vertices,
            n_points: points.len(),
            build_seconds,
        };
        hull.validate()?;
        Ok(hull)
    }

    #[cfg(feature = "train")]
    /// Dimension, row-major coordinates and centroid of valid input.
    fn check_input(points: &[Vec<f64>]) -> Result<(usize, Vec<f64>, Vec<f64>), HullError> {
        let dim = points.first().map(Vec::len).ok_or(HullError::NoPoints)?;
        if !(2..=quickhull::MAX_DIM).contains(&dim) {
            return Err(HullError::Dimension {
                dim,
                max: quickhull::MAX_DIM,
            });
        }
        if points.len() <= dim {
            return Err(HullError::TooFewPoints {
                points: points.len(),
                dim,
            });
        }
        let mut flat = Vec::with_capacity(points.len() * dim);
        for (i, p) in points.iter().enumerate() {
            if p.len() != dim {
                return Err(HullError::Ragged {
                    index: i,
                    len: p.len(),
                    dim,
                });
            }
            if p.iter().any(|v| !v.is_finite()) {
                return Err(HullError::NonFinite { index: i });
            }
            flat.extend_from_slice(p);
        }
        let mut centroid = vec![0.0; dim];
        for p in points {
            for d in 0..dim {
                centroid[d] += p[d] / points.len() as f64;
            }
        }
        Ok((dim, flat, centroid))
    }

    /// Builds the hull with Qhull (`Qt`, triangulated, as before the pure-Rust Quickhull), for
    /// comparison. Facets are Qhull's, one per simplicial facet (a face split into simplices
    /// repeats its hyperplane); vertices are Qhull's vertex list.
    #[cfg(feature = "qhull")]
    pub fn build_qhull(points: &[Vec<f64>]) -> Result<ConvexHull, HullError> {
        let (dim, flat, centroid) = Self::check_input(points)?;
        let t0 = std::time::Instant::now();
        let qh = qhull::Qh::builder()
            .compute(true)
            .triangulate(true)
            .build_managed(dim, flat)
            .map_err(|e| HullError::Qhull(e.to_string()))?;
        let build_seconds = t0.elapsed().as_secs_f64();
        let mut normals = Vec::new();
        let mut offsets = Vec::new();
        for f in qh.facets() {
            let n = f
                .normal()
                .ok_or_else(|| HullError::Qhull("facet without normal".into()))?;
            normals.extend_from_slice(n);
            // Qhull: n·x + offset ≤ 0 inside.
            offsets.push(-f.offset());
        }
        let mut vertices: Vec<usize> = qh.vertices().filter_map(|v| v.index(&qh)).collect();
        vertices.sort_unstable();
        vertices.dedup();
        drop(qh);
        let hull = ConvexHull {
            dim,
            normals,
            offsets,
            centroid,
            vertices,
            n_points: points.len(),
            build_seconds,
        };
        hull.validate()?;
        Ok(hull)
    }

    #[cfg(feature = "train")]
    /// Builds from 5-D points.
    pub fn build5(points: &[[f64; 5]]) -> Result<ConvexHull, HullError> {
        let v: Vec<Vec<f64>> = points.iter().map(|p| p.to_vec()).collect();
        Self::build(&v)
    }

    /// Checks sizes and finiteness (after deserialising), and that the centroid is inside.
    pub fn validate(&self) -> Result<(), HullError> {
        let m = self.offsets.len();
        if self.dim == 0 || m == 0 || self.normals.len() != m * self.dim {
            return Err(HullError::Corrupt(format!(
                "{} normal values for {m} facets of dimension {}",
                self.normals.len(),
                self.dim
            )));
        }
        if self.centroid.len() != self.dim {
            return Err(HullError::Corrupt("centroid dimension".into()));
        }
        if self
            .normals
            .iter()
            .chain(&self.offsets)
            .any(|v| !v.is_finite())
        {
            return Err(HullError::Corrupt("non-finite facet".into()));
        }
        if self.max_violation(&self.centroid) > Self::TOLERANCE {
            return Err(HullError::Corrupt("centroid outside the hull".into()));
        }
        Ok(())
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// Number of facets (rows of A).
    pub fn facet_count(&self) -> usize {
        self.offsets.len()
    }
    /// Number of hull vertices.
    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }
    /// Indices of the input points that are hull vertices.
    pub fn vertices(&self) -> &[usize] {
        &self.vertices
    }
    /// Number of input points.
    pub fn point_count(&self) -> usize {
        self.n_points
    }
    /// Seconds the build took (0 for a hull loaded from a file written before this was stored).
    pub fn build_seconds(&self) -> f64 {
        self.build_seconds
    }
    /// The centroid of the input points.
    pub fn centroid(&self) -> &[f64] {
        &self.centroid
    }
    /// Row `i` of A (unit outward normal).
    pub fn normal(&self, i: usize) -> &[f64] {
        &self.normals[i * self.dim..(i + 1) * self.dim]
    }
    /// A (`facets × dim`, row-major) and b, for a constrained optimiser.
    pub fn constraints(&self) -> (&[f64], &[f64]) {
        (&self.normals, &self.offsets)
    }

    fn slack(&self, i: usize, x: &[f64]) -> f64 {
        let n = self.normal(i);
        n.iter().zip(x).map(|(a, b)| a * b).sum::<f64>() - self.offsets[i]
    }

    /// `max_i (a_i·x − b_i)`: ≤ 0 inside, the distance to the farthest violated facet plane
    /// outside. Returns +∞ for a point of the wrong dimension.
    pub fn max_violation(&self, x: &[f64]) -> f64 {
        if x.len() != self.dim {
            return f64::INFINITY;
        }
        (0..self.facet_count())
            .map(|i| self.slack(i, x))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Whether `x` is inside (violation ≤ `tol`).
    pub fn contains(&self, x: &[f64], tol: f64) -> bool {
        self.max_violation(x) <= tol
    }

    /// The point where the segment centroid → `x` leaves the hull, moved `margin` (a fraction of
    /// the segment, e.g. 1e-6) back inside; `x` itself when it is inside. Returns the point and
    /// the fraction t ∈ [0, 1] of the way from the centroid.
    pub fn retract(&self, x: &[f64], margin: f64) -> (Vec<f64>, f64) {
        if x.len() != self.dim {
            return (self.centroid.clone(), 0.0);
        }
        let dir: Vec<f64> = x.iter().zip(&self.centroid).map(|(a, c)| a - c).collect();
        let mut t = 1.0f64;
        for i in 0..self.facet_count() {
            let n = self.normal(i);
            let ad: f64 = n.iter().zip(&dir).map(|(a, d)| a * d).sum();
            if ad > 0.0 {
                let room = self.offsets[i]
                    - n.iter()
                        .zip(&self.centroid)
                        .map(|(a, c)| a * c)
                        .sum::<f64>();
                t = t.min((room / ad).max(0.0));
            }
        }
        let t = if t < 1.0 {
            (t * (1.0 - margin)).max(0.0)
        } else {
            1.0
        };
        let p = self
            .centroid
            .iter()
            .zip(&dir)
            .map(|(c, d)| c + t * d)
            .collect();
        (p, t)
    }

    /// The closest point of the hull to `x` (see the module docs for the method).
    pub fn project(&self, x: &[f64]) -> Projection {
        self.project_with(x, Self::TOLERANCE, 5000)
    }

    /// [`ConvexHull::project`] with an explicit tolerance and iteration cap.
    pub fn project_with(&self, x: &[f64], tol: f64, max_iterations: usize) -> Projection {
        if x.len() != self.dim {
            return Projection {
                point: self.centroid.clone(),
                distance: f64::NAN,
                was_inside: false,
                sweeps: 0,
                retracted: true,
            };
        }
        if self.contains(x, tol) {
            return Projection {
                point: x.to_vec(),
                distance: 0.0,
                was_inside: true,
                sweeps: 0,
                retracted: false,
            };
        }
        let d = self.dim;
        let scale = x
            .iter()
            .chain(&self.centroid)
            .fold(1.0f64, |m, v| m.max(v.abs()));
        let stop = 1e-13 * scale;
        // Dual active set (Goldfarb & Idnani 1983, Hessian = identity): y stays the minimiser of
        // ½‖y − x‖² on the working facets' planes with multipliers λ ≥ 0, i.e.
        // x − y = Σ λ_w a_w; the most violated facet is added until none is violated.
        let mut y = x.to_vec();
        let mut work: Vec<usize> = Vec::with_capacity(d);
        let mut lambda: Vec<f64> = Vec::with_capacity(d);
        let mut q: Vec<f64> = Vec::with_capacity(d * d);
        let mut r_mat: Vec<f64> = Vec::with_capacity(d * d);
        let mut iterations = 0;
        'outer: loop {
            let (p, viol) = (0..self.facet_count())
                .map(|i| (i, self.slack(i, &y)))
                .fold((usize::MAX, stop), |b, c| if c.1 > b.1 { c } else { b });
            if p == usize::MAX || viol <= stop {
                break;
            }
            let ap = self.normal(p);
            let mut lambda_p = 0.0;
            loop {
                iterations += 1;
                if iterations > max_iterations {
                    break 'outer;
                }
                // Orthonormal basis q of the working normals, a_w = Σ_i R[i][j] q_i.
                let k = work.len();
                q.clear();
                r_mat.clear();
                r_mat.resize(k * k, 0.0);
                for (j, &w) in work.iter().enumerate() {
                    let mut v = self.normal(w).to_vec();
                    for _ in 0..2 {
                        for (i, qi) in q.chunks_exact(d).enumerate() {
                            let c: f64 = v.iter().zip(qi).map(|(a, b)| a * b).sum();
                            r_mat[i * k + j] += c;
                            v.iter_mut().zip(qi).for_each(|(a, b)| *a -= c * b);
                        }
                    }
                    let len = v.iter().map(|a| a * a).sum::<f64>().sqrt();
                    r_mat[j * k + j] = len;
                    q.extend(v.iter().map(|a| a / len));
                }
                // a_p = z + Σ_j r_j a_w_j with z orthogonal to the working normals.
                let c: Vec<f64> = q
                    .chunks_exact(d)
                    .map(|qi| qi.iter().zip(ap).map(|(a, b)| a * b).sum())
                    .collect();
                let mut z = ap.to_vec();
                for (ci, qi) in c.iter().zip(q.chunks_exact(d)) {
                    z.iter_mut().zip(qi).for_each(|(a, b)| *a -= ci * b);
                }
                let mut r = c.clone();
                for i in (0..k).rev() {
                    let s: f64 = (i + 1..k).map(|j| r_mat[i * k + j] * r[j]).sum();
                    r[i] = (r[i] - s) / r_mat[i * k + i];
                }
                let zz: f64 = z.iter().map(|a| a * a).sum();
                // Partial step: the largest that keeps every working multiplier ≥ 0.
                let mut t2 = f64::INFINITY;
                let mut leave = None;
                for (j, (&l, &rj)) in lambda.iter().zip(&r).enumerate() {
                    if rj > 1e-14 && l / rj < t2 {
                        t2 = l / rj;
                        leave = Some(j);
                    }
                }
                let t1 = if zz > 1e-24 {
                    self.slack(p, &y) / zz
                } else {
                    f64::INFINITY
                };
                let t = t1.min(t2);
                if !t.is_finite() {
                    // a_p depends on the working normals with no multiplier to trade: cannot
                    // happen for a non-empty polytope.
                    break 'outer;
                }
                if t1.is_finite() {
                    y.iter_mut().zip(&z).for_each(|(a, b)| *a -= t * b);
                }
                lambda.iter_mut().zip(&r).for_each(|(l, rj)| *l -= t * rj);
                lambda_p += t;
                if t1 <= t2 {
                    work.push(p);
                    lambda.push(lambda_p);
                    break;
                }
                if let Some(j) = leave {
                    work.remove(j);
                    lambda.remove(j);
                }
            }
        }
        // Round-off (or the iteration cap) may leave y just outside: pull it in.
        let mut retracted = false;
        if self.max_violation(&y) > tol {
            y = self.retract(&y, 1e-9).0;
            retracted = true;
        }
        let distance = y
            .iter()
            .zip(x)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        Projection {
            point: y,
            distance,
            was_inside: false,
            sweeps: iterations,
            retracted,
        }
    }
}

#[cfg(test)]
#[cfg(feature = "train")]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn cloud(n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(seed);
        (0..n)
            .map(|_| (0..dim).map(|_| rng.gen_range(-1.0..1.0)).collect())
            .collect()
    }

    #[test]
    fn hull_contains_its_points_and_excludes_far_ones() {
        let pts = cloud(300, 5, 1);
        let h = ConvexHull::build(&pts).unwrap();
        assert!(h.facet_count() > 100);
        for p in &pts {
            assert!(
                h.contains(p, ConvexHull::TOLERANCE),
                "{}",
                h.max_violation(p)
            );
        }
        assert!(!h.contains(&[3.0, 0.0, 0.0, 0.0, 0.0], 1e-9));
        // Hull vertices lie on the boundary: some facet is tight.
        for &v in h.vertices() {
            assert!(h.max_violation(&pts[v]).abs() < 1e-9);
        }
    }

    #[test]
    fn projection_is_the_closest_point() {
        let pts = cloud(200, 5, 2);
        let h = ConvexHull::build(&pts).unwrap();
        let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(9);
        for _ in 0..20 {
            let x: Vec<f64> = (0..5).map(|_| rng.gen_range(-2.0..2.0)).collect();
            let p = h.project(&x);
            assert!(h.contains(&p.point, 1e-9));
            if p.was_inside {
                continue;
            }
            // Optimality: no hull point (input points, and points on segments to them) is closer.
            for q in &pts {
                let dq: f64 = q
                    .iter()
                    .zip(&x)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt();
                assert!(dq >= p.distance - 1e-9, "{dq} < {}", p.distance);
                // Variational inequality of the projection onto a convex set: (x − y)·(q − y) ≤ 0.
                let vi: f64 = (0..5)
                    .map(|k| (x[k] - p.point[k]) * (q[k] - p.point[k]))
                    .sum();
                assert!(vi <= 1e-9, "not the closest point: (x − y)·(q − y) = {vi}");
            }
            assert!(!p.retracted && p.sweeps < 50, "{} iterations", p.sweeps);
            // Retraction lands inside and is no closer than the projection.
            let (r, t) = h.retract(&x, 1e-9);
            assert!(t < 1.0 && h.contains(&r, 1e-9));
            let dr: f64 = r
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt();
            assert!(dr >= p.distance - 1e-6);
        }
    }

    #[test]
    fn degenerate_input_is_an_error_not_a_panic() {
        assert!(matches!(ConvexHull::build(&[]), Err(HullError::NoPoints)));
        let flat: Vec<Vec<f64>> = (0..20)
            .map(|i| vec![i as f64, 2.0 * i as f64, 0.0])
            .collect();
        assert!(matches!(
            ConvexHull::build(&flat),
            Err(HullError::Degenerate {
                dim: 3,
                affine_dim: 1
            })
        ));
        assert!(matches!(
            ConvexHull::build(&[vec![0.0, 0.0], vec![1.0]]),
            Err(HullError::TooFewPoints { points: 2, dim: 2 })
        ));
        let e = ConvexHull::build(&[vec![0.0, 0.0], vec![1.0], vec![0.0, 1.0]]).unwrap_err();
        assert!(matches!(
            e,
            HullError::Ragged {
                index: 1,
                len: 1,
                dim: 2
            }
        ));
        assert_eq!(
            e.to_string(),
            "convex hull input: point 1 has 1 coordinates, expected 2"
        );
        assert!(matches!(
            ConvexHull::build(&[vec![0.0, f64::NAN], vec![1.0, 0.0], vec![0.0, 1.0]]),
            Err(HullError::NonFinite { index: 0 })
        ));
        assert!(matches!(
            ConvexHull::build(&vec![vec![0.0]; 3]),
            Err(HullError::Dimension { dim: 1, .. })
        ));
    }

    #[test]
    fn serde_round_trip() {
        let h = ConvexHull::build(&cloud(50, 4, 3)).unwrap();
        let s = serde_json::to_string(&h).unwrap();
        let back: ConvexHull = serde_json::from_str(&s).unwrap();
        back.validate().unwrap();
        assert_eq!(back, h);
    }
}
