//! The real editing backend: softpca's [`EditSession`] behind [`EditBackend`], and the model
//! loading/training job (the same cache and parameters as `softpca train`, so a model trained
//! by the CLI is found by the editor and vice versa).

use super::{
    BackendFactory, BasisEvaluation, EditBackend, EditOutcome, GpuBasis, Holds, SwitchEvent,
};
use crate::jobs::Progress;
use brdf_core::bxdf::Bxdf;
use brdf_core::{merl::Grid, table::BrdfTable};
use softpca::Attribute;
use softpca::BasisKind;
use softpca::{EditOptions, EditSession};
use softpca_basis::basis::PerBasis;
use softpca_edit::polytope::Polytope;
use softpca_edit::polytope::Vec5;
use softpca_edit::{models::EditModels, outcome::StateEvaluation};
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;
use softpca_perceptual::networks::AttributeNetworks;
use std::sync::{Arc, OnceLock};

/// Load the model set from the cache (or train it, minutes on first run) and assemble the editing
/// models. `cache_dir` overrides the cache folder (default: the user's cache dir or
/// `$SOFTPCA_CACHE`, shared with the CLI). Progress goes to `progress`.
pub fn load_models(
    grid: Grid,
    cache_dir: Option<&std::path::Path>,
    progress: &Progress,
) -> Result<Arc<dyn BackendFactory>, String> {
    use softpca::{setup::editor_source, setup::editor_train_params};
    use softpca::{train::TrainProgress, train::train_cached};
    let data_dir = brdf_core::data::data_dir().map_err(|e| e.to_string())?;
    // The same source and parameters as the CLI's `edit`/`demo` (one cache entry for both).
    let params = editor_train_params(&data_dir);
    let source = editor_source(&data_dir, grid);
    let (set, path, _hit) = train_cached(&source, &params, cache_dir, &mut |p| match p {
        TrainProgress::Loaded { done, total, .. } => {
            progress.set(0.5 * done as f32 / total.max(1) as f32)
        }
        TrainProgress::Fitting { .. } => progress.set(progress.get().max(0.6)),
        TrainProgress::Evaluating { done, total } => {
            progress.set(0.8 + 0.15 * done as f32 / total.max(1) as f32)
        }
        TrainProgress::CacheHit(_) => progress.set(0.9),
        // Attribute networks, SVMs, hulls: the last stage.
        _ => progress.set(progress.get().max(0.95)),
    })
    .map_err(|e| format!("loading or training the models: {e}"))?;
    let perceptual = set.perceptual.as_ref().ok_or_else(|| {
        format!(
            "{} has no perceptual models (attribute networks, hulls)",
            path.display()
        )
    })?;
    let models = EditModels::from_perceptual(
        Arc::new(set.full.clone()),
        Arc::new(set.soft.clone()),
        perceptual,
    )
    .map_err(|e| format!("assembling the editing models: {e}"))?;
    let views = ViewModels {
        nets: PerBasis::from_fn(|kind| perceptual.networks(kind).clone()),
        hulls: PerBasis::from_fn(|kind| Arc::new(models.hull(kind).clone())),
        vertices: PerBasis::from_fn(|kind| hull_vertices(perceptual, kind)),
    };
    Ok(Arc::new(SoftpcaFactory {
        models: Arc::new(models),
        views: Arc::new(views),
        grid: set.full.grid(),
        gpu: Arc::default(),
    }))
}

/// The factory's bases laid out for the GPU preview, built on first use (about 80 MB for both
/// on the MERL grid) and shared by every material's backend.
#[derive(Default)]
struct GpuBases(PerBasis<OnceLock<Arc<GpuBasis>>>);

impl GpuBases {
    fn get(&self, models: &EditModels, kind: BasisKind) -> Arc<GpuBasis> {
        self.0[kind]
            .get_or_init(|| Arc::new(GpuBasis::from_basis(kind, models.basis(kind))))
            .clone()
    }
}

