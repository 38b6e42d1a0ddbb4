//! Neural BRDFs (Sztrajman et al. 2021): the 100 MERL materials as 6→21→21→3 MLPs, from
//! `merl-nbrdf/merl_nbrdf.json` of the reference data.
//!
//! Forward pass (f32, as the data README states):
//! `x = [sinθh, 0, cosθh, sinθd·cosφd, sinθd·sinφd, cosθd]`, `a1 = relu(x·W1 + b1)`,
//! `a2 = relu(a1·W2 + b2)`, `rgb = max(exp(a2·W3 + b3) − 1, 0)` — the BRDF in 1/sr (MERL's
//! physical units), without the cosine. Weights are stored `[in][out]`.
//!
//! [`Nbrdf::eval_angles`] is the plain scalar pass (with the standard library's `exp`);
//! tabulation ([`IsotropicBrdf::eval_cells_masked`]) runs a batched kernel: 16 cells per block as
//! SIMD lanes, AVX2 + FMA when the CPU has them (runtime detection), a fast polynomial `exp`
//! (within 2 ulp of the correctly rounded value), and no work on below-horizon cells.
//!
//! ```no_run
//! use brdf_core::{nbrdf::NbrdfSet, table::tabulate, merl::Grid, table::TabulateOptions};
//! let set = NbrdfSet::load_default().unwrap();
//! let net = set.get("blue-acrylic").unwrap();
//! let table = tabulate(net, Grid::MERL, TabulateOptions::default());
//! assert_eq!(table.cell_count(), 1_458_000);
//! ```

use crate::grid_trig::{CellRange, grid_trig};
use crate::merl::{CellAngles, Grid};
use crate::table::IsotropicBrdf;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Hidden layer width.
pub const HIDDEN: usize = 21;
/// Input width.
pub const INPUTS: usize = 6;

/// Why the NBRDF weights could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum NbrdfError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is not the expected JSON.
    #[error("{path}: not a valid NBRDF weights file: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },
    /// A weight matrix has the wrong shape or holds a non-finite number.
    #[error("{path}: material {material}: {problem}")]
    BadWeights {
        /// The file.
        path: PathBuf,
        /// The material.
        material: String,
        /// What is wrong.
        problem: String,
    },
    /// The reference data folder was not found.
    #[error(transparent)]
    DataDir(#[from] crate::data::DataDirError),
}

#[derive(Deserialize)]
struct RawFile {
    materials: BTreeMap<String, RawNet>,
}

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct RawNet {
    W1: Vec<Vec<f64>>,
    b1: Vec<f64>,
    W2: Vec<Vec<f64>>,
    b2: Vec<f64>,
    W3: Vec<Vec<f64>>,
    b3: Vec<f64>,
}

/// One material's network, weights in f32, `[in][out]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Nbrdf {
    name: String,
    w1: [[f32; HIDDEN]; INPUTS],
    b1: [f32; HIDDEN],
    w2: [[f32; HIDDEN]; HIDDEN],
    b2: [f32; HIDDEN],
    w3: [[f32; 3]; HIDDEN],
    b3: [f32; 3],
}

/// All materials of a weights file, by name (sorted).
#[derive(Clone, Debug)]
pub struct NbrdfSet {
    nets: BTreeMap<String, Nbrdf>,
}

fn matrix<const R: usize, const C: usize>(
    m: &[Vec<f64>],
    what: &str,
) -> Result<[[f32; C]; R], String> {
    if m.len() != R || m.iter().any(|r| r.len() != C) {
        return Err(format!(
            "{what} must be {R}×{C}, got {}×{}",
            m.len(),
            m.first().map_or(0, |r| r.len())
        ));
    }
    let mut out = [[0.0f32; C]; R];
    for (o, r) in out.iter_mut().zip(m) {
        for (o, v) in o.iter_mut().zip(r) {
            if !v.is_finite() {
                return Err(format!("{what} holds a non-finite value"));
            }
            *o = *v as f32;
        }
    }
    Ok(out)
}

