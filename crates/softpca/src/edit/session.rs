//! The editing session: original table, active basis, current coefficients, attribute values,
//! undo/redo history, and `edit(attribute, target)`.
//!
//! # Coordinates and the colour rule
//! The optimiser works on `x = pcL/100` of the active basis (what the networks and hulls see). A
//! change of `x_k` is applied to the RGB coefficients of PC `k` as the **same** change in all three
//! channels: `α_k,ch ← α_k,ch + ΔY_k` (the Y row of the sRGB matrix sums to 1, so that is exactly the
//! luminance change `ΔY_k = Y(100·x_k) − Y_k`). The log-mapped table changes by `Σ_k Q_k·ΔY_k` in
//! every channel alike, so the ratio `(x_R·c + ε)/(x_G·c + ε)` — the chromaticity of every cell,
//! up to the ε floor — is untouched by an edit (Serrano's rule keeps a*, b* of each PC instead,
//! which explodes when a PC's L* passes near 0).
//!
//! # The residual beyond 5 PCs
//! The session keeps, per basis, the log-space residual `r_B` of the original beyond its 5-PC
//! projection `o_B`. The displayed table is `recon_B(α) + w·r_B` with
//! `w = exp(−(d/σ)²)`, `d` the RMS log-space distance between the current 5-PC table and the
//! original's 5-PC table in that basis (`d² = Σ_k s_k²/N·Σ_ch (α_k,ch − o_B,k,ch)²/3`, exact because
//! the scaled PCs are orthogonal). No edit: `d = 0`, `w = 1`, the original comes back. Large edits:
//! `w → 0`, the rings and halos the residual would draw around a moved highlight fade out.
//!
//! # Basis switching
//! See [`super::switching`]: the trigger is the exact specularity of each accepted iterate of the
//! displayed table (the single most significant cell, with the faded residual); a crossing is
//! bisected, the point navigated to the other basis and the edit continues there. Navigation is
//! reconstruct-and-reproject of the displayed table, computed in closed form (see [`LinearNav`]:
//! a [`crate::navigation::AffineMap`] plus the residual's term).

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::energy::{AlbedoQuadrature, EnergyFix, energy_fix, enforce_energy};
use super::history::History;
use super::nets::FastNets;
use super::request::EditRequest;
use super::solver::{
    Control, DIM, Objective, Polytope, SolveReport, SolverError, SolverOptions, StopReason, Vec5,
    minimise,
};
use super::switching::{CarriedOffset, Hysteresis, bisect};
use crate::attributes::{ATTRIBUTE_COUNT, Attribute, AttributeNetworks};
use crate::basis::{Basis, BasisKind, Coefficients, LogResidual, NUM_COORDS};
use crate::lab;
use crate::mapping::LOG_EPS;
use crate::navigation::AffineMap;
use crate::specularity;
use brdf_core::BrdfTable;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// Format version of a saved session.
pub const SESSION_FORMAT_VERSION: u32 = 1;

/// An SVM verdict function of a basis: `true` when the point is predicted specular (≥ 0.4).
pub type FrontierFn = Arc<dyn Fn(&Vec5) -> bool + Send + Sync>;

/// Errors of the editor.
#[derive(Debug, thiserror::Error)]
pub enum EditError {
    /// A basis problem (grid mismatch, nothing to project…).
    #[error(transparent)]
    Basis(#[from] crate::basis::BasisError),
    /// The optimiser failed.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// The models lack something the editor needs.
    #[error("models unusable for editing: {0}")]
    Models(String),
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
    Mismatch(String),
}

/// What the editor needs about one basis besides the basis itself.
#[derive(Clone)]
pub struct BasisExtras {
    /// The 14 attribute networks on this basis' pcL/100.
    pub networks: AttributeNetworks,
    /// The convex hull of the training coordinates, `A·x ≤ b`.
    pub hull: Polytope,
    /// The SVM frontier, recorded beside the trigger (never used as one).
    pub frontier: Option<FrontierFn>,
    /// The rated materials' coordinates in this basis (pcL/100; the points the hull spans).
    /// When a target is not reached from the start by local descent, the segments toward these
    /// (inside the hull, which is convex) are searched for it. Empty: no such search.
    pub points: Vec<Vec5>,
}

impl BasisExtras {
    /// From helper types: the networks, a [`ConvexHull`](crate::hull::ConvexHull) (its `A·x ≤ b`)
    /// and an optional SVM [`Frontier`](crate::frontier::Frontier).
    pub fn from_models(
        networks: AttributeNetworks,
        hull: &crate::hull::ConvexHull,
        frontier: Option<crate::frontier::Frontier>,
    ) -> Result<BasisExtras, EditError> {
        if hull.dim() != DIM {
            return Err(EditError::Models(format!(
                "hull of dimension {}",
                hull.dim()
            )));
        }
        let (a, b) = hull.constraints();
        let rows: Vec<Vec5> = a
            .chunks_exact(DIM)
            .map(|r| std::array::from_fn(|i| r[i]))
            .collect();
        let hull = Polytope::new(&rows, b)?;
        let frontier = frontier.map(|f| {
            let f: FrontierFn = Arc::new(move |x: &Vec5| f.is_specular(x));
            f
        });
        Ok(BasisExtras {
            networks,
            hull,
            frontier,
            points: Vec::new(),
        })
    }
}

#[derive(Clone)]
struct BasisData {
    nets: FastNets,
    hull: Polytope,
    frontier: Option<FrontierFn>,
    /// Rated materials' coordinates (see [`BasisExtras::points`]).
    points: Vec<Vec5>,
    /// `s_k² / rows`: squared log-RMS change per unit coefficient change.
    s2n: [f64; NUM_COORDS],
    /// Most significant direction: stored row, offset, PCs, 1/c.
    msd_row: usize,
    msd_off: f64,
    msd_q: [f64; NUM_COORDS],
    msd_inv_c: f64,
}

/// How a state's table is evaluated cell by cell (see [`EditSession::evaluation_of`]): what a
/// renderer needs to show an edit without the table being built (the editor's GPU preview uploads
/// the basis and the residual once and then only these few numbers per edit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StateEvaluation {
    /// No edit in effect: the original table itself.
    Original,
    /// On the cells the original holds valid and `basis` stores (row `r`), channel `c` is
    /// `scale · max((exp(offset[r] + w·res_c[r] + Σ_k a[k][c]·pc_k[r]) − ε)·inv_cos[r], 0)` with
    /// the basis' [`crate::basis::RowArrays`], `res` = [`EditSession::residual`] and ε =
    /// [`crate::mapping::LOG_EPS`]; invalid elsewhere.
    Reconstruction {
        /// The basis the state lives in.
        basis: BasisKind,
        /// `a[k][c]`: the state's coefficients ([`Coefficients::rgb_f32`]).
        coefficients: [[f32; 3]; NUM_COORDS],
        /// `w`: how much of the original's residual is added back (1 = all).
        residual_weight: f32,
        /// The energy check's uniform scale (1 = untouched).
        scale: f32,
    },
}

/// The models an editing session runs on: both bases (shared), their networks, hulls and
/// frontiers, precomputed for the optimiser.
pub struct EditModels {
    full: Arc<Basis>,
    soft: Arc<Basis>,
    data: [BasisData; 2],
    quadrature: AlbedoQuadrature,
    /// The quadrature's distinct cells (sorted) and, per basis, their stored rows
    /// ([`crate::basis::ROW_NONE`] where the basis does not store the cell).
    quad_cells: Vec<u32>,
    quad_rows: [Vec<u32>; 2],
}

#[inline]
fn bi(k: BasisKind) -> usize {
    match k {
        BasisKind::Full => 0,
        BasisKind::Soft => 1,
    }
}

#[inline]
fn other(k: BasisKind) -> BasisKind {
    match k {
        BasisKind::Full => BasisKind::Soft,
        BasisKind::Soft => BasisKind::Full,
    }
}

const Y_ROW: [f64; 3] = lab::RGB_TO_XYZ[1];

fn y_sum() -> f64 {
    Y_ROW[0] + Y_ROW[1] + Y_ROW[2]
}

/// `dY/dL*` at L*.
#[inline]
fn dy_dl(l: f64) -> f64 {
    if l > 903.3 * lab::LAB_T {
        let f = (l + 16.0) / 116.0;
        3.0 * f * f / 116.0
    } else {
        1.0 / 903.3
    }
}

/// `dL*/dY` at Y.
#[inline]
fn dl_dy(y: f64) -> f64 {
    if y > lab::LAB_T {
        116.0 / 3.0 * y.cbrt().powi(-2)
    } else {
        903.3
    }
}

fn basis_data(basis: &Basis, extras: &BasisExtras) -> Result<BasisData, EditError> {
    if basis.components() < NUM_COORDS {
        return Err(EditError::Models(format!(
            "{} basis has {} components",
            basis.kind(),
            basis.components()
        )));
    }
    let msd = basis.meta().most_significant.ok_or_else(|| {
        EditError::Models(format!(
            "{} basis has no most significant direction",
            basis.kind()
        ))
    })?;
    let row = basis.row_of_cell(msd.flat).ok_or_else(|| {
        EditError::Models(format!(
            "{} basis does not store the most significant cell",
            basis.kind()
        ))
    })?;
    let (cos, mean, median) = basis.row_mapping(row);
    let rows = basis.row_count().max(1) as f64;
    let ev = &basis.meta().eigenvalues;
    let s2n = std::array::from_fn(|k| ev.get(k).copied().unwrap_or(0.0) / rows);
    Ok(BasisData {
        nets: FastNets::new(&extras.networks),
        hull: extras.hull.clone(),
        frontier: extras.frontier.clone(),
        points: extras.points.clone(),
        s2n,
        msd_row: row,
        msd_off: mean as f64 + (median as f64 + LOG_EPS).ln(),
        msd_q: std::array::from_fn(|k| basis.pc(k)[row] as f64),
        msd_inv_c: 1.0 / (cos as f64),
    })
}

impl EditModels {
    /// Assemble from both bases and their extras. Fails when a basis lacks the most significant
    /// direction or the two bases live on different grids.
    pub fn new(
        full: Arc<Basis>,
        soft: Arc<Basis>,
        full_extras: &BasisExtras,
        soft_extras: &BasisExtras,
    ) -> Result<EditModels, EditError> {
        if full.grid() != soft.grid() {
            return Err(EditError::Models(format!(
                "bases on different grids ({} and {})",
                full.grid(),
                soft.grid()
            )));
        }
        let data = [
            basis_data(&full, full_extras)?,
            basis_data(&soft, soft_extras)?,
        ];
        let quadrature = AlbedoQuadrature::for_grid(full.grid());
        let quad_cells = quadrature.cells().to_vec();
        let rows_of = |b: &Basis| {
            quad_cells
                .iter()
                .map(|&f| {
                    b.row_of_cell(f as usize)
                        .map_or(crate::basis::ROW_NONE, |r| r as u32)
                })
                .collect::<Vec<u32>>()
        };
        let quad_rows = [rows_of(&full), rows_of(&soft)];
        Ok(EditModels {
            full,
            soft,
            data,
            quadrature,
            quad_cells,
            quad_rows,
        })
    }

