//! The editing session: original table, active basis, current coefficients, attribute values,
//! undo/redo history, the table of a state, save/resume. The edit itself is in `reach.rs`
//! (its phases) and `leg.rs` (the objective in one basis); the models in [`super::models`].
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
//! a [`softpca_perceptual::navigation::AffineMap`] plus the residual's term).

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::body::body_cells;
use super::context::{Anchor, EditContext};
use super::energy::{EnergyFix, energy_fix, enforce_energy};
use super::error::{EditError, SessionMismatch};
use super::history::History;
use super::leg::{Goal, Leg};
use super::models::EditModels;
use super::options::{EditOptions, StartBasis};
use super::outcome::{EditOutcome, EditState, StartInfo, StateEvaluation};
use super::path_cache::PathCache;
use super::request::EditRequest;
use super::switching::CarriedOffset;
use brdf_core::table::{BrdfTable, CellSource};
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{BasisKind, Coefficients, LogResidual, NUM_COORDS, PerBasis};
use softpca_basis::specularity;
use softpca_perceptual::attributes::AttributeValues;
use softpca_perceptual::attributes::{ATTRIBUTE_COUNT, Attribute};
use softpca_perceptual::navigation::LinearNav;
use std::sync::Arc;

/// Format version of a saved session written now. Version 1 files (the same fields, the table
/// checked by a byte-wise digest of its values) still resume.
pub const SESSION_FORMAT_VERSION: u32 = 2;

/// A saved session: everything but the table and the models, which are checked by digest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedSession {
    /// [`SESSION_FORMAT_VERSION`].
    pub version: u32,
    /// The original table's digest ([`CellSource::digest`]).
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
    /// The models, the original in each basis, navigation and options (what the legs read).
    pub(super) ctx: EditContext,
    /// The continuation paths of the latest runs (a slider drag costs one step a frame).
    pub(super) paths: PathCache,
    pub(super) original: Arc<BrdfTable>,
    pub(super) history: History<EditState>,
    pub(super) start: StartInfo,
}

impl std::fmt::Debug for EditSession {
    /// A summary: the grid, the active basis, the current attributes, the history's length and
    /// cursor (the table and models are large).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EditSession")
            .field("grid", &self.original.grid())
            .field("basis", &self.basis())
            .field("attributes", &self.attributes())
            .field(
                "history",
                &format_args!(
                    "{} states, at {}",
                    self.history.len(),
                    self.history.cursor()
                ),
            )
            .field("options", &self.ctx.options)
            .finish()
    }
}

