//! Why a basis could not be fitted or used ([`BasisError`]), or stored arrays not assembled
//! ([`LayoutError`]).

use super::kind::NUM_COORDS;
use brdf_core::Grid;

/// Why a basis could not be trained, or a table not projected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BasisError {
    /// Fewer than [`NUM_COORDS`] components requested.
    #[error("a basis needs at least {NUM_COORDS} components, {0} requested")]
    TooFewComponents(usize),
    /// η is negative or not finite.
    #[error("the Tikhonov η must be finite and ≥ 0, got {0}")]
    BadEta(f64),
    /// Not enough training columns for the requested components.
    #[error(
        "{components} components need at least {needed} training columns (materials × 3), got {got}"
    )]
    TooFewMaterials {
        /// Components requested.
        components: usize,
        /// Columns needed.
        needed: usize,
        /// Columns given.
        got: usize,
    },
    /// Two tables (or a table and the basis) live on different grids.
    #[error("table '{name}' is on grid {got}, expected {expected}")]
    GridMismatch {
        /// Name of the table.
        name: String,
        /// The grid expected.
        expected: Grid,
        /// The table's grid.
        got: Grid,
    },
    /// The training tables share too few valid cells.
    #[error("the training tables share only {0} valid cells")]
    NoCommonValidCells(usize),
    /// The grid is too large for 32-bit cell indices.
    #[error("grid {0} has too many cells")]
    GridTooLarge(Grid),
    /// The table has no valid cell in common with the basis.
    #[error("the table has no valid cell in common with the basis")]
    NothingToProject,
    /// A coefficient list of the wrong length.
    #[error("expected at most {max} coefficient rows, got {got}")]
    WrongCoefficientCount {
        /// Components of the basis.
        max: usize,
        /// Rows given.
        got: usize,
    },
    /// A residual made by another basis.
    #[error("the residual belongs to another basis ({0})")]
    ResidualMismatch(String),
}

/// Why stored arrays do not form a basis.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayoutError {
    /// A length or an index of the arrays disagrees with the metadata (the message says which).
    #[error("{0}")]
    Inconsistent(String),
}
