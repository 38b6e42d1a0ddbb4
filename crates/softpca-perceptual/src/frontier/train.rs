//! Training a frontier (feature `train`): linfa's parameter check, linfa-svm's SMO solver,
//! stratified cross-validation and the grid search over ε × C.

use super::{
    Frontier, FrontierError, FrontierGridPoint, FrontierParams, FrontierScores,
    FrontierValidParams, SvmModel,
};
pub use linfa::ParamGuard;
use linfa::prelude::*;
use linfa_svm::Svm;
use ndarray::{Array1, Array2};

impl ParamGuard for FrontierParams {
    type Checked = FrontierValidParams;
    type Error = FrontierError;
    fn check_ref(&self) -> Result<&FrontierValidParams, FrontierError> {
        let p = &self.0;
        if !(p.kernel_eps.is_finite() && p.kernel_eps > 0.0) {
            return Err(FrontierError::KernelEps(p.kernel_eps));
        }
        if !(p.c.is_finite() && p.c > 0.0) {
            return Err(FrontierError::C(p.c));
        }
        if !p.threshold.is_finite() {
            return Err(FrontierError::Threshold(p.threshold));
        }
        Ok(p)
    }
    fn check(self) -> Result<FrontierValidParams, FrontierError> {
        self.check_ref()?;
        Ok(self.0)
    }
}

/// Trains on a dataset of coordinates (n × 5, pcL/100) and their specularities.
impl Fit<Array2<f64>, Array1<f64>, FrontierError> for FrontierValidParams {
    type Object = Frontier;
    fn fit(&self, ds: &DatasetBase<Array2<f64>, Array1<f64>>) -> Result<Frontier, FrontierError> {
        let records = ds.records();
        if records.ncols() != 5 {
            return Err(FrontierError::Linfa(linfa::Error::MismatchedShapes(
                records.ncols(),
                5,
            )));
        }
        let x: Vec<[f64; 5]> = records
            .rows()
            .into_iter()
            .map(|r| std::array::from_fn(|k| r[k]))
            .collect();
        let s: Vec<f64> = ds.targets().iter().copied().collect();
        Frontier::fit_valid(&x, &s, self)
    }
}

impl Frontier {
    /// Trains on coordinates `x` (pcL/100) and their specularities: `params` checked, then
    /// [`Fit::fit`] of the checked parameters without building a dataset.
    pub fn fit(
        x: &[[f64; 5]],
        specularity: &[f64],
        params: &FrontierParams,
    ) -> Result<Frontier, FrontierError> {
        Frontier::fit_valid(x, specularity, params.check_ref()?)
    }

    fn fit_valid(
        x: &[[f64; 5]],
        specularity: &[f64],
        params: &FrontierValidParams,
    ) -> Result<Frontier, FrontierError> {
        if x.len() != specularity.len() {
            return Err(FrontierError::LengthMismatch {
                points: x.len(),
                specularities: specularity.len(),
            });
        }
        if x.iter()
            .flatten()
            .chain(specularity)
            .any(|v| !v.is_finite())
        {
            return Err(FrontierError::NonFinite);
        }
        let y = labels(specularity, params.threshold);
        let n_spec = y.iter().filter(|b| **b).count();
        if n_spec == 0 || n_spec == y.len() {
            return Err(FrontierError::OneClass {
                specular: n_spec,
                points: y.len(),
            });
        }
        let n = y.len() as f64;
        let (c_pos, c_neg) = if params.balanced {
            (
                params.c * n / (2.0 * n_spec as f64),
                params.c * n / (2.0 * (y.len() - n_spec) as f64),
            )
        } else {
            (params.c, params.c)
        };
        let records = Array2::from_shape_fn((x.len(), 5), |(i, k)| x[i][k]);
        let ds = DatasetBase::new(records, Array1::from(y));
        let svm = Svm::<f64, bool>::params()
            .gaussian_kernel(params.kernel_eps)
            .pos_neg_weights(c_pos, c_neg)
            .fit(&ds)?;
        Ok(Frontier {
            svm: SvmModel::from_linfa(&svm)?,
            params: FrontierParams(params.clone()),
            n_train: x.len(),
            n_specular: n_spec,
        })
    }
}

/// Stratified K-fold cross-validation (each fold keeps the class ratio), seeded.
pub fn cross_validate(
    x: &[[f64; 5]],
    specularity: &[f64],
    params: &FrontierValidParams,
    folds: usize,
    seed: u64,
) -> Result<FrontierScores, FrontierError> {
    use rand::SeedableRng;
    use rand::seq::SliceRandom;
    if x.len() != specularity.len() || folds < 2 || folds > x.len() {
        return Err(FrontierError::Folds {
            folds,
            points: x.len(),
            specularities: specularity.len(),
        });
    }
    let y = labels(specularity, params.threshold);
    let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(seed);
    let mut pos: Vec<usize> = (0..y.len()).filter(|&i| y[i]).collect();
    let mut neg: Vec<usize> = (0..y.len()).filter(|&i| !y[i]).collect();
    pos.shuffle(&mut rng);
    neg.shuffle(&mut rng);
    let mut fold_of = vec![0usize; y.len()];
    for (k, &i) in pos.iter().chain(&neg).enumerate() {
        fold_of[i] = k % folds;
    }
    let mut pairs = Vec::with_capacity(y.len());
    for f in 0..folds {
        let train: Vec<usize> = (0..y.len()).filter(|&i| fold_of[i] != f).collect();
        let test: Vec<usize> = (0..y.len()).filter(|&i| fold_of[i] == f).collect();
        let xt: Vec<[f64; 5]> = train.iter().map(|&i| x[i]).collect();
        let st: Vec<f64> = train.iter().map(|&i| specularity[i]).collect();
        let model = Frontier::fit_valid(&xt, &st, params)?;
        for &i in &test {
            pairs.push((y[i], model.is_specular(&x[i])));
        }
    }
    Ok(FrontierScores::from_pairs(pairs.into_iter()))
}

/// Grid search over kernel ε × C by stratified K-fold balanced accuracy (ties: plain accuracy).
/// Every grid point is `base` with that ε and C, checked.
pub fn select(
    x: &[[f64; 5]],
    specularity: &[f64],
    base: &FrontierParams,
    kernel_eps: &[f64],
    cs: &[f64],
    folds: usize,
    seed: u64,
) -> Result<(FrontierValidParams, Vec<FrontierGridPoint>), FrontierError> {
    use rayon::prelude::*;
    let combos: Vec<FrontierParams> = kernel_eps
        .iter()
        .flat_map(|&e| cs.iter().map(move |&c| base.clone().kernel_eps(e).c(c)))
        .collect();
    if combos.is_empty() {
        return Err(FrontierError::EmptyGrid);
    }
    let points: Vec<FrontierGridPoint> = combos
        .into_par_iter()
        .map(|p| {
            let p = p.check()?;
            cross_validate(x, specularity, &p, folds, seed)
                .map(|scores| FrontierGridPoint { params: p, scores })
        })
        .collect::<Result<_, _>>()?;
    let best = points
        .iter()
        .max_by(|a, b| {
            (a.scores.balanced_accuracy, a.scores.accuracy)
                .partial_cmp(&(b.scores.balanced_accuracy, b.scores.accuracy))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .map(|p| p.params.clone())
        .ok_or(FrontierError::EmptyGrid)?;
    Ok((best, points))
}

fn labels(spec: &[f64], threshold: f64) -> Vec<bool> {
    spec.iter().map(|s| *s >= threshold).collect()
}
