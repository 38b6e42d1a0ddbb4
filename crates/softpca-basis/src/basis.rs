//! A PCA basis of log-mapped BRDF tables (data README steps 1–5; paper §3.1).
//!
//! Parameters → checked → fit → model with `project`/`reconstruct`, as linfa does:
//!
//! 1. common valid mask of the training tables;
//! 2. cosine map `c = clip(cos θi·cos θo, 0.01, 1)` multiplied into the data;
//! 3. per-direction median over all training columns (one column per material and channel) and the
//!    log-relative mapping `ln((x·c + ε)/(median + ε))`;
//! 4. per-direction mean subtracted; SVD through the `n_col × n_col` Gram matrix (accumulated in
//!    `f64`, eigen-decomposed with nalgebra); the *scaled* principal components `Q = U·diag(s) = X·V`
//!    are kept for the first `K` components;
//! 5. a table is projected channel by channel with Tikhonov regularisation η:
//!    `α_k = Q_kᵀ·b / (s_k² + η)` (= `diag(s/(s²+η))·Uᵀ·b`), giving a 5 × 3 matrix of
//!    [`Coefficients`]; reconstruction is `x = (exp(offset + Σ α_k Q_k) − ε)/c`, clamped at 0, with
//!    `offset = mean + ln(median + ε)`.
//!
//! # Fitting
//! The data matrix `X` (rows × columns, ≈ 1.1 M × 300 on the MERL grid) is never stored: the fit
//! streams over blocks of 256 rows ([`crate::pca_kernels`]). Pass 1 gathers a block, takes the
//! medians (exact selection, hinted by the previous row's median), log-maps and centres it and adds
//! its Gram contribution (SYRK micro-kernel: `f32` products summed over the block, accumulated in
//! `f64`) while the block is in L2 cache. After the eigen-decomposition, pass 2 rebuilds each block
//! with the same arithmetic and multiplies it by `V_K` for the scaled PCs.
//!
//! # Layout
//! Only the common valid cells ("rows") are stored, as runs of consecutive MERL cells. Every per-row
//! quantity is an `f32` array of its own (structure of arrays: `Q_0 … Q_{K−1}`, offset, 1/c), so the
//! reconstruction of a run is one element-wise loop over contiguous memory that the compiler
//! vectorises (AVX-512 or AVX2+FMA is selected at run time), spread over cores with rayon.

use crate::lab;
use crate::mapping::{self, CellAngleRule, LOG_EPS, fast_exp, fast_ln};
use crate::pca_kernels::{self, BLOCK, BlockShape, Isa, MedianSelector, PANEL};
use crate::specularity::MostSignificantDirection;
use brdf_core::merl::INVALID_VALUE;
use brdf_core::{BrdfTable, Grid};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::mem::MaybeUninit;

/// Number of coordinates a material is described by (Serrano et al.: the first 5 PCs).
pub const NUM_COORDS: usize = 5;
/// Tikhonov regularisation of the projection.
pub const DEFAULT_ETA: f64 = 40.0;
/// Components kept by default (≥ 5, enough to show how the error falls with K).
pub const DEFAULT_COMPONENTS: usize = 10;

const EPS32: f32 = LOG_EPS as f32;
/// Fewest parts the stored rows are split into for the parallel projections (a fixed partition:
/// per-part sums combined in part order do not depend on the thread count).
const PARTS_MIN: usize = 32;
/// Number of Gram accumulators of a fit (fixed groups of blocks, summed in group order).
const FIT_GROUPS: usize = 16;

/// The component counts an error-vs-K table reports: those of 1, 2, 3, 5, 8, 12, 20, 30, 50, 80,
/// 120, 200, 300 below `k_max`, then `k_max` itself.
pub fn error_k_list(k_max: usize) -> Vec<usize> {
    const STEPS: [usize; 13] = [1, 2, 3, 5, 8, 12, 20, 30, 50, 80, 120, 200, 300];
    let mut v: Vec<usize> = STEPS.iter().copied().filter(|&k| k < k_max).collect();
    if k_max > 0 {
        v.push(k_max);
    }
    v
}

/// Which of the two bases of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BasisKind {
    /// Trained on all materials (Serrano et al.'s basis).
    Full,
    /// Trained on the diffuse materials only (Malpica et al.'s soft basis).
    Soft,
}

impl BasisKind {
    /// Both bases, full first (the order of [`PerBasis`] and of the slice views, as Figure 9).
    pub const BOTH: [BasisKind; 2] = [BasisKind::Full, BasisKind::Soft];

    /// The other basis.
    pub fn other(self) -> BasisKind {
        match self {
            BasisKind::Full => BasisKind::Soft,
            BasisKind::Soft => BasisKind::Full,
        }
    }

    /// Short label for people ("full PCA", "soft PCA").
    pub fn label(self) -> &'static str {
        match self {
            BasisKind::Full => "full PCA",
            BasisKind::Soft => "soft PCA",
        }
    }
}

/// One value per basis, indexed by [`BasisKind`]: what the code of both bases holds side by side
/// (bases, networks, hulls, frontiers, residuals), instead of `[T; 2]` arrays or `_full` / `_soft`
/// field pairs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct PerBasis<T> {
    /// The value of the full basis.
    pub full: T,
    /// The value of the soft basis.
    pub soft: T,
}

impl<T> PerBasis<T> {
    /// From the two values.
    pub fn new(full: T, soft: T) -> Self {
        PerBasis { full, soft }
    }

    /// One value per basis, made by `f`.
    pub fn from_fn(mut f: impl FnMut(BasisKind) -> T) -> Self {
        PerBasis {
            full: f(BasisKind::Full),
            soft: f(BasisKind::Soft),
        }
    }

    /// The value of `kind`.
    pub fn get(&self, kind: BasisKind) -> &T {
        match kind {
            BasisKind::Full => &self.full,
            BasisKind::Soft => &self.soft,
        }
    }

    /// The value of `kind`, mutably.
    pub fn get_mut(&mut self, kind: BasisKind) -> &mut T {
        match kind {
            BasisKind::Full => &mut self.full,
            BasisKind::Soft => &mut self.soft,
        }
    }

    /// Both values by reference.
    pub fn as_ref(&self) -> PerBasis<&T> {
        PerBasis {
            full: &self.full,
            soft: &self.soft,
        }
    }

    /// Both values mapped by `f`, which is told the basis.
    pub fn map<U>(self, mut f: impl FnMut(BasisKind, T) -> U) -> PerBasis<U> {
        PerBasis {
            full: f(BasisKind::Full, self.full),
            soft: f(BasisKind::Soft, self.soft),
        }
    }

    /// `(kind, value)` for both bases, full first.
    pub fn iter(&self) -> impl Iterator<Item = (BasisKind, &T)> {
        [(BasisKind::Full, &self.full), (BasisKind::Soft, &self.soft)].into_iter()
    }
}

impl<T> std::ops::Index<BasisKind> for PerBasis<T> {
    type Output = T;
    fn index(&self, kind: BasisKind) -> &T {
        self.get(kind)
    }
}

impl<T> std::ops::IndexMut<BasisKind> for PerBasis<T> {
    fn index_mut(&mut self, kind: BasisKind) -> &mut T {
        self.get_mut(kind)
    }
}

impl std::fmt::Display for BasisKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BasisKind::Full => "full",
            BasisKind::Soft => "soft",
        })
    }
}

impl std::str::FromStr for BasisKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "full" => Ok(BasisKind::Full),
            "soft" => Ok(BasisKind::Soft),
            other => Err(format!("unknown basis '{other}' (expected full or soft)")),
        }
    }
}

/// The per-direction median of an even number of columns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MedianRule {
    /// Mean of the two middle values (numpy's `median`).
    #[default]
    Midpoint,
    /// The lower middle value.
    Lower,
    /// The upper middle value.
    Upper,
}

/// Arithmetic of the Gram matrix `XᵀX`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum GramPrecision {
    /// `f32` products summed over blocks of ≤ 256 rows, block sums accumulated in `f64`.
    #[default]
    F32Blocks,
    /// Everything in `f64` (dgemm); about twice as slow.
    F64,
}

/// Why a basis could not be trained, or a table not projected.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BasisError {
    /// Fewer than [`NUM_COORDS`] components requested.
    #[error("a basis needs at least {NUM_COORDS} components, {0} requested")]
    TooFewComponents(usize),
    /// η is negative or not finite.
    #[error("the Tikhonov η must be finite and ≥ 0, got {0}")]
    BadEta(f64),
    /// Not enough training columns for the requested components.
    #[error(
        "{components} components need at least {needed} training columns (materials × 3), got {got}"
    )]
    TooFewMaterials {
        /// Components requested.
        components: usize,
        /// Columns needed.
        needed: usize,
        /// Columns given.
        got: usize,
    },
    /// Two tables (or a table and the basis) live on different grids.
    #[error("table '{name}' is on grid {got}, expected {expected}")]
    GridMismatch {
        /// Name of the table.
        name: String,
        /// The grid expected.
        expected: Grid,
        /// The table's grid.
        got: Grid,
    },
    /// The training tables share too few valid cells.
    #[error("the training tables share only {0} valid cells")]
    NoCommonValidCells(usize),
    /// The grid is too large for 32-bit cell indices.
    #[error("grid {0} has too many cells")]
    GridTooLarge(Grid),
    /// The table has no valid cell in common with the basis.
    #[error("the table has no valid cell in common with the basis")]
    NothingToProject,
    /// A coefficient list of the wrong length.
    #[error("expected at most {max} coefficient rows, got {got}")]
    WrongCoefficientCount {
        /// Components of the basis.
        max: usize,
        /// Rows given.
        got: usize,
    },
    /// A residual made by another basis.
    #[error("the residual belongs to another basis ({0})")]
    ResidualMismatch(String),
}

/// Parameters of a basis (see [`BasisParams::check`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasisParams {
    /// Full or soft.
    pub kind: BasisKind,
    /// Components kept (K ≥ 5).
    pub components: usize,
    /// Tikhonov η of the projection.
    pub eta: f64,
    /// Median definition.
    pub median: MedianRule,
    /// Angles the cosine map is evaluated at.
    pub cos_angles: CellAngleRule,
    /// Gram matrix arithmetic.
    pub gram: GramPrecision,
}

impl Default for BasisParams {
    fn default() -> Self {
        BasisParams {
            kind: BasisKind::Full,
            components: DEFAULT_COMPONENTS,
            eta: DEFAULT_ETA,
            median: MedianRule::default(),
            cos_angles: CellAngleRule::default(),
            gram: GramPrecision::default(),
        }
    }
}

/// Parameters that passed [`BasisParams::check`].
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedBasisParams(BasisParams);

impl BasisParams {
    /// Default parameters for a basis of the given kind.
    pub fn new(kind: BasisKind) -> Self {
        BasisParams {
            kind,
            ..Default::default()
        }
    }

    /// Set K.
    pub fn components(mut self, k: usize) -> Self {
        self.components = k;
        self
    }

    /// Validate.
    pub fn check(self) -> Result<CheckedBasisParams, BasisError> {
        if self.components < NUM_COORDS {
            return Err(BasisError::TooFewComponents(self.components));
        }
        if !self.eta.is_finite() || self.eta < 0.0 {
            return Err(BasisError::BadEta(self.eta));
        }
        Ok(CheckedBasisParams(self))
    }
}

/// A stage of [`CheckedBasisParams::fit_with_progress`], with its fraction done.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FitStage {
    /// Mask, cosine map, medians and log mapping.
    Mapping,
    /// Accumulating the Gram matrix (fraction of rows done).
    Gram(f32),
    /// Eigen-decomposition.
    Eigen,
    /// Computing the scaled PCs.
    Components,
}

/// How PC signs were fixed (SVD signs are arbitrary).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SignReference {
    /// Each PC's entry of largest magnitude is positive.
    LargestEntryPositive,
    /// Aligned in coefficient (Y) space with Serrano et al.'s published pcL.
    SerranoPcl {
        /// Materials used.
        materials: usize,
        /// Per-PC correlation of our Y with Serrano's Y *before* flipping.
        y_correlation: Vec<f64>,
    },
}

