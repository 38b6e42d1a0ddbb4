//! [`ValidationScores`]: how well a network configuration predicts held-out data (stored in the
//! training report, so it exists without the `train` feature).

use serde::{Deserialize, Serialize};

/// Validation scores of one configuration, per output and averaged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValidationScores {
    /// RMSE per output over all pooled held-out predictions.
    #[serde(deserialize_with = "crate::rbf::nan_serde::vec_f64_or_nan")]
    pub rmse: Vec<f64>,
    /// Pearson correlation per output between pooled held-out predictions and targets.
    #[serde(deserialize_with = "crate::rbf::nan_serde::vec_f64_or_nan")]
    pub correlation: Vec<f64>,
    /// Mean of [`ValidationScores::rmse`] over outputs (the selection criterion).
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub mean_rmse: f64,
    /// Mean over outputs and splits of the per-split RMSE (a second convention, slightly lower).
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub mean_split_rmse: f64,
    /// Number of held-out predictions pooled per output.
    pub n_predictions: usize,
}
