//! Rusinkiewicz half/difference coordinates ↔ incoming/outgoing directions in the local shading
//! frame (z = surface normal, x = tangent, y = bitangent). BRDFs in this crate only ever see
//! local-frame directions (`wi_local`, `wo_local`), as in pbrt.
//!
//! The conversion follows the reference MERL reader: `h = normalize(wi + wo)`,
//! `θh = acos(h.z)`, `φh = atan2(h.y, h.x)`; the difference vector is `wi` rotated by `−φh` about
//! the normal and then by `−θh` about the bitangent; `θd = acos(d.z)`, `φd = atan2(d.y, d.x)`.

use crate::merl::CellAngles;
use glam::DVec3;

/// Full Rusinkiewicz coordinates of a direction pair, radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfDiff {
    /// Half-vector elevation.
    pub theta_h_rad: f64,
    /// Half-vector azimuth.
    pub phi_h_rad: f64,
    /// Difference-vector elevation.
    pub theta_d_rad: f64,
    /// Difference-vector azimuth, in (−π, π].
    pub phi_d_rad: f64,
}

impl HalfDiff {
    /// The isotropic part (θh, θd, φd) a tabulated isotropic BRDF is indexed by.
    pub fn isotropic(&self) -> CellAngles {
        CellAngles {
            theta_h_rad: self.theta_h_rad,
            theta_d_rad: self.theta_d_rad,
            phi_d_rad: self.phi_d_rad,
        }
    }
}

/// Rotate `v` about `axis` (unit) by `angle_rad` (Rodrigues), as the reference reader does.
#[inline]
fn rotate_vector(v: DVec3, axis: DVec3, angle_rad: f64) -> DVec3 {
    let (s, c) = angle_rad.sin_cos();
    v * c + axis * (v.dot(axis) * (1.0 - c)) + axis.cross(v) * s
}

/// The isotropic angles a table lookup of the local-frame pair reads: `None` below either
/// horizon (`z ≤ 0`) or for a degenerate pair, where a tabulated BRDF is 0.
pub fn lookup_angles(wi_local: DVec3, wo_local: DVec3) -> Option<CellAngles> {
    if wi_local.z <= 0.0 || wo_local.z <= 0.0 {
        return None;
    }
    half_diff_from_dirs(wi_local, wo_local).map(|hd| hd.isotropic())
}

/// Half/difference coordinates of the local-frame direction pair (`wi_local`, `wo_local`).
/// Inputs need not be normalised; they must be non-zero. Returns `None` when `wi + wo` vanishes
/// (exactly opposite directions) or an input is not finite.
pub fn half_diff_from_dirs(wi_local: DVec3, wo_local: DVec3) -> Option<HalfDiff> {
    if !wi_local.is_finite() || !wo_local.is_finite() {
        return None;
    }
    let wi = wi_local.try_normalize()?;
    let wo = wo_local.try_normalize()?;
    let h = (wi + wo).try_normalize()?;
    let theta_h_rad = h.z.clamp(-1.0, 1.0).acos();
    let phi_h_rad = h.y.atan2(h.x);
    let normal = DVec3::Z;
    let bitangent = DVec3::Y;
    let tmp = rotate_vector(wi, normal, -phi_h_rad);
    let diff = rotate_vector(tmp, bitangent, -theta_h_rad);
    let theta_d_rad = diff.z.clamp(-1.0, 1.0).acos();
    let phi_d_rad = diff.y.atan2(diff.x);
    Some(HalfDiff {
        theta_h_rad,
        phi_h_rad,
        theta_d_rad,
        phi_d_rad,
    })
}

/// Local-frame unit directions (`wi_local`, `wo_local`) of the given half/difference angles
/// (inverse of [`half_diff_from_dirs`]).
pub fn dirs_from_half_diff(hd: HalfDiff) -> (DVec3, DVec3) {
    let (sd, cd) = hd.theta_d_rad.sin_cos();
    let (sp, cp) = hd.phi_d_rad.sin_cos();
    let diff = DVec3::new(sd * cp, sd * sp, cd);
    let wi = rotate_vector(
        rotate_vector(diff, DVec3::Y, hd.theta_h_rad),
        DVec3::Z,
        hd.phi_h_rad,
    );
    let (sh, ch) = hd.theta_h_rad.sin_cos();
    let (sph, cph) = hd.phi_h_rad.sin_cos();
    let h = DVec3::new(sh * cph, sh * sph, ch);
    let wo = 2.0 * wi.dot(h) * h - wi;
    (wi, wo)
}

