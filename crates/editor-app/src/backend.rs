//! What the editor's panels need from the editing method, as a small trait: the sliders, gauge,
//! badge and PCA slice views are written against [`EditBackend`], so they can be driven by the real
//! softpca `EditSession` ([`real::SoftpcaBackend`]) or by [`fake::FakeBackend`] in tests.
//!
//! Coordinates are 5-D points of one basis' space (pcL/100, the input scale of the attribute
//! networks); attribute values are in [0, 1].

pub mod fake;
pub mod real;

use brdf_core::bxdf::Bxdf;
use brdf_core::table::BrdfTable;
use softpca::Attribute;
use softpca::BasisKind;
use softpca_basis::basis::NUM_COORDS;
use softpca_edit::polytope::{Polytope, Vec5};
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;
use std::sync::Arc;

/// A basis switch that happened during an edit (drawn on the slice views).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchEvent {
    /// Basis left.
    pub from: BasisKind,
    /// Basis entered.
    pub to: BasisKind,
    /// Where the path left `from` (coordinates of `from`).
    pub at_from: Vec5,
    /// Where it entered `to` (coordinates of `to`).
    pub at_to: Vec5,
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
    /// The value asked for (the slider's position).
    pub requested: f64,
    /// The value the edit reached.
    pub reached: f64,
    /// Why the edit stopped where it did, as a sentence for the user (`None` when it gave no
    /// reason; the UI only shows it when `reached` falls short of `requested`).
    pub stop_reason: Option<String>,
}

/// What an edit holds besides the attribute it moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Holds {
    /// Weight pulling the other attributes back to their values at the edit's start
    /// (0 = free).
    pub others: f64,
    /// Attributes held firmly (the pin, a lock, beside each slider): an edit moves a pinned
    /// attribute by little, and stops and says so where it could only go on by moving it more.
    pub pins: [bool; ATTRIBUTE_COUNT],
    /// Keep the body colour (lightness and chromaticity of the diffuse part) on edits of
    /// attributes that do not mean a change of it.
    pub body: bool,
    /// Keep the class on highlight edits: a non-metal does not become a metal, nor a metal
    /// stop being one.
    pub class: bool,
}

impl Holds {
    /// The others held with `weight`, nothing pinned, body and class kept (the defaults).
    pub fn others(weight: f64) -> Holds {
        Holds {
            others: weight,
            pins: [false; ATTRIBUTE_COUNT],
            body: true,
            class: true,
        }
    }
}

/// How far (attribute units) an edit may land from the requested value and still count as
/// reached: the slider shows no ghost mark and no reason within it.
pub const REACHED_TOLERANCE: f64 = 0.01;

