//! The frontier between the zone a basis represents well and the rest (paper §5, first bullet):
//! one support vector machine per basis (linfa-svm, Gaussian kernel `exp(−‖x − x'‖²/ε)`) on the
//! 5-D coordinates (pcL/100), labelled by specularity ≥ threshold (0.4): `true` = specular, the
//! full basis' zone; `false` = diffuse, the soft basis' zone.
//!
//! About 92 % of the rated BRDFs are specular, so plain accuracy flatters; [`cross_validate`]
//! reports balanced accuracy (mean of the two per-class recalls) as well, and [`FrontierParams`]
//! weights the classes (C per class inversely proportional to its size by default).
//!
//! ```
//! use softpca_perceptual::frontier::{Frontier, FrontierParams};
//! // Points with x0 > 0 are "specular".
//! let x: Vec<[f64; 5]> = (0..80).map(|i| {
//!     let t = i as f64 / 79.0 * 2.0 - 1.0;
//!     [t, (i % 7) as f64 * 0.1, 0.0, 0.0, 0.0]
//! }).collect();
//! let spec: Vec<f64> = x.iter().map(|p| if p[0] > 0.0 { 1.0 } else { 0.1 }).collect();
//! let f = Frontier::fit(&x, &spec, &FrontierParams::default()).unwrap();
//! assert!(f.is_specular(&[0.8, 0.3, 0.0, 0.0, 0.0]));
//! assert!(!f.is_specular(&[-0.8, 0.3, 0.0, 0.0, 0.0]));
//! ```

pub use linfa::ParamGuard;
use linfa::prelude::*;
pub use linfa::traits::Fit;
use linfa_svm::Svm;
use ndarray::{Array1, Array2};
use serde::{Deserialize, Serialize};

/// Why a frontier could not be trained.
#[derive(Debug, thiserror::Error)]
pub enum FrontierError {
    /// As many specularities as points are needed.
    #[error("frontier input: {points} points but {specularities} specularities")]
    LengthMismatch {
        /// Points.
        points: usize,
        /// Specularities.
        specularities: usize,
    },
    /// A coordinate or a specularity is NaN or infinite.
    #[error("frontier input: non-finite coordinate or specularity")]
    NonFinite,
    /// All points fall on one side of the threshold.
    #[error("frontier input: need both classes: {specular} of {points} points are specular")]
    OneClass {
        /// Points at or above the threshold.
        specular: usize,
        /// Points.
        points: usize,
    },
    /// The cross-validation cannot be run (fewer than 2 folds, more folds than points, or as many
    /// specularities as points missing).
    #[error(
        "frontier input: {folds}-fold cross-validation of {points} points / {specularities} \
         specularities"
    )]
    Folds {
        /// Folds asked for.
        folds: usize,
        /// Points.
        points: usize,
        /// Specularities.
        specularities: usize,
    },
    /// The kernel ε is not a positive finite number.
    #[error("frontier parameter: kernel ε must be > 0, got {0}")]
    KernelEps(f64),
    /// C is not a positive finite number.
    #[error("frontier parameter: C must be > 0, got {0}")]
    C(f64),
    /// The specularity threshold is NaN or infinite.
    #[error("frontier parameter: threshold not finite")]
    Threshold(f64),
    /// [`select`] was given no ε or no C.
    #[error("frontier parameter: empty grid")]
    EmptyGrid,
    /// linfa-svm failed.
    #[error("SVM: {0}")]
    Svm(#[from] linfa_svm::SvmError),
    /// linfa's dataset checks failed.
    #[error("SVM: {0}")]
    Linfa(#[from] linfa::Error),
}

/// Checked hyperparameters of a frontier SVM: what [`FrontierParams`] gives through
/// [`ParamGuard::check`], what [`Fit::fit`] takes and what the reports record. Its fields can be
/// read; outside this crate it is made by checking a [`FrontierParams`] only.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub struct FrontierValidParams {
    /// ε of the Gaussian kernel `exp(−‖x − x'‖²/ε)` (scikit-learn's γ = 1/ε).
    pub kernel_eps: f64,
    /// Box constraint C (of the specular class when balanced).
    pub c: f64,
    /// Scale C per class by n / (2 n_class) (scikit-learn's `class_weight="balanced"`).
    pub balanced: bool,
    /// Specularity threshold of the labels.
    pub threshold: f64,
}

/// Hyperparameters of a frontier SVM, unchecked (linfa's shape, as [`crate::rbf::RbfParams`]):
/// [`FrontierParams`] → [`ParamGuard::check`] → [`FrontierValidParams`] → [`Fit::fit`] →
/// [`Frontier`]. Serialised as the fields of [`FrontierValidParams`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct FrontierParams(FrontierValidParams);

impl Default for FrontierParams {
    /// ε = 0.1, C = 10, balanced, threshold 0.4.
    fn default() -> Self {
        FrontierParams(FrontierValidParams {
            kernel_eps: 0.1,
            c: 10.0,
            balanced: true,
            threshold: softpca_basis::specularity::SPECULARITY_THRESHOLD,
        })
    }
}

