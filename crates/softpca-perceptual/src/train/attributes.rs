//! The attribute stage: Serrano's released networks scored on their coordinates and on ours, and
//! the 14 attribute networks of a basis selected, cross-validated and trained on the rated rows.

use super::error::PerceptualError;
use super::params::PerceptualParams;
use super::rated::RatedBrdf;
use super::report::AttributeReport;
use crate::attributes::{ATTRIBUTE_COUNT, Attribute};
use crate::networks::AttributeNetworks;
use crate::rbf::{self, Fit, ParamGuard, RbfNetwork, RbfParams};
use crate::serrano;
use linfa::DatasetBase;
use ndarray::Array2;
use softpca_basis::basis::{BasisKind, NUM_COORDS};
use softpca_basis::serrano_data::SerranoPaths;
use std::time::Instant;

/// In-sample RMSE per attribute of Serrano's released networks on the training rows.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct SerranoNetsRmse {
    /// On Serrano's own coordinates (their pcL/100; NaN where a row has none).
    pub theirs: Vec<f64>,
    /// On our full-basis coordinates.
    pub ours: Vec<f64>,
}

/// Scores Serrano's released networks on the training rows (see [`SerranoNetsRmse`]).
pub(super) fn serrano_nets_rmse(
    training: &[&RatedBrdf],
    paths: &SerranoPaths,
) -> Result<SerranoNetsRmse, PerceptualError> {
    let serrano_nets = serrano::load_rbf_models(&paths.rbf_models())?;
    let ys: Vec<[f64; ATTRIBUTE_COUNT]> = training.iter().filter_map(|r| r.ratings).collect();
    let x_theirs: Vec<[f64; 5]> = training
        .iter()
        .map(|r| r.serrano_x.unwrap_or([f64::NAN; 5]))
        .collect();
    let x_ours: Vec<[f64; 5]> = training.iter().map(|r| r.x(BasisKind::Full)).collect();
    Ok(SerranoNetsRmse {
        theirs: mean_rmse_of(&serrano_nets, &x_theirs, &ys),
        ours: mean_rmse_of(&serrano_nets, &x_ours, &ys),
    })
}

/// The inputs (pcL/100 in `kind`) and targets (ratings; NaN where unrated) of `rows`.
pub(super) fn xy_of(rows: &[&RatedBrdf], kind: BasisKind) -> (Array2<f64>, Array2<f64>) {
    let x = Array2::from_shape_fn((rows.len(), NUM_COORDS), |(i, k)| rows[i].x(kind)[k]);
    let y = Array2::from_shape_fn((rows.len(), ATTRIBUTE_COUNT), |(i, a)| {
        rows[i].ratings.map_or(f64::NAN, |r| r[a])
    });
    (x, y)
}

/// Per-attribute RMSE of `nets` on `(xs, ys)`.
pub(super) fn mean_rmse_of(
    nets: &[RbfNetwork; ATTRIBUTE_COUNT],
    xs: &[[f64; 5]],
    ys: &[[f64; ATTRIBUTE_COUNT]],
) -> Vec<f64> {
    Attribute::ALL
        .iter()
        .map(|a| {
            let se: f64 = xs
                .iter()
                .zip(ys)
                .map(|(x, y)| (nets[a.index()].predict_scalar(x) - y[a.index()]).powi(2))
                .sum();
            (se / xs.len() as f64).sqrt()
        })
        .collect()
}

