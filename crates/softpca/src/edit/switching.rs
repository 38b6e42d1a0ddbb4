//! When the editor changes basis, and what value a user sees near the frontier.
//!
//! - **Trigger** (paper §5): the exact single-cell specularity of each accepted iterate. In the soft
//!   basis a step that takes it from below `up` to `≥ up` switches to full; in the full basis a step
//!   from `≥ down` to `< down` switches to soft. The hysteresis band `[down, up)` (default
//!   [0.35, 0.4)) keeps an edit from ping-ponging. Only *crossings* switch: a session that was
//!   started in a basis against the rule (`--start-basis fit|full|soft`) stays there until the
//!   specularity crosses the threshold of that basis.
//! - **Continuity**: the two bases' networks disagree at the frontier (beige fabric reads glossy
//!   0.49 in soft and 0.33 in full), so the displayed — and optimised — attribute is the blend
//!   `ã = (1 − β(s))·a_soft + β(s)·a_full` with `β` a C¹ smoothstep of the specularity `s` over the
//!   band: 0 below `down`, 1 at and above `up`. At an upward switch `s = up`, so `ã = a_full`
//!   on both sides; at a downward switch `s = down`, `ã = a_soft` on both sides. `ã` depends only
//!   on the material (its specularity and its coordinates in both bases), not on the path, so a
//!   slider dragged back and forth retraces its values.

use crate::basis::BasisKind;
use serde::{Deserialize, Serialize};

/// The specularity thresholds of the basis switch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hysteresis {
    /// Soft → full when the specularity rises to this (paper: 0.4).
    pub up: f64,
    /// Full → soft when the specularity falls below this (paper: 0.35).
    pub down: f64,
}

impl Default for Hysteresis {
    fn default() -> Self {
        Hysteresis {
            up: 0.4,
            down: 0.35,
        }
    }
}

/// Invalid thresholds.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("hysteresis needs 0 < down ≤ up, finite; got down = {down}, up = {up}")]
pub struct HysteresisError {
    /// Lower threshold given.
    pub down: f64,
    /// Upper threshold given.
    pub up: f64,
}

impl Hysteresis {
    /// Checked thresholds (`0 < down ≤ up`).
    pub fn new(down: f64, up: f64) -> Result<Hysteresis, HysteresisError> {
        if !(down.is_finite() && up.is_finite() && down > 0.0 && down <= up) {
            return Err(HysteresisError { down, up });
        }
        Ok(Hysteresis { up, down })
    }

    /// The basis the paper's start rule picks for a material of specularity `s` (full iff
    /// `s ≥ up`, i.e. the 0.4 threshold).
    pub fn start_basis(&self, s: f64) -> BasisKind {
        if s >= self.up {
            BasisKind::Full
        } else {
            BasisKind::Soft
        }
    }

    /// Whether the step `s_prev → s_next` made in basis `active` crosses its switching threshold,
    /// and to which basis it switches.
    pub fn crossing(&self, active: BasisKind, s_prev: f64, s_next: f64) -> Option<BasisKind> {
        match active {
            BasisKind::Soft if s_prev < self.up && s_next >= self.up => Some(BasisKind::Full),
            BasisKind::Full if s_prev >= self.down && s_next < self.down => Some(BasisKind::Soft),
            _ => None,
        }
    }

    /// The threshold basis `active` switches at.
    pub fn threshold(&self, active: BasisKind) -> f64 {
        match active {
            BasisKind::Soft => self.up,
            BasisKind::Full => self.down,
        }
    }

    /// Weight `β(s)` of the full basis' prediction in the displayed attribute value, and `dβ/ds`.
    /// A C¹ smoothstep over `[down, up]`; a step at `up` when the band is empty.
    pub fn full_weight(&self, s: f64) -> (f64, f64) {
        let w = self.up - self.down;
        if s >= self.up {
            return (1.0, 0.0);
        }
        if s <= self.down || w <= 0.0 {
            return (0.0, 0.0);
        }
        let t = (s - self.down) / w;
        (t * t * (3.0 - 2.0 * t), 6.0 * t * (1.0 - t) / w)
    }
}

/// Find the crossing of a monotone-in-the-bracket scalar function by bisection: `f(0)` and `f(1)`
/// are on opposite sides of `level` (as given by `below0`); returns `t` in `[0, 1]` on the far
/// side (`f(t)` on the same side as `f(1)`), within `tol`.
pub fn bisect(mut f: impl FnMut(f64) -> f64, level: f64, tol: f64, max_steps: usize) -> f64 {
    let below0 = f(0.0) < level;
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..max_steps {
        if hi - lo <= tol {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if (f(mid) < level) == below0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossings_follow_the_hysteresis() {
        let h = Hysteresis::default();
        assert_eq!(h.crossing(BasisKind::Soft, 0.3, 0.41), Some(BasisKind::Full));
        assert_eq!(h.crossing(BasisKind::Soft, 0.3, 0.39), None);
        // In the band nothing happens in either basis.
        assert_eq!(h.crossing(BasisKind::Full, 0.45, 0.36), None);
        assert_eq!(h.crossing(BasisKind::Full, 0.36, 0.34), Some(BasisKind::Soft));
        // A soft session started above the threshold does not switch until it crosses.
        assert_eq!(h.crossing(BasisKind::Soft, 0.6, 0.7), None);
        assert_eq!(h.start_basis(0.4), BasisKind::Full);
        assert_eq!(h.start_basis(0.39), BasisKind::Soft);
        assert!(Hysteresis::new(0.4, 0.35).is_err());
        assert!(Hysteresis::new(0.0, 0.35).is_err());
        assert!(Hysteresis::new(0.3, 0.3).is_ok());
    }

    #[test]
    fn full_weight_is_c1_and_spans_the_band() {
        let h = Hysteresis::default();
        assert_eq!(h.full_weight(0.2), (0.0, 0.0));
        assert_eq!(h.full_weight(0.4), (1.0, 0.0));
        assert_eq!(h.full_weight(5.0), (1.0, 0.0));
        let (mid, _) = h.full_weight(0.375);
        assert!((mid - 0.5).abs() < 1e-12);
        // Derivative matches finite differences, and vanishes at both ends (C¹).
        for i in 1..50 {
            let s = 0.35 + 0.05 * i as f64 / 50.0;
            let e = 1e-7;
            let fd = (h.full_weight(s + e).0 - h.full_weight(s - e).0) / (2.0 * e);
            assert!((fd - h.full_weight(s).1).abs() < 1e-5);
        }
        assert!(h.full_weight(0.35 + 1e-9).1 < 1e-5);
        assert!(h.full_weight(0.4 - 1e-9).1 < 1e-5);
        // Monotone.
        let mut last = 0.0;
        for i in 0..=100 {
            let w = h.full_weight(0.3 + 0.15 * i as f64 / 100.0).0;
            assert!(w >= last);
            last = w;
        }
    }

    #[test]
    fn bisection_finds_the_crossing() {
        let t = bisect(|t| 0.2 + 0.5 * t * t, 0.4, 1e-12, 80);
        assert!((0.2 + 0.5 * t * t - 0.4).abs() < 1e-9);
        assert!(0.2 + 0.5 * t * t >= 0.4);
        // Downward.
        let t = bisect(|t| 1.0 - t, 0.35, 1e-12, 80);
        assert!((t - 0.65).abs() < 1e-9 && 1.0 - t < 0.35);
    }
}
