//! The errors of the editing layer: [`EditError`] and the typed reasons inside it.

use crate::solver::SolverError;
use brdf_core::merl::Grid;
use softpca_basis::basis::BasisKind;
use softpca_perceptual::attributes::Attribute;

/// Errors of the editor.
#[derive(Debug, thiserror::Error)]
pub enum EditError {
    /// A basis problem (grid mismatch, nothing to project…).
    #[error(transparent)]
    Basis(#[from] softpca_basis::basis::BasisError),
    /// The optimiser failed.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// The models lack something the editor needs.
    #[error("models unusable for editing: {0}")]
    Models(#[from] EditModelsError),
    /// A target outside [0, 1] or not finite.
    #[error("target {value} for {attribute} is outside [0, 1]")]
    BadTarget {
        /// The attribute.
        attribute: Attribute,
        /// The value.
        value: f64,
    },
    /// The same attribute twice in one edit.
    #[error("attribute {0} requested twice")]
    Duplicate(Attribute),
    /// A saved session does not belong to this table or these models.
    #[error("saved session does not match: {0}")]
    Mismatch(#[from] SessionMismatch),
}

/// Why a set of models cannot make [`crate::models::EditModels`] (the models an edit runs on).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EditModelsError {
    /// A convex hull not in the 5-D space of the coordinates.
    #[error("hull of dimension {dim}")]
    HullDimension {
        /// Its dimension.
        dim: usize,
    },
    /// A basis with fewer than 5 components.
    #[error("{kind} basis has {components} components")]
    TooFewComponents {
        /// The basis.
        kind: BasisKind,
        /// Its component count.
        components: usize,
    },
    /// A basis trained without the most significant direction.
    #[error("{kind} basis has no most significant direction")]
    NoMostSignificantDirection {
        /// The basis.
        kind: BasisKind,
    },
    /// A basis that does not store the most significant cell.
    #[error("{kind} basis does not store the most significant cell")]
    MostSignificantCellMissing {
        /// The basis.
        kind: BasisKind,
    },
    /// The two bases live on different grids.
    #[error("bases on different grids ({full} and {soft})")]
    GridsDiffer {
        /// The full basis' grid.
        full: Grid,
        /// The soft basis' grid.
        soft: Grid,
    },
}

/// Why a saved session cannot be resumed on a table and models.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SessionMismatch {
    /// Saved by a build with another session format.
    #[error("session format {found} (this build reads {expected})")]
    Format {
        /// The file's format version.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// The history's cursor points outside it.
    #[error("history cursor out of range")]
    HistoryCursor,
    /// Another table.
    #[error("the table is not the one the session was saved on")]
    Table,
    /// Other models.
    #[error("the models differ from the session's")]
    Models,
}
