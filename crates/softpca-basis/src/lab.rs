//! RGB ↔ XYZ ↔ CIE L*a*b* on PCA coefficient triples (data README step 6).
//!
//! The conversion is the one Serrano et al.'s scripts use (Ruzon's `RGB2Lab`): linear sRGB/BT.709
//! primaries with the D65 white (`Xn = 0.950456`, `Zn = 1.088754`), threshold `T = 0.008856`,
//! `f(t) = ∛t` for `t > T` else `7.787·t + 16/116`, and `L* = 116·∛Y − 16` for `Y > T` else
//! `903.3·Y`. Coefficients can be negative: the linear branches keep the sign, so L* of a negative
//! Y is negative. Every function here has an exact inverse ([`lab_to_rgb`], [`y_from_l_star`]).
//! No gamma is applied: coefficients are linear quantities.

/// Linear sRGB (D65) → XYZ, rows X, Y, Z.
pub const RGB_TO_XYZ: [[f64; 3]; 3] = [
    [0.412453, 0.357580, 0.180423],
    [0.212671, 0.715160, 0.072169],
    [0.019334, 0.119193, 0.950227],
];
/// D65 white X.
pub const WHITE_X: f64 = 0.950456;
/// D65 white Z.
pub const WHITE_Z: f64 = 1.088754;
/// The L*/f threshold on normalised X, Y, Z.
pub const LAB_T: f64 = 0.008856;
/// Slope of `f` on its linear branch.
const F_SLOPE: f64 = 7.787;
/// Slope of L* on its linear branch.
const L_SLOPE: f64 = 903.3;
const F_OFFSET: f64 = 16.0 / 116.0;