    /// From both bases and the perceptual models of the model set (issue 4: networks, SVM
    /// frontiers, hulls).
    pub fn from_perceptual(
        full: Arc<Basis>,
        soft: Arc<Basis>,
        p: &crate::perceptual::PerceptualModels,
    ) -> Result<EditModels, EditError> {
        let points = |kind: BasisKind| -> Vec<Vec5> {
            p.rated
                .iter()
                .filter(|r| r.ratings.is_some())
                .map(|r| r.x(kind))
                .collect()
        };
        let mut fx = BasisExtras::from_models(
            p.attributes.full.clone(),
            &p.hull_full,
            Some(p.frontier_full.clone()),
        )?;
        fx.points = points(BasisKind::Full);
        let mut sx = BasisExtras::from_models(
            p.attributes.soft.clone(),
            &p.hull_soft,
            Some(p.frontier_soft.clone()),
        )?;
        sx.points = points(BasisKind::Soft);
        EditModels::new(full, soft, &fx, &sx)
    }

    /// The basis of a kind.
    pub fn basis(&self, k: BasisKind) -> &Basis {
        match k {
            BasisKind::Full => &self.full,
            BasisKind::Soft => &self.soft,
        }
    }

    /// The hull of a basis.
    pub fn hull(&self, k: BasisKind) -> &Polytope {
        &self.data[bi(k)].hull
    }

    /// All 14 networks of a basis at `x` (raw, not blended).
    pub fn predict(&self, k: BasisKind, x: &Vec5) -> [f64; ATTRIBUTE_COUNT] {
        self.data[bi(k)].nets.predict(x)
    }

    /// The albedo quadrature used for the energy check.
    pub fn quadrature(&self) -> &AlbedoQuadrature {
        &self.quadrature
    }
}

/// How the start basis is chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StartBasis {
    /// The paper's rule: full iff the specularity of the table is ≥ the upper threshold (0.4).
    #[default]
    Auto,
    /// The basis that reconstructs the table with the lower error.
    Fit,
    /// Always full.
    Full,
    /// Always soft.
    Soft,
}

impl std::str::FromStr for StartBasis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "auto" => Ok(StartBasis::Auto),
            "fit" => Ok(StartBasis::Fit),
            "full" => Ok(StartBasis::Full),
            "soft" => Ok(StartBasis::Soft),
            o => Err(format!("unknown start basis `{o}` (auto, fit, full, soft)")),
        }
    }
}

/// Options of a session.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EditOptions {
    /// Weight of keeping the other attributes at their values before the edit (sum of squared
    /// changes). 0 = Serrano's pure objective.
    pub hold_others: f64,
    /// Weight of the pull toward the start point, `λ‖x − x₀‖²` (pcL/100 units).
    pub pull: f64,
    /// Switching thresholds.
    pub hysteresis: Hysteresis,
    /// σ of the residual fade `w = exp(−(d/σ)²)` (log-RMS units).
    pub residual_fade: f64,
    /// The offset carried across a switch is gone once the specularity has moved this factor
    /// away from the switch.
    pub offset_fade_factor: f64,
    /// Most basis switches in one edit.
    pub max_switches: usize,
    /// Stall switching: when a leg ends farther than this (RMS over the targets) from the
    /// targets while its specularity moved toward the active basis' threshold, the navigated
    /// point is tried in the other basis. 0 disables stall switching.
    #[serde(default = "default_stall_gap")]
    pub stall_gap: f64,
    /// A stall switch is taken only if the other basis ends at least this much closer (RMS over
    /// the targets) than the stalled leg, so that noise between the two networks does not switch.
    #[serde(default = "default_stall_gain")]
    pub stall_gain: f64,
    /// A stall switch is tried only where the navigated point lies within this distance
    /// (pcL/100) of the other basis' hull: far outside it that basis' networks extrapolate.
    #[serde(default = "default_stall_hull_tol")]
    pub stall_hull_tol: f64,
    /// A stall switch is tried only within this factor of the other basis' threshold
    /// (soft → full: specularity ≥ down/reach; full → soft: ≤ up·reach).
    #[serde(default = "default_stall_reach")]
    pub stall_reach: f64,
    /// A target counts as reached within this distance (attribute units). The reach phase
    /// minimises the targets' error alone; the hold phase then keeps the reached targets within
    /// this of their values (or stays at the reach phase's point).
    #[serde(default = "default_reach_tolerance")]
    pub reach_tolerance: f64,
    /// Initial penalty weight ρ of the hold phase's augmented Lagrangian (raised tenfold when a
    /// round does not shrink the targets' error fourfold).
    #[serde(default = "default_hold_penalty")]
    pub hold_penalty: f64,
    /// Most augmented-Lagrangian rounds of the hold phase.
    #[serde(default = "default_hold_rounds")]
    pub hold_rounds: usize,
    /// The hold phase stops once every target is within this of its level.
    #[serde(default = "default_hold_tolerance")]
    pub hold_tolerance: f64,
    /// Optimiser settings.
    pub solver: SolverOptions,
    /// Largest allowed directional albedo of a produced table.
    pub energy_limit: f64,
    /// How the start basis is chosen.
    pub start_basis: StartBasis,
}

fn default_reach_tolerance() -> f64 {
    0.005
}

fn default_hold_penalty() -> f64 {
    30.0
}

fn default_hold_rounds() -> usize {
    6
}

fn default_hold_tolerance() -> f64 {
    1e-3
}

fn default_stall_gap() -> f64 {
    0.02
}

fn default_stall_gain() -> f64 {
    0.02
}

fn default_stall_reach() -> f64 {
    5.0
}

fn default_stall_hull_tol() -> f64 {
    0.1
}

impl Default for EditOptions {
    fn default() -> Self {
        EditOptions {
            hold_others: 0.1,
            pull: 0.01,
            hysteresis: Hysteresis::default(),
            residual_fade: 1.0,
            offset_fade_factor: 4.0,
            max_switches: 3,
            stall_gap: default_stall_gap(),
            stall_gain: default_stall_gain(),
            stall_hull_tol: default_stall_hull_tol(),
            stall_reach: default_stall_reach(),
            reach_tolerance: default_reach_tolerance(),
            hold_penalty: default_hold_penalty(),
            hold_rounds: default_hold_rounds(),
            hold_tolerance: default_hold_tolerance(),
            solver: SolverOptions::default(),
            energy_limit: 1.0,
            start_basis: StartBasis::Auto,
        }
    }
}

/// One point of the editing history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EditState {
    /// Active basis.
    pub basis: BasisKind,
    /// Coefficients in the active basis.
    pub coefficients: Coefficients,
    /// Displayed attribute values (blended across the frontier band), `Attribute::ALL` order.
    pub attributes: [f64; ATTRIBUTE_COUNT],
    /// Specularity of the displayed table.
    pub specularity: f64,
    /// Offset carried across the last basis switch (see [`CarriedOffset`]).
    #[serde(default)]
    pub carry: CarriedOffset,
    /// What produced this state (`start`, `glossy=0.8`, …).
    pub label: String,
}

impl EditState {
    /// pcL/100 in the active basis.
    pub fn x(&self) -> Vec5 {
        self.coefficients.pcl().map(|l| l / 100.0)
    }
}

/// One accepted iterate, in both spaces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathPoint {
    /// Basis the iterate was made in.
    pub basis: BasisKind,
    /// pcL/100 in that basis.
    pub x: Vec5,
    /// pcL/100 of the same table in the other basis.
    pub x_other: Vec5,
    /// Specularity of the displayed table.
    pub specularity: f64,
    /// SVM verdict of the active basis (true = specular), when a frontier is loaded.
    pub svm_specular: Option<bool>,
}

/// Why a basis switch happened.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SwitchReason {
    /// The specularity crossed the active basis' hysteresis threshold (paper §5).
    #[default]
    Threshold,
    /// The active basis stalled short of the target while heading for its threshold (its
    /// networks cannot move the attribute further inside its hull), and the same table navigated
    /// to the other basis gets measurably closer to the target there.
    Stall,
}

/// A basis switch during an edit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SwitchEvent {
    /// Why it switched.
    #[serde(default)]
    pub reason: SwitchReason,
    /// From.
    pub from: BasisKind,
    /// To.
    pub to: BasisKind,
    /// Specularity at the crossing (bisected), in the old basis.
    pub specularity: f64,
    /// Specularity right after navigating, in the new basis.
    pub specularity_after: f64,
    /// pcL/100 in the old basis at the crossing.
    pub x_from: Vec5,
    /// pcL/100 in the new basis after navigation.
    pub x_to: Vec5,
    /// Displayed attributes just before and just after.
    pub attributes_before: [f64; ATTRIBUTE_COUNT],
    /// See `attributes_before`.
    pub attributes_after: [f64; ATTRIBUTE_COUNT],
    /// Largest |after − before| over the 14 displayed attributes.
    pub max_jump: f64,
    /// SVM verdicts (true = specular) of the old and the new basis at the crossing.
    pub svm_from: Option<bool>,
    /// See `svm_from`.
    pub svm_to: Option<bool>,
    /// Index into the outcome's path where the switch happened.
    pub path_index: usize,
}

/// Why an edit ended short of a requested value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum ReachLimit {
    /// The nearest reachable value lies on the boundary of the rated materials' hull (in every
    /// basis tried): going further would leave the space of real materials.
    HullBoundary,
    /// Inside the hull the attribute's network has an extremum here: no nearby real material
    /// reads further.
    NetworkRange,
    /// The optimiser ran out of iterations before it got there.
    Iterations,
}

impl ReachLimit {
    /// A plain-words reason.
    pub fn describe(&self) -> &'static str {
        match self {
            ReachLimit::HullBoundary => "the edge of the space of rated real materials",
            ReachLimit::NetworkRange => "no nearby rated material reads further",
            ReachLimit::Iterations => "the optimiser ran out of iterations",
        }
    }
}

/// How far one target of an edit got.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetReach {
    /// The attribute.
    pub attribute: Attribute,
    /// The value asked for.
    pub requested: f64,
    /// The displayed value reached.
    pub reached: f64,
    /// `None` when reached (within [`EditOptions::reach_tolerance`]), else why it stopped short.
    pub limit: Option<ReachLimit>,
    /// The bases the reach phase ran in (the start basis first).
    pub bases_tried: Vec<BasisKind>,
}

impl TargetReach {
    /// Whether the requested value was reached.
    pub fn is_reached(&self) -> bool {
        self.limit.is_none()
    }

    /// One line for a user: `glossy 0.85 asked, 0.78 is the most reachable from here (…)`, or
    /// `glossy 0.85 reached`.
    pub fn sentence(&self) -> String {
        let name = self.attribute.key();
        match self.limit {
            None => format!("{name} {:.2} reached", self.requested),
            Some(l) => {
                let bases = if self.bases_tried.len() > 1 {
                    "both bases"
                } else {
                    match self.bases_tried.first() {
                        Some(BasisKind::Full) => "the full basis",
                        _ => "the soft basis",
                    }
                };
                format!(
                    "{name} {:.2} asked, {:.2} is the most reachable from here ({}; tried {bases})",
                    self.requested,
                    self.reached,
                    l.describe()
                )
            }
        }
    }
}

