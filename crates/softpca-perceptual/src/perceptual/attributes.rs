//! The attribute stage: Serrano's released networks scored on their coordinates and on ours, and
//! the 14 attribute networks of a basis selected, cross-validated and trained on the rated rows.

use super::error::PerceptualError;
use super::params::PerceptualParams;
use super::rated::RatedBrdf;
use super::report::AttributeReport;
use crate::attributes::{ATTRIBUTE_COUNT, Attribute, AttributeNetworks};
use crate::rbf::{self, Fit, ParamGuard, RbfNetwork, RbfParams};
use crate::serrano::{self, SerranoPaths};
use linfa::DatasetBase;
use ndarray::Array2;
use softpca_basis::basis::{BasisKind, NUM_COORDS};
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
        .map_err(|_| PerceptualError::Input("network split gave the wrong count".into()))?;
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