fn vector<const N: usize>(v: &[f64], what: &str) -> Result<[f32; N], String> {
    let m = matrix::<1, N>(&[v.to_vec()], what)?;
    Ok(m[0])
}

impl NbrdfSet {
    /// Load `merl_nbrdf.json`.
    pub fn load(path: impl AsRef<Path>) -> Result<NbrdfSet, NbrdfError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| NbrdfError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let raw: RawFile = serde_json::from_str(&text).map_err(|source| NbrdfError::Json {
            path: path.to_path_buf(),
            source,
        })?;
        let mut nets = BTreeMap::new();
        for (name, r) in raw.materials {
            let bad = |problem: String| NbrdfError::BadWeights {
                path: path.to_path_buf(),
                material: name.clone(),
                problem,
            };
            let net = Nbrdf {
                name: name.clone(),
                w1: matrix::<INPUTS, HIDDEN>(&r.W1, "W1").map_err(bad)?,
                b1: vector::<HIDDEN>(&r.b1, "b1").map_err(bad)?,
                w2: matrix::<HIDDEN, HIDDEN>(&r.W2, "W2").map_err(bad)?,
                b2: vector::<HIDDEN>(&r.b2, "b2").map_err(bad)?,
                w3: matrix::<HIDDEN, 3>(&r.W3, "W3").map_err(bad)?,
                b3: vector::<3>(&r.b3, "b3").map_err(bad)?,
            };
            nets.insert(name, net);
        }
        Ok(NbrdfSet { nets })
    }

    /// Load from the reference data folder ([`crate::data::data_dir`]).
    pub fn load_default() -> Result<NbrdfSet, NbrdfError> {
        let dir = crate::data::data_dir()?;
        NbrdfSet::load(dir.join(crate::data::NBRDF_JSON))
    }

    /// Material names, sorted.
    pub fn names(&self) -> Vec<&str> {
        self.nets.keys().map(String::as_str).collect()
    }

    /// Number of materials.
    pub fn len(&self) -> usize {
        self.nets.len()
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.nets.is_empty()
    }

    /// One material's network.
    pub fn get(&self, name: &str) -> Option<&Nbrdf> {
        self.nets.get(name)
    }

    /// All networks, sorted by name.
    pub fn iter(&self) -> impl Iterator<Item = &Nbrdf> {
        self.nets.values()
    }
}

impl Nbrdf {
    /// The material name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The network input of the given angles.
    #[inline]
    pub fn input(angles: CellAngles) -> [f32; INPUTS] {
        let (sh, ch) = angles.theta_h_rad.sin_cos();
        let (sd, cd) = angles.theta_d_rad.sin_cos();
        let (sp, cp) = angles.phi_d_rad.sin_cos();
        [
            sh as f32,
            0.0,
            ch as f32,
            (sd * cp) as f32,
            (sd * sp) as f32,
            cd as f32,
        ]
    }

    /// The plain scalar forward pass of an input vector, f32 throughout.
    pub fn forward(&self, x: [f32; INPUTS]) -> [f32; 3] {
        let mut a1 = [0.0f32; HIDDEN];
        for (j, a) in a1.iter_mut().enumerate() {
            let mut acc = 0.0f32;
            for (i, xi) in x.iter().enumerate() {
                acc += xi * self.w1[i][j];
            }
            *a = (acc + self.b1[j]).max(0.0);
        }
        let mut a2 = [0.0f32; HIDDEN];
        for (j, a) in a2.iter_mut().enumerate() {
            let mut acc = 0.0f32;
            for (i, ai) in a1.iter().enumerate() {
                acc += ai * self.w2[i][j];
            }
            *a = (acc + self.b2[j]).max(0.0);
        }
        let mut out = [0.0f32; 3];
        for (c, o) in out.iter_mut().enumerate() {
            let mut acc = 0.0f32;
            for (i, ai) in a2.iter().enumerate() {
                acc += ai * self.w3[i][c];
            }
            *o = ((acc + self.b3[c]).exp() - 1.0).max(0.0);
        }
        out
    }
}

