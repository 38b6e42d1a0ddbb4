//! What an edit produces: states, the path, switch events, how far each target got
//! ([`TargetReach`]) and the [`EditOutcome`]; how a state's table is evaluated.

use super::options::StartBasis;
use super::polytope::Vec5;
use super::solver::StopReason;
use super::switching::CarriedOffset;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{BasisKind, Coefficients, NUM_COORDS};
use softpca_perceptual::attributes::AttributeValues;
use softpca_perceptual::attributes::{ATTRIBUTE_COUNT, Attribute};

/// How a state's table is evaluated cell by cell (see [`EditSession::evaluation_of`](crate::session::EditSession::evaluation_of)): what a
/// renderer needs to show an edit without the table being built (the editor's GPU preview uploads
/// the basis and the residual once and then only these few numbers per edit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StateEvaluation {
    /// No edit in effect: the original table itself.
    Original,
    /// On the cells the original holds valid and `basis` stores (row `r`), channel `c` is
    /// `scale · max((exp(offset[r] + w·res_c[r] + Σ_k a[k][c]·pc_k[r]) − ε)·inv_cos[r], 0)` with
    /// the basis' [`softpca_basis::basis::RowArrays`], `res` = [`EditSession::residual`](crate::session::EditSession::residual) and ε =
    /// [`softpca_basis::mapping::LOG_EPS`]; invalid elsewhere.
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

/// One point of the editing history.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EditState {
    /// Active basis.
    pub basis: BasisKind,
    /// Coefficients in the active basis.
    pub coefficients: Coefficients,
    /// Displayed attribute values (blended across the frontier band), `Attribute::ALL` order.
    pub attributes: AttributeValues,
    /// Specularity of the displayed table.
    pub specularity: f64,
    /// Offset carried across the last basis switch (see [`CarriedOffset`]).
    #[serde(default)]
    pub carry: CarriedOffset,
    /// What produced this state (`start`, `glossy=0.8`, …).
    pub label: String,
    /// The values the hold keeps the attributes an edit does not target at: the original
    /// material's values, except that each attribute the user has set since keeps the value it
    /// was set to (the reached value when a request fell short). Holding these rather than the
    /// values at the start of each edit makes the result independent of how the user got there
    /// (eight small steps and one jump to the same value end at the same material), and drift
    /// never accumulates over a series of edits. `None` (sessions saved before this field):
    /// [`EditState::attributes`].
    #[serde(default)]
    pub hold_reference: Option<[f64; ATTRIBUTE_COUNT]>,
    /// The run of edits this state ends: consecutive edits of the same attributes (a slider
    /// dragged in several motions, eight small steps) are each solved from the state the run
    /// began at, so the material depends only on the values asked, never on the steps taken to
    /// them. `None`: the state starts no run (the original, a navigated state, sessions saved
    /// before this field).
    #[serde(default)]
    pub run: Option<EditRun>,
    /// The attributes the user has set since the original, sorted: each is held firmly at the
    /// value it was set to ([`crate::options::EditOptions::pin_weight`]) by the edits of other attributes,
    /// so a second edit keeps the first.
    #[serde(default)]
    pub set_attributes: Vec<Attribute>,
}

/// Where a run of edits of the same attributes began ([`EditState::run`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EditRun {
    /// The attributes the run edits, sorted (stored as `attributes`).
    #[serde(rename = "attributes")]
    pub edited: Vec<Attribute>,
    /// The state the run's first edit started from (its own `run` is `None`).
    pub start: Box<EditState>,
}

impl EditState {
    /// See [`EditState::hold_reference`].
    pub fn hold_values(&self) -> [f64; ATTRIBUTE_COUNT] {
        self.hold_reference.unwrap_or(self.attributes.0)
    }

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
    /// The active basis ended short of the target (its networks cannot move the attribute
    /// further inside its hull) and the same table navigated to the other basis gets measurably
    /// closer there, whatever the specularity did.
    Stall,
    /// The run stopped short in its start basis and the same run, followed in the other basis
    /// from its start (navigated there without a carried offset), reaches further: that path
    /// takes over, and the displayed values jump once, by [`SwitchEvent::max_jump`].
    Restart,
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
    /// Going further would change the body colour by more than the edit allows
    /// ([`crate::options::EditOptions::body_band`]): the only materials reading further here are darker
    /// (or lighter) ones. Unpinning the body colour goes on.
    BodyColour,
    /// Going further would move an attribute the edit keeps (pinned, or set by an earlier edit)
    /// beyond its band.
    Pinned(Attribute),
    /// Going further would change the material's class (a non-metal would read as a metal, or a
    /// metal stop reading as one; [`crate::options::EditOptions::hold_class`]). Letting the class change
    /// goes on.
    Class,
}

impl ReachLimit {
    /// Whether the edit stopped to keep the look (the body colour, the class or a held
    /// attribute) rather than at the edge of what the models reach: releasing that hold goes on.
    pub fn keeps_look(&self) -> bool {
        matches!(
            self,
            ReachLimit::BodyColour | ReachLimit::Class | ReachLimit::Pinned(_)
        )
    }

    /// A plain-words reason.
    pub fn describe(&self) -> String {
        match self {
            ReachLimit::HullBoundary => "the edge of the space of rated real materials".into(),
            ReachLimit::NetworkRange => "no nearby rated material reads further".into(),
            ReachLimit::Iterations => "the optimiser ran out of iterations".into(),
            ReachLimit::BodyColour => {
                "going further would change the body colour; unpin it to go on".into()
            }
            ReachLimit::Class => "going further would turn it into a metal (or stop it being \
                                  one); let the class change to go on"
                .into(),
            ReachLimit::Pinned(a) => {
                format!(
                    "going further would move {}, which is held; unpin it to go on",
                    a.key()
                )
            }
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
    /// `None` when reached (within [`EditOptions::reach_tolerance`](crate::options::EditOptions::reach_tolerance)), else why it stopped short.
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
    /// Displayed attributes before (`before[Attribute::Glossy]`).
    pub before: AttributeValues,
    /// Displayed attributes after.
    pub after: AttributeValues,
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
