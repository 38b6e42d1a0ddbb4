//! Options of an editing session ([`EditOptions`]) and how its start basis is chosen.

use super::solver::SolverOptions;
use super::switching::Hysteresis;
use serde::{Deserialize, Serialize};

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
    /// ([`super::EditState::hold_reference`]). 0 = Serrano's pure objective.
    pub hold_others: f64,
    /// Weight of the hold phase's pull toward the original material's point in the active basis,
    /// `λ‖x − x_o‖²` (pcL/100 units): the tie-breaker among points that hold the others equally
    /// well. Toward the original rather than each edit's start, so that edits of different
    /// attributes in turn do not drift (a run of edits of the same attribute is path-independent
    /// by construction: [`super::EditState::run`]).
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
    /// Reach switching: when the reach phase ends farther than this (RMS over the targets) from
    /// the targets in the active basis, the end point navigated to the other basis is tried
    /// there, whatever the specularity did. 0 disables it.
    #[serde(default = "default_stall_gap")]
    pub stall_gap: f64,
    /// A stall switch is taken only if the other basis ends at least this much closer (RMS over
    /// the targets) than the stalled leg, so that noise between the two networks does not switch.
    #[serde(default = "default_stall_gain")]
    pub stall_gain: f64,
    /// A reach switch is tried only where the navigated point lies within this distance
    /// (pcL/100) of the other basis' hull (default 10: effectively always).
    #[serde(default = "default_stall_hull_tol")]
    pub stall_hull_tol: f64,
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
    /// Start the hold phase from the best point of the targets' level set between rated
    /// materials (and the original) when it holds better than the reach point, rather than only
    /// descending from the reach point. Off by default: it finds much lower drift where the
    /// level set has a better region elsewhere (MERL beige fabric made glossy 0.85 stays a
    /// plastic, metallic 0.11 → 0.41, instead of turning metallic, 0.88), but it lands near rated
    /// materials whose θh profile may carry a ring (coarse beige fabric at glossy 0.92: a rise
    /// of 0.46 in log).
    #[serde(default)]
    pub global_hold_start: bool,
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

fn default_stall_hull_tol() -> f64 {
    // Effectively off: a navigated point is entered with the hull relaxed to contain it, so the
    // edit never moves it further out on any facet (measured: a 0.1 limit kept black fabric in
    // the soft basis at 27 % of a `soft` edit the full basis reaches fully).
    10.0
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
            reach_tolerance: default_reach_tolerance(),
            hold_penalty: default_hold_penalty(),
            hold_rounds: default_hold_rounds(),
            hold_tolerance: default_hold_tolerance(),
            global_hold_start: false,
            solver: SolverOptions::default(),
            energy_limit: 1.0,
            start_basis: StartBasis::Auto,
        }
    }
}
