//! A PCA basis of log-mapped BRDF tables (data README steps 1–5; paper §3.1).
//!
//! Parameters → checked → fit → model with `project`/`reconstruct`, as linfa does ([`BasisParams`] →
//! [`BasisParams::check`] → [`BasisValidParams::fit`] → [`Basis`]):
//!
//! 1. common valid mask of the training tables;
//! 2. cosine map `c = clip(cos θi·cos θo, 0.01, 1)` multiplied into the data;
//! 3. per-direction median over all training columns (one column per material and channel) and the
//!    log-relative mapping `ln((x·c + ε)/(median + ε))`;
//! 4. per-direction mean subtracted; SVD through the `n_col × n_col` Gram matrix (accumulated in
//!    `f64`, eigen-decomposed with nalgebra); the *scaled* principal components `Q = U·diag(s) = X·V`
//!    are kept for the first `K` components;
//! 5. a table is projected channel by channel with Tikhonov regularisation η:
//!    `α_k = Q_kᵀ·b / (s_k² + η)` (= `diag(s/(s²+η))·Uᵀ·b`), giving a 5 × 3 matrix of
//!    [`Coefficients`]; reconstruction is `x = (exp(offset + Σ α_k Q_k) − ε)/c`, clamped at 0, with
//!    `offset = mean + ln(median + ε)`.
//!
//! # Fitting
//! The data matrix `X` (rows × columns, ≈ 1.1 M × 300 on the MERL grid) is never stored: the fit
//! streams over blocks of 256 rows (`kernels.rs`). Pass 1 gathers a block, takes the
//! medians (exact selection, hinted by the previous row's median), log-maps and centres it and adds
//! its Gram contribution (SYRK micro-kernel: `f32` products summed over the block, accumulated in
//! `f64`) while the block is in L2 cache. After the eigen-decomposition, pass 2 rebuilds each block
//! with the same arithmetic and multiplies it by `V_K` for the scaled PCs.
//!
//! # Layout
//! Only the common valid cells ("rows") are stored, as runs of consecutive MERL cells. Every per-row
//! quantity is an `f32` array of its own (structure of arrays: `Q_0 … Q_{K−1}`, offset, 1/c), so the
//! reconstruction of a run is one element-wise loop over contiguous memory that the compiler
//! vectorises (AVX-512 or AVX2+FMA is selected at run time), spread over cores with rayon.
//!
//! # Files
//! `kind.rs` (which basis, one value per basis, constants), `meta.rs` (what a basis records about
//! itself), `params.rs` and `fit.rs` (parameters and the streamed fit, with the SIMD kernels of
//! `kernels.rs`), `model.rs` (the [`Basis`] type, its layout and small accessors),
//! `coefficients.rs`, `project.rs`, `reconstruct.rs` (with the residual), `error_vs_k.rs`,
//! `error.rs` and `isa.rs` (the instruction set the loops run with). No file imports one that
//! imports it; this file only re-exports.

mod coefficients;
mod error;
mod error_vs_k;
mod fit;
pub(crate) mod isa;
mod kernels;
mod kind;
mod meta;
mod model;
mod params;
mod project;
mod reconstruct;

pub use coefficients::Coefficients;
pub use error::{BasisError, LayoutError};
pub use error_vs_k::error_k_list;
pub use fit::FitStage;
pub use kind::{
    BasisKind, DEFAULT_COMPONENTS, DEFAULT_ETA, NUM_COORDS, ParseBasisKindError, PerBasis,
};
pub use meta::{BasisMeta, GramPrecision, MedianRule, SignReference};
pub use model::{Basis, BasisArrays, ROW_NONE, RowArrays};
#[cfg(feature = "train")]
pub use params::ParamGuard;
pub use params::{BasisParams, BasisValidParams};
pub use reconstruct::{LogResidual, ResidualSpan, residual_channel_value};
