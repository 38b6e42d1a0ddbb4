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

mod svm;
#[cfg(test)]
#[cfg(feature = "train")]
mod tests;
#[cfg(feature = "train")]
mod train;

#[cfg(feature = "train")]
pub use linfa::traits::Fit;
use serde::{Deserialize, Serialize};
pub use svm::SvmModel;
#[cfg(feature = "train")]
pub use train::{ParamGuard, cross_validate, select};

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
    #[cfg(feature = "train")]
    #[error("SVM: {0}")]
    Svm(#[from] linfa_svm::SvmError),
    /// linfa's dataset checks failed.
    #[cfg(feature = "train")]
    #[error("SVM: {0}")]
    Linfa(#[from] linfa::Error),
    /// A trained SVM could not be read into [`SvmModel`] (its serialised form changed).
    #[error("SVM: {0}")]
    Model(serde_json::Error),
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

/// A trained frontier of one basis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Frontier {
    svm: SvmModel,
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

impl Frontier {
    /// The SVM's decision value at `x` (≥ 0: specular).
    pub fn decision(&self, x: &[f64; 5]) -> f64 {
        self.svm.decision(x)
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
        self.svm.support_vectors()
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
    pub(crate) fn from_pairs(pairs: impl Iterator<Item = (bool, bool)>) -> Self {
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

/// One grid point of [`select`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrontierGridPoint {
    /// Parameters.
    pub params: FrontierValidParams,
    /// Their cross-validated scores.
    pub scores: FrontierScores,
}
