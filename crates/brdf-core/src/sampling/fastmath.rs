//! Branch-light polynomial `acos`, angle and small-angle `sin`/`cos` for the sampler's hot paths
//! (a sampler call spent most of its time in libm). Each has a stated absolute error bound,
//! checked against libm in the tests; callers that must agree with libm-based code (the table
//! lookup) decide near a bin edge with libm or the reference computation.

use std::f64::consts::{FRAC_PI_2, PI};

/// Bound on `|acos_approx(x) − acos(x)|` (rad) over [−1, 1] (Abramowitz & Stegun 4.4.46 is
/// 2e-8; the test checks half the bound).
pub(crate) const ACOS_ERR: f64 = 5e-8;
/// Bound on `|angle_approx(x, y) − atan2(y, x)|` (rad) for `y ≥ 0`.
pub(crate) const ANGLE_ERR: f64 = 5e-8;

/// `acos(x)` for `x ∈ [−1, 1]` (clamped) within [`ACOS_ERR`] (A&S 4.4.46).
#[inline]
pub(crate) fn acos_approx(x: f64) -> f64 {
    let x = x.clamp(-1.0, 1.0);
    let a = x.abs();
    let p = -0.001_262_491_1;
    let p = p * a + 0.006_670_090_1;
    let p = p * a - 0.017_088_125_6;
    let p = p * a + 0.030_891_881_0;
    let p = p * a - 0.050_174_304_6;
    let p = p * a + 0.088_978_987_4;
    let p = p * a - 0.214_598_801_6;
    let p = p * a + 1.570_796_305_0;
    let r = (1.0 - a).sqrt() * p;
    if x >= 0.0 { r } else { PI - r }
}

/// `atan(t)` for `t ∈ [0, 1]` (A&S 4.4.49, 2e-8).
#[inline]
fn atan_unit(t: f64) -> f64 {
    let t2 = t * t;
    let p = 0.002_866_225_7;
    let p = p * t2 - 0.016_165_736_7;
    let p = p * t2 + 0.042_909_613_8;
    let p = p * t2 - 0.075_289_640_0;
    let p = p * t2 + 0.106_562_639_3;
    let p = p * t2 - 0.142_088_994_4;
    let p = p * t2 + 0.199_935_508_5;
    let p = p * t2 - 0.333_331_452_8;
    t * (1.0 + p * t2)
}

/// `atan2(y, x)` for `y ≥ 0` (an angle in [0, π]) within [`ANGLE_ERR`]; 0 for the origin.
#[inline]
pub(crate) fn angle_approx(x: f64, y: f64) -> f64 {
    let ax = x.abs();
    if ax >= y {
        if ax == 0.0 {
            return 0.0;
        }
        let a = atan_unit(y / ax);
        if x >= 0.0 { a } else { PI - a }
    } else {
        let a = atan_unit(ax / y);
        if x >= 0.0 {
            FRAC_PI_2 - a
        } else {
            FRAC_PI_2 + a
        }
    }
}

/// Bound on `|acos_coarse(x) − acos(x)|` (rad) over [−1, 1] (A&S 4.4.45 is 6.7e-5).
pub(crate) const ACOS_COARSE_ERR: f64 = 1e-4;
/// Bound on `|angle_coarse(x, y) − atan2(y, x)|` (rad) for `y ≥ 0` (A&S 4.4.47 is 1e-5).
pub(crate) const ANGLE_COARSE_ERR: f64 = 2e-5;

/// `acos(x)` for `x ∈ [−1, 1]` (clamped) within [`ACOS_COARSE_ERR`] (A&S 4.4.45, four terms):
/// for bin indices whose edges are decided by a guard of that width.
#[inline]
pub(crate) fn acos_coarse(x: f64) -> f64 {
    let x = x.clamp(-1.0, 1.0);
    let a = x.abs();
    let p = -0.018_729_3;
    let p = p * a + 0.074_261_0;
    let p = p * a - 0.212_114_4;
    let p = p * a + 1.570_728_8;
    let r = (1.0 - a).sqrt() * p;
    // x < 0: π − r, without a branch.
    let neg = (x < 0.0) as u8 as f64;
    neg * PI + (1.0 - 2.0 * neg) * r
}

/// `atan(t)` for `t ∈ [0, 1]` (A&S 4.4.47, 1e-5).
#[inline]
fn atan_unit_coarse(t: f64) -> f64 {
    let t2 = t * t;
    let p = 0.020_835_1;
    let p = p * t2 - 0.085_133_0;
    let p = p * t2 + 0.180_141_0;
    let p = p * t2 - 0.330_299_5;
    let p = p * t2 + 0.999_866_0;
    t * p
}