/// Directions of isotropic angles with φh = 0 (the canonical pair used when tabulating).
pub fn dirs_from_angles(angles: CellAngles) -> (DVec3, DVec3) {
    dirs_from_half_diff(HalfDiff {
        theta_h_rad: angles.theta_h_rad,
        phi_h_rad: 0.0,
        theta_d_rad: angles.theta_d_rad,
        phi_d_rad: angles.phi_d_rad,
    })
}

/// Local-frame unit direction of spherical angles (θ from the normal, φ from the tangent).
pub fn dir_from_spherical(theta_rad: f64, phi_rad: f64) -> DVec3 {
    let (st, ct) = theta_rad.sin_cos();
    let (sp, cp) = phi_rad.sin_cos();
    DVec3::new(st * cp, st * sp, ct)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn half_diff_round_trip_from_angles() {
        let mut s = 7u64;
        for _ in 0..10_000 {
            let hd = HalfDiff {
                theta_h_rad: lcg(&mut s) * FRAC_PI_2,
                phi_h_rad: (lcg(&mut s) * 2.0 - 1.0) * PI * 0.999,
                theta_d_rad: 1e-3 + lcg(&mut s) * (FRAC_PI_2 - 2e-3),
                phi_d_rad: (lcg(&mut s) * 2.0 - 1.0) * PI * 0.999,
            };
            let (wi, wo) = dirs_from_half_diff(hd);
            assert!((wi.length() - 1.0).abs() < 1e-12 && (wo.length() - 1.0).abs() < 1e-12);
            let back = half_diff_from_dirs(wi, wo).expect("valid pair");
            assert!(
                (back.theta_h_rad - hd.theta_h_rad).abs() < 1e-7,
                "{hd:?} {back:?}"
            );
            assert!(
                (back.theta_d_rad - hd.theta_d_rad).abs() < 1e-7,
                "{hd:?} {back:?}"
            );
            if hd.theta_h_rad > 1e-4 {
                assert!(
                    (back.phi_h_rad - hd.phi_h_rad).abs() < 1e-6,
                    "{hd:?} {back:?}"
                );
            }
            if hd.theta_d_rad > 1e-3 {
                let dphi = (back.phi_d_rad - hd.phi_d_rad).rem_euclid(2.0 * PI);
                assert!(!(1e-6..=2.0 * PI - 1e-6).contains(&dphi), "{hd:?} {back:?}");
            }
        }
    }

    #[test]
    fn dirs_round_trip_from_dirs() {
        let mut s = 11u64;
        for _ in 0..10_000 {
            let wi = dir_from_spherical(lcg(&mut s) * FRAC_PI_2, lcg(&mut s) * 2.0 * PI);
            let wo = dir_from_spherical(lcg(&mut s) * FRAC_PI_2, lcg(&mut s) * 2.0 * PI);
            let hd = half_diff_from_dirs(wi, wo).expect("valid");
            let (wi2, wo2) = dirs_from_half_diff(hd);
            assert!((wi - wi2).length() < 1e-9, "{wi} {wi2}");
            assert!((wo - wo2).length() < 1e-9, "{wo} {wo2}");
        }
    }

    #[test]
    fn swapping_directions_shifts_phi_d_by_pi() {
        let mut s = 3u64;
        for _ in 0..1000 {
            let wi = dir_from_spherical(lcg(&mut s) * 1.5, lcg(&mut s) * 6.2);
            let wo = dir_from_spherical(lcg(&mut s) * 1.5, lcg(&mut s) * 6.2);
            let a = half_diff_from_dirs(wi, wo).expect("a");
            let b = half_diff_from_dirs(wo, wi).expect("b");
            assert!((a.theta_h_rad - b.theta_h_rad).abs() < 1e-9);
            assert!((a.theta_d_rad - b.theta_d_rad).abs() < 1e-9);
            let d = (a.phi_d_rad - b.phi_d_rad).rem_euclid(2.0 * PI);
            assert!((d - PI).abs() < 1e-6, "{a:?} {b:?}");
        }
    }

    #[test]
    fn specular_pair_has_zero_theta_h() {
        let wi = dir_from_spherical(0.7, 0.3);
        let wo = DVec3::new(-wi.x, -wi.y, wi.z);
        let hd = half_diff_from_dirs(wi, wo).expect("valid");
        assert!(hd.theta_h_rad.abs() < 1e-7);
        // θh ≈ 1e-8 from acos near 1 perturbs θd at the same order.
        assert!((hd.theta_d_rad - 0.7).abs() < 1e-7);
        assert!(half_diff_from_dirs(DVec3::Z, -DVec3::Z).is_none());
    }
}
