//! Colour of the RGL format: RGB ↔ spectra.
//!
//! The RGB of a spectrum `S(λ)` is its CIE 1931 XYZ under illuminant D65, `∫ S·D65·(x̄, ȳ, z̄) dλ
//! / ∫ D65·ȳ dλ` over 360–830 nm, through the linear-sRGB (Rec. 709, D65) matrix, with each
//! channel normalised so that a flat spectrum of 1 is exactly (1, 1, 1). The spectrum is read as
//! renderers read the file: linear between wavelength nodes, constant beyond the end nodes.
//!
//! RGB → spectrum (the writer's spectral tables) is linear: `S = r·B_r + g·B_g + b·B_b` with
//! three fixed basis spectra on the file's wavelength nodes. They are the smoothest such spectra
//! — least squared slope between nodes, the criterion of Burns' "least slope squared"
//! reflectance reconstruction — subject to (1) each one's RGB being its primary exactly, so RGB
//! → spectrum → RGB is the identity; (2) `B_r + B_g + B_b = 1` at every node, so a grey material
//! has a flat spectrum; (3) every value ≥ 0, so a non-negative RGB gives a non-negative
//! spectrum. The bound constraints are met by fixing the nodes that violate them and solving
//! again until none does (Burns' iterative variant). Being linear, the upsampling commutes with
//! the renderers' interpolation of the tables.

use std::sync::OnceLock;

/// First wavelength node written (nm).
pub const WAVELENGTH_MIN_NM: f32 = 360.0;
/// Spacing of the wavelength nodes written (nm).
pub const WAVELENGTH_STEP_NM: f32 = 20.0;
/// Number of wavelength nodes written (360, 380, …, 840 nm).
pub const WAVELENGTH_COUNT: usize = 25;

/// The wavelength nodes of the spectral tables the writer produces (nm).
pub fn wavelengths_nm() -> Vec<f32> {
    (0..WAVELENGTH_COUNT)
        .map(|i| WAVELENGTH_MIN_NM + WAVELENGTH_STEP_NM * i as f32)
        .collect()
}

/// Linear sRGB (Rec. 709 primaries, D65 white) from CIE XYZ.
const XYZ_TO_SRGB: [[f64; 3]; 3] = [
    [3.240_454_2, -1.537_138_5, -0.498_531_4],
    [-0.969_266_0, 1.876_010_8, 0.041_556_0],
    [0.055_643_4, -0.204_025_9, 1.057_225_2],
];

/// Luminance (Y) of a linear-sRGB triple.
pub fn luminance(rgb: [f32; 3]) -> f32 {
    0.212_672_9 * rgb[0] + 0.715_152_2 * rgb[1] + 0.072_175_0 * rgb[2]
}

