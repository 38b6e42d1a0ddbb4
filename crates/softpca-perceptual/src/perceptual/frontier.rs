//! The frontier stage: the SVM of a basis selected by cross-validation on the rated set, trained,
//! and compared with the exact specularity on edit-like points.

use super::error::PerceptualError;
use super::params::PerceptualParams;
use super::rated::RatedBrdf;
use super::report::FrontierReport;
use crate::frontier::{self, Frontier, FrontierParams};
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
    let base = FrontierParams {
        balanced: params.frontier_balanced,
        ..FrontierParams::default()
    };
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
    let t0 = Instant::now();
    let f = Frontier::fit(&x, &s, &best)?;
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
    let thr = f.params().threshold;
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
