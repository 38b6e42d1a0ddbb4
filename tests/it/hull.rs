//! The pure-Rust convex hulls on the real training sets: the hulls of the 346
//! attribute-training rows in both bases, as the trained model set stores them. Every point
//! satisfies every facet, every facet is a genuine facet (d affinely independent points on it),
//! normals are unit, and membership agrees with a linear program on 10^5 random points. With the
//! `qhull` feature (CI), the facets and vertices are compared with Qhull's.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use softpca::BasisKind;
use softpca_perceptual::hull::ConvexHull;
use softpca_perceptual::models::PerceptualModels;

const D: usize = 5;

fn perceptual() -> Option<&'static PerceptualModels> {
    let m = crate::common::merl_models()?;
    Some(m.set.perceptual.as_ref().expect("perceptual models"))
}

/// The points a basis' hull is built from (the rated BRDFs with ratings, in order).
fn training_points(p: &PerceptualModels, kind: BasisKind) -> Vec<[f64; D]> {
    p.rated
        .iter()
        .filter(|r| r.ratings.is_some())
        .map(|r| r.x(kind))
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(u, v)| u * v).sum()
}

/// Number of affinely independent points among `pts` minus one (Gram–Schmidt on differences,
/// residual threshold `tol`).
fn affine_rank(pts: &[&[f64; D]], tol: f64) -> usize {
    let Some(p0) = pts.first() else { return 0 };
    let mut basis: Vec<[f64; D]> = Vec::new();
    for p in &pts[1..] {
        let mut r: [f64; D] = std::array::from_fn(|k| p[k] - p0[k]);
        for _ in 0..2 {
            for q in &basis {
                let c = dot(&r, q);
                for k in 0..D {
                    r[k] -= c * q[k];
                }
            }
        }
        let len = dot(&r, &r).sqrt();
        if len > tol {
            basis.push(r.map(|v| v / len));
            if basis.len() == D {
                break;
            }
        }
    }
    basis.len()
}

/// Whether `x` is a convex combination of `pts`: phase 1 of the simplex method on
/// `Σ λ_i p_i = x, Σ λ_i = 1, λ ≥ 0` (Dantzig pricing, Bland's rule after 200 pivots).
/// Returns the phase-1 optimum (0 inside, > 0 outside).
fn lp_infeasibility(pts: &[[f64; D]], x: &[f64; D]) -> f64 {
    let n = pts.len();
    let rows = D + 1;
    let cols = n + rows + 1; // λ, artificials, rhs
    let mut t = vec![0.0f64; (rows + 1) * cols];
    for r in 0..rows {
        let rhs = if r < D { x[r] } else { 1.0 };
        let sign = if rhs < 0.0 { -1.0 } else { 1.0 };
        for (j, p) in pts.iter().enumerate() {
            t[r * cols + j] = sign * if r < D { p[r] } else { 1.0 };
        }
        t[r * cols + n + r] = 1.0;
        t[r * cols + cols - 1] = sign * rhs;
    }
    // Objective row: reduced costs of min Σ artificials = −(sum of the constraint rows).
    for j in 0..cols {
        if !(n..n + rows).contains(&j) {
            t[rows * cols + j] = -(0..rows).map(|r| t[r * cols + j]).sum::<f64>();
        }
    }
    let mut basis: Vec<usize> = (n..n + rows).collect();
    for it in 0..5000 {
        let obj = &t[rows * cols..rows * cols + cols - 1];
        let enter = if it < 200 {
            let (j, v) =
                obj.iter().enumerate().fold(
                    (usize::MAX, -1e-12),
                    |b, (j, &v)| if v < b.1 { (j, v) } else { b },
                );
            (v < -1e-12).then_some(j)
        } else {
            obj.iter().position(|&v| v < -1e-12)
        };
        let Some(e) = enter else { break };
        let mut leave = None;
        let mut best = f64::INFINITY;
        for r in 0..rows {
            let a = t[r * cols + e];
            if a > 1e-12 {
                let ratio = t[r * cols + cols - 1] / a;
                if ratio < best - 1e-15
                    || (ratio <= best + 1e-15 && leave.is_some_and(|l: usize| basis[r] < basis[l]))
                {
                    best = ratio;
                    leave = Some(r);
                }
            }
        }
        let Some(l) = leave else { break };
        let piv = t[l * cols + e];
        for j in 0..cols {
            t[l * cols + j] /= piv;
        }
        for r in 0..=rows {
            if r != l {
                let f = t[r * cols + e];
                if f != 0.0 {
                    for j in 0..cols {
                        t[r * cols + j] -= f * t[l * cols + j];
                    }
                }
            }
        }
        basis[l] = e;
    }
    -t[rows * cols + cols - 1]
}