impl Nbrdf {
    /// Evaluate many angle triples with the batched SIMD kernel (the tabulation path).
    pub fn eval_batch(&self, angles: &[CellAngles], out: &mut [[f32; 3]]) {
        let mut x = [[0.0f32; LANES]; 5];
        let mut rgb = [[0.0f32; LANES]; 3];
        for (a, o) in angles.chunks(LANES).zip(out.chunks_mut(LANES)) {
            for lane in 0..LANES {
                let v = Nbrdf::input(a[lane.min(a.len() - 1)]);
                x[0][lane] = v[0];
                x[1][lane] = v[2];
                x[2][lane] = v[3];
                x[3][lane] = v[4];
                x[4][lane] = v[5];
            }
            kernel(self, &x, &mut rgb);
            for (lane, o) in o.iter_mut().enumerate().take(a.len()) {
                *o = [rgb[0][lane], rgb[1][lane], rgb[2][lane]];
            }
        }
    }
}

impl IsotropicBrdf for Nbrdf {
    fn eval_angles(&self, angles: CellAngles) -> [f32; 3] {
        self.forward(Nbrdf::input(angles))
    }

    fn eval_cells(&self, grid: Grid, cells: std::ops::Range<usize>, out: &mut [[f32; 3]]) {
        let valid = vec![true; out.len()];
        self.eval_cells_masked(grid, cells, &valid, out);
    }

    fn eval_cells_masked(
        &self,
        grid: Grid,
        cells: std::ops::Range<usize>,
        valid: &[bool],
        out: &mut [[f32; 3]],
    ) {
        let trig = grid_trig(grid);
        let start = cells.start;
        let len = out.len().min(valid.len()).min(cells.len());
        let mut idx = [0usize; LANES];
        let mut x = [[0.0f32; LANES]; 5];
        let mut rgb = [[0.0f32; LANES]; 3];
        let mut filled = 0usize;
        let flush = |idx: &[usize; LANES],
                     x: &mut [[f32; LANES]; 5],
                     rgb: &mut [[f32; LANES]; 3],
                     filled: usize,
                     out: &mut [[f32; 3]]| {
            // Pad the block with copies of lane 0.
            for lane in filled..LANES {
                for row in x.iter_mut() {
                    row[lane] = row[0];
                }
            }
            kernel(self, x, rgb);
            for lane in 0..filled {
                out[idx[lane]] = [rgb[0][lane], rgb[1][lane], rgb[2][lane]];
            }
        };
        for (i, c) in CellRange::new(grid, start..start + len).enumerate() {
            if !valid[i] {
                continue;
            }
            let h = trig.theta_h_f32[c.theta_h_idx];
            let d = trig.diff_f32[c.theta_d_idx * grid.phi_d_res + c.phi_d_idx];
            x[0][filled] = h[0];
            x[1][filled] = h[1];
            x[2][filled] = d[0];
            x[3][filled] = d[1];
            x[4][filled] = d[2];
            idx[filled] = i;
            filled += 1;
            if filled == LANES {
                flush(&idx, &mut x, &mut rgb, filled, out);
                filled = 0;
            }
        }
        if filled > 0 {
            flush(&idx, &mut x, &mut rgb, filled, out);
        }
    }
}

/// Cells per SIMD block.
const LANES: usize = 16;

/// Evaluate one block: `x` holds the 5 non-zero inputs `[sinθh, cosθh, x3, x4, cosθd]` per lane.
fn kernel(net: &Nbrdf, x: &[[f32; LANES]; 5], rgb: &mut [[f32; LANES]; 3]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            unsafe { kernel_avx2(net, x, rgb) };
            return;
        }
    }
    kernel_generic::<false>(net, x, rgb);
}