/// Everything about a basis except its big arrays (serialized as the JSON header of a model file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasisMeta {
    /// Full or soft.
    pub kind: BasisKind,
    /// Grid of the training tables.
    pub grid: Grid,
    /// Components kept.
    pub components: usize,
    /// Tikhonov η.
    pub eta: f64,
    /// ε of the log mapping.
    pub log_eps: f64,
    /// Lower clip of the cosine map.
    pub cos_clip_min: f64,
    /// Median definition used.
    pub median_rule: MedianRule,
    /// Cosine-map angles used.
    pub cos_angles: CellAngleRule,
    /// Gram arithmetic used.
    pub gram: GramPrecision,
    /// Training materials, in column order (3 columns each: R, G, B).
    pub materials: Vec<String>,
    /// All eigenvalues of the centred Gram matrix (= squared singular values), descending.
    pub eigenvalues: Vec<f64>,
    /// Sign applied to each kept PC relative to the raw eigenvector (±1).
    pub sign_flips: Vec<i8>,
    /// How the signs were chosen.
    pub sign_reference: SignReference,
    /// The most significant direction (computed on the full basis; copied into the soft one).
    pub most_significant: Option<MostSignificantDirection>,
    /// Specularity threshold (diffuse below).
    pub specularity_threshold: f64,
    /// Number of stored cells.
    pub row_count: usize,
    /// `Q_kᵀQ_k` of each kept PC: the eigenvalue, except for a PC rotated by
    /// [`crate::serrano_coords::align_pc5_subspace`] (its Rayleigh quotient). Projection divides by
    /// `pc_gram_k + η`. Empty in files that predate it (then the eigenvalues are used).
    #[serde(default)]
    pub pc_gram: Vec<f64>,
    /// Weights `w` (over PC5, PC6, …) of a rotated PC5, `Q5' = Σ w_j Q_{5+j}` (unit vector), if any.
    #[serde(default)]
    pub pc5_rotation: Option<Vec<f64>>,
}

/// The 5 × 3 coordinates of a material in a basis (PC × RGB), with the CIE L*a*b* form of each
/// PC's RGB triple (pcL = the five L* values, what the attribute networks see).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coefficients {
    rgb: [[f64; 3]; NUM_COORDS],
    lab: [[f64; 3]; NUM_COORDS],
}

impl Coefficients {
    /// From RGB coefficient triples (one per PC).
    pub fn from_rgb(rgb: [[f64; 3]; NUM_COORDS]) -> Self {
        let lab = rgb.map(lab::rgb_to_lab);
        Coefficients { rgb, lab }
    }

    /// From (L*, a*, b*) triples (one per PC).
    pub fn from_lab(lab: [[f64; 3]; NUM_COORDS]) -> Self {
        Coefficients {
            rgb: lab.map(lab::lab_to_rgb),
            lab,
        }
    }

    /// From pcL and each PC's (a*, b*).
    pub fn from_pcl_ab(pcl: [f64; NUM_COORDS], ab: [[f64; 2]; NUM_COORDS]) -> Self {
        let mut lab = [[0.0; 3]; NUM_COORDS];
        for k in 0..NUM_COORDS {
            lab[k] = [pcl[k], ab[k][0], ab[k][1]];
        }
        Self::from_lab(lab)
    }

    /// From pcL alone with neutral colour (a* = b* = 0, i.e. equal R, G, B).
    pub fn from_pcl_grey(pcl: [f64; NUM_COORDS]) -> Self {
        Self::from_pcl_ab(pcl, [[0.0; 2]; NUM_COORDS])
    }

    /// The same a*, b* with new L* values (Serrano's editor rule).
    pub fn with_pcl(&self, pcl: [f64; NUM_COORDS]) -> Self {
        Self::from_pcl_ab(pcl, self.ab())
    }

    /// RGB coefficients, `[pc][channel]`.
    pub fn rgb(&self) -> &[[f64; 3]; NUM_COORDS] {
        &self.rgb
    }

    /// (L*, a*, b*) per PC.
    pub fn lab(&self) -> &[[f64; 3]; NUM_COORDS] {
        &self.lab
    }

    /// pcL: the five L* values.
    pub fn pcl(&self) -> [f64; NUM_COORDS] {
        self.lab.map(|l| l[0])
    }

    /// (a*, b*) per PC.
    pub fn ab(&self) -> [[f64; 2]; NUM_COORDS] {
        self.lab.map(|l| [l[1], l[2]])
    }

    /// Luminance Y of each PC's RGB triple.
    pub fn y(&self) -> [f64; NUM_COORDS] {
        self.rgb.map(lab::y_of_rgb)
    }

    /// The RGB coefficients in `f32`, as the reconstruction uses them (`[pc][channel]`).
    pub fn rgb_f32(&self) -> [[f32; 3]; NUM_COORDS] {
        self.rgb.map(|c| c.map(|v| v as f32))
    }
}

/// A run of consecutive valid cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Run {
    flat: u32,
    len: u32,
    row: u32,
}

/// A slice of the grid processed by one task: cells `flat_start..flat_end`, runs `runs`.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Part {
    flat_start: usize,
    flat_end: usize,
    runs: std::ops::Range<usize>,
}

/// The stored arrays of a basis (all per-row arrays have `row_count` entries): what the model file
/// writes beside [`BasisMeta`], and what [`Basis::from_parts`] checks and assembles.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct BasisArrays {
    /// (flat start, length) of each run of valid cells.
    pub runs: Vec<[u32; 2]>,
    /// Cosine map per row.
    pub cos: Vec<f32>,
    /// Mean of the log-mapped training columns per row.
    pub mean: Vec<f32>,
    /// Median of the cosine-weighted training columns per row.
    pub median: Vec<f32>,
    /// Scaled PCs, `K × rows` (PC-major).
    pub pcs: Vec<f32>,
    /// Coordinates of the training columns (`V`, `n_col × K`, row-major, f64).
    pub train_coords: Vec<f64>,
}

/// A trained basis. Cheap to clone? No: it holds ~(K + 4)·rows floats. Share it by reference.
#[derive(Clone, Debug)]
pub struct Basis {
    meta: BasisMeta,
    arrays: BasisArrays,
    runs: Vec<Run>,
    parts: Vec<Part>,
    offset: Vec<f32>,
    inv_cos: Vec<f32>,
}

/// [`Basis::row_of_flat`]'s marker of a cell the basis does not store.
pub const ROW_NONE: u32 = u32::MAX;

/// Borrowed per-row arrays of a basis (see [`Basis::row_arrays`]); all `row_count` long.
#[derive(Clone, Copy, Debug)]
pub struct RowArrays<'a> {
    /// `ln(median + ε) + mean` of the log mapping, per row.
    pub offset: &'a [f32],
    /// `1 / c`, the inverse cosine map, per row.
    pub inv_cos: &'a [f32],
    /// The first five scaled PCs, per row.
    pub pcs: [&'a [f32]; NUM_COORDS],
}

/// What the first 5 PCs of a basis do not capture of one table: the log-space residual
/// `ln(x·c + ε) − offset − Σ α_k Q_k` per stored cell and channel, for adding back during edits
/// (see [`Basis::reconstruct_with_residual`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogResidual {
    /// Basis it belongs to.
    pub kind: BasisKind,
    /// Grid of the basis.
    pub grid: Grid,
    /// Channel-major residual over the basis' rows (`3 × rows`); 0 where the table was invalid.
    pub values: Vec<f32>,
    /// Rows where the original table was invalid (restored as invalid).
    pub invalid_rows: Vec<u32>,
}

impl LogResidual {
    /// RMS of the residual over valid rows and channels.
    pub fn rms(&self) -> f64 {
        let n = self.values.len() as f64 - 3.0 * self.invalid_rows.len() as f64;
        if n <= 0.0 {
            return 0.0;
        }
        (self.values.iter().map(|v| (*v as f64).powi(2)).sum::<f64>() / n).sqrt()
    }
}

impl Default for Basis {
    /// An empty basis (no stored cells) on a 1×1×1 grid: what a deserialized `softpca::models::ModelSet`
    /// holds before its arrays are attached. Projecting with it fails; reconstructing gives an
    /// all-invalid table.
    fn default() -> Self {
        let grid = Grid {
            theta_h_res: 1,
            theta_d_res: 1,
            phi_d_res: 1,
        };
        Basis {
            meta: BasisMeta {
                kind: BasisKind::Full,
                grid,
                components: 0,
                eta: DEFAULT_ETA,
                log_eps: LOG_EPS,
                cos_clip_min: mapping::COS_CLIP_MIN,
                median_rule: MedianRule::default(),
                cos_angles: CellAngleRule::default(),
                gram: GramPrecision::default(),
                materials: Vec::new(),
                eigenvalues: Vec::new(),
                sign_flips: Vec::new(),
                sign_reference: SignReference::LargestEntryPositive,
                most_significant: None,
                specularity_threshold: crate::specularity::SPECULARITY_THRESHOLD,
                row_count: 0,
                pc_gram: Vec::new(),
                pc5_rotation: None,
            },
            arrays: BasisArrays::default(),
            runs: Vec::new(),
            parts: Vec::new(),
            offset: Vec::new(),
            inv_cos: Vec::new(),
        }
    }
}

fn runs_from_mask(mask: &[bool]) -> Vec<[u32; 2]> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < mask.len() {
        if mask[i] {
            let start = i;
            while i < mask.len() && mask[i] {
                i += 1;
            }
            runs.push([start as u32, (i - start) as u32]);
        } else {
            i += 1;
        }
    }
    runs
}

impl CheckedBasisParams {
    /// The parameters.
    pub fn params(&self) -> &BasisParams {
        &self.0
    }

    /// Train on named tables (all on one grid).
    pub fn fit(&self, materials: &[(&str, &BrdfTable)]) -> Result<Basis, BasisError> {
        self.fit_with_progress(materials, &mut |_| {})
    }