/// The vertices of a basis' hull: it is built from the attribute-training rows (the rated BRDFs
/// with ratings, in order), and records which of them are vertices. Empty if the recorded point
/// count does not match (then the views show no shadow).
fn hull_vertices(
    perceptual: &softpca_perceptual::models::PerceptualModels,
    kind: BasisKind,
) -> Vec<Vec5> {
    let hull = &perceptual.hull[kind];
    let pts: Vec<Vec5> = perceptual
        .rated
        .iter()
        .filter(|r| r.ratings.is_some())
        .map(|r| r.x(kind))
        .collect();
    if pts.len() != hull.point_count() {
        return Vec::new();
    }
    hull.vertices()
        .iter()
        .filter_map(|&i| pts.get(i).copied())
        .collect()
}

/// What the slice views evaluate many times per frame: each basis' networks one attribute at a
/// time, and its hull as half-spaces.
struct ViewModels {
    nets: PerBasis<AttributeNetworks>,
    hulls: PerBasis<Arc<Polytope>>,
    /// The hulls' vertices (for their shadows on a slice plane).
    vertices: PerBasis<Vec<Vec5>>,
}

/// Opens [`SoftpcaBackend`]s on one set of editing models.
pub struct SoftpcaFactory {
    models: Arc<EditModels>,
    views: Arc<ViewModels>,
    grid: Grid,
    gpu: Arc<GpuBases>,
}

impl BackendFactory for SoftpcaFactory {
    fn name(&self) -> &str {
        "softpca EditSession"
    }

    fn open(&self, table: Arc<BrdfTable>) -> Result<Box<dyn EditBackend>, String> {
        if table.grid() != self.grid {
            return Err(format!(
                "the material is on a {} grid but the models were trained on {}",
                table.grid(),
                self.grid
            ));
        }
        let session = EditSession::new(self.models.clone(), table.clone(), EditOptions::default())
            .map_err(|e| e.to_string())?;
        let mut b = SoftpcaBackend {
            session,
            views: self.views.clone(),
            original: table,
            table: std::cell::RefCell::new(None),
            evaluation: std::cell::RefCell::new(None),
            gpu: self.gpu.clone(),
            path: Vec::new(),
            switches: Vec::new(),
        };
        b.refresh_table();
        Ok(Box::new(b))
    }
}

/// Within this distance (pcL/100) of a hull facet an edit counts as stopped by the hull.
const HULL_EDGE_PCL: f64 = 1e-3;

/// Why a target stopped short, without the values (the slider's sentence gives those), naming
/// the editor's control that lets it go on: "going further would change the body colour; untick
/// “keep body colour” to go on (tried the soft basis)".
fn limit_reason(
    limit: softpca::ReachLimit,
    r: &softpca_edit::outcome::TargetReach,
    holds: &Holds,
) -> String {
    use softpca::ReachLimit;
    let bases = match r.bases_tried.as_slice() {
        [_, _, ..] => "both bases",
        [BasisKind::Full] => "the full basis",
        _ => "the soft basis",
    };
    let why = match limit {
        ReachLimit::BodyColour => {
            "going further would change the body colour; untick “keep body colour” to go on".into()
        }
        ReachLimit::Pinned(a) if holds.pins[a.index()] => format!(
            "going further would move {}, which is pinned; unpin it (its lock) to go on",
            a.label()
        ),
        ReachLimit::Class => "going further would turn it into a metal (or stop it being one); \
                              untick “keep class” to go on"
            .into(),
        ReachLimit::Pinned(a) => format!(
            "going further would move {}, which an earlier edit set and which is held where \
             you put it",
            a.label()
        ),
        other => other.describe(),
    };
    format!("{why} (tried {bases})")
}

fn stop_sentence(stop: softpca::StopReason, on_boundary: bool, hold: f64) -> String {
    use softpca::StopReason;
    if on_boundary {
        return "it reached the edge of the measured materials (the hull of the training \
                data); going further would leave the space of real materials"
            .into();
    }
    let hold_note = if hold > 0.0 {
        format!(
            "; holding the other attributes (weight {hold:.2}) also pulls back: lower the \
             weight or untick the hold to go further"
        )
    } else {
        String::new()
    };
    let why = match stop {
        StopReason::MaxIters => "the optimiser ran out of iterations",
        StopReason::LineSearch => "the optimiser found no better point nearby",
        StopReason::Monitor => "the edit was stopped at a basis switch",
        StopReason::Converged => "this is as close as the attribute network gets from here",
    };
    format!("{why}{hold_note}")
}