/// The AVX2 + FMA kernel, written with intrinsics (two 8-wide registers per row of 16 lanes) so
/// the vector width does not depend on the auto-vectoriser. Same operation order as
/// `kernel_generic::<true>`, hence bit-identical results.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn kernel_avx2(net: &Nbrdf, x: &[[f32; LANES]; 5], rgb: &mut [[f32; LANES]; 3]) {
    use std::arch::x86_64::*;
    const ROWS: [usize; 5] = [0, 2, 3, 4, 5];
    let load = |r: &[f32; LANES]| -> [__m256; 2] {
        // SAFETY: `r` holds 16 f32; both unaligned 8-lane loads are in bounds.
        unsafe {
            [
                _mm256_loadu_ps(r.as_ptr()),
                _mm256_loadu_ps(r.as_ptr().add(8)),
            ]
        }
    };
    let zero = _mm256_setzero_ps();
    let xs = [
        load(&x[0]),
        load(&x[1]),
        load(&x[2]),
        load(&x[3]),
        load(&x[4]),
    ];
    let mut a1 = [[zero; 2]; HIDDEN];
    for (j, a) in a1.iter_mut().enumerate() {
        let w0 = _mm256_set1_ps(net.w1[ROWS[0]][j]);
        let mut acc = [_mm256_mul_ps(xs[0][0], w0), _mm256_mul_ps(xs[0][1], w0)];
        for k in 1..5 {
            let w = _mm256_set1_ps(net.w1[ROWS[k]][j]);
            acc[0] = _mm256_fmadd_ps(xs[k][0], w, acc[0]);
            acc[1] = _mm256_fmadd_ps(xs[k][1], w, acc[1]);
        }
        let b = _mm256_set1_ps(net.b1[j]);
        a[0] = _mm256_max_ps(_mm256_add_ps(acc[0], b), zero);
        a[1] = _mm256_max_ps(_mm256_add_ps(acc[1], b), zero);
    }
    let mut a2 = [[zero; 2]; HIDDEN];
    for jb in 0..HIDDEN / 3 {
        let j0 = 3 * jb;
        let mut acc = [[zero; 2]; 3];
        for (i, ai) in a1.iter().enumerate() {
            let w = &net.w2[i];
            for t in 0..3 {
                let wt = _mm256_set1_ps(w[j0 + t]);
                acc[t][0] = _mm256_fmadd_ps(ai[0], wt, acc[t][0]);
                acc[t][1] = _mm256_fmadd_ps(ai[1], wt, acc[t][1]);
            }
        }
        for t in 0..3 {
            let b = _mm256_set1_ps(net.b2[j0 + t]);
            a2[j0 + t][0] = _mm256_max_ps(_mm256_add_ps(acc[t][0], b), zero);
            a2[j0 + t][1] = _mm256_max_ps(_mm256_add_ps(acc[t][1], b), zero);
        }
    }
    let mut acc = [[zero; 2]; 3];
    for (i, ai) in a2.iter().enumerate() {
        let w = &net.w3[i];
        for c in 0..3 {
            let wc = _mm256_set1_ps(w[c]);
            acc[c][0] = _mm256_fmadd_ps(ai[0], wc, acc[c][0]);
            acc[c][1] = _mm256_fmadd_ps(ai[1], wc, acc[c][1]);
        }
    }
    let one = _mm256_set1_ps(1.0);
    for c in 0..3 {
        let b = _mm256_set1_ps(net.b3[c]);
        for h in 0..2 {
            let e = exp_avx2(_mm256_add_ps(acc[c][h], b));
            let v = _mm256_max_ps(_mm256_sub_ps(e, one), zero);
            // SAFETY: 8 lanes starting at 8·h of a 16-lane row are in bounds.
            unsafe { _mm256_storeu_ps(rgb[c].as_mut_ptr().add(8 * h), v) };
        }
    }
}