    /// Train, reporting the stages through `progress`.
    pub fn fit_with_progress(
        &self,
        materials: &[(&str, &BrdfTable)],
        progress: &mut dyn FnMut(FitStage),
    ) -> Result<Basis, BasisError> {
        let p = &self.0;
        let k = p.components;
        let ncols = 3 * materials.len();
        if ncols < k + 1 {
            return Err(BasisError::TooFewMaterials {
                components: k,
                needed: k + 1,
                got: ncols,
            });
        }
        let grid = materials[0].1.grid();
        for (name, t) in materials {
            if t.grid() != grid {
                return Err(BasisError::GridMismatch {
                    name: name.to_string(),
                    expected: grid,
                    got: t.grid(),
                });
            }
        }
        if grid.cell_count() >= u32::MAX as usize {
            return Err(BasisError::GridTooLarge(grid));
        }
        progress(FitStage::Mapping);
        let t_start = std::time::Instant::now();
        let tables: Vec<&BrdfTable> = materials.iter().map(|m| m.1).collect();
        let mask = common_mask(&tables, grid.cell_count());
        let run_list = runs_from_mask(&mask);
        drop(mask);
        let valid_flat: Vec<u32> = run_list.iter().flat_map(|&[s, l]| s..s + l).collect();
        let rows = valid_flat.len();
        if rows <= k {
            return Err(BasisError::NoCommonValidCells(rows));
        }
        let cos: Vec<f32> = valid_flat
            .par_iter()
            .with_min_len(4096)
            .map(|&f| mapping::cosine_map(grid, f as usize, p.cos_angles) as f32)
            .collect();
        let t_mask = t_start.elapsed().as_secs_f64();

        // Pass 1, streamed over blocks of rows: gather the cosine-weighted columns, take the
        // per-direction medians, log-map and centre each row, add the block's Gram contribution
        // into the worker's accumulator. X is never stored whole.
        let isa = Isa::detect();
        let shape = BlockShape::new(ncols);
        let stride = shape.stride();
        // One Gram accumulator per fixed group of blocks (not per thread): each group adds its
        // blocks in row order, and the groups are summed in group order, so the Gram matrix —
        // and everything fitted from it — is the same whatever the thread count (issue 17).
        let workers: Vec<std::sync::Mutex<FitWorker>> = (0..FIT_GROUPS)
            .map(|_| std::sync::Mutex::new(FitWorker::new(shape, true)))
            .collect();
        let worker_at = |i: usize| {
            workers[i % FIT_GROUPS]
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
        };
        let ctx = BlockContext {
            tables: &tables,
            flats: &valid_flat,
            cos: &cos,
            shape,
        };
        let mut median = vec![0f32; rows];
        let mut mean = vec![0f32; rows];
        let nblocks = rows.div_ceil(BLOCK);
        let chunk_rows = nblocks.div_ceil(16).max(1) * BLOCK;
        for (ci, (med_c, mean_c)) in median
            .chunks_mut(chunk_rows)
            .zip(mean.chunks_mut(chunk_rows))
            .enumerate()
        {
            let base = ci * chunk_rows;
            let group_rows = med_c.len().div_ceil(BLOCK).div_ceil(FIT_GROUPS).max(1) * BLOCK;
            med_c
                .par_chunks_mut(group_rows)
                .zip(mean_c.par_chunks_mut(group_rows))
                .enumerate()
                .for_each(|(gi, (medg, meang))| {
                    let mut w = worker_at(gi);
                    let w = &mut *w;
                    for (b, (medb, meanb)) in medg
                        .chunks_mut(BLOCK)
                        .zip(meang.chunks_mut(BLOCK))
                        .enumerate()
                    {
                        let r0 = base + gi * group_rows + b * BLOCK;
                        ctx.pass1(isa, w, r0, medb, meanb, p.median, p.gram);
                    }
                });
            progress(FitStage::Gram(
                ((base + med_c.len()) as f64 / rows as f64) as f32,
            ));
        }
        let mut g = vec![0f64; stride * stride];
        for w in &workers {
            let mut w = w.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            for (a, b) in g.iter_mut().zip(&w.g) {
                *a += b;
            }
            w.g = Vec::new();
        }
        let t_pass1 = t_start.elapsed().as_secs_f64();

        progress(FitStage::Eigen);
        // The kernels fill the upper triangle (and the diagonal tiles): mirror it.
        let gm = nalgebra::DMatrix::from_fn(ncols, ncols, |i, j| {
            let (a, b) = if i <= j { (i, j) } else { (j, i) };
            g[a * stride + b]
        });
        drop(g);
        let eig = nalgebra::SymmetricEigen::new(gm);
        let mut order: Vec<usize> = (0..ncols).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let eigenvalues: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i].max(0.0)).collect();
        // V_K, ncols × K row-major.
        let mut v = vec![0f64; ncols * k];
        for (kk, &i) in order.iter().take(k).enumerate() {
            for r in 0..ncols {
                v[r * k + kk] = eig.eigenvectors[(r, i)];
            }
        }
        let t_eig = t_start.elapsed().as_secs_f64();

        // Pass 2: rebuild each block of X (same arithmetic as pass 1, medians and means known)
        // and multiply it by V_K.
        progress(FitStage::Components);
        let mut vt = vec![0f32; k * stride];
        for kk in 0..k {
            for s in 0..ncols {
                vt[kk * stride + s] = v[s * k + kk] as f32;
            }
        }
        let mut pcs_rm = vec![0f32; rows * k];
        pcs_rm
            .par_chunks_mut(BLOCK * k)
            .zip(median.par_chunks(BLOCK).zip(mean.par_chunks(BLOCK)))
            .enumerate()
            .for_each(|(b, (out, (medb, meanb)))| {
                // Scratch buffers only (pass 2 accumulates nothing across blocks).
                let mut w = worker_at(rayon::current_thread_index().unwrap_or(0));
                let w = &mut *w;
                ctx.pass2(isa, w, b * BLOCK, medb, meanb, &vt, k, out);
            });
        drop(workers);
        let mut pcs = vec![0f32; k * rows];
        pcs.par_chunks_mut(rows).enumerate().for_each(|(kk, q)| {
            for (r, d) in q.iter_mut().enumerate() {
                *d = pcs_rm[r * k + kk];
            }
        });
        drop(pcs_rm);
        drop(valid_flat);
        let t_pcs = t_start.elapsed().as_secs_f64();
        tracing::debug!(
            "{} basis ({rows} rows × {ncols} columns): mask+cos {t_mask:.3} s, pass 1 (map+Gram) {:.3} s, eigen {:.3} s, pass 2 (PCs) {:.3} s",
            p.kind,
            t_pass1 - t_mask,
            t_eig - t_pass1,
            t_pcs - t_eig
        );
        let meta = BasisMeta {
            kind: p.kind,
            grid,
            components: k,
            eta: p.eta,
            log_eps: LOG_EPS,
            cos_clip_min: mapping::COS_CLIP_MIN,
            median_rule: p.median,
            cos_angles: p.cos_angles,
            gram: p.gram,
            materials: materials.iter().map(|m| m.0.to_string()).collect(),
            eigenvalues,
            sign_flips: vec![1; k],
            sign_reference: SignReference::LargestEntryPositive,
            most_significant: None,
            specularity_threshold: crate::specularity::SPECULARITY_THRESHOLD,
            row_count: rows,
            pc_gram: Vec::new(),
            pc5_rotation: None,
        };
        let arrays = BasisArrays {
            runs: run_list,
            cos,
            mean,
            median,
            pcs,
            train_coords: v,
        };
        let mut basis =
            Basis::from_parts(meta, arrays).map_err(|_| BasisError::NoCommonValidCells(rows))?;
        // Deterministic sign convention: each PC's largest entry positive.
        let flips: Vec<bool> = (0..k)
            .map(|kk| {
                let q = basis.pc(kk);
                let (mut best, mut val) = (0f32, 0f32);
                for &a in q {
                    if a.abs() > best {
                        best = a.abs();
                        val = a;
                    }
                }
                val < 0.0
            })
            .collect();
        for (kk, f) in flips.into_iter().enumerate() {
            if f {
                basis.flip_pc(kk);
            }
        }
        Ok(basis)
    }
}

/// The common valid mask of the tables (a cell is valid where channel 0 is ≥ 0).
fn common_mask(tables: &[&BrdfTable], n: usize) -> Vec<bool> {
    const CHUNK: usize = 1 << 14;
    let mut mask = vec![true; n];
    mask.par_chunks_mut(CHUNK).enumerate().for_each(|(c, m)| {
        let f0 = c * CHUNK;
        let n = m.len();
        for t in tables {
            for (v, x) in m.iter_mut().zip(&t.channel(0)[f0..f0 + n]) {
                *v &= *x >= 0.0;
            }
        }
    });
    mask
}

/// Per-thread buffers of a fit: one block of X (panel-major, see [`pca_kernels`]), the median
/// keys of a row, and the Gram accumulator.
struct FitWorker {
    xb: Vec<f32>,
    keys: Vec<u32>,
    known: Vec<f32>,
    sel: MedianSelector,
    g: Vec<f64>,
}

impl FitWorker {
    fn new(shape: BlockShape, gram: bool) -> Self {
        let st = shape.stride();
        FitWorker {
            xb: vec![0f32; shape.len()],
            keys: vec![0u32; shape.ncols],
            known: Vec::with_capacity(2 * BLOCK),
            sel: MedianSelector::default(),
            g: if gram {
                vec![0f64; st * st]
            } else {
                Vec::new()
            },
        }
    }
}

/// What building a block of X needs.
struct BlockContext<'a> {
    tables: &'a [&'a BrdfTable],
    flats: &'a [u32],
    cos: &'a [f32],
    shape: BlockShape,
}

