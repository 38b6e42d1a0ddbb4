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

use linfa::prelude::*;
use linfa_svm::Svm;
use ndarray::{Array1, Array2};
use serde::{Deserialize, Serialize};

/// Why a frontier could not be trained.
#[derive(Debug, thiserror::Error)]
pub enum FrontierError {
    /// Inconsistent or degenerate input.
    #[error("frontier input: {0}")]
    Input(String),
    /// A hyperparameter is out of range.
    #[error("frontier parameter: {0}")]
    Parameter(String),
    /// linfa-svm failed.
    #[error("SVM: {0}")]
    Svm(String),
}

/// Hyperparameters of a frontier SVM.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrontierParams {
    /// ε of the Gaussian kernel `exp(−‖x − x'‖²/ε)` (scikit-learn's γ = 1/ε).
    pub kernel_eps: f64,
    /// Box constraint C (of the specular class when balanced).
    pub c: f64,
    /// Scale C per class by n / (2 n_class) (scikit-learn's `class_weight="balanced"`).
    pub balanced: bool,
    /// Specularity threshold of the labels.
    pub threshold: f64,
}

impl Default for FrontierParams {
    /// ε = 0.1, C = 10, balanced, threshold 0.4.
    fn default() -> Self {
        FrontierParams {
            kernel_eps: 0.1,
            c: 10.0,
            balanced: true,
            threshold: softpca_basis::specularity::SPECULARITY_THRESHOLD,
        }
    }
}

impl FrontierParams {
    /// Checks ranges.
    pub fn check(&self) -> Result<(), FrontierError> {
        if !(self.kernel_eps.is_finite() && self.kernel_eps > 0.0) {
            return Err(FrontierError::Parameter(format!(
                "kernel ε must be > 0, got {}",
                self.kernel_eps
            )));
        }
        if !(self.c.is_finite() && self.c > 0.0) {
            return Err(FrontierError::Parameter(format!(
                "C must be > 0, got {}",
                self.c
            )));
        }
        if !self.threshold.is_finite() {
            return Err(FrontierError::Parameter("threshold not finite".into()));
        }
        Ok(())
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
    /// Trains on coordinates `x` (pcL/100) and their specularities.
    pub fn fit(
        x: &[[f64; 5]],
        specularity: &[f64],
        params: &FrontierParams,
    ) -> Result<Frontier, FrontierError> {
        params.check()?;
        if x.len() != specularity.len() {
            return Err(FrontierError::Input(format!(
                "{} points but {} specularities",
                x.len(),
                specularity.len()
            )));
        }
        if x.iter()
            .flatten()
            .chain(specularity)
            .any(|v| !v.is_finite())
        {
            return Err(FrontierError::Input(
                "non-finite coordinate or specularity".into(),
            ));
        }
        let y = labels(specularity, params.threshold);
        let n_spec = y.iter().filter(|b| **b).count();
        if n_spec == 0 || n_spec == y.len() {
            return Err(FrontierError::Input(format!(
                "need both classes: {n_spec} of {} points are specular",
                y.len()
            )));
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
            .fit(&ds)
            .map_err(|e| FrontierError::Svm(e.to_string()))?;
        Ok(Frontier {
            svm,
            params: params.clone(),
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

    /// Hyperparameters.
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
    let t = f.params.threshold;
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
    params: &FrontierParams,
    folds: usize,
    seed: u64,
) -> Result<FrontierScores, FrontierError> {
    use rand::SeedableRng;
    use rand::seq::SliceRandom;
    params.check()?;
    if x.len() != specularity.len() || folds < 2 || folds > x.len() {
        return Err(FrontierError::Input(format!(
            "{folds}-fold cross-validation of {} points / {} specularities",
            x.len(),
            specularity.len()
        )));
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
        let model = Frontier::fit(&xt, &st, params)?;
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
    pub params: FrontierParams,
    /// Their cross-validated scores.
    pub scores: FrontierScores,
}

/// Grid search over kernel ε × C by stratified K-fold balanced accuracy (ties: plain accuracy).
pub fn select(
    x: &[[f64; 5]],
    specularity: &[f64],
    base: &FrontierParams,
    kernel_eps: &[f64],
    cs: &[f64],
    folds: usize,
    seed: u64,
) -> Result<(FrontierParams, Vec<FrontierGridPoint>), FrontierError> {
    use rayon::prelude::*;
    let combos: Vec<FrontierParams> = kernel_eps
        .iter()
        .flat_map(|&e| {
            cs.iter().map(move |&c| FrontierParams {
                kernel_eps: e,
                c,
                ..base.clone()
            })
        })
        .collect();
    if combos.is_empty() {
        return Err(FrontierError::Parameter("empty grid".into()));
    }
    let points: Vec<FrontierGridPoint> = combos
        .into_par_iter()
        .map(|p| {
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
        .ok_or_else(|| FrontierError::Parameter("empty grid".into()))?;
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
        let p = FrontierParams {
            kernel_eps: 0.5,
            c: 10.0,
            ..FrontierParams::default()
        };
        let cv = cross_validate(&x, &s, &p, 10, 3).unwrap();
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
            Err(FrontierError::Input(_))
        ));
        let bad = FrontierParams {
            kernel_eps: 0.0,
            ..FrontierParams::default()
        };
        assert!(Frontier::fit(&x, &[0.0; 20], &bad).is_err());
        assert!(Frontier::fit(&x[..3], &[0.0; 4], &FrontierParams::default()).is_err());
    }
}