/// 8-lane version of [`exp_fast`] (same constants and operation order).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn exp_avx2(x: std::arch::x86_64::__m256) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    let x = _mm256_min_ps(
        _mm256_max_ps(x, _mm256_set1_ps(-87.0)),
        _mm256_set1_ps(88.0),
    );
    let n = _mm256_round_ps::<{ _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC }>(_mm256_mul_ps(
        x,
        _mm256_set1_ps(std::f32::consts::LOG2_E),
    ));
    let r = _mm256_fmadd_ps(
        n,
        _mm256_set1_ps(-LN2_LO),
        _mm256_fmadd_ps(n, _mm256_set1_ps(-LN2_HI), x),
    );
    let mut p = _mm256_set1_ps(EXP_P[0]);
    for c in &EXP_P[1..] {
        p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(*c));
    }
    let y = _mm256_add_ps(
        _mm256_fmadd_ps(p, _mm256_mul_ps(r, r), r),
        _mm256_set1_ps(1.0),
    );
    let bits = _mm256_slli_epi32::<23>(_mm256_add_epi32(
        _mm256_cvtps_epi32(n),
        _mm256_set1_epi32(127),
    ));
    _mm256_mul_ps(y, _mm256_castsi256_ps(bits))
}

#[inline(always)]
fn madd<const FMA: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FMA { a.mul_add(b, c) } else { a * b + c }
}

#[inline(always)]
fn kernel_generic<const FMA: bool>(
    net: &Nbrdf,
    x: &[[f32; LANES]; 5],
    rgb: &mut [[f32; LANES]; 3],
) {
    // Rows of W1 for the non-zero inputs 0, 2, 3, 4, 5.
    const ROWS: [usize; 5] = [0, 2, 3, 4, 5];
    let mut a1 = [[0.0f32; LANES]; HIDDEN];
    for (j, a) in a1.iter_mut().enumerate() {
        let w0 = net.w1[ROWS[0]][j];
        let mut acc = [0.0f32; LANES];
        for l in 0..LANES {
            acc[l] = x[0][l] * w0;
        }
        for (k, xr) in x.iter().enumerate().skip(1) {
            let w = net.w1[ROWS[k]][j];
            for l in 0..LANES {
                acc[l] = madd::<FMA>(xr[l], w, acc[l]);
            }
        }
        let b = net.b1[j];
        for l in 0..LANES {
            a[l] = (acc[l] + b).max(0.0);
        }
    }
    let mut a2 = [[0.0f32; LANES]; HIDDEN];
    // Three outputs at a time: 21 = 7 × 3.
    for jb in 0..HIDDEN / 3 {
        let j0 = 3 * jb;
        let mut acc = [[0.0f32; LANES]; 3];
        for (i, ai) in a1.iter().enumerate() {
            let w = &net.w2[i];
            for (t, accr) in acc.iter_mut().enumerate() {
                let wt = w[j0 + t];
                for l in 0..LANES {
                    accr[l] = madd::<FMA>(ai[l], wt, accr[l]);
                }
            }
        }
        for (t, accr) in acc.iter().enumerate() {
            let b = net.b2[j0 + t];
            for l in 0..LANES {
                a2[j0 + t][l] = (accr[l] + b).max(0.0);
            }
        }
    }
    let mut acc = [[0.0f32; LANES]; 3];
    for (i, ai) in a2.iter().enumerate() {
        let w = &net.w3[i];
        for (c, accr) in acc.iter_mut().enumerate() {
            let wc = w[c];
            for l in 0..LANES {
                accr[l] = madd::<FMA>(ai[l], wc, accr[l]);
            }
        }
    }
    for c in 0..3 {
        let b = net.b3[c];
        for l in 0..LANES {
            rgb[c][l] = (exp_fast::<FMA>(acc[c][l] + b) - 1.0).max(0.0);
        }
    }
}

const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
/// Polynomial coefficients of `(exp(r) − 1 − r)/r²`, highest degree first (Cephes `expf`).
const EXP_P: [f32; 6] = [
    1.987_569_1e-4,
    1.398_199_9e-3,
    8.333_452e-3,
    4.166_579_6e-2,
    0.166_666_65,
    0.5,
];