/// What one edit did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EditOutcome {
    /// Resolved absolute targets.
    pub targets: Vec<(Attribute, f64)>,
    /// Per target: requested, reached and, when short, why.
    #[serde(default)]
    pub reach: Vec<TargetReach>,
    /// Displayed attributes before.
    pub before: [f64; ATTRIBUTE_COUNT],
    /// Displayed attributes after.
    pub after: [f64; ATTRIBUTE_COUNT],
    /// Largest |change| of an attribute that was not a target.
    pub max_drift_others: f64,
    /// Mean |change| of the attributes that were not targets.
    pub mean_drift_others: f64,
    /// Bases visited, in order.
    pub basis_path: Vec<BasisKind>,
    /// Accepted iterates (the first is the start).
    pub path: Vec<PathPoint>,
    /// Switch events.
    pub switches: Vec<SwitchEvent>,
    /// L-BFGS iterations over all legs.
    pub iterations: u64,
    /// Objective evaluations over all legs.
    pub evaluations: usize,
    /// Why the last leg stopped.
    pub stop: StopReason,
    /// Iterates where the SVM verdict disagreed with the exact specularity class.
    pub svm_disagreements: usize,
    /// Wall time of the optimisation (no table reconstruction), milliseconds.
    pub elapsed_ms: f64,
    /// The resulting state.
    pub state: EditState,
}

/// Per-basis data of the original table.
#[derive(Clone, Debug)]
struct Anchor {
    origin: Coefficients,
    residual: LogResidual,
    res_msd: [f64; 3],
    error: f64,
    /// The basis rows and residual at the albedo quadrature's cells, gathered for the
    /// table-free energy check of [`EditSession::evaluation_of`].
    quad: QuadSubset,
}

/// A basis' per-row arrays and one material's residual at the quadrature cells the original
/// holds valid and the basis stores (structure of arrays, so the check streams like the
/// reconstruction does).
#[derive(Clone, Debug)]
struct QuadSubset {
    /// Index into the quadrature's cells.
    at: Vec<u32>,
    off: Vec<f32>,
    inv_cos: Vec<f32>,
    pcs: [Vec<f32>; NUM_COORDS],
    res: [Vec<f32>; 3],
}

impl QuadSubset {
    fn gather(
        basis: &Basis,
        residual: &LogResidual,
        original: &BrdfTable,
        rows: &[u32],
        cells: &[u32],
    ) -> Self {
        let arrays = basis.row_arrays();
        let n = basis.row_count();
        let mut q = QuadSubset {
            at: Vec::new(),
            off: Vec::new(),
            inv_cos: Vec::new(),
            pcs: std::array::from_fn(|_| Vec::new()),
            res: std::array::from_fn(|_| Vec::new()),
        };
        for (i, (&r, &f)) in rows.iter().zip(cells).enumerate() {
            if r == crate::basis::ROW_NONE || original.cell_rgb(f as usize).is_none() {
                continue;
            }
            let r = r as usize;
            q.at.push(i as u32);
            q.off.push(arrays.offset[r]);
            q.inv_cos.push(arrays.inv_cos[r]);
            for k in 0..NUM_COORDS {
                q.pcs[k].push(arrays.pcs[k][r]);
            }
            for c in 0..3 {
                q.res[c].push(residual.values[c * n + r]);
            }
        }
        q
    }

    /// Values at every quadrature cell (−1 where invalid), with the arithmetic of
    /// [`Basis::value_with_residual_at_row`] (the same bits).
    fn values(&self, a: &[[f32; 3]; NUM_COORDS], w: f32, cells: usize) -> Vec<[f32; 3]> {
        const CHUNK: usize = 16 * 1024;
        let n = self.at.len();
        let mut per_channel = [vec![0f32; n], vec![0f32; n], vec![0f32; n]];
        // (channel, chunk) tasks; each is a straight loop the compiler vectorises.
        let mut tasks = Vec::new();
        for (ch, v) in per_channel.iter_mut().enumerate() {
            for (c, out) in v.chunks_mut(CHUNK).enumerate() {
                tasks.push((ch, c * CHUNK, out));
            }
        }
        tasks.into_par_iter().for_each(|(ch, lo, out)| {
            let len = out.len();
            let off = &self.off[lo..lo + len];
            let ic = &self.inv_cos[lo..lo + len];
            let res = &self.res[ch][lo..lo + len];
            let [q0, q1, q2, q3, q4] = std::array::from_fn(|k| &self.pcs[k][lo..lo + len]);
            let a_ch = a.map(|ak| ak[ch]);
            for j in 0..len {
                let q = [q0[j], q1[j], q2[j], q3[j], q4[j]];
                out[j] = crate::basis::residual_channel_value(off[j], w, res[j], &a_ch, &q, ic[j]);
            }
        });
        let mut out = vec![[-1.0f32; 3]; cells];
        let vals = (0..n).map(|j| [per_channel[0][j], per_channel[1][j], per_channel[2][j]]);
        for (&i, v) in self.at.iter().zip(vals) {
            out[i as usize] = v;
        }
        out
    }
}

/// Reconstruct-and-reproject from basis A to B in closed form. With the log mapping shared by both
/// bases, `ln(x·c + ε)` of A's displayed table is `off_A + Σ Q_A α + w·r_A`, and B's projection is
/// linear in it: `α_B = G⁻¹ Q_Bᵀ(off_A − off_B + Q_A α + w·r_A)` over the cells both bases store and
/// the original holds valid, `G = Q_BᵀQ_B + ηI` (exactly `Basis::project`'s masked solve). The only
/// thing left out is the clamp at 0 of cells A reconstructs below zero.
///
/// That is [`AffineMap`]'s `α_B = A·α + t` (here computed exactly on this table's valid cells
/// instead of measured by probes over all cells, `probe` = 0) plus the residual term `w·ρ`.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearNav {
    /// `A = G⁻¹ Q_BᵀQ_A` and `t = G⁻¹ Q_Bᵀ(off_A − off_B)` (the same in every channel).
    pub map: AffineMap,
    /// `G⁻¹ Q_Bᵀ r_A` per channel, `[k][ch]`.
    pub rho: [[f64; 3]; NUM_COORDS],
}

impl LinearNav {
    fn build(a: &Basis, b: &Basis, original: &BrdfTable, res_a: &LogResidual) -> LinearNav {
        let n = a.grid().cell_count();
        let mut row_a = vec![u32::MAX; n];
        for (r, f) in a.row_cells().enumerate() {
            row_a[f] = r as u32;
        }
        let cells_b: Vec<usize> = b.row_cells().collect();
        let rows_a = a.row_count();
        let off = |basis: &Basis, r: usize| {
            let (_, mean, median) = basis.row_mapping(r);
            mean as f64 + (median as f64 + LOG_EPS).ln()
        };
        type Acc = ([[f64; 5]; 5], [[f64; 5]; 5], [f64; 5], [[f64; 3]; 5]);
        let zero: Acc = ([[0.0; 5]; 5], [[0.0; 5]; 5], [0.0; 5], [[0.0; 3]; 5]);
        let (g, mq, tv, rv) = crate::ordered::ordered_reduce(
            cells_b.par_chunks(8192).enumerate().map(|(ci, chunk)| {
                let mut acc = zero;
                for (i, &f) in chunk.iter().enumerate() {
                    let rb = ci * 8192 + i;
                    let ra = row_a[f];
                    if ra == u32::MAX || !original.is_valid(f) {
                        continue;
                    }
                    let ra = ra as usize;
                    let qb: [f64; 5] = std::array::from_fn(|k| b.pc(k)[rb] as f64);
                    let qa: [f64; 5] = std::array::from_fn(|k| a.pc(k)[ra] as f64);
                    let d_off = off(a, ra) - off(b, rb);
                    let res: [f64; 3] =
                        std::array::from_fn(|ch| res_a.values[ch * rows_a + ra] as f64);
                    for k in 0..5 {
                        for j in 0..5 {
                            acc.0[k][j] += qb[k] * qb[j];
                            acc.1[k][j] += qb[k] * qa[j];
                        }
                        acc.2[k] += qb[k] * d_off;
                        for ch in 0..3 {
                            acc.3[k][ch] += qb[k] * res[ch];
                        }
                    }
                }
                acc
            }),
            zero,
            |mut x, y| {
                for k in 0..5 {
                    for j in 0..5 {
                        x.0[k][j] += y.0[k][j];
                        x.1[k][j] += y.1[k][j];
                    }
                    x.2[k] += y.2[k];
                    for ch in 0..3 {
                        x.3[k][ch] += y.3[k][ch];
                    }
                }
                x
            },
        );
        let eta = b.meta().eta;
        let mut gm = nalgebra::Matrix5::<f64>::zeros();
        for k in 0..5 {
            for j in 0..5 {
                gm[(k, j)] = g[k][j] + if k == j { eta } else { 0.0 };
            }
        }
        let ginv = gm
            .try_inverse()
            .unwrap_or_else(|| nalgebra::Matrix5::identity() * (1.0 / eta.max(1e-12)));
        let mut m = [[0.0; 5]; 5];
        let mut t = [0.0; 5];
        let mut rho = [[0.0; 3]; 5];
        for k in 0..5 {
            for l in 0..5 {
                let gi = ginv[(k, l)];
                for j in 0..5 {
                    m[k][j] += gi * mq[l][j];
                }
                t[k] += gi * tv[l];
                for ch in 0..3 {
                    rho[k][ch] += gi * rv[l][ch];
                }
            }
        }
        LinearNav {
            map: AffineMap {
                from: a.kind(),
                to: b.kind(),
                a: m,
                t: t.map(|v| [v; 3]),
                probe: 0.0,
            },
            rho,
        }
    }

    /// `α_B` for A's coefficients `alpha` and residual weight `w`.
    pub fn apply(&self, alpha: &[[f64; 3]; NUM_COORDS], w: f64) -> [[f64; 3]; NUM_COORDS] {
        let mut out = self.map.apply_rgb(alpha);
        for k in 0..NUM_COORDS {
            for ch in 0..3 {
                out[k][ch] += w * self.rho[k][ch];
            }
        }
        out
    }
}

/// How the start basis was chosen, with the numbers behind both rules.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartInfo {
    /// Rule used.
    pub rule: StartBasis,
    /// Basis chosen.
    pub basis: BasisKind,
    /// Specularity of the original table.
    pub specularity: f64,
    /// What the paper's rule picks.
    pub paper_rule: BasisKind,
    /// What the reconstruction-error rule picks.
    pub fit_rule: BasisKind,
    /// Reconstruction error (cosine-weighted log RMS) in full and soft.
    pub error_full: f64,
    /// See `error_full`.
    pub error_soft: f64,
}

/// A saved session: everything but the table and the models, which are checked by digest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedSession {
    /// [`SESSION_FORMAT_VERSION`].
    pub version: u32,
    /// Digest of the original table's values.
    pub table_digest: u64,
    /// Digest of the models (both bases' eigenvalues and materials).
    pub models_digest: u64,
    /// Options.
    pub options: EditOptions,
    /// The history with its cursor.
    pub history: History<EditState>,
}

/// An editing session on one material.
pub struct EditSession {
    models: Arc<EditModels>,
    original: Arc<BrdfTable>,
    anchors: [Anchor; 2],
    /// `nav[bi(from)]`: from → other.
    nav: [LinearNav; 2],
    options: EditOptions,
    history: History<EditState>,
    start: StartInfo,
}

/// Everything evaluated at one point of a leg.
struct Point {
    alpha: [[f64; 3]; NUM_COORDS],
    /// ∂α_k,ch/∂x_k (same for all channels).
    g: [f64; NUM_COORDS],
    w: f64,
    dw: Vec5,
    spec: f64,
    dspec: Vec5,
}

/// One leg of an edit: the optimisation in one basis.
struct Leg<'a> {
    s: &'a EditSession,
    basis: BasisKind,
    base: [[f64; 3]; NUM_COORDS],
    base_y: [f64; NUM_COORDS],
    targets: &'a [(usize, f64)],
    hold: Option<&'a [f64; ATTRIBUTE_COUNT]>,
    is_target: [bool; ATTRIBUTE_COUNT],
    x0: Vec5,
    carry: CarriedOffset,
    goal: Goal,
}