impl BlockContext<'_> {
    /// Pass 1 on rows `r0..r0 + med.len()`: gather, map, add the Gram contribution.
    #[allow(clippy::too_many_arguments)]
    fn pass1(
        &self,
        isa: Isa,
        w: &mut FitWorker,
        r0: usize,
        med: &mut [f32],
        mean: &mut [f32],
        rule: MedianRule,
        gram: GramPrecision,
    ) {
        match isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX-512F, AVX2 and FMA are available (detected at run time).
            Isa::Avx512 => unsafe { self.build_avx512(w, r0, med, mean, Some(rule)) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 and FMA are available (detected at run time).
            Isa::Avx2 => unsafe { self.build_avx2(w, r0, med, mean, Some(rule)) },
            _ => self.build(w, r0, med, mean, Some(rule)),
        }
        let nr = med.len();
        match gram {
            GramPrecision::F32Blocks => {
                pca_kernels::syrk_block(isa, &w.xb, nr, self.shape, &mut w.g)
            }
            GramPrecision::F64 => pca_kernels::syrk_block_f64(&w.xb, nr, self.shape, &mut w.g),
        }
    }

    /// Pass 2 on rows `r0..r0 + med.len()`: rebuild the block of X, multiply by `Vᵀ`.
    #[allow(clippy::too_many_arguments)]
    fn pass2(
        &self,
        isa: Isa,
        w: &mut FitWorker,
        r0: usize,
        med: &[f32],
        mean: &[f32],
        vt: &[f32],
        k: usize,
        out: &mut [f32],
    ) {
        // The medians and means are inputs here (`None` rule): copy them into scratch slices.
        let nr = med.len();
        let mut mm = std::mem::take(&mut w.known);
        mm.clear();
        mm.extend_from_slice(med);
        mm.extend_from_slice(mean);
        let (md, mu) = mm.split_at_mut(nr);
        match isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX-512F, AVX2 and FMA are available (detected at run time).
            Isa::Avx512 => unsafe { self.build_avx512(w, r0, md, mu, None) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 and FMA are available (detected at run time).
            Isa::Avx2 => unsafe { self.build_avx2(w, r0, md, mu, None) },
            _ => self.build(w, r0, md, mu, None),
        }
        w.known = mm;
        pca_kernels::pcs_block(isa, &w.xb, nr, self.shape, vt, k, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn build_avx512(
        &self,
        w: &mut FitWorker,
        r0: usize,
        med: &mut [f32],
        mean: &mut [f32],
        rule: Option<MedianRule>,
    ) {
        self.build(w, r0, med, mean, rule)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn build_avx2(
        &self,
        w: &mut FitWorker,
        r0: usize,
        med: &mut [f32],
        mean: &mut [f32],
        rule: Option<MedianRule>,
    ) {
        self.build(w, r0, med, mean, rule)
    }

    /// Gather and map one block: with a median rule, compute the medians and means (pass 1);
    /// without, use the given ones (pass 2).
    #[inline(always)]
    fn build(
        &self,
        w: &mut FitWorker,
        r0: usize,
        med: &mut [f32],
        mean: &mut [f32],
        rule: Option<MedianRule>,
    ) {
        self.gather(r0, med.len(), &mut w.xb);
        match rule {
            Some(rule) => self.map_rows(&mut w.xb, med, mean, rule, &mut w.keys, &mut w.sel),
            None => self.remap_rows(&mut w.xb, med, mean),
        }
    }

    #[inline(always)]
    /// `xb ← x·c` for rows `r0..r0 + nr` (column `3j + ch` = table j, channel ch).
    fn gather(&self, r0: usize, nr: usize, xb: &mut [f32]) {
        let flats = &self.flats[r0..r0 + nr];
        let cb = &self.cos[r0..r0 + nr];
        // Cells of the next block (approximately: its first to last cell).
        let next = match (
            self.flats.get(r0 + nr),
            self.flats.get((r0 + nr + BLOCK).min(self.flats.len()) - 1),
        ) {
            (Some(&a), Some(&b)) if b >= a => a as usize..b as usize + 1,
            _ => 0..0,
        };
        // Rows of a block are consecutive cells within runs: read each table's three channels
        // as contiguous slices per run.
        let mut i0 = 0;
        while i0 < nr {
            let f0 = flats[i0] as usize;
            let mut len = 1;
            while i0 + len < nr && flats[i0 + len] as usize == f0 + len {
                len += 1;
            }
            let c = &cb[i0..i0 + len];
            for (j, t) in self.tables.iter().enumerate() {
                for ch in 0..3 {
                    let s = 3 * j + ch;
                    let chan = t.channel(ch);
                    // The tables are far larger than the caches and read as 3·n streams at once,
                    // too many for the hardware prefetchers: fetch this stream's part of the
                    // following block (usually this thread's next one) while working on this one.
                    if i0 == 0 {
                        prefetch_next(chan, next.clone());
                    }
                    let src = &chan[f0..f0 + len];
                    let o = self.shape.idx(i0, s);
                    let dst = &mut xb[o..o + (len - 1) * PANEL + 1];
                    for (i, (x, c)) in src.iter().zip(c).enumerate() {
                        dst[i * PANEL] = x * c;
                    }
                }
            }
            i0 += len;
        }
    }

    #[inline(always)]
    /// Pass 1 on a gathered block: per row the median (`med`), then
    /// `ln(x·c + ε) − ln(median + ε)` centred by its mean (`mean`).
    fn map_rows(
        &self,
        xb: &mut [f32],
        med: &mut [f32],
        mean: &mut [f32],
        rule: MedianRule,
        keys: &mut [u32],
        sel: &mut MedianSelector,
    ) {
        let sh = self.shape;
        for (i, (md, mu)) in med.iter_mut().zip(mean.iter_mut()).enumerate() {
            for p in 0..sh.npanels {
                let seg = row_segment(xb, sh, i, p);
                for (key, v) in keys[p * PANEL..].iter_mut().zip(seg.iter()) {
                    *key = pca_kernels::median_key(*v);
                }
            }
            *md = sel.select(keys, rule);
            let lmed = ((*md as f64) + LOG_EPS).ln() as f32;
            let mut lanes = [0f32; PANEL];
            for p in 0..sh.npanels {
                let seg = row_segment(xb, sh, i, p);
                for (v, l) in seg.iter_mut().zip(lanes.iter_mut()) {
                    *v = fast_ln(*v + EPS32) - lmed;
                    *l += *v;
                }
            }
            let sum: f64 = lanes.iter().map(|v| *v as f64).sum();
            let m = (sum / sh.ncols as f64) as f32;
            for p in 0..sh.npanels {
                for v in row_segment(xb, sh, i, p) {
                    *v -= m;
                }
            }
            *mu = m;
        }
    }

    #[inline(always)]
    /// Pass 2 on a gathered block: the same mapping as [`BlockContext::map_rows`] with the
    /// medians and means known.
    fn remap_rows(&self, xb: &mut [f32], med: &mut [f32], mean: &[f32]) {
        let sh = self.shape;
        // med ← ln(median + ε) (a scratch copy).
        for m in med.iter_mut() {
            *m = ((*m as f64) + LOG_EPS).ln() as f32;
        }
        for p in 0..sh.npanels {
            let w = PANEL.min(sh.ncols - p * PANEL);
            let pan = &mut xb[p * BLOCK * PANEL..(p + 1) * BLOCK * PANEL];
            for ((seg, lmed), mu) in pan.chunks_exact_mut(PANEL).zip(med.iter()).zip(mean) {
                for v in &mut seg[..w] {
                    *v = (fast_ln(*v + EPS32) - *lmed) - *mu;
                }
            }
        }
    }
}

/// Prefetch `v[range]` into the caches (a no-op off x86-64).
#[inline(always)]
fn prefetch_next(v: &[f32], range: std::ops::Range<usize>) {
    #[cfg(target_arch = "x86_64")]
    {
        let end = range.end.min(v.len());
        let mut i = range.start;
        while i < end {
            // SAFETY: i < v.len(); prefetching has no architectural effect.
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T1 }>(
                    v.as_ptr().add(i) as *const i8,
                )
            };
            i += 16;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (v, range);
}

/// The real (unpadded) columns of row `i` in panel `p` of a block buffer.
#[inline(always)]
fn row_segment(xb: &mut [f32], sh: BlockShape, i: usize, p: usize) -> &mut [f32] {
    let o = p * BLOCK * PANEL + i * PANEL;
    let w = PANEL.min(sh.ncols - p * PANEL);
    &mut xb[o..o + w]
}

/// Why stored arrays do not form a basis.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LayoutError {
    /// A length or an index of the arrays disagrees with the metadata (the message says which).
    #[error("{0}")]
    Inconsistent(String),
}

impl Basis {
    /// Assemble from metadata and arrays, checking every length and index.
    pub fn from_parts(mut meta: BasisMeta, arrays: BasisArrays) -> Result<Basis, LayoutError> {
        let bad = |s: String| Err(LayoutError::Inconsistent(s));
        if meta.pc_gram.is_empty() {
            meta.pc_gram = meta
                .eigenvalues
                .iter()
                .take(meta.components)
                .copied()
                .collect();
        }
        let rows = meta.row_count;
        let k = meta.components;
        let n_cells = meta.grid.cell_count();
        if k < NUM_COORDS {
            return bad(format!("{k} components"));
        }
        for (name, len) in [
            ("cos", arrays.cos.len()),
            ("mean", arrays.mean.len()),
            ("median", arrays.median.len()),
        ] {
            if len != rows {
                return bad(format!("array {name} has {len} entries, expected {rows}"));
            }
        }
        if arrays.pcs.len() != k * rows {
            return bad(format!(
                "pcs has {} entries, expected {}",
                arrays.pcs.len(),
                k * rows
            ));
        }
        let ncols = 3 * meta.materials.len();
        if arrays.train_coords.len() != ncols * k {
            return bad(format!(
                "train_coords has {} entries, expected {}",
                arrays.train_coords.len(),
                ncols * k
            ));
        }
        if meta.sign_flips.len() != k {
            return bad(format!(
                "{} sign flips for {k} components",
                meta.sign_flips.len()
            ));
        }
        if meta.eigenvalues.len() < k || meta.pc_gram.len() != k {
            return bad(format!(
                "{} eigenvalues and {} PC norms for {k} components",
                meta.eigenvalues.len(),
                meta.pc_gram.len()
            ));
        }
        let mut runs = Vec::with_capacity(arrays.runs.len());
        let mut row = 0usize;
        let mut prev_end = 0usize;
        for &[flat, len] in &arrays.runs {
            let (f, l) = (flat as usize, len as usize);
            if l == 0 || f < prev_end || f + l > n_cells {
                return bad(format!("run {f}+{l} out of order or outside the grid"));
            }
            runs.push(Run {
                flat,
                len,
                row: row as u32,
            });
            row += l;
            prev_end = f + l;
        }
        if row != rows {
            return bad(format!("runs cover {row} cells, expected {rows}"));
        }
        if arrays.cos.iter().any(|c| !(c.is_finite() && *c > 0.0))
            || arrays.median.iter().any(|m| !(m.is_finite() && *m >= 0.0))
            || arrays.mean.iter().any(|m| !m.is_finite())
            || arrays.pcs.iter().any(|m| !m.is_finite())
        {
            return bad("non-finite or out-of-range values".into());
        }
        // Parts: a fixed partition of the rows (at least 32 parts, at most 64k rows each), the
        // same whatever the thread count, so that per-part sums combined in part order give the
        // same bits on every machine (see `crate::ordered`).
        let target = rows.div_ceil(PARTS_MIN).clamp(1, 1 << 16);
        let mut parts = Vec::new();
        let mut start_run = 0;
        let mut acc = 0usize;
        for (i, r) in runs.iter().enumerate() {
            acc += r.len as usize;
            if acc >= target || i + 1 == runs.len() {
                parts.push(Part {
                    flat_start: 0,
                    flat_end: 0,
                    runs: start_run..i + 1,
                });
                start_run = i + 1;
                acc = 0;
            }
        }
        for i in 0..parts.len() {
            parts[i].flat_start = if i == 0 {
                0
            } else {
                runs[parts[i].runs.start].flat as usize
            };
        }
        for i in 0..parts.len() {
            parts[i].flat_end = if i + 1 < parts.len() {
                parts[i + 1].flat_start
            } else {
                n_cells
            };
        }
        let offset = arrays
            .mean
            .iter()
            .zip(&arrays.median)
            .map(|(&m, &med)| (m as f64 + (med as f64 + LOG_EPS).ln()) as f32)
            .collect();
        let inv_cos = arrays.cos.iter().map(|&c| 1.0 / c).collect();
        Ok(Basis {
            meta,
            arrays,
            runs,
            parts,
            offset,
            inv_cos,
        })
    }

    /// The stored arrays (what the model file writes).
    pub fn arrays(&self) -> &BasisArrays {
        &self.arrays
    }

    pub(crate) fn meta_mut(&mut self) -> &mut BasisMeta {
        &mut self.meta
    }

    /// Records the most significant direction (found on the full basis) and the specularity
    /// threshold the training used, so the basis can measure specularity on its own.
    pub fn set_specularity_reference(&mut self, msd: MostSignificantDirection, threshold: f64) {
        self.meta.most_significant = Some(msd);
        self.meta.specularity_threshold = threshold;
    }

    /// Flip the sign of PC `k` (its scaled PC and training coordinates), recording it.
    pub(crate) fn flip_pc(&mut self, k: usize) {
        let rows = self.meta.row_count;
        for v in &mut self.arrays.pcs[k * rows..(k + 1) * rows] {
            *v = -*v;
        }
        let kk = self.meta.components;
        for r in 0..self.arrays.train_coords.len() / kk {
            self.arrays.train_coords[r * kk + k] *= -1.0;
        }
        self.meta.sign_flips[k] = -self.meta.sign_flips[k];
    }

    /// Replace PC5 by the unit combination `Σ_j w_j PC_{5+j}` of the kept PCs 5…, so that its
    /// coordinates follow another basis' PC5 (see [`crate::serrano_coords::align_pc5_subspace`]).
    /// PCs 1–4 stay orthogonal to it, so the 5-PC projection stays diagonal, with `pc_gram_5`
    /// the new PC's Rayleigh quotient `Σ w_j² λ_{5+j}`.
    pub(crate) fn rotate_pc5(&mut self, w: &[f64]) {
        let k0 = NUM_COORDS - 1;
        let kk = self.meta.components;
        let w = &w[..w.len().min(kk - k0)];
        let norm = w.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm.is_nan() || norm <= 0.0 {
            return;
        }
        let w: Vec<f64> = w.iter().map(|v| v / norm).collect();
        let rows = self.meta.row_count;
        let mut q = vec![0f32; rows];
        for (j, wj) in w.iter().enumerate() {
            let src = &self.arrays.pcs[(k0 + j) * rows..(k0 + j + 1) * rows];
            for (d, s) in q.iter_mut().zip(src) {
                *d += (*wj as f32) * *s;
            }
        }
        self.arrays.pcs[k0 * rows..(k0 + 1) * rows].copy_from_slice(&q);
        let lam: Vec<f64> = (0..w.len()).map(|j| self.meta.pc_gram[k0 + j]).collect();
        let g5: f64 = w.iter().zip(&lam).map(|(a, l)| a * a * l).sum();
        let ncols = self.arrays.train_coords.len() / kk;
        for i in 0..ncols {
            let num: f64 = (0..w.len())
                .map(|j| w[j] * lam[j] * self.arrays.train_coords[i * kk + k0 + j])
                .sum();
            self.arrays.train_coords[i * kk + k0] = num / g5;
        }
        self.meta.pc_gram[k0] = g5;
        self.meta.pc5_rotation = Some(w);
    }

    /// Metadata (kind, grid, K, η, materials, eigenvalues, signs, most significant direction).
    pub fn meta(&self) -> &BasisMeta {
        &self.meta
    }

    /// Full or soft.
    pub fn kind(&self) -> BasisKind {
        self.meta.kind
    }

    /// Grid of the basis.
    pub fn grid(&self) -> Grid {
        self.meta.grid
    }

    /// Components kept (K).
    pub fn components(&self) -> usize {
        self.meta.components
    }

    /// Training materials.
    pub fn materials(&self) -> &[String] {
        &self.meta.materials
    }

    /// Number of stored (common valid) cells.
    pub fn row_count(&self) -> usize {
        self.meta.row_count
    }

    /// Singular values `s_k` of the centred log-mapped data (all, descending).
    pub fn singular_values(&self) -> Vec<f64> {
        self.meta.eigenvalues.iter().map(|l| l.sqrt()).collect()
    }

    /// Fraction of the total variance explained by each component (all components; sums to 1).
    pub fn explained_variance_ratio(&self) -> Vec<f64> {
        let total: f64 = self.meta.eigenvalues.iter().sum();
        self.meta
            .eigenvalues
            .iter()
            .map(|l| if total > 0.0 { l / total } else { 0.0 })
            .collect()
    }

    /// Scaled PC `k` over the stored rows.
    pub fn pc(&self, k: usize) -> &[f32] {
        let rows = self.meta.row_count;
        &self.arrays.pcs[k * rows..(k + 1) * rows]
    }

    /// Flat cell index of every stored row, in row order.
    pub fn row_cells(&self) -> impl Iterator<Item = usize> + '_ {
        self.runs
            .iter()
            .flat_map(|r| r.flat as usize..(r.flat + r.len) as usize)
    }

    /// The validity mask of the basis over its grid.
    pub fn valid_mask(&self) -> Vec<bool> {
        let mut m = vec![false; self.meta.grid.cell_count()];
        for f in self.row_cells() {
            m[f] = true;
        }
        m
    }

    /// Row of a flat cell index, if the cell is stored.
    pub fn row_of_cell(&self, flat: usize) -> Option<usize> {
        let i = self.runs.partition_point(|r| (r.flat as usize) <= flat);
        let r = self.runs.get(i.checked_sub(1)?)?;
        let d = flat - r.flat as usize;
        (d < r.len as usize).then_some(r.row as usize + d)
    }

    /// `flat cell → stored row` over the whole grid, [`ROW_NONE`] for cells the basis does not
    /// store: the index map a renderer needs to evaluate reconstructions itself.
    pub fn row_of_flat(&self) -> Vec<u32> {
        let mut map = vec![ROW_NONE; self.meta.grid.cell_count()];
        for run in &self.runs {
            let (f0, r0) = (run.flat as usize, run.row);
            for d in 0..run.len as usize {
                map[f0 + d] = r0 + d as u32;
            }
        }
        map
    }

    /// The per-row arrays of the reconstruction, for renderers that evaluate it themselves (the
    /// editor's GPU preview). Channel `c` of stored row `r` with coefficients `a` and residual
    /// weight `w` is [`Basis::value_with_residual_at_row`]:
    /// `max((exp(offset[r] + w·res_c[r] + Σ_k a[k][c]·pcs[k][r]) − ε)·inv_cos[r], 0)`, ε = [`LOG_EPS`].
    pub fn row_arrays(&self) -> RowArrays<'_> {
        RowArrays {
            offset: &self.offset,
            inv_cos: &self.inv_cos,
            pcs: std::array::from_fn(|k| self.pc(k)),
        }
    }

    /// One stored row of [`Basis::reconstruct_with_residual`] (the same `f32` arithmetic, so the
    /// same bits as the table): `a` = [`Coefficients::rgb_f32`], `residual` from
    /// [`Basis::log_residual`] (its rows the original marked invalid are the caller's to skip).
    #[inline]
    pub fn value_with_residual_at_row(
        &self,
        r: usize,
        a: &[[f32; 3]; NUM_COORDS],
        residual: &LogResidual,
        weight: f32,
    ) -> [f32; 3] {
        let rows = self.meta.row_count;
        let q: [f32; NUM_COORDS] = std::array::from_fn(|k| self.pc(k)[r]);
        std::array::from_fn(|ch| {
            residual_channel_value(
                self.offset[r],
                weight,
                residual.values[ch * rows + r],
                &a.map(|ak| ak[ch]),
                &q,
                self.inv_cos[r],
            )
        })
    }

    /// Cosine map, mean and median (per-direction quantities of the mapping) of a stored row.
    pub fn row_mapping(&self, row: usize) -> (f32, f32, f32) {
        (
            self.arrays.cos[row],
            self.arrays.mean[row],
            self.arrays.median[row],
        )
    }

    /// Coordinates `V` of training column `col` (material `col / 3`, channel `col % 3`) in the first
    /// K components — the unregularised projection of that column.
    pub fn training_coordinates(&self, col: usize) -> &[f64] {
        let k = self.meta.components;
        &self.arrays.train_coords[col * k..(col + 1) * k]
    }

    /// The coefficients of a training material (by name) from the eigen-decomposition:
    /// `α_k = λ_k/(λ_k + η)·V_{3j+c, k}` — equal to projecting its table. `None` if not a member.
    pub fn training_member_coefficients(&self, name: &str) -> Option<Coefficients> {
        let j = self.meta.materials.iter().position(|m| m == name)?;
        let mut rgb = [[0.0; 3]; NUM_COORDS];
        for (k, row) in rgb.iter_mut().enumerate() {
            let lam = self.meta.pc_gram[k];
            for (ch, v) in row.iter_mut().enumerate() {
                *v = lam / (lam + self.meta.eta) * self.training_coordinates(3 * j + ch)[k];
            }
        }
        Some(Coefficients::from_rgb(rgb))
    }

    fn check_grid(&self, table: &BrdfTable) -> Result<(), BasisError> {
        if table.grid() != self.meta.grid {
            return Err(BasisError::GridMismatch {
                name: "input".into(),
                expected: self.meta.grid,
                got: table.grid(),
            });
        }
        Ok(())
    }

    /// Project a table onto the first 5 PCs (Tikhonov η per channel) → [`Coefficients`].
    ///
    /// Cells the basis stores but the table marks invalid are left out of the least squares (a
    /// masked, regularised 5 × 5 solve); a table with the basis' mask takes the fast path.
    pub fn project(&self, table: &BrdfTable) -> Result<Coefficients, BasisError> {
        self.check_grid(table)?;
        if self.meta.row_count == 0 || self.meta.components < NUM_COORDS {
            return Err(BasisError::NothingToProject);
        }
        let (sums, invalid) = self.project_sums(table);
        let mut rgb = [[0.0; 3]; NUM_COORDS];
        if invalid == 0 {
            for k in 0..NUM_COORDS {
                let d = self.meta.pc_gram[k] + self.meta.eta;
                for c in 0..3 {
                    rgb[k][c] = sums[k][c] / d;
                }
            }
            return Ok(Coefficients::from_rgb(rgb));
        }
        let a = self.project_k(table, NUM_COORDS)?;
        rgb.copy_from_slice(&a[..NUM_COORDS]);
        Ok(Coefficients::from_rgb(rgb))
    }

    /// `Σ_rows Q_k · (ln(x·c+ε) − offset)` for k < 5 per channel, and the number of stored rows the
    /// table marks invalid (those contribute 0).
    fn project_sums(&self, table: &BrdfTable) -> ([[f64; 3]; NUM_COORDS], usize) {
        let chans = [table.channel(0), table.channel(1), table.channel(2)];
        let avx = has_avx2_fma();
        crate::ordered::ordered_reduce(
            self.parts.par_iter().map(|part| {
                let mut acc = [[0f64; 3]; NUM_COORDS];
                let mut invalid = 0usize;
                for run in &self.runs[part.runs.clone()] {
                    let (f0, r0, n) = (run.flat as usize, run.row as usize, run.len as usize);
                    let x = [
                        &chans[0][f0..f0 + n],
                        &chans[1][f0..f0 + n],
                        &chans[2][f0..f0 + n],
                    ];
                    let q = std::array::from_fn(|k| &self.pc(k)[r0..r0 + n]);
                    let c = &self.arrays.cos[r0..r0 + n];
                    let off = &self.offset[r0..r0 + n];
                    // (An AVX-512 build of this loop measured 5× slower: AVX2 for both.)
                    invalid += if avx {
                        // SAFETY: the CPU supports AVX2 and FMA (checked at run time).
                        unsafe { project_span_avx2(x, c, off, q, &mut acc) }
                    } else {
                        project_span(x, c, off, q, &mut acc)
                    };
                }
                (acc, invalid)
            }),
            ([[0f64; 3]; NUM_COORDS], 0),
            |(mut a, ia), (b, ib)| {
                for k in 0..NUM_COORDS {
                    for c in 0..3 {
                        a[k][c] += b[k][c];
                    }
                }
                (a, ia + ib)
            },
        )
    }

    /// Project onto the first `k ≤ K` PCs (exact `f64` masked regularised least squares; slower
    /// than [`Basis::project`], for analysis such as the error as a function of K). Returns
    /// `[pc][channel]`.
    pub fn project_k(&self, table: &BrdfTable, k: usize) -> Result<Vec<[f64; 3]>, BasisError> {
        self.check_grid(table)?;
        if k > self.meta.components {
            return Err(BasisError::WrongCoefficientCount {
                max: self.meta.components,
                got: k,
            });
        }
        let (ata, atb, nvalid, full) = crate::ordered::ordered_reduce(
            self.parts.par_iter().map(|part| {
                let mut ata = vec![0f64; k * k];
                let mut atb = vec![[0f64; 3]; k];
                let mut nvalid = 0usize;
                let mut q = vec![0f64; k];
                for run in &self.runs[part.runs.clone()] {
                    for i in 0..run.len as usize {
                        let f = run.flat as usize + i;
                        let r = run.row as usize + i;
                        let Some(rgb) = table.cell_rgb(f) else {
                            continue;
                        };
                        nvalid += 1;
                        let c = self.arrays.cos[r] as f64;
                        let off = self.offset[r] as f64;
                        for (kk, qk) in q.iter_mut().enumerate() {
                            *qk = self.pc(kk)[r] as f64;
                        }
                        for a in 0..k {
                            for b in 0..k {
                                ata[a * k + b] += q[a] * q[b];
                            }
                        }
                        for ch in 0..3 {
                            let m = ((rgb[ch] as f64) * c + LOG_EPS).ln() - off;
                            for kk in 0..k {
                                atb[kk][ch] += q[kk] * m;
                            }
                        }
                    }
                }
                (ata, atb, nvalid, 0usize)
            }),
            (vec![0f64; k * k], vec![[0f64; 3]; k], 0, 0),
            |(mut a, mut b, n, _), (a2, b2, n2, _)| {
                for (x, y) in a.iter_mut().zip(&a2) {
                    *x += y;
                }
                for (x, y) in b.iter_mut().zip(&b2) {
                    for c in 0..3 {
                        x[c] += y[c];
                    }
                }
                (a, b, n + n2, 0)
            },
        );
        let _ = full;
        if nvalid == 0 {
            return Err(BasisError::NothingToProject);
        }
        // (QᵀQ + ηI) α = Qᵀb over the valid rows.
        let mut m = nalgebra::DMatrix::<f64>::zeros(k, k);
        for a in 0..k {
            for b in 0..k {
                m[(a, b)] = ata[a * k + b] + if a == b { self.meta.eta } else { 0.0 };
            }
        }
        let mut out = vec![[0f64; 3]; k];
        let lu = m.lu();
        for ch in 0..3 {
            let rhs = nalgebra::DVector::from_iterator(k, atb.iter().map(|v| v[ch]));
            let sol = lu.solve(&rhs).ok_or(BasisError::NothingToProject)?;
            for kk in 0..k {
                out[kk][ch] = sol[kk];
            }
        }
        Ok(out)
    }

    /// Reconstruct a full table from 5 × 3 coefficients: cells the basis stores get
    /// `max((exp(offset + Σ α Q) − ε)/c, 0)`, all other cells are invalid (−1). Never NaN.
    pub fn reconstruct(&self, coeffs: &Coefficients) -> BrdfTable {
        let a = coeffs.rgb_f32();
        self.reconstruct_with(&a, None, 0.0)
    }

    /// Reconstruct from the first `k = coeffs.len() ≤ K` components (`[pc][channel]`).
    pub fn reconstruct_k(&self, coeffs: &[[f64; 3]]) -> Result<BrdfTable, BasisError> {
        let k = coeffs.len();
        if k > self.meta.components {
            return Err(BasisError::WrongCoefficientCount {
                max: self.meta.components,
                got: k,
            });
        }
        let n = self.meta.grid.cell_count();
        let mut values = vec![INVALID_VALUE; 3 * n];
        for (r, f) in self.row_cells().enumerate() {
            for ch in 0..3 {
                let mut m = self.offset[r] as f64;
                for (kk, c) in coeffs.iter().enumerate() {
                    m += c[ch] * self.pc(kk)[r] as f64;
                }
                let v = ((m.min(80.0).exp() - LOG_EPS) * self.inv_cos[r] as f64).max(0.0);
                values[ch * n + f] = v as f32;
            }
        }
        Ok(self.table_from_values(values))
    }

    fn table_from_values(&self, values: Vec<f32>) -> BrdfTable {
        // Every value written is finite (the exponent is clamped, 1/c ≤ 100) and either ≥ 0 or
        // −1 in all three channels of a cell (cells outside the basis), so the validation pass of
        // `from_channel_major` (≈ 8 ms on the MERL grid) is not needed.
        BrdfTable::from_normalized_unchecked(self.meta.grid, values)
    }

    /// The log-space residual of `table` beyond its 5-PC approximation `coeffs` in this basis.
    pub fn log_residual(
        &self,
        table: &BrdfTable,
        coeffs: &Coefficients,
    ) -> Result<LogResidual, BasisError> {
        self.check_grid(table)?;
        let rows = self.meta.row_count;
        let mut values = vec![0f32; 3 * rows];
        let mut invalid_rows = Vec::new();
        let a = coeffs.rgb();
        for (r, f) in self.row_cells().enumerate() {
            let Some(rgb) = table.cell_rgb(f) else {
                invalid_rows.push(r as u32);
                continue;
            };
            let c = self.arrays.cos[r] as f64;
            for ch in 0..3 {
                let mut model = self.offset[r] as f64;
                for (k, ak) in a.iter().enumerate() {
                    model += ak[ch] * self.pc(k)[r] as f64;
                }
                let m = ((rgb[ch] as f64) * c + LOG_EPS).ln();
                values[ch * rows + r] = (m - model) as f32;
            }
        }
        Ok(LogResidual {
            kind: self.meta.kind,
            grid: self.meta.grid,
            values,
            invalid_rows,
        })
    }

    /// Reconstruct with `weight × residual` added in log space: weight 1 and the coefficients the
    /// residual was computed with give the original table back (to float precision); cells the
    /// original marked invalid stay invalid.
    pub fn reconstruct_with_residual(
        &self,
        coeffs: &Coefficients,
        residual: &LogResidual,
        weight: f32,
    ) -> Result<BrdfTable, BasisError> {
        if residual.kind != self.meta.kind
            || residual.grid != self.meta.grid
            || residual.values.len() != 3 * self.meta.row_count
        {
            return Err(BasisError::ResidualMismatch(format!(
                "{} basis on {}",
                residual.kind, residual.grid
            )));
        }
        let a = coeffs.rgb_f32();
        let rows = self.meta.row_count;
        let res = [
            &residual.values[..rows],
            &residual.values[rows..2 * rows],
            &residual.values[2 * rows..],
        ];
        let mut t = self.reconstruct_with(&a, Some(res), weight);
        for &r in &residual.invalid_rows {
            if let Some(f) = self.cell_of_row(r as usize) {
                t.set_cell(f, None);
            }
        }
        Ok(t)
    }

    fn cell_of_row(&self, row: usize) -> Option<usize> {
        let i = self.runs.partition_point(|r| (r.row as usize) <= row);
        let r = self.runs.get(i.checked_sub(1)?)?;
        let d = row - r.row as usize;
        (d < r.len as usize).then_some(r.flat as usize + d)
    }

    fn reconstruct_with(
        &self,
        a: &[[f32; 3]; NUM_COORDS],
        residual: Option<[&[f32]; 3]>,
        weight: f32,
    ) -> BrdfTable {
        let n = self.meta.grid.cell_count();
        if self.parts.is_empty() || self.meta.components < NUM_COORDS {
            return BrdfTable::invalid(self.meta.grid);
        }
        // Every element is written below (the parts tile the grid; inside a part, runs get the
        // model and the gaps −1), so the buffer is not zeroed first (that memset was a quarter
        // of the reconstruction time).
        let mut values: Vec<f32> = Vec::with_capacity(3 * n);
        {
            let (r_all, gb) = values.spare_capacity_mut()[..3 * n].split_at_mut(n);
            let (g_all, b_all) = gb.split_at_mut(n);
            let mut slices = Vec::with_capacity(self.parts.len());
            let (mut r_rest, mut g_rest, mut b_rest) = (r_all, g_all, b_all);
            for part in &self.parts {
                let len = part.flat_end - part.flat_start;
                let (r0, r1) = r_rest.split_at_mut(len);
                let (g0, g1) = g_rest.split_at_mut(len);
                let (b0, b1) = b_rest.split_at_mut(len);
                slices.push((part, [r0, g0, b0]));
                r_rest = r1;
                g_rest = g1;
                b_rest = b1;
            }
            let isa = Isa::detect();
            const INVALID: MaybeUninit<f32> = MaybeUninit::new(INVALID_VALUE);
            let covered: usize = slices.iter().map(|(_, o)| o[0].len()).sum();
            assert_eq!(covered, n, "the parts must tile the grid");
            slices.into_par_iter().for_each(|(part, mut out)| {
                let mut pos = part.flat_start;
                for run in &self.runs[part.runs.clone()] {
                    let (f0, r0, len) = (run.flat as usize, run.row as usize, run.len as usize);
                    for o in out.iter_mut() {
                        o[pos - part.flat_start..f0 - part.flat_start].fill(INVALID);
                    }
                    let lo = f0 - part.flat_start;
                    let [or, og, ob] = &mut out;
                    let outs = [
                        &mut or[lo..lo + len],
                        &mut og[lo..lo + len],
                        &mut ob[lo..lo + len],
                    ];
                    let q = std::array::from_fn(|k| &self.pc(k)[r0..r0 + len]);
                    let off = &self.offset[r0..r0 + len];
                    let ic = &self.inv_cos[r0..r0 + len];
                    match residual {
                        None => match isa {
                            // SAFETY: AVX-512F, AVX2 and FMA are available (detected at run time).
                            Isa::Avx512 => unsafe { reconstruct_span_avx512(a, q, off, ic, outs) },
                            // SAFETY: AVX2 and FMA are available (detected at run time).
                            Isa::Avx2 => unsafe { reconstruct_span_avx2(a, q, off, ic, outs) },
                            Isa::Portable => reconstruct_span(a, q, off, ic, outs),
                        },
                        Some(res) => {
                            let rs = [
                                &res[0][r0..r0 + len],
                                &res[1][r0..r0 + len],
                                &res[2][r0..r0 + len],
                            ];
                            reconstruct_span_residual(a, q, off, ic, rs, weight, outs)
                        }
                    }
                    pos = f0 + len;
                }
                for o in out.iter_mut() {
                    o[pos - part.flat_start..].fill(INVALID);
                }
            });
        }
        // SAFETY: all 3·n elements were initialised above (the parts cover 0..n, asserted, and
        // every cell of a part is written in each channel).
        unsafe { values.set_len(3 * n) };
        self.table_from_values(values)
    }

    /// Value (1/sr) of the 5-PC reconstruction at one cell, without building a table: five
    /// multiply-adds and an exponential per channel. `None` if the basis does not store the cell.
    pub fn value_at(&self, flat: usize, coeffs: &Coefficients) -> Option<[f64; 3]> {
        let r = self.row_of_cell(flat)?;
        Some(self.value_at_row(r, coeffs))
    }

    /// As [`Basis::value_at`], by stored row.
    pub fn value_at_row(&self, r: usize, coeffs: &Coefficients) -> [f64; 3] {
        let a = coeffs.rgb();
        let mut out = [0.0; 3];
        for (ch, o) in out.iter_mut().enumerate() {
            let mut m = self.offset[r] as f64;
            for (k, ak) in a.iter().enumerate() {
                m += ak[ch] * self.pc(k)[r] as f64;
            }
            *o = ((m.min(80.0).exp() - LOG_EPS) * self.inv_cos[r] as f64).max(0.0);
        }
        out
    }

    /// Reconstruction error of `reconstructed` against `original`: the cosine-weighted RMS of the
    /// difference of the log-mapped values `ln(x·c + ε)` over the cells both tables and the basis
    /// hold valid, `sqrt(Σ c·Σ_ch Δ² / (3·Σ c))`. Dimensionless (a log ratio): 0.1 ≈ 10 %.
    pub fn log_rms_error(
        &self,
        original: &BrdfTable,
        reconstructed: &BrdfTable,
    ) -> Result<f64, BasisError> {
        self.check_grid(original)?;
        self.check_grid(reconstructed)?;
        let (num, den) = crate::ordered::ordered_reduce(
            self.parts.par_iter().map(|part| {
                let (mut num, mut den) = (0f64, 0f64);
                for run in &self.runs[part.runs.clone()] {
                    for i in 0..run.len as usize {
                        let f = run.flat as usize + i;
                        let r = run.row as usize + i;
                        let (Some(a), Some(b)) = (original.cell_rgb(f), reconstructed.cell_rgb(f))
                        else {
                            continue;
                        };
                        let c = self.arrays.cos[r] as f64;
                        let mut s = 0.0;
                        for ch in 0..3 {
                            let d = ((a[ch] as f64) * c + LOG_EPS).ln()
                                - ((b[ch] as f64) * c + LOG_EPS).ln();
                            s += d * d;
                        }
                        num += c * s;
                        den += 3.0 * c;
                    }
                }
                (num, den)
            }),
            (0.0, 0.0),
            |a, b| (a.0 + b.0, a.1 + b.1),
        );
        if den <= 0.0 {
            return Err(BasisError::NothingToProject);
        }
        Ok((num / den).sqrt())
    }

    /// The reconstruction error as a function of K: for each `K` of `ks` (each in 1..=components)
    /// and each table, the [`Basis::log_rms_error`] of [`Basis::reconstruct_k`] of
    /// [`Basis::project_k`] with `K` components. Returns `[table][ks index]`.
    ///
    /// Tables valid on every stored cell (e.g. the training materials) take a fast path: `QᵀQ`
    /// once, `Qᵀb` per table, the regularised `K × K` solves, then one pass over the cells for all
    /// K (log-mapped values in `f32`, sums in `f64`). Others go through the exact functions.
    pub fn error_vs_k(
        &self,
        tables: &[&BrdfTable],
        ks: &[usize],
    ) -> Result<Vec<Vec<f64>>, BasisError> {
        let kmax = ks.iter().copied().max().unwrap_or(0);
        if kmax > self.meta.components || ks.contains(&0) {
            return Err(BasisError::WrongCoefficientCount {
                max: self.meta.components,
                got: kmax,
            });
        }
        for t in tables {
            self.check_grid(t)?;
        }
        if self.meta.row_count == 0 {
            return Err(BasisError::NothingToProject);
        }
        // QᵀQ over all stored rows (f64).
        let qtq = crate::ordered::ordered_reduce(
            self.parts.par_iter().map(|part| {
                let mut a = vec![0f64; kmax * kmax];
                for run in &self.runs[part.runs.clone()] {
                    let (r0, n) = (run.row as usize, run.len as usize);
                    for i in 0..kmax {
                        for j in i..kmax {
                            let (qi, qj) = (&self.pc(i)[r0..r0 + n], &self.pc(j)[r0..r0 + n]);
                            a[i * kmax + j] +=
                                qi.iter().zip(qj).map(|(x, y)| (x * y) as f64).sum::<f64>();
                        }
                    }
                }
                a
            }),
            vec![0f64; kmax * kmax],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(&b) {
                    *x += y;
                }
                a
            },
        );
        let mut out = Vec::with_capacity(tables.len());
        for t in tables {
            let complete = self.runs.iter().all(|r| {
                t.channel(0)[r.flat as usize..(r.flat + r.len) as usize]
                    .iter()
                    .all(|v| *v >= 0.0)
            });
            if !complete {
                let mut e = Vec::with_capacity(ks.len());
                for &k in ks {
                    let c = self.project_k(t, k)?;
                    e.push(self.log_rms_error(t, &self.reconstruct_k(&c)?)?);
                }
                out.push(e);
                continue;
            }
            // Qᵀ(L − offset) per channel, L = ln(x·c + ε).
            let avx = has_avx2_fma();
            let qtb = crate::ordered::ordered_reduce(
                self.parts.par_iter().map(|part| {
                    let mut acc = vec![[0f64; 3]; kmax];
                    if avx {
                        // SAFETY: AVX2 and FMA are available (checked at run time).
                        unsafe { self.qtb_part_avx2(part, t, &mut acc) }
                    } else {
                        self.qtb_part(part, t, &mut acc)
                    }
                    acc
                }),
                vec![[0f64; 3]; kmax],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(&b) {
                        for c in 0..3 {
                            x[c] += y[c];
                        }
                    }
                    a
                },
            );
            // Coefficients per K: (QᵀQ + ηI)_{K×K} α = (Qᵀb)_K, per channel (f32 for the pass).
            let mut alphas: Vec<Vec<[f32; 3]>> = Vec::with_capacity(ks.len());
            for &k in ks {
                let m = nalgebra::DMatrix::<f64>::from_fn(k, k, |i, j| {
                    let (a, b) = if i <= j { (i, j) } else { (j, i) };
                    qtq[a * kmax + b] + if i == j { self.meta.eta } else { 0.0 }
                });
                let lu = m.lu();
                let mut al = vec![[0f32; 3]; k];
                for ch in 0..3 {
                    let rhs = nalgebra::DVector::from_iterator(k, qtb[..k].iter().map(|v| v[ch]));
                    let sol = lu.solve(&rhs).ok_or(BasisError::NothingToProject)?;
                    for kk in 0..k {
                        al[kk][ch] = sol[kk] as f32;
                    }
                }
                alphas.push(al);
            }
            let (num, den) = crate::ordered::ordered_reduce(
                self.parts.par_iter().map(|part| {
                    let mut num = vec![0f64; ks.len()];
                    let den = if avx {
                        // SAFETY: AVX2 and FMA are available (checked at run time).
                        unsafe { self.error_part_avx2(part, t, &alphas, &mut num) }
                    } else {
                        self.error_part(part, t, &alphas, &mut num)
                    };
                    (num, den)
                }),
                (vec![0f64; ks.len()], 0.0),
                |(mut a, da), (b, db)| {
                    for (x, y) in a.iter_mut().zip(&b) {
                        *x += y;
                    }
                    (a, da + db)
                },
            );
            if den <= 0.0 {
                return Err(BasisError::NothingToProject);
            }
            out.push(num.iter().map(|v| (v / den).sqrt()).collect());
        }
        Ok(out)
    }

    /// `L − offset = ln(x·c + ε) − offset` of one run of a table, per channel, into `l` (padded
    /// with zeros to a multiple of the lane count).
    #[inline(always)]
    fn run_logs(&self, t: &BrdfTable, run: &Run, l: &mut [Vec<f32>; 3]) {
        let (f0, r0, n) = (run.flat as usize, run.row as usize, run.len as usize);
        let c = &self.arrays.cos[r0..r0 + n];
        let off = &self.offset[r0..r0 + n];
        for (ch, dst) in l.iter_mut().enumerate() {
            dst.resize(n.next_multiple_of(LANES), 0.0);
            let src = &t.channel(ch)[f0..f0 + n];
            let (sc, st) = src.as_chunks::<LANES>();
            let (cc, ct) = c.as_chunks::<LANES>();
            let (oc, ot) = off.as_chunks::<LANES>();
            let (dc, dt) = dst.as_chunks_mut::<LANES>();
            for (((d, x), c), o) in dc.iter_mut().zip(sc).zip(cc).zip(oc) {
                for i in 0..LANES {
                    d[i] = fast_ln(x[i] * c[i] + EPS32) - o[i];
                }
            }
            debug_assert!(dt.is_empty());
            let tail = &mut dc[sc.len()..];
            if let Some(d) = tail.first_mut() {
                for i in 0..LANES {
                    d[i] = if i < st.len() {
                        fast_ln(st[i] * ct[i] + EPS32) - ot[i]
                    } else {
                        0.0
                    };
                }
            }
        }
    }

    /// `acc[k][ch] += Σ Q_k·(L − offset)` over one part.
    #[inline(always)]
    fn qtb_part(&self, part: &Part, t: &BrdfTable, acc: &mut [[f64; 3]]) {
        let mut l: [Vec<f32>; 3] = Default::default();
        for run in &self.runs[part.runs.clone()] {
            self.run_logs(t, run, &mut l);
            let (r0, n) = (run.row as usize, run.len as usize);
            let np = n.next_multiple_of(LANES);
            for (k, a) in acc.iter_mut().enumerate() {
                let q = &self.pc(k)[r0..r0 + n];
                let (qc, qt) = q.as_chunks::<LANES>();
                for (ch, lc) in l.iter().enumerate() {
                    let (lcc, _) = lc[..np].as_chunks::<LANES>();
                    let mut lanes = [0f32; LANES];
                    for (qv, lv) in qc.iter().zip(lcc) {
                        for i in 0..LANES {
                            lanes[i] += qv[i] * lv[i];
                        }
                    }
                    let mut sum: f64 = lanes.iter().map(|v| *v as f64).sum();
                    if let Some(lv) = lcc.get(qc.len()) {
                        for (i, qv) in qt.iter().enumerate() {
                            sum += (qv * lv[i]) as f64;
                        }
                    }
                    a[ch] += sum;
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn qtb_part_avx2(&self, part: &Part, t: &BrdfTable, acc: &mut [[f64; 3]]) {
        self.qtb_part(part, t, acc)
    }

    #[cfg(not(target_arch = "x86_64"))]
    unsafe fn qtb_part_avx2(&self, part: &Part, t: &BrdfTable, acc: &mut [[f64; 3]]) {
        self.qtb_part(part, t, acc)
    }

    /// Over one part: `num[i] += Σ c·Σ_ch (L − max(m_i, ln ε))²` for the reconstruction `m_i` from
    /// `alphas[i]`; returns `Σ 3c`.
    #[inline(always)]
    fn error_part(
        &self,
        part: &Part,
        t: &BrdfTable,
        alphas: &[Vec<[f32; 3]>],
        num: &mut [f64],
    ) -> f64 {
        let ln_eps = EPS32.ln();
        let mut l: [Vec<f32>; 3] = Default::default();
        let (mut m, mut s, mut opad) = (Vec::new(), Vec::new(), Vec::new());
        let mut den = 0f64;
        for run in &self.runs[part.runs.clone()] {
            self.run_logs(t, run, &mut l);
            let (r0, n) = (run.row as usize, run.len as usize);
            let c = &self.arrays.cos[r0..r0 + n];
            den += 3.0 * c.iter().map(|v| *v as f64).sum::<f64>();
            // Whole chunks of lanes; the padded tail has c = 0 (and L − offset = 0).
            let np = n.next_multiple_of(LANES);
            let nc = np / LANES;
            opad.clear();
            opad.extend_from_slice(&self.offset[r0..r0 + n]);
            opad.resize(np, 0f32);
            m.resize(np, 0f32);
            s.resize(np, 0f32);
            for (ki, al) in alphas.iter().enumerate() {
                s.fill(0.0);
                for (ch, lc) in l.iter().enumerate() {
                    // m ← Σ α_k Q_k (the offset is already taken out of L).
                    m.fill(0.0);
                    for (k, a) in al.iter().enumerate() {
                        let q = &self.pc(k)[r0..r0 + n];
                        let ak = a[ch];
                        let (qc, qt) = q.as_chunks::<LANES>();
                        let (mc, _) = m.as_chunks_mut::<LANES>();
                        for (mv, qv) in mc.iter_mut().zip(qc) {
                            for i in 0..LANES {
                                mv[i] += ak * qv[i];
                            }
                        }
                        if let Some(mv) = mc.get_mut(qc.len()) {
                            for (i, qv) in qt.iter().enumerate() {
                                mv[i] += ak * qv;
                            }
                        }
                    }
                    let (mc, _) = m.as_chunks::<LANES>();
                    let (sc, _) = s.as_chunks_mut::<LANES>();
                    let (lcc, _) = lc[..np].as_chunks::<LANES>();
                    let (oc, _) = opad.as_chunks::<LANES>();
                    for j in 0..nc {
                        let o = &oc[j];
                        for i in 0..LANES {
                            // L − max(offset + Σ α Q, ln ε), with L stored minus the offset.
                            let d = lcc[j][i] + o[i] - (mc[j][i] + o[i]).max(ln_eps);
                            sc[j][i] += d * d;
                        }
                    }
                }
                let (sc, _) = s.as_chunks::<LANES>();
                let (ccs, cts) = c.as_chunks::<LANES>();
                let mut lanes = [0f32; LANES];
                for (sv, cv) in sc.iter().zip(ccs) {
                    for i in 0..LANES {
                        lanes[i] += sv[i] * cv[i];
                    }
                }
                let mut sum: f64 = lanes.iter().map(|v| *v as f64).sum();
                if let Some(sv) = sc.get(ccs.len()) {
                    for (i, cv) in cts.iter().enumerate() {
                        sum += (sv[i] * cv) as f64;
                    }
                }
                num[ki] += sum;
            }
        }
        den
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn error_part_avx2(
        &self,
        part: &Part,
        t: &BrdfTable,
        alphas: &[Vec<[f32; 3]>],
        num: &mut [f64],
    ) -> f64 {
        self.error_part(part, t, alphas, num)
    }

    #[cfg(not(target_arch = "x86_64"))]
    unsafe fn error_part_avx2(
        &self,
        part: &Part,
        t: &BrdfTable,
        alphas: &[Vec<[f32; 3]>],
        num: &mut [f64],
    ) -> f64 {
        self.error_part(part, t, alphas, num)
    }

    /// Project `table`, reconstruct it from 5 PCs and return the [`Basis::log_rms_error`].
    pub fn reconstruction_error(&self, table: &BrdfTable) -> Result<f64, BasisError> {
        let c = self.project(table)?;
        self.log_rms_error(table, &self.reconstruct(&c))
    }
}

#[inline]
fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

const LANES: usize = 8;

/// Accumulate `Σ q_k · (ln(x·c+ε) − off)` over one span; returns the number of invalid cells.
#[inline(always)]
fn project_span(
    x: [&[f32]; 3],
    c: &[f32],
    off: &[f32],
    q: [&[f32]; NUM_COORDS],
    acc: &mut [[f64; 3]; NUM_COORDS],
) -> usize {
    let n = c.len();
    let (cc, ct) = c.as_chunks::<LANES>();
    let (oc, _) = off.as_chunks::<LANES>();
    let xc: [&[[f32; LANES]]; 3] = std::array::from_fn(|ch| x[ch].as_chunks::<LANES>().0);
    let qc: [&[[f32; LANES]]; NUM_COORDS] = std::array::from_fn(|k| q[k].as_chunks::<LANES>().0);
    let mut a = [[[0f32; LANES]; 3]; NUM_COORDS];
    let mut bad = [0u32; LANES];
    for i in 0..cc.len() {
        let ci = &cc[i];
        let oi = &oc[i];
        let mut m = [[0f32; LANES]; 3];
        for ch in 0..3 {
            let xi = &xc[ch][i];
            for l in 0..LANES {
                let v = xi[l];
                let valid = v >= 0.0;
                let mm = fast_ln(v.max(0.0) * ci[l] + EPS32) - oi[l];
                m[ch][l] = if valid { mm } else { 0.0 };
                if ch == 0 {
                    bad[l] += (!valid) as u32;
                }
            }
        }
        for k in 0..NUM_COORDS {
            let qi = &qc[k][i];
            for ch in 0..3 {
                for l in 0..LANES {
                    a[k][ch][l] += qi[l] * m[ch][l];
                }
            }
        }
    }
    for k in 0..NUM_COORDS {
        for ch in 0..3 {
            acc[k][ch] += a[k][ch].iter().map(|v| *v as f64).sum::<f64>();
        }
    }
    let mut invalid = bad.iter().sum::<u32>() as usize;
    for j in n - ct.len()..n {
        if x[0][j] < 0.0 {
            invalid += 1;
            continue;
        }
        for ch in 0..3 {
            let m = (fast_ln(x[ch][j] * c[j] + EPS32) - off[j]) as f64;
            for k in 0..NUM_COORDS {
                acc[k][ch] += q[k][j] as f64 * m;
            }
        }
    }
    invalid
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn project_span_avx2(
    x: [&[f32]; 3],
    c: &[f32],
    off: &[f32],
    q: [&[f32]; NUM_COORDS],
    acc: &mut [[f64; 3]; NUM_COORDS],
) -> usize {
    project_span(x, c, off, q, acc)
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn project_span_avx2(
    x: [&[f32]; 3],
    c: &[f32],
    off: &[f32],
    q: [&[f32]; NUM_COORDS],
    acc: &mut [[f64; 3]; NUM_COORDS],
) -> usize {
    project_span(x, c, off, q, acc)
}

#[inline(always)]
fn reconstruct_span(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    let n = off.len();
    let [o0, o1, o2] = out;
    let (o0, o1, o2) = (&mut o0[..n], &mut o1[..n], &mut o2[..n]);
    let (q0, q1, q2, q3, q4) = (&q[0][..n], &q[1][..n], &q[2][..n], &q[3][..n], &q[4][..n]);
    let inv_c = &inv_c[..n];
    // No closures here: a closure inside a `#[target_feature]` function is compiled without the
    // feature and called per element (measured: 4× slower than plain SSE2).
    let [a0, a1, a2, a3, a4] = *a;
    for i in 0..n {
        let base = off[i];
        let ic = inv_c[i];
        let (x0, x1, x2, x3, x4) = (q0[i], q1[i], q2[i], q3[i], q4[i]);
        let m0 = base + a0[0] * x0 + a1[0] * x1 + a2[0] * x2 + a3[0] * x3 + a4[0] * x4;
        let m1 = base + a0[1] * x0 + a1[1] * x1 + a2[1] * x2 + a3[1] * x3 + a4[1] * x4;
        let m2 = base + a0[2] * x0 + a1[2] * x1 + a2[2] * x2 + a3[2] * x3 + a4[2] * x4;
        o0[i] = MaybeUninit::new(((fast_exp(m0) - EPS32) * ic).max(0.0));
        o1[i] = MaybeUninit::new(((fast_exp(m1) - EPS32) * ic).max(0.0));
        o2[i] = MaybeUninit::new(((fast_exp(m2) - EPS32) * ic).max(0.0));
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn reconstruct_span_avx2(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    reconstruct_span(a, q, off, inv_c, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn reconstruct_span_avx512(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    reconstruct_span(a, q, off, inv_c, out)
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn reconstruct_span_avx2(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    reconstruct_span(a, q, off, inv_c, out)
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn reconstruct_span_avx512(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    reconstruct_span(a, q, off, inv_c, out)
}

fn reconstruct_span_residual(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    res: [&[f32]; 3],
    weight: f32,
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    for (ch, o) in out.into_iter().enumerate() {
        let a_ch = a.map(|ak| ak[ch]);
        for i in 0..off.len() {
            let qi = [q[0][i], q[1][i], q[2][i], q[3][i], q[4][i]];
            o[i] = MaybeUninit::new(residual_channel_value(
                off[i], weight, res[ch][i], &a_ch, &qi, inv_c[i],
            ));
        }
    }
}

/// One channel of one row of the reconstruction with residual:
/// `max((exp(off + w·res + Σ_k a_k·q_k) − ε)·(1/c), 0)`. The one definition the table path
/// ([`Basis::reconstruct_with_residual`]), the per-row evaluation
/// ([`Basis::value_with_residual_at_row`]) and the edit's table-free energy check share, so they
/// agree bit for bit.
#[inline(always)]
pub fn residual_channel_value(
    off: f32,
    weight: f32,
    res: f32,
    a: &[f32; NUM_COORDS],
    q: &[f32; NUM_COORDS],
    inv_c: f32,
) -> f32 {
    let mut m = off + weight * res;
    for k in 0..NUM_COORDS {
        m += a[k] * q[k];
    }
    ((fast_exp(m) - EPS32) * inv_c).max(0.0)
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::testutil::{Lcg, as_refs, random_lobe, synthetic_set};
    use brdf_core::{TabulateOptions, tabulate};

    fn fit(set: &[(String, BrdfTable)], k: usize) -> Basis {
        BasisParams::new(BasisKind::Full)
            .components(k)
            .check()
            .unwrap()
            .fit(&as_refs(set))
            .unwrap()
    }

    /// The renderer-facing layout (`row_of_flat`, `row_arrays`, `value_with_residual_at_row`)
    /// describes the same reconstruction as the table path, cell for cell.
    #[test]
    fn row_layout_reproduces_the_reconstruction_with_residual() {
        let set = synthetic_set(12, Grid::COARSE, 5);
        let basis = fit(&set, 6);
        let t = &set[3].1;
        let c = basis.project(t).unwrap();
        let res = basis.log_residual(t, &c).unwrap();
        let a = c.rgb_f32();
        let map = basis.row_of_flat();
        let rows = basis.row_arrays();
        assert_eq!(rows.offset.len(), basis.row_count());
        assert!(rows.pcs.iter().all(|p| p.len() == basis.row_count()));
        for w in [0.0f32, 0.4, 1.0] {
            let table = basis.reconstruct_with_residual(&c, &res, w).unwrap();
            let mut stored = 0;
            for (f, &r) in map.iter().enumerate() {
                assert_eq!(
                    basis.row_of_cell(f),
                    (r != ROW_NONE).then_some(r as usize),
                    "cell {f}"
                );
                if r == ROW_NONE || t.cell_rgb(f).is_none() {
                    continue;
                }
                stored += 1;
                let v = basis.value_with_residual_at_row(r as usize, &a, &res, w);
                assert_eq!(table.cell_rgb(f), Some(v), "cell {f}, weight {w}");
            }
            assert!(stored > 1000, "{stored} cells compared");
        }
    }

    fn assert_valid_output(basis: &Basis, t: &BrdfTable) {
        let mask = basis.valid_mask();
        for (i, v) in t.values().iter().enumerate() {
            assert!(v.is_finite(), "value {i} not finite");
            let cell = i % t.cell_count();
            if mask[cell] {
                assert!(*v >= 0.0, "stored cell {cell} negative: {v}");
            } else {
                assert_eq!(
                    *v, INVALID_VALUE,
                    "cell {cell} outside the basis must be invalid"
                );
            }
        }
    }

    #[test]
    fn params_are_checked() {
        assert_eq!(
            BasisParams::new(BasisKind::Full).components(4).check(),
            Err(BasisError::TooFewComponents(4))
        );
        let p = BasisParams {
            eta: -1.0,
            ..BasisParams::default()
        };
        assert_eq!(p.check(), Err(BasisError::BadEta(-1.0)));
        let set = synthetic_set(3, Grid::COARSE, 1);
        let r = BasisParams::default()
            .components(10)
            .check()
            .unwrap()
            .fit(&as_refs(&set));
        assert!(
            matches!(r, Err(BasisError::TooFewMaterials { .. })),
            "{r:?}"
        );
    }

    #[test]
    fn projection_of_training_column_equals_gram_coordinates() {
        let set = synthetic_set(12, Grid::COARSE, 7);
        let b = fit(&set, 6);
        let eta = b.meta().eta;
        for (j, (_, t)) in set.iter().enumerate() {
            let c = b.project(t).unwrap();
            for k in 0..NUM_COORDS {
                let lam = b.meta().pc_gram[k];
                for ch in 0..3 {
                    let want = lam / (lam + eta) * b.training_coordinates(3 * j + ch)[k];
                    let got = c.rgb()[k][ch];
                    assert!(
                        (got - want).abs() < 2e-4 * (1.0 + want.abs()),
                        "material {j} pc {k} ch {ch}: {got} vs {want}"
                    );
                }
            }
        }
        // Training coordinates are orthonormal columns of V.
        for a in 0..6 {
            for bb in 0..6 {
                let d: f64 = (0..36)
                    .map(|r| b.training_coordinates(r)[a] * b.training_coordinates(r)[bb])
                    .sum();
                assert!(
                    (d - if a == bb { 1.0 } else { 0.0 }).abs() < 1e-9,
                    "{a} {bb} {d}"
                );
            }
        }
    }

    #[test]
    fn fast_projection_matches_exact_f64_projection() {
        let set = synthetic_set(12, Grid::COARSE, 3);
        let b = fit(&set, 8);
        let mut rng = Lcg(99);
        let t = tabulate(
            &random_lobe(&mut rng, true),
            Grid::COARSE,
            TabulateOptions {
                horizon_tolerance: 0.01,
            },
        );
        let fast = b.project(&t).unwrap();
        let exact = b.project_k(&t, NUM_COORDS).unwrap();
        for k in 0..NUM_COORDS {
            for ch in 0..3 {
                let (f, e) = (fast.rgb()[k][ch], exact[k][ch]);
                assert!(
                    (f - e).abs() < 1e-4 * (1.0 + e.abs()),
                    "pc {k} ch {ch}: {f} vs {e}"
                );
            }
        }
    }

    #[test]
    fn error_vs_k_matches_the_exact_path_and_falls_with_k() {
        let set = synthetic_set(24, Grid::COARSE, 11);
        let b = fit(&set, 20);
        let ks = error_k_list(20);
        assert_eq!(ks, vec![1, 2, 3, 5, 8, 12, 20]);
        let tables: Vec<&BrdfTable> = set.iter().map(|(_, t)| t).collect();
        let fast = b.error_vs_k(&tables, &ks).unwrap();
        // Independently: exact f64 masked least squares, f64 reconstruction, the error function.
        let mut mean = vec![0.0; ks.len()];
        let mut mean_fast = vec![0.0; ks.len()];
        for (i, t) in tables.iter().enumerate() {
            for (ki, &k) in ks.iter().enumerate() {
                let c = b.project_k(t, k).unwrap();
                let want = b.log_rms_error(t, &b.reconstruct_k(&c).unwrap()).unwrap();
                let got = fast[i][ki];
                assert!(
                    (got - want).abs() < 1e-4 * (1.0 + want),
                    "material {i} K {k}: {got} vs {want}"
                );
                mean[ki] += want / tables.len() as f64;
                mean_fast[ki] += got / tables.len() as f64;
            }
        }
        for m in [&mean, &mean_fast] {
            for w in m.windows(2) {
                assert!(w[1] < w[0], "mean error must fall with K: {m:?}");
            }
        }
        assert!(mean[ks.len() - 1] < 0.5 * mean[0], "{mean:?}");
        // A table with cells the basis stores but it lacks takes the exact path.
        let mut t = set[0].1.clone();
        let f = b.row_cells().nth(10).unwrap();
        t.set_cell(f, None);
        let e = b.error_vs_k(&[&t], &[3]).unwrap();
        let c = b.project_k(&t, 3).unwrap();
        let want = b.log_rms_error(&t, &b.reconstruct_k(&c).unwrap()).unwrap();
        assert_eq!(e[0][0], want);
        assert!(b.error_vs_k(&[&t], &[21]).is_err());
    }

    #[test]
    fn error_decreases_with_k() {
        let set = synthetic_set(24, Grid::COARSE, 11);
        let b = fit(&set, 12);
        let mut rng = Lcg(5);
        for specular in [false, true] {
            let t = tabulate(
                &random_lobe(&mut rng, specular),
                Grid::COARSE,
                TabulateOptions {
                    horizon_tolerance: 0.01,
                },
            );
            let errs: Vec<f64> = (1..=12)
                .map(|k| {
                    let c = b.project_k(&t, k).unwrap();
                    b.log_rms_error(&t, &b.reconstruct_k(&c).unwrap()).unwrap()
                })
                .collect();
            // The weighted, clamped table error falls overall...
            assert!(errs[11] < errs[4] && errs[4] < 0.5 * errs[0], "{errs:?}");
            // ...and the least-squares objective (unweighted log-space residual) at every step.
            let ls: Vec<f64> = (1..=12)
                .map(|k| {
                    let c = b.project_k(&t, k).unwrap();
                    let mut s = 0.0;
                    for (r, f) in b.row_cells().enumerate() {
                        let (cos, _, _) = b.row_mapping(r);
                        let rgb = t.cell_rgb(f).unwrap();
                        for ch in 0..3 {
                            let mut m = b.offset[r] as f64;
                            for (kk, ck) in c.iter().enumerate() {
                                m += ck[ch] * b.pc(kk)[r] as f64;
                            }
                            let d = ((rgb[ch] as f64) * cos as f64 + LOG_EPS).ln() - m;
                            s += d * d;
                        }
                    }
                    s
                })
                .collect();
            for w in ls.windows(2) {
                assert!(w[1] <= w[0] * (1.0 + 1e-6), "{ls:?}");
            }
            // The fast 5-PC path gives the same error as the exact one.
            let e5 = b.reconstruction_error(&t).unwrap();
            assert!(
                (e5 - errs[4]).abs() < 1e-3 * (1.0 + errs[4]),
                "{e5} vs {}",
                errs[4]
            );
        }
    }

    #[test]
    fn reconstruction_is_always_valid() {
        let set = synthetic_set(9, Grid::COARSE, 5);
        let b = fit(&set, 5);
        let c = b.project(&set[1].1).unwrap();
        assert_valid_output(&b, &b.reconstruct(&c));
        // Wild coefficients: exp overflow and underflow are clamped, never NaN or negative.
        for scale in [-1e4, -30.0, 30.0, 1e4] {
            let wild = Coefficients::from_rgb([[scale, -scale, scale * 0.5]; NUM_COORDS]);
            assert_valid_output(&b, &b.reconstruct(&wild));
        }
    }

    #[test]
    fn reconstruction_matches_reference_formula() {
        let set = synthetic_set(9, Grid::COARSE, 8);
        let b = fit(&set, 5);
        let c = b.project(&set[4].1).unwrap();
        let t = b.reconstruct(&c);
        for (r, f) in b.row_cells().enumerate().step_by(97) {
            let (cos, mean, med) = b.row_mapping(r);
            for ch in 0..3 {
                let mut m = mean as f64;
                for k in 0..NUM_COORDS {
                    m += c.rgb()[k][ch] * b.pc(k)[r] as f64;
                }
                let want = mapping::inverse_log_relative(m, cos as f64, med as f64);
                let got = t.channel(ch)[f] as f64;
                assert!(
                    (got - want).abs() <= 2e-5 * (1.0 + want),
                    "cell {f}: {got} vs {want}"
                );
                let v = b.value_at(f, &c).unwrap()[ch];
                assert!((v - want).abs() <= 2e-5 * (1.0 + want));
            }
        }
    }

    #[test]
    fn residual_restores_the_original() {
        let set = synthetic_set(9, Grid::COARSE, 21);
        let b = fit(&set, 5);
        let mut t = set[2].1.clone();
        // An extra invalid cell the basis stores: it must stay invalid.
        let hole = b.row_cells().nth(500).unwrap();
        t.set_cell(hole, None);
        let c = b.project(&t).unwrap();
        let res = b.log_residual(&t, &c).unwrap();
        assert_eq!(res.invalid_rows.len(), 1);
        let back = b.reconstruct_with_residual(&c, &res, 1.0).unwrap();
        assert!(!back.is_valid(hole));
        let err = b.log_rms_error(&t, &back).unwrap();
        assert!(err < 1e-5, "{err}");
        let half = b.reconstruct_with_residual(&c, &res, 0.0).unwrap();
        let plain = b.log_rms_error(&t, &half).unwrap();
        assert!(plain > 10.0 * err.max(1e-7));
    }

    #[test]
    fn masked_projection_is_close_to_unmasked() {
        let set = synthetic_set(12, Grid::COARSE, 4);
        let b = fit(&set, 6);
        let t = &set[5].1;
        let full = b.project(t).unwrap();
        let mut holes = t.clone();
        for f in b.row_cells().step_by(50) {
            holes.set_cell(f, None);
        }
        let masked = b.project(&holes).unwrap();
        for k in 0..NUM_COORDS {
            for ch in 0..3 {
                let (a, m) = (full.rgb()[k][ch], masked.rgb()[k][ch]);
                assert!(
                    (a - m).abs() < 0.05 * (0.1 + a.abs()),
                    "pc {k} ch {ch}: {a} vs {m}"
                );
            }
        }
    }

    #[test]
    fn grid_mismatch_is_an_error() {
        let set = synthetic_set(6, Grid::COARSE, 2);
        let b = fit(&set, 5);
        let other = BrdfTable::constant(Grid::new(10, 10, 20).unwrap(), [0.1; 3], Some(0.0));
        assert!(matches!(
            b.project(&other),
            Err(BasisError::GridMismatch { .. })
        ));
    }

    /// The eigenvalues behind `explained_variance_ratio` (from the Gram matrix `XᵀX`) against
    /// the stored scaled PCs (pass 2: `Q = X·V`, rebuilt from the tables): `‖Q_k‖² = λ_k` and
    /// `Q_jᵀQ_k = 0`, two computations that share only `X`; and the ratios are over *all*
    /// components, so the five kept ones explain less than the whole of a 24-column set.
    #[test]
    fn explained_variance_matches_the_stored_components() {
        let set = synthetic_set(8, Grid::COARSE, 9);
        let b = fit(&set, 5);
        let ev = b.explained_variance_ratio();
        let s = b.singular_values();
        assert_eq!(
            ev.len(),
            24,
            "one eigenvalue per column (8 materials × 3 channels)"
        );
        let total: f64 = s.iter().map(|v| v * v).sum();
        let q: Vec<Vec<f64>> = (0..5)
            .map(|k| b.pc(k).iter().map(|v| *v as f64).collect())
            .collect();
        let dot = |a: &[f64], c: &[f64]| a.iter().zip(c).map(|(x, y)| x * y).sum::<f64>();
        for k in 0..5 {
            let n2 = dot(&q[k], &q[k]);
            assert!(
                (n2 - s[k] * s[k]).abs() < 1e-4 * s[k] * s[k],
                "PC {k}: ‖Q‖² {n2} vs λ {}",
                s[k] * s[k]
            );
            assert!((ev[k] - n2 / total).abs() < 1e-4 * ev[k], "ratio {k}");
            for j in 0..k {
                let c = dot(&q[j], &q[k]) / (s[j] * s[k]);
                assert!(c.abs() < 1e-4, "PCs {j} and {k} not orthogonal: {c}");
            }
        }
        let kept: f64 = ev[..5].iter().sum();
        assert!(kept < 1.0 - 1e-6 && kept > 0.5, "five of 24 explain {kept}");
        assert!(ev.windows(2).all(|w| w[0] >= w[1]));
    }
}
