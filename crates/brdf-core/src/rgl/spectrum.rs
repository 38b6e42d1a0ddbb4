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
    [360.0, 1.2990000e-04, 3.9170000e-06, 6.0610002e-04, 46.63831],
    [365.0, 2.3210001e-04, 6.9650000e-06, 1.0860000e-03, 49.36370],
    [370.0, 4.1489999e-04, 1.2390000e-05, 1.9460000e-03, 52.08910],
    [375.0, 7.4160000e-04, 2.2020000e-05, 3.4860000e-03, 51.03230],
    [380.0, 1.3680001e-03, 3.8999999e-05, 6.4500012e-03, 49.97550],
    [385.0, 2.2360000e-03, 6.4000000e-05, 1.0549990e-02, 52.31180],
    [390.0, 4.2429999e-03, 1.2000000e-04, 2.0050010e-02, 54.64820],
    [395.0, 7.6500000e-03, 2.1699999e-04, 3.6210001e-02, 68.70150],
    [400.0, 1.4310000e-02, 3.9599999e-04, 6.7850009e-02, 82.75490],
    [405.0, 2.3189999e-02, 6.3999998e-04, 1.1020000e-01, 87.12040],
    [410.0, 4.3510001e-02, 1.2100000e-03, 2.0739999e-01, 91.48601],
    [415.0, 7.7629998e-02, 2.1800001e-03, 3.7130001e-01, 92.45890],
    [420.0, 1.3438000e-01, 4.0000002e-03, 6.4560002e-01, 93.43181],
    [425.0, 2.1477000e-01, 7.3000002e-03, 1.0390501e+00, 90.05700],
    [430.0, 2.8389999e-01, 1.1600000e-02, 1.3856000e+00, 86.68230],
    [435.0, 3.2850000e-01, 1.6840000e-02, 1.6229600e+00, 95.77360],
    [
        440.0,
        3.4828001e-01,
        2.3000000e-02,
        1.7470599e+00,
        104.86500,
    ],
    [
        445.0,
        3.4806001e-01,
        2.9800000e-02,
        1.7826000e+00,
        110.93600,
    ],
    [
        450.0,
        3.3620000e-01,
        3.7999999e-02,
        1.7721100e+00,
        117.00801,
    ],
    [
        455.0,
        3.1869999e-01,
        4.8000000e-02,
        1.7441000e+00,
        117.41001,
    ],
    [
        460.0,
        2.9080001e-01,
        5.9999999e-02,
        1.6691999e+00,
        117.81200,
    ],
    [
        465.0,
        2.5110000e-01,
        7.3899999e-02,
        1.5281000e+00,
        116.33600,
    ],
    [
        470.0,
        1.9536000e-01,
        9.0980001e-02,
        1.2876400e+00,
        114.86101,
    ],
    [
        475.0,
        1.4210001e-01,
        1.1260000e-01,
        1.0419000e+00,
        115.39200,
    ],
    [
        480.0,
        9.5640004e-02,
        1.3902000e-01,
        8.1295007e-01,
        115.92301,
    ],
    [
        485.0,
        5.7950009e-02,
        1.6930000e-01,
        6.1619997e-01,
        112.36701,
    ],
    [
        490.0,
        3.2010000e-02,
        2.0802000e-01,
        4.6518001e-01,
        108.81101,
    ],
    [
        495.0,
        1.4700000e-02,
        2.5860000e-01,
        3.5330001e-01,
        109.08200,
    ],
    [
        500.0,
        4.9000001e-03,
        3.2300001e-01,
        2.7200001e-01,
        109.35400,
    ],
    [
        505.0,
        2.4000001e-03,
        4.0730000e-01,
        2.1230000e-01,
        108.57801,
    ],
    [
        510.0,
        9.3000000e-03,
        5.0300002e-01,
        1.5820000e-01,
        107.80201,
    ],
    [
        515.0,
        2.9100001e-02,
        6.0820001e-01,
        1.1170000e-01,
        106.29601,
    ],
    [
        520.0,
        6.3270003e-02,
        7.0999998e-01,
        7.8249991e-02,
        104.79000,
    ],
    [
        525.0,
        1.0960000e-01,
        7.9320002e-01,
        5.7250012e-02,
        106.23901,
    ],
    [
        530.0,
        1.6550000e-01,
        8.6199999e-01,
        4.2160001e-02,
        107.68901,
    ],
    [
        535.0,
        2.2574989e-01,
        9.1485012e-01,
        2.9840000e-02,
        106.04701,
    ],
    [
        540.0,
        2.9040000e-01,
        9.5400000e-01,
        2.0300001e-02,
        104.40501,
    ],
    [
        545.0,
        3.5969999e-01,
        9.8030001e-01,
        1.3400000e-02,
        104.22500,
    ],
    [
        550.0,
        4.3344989e-01,
        9.9495012e-01,
        8.7499991e-03,
        104.04601,
    ],
    [
        555.0,
        5.1205009e-01,
        1.0000000e+00,
        5.7499991e-03,
        102.02301,
    ],
    [
        560.0,
        5.9450001e-01,
        9.9500000e-01,
        3.8999999e-03,
        100.00000,
    ],
    [565.0, 6.7839998e-01, 9.7860003e-01, 2.7499991e-03, 98.16710],
    [570.0, 7.6209998e-01, 9.5200002e-01, 2.0999999e-03, 96.33420],
    [575.0, 8.4249997e-01, 9.1540003e-01, 1.8000000e-03, 96.06110],
    [580.0, 9.1630000e-01, 8.7000000e-01, 1.6500010e-03, 95.78801],
    [585.0, 9.7860003e-01, 8.1629997e-01, 1.4000000e-03, 92.23681],
    [590.0, 1.0263000e+00, 7.5700003e-01, 1.1000000e-03, 88.68560],
    [595.0, 1.0567000e+00, 6.9489998e-01, 1.0000000e-03, 89.34591],
    [600.0, 1.0622000e+00, 6.3099998e-01, 7.9999998e-04, 90.00621],
    [605.0, 1.0456001e+00, 5.6680000e-01, 6.0000003e-04, 89.80260],
    [610.0, 1.0026000e+00, 5.0300002e-01, 3.4000000e-04, 89.59910],
    [615.0, 9.3839997e-01, 4.4119999e-01, 2.3999999e-04, 88.64891],
    [620.0, 8.5444993e-01, 3.8100001e-01, 1.9000001e-04, 87.69870],
    [625.0, 7.5139999e-01, 3.2100001e-01, 9.9999997e-05, 85.49360],
    [630.0, 6.4240003e-01, 2.6499999e-01, 4.9999991e-05, 83.28860],
    [635.0, 5.4189998e-01, 2.1699999e-01, 2.9999999e-05, 83.49390],
    [640.0, 4.4790000e-01, 1.7500000e-01, 1.9999999e-05, 83.69921],
    [645.0, 3.6080000e-01, 1.3820000e-01, 9.9999997e-06, 81.86301],
    [650.0, 2.8349999e-01, 1.0700000e-01, 0.0000000e+00, 80.02681],
    [655.0, 2.1870001e-01, 8.1600003e-02, 0.0000000e+00, 80.12070],
    [660.0, 1.6490000e-01, 6.1000001e-02, 0.0000000e+00, 80.21460],
    [665.0, 1.2120000e-01, 4.4580001e-02, 0.0000000e+00, 81.24620],
    [670.0, 8.7399997e-02, 3.2000002e-02, 0.0000000e+00, 82.27781],
    [675.0, 6.3600004e-02, 2.3200000e-02, 0.0000000e+00, 80.28100],
    [680.0, 4.6769999e-02, 1.7000001e-02, 0.0000000e+00, 78.28421],
    [685.0, 3.2900002e-02, 1.1920000e-02, 0.0000000e+00, 74.00270],
    [690.0, 2.2700001e-02, 8.2099997e-03, 0.0000000e+00, 69.72130],
    [695.0, 1.5840000e-02, 5.7230000e-03, 0.0000000e+00, 70.66521],
    [700.0, 1.1359160e-02, 4.1020000e-03, 0.0000000e+00, 71.60911],
    [705.0, 8.1109162e-03, 2.9290000e-03, 0.0000000e+00, 72.97900],
    [710.0, 5.7903458e-03, 2.0910001e-03, 0.0000000e+00, 74.34900],
    [715.0, 4.1094571e-03, 1.4840000e-03, 0.0000000e+00, 67.97651],
    [720.0, 2.8993271e-03, 1.0470001e-03, 0.0000000e+00, 61.60400],
    [725.0, 2.0491900e-03, 7.3999999e-04, 0.0000000e+00, 65.74480],
    [730.0, 1.4399710e-03, 5.2000000e-04, 0.0000000e+00, 69.88560],
    [735.0, 9.9994929e-04, 3.6110001e-04, 0.0000000e+00, 72.48630],
    [740.0, 6.9007860e-04, 2.4920001e-04, 0.0000000e+00, 75.08700],
    [745.0, 4.7602129e-04, 1.7190000e-04, 0.0000000e+00, 69.33980],
    [750.0, 3.3230110e-04, 1.2000000e-04, 0.0000000e+00, 63.59270],
    [755.0, 2.3482610e-04, 8.4799998e-05, 0.0000000e+00, 55.00540],
    [760.0, 1.6615049e-04, 5.9999998e-05, 0.0000000e+00, 46.41820],
    [765.0, 1.1741300e-04, 4.2399999e-05, 0.0000000e+00, 56.61181],
    [770.0, 8.3075269e-05, 2.9999999e-05, 0.0000000e+00, 66.80540],
    [775.0, 5.8706519e-05, 2.1200000e-05, 0.0000000e+00, 65.09411],
    [780.0, 4.1509938e-05, 1.4990000e-05, 0.0000000e+00, 63.38280],
    [785.0, 2.9353259e-05, 1.0600000e-05, 0.0000000e+00, 63.84340],
    [790.0, 2.0673830e-05, 7.4657000e-06, 0.0000000e+00, 64.30400],
    [795.0, 1.4559770e-05, 5.2577998e-06, 0.0000000e+00, 61.87790],
    [800.0, 1.0253980e-05, 3.7028999e-06, 0.0000000e+00, 59.45190],
    [805.0, 7.2214561e-06, 2.6078001e-06, 0.0000000e+00, 55.70540],
    [810.0, 5.0858680e-06, 1.8365999e-06, 0.0000000e+00, 51.95900],
    [815.0, 3.5816520e-06, 1.2934000e-06, 0.0000000e+00, 54.69980],
    [820.0, 2.5225249e-06, 9.1093000e-07, 0.0000000e+00, 57.44060],
    [825.0, 1.7765090e-06, 6.4152999e-07, 0.0000000e+00, 58.87650],
    [830.0, 1.2511410e-06, 4.5181000e-07, 0.0000000e+00, 60.31250],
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