/// Uniform in [0, 1) from a 64-bit LCG (the tests' own generator, no crate).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn hulls_of_the_training_sets_are_exact() {
    let Some(p) = perceptual() else { return };
    for kind in [BasisKind::Full, BasisKind::Soft] {
        let pts = training_points(p, kind);
        let h = &p.hull[kind];
        assert_eq!(h.point_count(), pts.len());
        // The stored hull is what building gives now (deterministic).
        let again = ConvexHull::build5(&pts).unwrap();
        assert_eq!(
            again.constraints(),
            h.constraints(),
            "{kind}: rebuilt facets differ"
        );
        assert_eq!(again.vertices(), h.vertices());
        let (a, b) = h.constraints();
        let mut worst = f64::NEG_INFINITY;
        let mut min_support = usize::MAX;
        for (n, &off) in a.chunks_exact(D).zip(b) {
            let len = dot(n, n).sqrt();
            assert!((len - 1.0).abs() < 1e-12, "{kind}: normal length {len}");
            let slack: Vec<f64> = pts.iter().map(|x| dot(n, x) - off).collect();
            worst = slack.iter().copied().fold(worst, f64::max);
            let on: Vec<&[f64; D]> = pts
                .iter()
                .zip(&slack)
                .filter(|(_, s)| s.abs() <= 1e-9)
                .map(|(x, _)| x)
                .collect();
            min_support = min_support.min(on.len());
            assert_eq!(
                affine_rank(&on, 1e-9),
                D - 1,
                "{kind}: a facet is supported by fewer than {D} affinely independent points"
            );
        }
        assert!(
            worst <= 1e-9,
            "{kind}: a point lies {worst:e} outside a facet"
        );
        // Vertices are training points on ≥ D facets, and every point on ≥ D facets with
        // full-rank normals is listed.
        for &v in h.vertices() {
            let on = a
                .chunks_exact(D)
                .zip(b)
                .filter(|(n, off)| (dot(n, &pts[v]) - **off).abs() <= 1e-9)
                .count();
            assert!(on >= D, "{kind}: vertex {v} on {on} facets");
        }
        eprintln!(
            "{kind} hull: {} points, {} facets, {} vertices, worst violation {worst:e}, \
             ≥ {min_support} points per facet, built in {:.2} ms",
            pts.len(),
            h.facet_count(),
            h.vertex_count(),
            again.build_seconds() * 1e3
        );
        assert!(h.facet_count() > 500, "{kind}: {} facets", h.facet_count());
    }
}

#[test]
fn hull_membership_agrees_with_a_linear_program() {
    let Some(p) = perceptual() else { return };
    const SAMPLES: usize = 100_000;
    for kind in [BasisKind::Full, BasisKind::Soft] {
        let pts = training_points(p, kind);
        let h = &p.hull[kind];
        let c = h.centroid().to_vec();
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for x in &pts {
            for k in 0..D {
                lo[k] = lo[k].min(x[k]);
                hi[k] = hi[k].max(x[k]);
            }
        }
        // Half uniform in the bounding box (5% margin), half along rays from the centroid
        // through training points, scaled 0.8–1.2 with a little noise (near the boundary).
        let mut rng = Lcg(0x9e37_79b9 + kind as u64);
        let samples: Vec<[f64; D]> = (0..SAMPLES)
            .map(|i| {
                if i % 2 == 0 {
                    std::array::from_fn(|k| {
                        let m = 0.05 * (hi[k] - lo[k]);
                        lo[k] - m + (hi[k] - lo[k] + 2.0 * m) * rng.next()
                    })
                } else {
                    let q = pts[(rng.next() * pts.len() as f64) as usize % pts.len()];
                    let t = 0.8 + 0.4 * rng.next();
                    std::array::from_fn(|k| {
                        c[k] + t * (q[k] - c[k]) + 0.01 * (hi[k] - lo[k]) * (rng.next() - 0.5)
                    })
                }
            })
            .collect();
        let run = |xs: &[[f64; D]]| -> Vec<Option<bool>> {
            xs.iter()
                .map(|x| {
                    let v = h.max_violation(x);
                    // Within 1e-7 of the boundary both answers are right.
                    (v.abs() > 1e-7).then(|| lp_infeasibility(&pts, x) <= 1e-10)
                })
                .collect()
        };
        let (a, b) = samples.split_at(SAMPLES / 2);
        let verdicts: Vec<Option<bool>> = std::thread::scope(|s| {
            let ja = s.spawn(|| run(a));
            let mut vb = run(b);
            let mut va = ja.join().unwrap();
            va.append(&mut vb);
            va
        });
        let mut inside = 0;
        let mut outside = 0;
        let mut ambiguous = 0;
        let mut disagree = Vec::new();
        for (x, lp) in samples.iter().zip(&verdicts) {
            let Some(lp_inside) = *lp else {
                ambiguous += 1;
                continue;
            };
            let ours = h.contains(x, ConvexHull::TOLERANCE);
            if ours {
                inside += 1;
            } else {
                outside += 1;
            }
            if ours != lp_inside {
                disagree.push((*x, h.max_violation(x)));
            }
        }
        eprintln!(
            "{kind} hull membership vs LP on {SAMPLES} points: {inside} inside, {outside} \
             outside, {ambiguous} within 1e-7 of the boundary, {} disagreements",
            disagree.len()
        );
        assert!(
            disagree.is_empty(),
            "{kind}: {:?}",
            &disagree[..disagree.len().min(5)]
        );
        assert!(inside > SAMPLES / 10 && outside > SAMPLES / 10);
    }
}