/// Selects, cross-validates and trains the 14 attribute networks of `kind` on the rated `rows`.
pub(super) fn train_attributes(
    kind: BasisKind,
    rows: &[&RatedBrdf],
    params: &PerceptualParams,
) -> Result<(AttributeNetworks, AttributeReport), PerceptualError> {
    let (x, y) = xy_of(rows, kind);
    let t0 = Instant::now();
    let sel = rbf::select(&params.attribute_grid, x.view(), y.view())?;
    let selection_seconds = t0.elapsed().as_secs_f64();
    let b = sel.best().clone();
    let chosen = RbfParams::new(b.n_centres, b.sigma)
        .ridge(b.ridge)
        .seed(params.seed)
        .check()?;
    let kfold = rbf::k_fold(&chosen, x.view(), y.view(), params.cv_folds, params.seed)?;
    let recipe = RbfParams::new(10, 10.0)
        .ridge(0.0)
        .seed(params.seed)
        .check()?;
    let serrano_recipe_kfold =
        rbf::k_fold(&recipe, x.view(), y.view(), params.cv_folds, params.seed)?;
    let net = chosen.fit(&DatasetBase::new(x.clone(), y.clone()))?;
    let in_sample = rbf::evaluate(&net, x.view(), y.view());
    let split: Vec<RbfNetwork> = net.split_outputs();
    let nets: [RbfNetwork; ATTRIBUTE_COUNT] = split
        .try_into()
        .map_err(|v: Vec<RbfNetwork>| PerceptualError::AttributeNetworkCount { got: v.len() })?;
    Ok((
        AttributeNetworks::new(nets)?,
        AttributeReport {
            basis: kind,
            n_centres: b.n_centres,
            sigma: b.sigma,
            ridge: b.ridge,
            grid_points: sel.points.len(),
            holdout: b.scores,
            kfold,
            serrano_recipe_kfold,
            in_sample,
            selection_seconds,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::super::rated::synthetic;
    use super::*;
    use crate::rbf::SelectionGrid;

    /// A smooth rating of each attribute, different per attribute, in [0.2, 0.8].
    fn smooth(x: &[f64; NUM_COORDS]) -> [f64; ATTRIBUTE_COUNT] {
        std::array::from_fn(|a| {
            let w = 1.0 + a as f64 / ATTRIBUTE_COUNT as f64;
            0.5 + 0.15 * (w * x[0] + x[1]).sin() + 0.15 * (x[2] - 0.5 * x[3] * w).cos() * x[4]
        })
    }

    fn small_params() -> PerceptualParams {
        PerceptualParams {
            attribute_grid: SelectionGrid {
                centres: vec![5, 30],
                sigmas: vec![0.05, 0.5],
                ridges: vec![1e-8],
                repetitions: 3,
                validation_fraction: 0.1,
                seed: 3,
            },
            cv_folds: 4,
            ..PerceptualParams::default()
        }
    }

    #[test]
    fn xy_of_takes_the_basis_coordinates_and_nan_for_unrated_rows() {
        let mut rows = synthetic::rated_cloud(3, 1, smooth);
        rows[1].ratings = None;
        let refs: Vec<&RatedBrdf> = rows.iter().collect();
        let (x, y) = xy_of(&refs, BasisKind::Soft);
        assert_eq!(x.dim(), (3, NUM_COORDS));
        assert_eq!(y.dim(), (3, ATTRIBUTE_COUNT));
        for (i, r) in rows.iter().enumerate() {
            let xs = r.x(BasisKind::Soft);
            for k in 0..NUM_COORDS {
                assert_eq!(x[[i, k]], xs[k]);
            }
            for a in 0..ATTRIBUTE_COUNT {
                match r.ratings {
                    Some(v) => assert_eq!(y[[i, a]], v[a]),
                    None => assert!(y[[i, a]].is_nan()),
                }
            }
        }
    }

    #[test]
    fn mean_rmse_of_constant_networks_is_the_offset() {
        // Θ0 = a / 10 and no centre weight: network a predicts a / 10 everywhere.
        let nets: [RbfNetwork; ATTRIBUTE_COUNT] = std::array::from_fn(|a| {
            RbfNetwork::from_parts(5, 1, vec![0.5; 5], vec![1.0], vec![a as f64 / 10.0, 0.0])
                .unwrap()
        });
        let xs = [[0.1; 5], [0.9; 5], [0.3, 0.7, 0.2, 0.4, 0.6]];
        // Targets a/10 ± 0.25 alternately: every residual is 0.25.
        let ys: Vec<[f64; ATTRIBUTE_COUNT]> = (0..3)
            .map(|i| {
                std::array::from_fn(|a| a as f64 / 10.0 + if i % 2 == 0 { 0.25 } else { -0.25 })
            })
            .collect();
        let rmse = mean_rmse_of(&nets, &xs, &ys);
        assert_eq!(rmse.len(), ATTRIBUTE_COUNT);
        for r in rmse {
            assert!((r - 0.25).abs() < 1e-12, "{r}");
        }
    }

    #[test]
    fn the_attribute_stage_learns_a_smooth_function() {
        let rows = synthetic::rated_cloud(160, 11, smooth);
        let refs: Vec<&RatedBrdf> = rows.iter().collect();
        let params = small_params();
        let (nets, report) = train_attributes(BasisKind::Full, &refs, &params).unwrap();
        assert_eq!(report.basis, BasisKind::Full);
        assert_eq!(report.grid_points, 4);
        assert!(params.attribute_grid.centres.contains(&report.n_centres));
        assert!(params.attribute_grid.sigmas.contains(&report.sigma));
        // The ratings vary by ±0.3; the chosen networks must do far better than a constant.
        assert!(report.holdout.mean_rmse < 0.03, "{:?}", report.holdout);
        assert!(report.kfold.mean_rmse < 0.03, "{:?}", report.kfold);
        assert!(report.in_sample.mean_rmse < 0.02, "{:?}", report.in_sample);
        assert_eq!(report.kfold.rmse.len(), ATTRIBUTE_COUNT);
        assert_eq!(report.kfold.n_predictions, rows.len());
        // Serrano's recipe (10 centres, σ = 10) is nearly constant on [0,1]^5: clearly worse.
        assert!(report.serrano_recipe_kfold.mean_rmse > 2.0 * report.kfold.mean_rmse);
        // Fresh points of the same function.
        let test = synthetic::rated_cloud(50, 99, smooth);
        let mut se = 0.0;
        for r in &test {
            let p = nets.predict(&r.x(BasisKind::Full));
            let t = r.ratings.unwrap();
            se += (0..ATTRIBUTE_COUNT)
                .map(|a| (p[a] - t[a]).powi(2))
                .sum::<f64>();
        }
        let rmse = (se / (test.len() * ATTRIBUTE_COUNT) as f64).sqrt();
        assert!(rmse < 0.03, "{rmse}");
    }
}