/// softpca's editing session as an [`EditBackend`].
pub struct SoftpcaBackend {
    session: EditSession,
    views: Arc<ViewModels>,
    /// The loaded table (what an edit-free state shows, without a copy).
    original: Arc<BrdfTable>,
    /// The current state's table, built on demand (see `refresh_table`).
    table: std::cell::RefCell<Option<Arc<BrdfTable>>>,
    /// The current state's cell-by-cell evaluation, computed on demand (an energy check over
    /// the albedo quadrature's cells, not a table).
    evaluation: std::cell::RefCell<Option<StateEvaluation>>,
    gpu: Arc<GpuBases>,
    path: Vec<softpca_edit::outcome::PathPoint>,
    switches: Vec<softpca_edit::outcome::SwitchEvent>,
}

impl SoftpcaBackend {
    /// Mark the table stale: it is rebuilt (reconstruction + energy check, milliseconds on the
    /// MERL grid) when [`EditBackend::table`] next asks for it, so an undo immediately followed by
    /// an edit (every step of a slider drag) reconstructs once, not twice.
    fn refresh_table(&mut self) {
        *self.table.borrow_mut() = None;
        *self.evaluation.borrow_mut() = None;
    }

    fn state_evaluation(&self) -> StateEvaluation {
        *self
            .evaluation
            .borrow_mut()
            .get_or_insert_with(|| self.session.evaluation_of(self.session.current()))
    }

    fn x_in(&self, basis: BasisKind) -> Vec5 {
        let cur = self.session.current();
        if cur.basis == basis {
            cur.x()
        } else {
            self.session.navigate(cur).x()
        }
    }
}

impl EditBackend for SoftpcaBackend {
    fn name(&self) -> &str {
        "softpca EditSession"
    }

    fn attributes(&self) -> [f64; ATTRIBUTE_COUNT] {
        self.session.attributes().0
    }

    fn original_attributes(&self) -> [f64; ATTRIBUTE_COUNT] {
        self.session.history().initial().attributes.0
    }

    fn edit(
        &mut self,
        attribute: Attribute,
        target: f64,
        holds: &Holds,
    ) -> Result<EditOutcome, String> {
        let hold_others = holds.others;
        let mut o = *self.session.options();
        o.hold_others = holds.others;
        o.pins = Attribute::ALL
            .into_iter()
            .filter(|a| holds.pins[a.index()])
            .collect();
        o.hold_body = holds.body;
        o.hold_class = holds.class;
        if o != *self.session.options() {
            self.session.set_options(o);
        }
        let before = self.session.basis();
        let out = self
            .session
            .edit(attribute, target)
            .map_err(|e| e.to_string())?;
        self.path = out.path.clone();
        self.switches = out.switches.clone();
        self.refresh_table();
        let basis = out.state.basis;
        // softpca says per target how far it got and, when short, why; older outcomes without
        // it get a reason from the solver's stop and the hull.
        let (requested, reached, stop_reason) =
            match out.reach.iter().find(|r| r.attribute == attribute) {
                Some(r) => (
                    r.requested,
                    r.reached,
                    r.limit.map(|l| limit_reason(l, r, holds)),
                ),
                None => {
                    let on_boundary =
                        self.views.hulls[basis].max_violation(&out.state.x()) > -HULL_EDGE_PCL;
                    (
                        target,
                        out.after[attribute.index()],
                        Some(stop_sentence(out.stop, on_boundary, hold_others)),
                    )
                }
            };
        Ok(EditOutcome {
            attributes: out.after.0,
            basis,
            switched: out.state.basis != before,
            requested,
            reached,
            stop_reason,
        })
    }

    fn undo(&mut self) -> bool {
        let done = self.session.undo();
        if done {
            self.path.clear();
            self.switches.clear();
            self.refresh_table();
        }
        done
    }

