//! The trained [`Basis`]: its stored arrays, the layout of the stored cells (runs of consecutive
//! cells, a fixed partition into parts) and the small accessors.

use super::coefficients::Coefficients;
use super::error::{BasisError, LayoutError};
use super::kind::{BasisKind, DEFAULT_ETA, NUM_COORDS};
use super::meta::{BasisMeta, GramPrecision, MedianRule, SignReference};
use crate::mapping::{self, CellAngleRule, LOG_EPS};
use crate::specularity::direction::{MostSignificantDirection, SPECULARITY_THRESHOLD};
use brdf_core::{merl::Grid, table::BrdfTable};

/// Fewest parts the stored rows are split into for the parallel projections (a fixed partition:
/// per-part sums combined in part order do not depend on the thread count).
const PARTS_MIN: usize = 32;

/// A run of consecutive valid cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Run {
    pub(super) flat: u32,
    pub(super) len: u32,
    pub(super) row: u32,
}

/// A slice of the grid processed by one task: cells `flat_start..flat_end`, runs `runs`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct Part {
    pub(super) flat_start: usize,
    pub(super) flat_end: usize,
    pub(super) runs: std::ops::Range<usize>,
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
    pub(super) meta: BasisMeta,
    pub(super) arrays: BasisArrays,
    pub(super) runs: Vec<Run>,
    pub(super) parts: Vec<Part>,
    pub(super) offset: Vec<f32>,
    pub(super) inv_cos: Vec<f32>,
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
                specularity_threshold: SPECULARITY_THRESHOLD,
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

impl Basis {
    /// Assemble from metadata and arrays, checking every length and index.
    pub fn from_parts(mut meta: BasisMeta, arrays: BasisArrays) -> Result<Basis, LayoutError> {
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
            return Err(LayoutError::TooFewComponents(k));
        }
        for (name, len) in [
            ("cos", arrays.cos.len()),
            ("mean", arrays.mean.len()),
            ("median", arrays.median.len()),
        ] {
            if len != rows {
                return Err(LayoutError::RowArrayLength {
                    name,
                    len,
                    expected: rows,
                });
            }
        }
        if arrays.pcs.len() != k * rows {
            return Err(LayoutError::PcsLength {
                len: arrays.pcs.len(),
                expected: k * rows,
            });
        }
        let ncols = 3 * meta.materials.len();
        if arrays.train_coords.len() != ncols * k {
            return Err(LayoutError::TrainCoordsLength {
                len: arrays.train_coords.len(),
                expected: ncols * k,
            });
        }
        if meta.sign_flips.len() != k {
            return Err(LayoutError::SignFlips {
                flips: meta.sign_flips.len(),
                components: k,
            });
        }
        if meta.eigenvalues.len() < k || meta.pc_gram.len() != k {
            return Err(LayoutError::Eigenvalues {
                eigenvalues: meta.eigenvalues.len(),
                pc_norms: meta.pc_gram.len(),
                components: k,
            });
        }
        let mut runs = Vec::with_capacity(arrays.runs.len());
        let mut row = 0usize;
        let mut prev_end = 0usize;
        for &[flat, len] in &arrays.runs {
            let (f, l) = (flat as usize, len as usize);
            if l == 0 || f < prev_end || f + l > n_cells {
                return Err(LayoutError::Run { flat: f, len: l });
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
            return Err(LayoutError::RunCoverage {
                covered: row,
                expected: rows,
            });
        }
        if arrays.cos.iter().any(|c| !(c.is_finite() && *c > 0.0))
            || arrays.median.iter().any(|m| !(m.is_finite() && *m >= 0.0))
            || arrays.mean.iter().any(|m| !m.is_finite())
            || arrays.pcs.iter().any(|m| !m.is_finite())
        {
            return Err(LayoutError::Values);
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

    pub(super) fn check_grid(&self, table: &BrdfTable) -> Result<(), BasisError> {
        if table.grid() != self.meta.grid {
            return Err(BasisError::TableGrid {
                basis: self.meta.kind,
                expected: self.meta.grid,
                got: table.grid(),
            });
        }
        Ok(())
    }

    pub(super) fn cell_of_row(&self, row: usize) -> Option<usize> {
        let i = self.runs.partition_point(|r| (r.row as usize) <= row);
        let r = self.runs.get(i.checked_sub(1)?)?;
        let d = row - r.row as usize;
        (d < r.len as usize).then_some(r.flat as usize + d)
    }
}