/// What a leg minimises: first the targets alone (reach), then, on the targets' level set, the
/// drift of the other attributes and the distance from the start (hold).
#[derive(Clone, Debug, PartialEq)]
enum Goal {
    /// `Σ_targets (v_a − t_a)² + λ_r‖x − x₀‖²` with a tiny `λ_r` (conditioning only): the
    /// target is never traded against anything.
    Reach,
    /// The augmented Lagrangian of `min w_h·Σ_others (v_a − h_a)² + λ‖x − x₀‖²` subject to
    /// `v_a = t_a` for every target: `… + Σ_targets (μ_a·c_a + ρ/2·c_a²)`, `c_a = v_a − t_a`.
    Hold {
        /// Multiplier estimates μ, one per target (the order of `targets`).
        multipliers: Vec<f64>,
        /// Penalty weight ρ.
        rho: f64,
    },
}

/// Weight of the pull toward the start during the reach phase: small enough never to hold the
/// target back measurably (the pull's share of the gradient is ~1e-5 of the target's), large
/// enough to make the flat directions of the objective well-posed.
const REACH_PULL: f64 = 1e-5;

/// The reach phase ends once every target is within this fraction of the reach tolerance.
const REACHED_FRACTION: f64 = 0.2;

/// Stopping tolerances of the hold phase's runs (objective decrease per iteration, gradient).
const HOLD_TOL_COST: f64 = 1e-7;
const HOLD_TOL_GRAD: f64 = 1e-5;

/// A point within this of a facet (pcL/100) lies on the hull's boundary.
const ON_FACET: f64 = 1e-4;

/// How many of the nearest rated materials that read closer to the targets the segment search
/// tries ([`EditSession::segment_reach`]).
const SEGMENT_CANDIDATES: usize = 8;
/// Samples along each segment before the bisection.
const SEGMENT_SAMPLES: usize = 24;
/// A rated material is a candidate only if it reads at least this much closer (RMS).
const SEGMENT_MIN_GAIN: f64 = 1e-3;

impl Leg<'_> {
    fn point(&self, x: &Vec5) -> Point {
        let ys = y_sum();
        let mut alpha = self.base;
        let mut g = [0.0; NUM_COORDS];
        for k in 0..NUM_COORDS {
            let l = 100.0 * x[k];
            let dy = (lab::y_from_l_star(l) - self.base_y[k]) / ys;
            for ch in 0..3 {
                alpha[k][ch] += dy;
            }
            g[k] = 100.0 * dy_dl(l) / ys;
        }
        let a = &self.s.anchors[bi(self.basis)];
        let d = &self.s.models.data[bi(self.basis)];
        let o = a.origin.rgb();
        let sigma2 = self.s.options.residual_fade.max(1e-12).powi(2);
        let mut d2 = 0.0;
        let mut dd2 = [0.0; NUM_COORDS];
        for k in 0..NUM_COORDS {
            let mut sdiff = 0.0;
            for ch in 0..3 {
                let e = alpha[k][ch] - o[k][ch];
                d2 += d.s2n[k] * e * e / 3.0;
                sdiff += e;
            }
            dd2[k] = d.s2n[k] * 2.0 / 3.0 * sdiff * g[k];
        }
        let w = (-d2 / sigma2).exp();
        let dw = dd2.map(|v| -w * v / sigma2);
        let mut spec = 0.0;
        let mut dspec = [0.0; NUM_COORDS];
        for ch in 0..3 {
            let mut m = d.msd_off + w * a.res_msd[ch];
            for k in 0..NUM_COORDS {
                m += d.msd_q[k] * alpha[k][ch];
            }
            let e = m.min(80.0).exp();
            let v = (e - LOG_EPS) * d.msd_inv_c;
            if v > 0.0 {
                spec += v / 3.0;
                for k in 0..NUM_COORDS {
                    dspec[k] += e * d.msd_inv_c / 3.0 * (d.msd_q[k] * g[k] + a.res_msd[ch] * dw[k]);
                }
            }
        }
        Point {
            alpha,
            g,
            w,
            dw,
            spec,
            dspec,
        }
    }

    /// pcL/100 in the other basis and its Jacobian `∂y/∂x`.
    fn other(
        &self,
        p: &Point,
    ) -> (
        Vec5,
        [[f64; NUM_COORDS]; NUM_COORDS],
        [[f64; 3]; NUM_COORDS],
    ) {
        let nav = &self.s.nav[bi(self.basis)];
        let ab = nav.apply(&p.alpha, p.w);
        let mut y = [0.0; NUM_COORDS];
        let mut jac = [[0.0; NUM_COORDS]; NUM_COORDS];
        let ys = y_sum();
        for k in 0..NUM_COORDS {
            let yb = Y_ROW[0] * ab[k][0] + Y_ROW[1] * ab[k][1] + Y_ROW[2] * ab[k][2];
            y[k] = lab::l_star_from_y(yb) / 100.0;
            let s = dl_dy(yb) / 100.0;
            let rho_y =
                Y_ROW[0] * nav.rho[k][0] + Y_ROW[1] * nav.rho[k][1] + Y_ROW[2] * nav.rho[k][2];
            for j in 0..NUM_COORDS {
                jac[k][j] = s * (nav.map.a[k][j] * p.g[j] * ys + rho_y * p.dw[j]);
            }
        }
        (y, jac, ab)
    }

    /// Displayed attributes for the attributes in `want` (0 for the others): the active basis'
    /// networks plus the offset carried across the last switch (faded with specularity).
    fn displayed(
        &self,
        x: &Vec5,
        p: &Point,
        want: &[bool; ATTRIBUTE_COUNT],
    ) -> [f64; ATTRIBUTE_COUNT] {
        let (fw, _) = self
            .carry
            .fade(self.basis, p.spec, self.s.options.offset_fade_factor);
        let mut out = self.s.models.data[bi(self.basis)].nets.values(x, want);
        for a in 0..ATTRIBUTE_COUNT {
            if want[a] {
                out[a] += fw * self.carry.offset[a];
            }
        }
        out
    }

    fn want(&self) -> [bool; ATTRIBUTE_COUNT] {
        if self.hold.is_some() && self.goal != Goal::Reach {
            [true; ATTRIBUTE_COUNT]
        } else {
            self.is_target
        }
    }

    /// The same leg minimising `goal` toward the levels `targets` (same start, basis, carry).
    fn with_goal<'b>(&'b self, goal: Goal, targets: &'b [(usize, f64)]) -> Leg<'b> {
        Leg {
            s: self.s,
            basis: self.basis,
            base: self.base,
            base_y: self.base_y,
            targets,
            hold: self.hold,
            is_target: self.is_target,
            x0: self.x0,
            carry: self.carry,
            goal,
        }
    }

    fn coefficients(&self, x: &Vec5) -> Coefficients {
        Coefficients::from_rgb(self.point(x).alpha)
    }
}

impl Objective for Leg<'_> {
    /// The leg's [`Goal`] over the displayed values `v_a = z_a(x) + fade(spec(x))·offset_a`; its
    /// gradient is `Σ_a c_a ∇v_a + 2λ(x − x₀)` with `c_a = ∂f/∂v_a` (`2(v_a − t_a)` when
    /// reaching; `μ_a + ρ·c_a` for a target and `2w_h(v_a − h_a)` for the others when holding),
    /// which the networks sum in one pass.
    fn eval(&self, x: &Vec5, grad: &mut Vec5) -> f64 {
        let p = self.point(x);
        let want = self.want();
        let (fw, dfw) = self
            .carry
            .fade(self.basis, p.spec, self.s.options.offset_fade_factor);
        let off = &self.carry.offset;
        let wh = self.s.options.hold_others;
        let mut f = 0.0;
        // Σ_a c_a·offset_a: the carried offset's share of the gradient, along ∇spec.
        let mut c_off = 0.0;
        let (_, g) = self.s.models.data[bi(self.basis)]
            .nets
            .eval_weighted(x, &want, |z| {
                let mut c = [0.0; ATTRIBUTE_COUNT];
                let hold = match &self.goal {
                    Goal::Reach => {
                        for &(a, t) in self.targets {
                            let e = z[a] + fw * off[a] - t;
                            f += e * e;
                            c[a] = 2.0 * e;
                        }
                        None
                    }
                    Goal::Hold { multipliers, rho } => {
                        for (&(a, t), &mu) in self.targets.iter().zip(multipliers) {
                            let e = z[a] + fw * off[a] - t;
                            f += mu * e + 0.5 * rho * e * e;
                            c[a] = mu + rho * e;
                        }
                        self.hold
                    }
                };
                if let Some(h) = hold {
                    for a in 0..ATTRIBUTE_COUNT {
                        if self.is_target[a] {
                            continue;
                        }
                        let e = z[a] + fw * off[a] - h[a];
                        f += wh * e * e;
                        c[a] = 2.0 * wh * e;
                    }
                }
                for a in 0..ATTRIBUTE_COUNT {
                    c_off += c[a] * off[a];
                }
                c
            });
        *grad = g;
        if c_off != 0.0 && dfw != 0.0 {
            for j in 0..DIM {
                grad[j] += c_off * dfw * p.dspec[j];
            }
        }
        let lam = match self.goal {
            Goal::Reach => REACH_PULL,
            Goal::Hold { .. } => self.s.options.pull,
        };
        for j in 0..DIM {
            let e = x[j] - self.x0[j];
            f += lam * e * e;
            grad[j] += 2.0 * lam * e;
        }
        f
    }
}

