//! When the editor changes basis, and what value a user sees near the frontier.
//!
//! - **Trigger** (paper §5): the exact single-cell specularity of each accepted iterate. In the soft
//!   basis a step that takes it from below `up` to `≥ up` switches to full; in the full basis a step
//!   from `≥ down` to `< down` switches to soft. The hysteresis band `[down, up)` (default
//!   [0.35, 0.4)) keeps an edit from ping-ponging. Only *crossings* switch: a session that was
//!   started in a basis against the rule (`--start-basis fit|full|soft`) stays there until the
//!   specularity crosses the threshold of that basis.
//! - **Continuity**: the two bases' networks disagree at the frontier (beige fabric reads glossy
//!   0.49 in soft and 0.33 in full), so the slider would jump at a switch. A blend of the two
//!   predictions across the band `[down, up]` is continuous, but it has to go from one network to
//!   the other within Δs = 0.05, and where the new basis reads lower that is a wall the optimiser
//!   cannot climb (measured: blue fabric's metallic edit stalled at s = 0.350, the band's edge).
//!   Instead the session carries an **offset** across each switch ([`CarriedOffset`]): the jump
//!   is stored and added back, fading out once the specularity has moved a factor 4 away from
//!   the switch into the new basis' domain. The displayed value is continuous at the switch by
//!   construction (numerically: ≤ 1e-9), the optimiser sees the same displayed value, and the
//!   slope the fade adds is spread over a factor 4 of specularity instead of 0.05.
//! - **Reach** (`SwitchReason::Stall` in the session): a threshold is not the only reason to switch.
//!   On the MERL grid the soft basis' networks cannot lift beige fabric past glossy ≈ 0.44: the
//!   edit converges at specularity 0.24, short of 0.4, and would never switch. When the reach
//!   phase ends short of its targets in the active basis, the session runs it from the navigated
//!   point in the other basis and switches there if that ends measurably closer, whatever the
//!   specularity did. The carried offset keeps the displayed value continuous as for a threshold
//!   switch, and the way back gets the band's relative hysteresis from the switch point
//!   ([`CarriedOffset::return_level`]) so such a switch below `down` does not ping-pong.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};
use softpca_basis::basis::BasisKind;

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
}

/// The offset carried across a basis switch so the displayed attributes do not jump: at a switch
/// the session stores `offset = displayed_before − prediction_after` per attribute and the
/// specularity `anchor` of the switch; afterwards the displayed value is
/// `prediction + fade(s)·offset`. The fade is 1 on the frontier side of the anchor and falls
/// smoothly (C¹) to 0 once the specularity has moved a factor `factor` away from it, deeper into
/// the new basis' domain (up for full, down for soft).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CarriedOffset {
    /// Per attribute, `Attribute::ALL` order.
    pub offset: [f64; softpca_perceptual::attributes::ATTRIBUTE_COUNT],
    /// Specularity at the switch (0 = no offset).
    pub anchor: f64,
    /// After a stall switch (which lands outside the new basis' own side of the band): the
    /// specularity at which the session may switch back by threshold, the switch point scaled by
    /// the band's ratio (`anchor·down/up` in full, `anchor·up/down` in soft), so the return
    /// keeps the same relative hysteresis instead of ping-ponging at the ordinary threshold.
    #[serde(default)]
    pub return_level: Option<f64>,
}

impl CarriedOffset {
    /// The thresholds in effect in basis `active` with this carry (see `return_level`).
    pub fn effective(&self, h: &Hysteresis, active: BasisKind) -> Hysteresis {
        match (self.return_level, active) {
            (Some(r), BasisKind::Full) => Hysteresis {
                up: h.up,
                down: h.down.min(r),
            },
            (Some(r), BasisKind::Soft) => Hysteresis {
                up: h.up.max(r),
                down: h.down,
            },
            (None, _) => *h,
        }
    }