// λ (nm), x̄, ȳ, z̄ (CIE 1931 2° standard observer), D65 (CIE standard illuminant, 100 at 560 nm).
const CIE_5NM: [[f32; 5]; 95] = [
    [360.0, 1.299e-04, 3.917e-06, 6.061e-04, 46.638306],
    [365.0, 2.321e-04, 6.965e-06, 0.001086, 49.363705],
    [370.0, 4.149e-04, 1.239e-05, 0.001946, 52.089104],
    [375.0, 7.416e-04, 2.202e-05, 0.003486, 51.0323],
    [380.0, 0.001368, 3.9e-05, 0.006450001, 49.975502],
    [385.0, 0.002236, 6.4e-05, 0.01054999, 52.311802],
    [390.0, 0.004243, 1.2e-04, 0.02005001, 54.648205],
    [395.0, 0.00765, 2.17e-04, 0.03621, 68.7015],
    [400.0, 0.01431, 3.96e-04, 0.06785001, 82.754906],
    [405.0, 0.02319, 6.4e-04, 0.1102, 87.12041],
    [410.0, 0.04351, 0.00121, 0.2074, 91.48601],
    [415.0, 0.07763, 0.00218, 0.3713, 92.4589],
    [420.0, 0.13438, 0.004, 0.6456, 93.43181],
    [425.0, 0.21477, 0.0073, 1.0390501, 90.05701],
    [430.0, 0.2839, 0.0116, 1.3856, 86.682304],
    [435.0, 0.3285, 0.01684, 1.62296, 95.7736],
    [440.0, 0.34828, 0.023, 1.74706, 104.865005],
    [445.0, 0.34806, 0.0298, 1.7826, 110.936005],
    [450.0, 0.3362, 0.038, 1.77211, 117.008],
    [455.0, 0.3187, 0.048, 1.7441, 117.41001],
    [460.0, 0.2908, 0.06, 1.6692, 117.812004],
    [465.0, 0.2511, 0.0739, 1.5281, 116.336],
    [470.0, 0.19536, 0.09098, 1.28764, 114.86101],
    [475.0, 0.1421, 0.1126, 1.0419, 115.392006],
    [480.0, 0.09564, 0.13902, 0.8129501, 115.92301],
    [485.0, 0.05795001, 0.1693, 0.6162, 112.367004],
    [490.0, 0.03201, 0.20802, 0.46518, 108.811005],
    [495.0, 0.0147, 0.2586, 0.3533, 109.082],
    [500.0, 0.0049, 0.323, 0.272, 109.354004],
    [505.0, 0.0024, 0.4073, 0.2123, 108.57801],
    [510.0, 0.0093, 0.503, 0.1582, 107.80201],
    [515.0, 0.0291, 0.6082, 0.1117, 106.296005],
    [520.0, 0.06327, 0.71, 0.07824999, 104.79],
    [525.0, 0.1096, 0.7932, 0.05725001, 106.239006],
    [530.0, 0.1655, 0.862, 0.04216, 107.68901],
    [535.0, 0.2257499, 0.9148501, 0.02984, 106.047005],
    [540.0, 0.2904, 0.954, 0.0203, 104.40501],
    [545.0, 0.3597, 0.9803, 0.0134, 104.225],
    [550.0, 0.4334499, 0.9949501, 0.008749999, 104.046005],
    [555.0, 0.5120501, 1.0, 0.005749999, 102.02301],
    [560.0, 0.5945, 0.995, 0.0039, 100.0],
    [565.0, 0.6784, 0.9786, 0.002749999, 98.16711],
    [570.0, 0.7621, 0.952, 0.0021, 96.334206],
    [575.0, 0.8425, 0.9154, 0.0018, 96.061104],
    [580.0, 0.9163, 0.87, 0.001650001, 95.788],
    [585.0, 0.9786, 0.8163, 0.0014, 92.23681],
    [590.0, 1.0263, 0.757, 0.0011, 88.6856],
    [595.0, 1.0567, 0.6949, 0.001, 89.34591],
    [600.0, 1.0622, 0.631, 8e-04, 90.00621],
    [605.0, 1.0456, 0.5668, 6e-04, 89.8026],
    [610.0, 1.0026, 0.503, 3.4e-04, 89.599106],
    [615.0, 0.9384, 0.4412, 2.4e-04, 88.6489],
    [620.0, 0.8544499, 0.381, 1.9e-04, 87.6987],
    [625.0, 0.7514, 0.321, 1e-04, 85.49361],
    [630.0, 0.6424, 0.265, 4.999999e-05, 83.288605],
    [635.0, 0.5419, 0.217, 3e-05, 83.493904],
    [640.0, 0.4479, 0.175, 2e-05, 83.69921],
    [645.0, 0.3608, 0.1382, 1e-05, 81.86301],
    [650.0, 0.2835, 0.107, 0.0, 80.0268],
    [655.0, 0.2187, 0.0816, 0.0, 80.120705],
    [660.0, 0.1649, 0.061, 0.0, 80.2146],
    [665.0, 0.1212, 0.04458, 0.0, 81.2462],
    [670.0, 0.0874, 0.032, 0.0, 82.27781],
    [675.0, 0.0636, 0.0232, 0.0, 80.281006],
    [680.0, 0.04677, 0.017, 0.0, 78.28421],
    [685.0, 0.0329, 0.01192, 0.0, 74.0027],
    [690.0, 0.0227, 0.00821, 0.0, 69.7213],
    [695.0, 0.01584, 0.005723, 0.0, 70.66521],
    [700.0, 0.01135916, 0.004102, 0.0, 71.60911],
    [705.0, 0.008110916, 0.002929, 0.0, 72.979004],
    [710.0, 0.005790346, 0.002091, 0.0, 74.34901],
    [715.0, 0.004109457, 0.001484, 0.0, 67.97651],
    [720.0, 0.002899327, 0.001047, 0.0, 61.604004],
    [725.0, 0.00204919, 7.4e-04, 0.0, 65.744804],
    [730.0, 0.001439971, 5.2e-04, 0.0, 69.8856],
    [735.0, 9.999493e-04, 3.611e-04, 0.0, 72.4863],
    [740.0, 6.900786e-04, 2.492e-04, 0.0, 75.087],
    [745.0, 4.760213e-04, 1.719e-04, 0.0, 69.3398],
    [750.0, 3.323011e-04, 1.2e-04, 0.0, 63.5927],
    [755.0, 2.348261e-04, 8.48e-05, 0.0, 55.005405],
    [760.0, 1.661505e-04, 6e-05, 0.0, 46.418205],
    [765.0, 1.17413e-04, 4.24e-05, 0.0, 56.611805],
    [770.0, 8.307527e-05, 3e-05, 0.0, 66.8054],
    [775.0, 5.870652e-05, 2.12e-05, 0.0, 65.09411],
    [780.0, 4.150994e-05, 1.499e-05, 0.0, 63.3828],
    [785.0, 2.935326e-05, 1.06e-05, 0.0, 63.843407],
    [790.0, 2.067383e-05, 7.4657e-06, 0.0, 64.304],
    [795.0, 1.455977e-05, 5.2578e-06, 0.0, 61.877903],
    [800.0, 1.025398e-05, 3.7029e-06, 0.0, 59.451904],
    [805.0, 7.221456e-06, 2.6078e-06, 0.0, 55.7054],
    [810.0, 5.085868e-06, 1.8366e-06, 0.0, 51.959003],
    [815.0, 3.581652e-06, 1.2934e-06, 0.0, 54.6998],
    [820.0, 2.522525e-06, 9.1093e-07, 0.0, 57.4406],
    [825.0, 1.776509e-06, 6.4153e-07, 0.0, 58.876503],
    [830.0, 1.251141e-06, 4.5181e-07, 0.0, 60.312504],
];

