//! What the editor's panels need from the editing method, as a small trait: the sliders, gauge,
//! badge and PCA slice views are written against [`EditBackend`], so they can be driven by the real
//! softpca `EditSession` (once it exists, issue 5) or by [`fake::FakeBackend`] in tests.
//!
//! Coordinates are 5-D points of one basis' space (pcL/100, the input scale of the attribute
//! networks); attribute values are in [0, 1].

pub mod fake;
pub mod real;

use brdf_core::BrdfTable;
pub use softpca::attributes::{ATTRIBUTE_COUNT, Attribute};
use std::sync::Arc;

/// Dimension of both PCA spaces.
pub const DIMS: usize = 5;

/// A point of a 5-D PCA space.
pub type Point = [f64; DIMS];

/// The two PCA bases of the method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum BasisKind {
    /// Serrano's basis over all materials (specular ones represented well).
    Full,
    /// Malpica's soft basis over diffuse materials.
    Soft,
}

impl BasisKind {
    /// Both, in the order the slice views show them (full left, soft right, as Figure 9).
    pub const BOTH: [BasisKind; 2] = [BasisKind::Full, BasisKind::Soft];

    /// Short label.
    pub fn label(self) -> &'static str {
        match self {
            BasisKind::Full => "full PCA",
            BasisKind::Soft => "soft PCA",
        }
    }
}

/// A basis switch that happened during an edit (drawn on the slice views).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchEvent {
    /// Basis left.
    pub from: BasisKind,
    /// Basis entered.
    pub to: BasisKind,
    /// Where the path left `from` (coordinates of `from`).
    pub at_from: Point,
    /// Where it entered `to` (coordinates of `to`).
    pub at_to: Point,
    /// Specularity at the switch.
    pub specularity: f64,
}

/// Result of one edit request.
#[derive(Clone, Debug, PartialEq)]
pub struct EditOutcome {
    /// Attribute values after the edit.
    pub attributes: [f64; ATTRIBUTE_COUNT],
    /// Basis after the edit.
    pub basis: BasisKind,
    /// Whether the basis changed.
    pub switched: bool,
}

/// A convex polytope `{x : normals[i]·x ≤ offsets[i] ∀i}` (a basis' hull as half-spaces).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HalfSpaces {
    /// Outward facet normals.
    pub normals: Vec<Point>,
    /// Offsets `b` of `a·x ≤ b`.
    pub offsets: Vec<f64>,
}

impl HalfSpaces {
    /// `max_i (a_i·x − b_i)`: ≤ 0 inside.
    pub fn max_violation(&self, x: &Point) -> f64 {
        self.normals
            .iter()
            .zip(&self.offsets)
            .map(|(n, b)| n.iter().zip(x).map(|(a, x)| a * x).sum::<f64>() - b)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// The editing method as the UI sees it. One instance edits one loaded material.
pub trait EditBackend: Send {
    /// Human-readable name of the implementation (shown in the status bar).
    fn name(&self) -> &str;
    /// Current attribute values (the continuous ones a user sees, Table 1 order).
    fn attributes(&self) -> [f64; ATTRIBUTE_COUNT];
    /// Attribute values of the material as loaded.
    fn original_attributes(&self) -> [f64; ATTRIBUTE_COUNT];
    /// Move `attribute` to `target` (in [0, 1]), holding the others with weight `hold_others`
    /// (0 = free). Pushes one undo step.
    fn edit(
        &mut self,
        attribute: Attribute,
        target: f64,
        hold_others: f64,
    ) -> Result<EditOutcome, String>;
    /// Undo the last step; false when there is none.
    fn undo(&mut self) -> bool;
    /// Redo an undone step; false when there is none.
    fn redo(&mut self) -> bool;
    /// Whether undo would do something.
    fn can_undo(&self) -> bool;
    /// Whether redo would do something.
    fn can_redo(&self) -> bool;
    /// The current (edited) table.
    fn table(&self) -> Arc<BrdfTable>;
    /// The basis the current point lives in.
    fn active_basis(&self) -> BasisKind;
    /// Specularity of the current point.
    fn specularity(&self) -> f64;
    /// Hysteresis thresholds (switch up to full at `.0`, back down to soft at `.1`).
    fn thresholds(&self) -> (f64, f64);
    /// The current point in `basis`' space (the inactive one is its navigated image).
    fn point(&self, basis: BasisKind) -> Point;
    /// The attribute network of `basis` at `point`.
    fn predict(&self, basis: BasisKind, attribute: Attribute, point: &Point) -> f64;
    /// Whether `point` lies inside `basis`' convex hull of training points.
    fn in_hull(&self, basis: BasisKind, point: &Point) -> bool;
    /// `attribute` of `basis` on the grid `xs × ys` (row-major, row = `ys[i]`) of the plane through
    /// `through` spanned by `axes`: what a slice view shows. `None` (the default) makes the view
    /// call [`EditBackend::predict`] per cell.
    fn predict_plane(
        &self,
        _basis: BasisKind,
        _attribute: Attribute,
        _through: &Point,
        _axes: [usize; 2],
        _xs: &[f64],
        _ys: &[f64],
    ) -> Option<Vec<f64>> {
        None
    }
    /// The same hull as half-spaces, when the backend's hull is a polytope (slice views then
    /// cut it exactly instead of testing every cell). `None` by default.
    fn hull_halfspaces(&self, _basis: BasisKind) -> Option<Arc<HalfSpaces>> {
        None
    }
    /// The range of training coordinates on `axis` of `basis` (slice extents).
    fn axis_range(&self, basis: BasisKind, axis: usize) -> (f64, f64);
    /// The edit path so far in `basis`' space (points in order, including the start).
    fn path(&self, basis: BasisKind) -> Vec<Point>;
    /// Basis switches along the path.
    fn switch_events(&self) -> Vec<SwitchEvent>;
    /// Jump to a picked point of `basis` (one undo step).
    fn jump_to(&mut self, basis: BasisKind, point: Point) -> Result<(), String>;
}

/// Creates a backend for a freshly loaded table (the trained models live inside the factory).
pub trait BackendFactory: Send + Sync {
    /// Name shown in the UI.
    fn name(&self) -> &str;
    /// A session for `table`.
    fn open(&self, table: Arc<BrdfTable>) -> Result<Box<dyn EditBackend>, String>;
}