    /// Fade weight at specularity `s` in basis `active`, and `d weight / ds`.
    pub fn fade(&self, active: BasisKind, s: f64, factor: f64) -> (f64, f64) {
        if self.anchor <= 0.0 || s <= 0.0 || !s.is_finite() {
            return (if self.anchor > 0.0 { 1.0 } else { 0.0 }, 0.0);
        }
        let lf = factor.max(1.0 + 1e-9).ln();
        let (u, du) = match active {
            BasisKind::Full => ((s / self.anchor).ln() / lf, 1.0 / (s * lf)),
            BasisKind::Soft => ((self.anchor / s).ln() / lf, -1.0 / (s * lf)),
        };
        if u <= 0.0 {
            return (1.0, 0.0);
        }
        if u >= 1.0 {
            return (0.0, 0.0);
        }
        (1.0 - u * u * (3.0 - 2.0 * u), -6.0 * u * (1.0 - u) * du)
    }

    /// Whether any offset is carried.
    pub fn is_active(&self) -> bool {
        self.anchor > 0.0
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
        assert_eq!(
            h.crossing(BasisKind::Soft, 0.3, 0.41),
            Some(BasisKind::Full)
        );
        assert_eq!(h.crossing(BasisKind::Soft, 0.3, 0.39), None);
        // In the band nothing happens in either basis.
        assert_eq!(h.crossing(BasisKind::Full, 0.45, 0.36), None);
        assert_eq!(
            h.crossing(BasisKind::Full, 0.36, 0.34),
            Some(BasisKind::Soft)
        );
        // A soft session started above the threshold does not switch until it crosses.
        assert_eq!(h.crossing(BasisKind::Soft, 0.6, 0.7), None);
        assert_eq!(h.start_basis(0.4), BasisKind::Full);
        assert_eq!(h.start_basis(0.39), BasisKind::Soft);
        assert!(Hysteresis::new(0.4, 0.35).is_err());
        assert!(Hysteresis::new(0.0, 0.35).is_err());
        assert!(Hysteresis::new(0.3, 0.3).is_ok());
    }

    #[test]
    fn carried_offset_fades_smoothly_away_from_the_anchor() {
        let c = CarriedOffset {
            offset: [0.1; softpca_perceptual::attributes::ATTRIBUTE_COUNT],
            anchor: 0.4,
            return_level: None,
        };
        // Full: 1 at and below the anchor, 0 from 4× the anchor, C¹ in between.
        assert_eq!(c.fade(BasisKind::Full, 0.3, 4.0), (1.0, 0.0));
        assert_eq!(c.fade(BasisKind::Full, 1.6, 4.0).0, 0.0);
        assert!((c.fade(BasisKind::Full, 0.8, 4.0).0 - 0.5).abs() < 1e-12);
        // Soft: mirrored.
        assert_eq!(c.fade(BasisKind::Soft, 0.5, 4.0), (1.0, 0.0));
        assert_eq!(c.fade(BasisKind::Soft, 0.1, 4.0).0, 0.0);
        for kind in [BasisKind::Full, BasisKind::Soft] {
            for i in 1..200 {
                let s = 0.05 + 2.0 * i as f64 / 200.0;
                let e = 1e-7;
                let fd = (c.fade(kind, s + e, 4.0).0 - c.fade(kind, s - e, 4.0).0) / (2.0 * e);
                assert!((fd - c.fade(kind, s, 4.0).1).abs() < 1e-4, "{kind} {s}");
            }
        }
        assert_eq!(
            CarriedOffset::default().fade(BasisKind::Full, 1.0, 4.0),
            (0.0, 0.0)
        );
    }

    #[test]
    fn return_level_widens_the_band_after_a_stall_switch() {
        let h = Hysteresis::default();
        let mut c = CarriedOffset {
            anchor: 0.1,
            return_level: Some(0.1 * h.down / h.up),
            ..CarriedOffset::default()
        };
        let e = c.effective(&h, BasisKind::Full);
        assert_eq!(e.up, h.up);
        assert!((e.down - 0.0875).abs() < 1e-12);
        // Rising above 0.35 and falling back below it no longer switches back.
        assert_eq!(e.crossing(BasisKind::Full, 0.36, 0.2), None);
        assert_eq!(
            e.crossing(BasisKind::Full, 0.09, 0.08),
            Some(BasisKind::Soft)
        );
        // Never narrower than the configured band, and the soft side mirrors it.
        c.return_level = Some(0.5);
        assert_eq!(c.effective(&h, BasisKind::Full), h);
        c.return_level = Some(2.0);
        assert_eq!(c.effective(&h, BasisKind::Soft).up, 2.0);
        c.return_level = None;
        assert_eq!(c.effective(&h, BasisKind::Soft), h);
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