fn digest_f32(values: &[f32]) -> u64 {
    // FNV-1a over the bits.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

impl EditSession {
    /// Open a session on `original` with `options` (the start basis by `options.start_basis`).
    pub fn new(
        models: Arc<EditModels>,
        original: Arc<BrdfTable>,
        options: EditOptions,
    ) -> Result<EditSession, EditError> {
        let mut anchors = Vec::with_capacity(2);
        for kind in [BasisKind::Full, BasisKind::Soft] {
            let basis = models.basis(kind);
            let origin = basis.project(&original)?;
            let residual = basis.log_residual(&original, &origin)?;
            let row = models.data[bi(kind)].msd_row;
            let rows = basis.row_count();
            let res_msd = std::array::from_fn(|ch| residual.values[ch * rows + row] as f64);
            let error = basis.log_rms_error(&original, &basis.reconstruct(&origin))?;
            let quad = QuadSubset::gather(
                basis,
                &residual,
                &original,
                &models.quad_rows[bi(kind)],
                &models.quad_cells,
            );
            anchors.push(Anchor {
                origin,
                residual,
                res_msd,
                error,
                quad,
            });
        }
        let anchors: [Anchor; 2] = match anchors.try_into() {
            Ok(a) => a,
            Err(_) => return Err(EditError::Models("internal: anchors".into())),
        };
        let nav = [
            LinearNav::build(&models.full, &models.soft, &original, &anchors[0].residual),
            LinearNav::build(&models.soft, &models.full, &original, &anchors[1].residual),
        ];
        let spec = models
            .full
            .meta()
            .most_significant
            .and_then(|m| specularity::specularity(&original, &m).ok())
            .unwrap_or(0.0);
        let paper_rule = options.hysteresis.start_basis(spec);
        let fit_rule = if anchors[0].error <= anchors[1].error {
            BasisKind::Full
        } else {
            BasisKind::Soft
        };
        let basis = match options.start_basis {
            StartBasis::Auto => paper_rule,
            StartBasis::Fit => fit_rule,
            StartBasis::Full => BasisKind::Full,
            StartBasis::Soft => BasisKind::Soft,
        };
        let start = StartInfo {
            rule: options.start_basis,
            basis,
            specularity: spec,
            paper_rule,
            fit_rule,
            error_full: anchors[0].error,
            error_soft: anchors[1].error,
        };
        let mut s = EditSession {
            models,
            original,
            anchors,
            nav,
            options,
            history: History::new(EditState {
                basis,
                coefficients: Coefficients::from_rgb([[0.0; 3]; NUM_COORDS]),
                attributes: [0.0; ATTRIBUTE_COUNT],
                specularity: spec,
                carry: CarriedOffset::default(),
                label: "start".into(),
            }),
            start,
        };
        let init = s.state_at(
            basis,
            *s.anchors[bi(basis)].origin.rgb(),
            CarriedOffset::default(),
            "start",
        );
        s.history = History::new(init);
        Ok(s)
    }

    /// The state for coefficients `alpha` in `basis` (attributes and specularity evaluated).
    fn state_at(
        &self,
        basis: BasisKind,
        alpha: [[f64; 3]; NUM_COORDS],
        carry: CarriedOffset,
        label: &str,
    ) -> EditState {
        let c = Coefficients::from_rgb(alpha);
        let leg = self.leg(basis, &c, carry, &[], None);
        let x = leg.x0;
        let p = leg.point(&x);
        let attributes = leg.displayed(&x, &p, &[true; ATTRIBUTE_COUNT]);
        EditState {
            basis,
            coefficients: c,
            attributes,
            specularity: p.spec,
            carry,
            label: label.to_string(),
        }
    }

    fn leg<'a>(
        &'a self,
        basis: BasisKind,
        c: &Coefficients,
        carry: CarriedOffset,
        targets: &'a [(usize, f64)],
        hold: Option<&'a [f64; ATTRIBUTE_COUNT]>,
    ) -> Leg<'a> {
        let mut is_target = [false; ATTRIBUTE_COUNT];
        for &(a, _) in targets {
            is_target[a] = true;
        }
        Leg {
            s: self,
            basis,
            base: *c.rgb(),
            base_y: c.y(),
            targets,
            hold,
            is_target,
            x0: c.pcl().map(|l| l / 100.0),
            carry,
            goal: Goal::Reach,
        }
    }

    /// The models.
    pub fn models(&self) -> &Arc<EditModels> {
        &self.models
    }

    /// The original table.
    pub fn original(&self) -> &BrdfTable {
        &self.original
    }

    /// Options.
    pub fn options(&self) -> &EditOptions {
        &self.options
    }

    /// Change options (hold weight, thresholds…); takes effect on the next edit.
    pub fn set_options(&mut self, options: EditOptions) {
        self.options = options;
    }

    /// How the start basis was chosen.
    pub fn start_info(&self) -> &StartInfo {
        &self.start
    }

    /// The current state.
    pub fn current(&self) -> &EditState {
        self.history.current()
    }

    /// The history.
    pub fn history(&self) -> &History<EditState> {
        &self.history
    }

    /// Displayed attribute values now.
    pub fn attributes(&self) -> [f64; ATTRIBUTE_COUNT] {
        self.current().attributes
    }

    /// Active basis now.
    pub fn basis(&self) -> BasisKind {
        self.current().basis
    }

    /// Undo; false at the start.
    pub fn undo(&mut self) -> bool {
        self.history.undo().is_some()
    }

    /// Redo; false at the newest state.
    pub fn redo(&mut self) -> bool {
        self.history.redo().is_some()
    }

    /// Set one attribute to `target` from the current state and record the result.
    pub fn edit(&mut self, attribute: Attribute, target: f64) -> Result<EditOutcome, EditError> {
        self.edit_many(&[(attribute, target)])
    }

    /// Parsed requests (`glossy=0.8`, `metallic=-0.2`) applied together from the current state.
    pub fn edit_requests(&mut self, requests: &[EditRequest]) -> Result<EditOutcome, EditError> {
        let cur = self.attributes();
        let t: Vec<(Attribute, f64)> = requests
            .iter()
            .map(|r| (r.attribute, r.resolve(&cur)))
            .collect();
        self.edit_many(&t)
    }

    /// Several attributes at once (one joint objective) from the current state; recorded.
    pub fn edit_many(&mut self, targets: &[(Attribute, f64)]) -> Result<EditOutcome, EditError> {
        let from = self.current().clone();
        let out = self.preview_from(&from, targets)?;
        self.apply(&out);
        Ok(out)
    }

    /// Record an outcome computed by [`EditSession::preview_from`] as the new current state.
    pub fn apply(&mut self, outcome: &EditOutcome) {
        self.history.push(outcome.state.clone());
    }

    /// Compute an edit from any state without recording it (a slider drag previews from the state
    /// at the start of the drag on every frame, then [`EditSession::apply`]s the last outcome).
    pub fn preview_from(
        &self,
        from: &EditState,
        targets: &[(Attribute, f64)],
    ) -> Result<EditOutcome, EditError> {
        let t0 = Instant::now();
        let mut tg: Vec<(usize, f64)> = Vec::with_capacity(targets.len());
        for &(a, v) in targets {
            if !(0.0..=1.0).contains(&v) {
                return Err(EditError::BadTarget {
                    attribute: a,
                    value: v,
                });
            }
            if tg.iter().any(|(i, _)| *i == a.index()) {
                return Err(EditError::Duplicate(a));
            }
            tg.push((a.index(), v));
        }
        let before = from.attributes;
        let hold = (self.options.hold_others > 0.0).then_some(&before);
        let hyst = self.options.hysteresis;
        let mut basis = from.basis;
        let mut coeffs = from.coefficients;
        let mut carry = from.carry;
        let mut path: Vec<PathPoint> = Vec::new();
        let mut switches: Vec<SwitchEvent> = Vec::new();
        let mut basis_path = vec![basis];
        let mut iterations = 0u64;
        let mut evaluations = 0usize;
        let mut svm_disagreements = 0usize;
        let mut stall_tried = false;
        let mut tried = vec![basis];
        let tol = self.options.reach_tolerance;
        // Phase 1, reach: legs minimising the targets' error alone, switching basis where the
        // specularity crosses the active threshold (paper §5) or where the active basis ends
        // short and the other basis, entered through navigation, gets measurably closer.
        let (x_reach, x_leg_start, reach_stop) = 'legs: loop {
            let leg = self.leg(basis, &coeffs, carry, &tg, hold);
            let x_start = leg.x0;
            let hull = self.models.data[bi(basis)]
                .hull
                .relaxed_to_contain(&x_start);
            let can_switch = switches.len() < self.options.max_switches;
            let eff = carry.effective(&hyst, basis);
            let crossing = |prev: &Vec5, cur: &Vec5| {
                can_switch
                    && eff
                        .crossing(basis, leg.point(prev).spec, leg.point(cur).spec)
                        .is_some()
            };
            // The reach phase is done once the targets are reached (well inside the tolerance):
            // sliding along their level set is the hold phase's job.
            let mut monitor = |prev: &Vec5, cur: &Vec5| {
                if crossing(prev, cur) {
                    Control::Stop
                } else if Self::target_gap(&leg, cur, &tg) <= REACHED_FRACTION * tol
                    && hull.max_violation(cur) <= ON_FACET
                {
                    Control::Done
                } else {
                    Control::Continue
                }
            };
            let mut x_from = x_start;
            let mut segment_tried = false;
            let (x_end, gap, reason) = loop {
                let report: SolveReport =
                    minimise(&leg, &hull, x_from, &self.options.solver, &mut monitor)?;
                iterations += report.iterations;
                evaluations += report.evaluations;
                let upto = match report.last_step {
                    Some(_) => report.path.len().saturating_sub(1),
                    None => report.path.len(),
                };
                // The first point of a refinement run is the segment point already recorded.
                let skip = usize::from(x_from != x_start);
                for x in report.path[..upto].iter().skip(skip) {
                    self.record(&leg, x, &mut path, &mut svm_disagreements);
                }
                if let (Some((prev, cur)), StopReason::Monitor) = (report.last_step, report.reason)
                {
                    let (ev, after) = self.threshold_switch(
                        &leg,
                        &eff,
                        &prev,
                        &cur,
                        &mut path,
                        &mut svm_disagreements,
                    );
                    switches.push(ev);
                    basis = after.basis;
                    coeffs = after.coefficients;
                    carry = after.carry;
                    basis_path.push(basis);
                    continue 'legs;
                }
                let x_end = report.x;
                if report.path.last() != Some(&x_end) {
                    self.record(&leg, &x_end, &mut path, &mut svm_disagreements);
                }
                let gap = Self::target_gap(&leg, &x_end, &tg);
                if gap > tol && !segment_tried {
                    segment_tried = true;
                    if let Some(xs) = self.segment_reach(&leg, &x_end, &tg) {
                        // The move along the segment is a step of the edit like any other.
                        if crossing(&x_end, &xs) {
                            let (ev, after) = self.threshold_switch(
                                &leg,
                                &eff,
                                &x_end,
                                &xs,
                                &mut path,
                                &mut svm_disagreements,
                            );
                            switches.push(ev);
                            basis = after.basis;
                            coeffs = after.coefficients;
                            carry = after.carry;
                            basis_path.push(basis);
                            continue 'legs;
                        }
                        self.record(&leg, &xs, &mut path, &mut svm_disagreements);
                        x_from = xs;
                        continue;
                    }
                }
                break (x_end, gap, report.reason);
            };
            if gap > tol && can_switch && !stall_tried {
                stall_tried = true;
                tried.push(other(basis));
                if let Some((mut ev, after_state)) =
                    self.reach_switch(&leg, &x_end, gap, &tg, hold, path.len() - 1)
                {
                    ev.path_index = path.len() - 1;
                    switches.push(ev);
                    basis = after_state.basis;
                    coeffs = after_state.coefficients;
                    carry = after_state.carry;
                    basis_path.push(basis);
                    continue;
                }
            }
            break (x_end, x_start, reason);
        };
        // Phase 2, hold: on the level set the reach phase found (the targets where reached,
        // else the nearest reachable values), keep the other attributes and the start.
        let leg = self.leg(basis, &coeffs, carry, &tg, hold);
        let reach_leg_values = leg.displayed(&x_reach, &leg.point(&x_reach), &leg.is_target);
        let level: Vec<(usize, f64)> = tg
            .iter()
            .map(|&(a, t)| {
                let v = reach_leg_values[a];
                (a, if (v - t).abs() <= tol { t } else { v })
            })
            .collect();
        let (x_final, stop) = if hold.is_some() || self.options.pull > 0.0 {
            let hull = self.models.data[bi(basis)]
                .hull
                .relaxed_to_contain(&x_leg_start);
            let (x_hold, hold_stop, it, ev) = self.hold_phase(&leg, &hull, x_reach, &level)?;
            if std::env::var_os("SOFTPCA_EDIT_TRACE").is_some() {
                eprintln!(
                    "TRACE reach it {iterations} ev {evaluations} stop {reach_stop:?} | hold it {it} ev {ev} stop {hold_stop:?}"
                );
            }
            iterations += it;
            evaluations += ev;
            // Reach first: the hold may never cost the targets more than the tolerance.
            let g_reach = Self::target_gap(&leg, &x_reach, &tg);
            let g_hold = Self::target_gap(&leg, &x_hold, &tg);
            if g_hold <= g_reach.max(tol) + 1e-9 {
                if x_hold != x_reach {
                    self.record(&leg, &x_hold, &mut path, &mut svm_disagreements);
                }
                (x_hold, hold_stop.unwrap_or(reach_stop))
            } else {
                (x_reach, reach_stop)
            }
        } else {
            (x_reach, reach_stop)
        };
        coeffs = leg.coefficients(&x_final);
        let on_boundary = self.models.data[bi(basis)]
            .hull
            .relaxed_to_contain(&x_leg_start)
            .max_violation(&x_reach)
            > -ON_FACET;
        let label = targets
            .iter()
            .map(|(a, v)| format!("{}={v:.3}", a.key()))
            .collect::<Vec<_>>()
            .join(",");
        let state = self.state_at(basis, *coeffs.rgb(), carry, &label);
        let after = state.attributes;
        let (mut max_d, mut sum_d, mut n_d) = (0.0f64, 0.0, 0usize);
        for a in 0..ATTRIBUTE_COUNT {
            if tg.iter().any(|(i, _)| *i == a) {
                continue;
            }
            let d = (after[a] - before[a]).abs();
            max_d = max_d.max(d);
            sum_d += d;
            n_d += 1;
        }
        let reach = tg
            .iter()
            .map(|&(a, t)| {
                let reached = after[a];
                let limit = if (reached - t).abs() <= tol {
                    None
                } else if reach_stop == StopReason::MaxIters {
                    Some(ReachLimit::Iterations)
                } else if on_boundary {
                    Some(ReachLimit::HullBoundary)
                } else {
                    Some(ReachLimit::NetworkRange)
                };
                TargetReach {
                    attribute: Attribute::ALL[a],
                    requested: t,
                    reached,
                    limit,
                    bases_tried: tried.clone(),
                }
            })
            .collect();
        Ok(EditOutcome {
            targets: targets.to_vec(),
            reach,
            before,
            after,
            max_drift_others: max_d,
            mean_drift_others: if n_d > 0 { sum_d / n_d as f64 } else { 0.0 },
            basis_path,
            path,
            switches,
            iterations,
            evaluations,
            stop,
            svm_disagreements,
            elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
            state,
        })
    }

    /// The specularity crossed the effective threshold between `prev` and `cur` of `leg`:
    /// bisect the crossing on the segment, record it and switch there.
    fn threshold_switch(
        &self,
        leg: &Leg<'_>,
        eff: &Hysteresis,
        prev: &Vec5,
        cur: &Vec5,
        path: &mut Vec<PathPoint>,
        svm_disagreements: &mut usize,
    ) -> (SwitchEvent, EditState) {
        let level = eff.threshold(leg.basis);
        let lerp = |t: f64| -> Vec5 { std::array::from_fn(|i| prev[i] + t * (cur[i] - prev[i])) };
        let t = bisect(|t| leg.point(&lerp(t)).spec, level, 1e-9, 60);
        let xc = lerp(t);
        self.record(leg, &xc, path, svm_disagreements);
        self.switch_at(leg, &xc, SwitchReason::Threshold, path.len() - 1)
    }

    /// When local descent from `x_end` stalls short of the targets (a local extremum of the
    /// networks, or a hull vertex that is extreme locally but not globally), search the segments
    /// from `x_end` toward the rated materials of this basis that read closer to the targets:
    /// they lie in the hull, which is convex, so every point of such a segment does too, and by
    /// continuity a segment toward a material beyond the target crosses it. Of the
    /// [`SEGMENT_CANDIDATES`] nearest such materials, returns the segment point closest to the
    /// targets (ties: nearest to `x_end`), refined by bisection for a single target; `None` when
    /// no rated material reads closer.
    fn segment_reach(&self, leg: &Leg<'_>, x_end: &Vec5, tg: &[(usize, f64)]) -> Option<Vec5> {
        let points = &self.models.data[bi(leg.basis)].points;
        if points.is_empty() || tg.is_empty() {
            return None;
        }
        let gap_end = Self::target_gap(leg, x_end, tg);
        let d2 = |p: &Vec5| -> f64 { (0..DIM).map(|i| (p[i] - x_end[i]).powi(2)).sum() };
        let mut cands: Vec<(f64, &Vec5)> = points
            .iter()
            .filter(|p| Self::target_gap(leg, p, tg) < gap_end - SEGMENT_MIN_GAIN)
            .map(|p| (d2(p), p))
            .collect();
        cands.sort_by(|a, b| a.0.total_cmp(&b.0));
        let lerp = |p: &Vec5, t: f64| -> Vec5 {
            std::array::from_fn(|i| x_end[i] + t * (p[i] - x_end[i]))
        };
        let tol = self.options.reach_tolerance;
        let mut best: Option<(f64, f64, Vec5)> = None;
        for (_, p) in cands.into_iter().take(SEGMENT_CANDIDATES) {
            // March along the segment; stop at the first sample that reaches.
            let mut prev_t = 0.0;
            let mut found = None;
            let mut best_here = (gap_end, 0.0);
            for i in 1..=SEGMENT_SAMPLES {
                let t = i as f64 / SEGMENT_SAMPLES as f64;
                let g = Self::target_gap(leg, &lerp(p, t), tg);
                if g <= tol {
                    found = Some((prev_t, t));
                    break;
                }
                if g < best_here.0 {
                    best_here = (g, t);
                }
                prev_t = t;
            }
            let (gap, t) = match found {
                Some((lo, hi)) if tg.len() == 1 => {
                    // The first crossing of the single target on [lo, hi].
                    let (a, target) = tg[0];
                    let v = |t: f64| {
                        let x = lerp(p, t);
                        leg.displayed(&x, &leg.point(&x), &leg.is_target)[a] - target
                    };
                    let s0 = v(lo).signum();
                    let (mut lo, mut hi) = (lo, hi);
                    for _ in 0..50 {
                        let mid = 0.5 * (lo + hi);
                        if v(mid).signum() == s0 {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    (Self::target_gap(leg, &lerp(p, hi), tg), hi)
                }
                Some((_, hi)) => (Self::target_gap(leg, &lerp(p, hi), tg), hi),
                None => best_here,
            };
            if t == 0.0 {
                continue;
            }
            let x = lerp(p, t);
            let dist = d2(&x);
            let better = match &best {
                None => true,
                Some((bg, bd, _)) => {
                    let (g, bg) = (gap.max(tol), bg.max(tol));
                    g < bg - 1e-12 || (g <= bg + 1e-12 && dist < *bd)
                }
            };
            if better {
                best = Some((gap, dist, x));
            }
        }
        best.map(|(_, _, x)| x)
    }

    /// Record an accepted iterate of `leg` (both spaces, specularity, SVM verdict).
    fn record(
        &self,
        leg: &Leg<'_>,
        x: &Vec5,
        path: &mut Vec<PathPoint>,
        svm_disagreements: &mut usize,
    ) {
        let p = leg.point(x);
        let (y, _, _) = leg.other(&p);
        let svm = self.models.data[bi(leg.basis)]
            .frontier
            .as_ref()
            .map(|f| f(x));
        if let Some(v) = svm
            && v != (p.spec >= self.options.hysteresis.up)
        {
            *svm_disagreements += 1;
        }
        path.push(PathPoint {
            basis: leg.basis,
            x: *x,
            x_other: y,
            specularity: p.spec,
            svm_specular: svm,
        });
    }

    /// Phase 2 of an edit: from `x` on the targets' level set, minimise the hold and the pull
    /// subject to `v_a = level_a` by an augmented Lagrangian (multipliers updated after each
    /// L-BFGS run, the penalty raised tenfold when a run does not shrink the constraint error
    /// fourfold). Returns the point, the last run's stop reason, iterations and evaluations.
    fn hold_phase(
        &self,
        leg: &Leg<'_>,
        hull: &Polytope,
        x: Vec5,
        level: &[(usize, f64)],
    ) -> Result<(Vec5, Option<StopReason>, u64, usize), EditError> {
        let o = &self.options;
        // The hold trades attribute drifts of ~0.01–0.1 against each other: a decrease of the
        // objective below HOLD_TOL_COST per iteration changes no attribute visibly.
        let solver = SolverOptions {
            tol_cost: o.solver.tol_cost.max(HOLD_TOL_COST),
            tol_grad: o.solver.tol_grad.max(HOLD_TOL_GRAD),
            ..o.solver
        };
        let mut multipliers = vec![0.0; level.len()];
        let mut rho = o.hold_penalty.max(1e-6);
        let mut x = x;
        let mut stop = None;
        let (mut iterations, mut evaluations) = (0u64, 0usize);
        let violation = |leg: &Leg<'_>, x: &Vec5| -> Vec<f64> {
            let v = leg.displayed(x, &leg.point(x), &leg.is_target);
            level.iter().map(|&(a, t)| v[a] - t).collect()
        };
        let mut c = violation(leg, &x);
        let norm = |c: &[f64]| c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for _ in 0..o.hold_rounds.max(1) {
            let run = leg.with_goal(
                Goal::Hold {
                    multipliers: multipliers.clone(),
                    rho,
                },
                level,
            );
            let rep = minimise(&run, hull, x, &solver, &mut super::solver::NoMonitor)?;
            iterations += rep.iterations;
            evaluations += rep.evaluations;
            stop = Some(rep.reason);
            let before = norm(&c);
            x = rep.x;
            c = violation(leg, &x);
            for (m, ci) in multipliers.iter_mut().zip(&c) {
                *m += rho * ci;
            }
            let after = norm(&c);
            if after <= o.hold_tolerance {
                break;
            }
            if after > 0.25 * before {
                rho *= 10.0;
            }
        }
        Ok((x, stop, iterations, evaluations))
    }

    /// Navigate the point `xc` of `leg` to the other basis and build the switch event and the
    /// state there, with the offset that keeps the displayed attributes continuous.
    fn switch_at(
        &self,
        leg: &Leg<'_>,
        xc: &Vec5,
        reason: SwitchReason,
        path_index: usize,
    ) -> (SwitchEvent, EditState) {
        let basis = leg.basis;
        let p = leg.point(xc);
        let before_sw = leg.displayed(xc, &p, &[true; ATTRIBUTE_COUNT]);
        let (y, _, ab) = leg.other(&p);
        let to = other(basis);
        // Raw prediction in the new basis, then the offset that makes the displayed value
        // continuous, anchored at the new basis' own specularity.
        let raw = self.state_at(to, ab, CarriedOffset::default(), "");
        let mut offset = [0.0; ATTRIBUTE_COUNT];
        for a in 0..ATTRIBUTE_COUNT {
            offset[a] = before_sw[a] - raw.attributes[a];
        }
        let anchor = raw.specularity.max(1e-12);
        let h = &self.options.hysteresis;
        let return_level = match (reason, to) {
            (SwitchReason::Threshold, _) => None,
            (SwitchReason::Stall, BasisKind::Full) => Some(anchor * h.down / h.up),
            (SwitchReason::Stall, BasisKind::Soft) => Some(anchor * h.up / h.down),
        };
        let new_carry = CarriedOffset {
            offset,
            anchor,
            return_level,
        };
        let after_state = self.state_at(to, ab, new_carry, "");
        let after_sw = after_state.attributes;
        let max_jump = before_sw
            .iter()
            .zip(&after_sw)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let ev = SwitchEvent {
            reason,
            from: basis,
            to,
            specularity: p.spec,
            specularity_after: after_state.specularity,
            x_from: *xc,
            x_to: y,
            attributes_before: before_sw,
            attributes_after: after_sw,
            max_jump,
            svm_from: self.models.data[bi(basis)].frontier.as_ref().map(|f| f(xc)),
            svm_to: self.models.data[bi(to)].frontier.as_ref().map(|f| f(&y)),
            path_index,
        };
        (ev, after_state)
    }

    /// RMS distance of the displayed targets from their values at `x` of `leg`.
    fn target_gap(leg: &Leg<'_>, x: &Vec5, tg: &[(usize, f64)]) -> f64 {
        if tg.is_empty() {
            return 0.0;
        }
        let p = leg.point(x);
        let v = leg.displayed(x, &p, &leg.is_target);
        let ss: f64 = tg.iter().map(|&(a, t)| (v[a] - t).powi(2)).sum();
        (ss / tg.len() as f64).sqrt()
    }

    /// The reach switch (see [`SwitchReason::Stall`]): the leg ended at `x_end`, `gap` (RMS over
    /// the targets) short of them. Navigate that point to the other basis and run the reach phase
    /// there; switch when it ends at least `stall_gain` closer, whatever the specularity did,
    /// unless the navigated point lies farther than `stall_hull_tol` outside that basis' hull
    /// (there its networks extrapolate).
    fn reach_switch(
        &self,
        leg: &Leg<'_>,
        x_end: &Vec5,
        gap: f64,
        tg: &[(usize, f64)],
        hold: Option<&[f64; ATTRIBUTE_COUNT]>,
        path_index: usize,
    ) -> Option<(SwitchEvent, EditState)> {
        let o = &self.options;
        if o.stall_gap <= 0.0 || tg.is_empty() || gap <= o.stall_gap {
            return None;
        }
        let (ev, after_state) = self.switch_at(leg, x_end, SwitchReason::Stall, path_index);
        let to = after_state.basis;
        if self.models.data[bi(to)].hull.max_violation(&ev.x_to) > o.stall_hull_tol {
            return None;
        }
        let trial = self.leg(to, &after_state.coefficients, after_state.carry, tg, hold);
        let hull = self.models.data[bi(to)].hull.relaxed_to_contain(&trial.x0);
        let local = |from: Vec5| {
            minimise(
                &trial,
                &hull,
                from,
                &o.solver,
                &mut super::solver::NoMonitor,
            )
            .ok()
            .map(|r| r.x)
        };
        let mut x = local(trial.x0)?;
        let mut gap_other = Self::target_gap(&trial, &x, tg);
        if gap_other > o.reach_tolerance
            && let Some(xs) = self.segment_reach(&trial, &x, tg)
        {
            x = local(xs)?;
            gap_other = gap_other.min(Self::target_gap(&trial, &x, tg));
        }
        (gap_other + o.stall_gain <= gap).then_some((ev, after_state))
    }

    /// Residual weight of a state (1 = full residual, i.e. no edit).
    pub fn residual_weight(&self, state: &EditState) -> f64 {
        let leg = self.leg(state.basis, &state.coefficients, state.carry, &[], None);
        leg.point(&leg.x0).w
    }

    /// Whether `state` is the session's starting point (no edit in effect).
    pub fn is_original(&self, state: &EditState) -> bool {
        let init = self.history.initial();
        state.basis == init.basis && state.coefficients.rgb() == init.coefficients.rgb()
    }

    /// How to evaluate `state`'s table cell by cell without building it (see
    /// [`StateEvaluation`]); the energy check runs on the quadrature's cells only. Agrees with
    /// [`EditSession::table_of`] bit for bit where the table is valid (same arithmetic, same scale).
    pub fn evaluation_of(&self, state: &EditState) -> StateEvaluation {
        if self.is_original(state) {
            return StateEvaluation::Original;
        }
        let b = bi(state.basis);
        let coefficients = state.coefficients.rgb_f32();
        let residual_weight = self.residual_weight(state) as f32;
        let values = self.anchors[b].quad.values(
            &coefficients,
            residual_weight,
            self.models.quad_cells.len(),
        );
        let report = self.models.quadrature.albedo_of_cells(&values);
        let fix = energy_fix(Some(&report), self.options.energy_limit);
        StateEvaluation::Reconstruction {
            basis: state.basis,
            coefficients,
            residual_weight,
            scale: fix.scale as f32,
        }
    }

    /// One cell of a state's table through its [`StateEvaluation`] (`None`: invalid there):
    /// what [`EditSession::table_of`] holds at `flat`, without building the table.
    pub fn value_at(&self, evaluation: &StateEvaluation, flat: usize) -> Option<[f32; 3]> {
        let rgb = self.original.cell_rgb(flat)?;
        match *evaluation {
            StateEvaluation::Original => Some(rgb),
            StateEvaluation::Reconstruction {
                basis,
                coefficients,
                residual_weight,
                scale,
            } => {
                let b = self.models.basis(basis);
                let r = b.row_of_cell(flat)?;
                let v = b.value_with_residual_at_row(
                    r,
                    &coefficients,
                    &self.anchors[bi(basis)].residual,
                    residual_weight,
                );
                Some(if scale == 1.0 {
                    v
                } else {
                    v.map(|c| c * scale)
                })
            }
        }
    }

    /// The log-space residual of the original in a basis (what an edit adds back, faded; see
    /// [`StateEvaluation`]).
    pub fn residual(&self, basis: BasisKind) -> &LogResidual {
        &self.anchors[bi(basis)].residual
    }

    /// The table of the current state (see [`EditSession::table_of`]).
    pub fn table(&self) -> (BrdfTable, EnergyFix) {
        self.table_of(self.current())
    }

    /// The table of a state: the original itself when no edit is in effect; otherwise the active
    /// basis' reconstruction plus the faded residual, scaled uniformly if its directional albedo
    /// exceeds the limit. Never NaN, never negative except −1 on invalid cells.
    pub fn table_of(&self, state: &EditState) -> (BrdfTable, EnergyFix) {
        if self.is_original(state) {
            return (
                (*self.original).clone(),
                EnergyFix {
                    max_albedo_before: f64::NAN,
                    scale: 1.0,
                },
            );
        }
        let w = self.residual_weight(state);
        let basis = self.models.basis(state.basis);
        let res = &self.anchors[bi(state.basis)].residual;
        let mut t = match basis.reconstruct_with_residual(&state.coefficients, res, w as f32) {
            Ok(t) => t,
            Err(_) => basis.reconstruct(&state.coefficients),
        };
        let fix = enforce_energy(&mut t, &self.models.quadrature, self.options.energy_limit);
        (t, fix)
    }

    /// Save the session (history and options; the table and models are referenced by digest).
    pub fn save(&self) -> SavedSession {
        SavedSession {
            version: SESSION_FORMAT_VERSION,
            table_digest: digest_f32(self.original.values()),
            models_digest: self.models_digest(),
            options: self.options,
            history: self.history.clone(),
        }
    }

    fn models_digest(&self) -> u64 {
        let mut v: Vec<f32> = Vec::new();
        for b in [&self.models.full, &self.models.soft] {
            v.extend(b.meta().eigenvalues.iter().map(|e| *e as f32));
            v.extend(b.meta().sign_flips.iter().map(|s| *s as f32));
        }
        digest_f32(&v)
    }

    /// Resume a saved session on the same table and models.
    pub fn resume(
        models: Arc<EditModels>,
        original: Arc<BrdfTable>,
        saved: SavedSession,
    ) -> Result<EditSession, EditError> {
        if saved.version != SESSION_FORMAT_VERSION {
            return Err(EditError::Mismatch(format!(
                "session format {} (this build reads {SESSION_FORMAT_VERSION})",
                saved.version
            )));
        }
        if !saved.history.is_consistent() {
            return Err(EditError::Mismatch("history cursor out of range".into()));
        }
        if digest_f32(original.values()) != saved.table_digest {
            return Err(EditError::Mismatch(
                "the table is not the one the session was saved on".into(),
            ));
        }
        let mut s = EditSession::new(models, original, saved.options)?;
        if s.models_digest() != saved.models_digest {
            return Err(EditError::Mismatch(
                "the models differ from the session's".into(),
            ));
        }
        s.history = saved.history;
        Ok(s)
    }

    /// Navigate a state to the other basis (reconstruct-and-reproject of its displayed table).
    pub fn navigate(&self, state: &EditState) -> EditState {
        let leg = self.leg(state.basis, &state.coefficients, state.carry, &[], None);
        let p = leg.point(&leg.x0);
        let (_, _, ab) = leg.other(&p);
        self.state_at(
            other(state.basis),
            ab,
            CarriedOffset::default(),
            &state.label,
        )
    }

    /// The closed-form navigation from `from` to the other basis.
    pub fn linear_nav(&self, from: BasisKind) -> &LinearNav {
        &self.nav[bi(from)]
    }

    /// Coefficients of the original in a basis.
    pub fn origin(&self, basis: BasisKind) -> &Coefficients {
        &self.anchors[bi(basis)].origin
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::BasisParams;
    use crate::edit::nets::tests::{synthetic_networks, synthetic_shared_networks};
    use crate::specularity::most_significant_direction;
    use crate::testutil::{as_refs, synthetic_set};
    use brdf_core::Grid;

    fn box_hull(points: &[Vec5], margin: f64) -> Polytope {
        let mut a = Vec::new();
        let mut b = Vec::new();
        for i in 0..DIM {
            let lo = points.iter().map(|p| p[i]).fold(f64::INFINITY, f64::min);
            let hi = points
                .iter()
                .map(|p| p[i])
                .fold(f64::NEG_INFINITY, f64::max);
            let mut r = [0.0; DIM];
            r[i] = 1.0;
            a.push(r);
            b.push(hi + margin);
            r[i] = -1.0;
            a.push(r);
            b.push(-(lo - margin));
        }
        Polytope::new(&a, &b).unwrap()
    }

    pub(crate) fn synthetic_models() -> (Arc<EditModels>, Vec<(String, BrdfTable)>) {
        let g = Grid::new(12, 10, 20).unwrap();
        let set = synthetic_set(24, g, 11);
        let refs = as_refs(&set);
        let mut full = BasisParams::new(BasisKind::Full)
            .components(6)
            .check()
            .unwrap()
            .fit(&refs)
            .unwrap();
        let msd = most_significant_direction(&full, 5);
        full.meta_mut().most_significant = Some(msd);
        let soft_refs: Vec<(&str, &BrdfTable)> = refs
            .iter()
            .enumerate()
            .filter(|(i, _)| i % 3 == 0 || i % 3 == 1)
            .map(|(_, r)| *r)
            .collect();
        let mut soft = BasisParams::new(BasisKind::Soft)
            .components(6)
            .check()
            .unwrap()
            .fit(&soft_refs)
            .unwrap();
        soft.meta_mut().most_significant = Some(msd);
        let coords = |b: &Basis| -> Vec<Vec5> {
            set.iter()
                .map(|(_, t)| b.project(t).unwrap().pcl().map(|l| l / 100.0))
                .collect()
        };
        // Shared centres in full (like the trained networks), per-network centres in soft: the
        // tests run both evaluation paths of `FastNets`.
        let fx = BasisExtras {
            networks: synthetic_shared_networks(5),
            hull: box_hull(&coords(&full), 0.05),
            frontier: None,
        };
        let sx = BasisExtras {
            networks: synthetic_networks(9),
            hull: box_hull(&coords(&soft), 0.05),
            frontier: None,
        };
        let m = EditModels::new(Arc::new(full), Arc::new(soft), &fx, &sx).unwrap();
        (Arc::new(m), set)
    }

    #[test]
    fn no_op_returns_the_original_and_small_edits_stay_close() {
        let (models, set) = synthetic_models();
        let t = Arc::new(set[4].1.clone());
        let mut s = EditSession::new(models, t.clone(), EditOptions::default()).unwrap();
        let (out, _) = s.table();
        assert_eq!(out.values(), t.values());
        // Residual with weight 1 at the origin reproduces the original to float precision even
        // through the reconstruction path.
        let st = s.current().clone();
        let basis = s.models().basis(st.basis);
        let r = basis
            .reconstruct_with_residual(&st.coefficients, &s.anchors[bi(st.basis)].residual, 1.0)
            .unwrap();
        for f in basis.row_cells() {
            if let (Some(a), Some(b)) = (t.cell_rgb(f), r.cell_rgb(f)) {
                for c in 0..3 {
                    assert!((a[c] - b[c]).abs() <= 1e-4 * (1.0 + a[c]), "{a:?} {b:?}");
                }
            }
        }
        // An edit to the current value of an attribute changes (almost) nothing.
        let a = Attribute::Glossy;
        let v = s.attributes()[a.index()];
        let o = s.edit(a, v).unwrap();
        assert!((o.after[a.index()] - v).abs() < 1e-6);
        assert!(s.residual_weight(s.current()) > 0.999);
    }

    /// The cell-by-cell evaluation (what the editor's GPU preview computes) is the table: same
    /// values bit for bit, same invalid cells, same energy scale, with and without the energy
    /// check scaling, in both bases.
    #[test]
    fn evaluation_of_a_state_is_its_table_cell_by_cell() {
        let (models, set) = synthetic_models();
        let mut scaled_seen = false;
        for (limit, material) in [(1.0, 4usize), (0.02, 4), (1.0, 9), (0.02, 13)] {
            let t = Arc::new(set[material].1.clone());
            let opts = EditOptions {
                energy_limit: limit,
                ..EditOptions::default()
            };
            let mut s = EditSession::new(models.clone(), t.clone(), opts).unwrap();
            assert_eq!(s.evaluation_of(s.current()), StateEvaluation::Original);
            for (a, v) in [(Attribute::Glossy, 0.9), (Attribute::Matte, 0.8)] {
                s.edit(a, v).unwrap();
                let st = s.current().clone();
                let ev = s.evaluation_of(&st);
                let StateEvaluation::Reconstruction {
                    basis,
                    residual_weight,
                    scale,
                    ..
                } = ev
                else {
                    panic!("an edited state evaluates as the original");
                };
                assert_eq!(basis, st.basis);
                assert!((0.0..=1.0).contains(&residual_weight));
                let (table, fix) = s.table_of(&st);
                assert_eq!(scale, fix.scale as f32, "energy scale");
                scaled_seen |= scale < 1.0;
                for f in 0..table.cell_count() {
                    let got = s.value_at(&ev, f);
                    match table.cell_rgb(f) {
                        None => assert!(
                            got.is_none(),
                            "cell {f}: {got:?} where the table is invalid"
                        ),
                        Some(want) => assert_eq!(got, Some(want), "cell {f}"),
                    }
                }
            }
        }
        assert!(scaled_seen, "no state exercised the energy scale");
    }

    #[test]
    fn objective_gradient_matches_finite_differences_including_the_carried_offset() {
        let (models, set) = synthetic_models();
        let mut opts = EditOptions::default();
        for (i, (_, t)) in set.iter().enumerate().take(12) {
            // A factor close to 1 puts the carried offset's fade right where the edit moves.
            opts.offset_fade_factor = 1.05;
            let s = EditSession::new(models.clone(), Arc::new(t.clone()), opts).unwrap();
            for basis in [BasisKind::Full, BasisKind::Soft] {
                let c = *s.origin(basis);
                let tg = [(Attribute::Glossy.index(), 0.7)];
                let hold = s.attributes();
                let carry = CarriedOffset {
                    offset: [0.03; ATTRIBUTE_COUNT],
                    anchor: s.current().specularity,
                    return_level: None,
                };
                let reach_leg = s.leg(basis, &c, carry, &tg, Some(&hold));
                let mut x = reach_leg.x0;
                x[0] += 0.01;
                x[2] -= 0.005;
                // Both goals: the reach phase and the hold phase's augmented Lagrangian.
                let hold_goal = Goal::Hold {
                    multipliers: vec![0.3],
                    rho: 7.0,
                };
                for leg in [
                    reach_leg.with_goal(Goal::Reach, &tg),
                    reach_leg.with_goal(hold_goal, &tg),
                ] {
                    let mut g = [0.0; DIM];
                    let _ = leg.eval(&x, &mut g);
                    for j in 0..DIM {
                        let h = 1e-6;
                        let mut xp = x;
                        let mut xm = x;
                        xp[j] += h;
                        xm[j] -= h;
                        let mut tmp = [0.0; DIM];
                        let fd = (leg.eval(&xp, &mut tmp) - leg.eval(&xm, &mut tmp)) / (2.0 * h);
                        assert!(
                            (fd - g[j]).abs() < 1e-4 * (1.0 + fd.abs()),
                            "material {i} {basis} {:?} d{j}: fd {fd} vs {}",
                            leg.goal,
                            g[j]
                        );
                    }
                }
                let leg = reach_leg;
                // Specularity gradient too.
                let p = leg.point(&x);
                for j in 0..DIM {
                    let h = 1e-6;
                    let mut xp = x;
                    let mut xm = x;
                    xp[j] += h;
                    xm[j] -= h;
                    let fd = (leg.point(&xp).spec - leg.point(&xm).spec) / (2.0 * h);
                    assert!(
                        (fd - p.dspec[j]).abs() < 1e-4 * (1.0 + fd.abs()),
                        "spec d{j}: {fd} vs {}",
                        p.dspec[j]
                    );
                }
            }
        }
    }

    #[test]
    fn linear_navigation_equals_reconstruct_and_reproject() {
        let (models, set) = synthetic_models();
        for (_, t) in set.iter().take(8) {
            let s = EditSession::new(models.clone(), Arc::new(t.clone()), EditOptions::default())
                .unwrap();
            for from in [BasisKind::Full, BasisKind::Soft] {
                let to = other(from);
                // At the origin with the full residual, the displayed table is the original, so
                // navigation must give the original's own projection in the other basis.
                let ab = s.linear_nav(from).apply(s.origin(from).rgb(), 1.0);
                let direct = s.origin(to).rgb();
                // And for an edited point: compare against an explicit reconstruct → project.
                let mut alpha = *s.origin(from).rgb();
                alpha[0][0] += 0.002;
                alpha[1][1] -= 0.001;
                let c = Coefficients::from_rgb(alpha);
                let tab = models
                    .basis(from)
                    .reconstruct_with_residual(&c, &s.anchors[bi(from)].residual, 0.5)
                    .unwrap();
                let proj = models.basis(to).project(&tab).unwrap();
                let lin = s.linear_nav(from).apply(&alpha, 0.5);
                for k in 0..NUM_COORDS {
                    for ch in 0..3 {
                        let scale = 1e-3 + direct[k][ch].abs();
                        assert!(
                            (ab[k][ch] - direct[k][ch]).abs() < 2e-3 * scale.max(0.01),
                            "{from}: {ab:?} vs {direct:?}"
                        );
                        assert!(
                            (lin[k][ch] - proj.rgb()[k][ch]).abs()
                                < 2e-3 * (1e-3 + proj.rgb()[k][ch].abs()).max(0.01)
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn edit_reaches_reachable_targets_and_keeps_hue() {
        let (models, set) = synthetic_models();
        let t = Arc::new(set[7].1.clone());
        let mut s = EditSession::new(
            models,
            t.clone(),
            EditOptions {
                hold_others: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        let a = Attribute::Metallic;
        let v0 = s.attributes()[a.index()];
        let target = (v0 + 0.08).min(1.0);
        let o = s.edit(a, target).unwrap();
        let hull = s.models().hull(s.basis()).clone();
        let viol = hull.max_violation(&s.current().x());
        assert!(
            (o.after[a.index()] - target).abs() < 0.02 || viol > -1e-6,
            "{} -> {} (target {target}); stop {:?}, iters {}, switches {}, violation {viol}",
            v0,
            o.after[a.index()],
            o.stop,
            o.iterations,
            o.switches.len()
        );
        let (tab, _) = s.table();
        // Chromaticity of (x·c + ε) is exactly kept by the equal-RGB rule in the same basis when
        // the residual is not in play: compare channel ratios of the 5-PC parts.
        let basis = s.models().basis(s.basis());
        let before = basis.reconstruct(s.origin(s.basis()));
        let after = basis.reconstruct(&s.current().coefficients);
        let mut worst = 0.0f64;
        for (r, f) in basis.row_cells().enumerate().step_by(7) {
            let (c, _, _) = basis.row_mapping(r);
            let (Some(b), Some(a2)) = (before.cell_rgb(f), after.cell_rgb(f)) else {
                continue;
            };
            let lb = |v: [f32; 3], i: usize| ((v[i] as f64) * c as f64 + LOG_EPS).ln();
            let d = (lb(b, 0) - lb(b, 1)) - (lb(a2, 0) - lb(a2, 1));
            if b.iter().chain(a2.iter()).all(|v| *v > 0.0) {
                worst = worst.max(d.abs());
            }
        }
        assert!(worst < 1e-3, "log chromaticity changed by {worst}");
        assert!(
            tab.values()
                .iter()
                .all(|v| v.is_finite() && (*v >= 0.0 || *v == -1.0))
        );
        // Undo brings the original back exactly.
        assert!(s.undo());
        assert_eq!(s.table().0.values(), t.values());
        assert!(s.redo());
    }

    #[test]
    fn session_save_resume_round_trip_and_mismatch() {
        let (models, set) = synthetic_models();
        let t = Arc::new(set[2].1.clone());
        let mut s = EditSession::new(models.clone(), t.clone(), EditOptions::default()).unwrap();
        s.edit(Attribute::Glossy, 0.3).unwrap();
        s.edit(Attribute::Matte, 0.6).unwrap();
        s.undo();
        let saved = s.save();
        let json = serde_json::to_string(&saved).unwrap();
        let back: SavedSession = serde_json::from_str(&json).unwrap();
        let r = EditSession::resume(models.clone(), t.clone(), back.clone()).unwrap();
        assert_eq!(r.current(), s.current());
        assert_eq!(r.history().len(), 3);
        assert!(EditSession::resume(models, Arc::new(set[3].1.clone()), back).is_err());
    }

    #[test]
    fn bad_targets_are_errors() {
        let (models, set) = synthetic_models();
        let mut s =
            EditSession::new(models, Arc::new(set[1].1.clone()), EditOptions::default()).unwrap();
        assert!(matches!(
            s.edit(Attribute::Glossy, 1.5),
            Err(EditError::BadTarget { .. })
        ));
        assert!(matches!(
            s.edit(Attribute::Glossy, f64::NAN),
            Err(EditError::BadTarget { .. })
        ));
        assert!(matches!(
            s.edit_many(&[(Attribute::Glossy, 0.5), (Attribute::Glossy, 0.6)]),
            Err(EditError::Duplicate(_))
        ));
        assert_eq!(s.history().len(), 1);
    }
}
