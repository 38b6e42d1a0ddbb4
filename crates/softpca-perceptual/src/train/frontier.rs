//! The frontier stage: the SVM of a basis selected by cross-validation on the rated set, trained,
//! and compared with the exact specularity on edit-like points.

use super::error::PerceptualError;
use super::params::PerceptualParams;
use super::rated::RatedBrdf;
use super::report::FrontierReport;
use crate::frontier::{self, Fit, Frontier, FrontierParams};
use linfa::DatasetBase;
use ndarray::{Array1, Array2};
use softpca_basis::basis::{Basis, BasisKind, Coefficients, NUM_COORDS};
use softpca_basis::specularity;
use std::time::Instant;

/// Random edit-like points of a basis: segments between two rated points (inside the hull by
/// convexity), a* and b* interpolated too.
#[allow(clippy::needless_range_loop)] // PC × channel interpolation
pub(super) fn edited_points(
    rated: &[RatedBrdf],
    kind: BasisKind,
    n: usize,
    seed: u64,
) -> Vec<Coefficients> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let i = rng.gen_range(0..rated.len());
            let j = rng.gen_range(0..rated.len());
            let t: f64 = rng.gen_range(0.0..1.0);
            let (a, b) = (rated[i].coefficients(kind), rated[j].coefficients(kind));
            let mut lab = [[0.0; 3]; NUM_COORDS];
            for k in 0..NUM_COORDS {
                for c in 0..3 {
                    lab[k][c] = (1.0 - t) * a.lab()[k][c] + t * b.lab()[k][c];
                }
            }
            Coefficients::from_lab(lab)
        })
        .collect()
}

/// Selects and trains the frontier of `kind` on the rated set and reports it.
pub(super) fn train_frontier(
    kind: BasisKind,
    basis: &Basis,
    rated: &[RatedBrdf],
    params: &PerceptualParams,
) -> Result<(Frontier, FrontierReport), PerceptualError> {
    let x: Vec<[f64; 5]> = rated.iter().map(|r| r.x(kind)).collect();
    let s: Vec<f64> = rated.iter().map(|r| r.specularity).collect();
    let base = FrontierParams::default().balanced(params.frontier_balanced);
    let (best, grid) = frontier::select(
        &x,
        &s,
        &base,
        &params.frontier_eps,
        &params.frontier_c,
        params.cv_folds,
        params.seed,
    )?;
    let kfold = grid
        .iter()
        .find(|g| g.params == best)
        .map(|g| g.scores.clone())
        .unwrap_or_default();
    let ds = DatasetBase::new(
        Array2::from_shape_fn((x.len(), 5), |(i, k)| x[i][k]),
        Array1::from(s),
    );
    let t0 = Instant::now();
    let f = best.fit(&ds)?;
    let train_seconds = t0.elapsed().as_secs_f64();
    let pts = edited_points(rated, kind, params.edited_points, params.seed ^ 0x5eed);
    let edited = exact_agreement(&f, basis, &pts);
    let exact_vs_table = exact_vs_table_disagreement(kind, basis, rated, best.threshold);
    Ok((
        f.clone(),
        FrontierReport {
            basis: kind,
            params: best,
            kfold,
            grid,
            support_vectors: f.support_vectors(),
            edited_disagreement: edited.disagreement,
            edited_specular_fraction: edited.specular_fraction,
            edited_points: edited.points,
            exact_vs_table_disagreement: exact_vs_table,
            train_seconds,
        },
    ))
}

/// How a frontier's verdicts compare with the exact specularity of coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ExactAgreement {
    /// Fraction of the points where the verdict and the exact measure (≥ threshold) disagree.
    pub disagreement: f64,
    /// Fraction of the points the exact measure calls specular.
    pub specular_fraction: f64,
    /// Points compared (those whose exact specularity is defined).
    pub points: usize,
}

/// Compares `f`'s verdicts on `pts` with their exact specularity in `basis` (points whose exact
/// specularity is undefined are skipped).
pub(super) fn exact_agreement(f: &Frontier, basis: &Basis, pts: &[Coefficients]) -> ExactAgreement {
    let thr = f.params().values().threshold;
    let (mut disagree, mut spec, mut n) = (0usize, 0usize, 0usize);
    for c in pts {
        let Some(exact) = specularity::specularity_from_coefficients(basis, c) else {
            continue;
        };
        let xe = c.pcl().map(|v| v / 100.0);
        n += 1;
        spec += usize::from(exact >= thr);
        disagree += usize::from((exact >= thr) != f.is_specular(&xe));
    }
    ExactAgreement {
        disagreement: disagree as f64 / n.max(1) as f64,
        specular_fraction: spec as f64 / n.max(1) as f64,
        points: n,
    }
}