impl FrontierParams {
    /// ε of the Gaussian kernel.
    pub fn kernel_eps(mut self, kernel_eps: f64) -> Self {
        self.0.kernel_eps = kernel_eps;
        self
    }
    /// Box constraint C.
    pub fn c(mut self, c: f64) -> Self {
        self.0.c = c;
        self
    }
    /// Class-balanced C.
    pub fn balanced(mut self, balanced: bool) -> Self {
        self.0.balanced = balanced;
        self
    }
    /// Specularity threshold of the labels.
    pub fn threshold(mut self, threshold: f64) -> Self {
        self.0.threshold = threshold;
        self
    }
    /// The values as set (not checked).
    pub fn values(&self) -> &FrontierValidParams {
        &self.0
    }
}

impl From<FrontierValidParams> for FrontierParams {
    fn from(p: FrontierValidParams) -> Self {
        FrontierParams(p)
    }
}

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

/// A trained frontier of one basis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Frontier {
    svm: Svm<f64, bool>,
    params: FrontierParams,
    n_train: usize,
    n_specular: usize,
}

/// Which side of the frontier a point is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Verdict {
    /// Specularity ≥ threshold: the full basis' zone.
    Specular,
    /// Below the threshold: the soft basis' zone.
    Diffuse,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Specular => "specular",
            Verdict::Diffuse => "diffuse",
        })
    }
}

fn labels(spec: &[f64], threshold: f64) -> Vec<bool> {
    spec.iter().map(|s| *s >= threshold).collect()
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
            svm,
            params: FrontierParams(params.clone()),
            n_train: x.len(),
            n_specular: n_spec,
        })
    }

    /// The SVM's decision value at `x` (≥ 0: specular).
    pub fn decision(&self, x: &[f64; 5]) -> f64 {
        let v = ndarray::ArrayView1::from(&x[..]);
        self.svm.weighted_sum(&v) - self.svm.rho
    }

    /// Whether `x` is on the specular side.
    pub fn is_specular(&self, x: &[f64; 5]) -> bool {
        self.decision(x) >= 0.0
    }

    /// The verdict at `x`.
    pub fn verdict(&self, x: &[f64; 5]) -> Verdict {
        if self.is_specular(x) {
            Verdict::Specular
        } else {
            Verdict::Diffuse
        }
    }

    /// Hyperparameters (checked when it was trained; [`FrontierParams::values`] reads them).
    pub fn params(&self) -> &FrontierParams {
        &self.params
    }
    /// Number of support vectors.
    pub fn support_vectors(&self) -> usize {
        self.svm.nsupport()
    }
    /// Training points (and how many were specular).
    pub fn training_size(&self) -> (usize, usize) {
        (self.n_train, self.n_specular)
    }
}

/// Classification scores.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrontierScores {
    /// Fraction correct.
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub accuracy: f64,
    /// Mean of the specular and diffuse recalls.
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub balanced_accuracy: f64,
    /// Recall of the specular class.
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub specular_recall: f64,
    /// Recall of the diffuse class.
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub diffuse_recall: f64,
    /// [[true specular → predicted specular, → diffuse], [true diffuse → specular, → diffuse]].
    pub confusion: [[usize; 2]; 2],
}

impl FrontierScores {
    fn from_pairs(pairs: impl Iterator<Item = (bool, bool)>) -> Self {
        let mut c = [[0usize; 2]; 2];
        for (truth, pred) in pairs {
            c[usize::from(!truth)][usize::from(!pred)] += 1;
        }
        let n = (c[0][0] + c[0][1] + c[1][0] + c[1][1]).max(1) as f64;
        let rec = |r: [usize; 2], k: usize| {
            let t = r[0] + r[1];
            if t == 0 {
                f64::NAN
            } else {
                r[k] as f64 / t as f64
            }
        };
        let sr = rec(c[0], 0);
        let dr = rec(c[1], 1);
        FrontierScores {
            accuracy: (c[0][0] + c[1][1]) as f64 / n,
            balanced_accuracy: 0.5 * (sr + dr),
            specular_recall: sr,
            diffuse_recall: dr,
            confusion: c,
        }
    }
}