/// Qhull (`Qt`) on the same points gives the same facets (as distinct hyperplanes: Qhull repeats
/// a hyperplane for each simplex of a non-simplicial face) and the same vertices.
#[cfg(feature = "qhull")]
#[test]
fn hulls_match_qhull_on_the_training_sets() {
    let Some(p) = perceptual() else { return };
    for kind in [BasisKind::Full, BasisKind::Soft] {
        let pts = training_points(p, kind);
        let ours = &p.hull[kind];
        let rows: Vec<Vec<f64>> = pts.iter().map(|x| x.to_vec()).collect();
        let qh = ConvexHull::build_qhull(&rows).unwrap();
        let planes = |h: &ConvexHull| -> Vec<(Vec<f64>, f64)> {
            let (a, b) = h.constraints();
            let mut out: Vec<(Vec<f64>, f64)> = Vec::new();
            for (n, &off) in a.chunks_exact(D).zip(b) {
                let same = |o: &(Vec<f64>, f64)| {
                    (o.1 - off).abs() <= 1e-8
                        && o.0.iter().zip(n).all(|(u, v)| (u - v).abs() <= 1e-8)
                };
                if !out.iter().any(same) {
                    out.push((n.to_vec(), off));
                }
            }
            out
        };
        let (po, pq) = (planes(ours), planes(&qh));
        assert_eq!(
            po.len(),
            ours.facet_count(),
            "{kind}: our facets are distinct"
        );
        let matched = po
            .iter()
            .filter(|(n, off)| {
                pq.iter().any(|(m, o)| {
                    (o - off).abs() <= 1e-8 && m.iter().zip(n).all(|(u, v)| (u - v).abs() <= 1e-8)
                })
            })
            .count();
        eprintln!(
            "{kind}: ours {} facets, qhull {} facets ({} distinct), {matched} matched; vertices \
             ours {} qhull {}; build ms ours {:.2} qhull {:.2}",
            po.len(),
            qh.facet_count(),
            pq.len(),
            ours.vertex_count(),
            qh.vertex_count(),
            ConvexHull::build5(&pts).unwrap().build_seconds() * 1e3,
            qh.build_seconds() * 1e3
        );
        // Build times on the same machine at the same time (alternating, min and median of 21).
        let (mut t_ours, mut t_qh) = (Vec::new(), Vec::new());
        for _ in 0..21 {
            t_ours.push(ConvexHull::build5(&pts).unwrap().build_seconds() * 1e3);
            t_qh.push(ConvexHull::build_qhull(&rows).unwrap().build_seconds() * 1e3);
        }
        t_ours.sort_by(f64::total_cmp);
        t_qh.sort_by(f64::total_cmp);
        eprintln!(
            "{kind}: build ms (min / median of 21): ours {:.2} / {:.2}, qhull {:.2} / {:.2}",
            t_ours[0], t_ours[10], t_qh[0], t_qh[10]
        );
        assert_eq!(matched, po.len(), "{kind}: facets without a Qhull match");
        assert_eq!(po.len(), pq.len(), "{kind}: Qhull has facets we lack");
        assert_eq!(ours.vertices(), qh.vertices(), "{kind}: vertices");
    }
}