/// D65 × (x̄, ȳ, z̄) at `lambda_nm`, linear in the 5 nm table, 0 outside 360–830 nm.
fn weighted_cmf(lambda_nm: f64) -> [f64; 3] {
    let t = (lambda_nm - 360.0) / 5.0;
    if !(0.0..=94.0).contains(&t) {
        return [0.0; 3];
    }
    let i = (t.floor() as usize).min(93);
    let w = t - i as f64;
    let (a, b) = (CIE_5NM[i], CIE_5NM[i + 1]);
    let at = |k: usize| (1.0 - w) * a[k] as f64 + w * b[k] as f64;
    let d65 = at(4);
    [at(1) * d65, at(2) * d65, at(3) * d65]
}

/// Interpolation weights of the wavelength nodes at `lambda_nm` (linear, clamped at the ends):
/// the index of the lower node and the weight of the upper one.
fn node_weights(nodes: &[f32], lambda_nm: f64) -> (usize, f64) {
    if nodes.len() < 2 {
        return (0, 0.0);
    }
    let last = nodes.len() - 2;
    let i = nodes
        .iter()
        .rposition(|&l| (l as f64) < lambda_nm)
        .unwrap_or(0)
        .min(last);
    let (l0, l1) = (nodes[i] as f64, nodes[i + 1] as f64);
    (i, ((lambda_nm - l0) / (l1 - l0)).clamp(0.0, 1.0))
}

/// The linear map spectrum (values at `nodes`, nm, increasing) → linear sRGB, one RGB weight per
/// node (see the module documentation), normalised so that a flat spectrum of 1 gives (1, 1, 1).
pub fn spectrum_to_rgb_weights(nodes: &[f32]) -> Vec<[f64; 3]> {
    let mut rgb = unbalanced_weights(nodes);
    for c in 0..3 {
        let white: f64 = rgb.iter().map(|w| w[c]).sum();
        if white.abs() > 0.0 {
            rgb.iter_mut().for_each(|w| w[c] /= white);
        }
    }
    rgb
}