#[inline]
fn mat_vec(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// Exact inverse of a 3×3 matrix by cofactors (the matrices here are well conditioned).
fn inverse3(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c =
        |r0: usize, c0: usize, r1: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let cof = [
        [c(1, 1, 2, 2), -c(1, 0, 2, 2), c(1, 0, 2, 1)],
        [-c(0, 1, 2, 2), c(0, 0, 2, 2), -c(0, 0, 2, 1)],
        [c(0, 1, 1, 2), -c(0, 0, 1, 2), c(0, 0, 1, 1)],
    ];
    let det = m[0][0] * cof[0][0] + m[0][1] * cof[0][1] + m[0][2] * cof[0][2];
    let mut inv = [[0.0; 3]; 3];
    for (r, row) in inv.iter_mut().enumerate() {
        for (col, v) in row.iter_mut().enumerate() {
            *v = cof[col][r] / det;
        }
    }
    inv
}

/// Linear RGB → XYZ.
pub fn rgb_to_xyz(rgb: [f64; 3]) -> [f64; 3] {
    mat_vec(&RGB_TO_XYZ, rgb)
}

/// XYZ → linear RGB (exact inverse of [`rgb_to_xyz`]).
pub fn xyz_to_rgb(xyz: [f64; 3]) -> [f64; 3] {
    mat_vec(&inverse3(&RGB_TO_XYZ), xyz)
}

/// Luminance Y of a linear RGB triple.
#[inline]
pub fn y_of_rgb(rgb: [f64; 3]) -> f64 {
    RGB_TO_XYZ[1][0] * rgb[0] + RGB_TO_XYZ[1][1] * rgb[1] + RGB_TO_XYZ[1][2] * rgb[2]
}

#[inline]
fn f_lab(t: f64) -> f64 {
    if t > LAB_T {
        t.cbrt()
    } else {
        F_SLOPE * t + F_OFFSET
    }
}

#[inline]
fn f_lab_inv(f: f64) -> f64 {
    if f > LAB_T.cbrt() {
        f * f * f
    } else {
        (f - F_OFFSET) / F_SLOPE
    }
}

/// L* of a (normalised) luminance: `116·∛Y − 16` above [`LAB_T`], `903.3·Y` below (negative Y
/// gives negative L*).
#[inline]
pub fn l_star_from_y(y: f64) -> f64 {
    if y > LAB_T {
        116.0 * y.cbrt() - 16.0
    } else {
        L_SLOPE * y
    }
}

/// Inverse of [`l_star_from_y`].
#[inline]
pub fn y_from_l_star(l: f64) -> f64 {
    if l > L_SLOPE * LAB_T {
        let f = (l + 16.0) / 116.0;
        f * f * f
    } else {
        l / L_SLOPE
    }
}

/// `dL*/dY` at `Y` (the derivative of [`l_star_from_y`]).
#[inline]
pub fn dl_star_dy(y: f64) -> f64 {
    if y > LAB_T {
        116.0 / 3.0 * y.cbrt().powi(-2)
    } else {
        L_SLOPE
    }
}

/// `dY/dL*` at `L*` (the derivative of [`y_from_l_star`]).
#[inline]
pub fn dy_dl_star(l: f64) -> f64 {
    if l > L_SLOPE * LAB_T {
        let f = (l + 16.0) / 116.0;
        3.0 * f * f / 116.0
    } else {
        1.0 / L_SLOPE
    }
}

/// XYZ → (L*, a*, b*).
pub fn xyz_to_lab(xyz: [f64; 3]) -> [f64; 3] {
    let x = xyz[0] / WHITE_X;
    let y = xyz[1];
    let z = xyz[2] / WHITE_Z;
    let fy = f_lab(y);
    [
        l_star_from_y(y),
        500.0 * (f_lab(x) - fy),
        200.0 * (fy - f_lab(z)),
    ]
}

/// (L*, a*, b*) → XYZ (exact inverse of [`xyz_to_lab`]).
pub fn lab_to_xyz(lab: [f64; 3]) -> [f64; 3] {
    let y = y_from_l_star(lab[0]);
    let fy = f_lab(y);
    let fx = lab[1] / 500.0 + fy;
    let fz = fy - lab[2] / 200.0;
    [f_lab_inv(fx) * WHITE_X, y, f_lab_inv(fz) * WHITE_Z]
}

/// Linear RGB → (L*, a*, b*).
pub fn rgb_to_lab(rgb: [f64; 3]) -> [f64; 3] {
    xyz_to_lab(rgb_to_xyz(rgb))
}

/// (L*, a*, b*) → linear RGB.
pub fn lab_to_rgb(lab: [f64; 3]) -> [f64; 3] {
    xyz_to_rgb(lab_to_xyz(lab))
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    #[test]
    fn white_is_l100_and_neutral() {
        let lab = rgb_to_lab([1.0, 1.0, 1.0]);
        assert!((lab[0] - 100.0).abs() < 1e-3, "{lab:?}");
        assert!(lab[1].abs() < 0.01 && lab[2].abs() < 0.01, "{lab:?}");
    }

    #[test]
    fn inverse_matrix_is_exact() {
        let inv = inverse3(&RGB_TO_XYZ);
        for r in 0..3 {
            for c in 0..3 {
                let v: f64 = (0..3).map(|k| RGB_TO_XYZ[r][k] * inv[k][c]).sum();
                assert!((v - if r == c { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn lab_rgb_round_trip_both_branches_and_signs() {
        let mut s = 1u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for _ in 0..10_000 {
            let scale = [0.002, 0.05, 0.5, 3.0][(next().abs() * 3.999) as usize];
            let rgb = [next() * scale, next() * scale, next() * scale];
            let back = lab_to_rgb(rgb_to_lab(rgb));
            for c in 0..3 {
                assert!(
                    (back[c] - rgb[c]).abs() < 1e-12 * (1.0 + scale),
                    "{rgb:?} -> {back:?}"
                );
            }
        }
    }

    #[test]
    fn l_star_is_continuous_and_sign_preserving() {
        let below = l_star_from_y(LAB_T);
        let above = l_star_from_y(LAB_T * (1.0 + 1e-12));
        assert!((below - above).abs() < 1e-3);
        assert!(l_star_from_y(-0.2) < 0.0);
        assert!((l_star_from_y(-0.01) + 9.033).abs() < 1e-9);
        for &l in &[-80.0, -3.0, 0.0, 5.0, 7.9, 8.1, 50.0, 99.0] {
            assert!((l_star_from_y(y_from_l_star(l)) - l).abs() < 1e-9);
        }
        // Known value: Y = 0.18 → L* ≈ 49.5.
        assert!((l_star_from_y(0.18) - 49.496).abs() < 0.01);
    }
}
