//! [`SvmModel`]: a trained frontier SVM as the model file stores it, evaluated by our own code,
//! so a program that only loads models and edits needs no SVM library.
//!
//! The serialised form is linfa-svm's (`Svm<f64, bool>` with serde): the fields a prediction
//! reads (`alpha`, `rho`, `kernel_method`, `sep_hyperplane`) are typed here and every other
//! field is kept as it was read, so files written before and after read the same.

use serde::{Deserialize, Serialize};

/// Kernel of the SVM (linfa-kernel's `KernelMethod`, same serialised form).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum KernelMethod {
    /// `exp(−‖x − x'‖²/ε)`.
    Gaussian(f64),
    /// `x·x'`.
    Linear,
    /// `(x·x' + c)^d`.
    Polynomial(f64, f64),
}

/// The decision function's form (linfa-svm's `SeparatingHyperplane`, same serialised form).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum Hyperplane {
    /// A weight vector (linear kernel).
    Linear(ndarray::Array1<f64>),
    /// The support vectors, one per row, in the order of the non-zero `alpha`.
    WeightedCombination(ndarray::Array2<f64>),
}

/// A trained binary SVM: `decision(x) = Σ_i α_i·K(s_i, x) − ρ` over the support vectors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SvmModel {
    alpha: Vec<f64>,
    rho: f64,
    kernel_method: KernelMethod,
    sep_hyperplane: Hyperplane,
    /// linfa-svm's other fields (solver statistics, the probability coefficients), verbatim.
    #[serde(flatten)]
    rest: serde_json::Map<String, serde_json::Value>,
}

/// linfa-svm's cut-off below which an `alpha` does not make a support vector.
fn is_support(a: f64) -> bool {
    a.abs() > 100.0 * f64::EPSILON
}

impl SvmModel {
    /// From linfa-svm's trained model, through its serialised form.
    #[cfg(feature = "train")]
    pub(crate) fn from_linfa(
        svm: &linfa_svm::Svm<f64, bool>,
    ) -> Result<SvmModel, super::FrontierError> {
        serde_json::to_value(svm)
            .and_then(serde_json::from_value)
            .map_err(super::FrontierError::Model)
    }

    /// The decision value at `x` (≥ 0: the positive class), summed in linfa-svm's order so the
    /// value is the same bit for bit.
    pub fn decision(&self, x: &[f64; 5]) -> f64 {
        let kernel = |s: &[f64]| -> f64 {
            match self.kernel_method {
                KernelMethod::Gaussian(eps) => {
                    let d: f64 = s.iter().zip(x).map(|(a, b)| (a - b) * (a - b)).sum();
                    (-d / eps).exp()
                }
                KernelMethod::Linear => s.iter().zip(x).map(|(a, b)| a * b).sum(),
                KernelMethod::Polynomial(c, d) => {
                    (s.iter().zip(x).map(|(a, b)| a * b).sum::<f64>() + c).powf(d)
                }
            }
        };
        let sum: f64 = match &self.sep_hyperplane {
            Hyperplane::Linear(w) => w.iter().zip(x).map(|(a, b)| a * b).sum(),
            Hyperplane::WeightedCombination(sv) => sv
                .outer_iter()
                .zip(self.alpha.iter().filter(|a| is_support(**a)))
                .map(|(s, a)| match s.as_slice() {
                    Some(s) => kernel(s) * a,
                    None => kernel(&s.to_vec()) * a,
                })
                .sum(),
        };
        sum - self.rho
    }

    /// Number of support vectors.
    pub fn support_vectors(&self) -> usize {
        self.alpha.iter().filter(|a| is_support(**a)).count()
    }
}
