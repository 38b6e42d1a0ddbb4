//! Why a basis could not be fitted or used ([`BasisError`]), or stored arrays not assembled
//! ([`LayoutError`]).

use super::kind::{BasisKind, NUM_COORDS};
use brdf_core::merl::Grid;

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
    /// Two training tables live on different grids.
    #[error("table '{name}' is on grid {got}, expected {expected}")]
    GridMismatch {
        /// Name of the table.
        name: String,
        /// The grid expected.
        expected: Grid,
        /// The table's grid.
        got: Grid,
    },
    /// A table given to a basis (to project, measure or compare) is on another grid.
    #[error("the table is on grid {got}, the {basis} basis on grid {expected}")]
    TableGrid {
        /// The basis.
        basis: BasisKind,
        /// The basis' grid.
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
    /// A residual made by another basis (or for other rows).
    #[error("the residual belongs to another basis ({kind} basis on {grid})")]
    ResidualMismatch {
        /// The basis the residual was made with.
        kind: BasisKind,
        /// The residual's grid.
        grid: Grid,
    },
}

/// Why stored arrays do not form a basis: a length or an index of the arrays disagrees with the
/// metadata.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayoutError {
    /// Fewer than [`NUM_COORDS`] components.
    #[error("{0} components")]
    TooFewComponents(usize),
    /// A per-row array (`cos`, `mean` or `median`) does not have one entry per stored row.
    #[error("array {name} has {len} entries, expected {expected}")]
    RowArrayLength {
        /// The array.
        name: &'static str,
        /// Its entries.
        len: usize,
        /// The stored rows.
        expected: usize,
    },
    /// The scaled PCs are not `K × rows`.
    #[error("pcs has {len} entries, expected {expected}")]
    PcsLength {
        /// Entries given.
        len: usize,
        /// `K × rows`.
        expected: usize,
    },
    /// The training coordinates are not `columns × K`.
    #[error("train_coords has {len} entries, expected {expected}")]
    TrainCoordsLength {
        /// Entries given.
        len: usize,
        /// `3 × materials × K`.
        expected: usize,
    },
    /// Not one sign flip per component.
    #[error("{flips} sign flips for {components} components")]
    SignFlips {
        /// Sign flips given.
        flips: usize,
        /// Components (K).
        components: usize,
    },
    /// Fewer eigenvalues than components, or not one PC norm per component.
    #[error("{eigenvalues} eigenvalues and {pc_norms} PC norms for {components} components")]
    Eigenvalues {
        /// Eigenvalues given.
        eigenvalues: usize,
        /// PC norms (`pc_gram`) given.
        pc_norms: usize,
        /// Components (K).
        components: usize,
    },
    /// A run of cells is empty, overlaps the previous one or leaves the grid.
    #[error("run {flat}+{len} out of order or outside the grid")]
    Run {
        /// Its first flat cell.
        flat: usize,
        /// Its length.
        len: usize,
    },
    /// The runs do not cover one cell per stored row.
    #[error("runs cover {covered} cells, expected {expected}")]
    RunCoverage {
        /// Cells covered.
        covered: usize,
        /// The stored rows.
        expected: usize,
    },
    /// A cosine, median, mean or PC value is not finite, or a cosine ≤ 0 or a median < 0.
    #[error("non-finite or out-of-range values")]
    Values,
}