/// FNV-1a over the bytes of the values: the models' digest, and the table digest of version-1
/// session files.
fn digest_f32(values: &[f32]) -> u64 {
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
        let body_cells = body_cells(
            &original,
            &[models.basis(BasisKind::Full), models.basis(BasisKind::Soft)],
        );
        let anchors = PerBasis::new(
            Anchor::new(&models, BasisKind::Full, &original, &body_cells)?,
            Anchor::new(&models, BasisKind::Soft, &original, &body_cells)?,
        );
        let nav = PerBasis::new(
            LinearNav::build(
                models.basis(BasisKind::Full),
                models.basis(BasisKind::Soft),
                &original,
                &anchors.full.residual,
            ),
            LinearNav::build(
                models.basis(BasisKind::Soft),
                models.basis(BasisKind::Full),
                &original,
                &anchors.soft.residual,
            ),
        );
        let spec = models
            .basis(BasisKind::Full)
            .meta()
            .most_significant
            .and_then(|m| specularity::specularity(&original, &m).ok())
            .unwrap_or(0.0);
        let paper_rule = options.hysteresis.start_basis(spec);
        let fit_rule = if anchors.full.error <= anchors.soft.error {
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
            error_full: anchors.full.error,
            error_soft: anchors.soft.error,
        };
        let mut s = EditSession {
            paths: PathCache::default(),
            ctx: EditContext {
                models,
                anchors,
                nav,
                options,
            },
            original,
            history: History::new(EditState {
                basis,
                coefficients: Coefficients::from_rgb([[0.0; 3]; NUM_COORDS]),
                attributes: AttributeValues::default(),
                specularity: spec,
                carry: CarriedOffset::default(),
                label: "start".into(),
                hold_reference: None,
                run: None,
                set_attributes: Vec::new(),
            }),
            start,
        };
        let init = s.state_at(
            basis,
            *s.ctx.anchors[basis].origin.rgb(),
            CarriedOffset::default(),
            "start",
        );
        s.history = History::new(init);
        Ok(s)
    }

    /// The state for coefficients `alpha` in `basis` (attributes and specularity evaluated).
    pub(super) fn state_at(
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
            attributes: AttributeValues(attributes),
            specularity: p.spec,
            carry,
            label: label.to_string(),
            hold_reference: None,
            run: None,
            set_attributes: Vec::new(),
        }
    }

    pub(super) fn leg<'a>(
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
        let weights = std::array::from_fn(|a| {
            if is_target[a] {
                0.0
            } else {
                self.ctx.options.hold_others
            }
        });
        Leg {
            s: &self.ctx,
            basis,
            base: *c.rgb(),
            base_y: c.y(),
            targets,
            hold,
            weights,
            body: None,
            body_weight: self.ctx.options.body_weight,
            body_linear: None,
            is_target,
            x0: c.pcl().map(|l| l / 100.0),
            // Toward the original in the basis it starts in; after a switch toward the leg's
            // start (the original's projection onto the other basis lies far from where edits
            // enter it, and pulling there costs the hold phase its iterations).
            pull_to: if basis == self.start.basis {
                self.ctx.anchors[basis].origin.pcl().map(|l| l / 100.0)
            } else {
                c.pcl().map(|l| l / 100.0)
            },
            carry,
            goal: Goal::Reach,
        }
    }

    /// The models.
    pub fn models(&self) -> &Arc<EditModels> {
        &self.ctx.models
    }

    /// The original table.
    pub fn original(&self) -> &BrdfTable {
        &self.original
    }

    /// Options.
    pub fn options(&self) -> &EditOptions {
        &self.ctx.options
    }

    /// Change options (hold weight, thresholds…); takes effect on the next edit.
    pub fn set_options(&mut self, options: EditOptions) {
        self.ctx.options = options;
        self.paths.clear();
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
    pub fn attributes(&self) -> AttributeValues {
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
        let out = self.outcome_from(&from, targets)?;
        self.apply(&out);
        Ok(out)
    }

    /// Record an outcome computed by [`EditSession::outcome_from`] as the new current state.
    pub fn apply(&mut self, outcome: &EditOutcome) {
        self.history.push(outcome.state.clone());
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
        let b = state.basis;
        let coefficients = state.coefficients.rgb_f32();
        let residual_weight = self.residual_weight(state) as f32;
        let report = self.ctx.anchors[b].quad.albedo(
            &coefficients,
            residual_weight,
            &self.ctx.models.quadrature,
        );
        let fix = energy_fix(Some(&report), self.ctx.options.energy_limit);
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
                let b = self.ctx.models.basis(basis);
                let r = b.row_of_cell(flat)?;
                let v = b.value_with_residual_at_row(
                    r,
                    &coefficients,
                    &self.ctx.anchors[basis].residual,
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
        &self.ctx.anchors[basis].residual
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
        let basis = self.ctx.models.basis(state.basis);
        let res = &self.ctx.anchors[state.basis].residual;
        let mut t = match basis.reconstruct_with_residual(&state.coefficients, res, w as f32) {
            Ok(t) => t,
            Err(_) => basis.reconstruct(&state.coefficients),
        };
        let fix = enforce_energy(
            &mut t,
            &self.ctx.models.quadrature,
            self.ctx.options.energy_limit,
        );
        (t, fix)
    }

    /// Save the session (history and options; the table and models are referenced by digest).
    pub fn save(&self) -> SavedSession {
        SavedSession {
            version: SESSION_FORMAT_VERSION,
            table_digest: self.original.digest(),
            models_digest: self.models_digest(),
            options: self.ctx.options,
            history: self.history.clone(),
        }
    }

    fn models_digest(&self) -> u64 {
        let mut v: Vec<f32> = Vec::new();
        for b in BasisKind::BOTH.map(|k| self.ctx.models.basis(k)) {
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
        if !(1..=SESSION_FORMAT_VERSION).contains(&saved.version) {
            return Err(SessionMismatch::Format {
                found: saved.version,
                expected: SESSION_FORMAT_VERSION,
            }
            .into());
        }
        if !saved.history.is_consistent() {
            return Err(SessionMismatch::HistoryCursor.into());
        }
        let table_digest = match saved.version {
            1 => digest_f32(original.values()),
            _ => original.digest(),
        };
        if table_digest != saved.table_digest {
            return Err(SessionMismatch::Table.into());
        }
        let mut s = EditSession::new(models, original, saved.options)?;
        if s.models_digest() != saved.models_digest {
            return Err(SessionMismatch::Models.into());
        }
        s.history = saved.history;
        Ok(s)
    }

    /// Navigate a state to the other basis (reconstruct-and-reproject of its displayed table).
    pub fn navigate(&self, state: &EditState) -> EditState {
        let leg = self.leg(state.basis, &state.coefficients, state.carry, &[], None);
        let p = leg.point(&leg.x0);
        let (_, _, ab) = leg.other(&p);
        // A navigated state is a new point: the next edit starts a run from it.
        EditState {
            hold_reference: Some(state.hold_values()),
            run: None,
            set_attributes: state.set_attributes.clone(),
            ..self.state_at(
                state.basis.other(),
                ab,
                CarriedOffset::default(),
                &state.label,
            )
        }
    }

    /// The closed-form navigation from `from` to the other basis.
    pub fn linear_nav(&self, from: BasisKind) -> &LinearNav {
        &self.ctx.nav[from]
    }

    /// Coefficients of the original in a basis.
    pub fn origin(&self, basis: BasisKind) -> &Coefficients {
        &self.ctx.anchors[basis].origin
    }
}

#[cfg(test)]
mod tests;