/// [`spectrum_to_rgb_weights`] before the per-channel white normalisation.
fn unbalanced_weights(nodes: &[f32]) -> Vec<[f64; 3]> {
    let mut xyz = vec![[0.0f64; 3]; nodes.len()];
    let mut y_norm = 0.0;
    // 1 nm midpoint quadrature over 360–830 nm.
    for k in 0..470 {
        let lambda = 360.5 + k as f64;
        let c = weighted_cmf(lambda);
        y_norm += c[1];
        if nodes.len() == 1 {
            (0..3).for_each(|a| xyz[0][a] += c[a]);
            continue;
        }
        let (i, w) = node_weights(nodes, lambda);
        for a in 0..3 {
            xyz[i][a] += (1.0 - w) * c[a];
            xyz[i + 1][a] += w * c[a];
        }
    }
    xyz.iter()
        .map(|v| {
            let v = v.map(|x| x / y_norm);
            XYZ_TO_SRGB.map(|row| row[0] * v[0] + row[1] * v[1] + row[2] * v[2])
        })
        .collect()
}

/// Linear sRGB of a spectrum given at `nodes` (see [`spectrum_to_rgb_weights`]).
pub fn spectrum_to_rgb(nodes: &[f32], values: &[f32]) -> [f64; 3] {
    let w = spectrum_to_rgb_weights(nodes);
    let mut rgb = [0.0; 3];
    for (wj, &v) in w.iter().zip(values) {
        (0..3).for_each(|c| rgb[c] += wj[c] * v as f64);
    }
    rgb
}

/// The three basis spectra `[B_r, B_g, B_b]` on the writer's wavelength nodes (see the module
/// documentation), computed once.
pub fn basis_spectra() -> &'static [Vec<f64>; 3] {
    static BASIS: OnceLock<[Vec<f64>; 3]> = OnceLock::new();
    BASIS.get_or_init(|| solve_basis(&wavelengths_nm()))
}

/// The spectrum of a linear-sRGB triple at the writer's wavelength nodes.
pub fn rgb_to_spectrum(rgb: [f32; 3]) -> Vec<f32> {
    let b = basis_spectra();
    (0..b[0].len())
        .map(|j| {
            (rgb[0] as f64 * b[0][j] + rgb[1] as f64 * b[1][j] + rgb[2] as f64 * b[2][j]) as f32
        })
        .collect()
}

/// Smoothest non-negative partition-of-unity basis whose RGBs are the primaries.
fn solve_basis(nodes: &[f32]) -> [Vec<f64>; 3] {
    let n = nodes.len();
    let w = spectrum_to_rgb_weights(nodes);
    // Unknowns x = [B_r; B_g]; B_b = 1 − B_r − B_g. Slope energy of all three.
    let m = 2 * n;
    let mut h = vec![vec![0.0f64; m]; m];
    for j in 0..n - 1 {
        for (a, b, s) in [(0, 0, 2.0), (1, 1, 2.0), (0, 1, 1.0), (1, 0, 1.0)] {
            let (p, q) = (a * n + j, b * n + j);
            h[p][q] += s;
            h[p + 1][q + 1] += s;
            h[p][q + 1] -= s;
            h[p + 1][q] -= s;
        }
    }
    (0..m).for_each(|i| h[i][i] += 1e-9);
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    for (block, target) in [(0usize, [1.0, 0.0, 0.0]), (1, [0.0, 1.0, 0.0])] {
        for c in 0..3 {
            let mut r = vec![0.0; m];
            (0..n).for_each(|j| r[block * n + j] = w[j][c]);
            rows.push((r, target[c]));
        }
    }
    // 0: B_r ≥ 0, 1: B_g ≥ 0, 2: B_b ≥ 0 (B_r + B_g ≤ 1) fixed at their bounds.
    let mut fixed = vec![[false; 3]; n];
    let mut x = vec![0.0; m];
    for _ in 0..4 * n {
        let mut eq = rows.clone();
        for (j, f) in fixed.iter().enumerate() {
            for (k, &on) in f.iter().enumerate() {
                if !on {
                    continue;
                }
                let mut r = vec![0.0; m];
                match k {
                    0 => r[j] = 1.0,
                    1 => r[n + j] = 1.0,
                    _ => {
                        r[j] = 1.0;
                        r[n + j] = 1.0;
                    }
                }
                eq.push((r, if k == 2 { 1.0 } else { 0.0 }));
            }
        }
        x = solve_kkt(&h, &eq);
        let mut any = false;
        for j in 0..n {
            let vals = [x[j], x[n + j], 1.0 - x[j] - x[n + j]];
            for k in 0..3 {
                if vals[k] < -1e-12 && !fixed[j][k] {
                    fixed[j][k] = true;
                    any = true;
                }
            }
        }
        if !any {
            break;
        }
    }
    let br: Vec<f64> = x[..n].iter().map(|v| v.max(0.0)).collect();
    let bg: Vec<f64> = x[n..].iter().map(|v| v.max(0.0)).collect();
    let bb: Vec<f64> = (0..n).map(|j| (1.0 - br[j] - bg[j]).max(0.0)).collect();
    [br, bg, bb]
}