/// `exp(x)` for f32, branch-free and vectorisable (Cephes-style range reduction and degree-5
/// polynomial); within 2 ulp of the correctly rounded value on [−87, 88], clamped outside.
#[inline(always)]
fn exp_fast<const FMA: bool>(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    let n = (x * std::f32::consts::LOG2_E).round_ties_even();
    let r = madd::<FMA>(n, -LN2_LO, madd::<FMA>(n, -LN2_HI, x));
    let mut p = EXP_P[0];
    for c in &EXP_P[1..] {
        p = madd::<FMA>(p, r, *c);
    }
    let y = madd::<FMA>(p, r * r, r) + 1.0;
    let scale = f32::from_bits(((n as i32 + 127) as u32) << 23);
    y * scale
}

/// The fast `exp` used by the tabulation kernel (portable variant), exposed for tests.
#[doc(hidden)]
pub fn exp_fast_portable(x: f32) -> f32 {
    exp_fast::<false>(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::merl::Cell;
    use crate::{table::TabulateOptions, table::tabulate};

    fn set() -> Option<NbrdfSet> {
        let d = crate::skip::data_or_skip()?;
        Some(NbrdfSet::load(d.join(crate::data::NBRDF_JSON)).unwrap())
    }

    #[test]
    fn fast_exp_is_accurate() {
        let mut worst = 0.0f64;
        let mut x = -20.0f32;
        while x < 20.0 {
            let e = exp_fast_portable(x) as f64;
            let r = (x as f64).exp();
            worst = worst.max(((e - r) / r).abs());
            x += 0.000_731;
        }
        assert!(worst < 2.5e-7, "max rel err {worst}");
        assert_eq!(exp_fast_portable(0.0), 1.0);
        assert!(exp_fast_portable(-1000.0) >= 0.0 && exp_fast_portable(-1000.0) < 1e-37);
        assert!(exp_fast_portable(1000.0).is_finite());
    }

    #[derive(serde::Deserialize)]
    struct RefFile {
        cases: Vec<RefCase>,
    }
    #[derive(serde::Deserialize)]
    struct RefCase {
        material: String,
        theta_h: f64,
        theta_d: f64,
        phi_d: f64,
        rgb: [f32; 3],
    }

    /// Relative error of `exp(z) = value + 1`, the quantity the float32 reference resolves (its
    /// values are `fl32(exp(z)) − 1`, quantised to 2⁻²³ below 1), and the plain relative error.
    fn errors(got: f32, want: f32) -> (f64, f64) {
        let (g, w) = (got as f64, want as f64);
        let rel1 = ((g + 1.0) - (w + 1.0)).abs() / (w + 1.0);
        let plain = if w > 0.0 { (g - w).abs() / w } else { g.abs() };
        (rel1, plain)
    }

    #[test]
    fn reference_values_match() {
        let Some(s) = set() else { return };
        let dir = crate::data::data_dir().unwrap();
        let text = std::fs::read_to_string(dir.join(crate::data::NBRDF_REFERENCE_JSON)).unwrap();
        let r: RefFile = serde_json::from_str(&text).unwrap();
        assert_eq!(r.cases.len(), 48);
        let mut worst = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for case in &r.cases {
            let net = s.get(&case.material).unwrap();
            let angles = CellAngles {
                theta_h_rad: case.theta_h,
                theta_d_rad: case.theta_d,
                phi_d_rad: case.phi_d,
            };
            let scalar = net.eval_angles(angles);
            let mut batch = [[0.0f32; 3]; 1];
            net.eval_batch(&[angles], &mut batch);
            for c in 0..3 {
                let (a, b) = errors(scalar[c], case.rgb[c]);
                let (cc, d) = errors(batch[0][c], case.rgb[c]);
                worst.0 = worst.0.max(a);
                worst.2 = worst.2.max(cc);
                if case.rgb[c] > 0.01 {
                    worst.1 = worst.1.max(b);
                    worst.3 = worst.3.max(d);
                }
                assert!(
                    a <= 1e-5 && cc <= 1e-5,
                    "{} c{c}: scalar {} batch {} ref {}",
                    case.material,
                    scalar[c],
                    batch[0][c],
                    case.rgb[c]
                );
            }
        }
        eprintln!(
            "NBRDF reference: max rel err of exp(z): scalar {:.3e}, kernel {:.3e}; \
             plain rel err for values > 0.01: scalar {:.3e}, kernel {:.3e}",
            worst.0, worst.2, worst.1, worst.3
        );
        assert!(worst.1 <= 1e-5 && worst.3 <= 1e-5, "{worst:?}");
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_kernel_is_bit_identical_to_the_generic_fma_kernel() {
        if !(std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")) {
            crate::skip::announce("this CPU has no AVX2/FMA (the AVX2 kernel is not used here)");
            return;
        }
        let Some(s) = set() else { return };
        let mut st = 3u64;
        for net in s.iter().take(10) {
            let mut x = [[0.0f32; LANES]; 5];
            for l in 0..LANES {
                let a = CellAngles {
                    theta_h_rad: crate::nbrdf::tests::u(&mut st) * 1.5,
                    theta_d_rad: crate::nbrdf::tests::u(&mut st) * 1.5,
                    phi_d_rad: crate::nbrdf::tests::u(&mut st) * 3.1,
                };
                let v = Nbrdf::input(a);
                for (r, k) in [0usize, 2, 3, 4, 5].iter().enumerate() {
                    x[r][l] = v[*k];
                }
            }
            let mut a = [[0.0f32; LANES]; 3];
            let mut b = [[0.0f32; LANES]; 3];
            // SAFETY: features checked above.
            unsafe { kernel_avx2(net, &x, &mut a) };
            kernel_generic::<true>(net, &x, &mut b);
            assert_eq!(a, b, "{}", net.name());
            let mut c = [[0.0f32; LANES]; 3];
            kernel_generic::<false>(net, &x, &mut c);
            for ch in 0..3 {
                for l in 0..LANES {
                    assert!((c[ch][l] - a[ch][l]).abs() <= 1e-5 * (a[ch][l] + 1.0));
                }
            }
        }
    }

    fn u(s: &mut u64) -> f64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*s >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn loads_100_materials() {
        let Some(s) = set() else { return };
        assert_eq!(s.len(), 100);
        assert!(s.get("blue-acrylic").is_some());
        assert!(s.get("nope").is_none());
        assert_eq!(s.names()[0], "alum-bronze");
    }

    #[test]
    fn kernel_matches_scalar_pass() {
        let Some(s) = set() else { return };
        let g = Grid::COARSE;
        for name in ["blue-acrylic", "chrome", "white-fabric"] {
            let net = s.get(name).unwrap();
            let t = tabulate(net, g, TabulateOptions::default());
            for flat in (0..g.cell_count()).step_by(7) {
                let Some(v) = t.cell_rgb(flat) else { continue };
                let r = net.eval_angles(g.cell_angles(g.cell(flat)));
                for c in 0..3 {
                    // Compare exp(z) = value + 1 (f32 resolution near 1 dominates small values).
                    let rel = ((v[c] + 1.0) - (r[c] + 1.0)).abs() / (r[c] + 1.0);
                    assert!(
                        rel < 3e-6,
                        "{name} cell {flat} ch {c}: {} vs {}",
                        v[c],
                        r[c]
                    );
                }
            }
            // Invalid cells are masked.
            let far = g.flat_index(Cell {
                theta_h_idx: g.theta_h_res - 1,
                theta_d_idx: g.theta_d_res - 1,
                phi_d_idx: 0,
            });
            assert_eq!(t.cell_rgb(far), None);
        }
    }
}