/// Fraction of the rated set where the exact coordinate specularity in `kind` and the table
/// specularity fall on different sides of `threshold` (the 5-PC approximation's own error).
pub(super) fn exact_vs_table_disagreement(
    kind: BasisKind,
    basis: &Basis,
    rated: &[RatedBrdf],
    threshold: f64,
) -> f64 {
    let mut evt = 0usize;
    for r in rated {
        if let Some(e) = specularity::specularity_from_coefficients(basis, r.coefficients(kind)) {
            evt += usize::from((e >= threshold) != (r.specularity >= threshold));
        }
    }
    evt as f64 / rated.len().max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::super::rated::synthetic;
    use super::*;
    use crate::hull::ConvexHull;
    use rand::{Rng, SeedableRng};

    /// Two clouds in pcL/100: specular around 0.3, diffuse around 0.7 (radius 0.1 per axis).
    fn two_clouds() -> Vec<RatedBrdf> {
        let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(5);
        (0..100)
            .map(|i| {
                let (c, s) = if i < 60 { (0.3, 1.0) } else { (0.7, 0.1) };
                let x: [f64; 5] = std::array::from_fn(|_| c + rng.gen_range(-0.1..0.1));
                synthetic::brdf(&format!("m{i}"), x, s)
            })
            .collect()
    }

    #[test]
    fn the_frontier_stage_separates_two_clouds() {
        let rated = two_clouds();
        let params = PerceptualParams {
            frontier_eps: vec![0.5, 2.0],
            frontier_c: vec![1.0, 10.0],
            cv_folds: 4,
            edited_points: 50,
            ..PerceptualParams::default()
        };
        // No most significant direction: the exact specularity is undefined everywhere.
        let basis = Basis::default();
        for kind in BasisKind::BOTH {
            let (f, report) = train_frontier(kind, &basis, &rated, &params).unwrap();
            assert_eq!(report.basis, kind);
            assert_eq!(report.grid.len(), 4);
            assert!(report.grid.iter().any(|g| g.params == report.params));
            assert_eq!(report.kfold.accuracy, 1.0, "{:?}", report.kfold);
            assert_eq!(report.kfold.balanced_accuracy, 1.0);
            assert_eq!(report.kfold.confusion, [[60, 0], [0, 40]]);
            assert!(report.support_vectors >= 2 && report.support_vectors < 100);
            for r in &rated {
                assert_eq!(
                    f.is_specular(&r.x(kind)),
                    r.specularity >= 0.4,
                    "{}",
                    r.name
                );
            }
            assert_eq!(f.training_size(), (100, 60));
            assert_eq!((report.edited_points, report.edited_disagreement), (0, 0.0));
            assert_eq!(report.exact_vs_table_disagreement, 0.0);
        }
    }

    #[test]
    fn edited_points_are_lab_segments_between_rated_points() {
        let rated = vec![
            synthetic::brdf("a", [0.1, 0.2, 0.3, 0.4, 0.5], 1.0),
            synthetic::brdf("b", [0.5, 0.1, 0.6, 0.2, 0.3], 1.0),
        ];
        let pts = edited_points(&rated, BasisKind::Full, 40, 1);
        assert_eq!(pts.len(), 40);
        assert_eq!(pts, edited_points(&rated, BasisKind::Full, 40, 1));
        assert_ne!(pts, edited_points(&rated, BasisKind::Full, 40, 2));
        let (a, b) = (rated[0].full.lab(), rated[1].full.lab());
        for p in &pts {
            // One t for every PC: p = (1 − t)·a + t·b (a = b gives t = 0 or 1 wherever i = j).
            let t = (p.lab()[0][0] - a[0][0]) / (b[0][0] - a[0][0]);
            assert!((-1e-12..=1.0 + 1e-12).contains(&t), "{t}");
            for k in 0..NUM_COORDS {
                let want = (1.0 - t) * a[k][0] + t * b[k][0];
                assert!((p.lab()[k][0] - want).abs() < 1e-9, "{k}");
            }
        }
    }

    #[test]
    fn edited_points_stay_in_the_hull_of_the_rated_set() {
        let rated = synthetic::rated_cloud(40, 3, |_| [0.5; 14]);
        for kind in BasisKind::BOTH {
            let pts: Vec<[f64; 5]> = rated.iter().map(|r| r.x(kind)).collect();
            let hull = ConvexHull::build5(&pts).unwrap();
            for p in edited_points(&rated, kind, 300, 9) {
                let x: Vec<f64> = p.pcl().iter().map(|v| v / 100.0).collect();
                assert!(hull.contains(&x, ConvexHull::TOLERANCE), "{x:?}");
            }
        }
    }
}