    fn redo(&mut self) -> bool {
        let done = self.session.redo();
        if done {
            self.path.clear();
            self.switches.clear();
            self.refresh_table();
        }
        done
    }

    fn can_undo(&self) -> bool {
        self.session.history().can_undo()
    }

    fn can_redo(&self) -> bool {
        self.session.history().can_redo()
    }

    fn table(&self) -> Arc<BrdfTable> {
        let mut cached = self.table.borrow_mut();
        match &*cached {
            Some(t) => t.clone(),
            None => {
                let t = if self.session.is_original(self.session.current()) {
                    self.original.clone()
                } else {
                    Arc::new(self.session.table().0)
                };
                *cached = Some(t.clone());
                t
            }
        }
    }

    fn active_basis(&self) -> BasisKind {
        self.session.basis()
    }

    fn specularity(&self) -> f64 {
        self.session.current().specularity
    }

    fn thresholds(&self) -> (f64, f64) {
        let h = self.session.options().hysteresis;
        (h.up, h.down)
    }

    fn point(&self, basis: BasisKind) -> Vec5 {
        self.x_in(basis)
    }

    fn predict(&self, basis: BasisKind, attribute: Attribute, point: &Vec5) -> f64 {
        self.views.nets[basis].predict_one(attribute, point)
    }

    fn in_hull(&self, basis: BasisKind, point: &Vec5) -> bool {
        self.session.models().hull(basis).contains(point, 1e-9)
    }

    fn predict_plane(
        &self,
        basis: BasisKind,
        attribute: Attribute,
        through: &Vec5,
        axes: [usize; 2],
        xs: &[f64],
        ys: &[f64],
    ) -> Option<Vec<f64>> {
        let net = self.views.nets[basis].net(attribute);
        crate::panels::slices::geometry::rbf_plane_grid(net, through, axes, xs, ys)
    }

    fn hull_polytope(&self, basis: BasisKind) -> Option<Arc<Polytope>> {
        Some(self.views.hulls[basis].clone())
    }

    fn hull_shadow(&self, basis: BasisKind, axes: [usize; 2]) -> Option<Vec<[f64; 2]>> {
        let v = &self.views.vertices[basis];
        if v.is_empty() {
            return None;
        }
        let pts: Vec<[f64; 2]> = v.iter().map(|p| [p[axes[0]], p[axes[1]]]).collect();
        Some(crate::panels::slices::geometry::convex_hull_2d(&pts))
    }

    fn axis_range(&self, basis: BasisKind, axis: usize) -> (f64, f64) {
        // Ray-cast from the current point along ±axis to the hull's faces, with a margin.
        let hull = self.session.models().hull(basis);
        let from = self.x_in(basis);
        let reach = 4.0;
        let mut ends = [0.0f64; 2];
        for (k, sign) in [(0usize, -1.0f64), (1, 1.0)] {
            let mut to = from;
            to[axis] += sign * reach;
            let t = hull.max_step(&from, &to).clamp(0.0, 1.0);
            ends[k] = from[axis] + sign * reach * t;
        }
        let (lo, hi) = (ends[0], ends[1]);
        if hi - lo <= 1e-3 || hi.is_nan() || lo.is_nan() || !lo.is_finite() || !hi.is_finite() {
            return (from[axis] - 0.5, from[axis] + 0.5);
        }
        let m = 0.25 * (hi - lo);
        (lo - m, hi + m)
    }

    fn path(&self, basis: BasisKind) -> Vec<Vec5> {
        self.path
            .iter()
            .map(|p| if p.basis == basis { p.x } else { p.x_other })
            .collect()
    }

    fn switch_events(&self) -> Vec<SwitchEvent> {
        self.switches
            .iter()
            .map(|s| SwitchEvent {
                from: s.from,
                to: s.to,
                at_from: s.x_from,
                at_to: s.x_to,
                specularity: s.specularity,
            })
            .collect()
    }

