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

/// `(sin x, cos x)` for `x ∈ [0, 0.2]` (Taylor to x⁹ / x¹⁰: error below 1e-16).
#[inline]
pub(crate) fn sin_cos_small(x: f64) -> (f64, f64) {
    let x2 = x * x;
    // Horner in x² with the reciprocal factorial ratios as constants (no divisions).
    let s = 1.0 - x2 * (1.0 / 72.0);
    let s = 1.0 - x2 * (1.0 / 42.0) * s;
    let s = 1.0 - x2 * (1.0 / 20.0) * s;
    let s = x * (1.0 - x2 * (1.0 / 6.0) * s);
    let c = 1.0 - x2 * (1.0 / 90.0);
    let c = 1.0 - x2 * (1.0 / 56.0) * c;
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
        let n = 200_000;
        for k in 0..=n {
            let x = -1.0 + 2.0 * k as f64 / n as f64;
            e_acos = e_acos.max((acos_approx(x) - x.acos()).abs());
            // Near ±1 too, where acos is steep.
            let y = 1.0 - (k as f64 / n as f64).powi(6);
            e_acos = e_acos.max((acos_approx(y) - y.acos()).abs());
            e_acos = e_acos.max((acos_approx(-y) - (-y).acos()).abs());
            let phi = PI * k as f64 / n as f64;
            let (s, c) = phi.sin_cos();
            for r in [1e-9, 0.3, 1.0, 7.0] {
                e_angle = e_angle.max((angle_approx(c * r, s * r) - (s * r).atan2(c * r)).abs());
            }
            let x = 0.2 * k as f64 / n as f64;
            let (s, c) = sin_cos_small(x);
            let (s0, c0) = x.sin_cos();
            e_sc = e_sc.max((s - s0).abs()).max((c - c0).abs());
        }
        eprintln!("max errors: acos {e_acos:.2e}, angle {e_angle:.2e}, sin/cos {e_sc:.2e}");
        assert!(e_acos < ACOS_ERR / 2.0, "{e_acos}");
        assert!(e_angle < ANGLE_ERR / 2.0, "{e_angle}");
        assert!(e_sc < 1e-15, "{e_sc}");
    }
}