/// `atan2(y, x)` for `y ≥ 0` within [`ANGLE_COARSE_ERR`]; 0 for the origin.
#[inline]
pub(crate) fn angle_coarse(x: f64, y: f64) -> f64 {
    let ax = x.abs();
    // One division either way, the smaller over the larger, and no data-dependent branch (the
    // octant of a random direction is unpredictable).
    let num = ax.min(y);
    let den = ax.max(y).max(f64::MIN_POSITIVE);
    let a = atan_unit_coarse(num / den);
    let swap = (ax < y) as u8 as f64;
    let a = swap * FRAC_PI_2 + (1.0 - 2.0 * swap) * a;
    let neg = (x < 0.0) as u8 as f64;
    neg * PI + (1.0 - 2.0 * neg) * a
}

/// A monotone stand-in for the angle of `(x, y)`, `y ≥ 0`, in [0, 2] (no trigonometry: the
/// "diamond angle"); 0 for the origin. Used only to look up a guide table; bins are decided by
/// exact comparisons.
#[inline]
pub(crate) fn pseudo_angle(x: f64, y: f64) -> f64 {
    let t = y / (x.abs() + y).max(f64::MIN_POSITIVE);
    let neg = (x < 0.0) as u8 as f64;
    2.0 * neg + (1.0 - 2.0 * neg) * t
}

/// `(sin x, cos x)` for `x ∈ [0, 0.1]` (Taylor to x⁷ / x⁸: error below 3e-15).
#[inline]
pub(crate) fn sin_cos_small(x: f64) -> (f64, f64) {
    let x2 = x * x;
    // Horner in x² with the reciprocal factorial ratios as constants (no divisions).
    let s = 1.0 - x2 * (1.0 / 42.0);
    let s = 1.0 - x2 * (1.0 / 20.0) * s;
    let s = x * (1.0 - x2 * (1.0 / 6.0) * s);
    let c = 1.0 - x2 * (1.0 / 56.0);
    let c = 1.0 - x2 * (1.0 / 30.0) * c;
    let c = 1.0 - x2 * (1.0 / 12.0) * c;
    let c = 1.0 - x2 * 0.5 * c;
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approximations_are_within_their_bounds() {
        let (mut e_acos, mut e_angle, mut e_sc) = (0.0f64, 0.0f64, 0.0f64);
        let (mut c_acos, mut c_angle) = (0.0f64, 0.0f64);
        let mut last_pseudo = -1.0;
        let n = 200_000;
        for k in 0..=n {
            let x = -1.0 + 2.0 * k as f64 / n as f64;
            e_acos = e_acos.max((acos_approx(x) - x.acos()).abs());
            // Near ±1 too, where acos is steep.
            let y = 1.0 - (k as f64 / n as f64).powi(6);
            e_acos = e_acos.max((acos_approx(y) - y.acos()).abs());
            e_acos = e_acos.max((acos_approx(-y) - (-y).acos()).abs());
            for v in [x, y, -y] {
                c_acos = c_acos.max((acos_coarse(v) - v.acos()).abs());
            }
            let phi = PI * k as f64 / n as f64;
            let (s, c) = phi.sin_cos();
            for r in [1e-9, 0.3, 1.0, 7.0] {
                e_angle = e_angle.max((angle_approx(c * r, s * r) - (s * r).atan2(c * r)).abs());
                c_angle = c_angle.max((angle_coarse(c * r, s * r) - (s * r).atan2(c * r)).abs());
            }
            // The pseudo-angle is non-decreasing in the angle.
            let p = pseudo_angle(c, s);
            assert!(p >= last_pseudo && p <= 2.0, "{phi} {p} {last_pseudo}");
            last_pseudo = p;
            let x = 0.1 * k as f64 / n as f64;
            let (s, c) = sin_cos_small(x);
            let (s0, c0) = x.sin_cos();
            e_sc = e_sc.max((s - s0).abs()).max((c - c0).abs());
        }
        eprintln!("max errors: acos {e_acos:.2e}, angle {e_angle:.2e}, sin/cos {e_sc:.2e}");
        assert!(e_acos < ACOS_ERR / 2.0, "{e_acos}");
        assert!(e_angle < ANGLE_ERR / 2.0, "{e_angle}");
        assert!(e_sc < 3e-15, "{e_sc}");
        eprintln!("coarse: acos {c_acos:.2e}, angle {c_angle:.2e}");
        assert!(c_acos < ACOS_COARSE_ERR, "{c_acos}");
        assert!(c_angle < ANGLE_COARSE_ERR, "{c_angle}");
    }
}