    fn jump_to(&mut self, basis: BasisKind, point: Vec5) -> Result<(), String> {
        // EditSession moves by attribute targets: ask for all 14 predictions at the picked point.
        let preds = self.session.models().predict(basis, &point);
        let targets: Vec<(Attribute, f64)> = Attribute::ALL
            .iter()
            .map(|a| (*a, preds[a.index()].clamp(0.0, 1.0)))
            .collect();
        let out = self
            .session
            .edit_many(&targets)
            .map_err(|e| e.to_string())?;
        self.path = out.path.clone();
        self.switches = out.switches.clone();
        self.refresh_table();
        Ok(())
    }

    fn evaluation(&self) -> Option<BasisEvaluation> {
        match self.state_evaluation() {
            StateEvaluation::Original => None,
            StateEvaluation::Reconstruction {
                basis,
                coefficients,
                residual_weight,
                scale,
            } => Some(BasisEvaluation {
                basis,
                coefficients,
                residual_weight,
                scale,
            }),
        }
    }

    fn gpu_basis(&self, basis: BasisKind) -> Option<Arc<GpuBasis>> {
        Some(self.gpu.get(self.session.models(), basis))
    }

    fn residual(&self, basis: BasisKind) -> Option<&[f32]> {
        Some(&self.session.residual(basis).values)
    }

    fn eval(&self, wo_local: glam::DVec3, wi_local: glam::DVec3) -> [f32; 3] {
        if let Some(t) = &*self.table.borrow() {
            return t.eval(wo_local, wi_local);
        }
        // The cell `BrdfTable::eval` reads, without building the table.
        let Some(angles) = brdf_core::coords::lookup_angles(wi_local, wo_local) else {
            return [0.0; 3];
        };
        let grid = self.original.grid();
        let flat = grid.flat_index(grid.cell_of(angles));
        self.session
            .value_at(&self.state_evaluation(), flat)
            .unwrap_or([0.0; 3])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::panels::sliders::Shortfall;
    use softpca::ReachLimit;
    use softpca_edit::outcome::TargetReach;

    /// The slider's stopped-short sentence says the values once: the reason from softpca adds
    /// why and which bases were tried, not the values again.
    #[test]
    fn a_stopped_short_sentence_does_not_repeat_itself() {
        let r = TargetReach {
            attribute: Attribute::Glossy,
            requested: 0.88,
            reached: 0.86,
            limit: Some(ReachLimit::HullBoundary),
            bases_tried: vec![BasisKind::Soft, BasisKind::Full],
        };
        let s = Shortfall {
            attribute: Attribute::Glossy,
            requested: r.requested,
            reached: r.reached,
            reason: limit_reason(ReachLimit::HullBoundary, &r, &Holds::others(0.1)),
        }
        .sentence();
        assert_eq!(s.matches("0.88").count(), 1, "{s}");
        assert_eq!(s.matches("0.86").count(), 1, "{s}");
        assert!(s.contains(&ReachLimit::HullBoundary.describe()), "{s}");
        assert!(s.contains("both bases"), "{s}");
    }

    /// A stop to keep the look names the control that releases it: the body's and the class's
    /// boxes, a pin's lock; a value an earlier edit set says it is held there.
    #[test]
    fn a_stop_to_keep_the_look_names_the_control_that_goes_on() {
        let r = TargetReach {
            attribute: Attribute::Glossy,
            requested: 0.85,
            reached: 0.6,
            limit: None,
            bases_tried: vec![BasisKind::Soft],
        };
        let mut holds = Holds::others(0.1);
        holds.pins[Attribute::Fabric.index()] = true;
        for (limit, says) in [
            (ReachLimit::BodyColour, "untick “keep body colour”"),
            (ReachLimit::Class, "untick “keep class”"),
            (ReachLimit::Pinned(Attribute::Fabric), "unpin it (its lock)"),
            (
                ReachLimit::Pinned(Attribute::Metallic),
                "an earlier edit set",
            ),
        ] {
            let s = limit_reason(limit, &r, &holds);
            assert!(s.contains(says), "{limit:?}: {s}");
            assert!(s.ends_with("(tried the soft basis)"), "{limit:?}: {s}");
        }
    }
}