/// Minimise `xᵀ H x` subject to `A x = b` (rows of `eq`), by the KKT system; dependent
/// constraint rows are dropped by the pivoting.
fn solve_kkt(h: &[Vec<f64>], eq: &[(Vec<f64>, f64)]) -> Vec<f64> {
    let m = h.len();
    let k = eq.len();
    let size = m + k;
    let mut a = vec![vec![0.0f64; size + 1]; size];
    for i in 0..m {
        a[i][..m].copy_from_slice(&h[i]);
        for (r, (row, _)) in eq.iter().enumerate() {
            a[i][m + r] = row[i];
        }
    }
    for (r, (row, rhs)) in eq.iter().enumerate() {
        a[m + r][..m].copy_from_slice(row);
        a[m + r][size] = *rhs;
    }
    let solution = gauss_solve(a, size);
    solution[..m].to_vec()
}

/// Gaussian elimination with partial pivoting on the augmented `size × (size + 1)` matrix;
/// a (near-)zero pivot leaves its unknown at 0.
fn gauss_solve(mut a: Vec<Vec<f64>>, size: usize) -> Vec<f64> {
    let mut pivot_col = vec![usize::MAX; size];
    let mut row = 0;
    for col in 0..size {
        let best = (row..size).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()));
        let Some(best) = best else { break };
        if a[best][col].abs() < 1e-12 {
            continue;
        }
        a.swap(row, best);
        let piv = a[row][col];
        for r in 0..size {
            if r != row && a[r][col] != 0.0 {
                let f = a[r][col] / piv;
                for c in col..=size {
                    a[r][c] -= f * a[row][c];
                }
            }
        }
        pivot_col[row] = col;
        row += 1;
    }
    let mut x = vec![0.0; size];
    for r in 0..row {
        let c = pivot_col[r];
        x[c] = a[r][size] / a[r][c];
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_round_trips_to_rgb_and_is_a_nonnegative_partition() {
        let nodes = wavelengths_nm();
        let b = basis_spectra();
        for c in 0..3 {
            let s: Vec<f32> = b[c].iter().map(|&v| v as f32).collect();
            let rgb = spectrum_to_rgb(&nodes, &s);
            for k in 0..3 {
                let want = if k == c { 1.0 } else { 0.0 };
                assert!((rgb[k] - want).abs() < 1e-5, "basis {c}: {rgb:?}");
            }
            assert!(b[c].iter().all(|&v| v >= 0.0));
        }
        for j in 0..nodes.len() {
            assert!((b[0][j] + b[1][j] + b[2][j] - 1.0).abs() < 1e-6);
        }
        let rgb = [0.7f32, 0.2, 0.05];
        let back = spectrum_to_rgb(&nodes, &rgb_to_spectrum(rgb));
        for c in 0..3 {
            assert!((back[c] - rgb[c] as f64).abs() < 1e-5, "{back:?}");
        }
    }

    #[test]
    fn basis_is_smooth() {
        // No basis spectrum climbs from 0 to 1 in less than 25 nm (a box spectrum jumps at once).
        for s in basis_spectra() {
            let slope = s
                .windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .fold(0.0, f64::max)
                / WAVELENGTH_STEP_NM as f64;
            assert!(slope < 1.0 / 25.0, "{slope} per nm");
        }
    }

    #[test]
    fn flat_spectrum_under_d65_is_white_before_normalisation() {
        // The CIE tables and the sRGB matrix agree on the white point: the normalisation is a
        // rounding correction, not a colour change.
        let w = unbalanced_weights(&wavelengths_nm());
        for c in 0..3 {
            let white: f64 = w.iter().map(|v| v[c]).sum();
            assert!((white - 1.0).abs() < 5e-3, "channel {c}: {white}");
        }
    }
}