/// Scores of a trained frontier on labelled points.
pub fn evaluate(f: &Frontier, x: &[[f64; 5]], specularity: &[f64]) -> FrontierScores {
    let t = f.params.0.threshold;
    FrontierScores::from_pairs(
        x.iter()
            .zip(specularity)
            .map(|(p, s)| (*s >= t, f.is_specular(p))),
    )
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

/// One grid point of [`select`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrontierGridPoint {
    /// Parameters.
    pub params: FrontierValidParams,
    /// Their cross-validated scores.
    pub scores: FrontierScores,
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A ball of "diffuse" points inside a shell of "specular" ones, 10 % diffuse.
    fn data(n: usize, seed: u64) -> (Vec<[f64; 5]>, Vec<f64>) {
        let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(seed);
        let x: Vec<[f64; 5]> = (0..n)
            .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
            .collect();
        let spec = x
            .iter()
            .map(|p| {
                let r2: f64 = p.iter().map(|v| v * v).sum();
                if r2 < 0.45 { 0.1 } else { 1.0 + r2 }
            })
            .collect();
        (x, spec)
    }

    #[test]
    fn learns_an_imbalanced_frontier() {
        let (x, s) = data(400, 1);
        let diffuse = s.iter().filter(|v| **v < 0.4).count();
        assert!(diffuse > 10 && diffuse < 100, "{diffuse}");
        let p = FrontierParams::default().kernel_eps(0.5).c(10.0);
        let cv = cross_validate(&x, &s, p.check_ref().unwrap(), 10, 3).unwrap();
        assert!(cv.accuracy > 0.9, "{cv:?}");
        assert!(cv.balanced_accuracy > 0.85, "{cv:?}");
        let f = Frontier::fit(&x, &s, &p).unwrap();
        assert!(!f.is_specular(&[0.0; 5]));
        assert!(f.is_specular(&[0.9, 0.9, 0.0, 0.0, 0.0]));
        assert_eq!(f.verdict(&[0.0; 5]), Verdict::Diffuse);
    }

    #[test]
    fn serde_round_trip_keeps_decisions() {
        let (x, s) = data(200, 2);
        let f = Frontier::fit(&x, &s, &FrontierParams::default()).unwrap();
        let json = serde_json::to_string(&f).unwrap();
        let back: Frontier = serde_json::from_str(&json).unwrap();
        assert_eq!(back, f);
        let (xt, _) = data(50, 9);
        for p in &xt {
            assert_eq!(back.decision(p), f.decision(p));
        }
    }

    #[test]
    fn one_class_and_bad_params_are_errors() {
        let (x, _) = data(20, 3);
        let all_spec = vec![1.0; 20];
        assert!(matches!(
            Frontier::fit(&x, &all_spec, &FrontierParams::default()),
            Err(FrontierError::OneClass {
                specular: 20,
                points: 20
            })
        ));
        let bad = FrontierParams::default().kernel_eps(0.0);
        assert!(matches!(
            Frontier::fit(&x, &[0.0; 20], &bad),
            Err(FrontierError::KernelEps(0.0))
        ));
        let e = Frontier::fit(&x[..3], &[0.0; 4], &FrontierParams::default()).unwrap_err();
        assert!(matches!(
            e,
            FrontierError::LengthMismatch {
                points: 3,
                specularities: 4
            }
        ));
        assert_eq!(
            e.to_string(),
            "frontier input: 3 points but 4 specularities"
        );
        let mut nan = x.clone();
        nan[2][1] = f64::NAN;
        assert!(matches!(
            Frontier::fit(&nan, &[0.0; 20], &FrontierParams::default()),
            Err(FrontierError::NonFinite)
        ));
        let p = FrontierParams::default().check().unwrap();
        assert!(matches!(
            cross_validate(&x, &[0.0; 20], &p, 21, 0),
            Err(FrontierError::Folds { folds: 21, .. })
        ));
        assert!(matches!(
            select(
                &x,
                &[0.0; 20],
                &FrontierParams::default(),
                &[],
                &[1.0],
                2,
                0
            ),
            Err(FrontierError::EmptyGrid)
        ));
    }

    #[test]
    fn params_are_checked_then_fitted_linfa_style() {
        let e = FrontierParams::default().c(-1.0).check().unwrap_err();
        assert_eq!(e.to_string(), "frontier parameter: C must be > 0, got -1");
        assert!(matches!(
            FrontierParams::default().threshold(f64::NAN).check_ref(),
            Err(FrontierError::Threshold(t)) if t.is_nan()
        ));
        let p = FrontierParams::default().kernel_eps(0.5).balanced(false);
        let v = p.check_ref().unwrap();
        assert_eq!((v.kernel_eps, v.c, v.balanced), (0.5, 10.0, false));
        assert_eq!(p.values(), v);
        // Serialised as the plain fields (the model files' format).
        assert_eq!(
            serde_json::to_string(&p).unwrap(),
            r#"{"kernel_eps":0.5,"c":10.0,"balanced":false,"threshold":0.4}"#
        );
        // The trait path and the slice path train the same SVM.
        let (x, s) = data(150, 4);
        let ds = DatasetBase::new(
            Array2::from_shape_fn((x.len(), 5), |(i, k)| x[i][k]),
            Array1::from(s.clone()),
        );
        let a = v.fit(&ds).unwrap();
        let b = Frontier::fit(&x, &s, &p).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.params(), &p);
        let wide = DatasetBase::new(Array2::zeros((4, 3)), Array1::zeros(4));
        assert!(matches!(v.fit(&wide), Err(FrontierError::Linfa(_))));
    }
}
