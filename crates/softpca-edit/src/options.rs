//! Options of an editing session ([`EditOptions`]) and how its start basis is chosen.

use super::solver::SolverOptions;
use super::switching::Hysteresis;
use serde::{Deserialize, Serialize};
use softpca_perceptual::attributes::{ATTRIBUTE_COUNT, Attribute};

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
    /// Weight of keeping the other attributes at their held values (sum of squared changes): the
    /// original material's values, or the value each was last set to
    /// ([`crate::outcome::EditState::hold_reference`]). 0 = Serrano's pure objective.
    pub hold_others: f64,
    /// Weight of the hold phase's pull toward the original material's point in the active basis,
    /// `λ‖x − x_o‖²` (pcL/100 units): the tie-breaker among points that hold the others equally
    /// well. Toward the original rather than each edit's start, so that edits of different
    /// attributes in turn do not drift (a run of edits of the same attribute is path-independent
    /// by construction: [`crate::outcome::EditState::run`]).
    pub pull: f64,
    /// Switching thresholds.
    pub hysteresis: Hysteresis,
    /// σ of the residual fade `w = exp(−(d/σ)²)` (log-RMS units).
    pub residual_fade: f64,
    /// The offset carried across a switch is gone once the specularity has moved this factor
    /// away from the switch.
    pub offset_fade_factor: f64,
    /// Most basis switches along one run's path (threshold, reach and restart switches alike):
    /// with 1, a monotone drag changes basis at most once.
    pub max_switches: usize,
    /// Reach switching: when a step of the edit ends farther than this (RMS over the targets)
    /// from its level in the active basis, the end point navigated to the other basis is tried
    /// there, whatever the specularity did. 0 disables it.
    #[serde(default = "default_stall_gap")]
    pub stall_gap: f64,
    /// A stall switch is taken only if the other basis ends at least this much closer (RMS over
    /// the targets) than the stalled leg, so that noise between the two networks does not switch.
    #[serde(default = "default_stall_gain")]
    pub stall_gain: f64,
    /// A target counts as reached within this distance (attribute units); a step of the edit
    /// that ends farther than this from its level stops the path there.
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
    /// Hold the material's body colour (the lightness of the table away from the specular peak,
    /// [`crate::body`]) as well as the attributes: on by default, so a fabric asked to be glossy
    /// gains a highlight and keeps its colour instead of turning into a dark metal. Edits of an
    /// attribute that means a change of body ([`Attribute::changes_body`]: metallic, tint of
    /// reflections) hold it lightly, so the body changes no more than the value asked needs, and
    /// its band only the other way (up may darken, not lighten; down the reverse); edits of
    /// *bright*, the body's lightness, do not hold it.
    #[serde(default = "default_true")]
    pub hold_body: bool,
    /// Weight of the body term `w_b·(ln Y_body − ln Y_body,start)²` (log units: a 20 % change of
    /// lightness costs `w_b·0.033`).
    #[serde(default = "default_body_weight")]
    pub body_weight: f64,
    /// The most the body lightness may change by in an edit that holds it (a ratio ≥ 1; default
    /// 1.331, ±10 % in L*): where
    /// the asked value is only reachable beyond it, the edit stops there and says so
    /// ([`crate::outcome::ReachLimit::BodyColour`]).
    #[serde(default = "default_body_band")]
    pub body_band: f64,
    /// Keep the material's class: an edit of the highlight ([`Attribute::shapes_highlight`]:
    /// glossy, strength or sharpness of reflections) that does not also ask for a change of body
    /// ([`Attribute::changes_body`]) keeps *metallic* from moving more than
    /// [`EditOptions::class_band`] toward the other class (up for a material reading below 0.5,
    /// down for a metal), so a fabric asked to be glossy becomes a glossy fabric or plastic, not
    /// a metal. Where it cannot go further without, it stops and says so.
    #[serde(default = "default_true")]
    pub hold_class: bool,
    /// How far *metallic* may move in an edit that keeps the class.
    #[serde(default = "default_class_band")]
    pub class_band: f64,
    /// Weight of *metallic*'s hold in an edit that keeps the class.
    #[serde(default = "default_class_weight")]
    pub class_weight: f64,
    /// How far a pinned or set attribute may move before the edit stops (it is held with
    /// [`EditOptions::pin_weight`] within that).
    #[serde(default = "default_pin_band")]
    pub pin_band: f64,
    /// Attributes held firmly (weight [`EditOptions::pin_weight`]) besides those the user has
    /// set ([`crate::outcome::EditState::set_attributes`]): "glossier, not metallic".
    #[serde(default)]
    pub pins: Pins,
    /// Weight of a pinned or set attribute's hold (the others have `hold_others`).
    #[serde(default = "default_pin_weight")]
    pub pin_weight: f64,
    /// Step of the continuation in the value asked: an edit follows the constrained optimum from
    /// the run's start to the target through targets this far apart, each step warm-started from
    /// the last, so neighbouring values land on neighbouring materials.
    #[serde(default = "default_step")]
    pub step: f64,
    /// Optimiser settings.
    pub solver: SolverOptions,
    /// Largest allowed directional albedo of a produced table.
    pub energy_limit: f64,
    /// How the start basis is chosen.
    pub start_basis: StartBasis,
}

