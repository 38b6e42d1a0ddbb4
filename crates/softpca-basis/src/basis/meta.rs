//! What a basis records about itself beside its arrays: [`BasisMeta`] (the JSON header of a model
//! file), with the median rule, the Gram arithmetic and the sign convention it was fitted with.

use super::kind::BasisKind;
use crate::mapping::CellAngleRule;
use crate::specularity::direction::MostSignificantDirection;
use brdf_core::merl::Grid;
use serde::{Deserialize, Serialize};

/// The per-direction median of an even number of columns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MedianRule {
    /// Mean of the two middle values (numpy's `median`).
    #[default]
    Midpoint,
    /// The lower middle value.
    Lower,
    /// The upper middle value.
    Upper,
}

/// Arithmetic of the Gram matrix `XᵀX`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum GramPrecision {
    /// `f32` products summed over blocks of ≤ 256 rows, block sums accumulated in `f64`.
    #[default]
    F32Blocks,
    /// Everything in `f64` (dgemm); about twice as slow.
    F64,
}

/// How PC signs were fixed (SVD signs are arbitrary).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SignReference {
    /// Each PC's entry of largest magnitude is positive.
    LargestEntryPositive,
    /// Aligned in coefficient (Y) space with Serrano et al.'s published pcL.
    SerranoPcl {
        /// Materials used.
        materials: usize,
        /// Per-PC correlation of our Y with Serrano's Y *before* flipping.
        y_correlation: Vec<f64>,
    },
}

/// Everything about a basis except its big arrays (serialized as the JSON header of a model file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasisMeta {
    /// Full or soft.
    pub kind: BasisKind,
    /// Grid of the training tables.
    pub grid: Grid,
    /// Components kept.
    pub components: usize,
    /// Tikhonov η.
    pub eta: f64,
    /// ε of the log mapping.
    pub log_eps: f64,
    /// Lower clip of the cosine map.
    pub cos_clip_min: f64,
    /// Median definition used.
    pub median_rule: MedianRule,
    /// Cosine-map angles used.
    pub cos_angles: CellAngleRule,
    /// Gram arithmetic used.
    pub gram: GramPrecision,
    /// Training materials, in column order (3 columns each: R, G, B).
    pub materials: Vec<String>,
    /// All eigenvalues of the centred Gram matrix (= squared singular values), descending.
    pub eigenvalues: Vec<f64>,
    /// Sign applied to each kept PC relative to the raw eigenvector (±1).
    pub sign_flips: Vec<i8>,
    /// How the signs were chosen.
    pub sign_reference: SignReference,
    /// The most significant direction (computed on the full basis; copied into the soft one).
    pub most_significant: Option<MostSignificantDirection>,
    /// Specularity threshold (diffuse below).
    pub specularity_threshold: f64,
    /// Number of stored cells.
    pub row_count: usize,
    /// `Q_kᵀQ_k` of each kept PC: the eigenvalue, except for a PC rotated by
    /// [`crate::serrano_coords::align_pc5_subspace`] (its Rayleigh quotient). Projection divides by
    /// `pc_gram_k + η`. Empty in files that predate it (then the eigenvalues are used).
    #[serde(default)]
    pub pc_gram: Vec<f64>,
    /// Weights `w` (over PC5, PC6, …) of a rotated PC5, `Q5' = Σ w_j Q_{5+j}` (unit vector), if any.
    #[serde(default)]
    pub pc5_rotation: Option<Vec<f64>>,
}
