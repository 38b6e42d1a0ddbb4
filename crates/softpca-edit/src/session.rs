//! The editing session: original table, active basis, current coefficients, attribute values,
//! undo/redo history, the table of a state, save/resume. The edit itself is in [`super::reach`]
//! (its phases) and [`super::leg`] (the objective in one basis); the models in [`super::models`].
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

use super::energy::{EnergyFix, energy_fix, enforce_energy};
use super::history::History;
use super::leg::{Goal, Leg};
use super::linear_nav::LinearNav;
use super::models::{EditModels, bi, other};
use super::options::{EditOptions, StartBasis};
use super::outcome::{EditOutcome, EditState, StartInfo, StateEvaluation};
use super::request::EditRequest;
use super::solver::SolverError;
use super::switching::CarriedOffset;
use brdf_core::BrdfTable;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{Basis, BasisKind, Coefficients, LogResidual, NUM_COORDS};
use softpca_basis::specularity;
use softpca_perceptual::attributes::{ATTRIBUTE_COUNT, Attribute};
use std::sync::Arc;

/// Format version of a saved session.
pub const SESSION_FORMAT_VERSION: u32 = 1;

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

/// Per-basis data of the original table.
#[derive(Clone, Debug)]
pub(super) struct Anchor {
    pub(super) origin: Coefficients,
    pub(super) residual: LogResidual,
    pub(super) res_msd: [f64; 3],
    pub(super) error: f64,
    /// The basis rows and residual at the albedo quadrature's cells, gathered for the
    /// table-free energy check of [`EditSession::evaluation_of`].
    pub(super) quad: QuadSubset,
}

/// A basis' per-row arrays and one material's residual at the quadrature cells the original
/// holds valid and the basis stores (structure of arrays, so the check streams like the
/// reconstruction does).
#[derive(Clone, Debug)]
pub(super) struct QuadSubset {
    /// Index into the quadrature's cells.
    pub(super) at: Vec<u32>,
    pub(super) off: Vec<f32>,
    pub(super) inv_cos: Vec<f32>,
    pub(super) pcs: [Vec<f32>; NUM_COORDS],
    pub(super) res: [Vec<f32>; 3],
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
            if r == softpca_basis::basis::ROW_NONE || original.cell_rgb(f as usize).is_none() {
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
                out[j] = softpca_basis::basis::residual_channel_value(
                    off[j], w, res[j], &a_ch, &q, ic[j],
                );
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
    pub(super) models: Arc<EditModels>,
    pub(super) original: Arc<BrdfTable>,
    pub(super) anchors: [Anchor; 2],
    /// `nav[bi(from)]`: from → other.
    pub(super) nav: [LinearNav; 2],
    pub(super) options: EditOptions,
    pub(super) history: History<EditState>,
    pub(super) start: StartInfo,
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
                hold_reference: None,
                run: None,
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
            attributes,
            specularity: p.spec,
            carry,
            label: label.to_string(),
            hold_reference: None,
            run: None,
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
        Leg {
            s: self,
            basis,
            base: *c.rgb(),
            base_y: c.y(),
            targets,
            hold,
            is_target,
            x0: c.pcl().map(|l| l / 100.0),
            // Toward the original in the basis it starts in; after a switch toward the leg's
            // start (the original's projection onto the other basis lies far from where edits
            // enter it, and pulling there costs the hold phase its iterations).
            pull_to: if basis == self.start.basis {
                self.anchors[bi(basis)].origin.pcl().map(|l| l / 100.0)
            } else {
                c.pcl().map(|l| l / 100.0)
            },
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
        // A navigated state is a new point: the next edit starts a run from it.
        EditState {
            hold_reference: Some(state.hold_values()),
            run: None,
            ..self.state_at(
                other(state.basis),
                ab,
                CarriedOffset::default(),
                &state.label,
            )
        }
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
    use crate::models::BasisExtras;
    use crate::nets::tests::{synthetic_networks, synthetic_shared_networks};
    use crate::solver::{DIM, Objective, Polytope, Vec5};
    use brdf_core::Grid;
    use softpca_basis::basis::BasisParams;
    use softpca_basis::mapping::LOG_EPS;
    use softpca_basis::specularity::most_significant_direction;
    use softpca_basis::testutil::{as_refs, synthetic_set};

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
        full.set_specularity_reference(msd, softpca_basis::specularity::SPECULARITY_THRESHOLD);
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
        soft.set_specularity_reference(msd, softpca_basis::specularity::SPECULARITY_THRESHOLD);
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
            points: coords(&full),
        };
        let sx = BasisExtras {
            networks: synthetic_networks(9),
            hull: box_hull(&coords(&soft), 0.05),
            frontier: None,
            points: coords(&soft),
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
        let x0 = s.current().x();
        let o = s.edit(a, target).unwrap();
        let after = o.after[a.index()];
        // Arrival: within 0.02 when the outcome says reached; short only at the hull's boundary,
        // on a facet (of the hull relaxed to contain the leg's entry point) whose outward normal
        // the attribute's gradient (central differences of the network) points along — the
        // first-order condition of a boundary maximum.
        match o.reach[0].limit {
            None => assert!(
                (after - target).abs() <= 0.02,
                "{v0} -> {after} (target {target}) said reached"
            ),
            Some(crate::ReachLimit::HullBoundary) => {
                let basis = o.state.basis;
                let entry = o.switches.last().map_or(x0, |e| e.x_to);
                let hull = s.models().hull(basis).relaxed_to_contain(&entry);
                let x = s.current().x();
                let grad: Vec5 = std::array::from_fn(|j| {
                    let (mut p, mut q) = (x, x);
                    p[j] += 1e-6;
                    q[j] -= 1e-6;
                    (s.models().predict(basis, &p)[a.index()]
                        - s.models().predict(basis, &q)[a.index()])
                        / 2e-6
                });
                let dot = |u: &Vec5, v: &Vec5| u.iter().zip(v).map(|(p, q)| p * q).sum::<f64>();
                let best = hull
                    .normals()
                    .iter()
                    .zip(hull.offsets())
                    .filter(|(n, d)| dot(n, &x) - **d >= -1e-6)
                    .map(|(n, _)| dot(n, &grad))
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(
                    best > 0.0,
                    "{v0} -> {after} (target {target}) stopped at the hull's boundary, but on no \
                     facet facing the gradient (best n·∇ {best})"
                );
            }
            Some(limit) => panic!("{v0} -> {after} (target {target}): {limit:?}"),
        }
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