fn default_true() -> bool {
    true
}

fn default_body_weight() -> f64 {
    3.0
}

fn default_body_band() -> f64 {
    // ±10 % in L* (L* ∝ Y^⅓): 1.1³.
    1.331
}

fn default_class_band() -> f64 {
    0.25
}

fn default_class_weight() -> f64 {
    1.0
}

fn default_pin_band() -> f64 {
    0.1
}

fn default_pin_weight() -> f64 {
    10.0
}

fn default_step() -> f64 {
    0.05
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

impl Default for EditOptions {
    fn default() -> Self {
        EditOptions {
            hold_others: 0.1,
            pull: 0.01,
            hysteresis: Hysteresis::default(),
            residual_fade: 1.0,
            offset_fade_factor: 4.0,
            max_switches: 1,
            stall_gap: default_stall_gap(),
            stall_gain: default_stall_gain(),
            reach_tolerance: default_reach_tolerance(),
            hold_penalty: default_hold_penalty(),
            hold_rounds: default_hold_rounds(),
            hold_tolerance: default_hold_tolerance(),
            hold_body: true,
            body_weight: default_body_weight(),
            body_band: default_body_band(),
            hold_class: true,
            class_band: default_class_band(),
            class_weight: default_class_weight(),
            pin_band: default_pin_band(),
            pins: Pins::default(),
            pin_weight: default_pin_weight(),
            step: default_step(),
            solver: SolverOptions::default(),
            energy_limit: 1.0,
            start_basis: StartBasis::Auto,
        }
    }
}

/// A set of attributes held firmly by an edit ([`EditOptions::pins`]); serialised as the list of
/// their keys.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(from = "Vec<Attribute>", into = "Vec<Attribute>")]
pub struct Pins(u16);

impl Pins {
    /// No attribute pinned.
    pub const NONE: Pins = Pins(0);

    /// Whether `a` is pinned.
    pub fn contains(&self, a: Attribute) -> bool {
        self.0 & (1 << a.index()) != 0
    }

    /// Pin `a`.
    pub fn insert(&mut self, a: Attribute) {
        self.0 |= 1 << a.index();
    }

    /// Unpin `a`.
    pub fn remove(&mut self, a: Attribute) {
        self.0 &= !(1 << a.index());
    }

    /// The pinned attributes, in [`Attribute::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = Attribute> + '_ {
        Attribute::ALL.into_iter().filter(|a| self.contains(*a))
    }

    /// Whether nothing is pinned.
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }
}

impl FromIterator<Attribute> for Pins {
    fn from_iter<I: IntoIterator<Item = Attribute>>(iter: I) -> Self {
        let mut p = Pins::NONE;
        for a in iter {
            p.insert(a);
        }
        p
    }
}

impl From<Vec<Attribute>> for Pins {
    fn from(v: Vec<Attribute>) -> Self {
        v.into_iter().collect()
    }
}

impl From<Pins> for Vec<Attribute> {
    fn from(p: Pins) -> Self {
        p.iter().collect()
    }
}

const _: () = assert!(ATTRIBUTE_COUNT <= 16);
