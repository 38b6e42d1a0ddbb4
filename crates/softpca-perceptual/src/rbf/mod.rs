//! Normalised Gaussian RBF networks with bias, in Serrano et al.'s form (C. McCormick's RBFN code):
//!
//! ```text
//! φk = exp(−βk ‖x − ck‖²),   ψk = φk / Σj φj,   z = Θ0 + Σk Θk ψk,   βk = 1 / (2 σ²)
//! ```
//!
//! A network may have several outputs sharing the centres (the 5 → 5 navigation networks); an
//! attribute network has one. The normalisation is evaluated as a soft-max (the largest exponent is
//! subtracted first), which is the same function but never divides 0 by 0 far from every centre.
//!
//! Training follows linfa's shape: [`RbfParams`] → [`ParamGuard::check`] → [`RbfValidParams`] →
//! [`Fit::fit`] → [`RbfNetwork`]. Centres come from k-means (linfa-clustering, k-means++ init,
//! seeded), the widths from σ, the output weights from ridge-regularised least squares (nalgebra;
//! the bias is not penalised). Model selection: [`select`] runs the paper's protocol (repeated random
//! 95 % / 5 % splits) over a grid of centres × σ × ridge; [`k_fold`] gives a K-fold estimate.
//!
//! ```
//! use softpca_perceptual::rbf::{RbfParams, RbfNetwork};
//! use linfa::prelude::*;
//! use ndarray::Array2;
//! // Learn z = x0 + x1 on a small grid.
//! let x = Array2::from_shape_fn((64, 2), |(i, j)| if j == 0 { (i % 8) as f64 / 7.0 } else { (i / 8) as f64 / 7.0 });
//! let y = Array2::from_shape_fn((64, 1), |(i, _)| x[[i, 0]] + x[[i, 1]]);
//! let net: RbfNetwork = RbfParams::new(12, 0.4).ridge(1e-9).check().unwrap()
//!     .fit(&linfa::DatasetBase::new(x, y)).unwrap();
//! assert!((net.predict_scalar(&[0.5, 0.25]) - 0.75).abs() < 0.02);
//! ```
//!
//! Files: `network.rs` (the network), `fit.rs` (parameters, k-means centres, least squares),
//! `selection.rs` (validation scores, hold-out, K-fold, grid search), `nan_serde.rs`, `error.rs`.

mod error;
#[cfg(feature = "train")]
mod fit;
pub mod nan_serde;
mod network;
mod scores;
#[cfg(feature = "train")]
mod selection;
#[cfg(test)]
#[cfg(feature = "train")]
mod tests;

pub use error::RbfError;
#[cfg(feature = "train")]
pub use fit::{RbfParams, RbfValidParams, kmeans_centres};
#[cfg(feature = "train")]
pub use linfa::ParamGuard;
#[cfg(feature = "train")]
pub use linfa::traits::Fit;
pub use network::{RbfNetwork, beta_from_sigma};
pub use scores::ValidationScores;
#[cfg(feature = "train")]
pub use selection::{
    GridPoint, Selection, SelectionGrid, Split, evaluate, holdout_splits, k_fold, kfold_splits,
    repeated_holdout, select,
};