impl EditOutcome {
    /// Whether the edit stopped short of the requested value (beyond [`REACHED_TOLERANCE`]).
    pub fn stopped_short(&self) -> bool {
        (self.reached - self.requested).abs() > REACHED_TOLERANCE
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
    /// Move `attribute` to `target` (in [0, 1]), holding what `holds` says. Pushes one undo
    /// step.
    fn edit(
        &mut self,
        attribute: Attribute,
        target: f64,
        holds: &Holds,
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
    fn point(&self, basis: BasisKind) -> Vec5;
    /// The attribute network of `basis` at `point`.
    fn predict(&self, basis: BasisKind, attribute: Attribute, point: &Vec5) -> f64;
    /// Whether `point` lies inside `basis`' convex hull of training points.
    fn in_hull(&self, basis: BasisKind, point: &Vec5) -> bool;
    /// `attribute` of `basis` on the grid `xs × ys` (row-major, row = `ys[i]`) of the plane through
    /// `through` spanned by `axes`: what a slice view shows. `None` (the default) makes the view
    /// call [`EditBackend::predict`] per cell.
    fn predict_plane(
        &self,
        _basis: BasisKind,
        _attribute: Attribute,
        _through: &Vec5,
        _axes: [usize; 2],
        _xs: &[f64],
        _ys: &[f64],
    ) -> Option<Vec<f64>> {
        None
    }
    /// The same hull as its `A·x ≤ b`, when the backend's hull is a polytope (slice views then
    /// cut it exactly instead of testing every cell). `None` by default.
    fn hull_polytope(&self, _basis: BasisKind) -> Option<Arc<Polytope>> {
        None
    }
    /// The hull's shadow on the plane of `axes`: its projection along the other axes (the 2-D
    /// convex hull of its vertices' `axes` coordinates, counter-clockwise). Unlike the section
    /// through the current point it never collapses, also when an edit has pushed the point onto
    /// the hull's boundary in the other three dimensions. `None` by default.
    fn hull_shadow(&self, _basis: BasisKind, _axes: [usize; 2]) -> Option<Vec<[f64; 2]>> {
        None
    }
    /// The range of training coordinates on `axis` of `basis` (slice extents).
    fn axis_range(&self, basis: BasisKind, axis: usize) -> (f64, f64);
    /// The edit path so far in `basis`' space (points in order, including the start).
    fn path(&self, basis: BasisKind) -> Vec<Vec5>;
    /// Basis switches along the path.
    fn switch_events(&self) -> Vec<SwitchEvent>;
    /// Jump to a picked point of `basis` (one undo step).
    fn jump_to(&mut self, basis: BasisKind, point: Vec5) -> Result<(), String>;
    /// The current state as the few numbers a renderer needs to evaluate it from the basis
    /// ([`GpuBasis`] + [`EditBackend::residual`]) instead of from [`EditBackend::table`]: the
    /// preview then uploads these per edit, not a table. `None` (the default, and for an
    /// unedited state): use the table.
    fn evaluation(&self) -> Option<BasisEvaluation> {
        None
    }
    /// The per-row data of `basis` for [`EditBackend::evaluation`] (shared by every material).
    fn gpu_basis(&self, _basis: BasisKind) -> Option<Arc<GpuBasis>> {
        None
    }
    /// The loaded material's log residual in `basis`: `3 × rows`, channel-major.
    fn residual(&self, _basis: BasisKind) -> Option<&[f32]> {
        None
    }
    /// The current state's BRDF (1/sr, RGB) for a local-frame direction pair, as
    /// [`BrdfTable::eval`] of [`EditBackend::table`] gives it (nearest cell, 0 where invalid).
    /// Backends with [`EditBackend::evaluation`] answer without building the table.
    fn eval(&self, wo_local: glam::DVec3, wi_local: glam::DVec3) -> [f32; 3] {
        self.table().eval(wo_local, wi_local)
    }
}

/// How the current state's BRDF follows from a basis (softpca's
/// `StateEvaluation::Reconstruction`): on the cells the original holds valid and the basis stores
/// (row `r`), channel `c` = `scale · max((exp(offset[r] + w·res_c[r] + Σ_k a[k][c]·pc_k[r]) − ε)
/// · inv_cos[r], 0)`; invalid elsewhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BasisEvaluation {
    /// The basis the state lives in.
    pub basis: BasisKind,
    /// `a[k][c]`, PC × channel.
    pub coefficients: [[f32; 3]; NUM_COORDS],
    /// `w`, the weight of the original's residual.
    pub residual_weight: f32,
    /// The energy check's uniform scale.
    pub scale: f32,
}

/// One basis laid out for a renderer: [`GpuBasis::ROW_STRIDE`] floats per stored row
/// (`offset, inv_cos, pc0 … pc4, 0`) and the `flat cell → row` map ([`GpuBasis::NO_ROW`] where
/// the basis stores nothing).
#[derive(Clone, Debug, PartialEq)]
pub struct GpuBasis {
    /// Which basis.
    pub kind: BasisKind,
    /// Interleaved rows, `ROW_STRIDE × row_count`.
    pub rows: Vec<f32>,
    /// `flat cell → row` over the grid.
    pub row_of_flat: Vec<u32>,
    /// Stored rows.
    pub row_count: usize,
    /// ε of the log mapping.
    pub eps: f32,
}

impl GpuBasis {
    /// Floats per row in [`GpuBasis::rows`].
    pub const ROW_STRIDE: usize = 8;
    /// Marker of a cell without a row.
    pub const NO_ROW: u32 = u32::MAX;

    /// Lay out a softpca basis.
    pub fn from_basis(kind: BasisKind, basis: &softpca_basis::basis::Basis) -> GpuBasis {
        let a = basis.row_arrays();
        let n = basis.row_count();
        let mut rows = Vec::with_capacity(Self::ROW_STRIDE * n);
        for r in 0..n {
            rows.extend_from_slice(&[
                a.offset[r],
                a.inv_cos[r],
                a.pcs[0][r],
                a.pcs[1][r],
                a.pcs[2][r],
                a.pcs[3][r],
                a.pcs[4][r],
                0.0,
            ]);
        }
        GpuBasis {
            kind,
            rows,
            row_of_flat: basis.row_of_flat(),
            row_count: n,
            eps: softpca_basis::mapping::LOG_EPS as f32,
        }
    }
}

/// Creates a backend for a freshly loaded table (the trained models live inside the factory).
pub trait BackendFactory: Send + Sync {
    /// Name shown in the UI.
    fn name(&self) -> &str;
    /// A session for `table`.
    fn open(&self, table: Arc<BrdfTable>) -> Result<Box<dyn EditBackend>, String>;
}
