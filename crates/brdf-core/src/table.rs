//! The tabulated isotropic BRDF: a [`Grid`], three channels of `f32` values in physical units
//! (1/sr, after MERL's colour scales), invalid cells marked with [`INVALID_VALUE`].
//!
//! Storage is channel-major like a MERL file (all red, then all green, then all blue), each channel
//! in MERL's flat cell order, so one channel of one material is one contiguous column — the layout
//! the PCA pipeline works on.

use crate::bxdf::Bxdf;
use crate::coords::{half_diff_from_dirs, lookup_angles};
use crate::grid_trig::grid_trig;
use crate::merl::{Cell, CellAngles, Grid, INVALID_VALUE};
use glam::DVec3;
use rayon::prelude::*;

/// How [`BrdfTable::eval_with`] reads the table.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Interpolation {
    /// The cell the reference MERL reader picks.
    #[default]
    Nearest,
    /// Trilinear in (√θh, θd, φd) bin space between cell sample points (lower corners), φd wrapping
    /// by reciprocity, invalid neighbours skipped and the weights renormalised.
    Trilinear,
}

/// The result of looking up a direction pair, with the cell it landed in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lookup {
    /// Rusinkiewicz angles of the pair.
    pub angles: CellAngles,
    /// The cell (reference reader semantics).
    pub cell: Cell,
    /// Flat index of the cell.
    pub flat_index: usize,
    /// RGB in 1/sr, or `None` when the cell is marked invalid.
    pub rgb: Option<[f32; 3]>,
}

/// A tabulated isotropic BRDF on a Rusinkiewicz grid.
#[derive(Clone, Debug, PartialEq)]
pub struct BrdfTable {
    grid: Grid,
    values: Vec<f32>,
}

/// Why a table could not be built from the given values.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TableError {
    /// The value vector does not hold 3 × cells entries.
    #[error("table for grid {grid} needs {expected} values (3 channels), got {got}")]
    WrongLength {
        /// The grid.
        grid: Grid,
        /// 3 × cells.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("value {index} (channel {channel}, cell {cell}) is not finite: {value}")]
    NotFinite {
        /// Flat index into the value vector.
        index: usize,
        /// Channel 0..3.
        channel: usize,
        /// Cell index.
        cell: usize,
        /// The value.
        value: f32,
    },
}

/// A tabulated material read cell by cell: a [`BrdfTable`], or a source that computes a cell's
/// value on demand (an edit evaluated from its basis, without building a table). What the
/// nearest-cell and trilinear lookups and the importance sampler need.
pub trait CellSource: Sync {
    /// The grid the cells belong to.
    fn grid(&self) -> Grid;
    /// RGB of cell `flat` (1/sr), `None` where the cell is invalid.
    fn cell_value(&self, flat: usize) -> Option<[f32; 3]>;

    /// The table digest: 64 bits (FNV-1a) over the grid and the cell values as a table holds them
    /// (channel-major, invalid cells as [`INVALID_VALUE`] in every channel), so a source and the
    /// table of its values have the same digest. A cached sampling distribution and a saved
    /// editing session are checked against it.
    fn digest(&self) -> u64 {
        cells_digest(self)
    }

    /// Nearest-cell value at Rusinkiewicz angles (the reference reader's cell); 0 where invalid.
    fn nearest_at(&self, angles: CellAngles) -> [f32; 3] {
        let g = self.grid();
        self.cell_value(g.flat_index(g.cell_of(angles)))
            .unwrap_or([0.0; 3])
    }

    /// Trilinear value at Rusinkiewicz angles (see [`Interpolation::Trilinear`]).
    fn trilinear_at(&self, angles: CellAngles) -> [f32; 3] {
        trilinear_cells(self.grid(), angles, |flat| self.cell_value(flat))
    }

    /// Value of a local-frame direction pair with nearest-cell lookup; 0 below either horizon,
    /// for degenerate pairs and invalid cells (what [`BrdfTable::eval`] gives).
    fn eval_nearest(&self, wo_local: DVec3, wi_local: DVec3) -> [f32; 3] {
        match lookup_angles(wi_local, wo_local) {
            Some(a) => self.nearest_at(a),
            None => [0.0; 3],
        }
    }
}

impl CellSource for BrdfTable {
    fn grid(&self) -> Grid {
        self.grid
    }

    #[inline]
    fn cell_value(&self, flat: usize) -> Option<[f32; 3]> {
        self.cell_rgb(flat)
    }

    fn digest(&self) -> u64 {
        values_digest(self.grid, self.values().iter().copied())
    }
}

/// [`CellSource::digest`]'s default: the digest of the cells as a table would hold them.
fn cells_digest<S: CellSource + ?Sized>(source: &S) -> u64 {
    let g = source.grid();
    let n = g.cell_count();
    let values = (0..3).flat_map(|c| {
        (0..n).map(move |flat| source.cell_value(flat).map_or(INVALID_VALUE, |v| v[c]))
    });
    values_digest(g, values)
}

/// FNV-1a over a grid's dimensions and channel-major values taken two at a time (the last one
/// paired with 0 when their number is odd).
fn values_digest(g: Grid, mut values: impl Iterator<Item = f32>) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut mix = |v: u64| {
        h ^= v;
        h = h.wrapping_mul(0x0000_0100_0000_01B3);
    };
    mix(g.theta_h_res as u64);
    mix(g.theta_d_res as u64);
    mix(g.phi_d_res as u64);
    while let Some(a) = values.next() {
        let b = values.next().map_or(0, |v| v.to_bits() as u64);
        mix(a.to_bits() as u64 | (b << 32));
    }
    h
}

/// Trilinear interpolation in (√θh, θd, φd) bin space between cell sample points (lower
/// corners), φd wrapping by reciprocity, invalid neighbours skipped and the weights renormalised;
/// `value(flat)` reads a cell. [`BrdfTable`]'s [`Interpolation::Trilinear`] and any
/// [`CellSource`] use this one definition.
pub fn trilinear_cells(
    g: Grid,
    angles: CellAngles,
    value: impl Fn(usize) -> Option<[f32; 3]>,
) -> [f32; 3] {
    let x = g.continuous_coords(angles);
    let axis = |v: f64, n: usize, wrap: bool| -> [(usize, f64); 2] {
        let v = v.max(0.0);
        let i0 = v.floor();
        let t = v - i0;
        let i0 = i0 as usize;
        if wrap {
            let a = i0 % n;
            [(a, 1.0 - t), ((a + 1) % n, t)]
        } else if i0 >= n - 1 {
            [(n - 1, 1.0), (n - 1, 0.0)]
        } else {
            [(i0, 1.0 - t), (i0 + 1, t)]
        }
    };
    let th = axis(x[0], g.theta_h_res, false);
    let td = axis(x[1], g.theta_d_res, false);
    let pd = axis(x[2], g.phi_d_res, true);
    let mut acc = [0.0f64; 3];
    let mut wsum = 0.0f64;
    for &(i, wi) in &th {
        for &(j, wj) in &td {
            for &(k, wk) in &pd {
                let w = wi * wj * wk;
                if w <= 0.0 {
                    continue;
                }
                let flat = g.flat_index(Cell {
                    theta_h_idx: i,
                    theta_d_idx: j,
                    phi_d_idx: k,
                });
                if let Some(rgb) = value(flat) {
                    for c in 0..3 {
                        acc[c] += w * rgb[c] as f64;
                    }
                    wsum += w;
                }
            }
        }
    }
    if wsum <= 0.0 {
        return [0.0; 3];
    }
    [
        (acc[0] / wsum) as f32,
        (acc[1] / wsum) as f32,
        (acc[2] / wsum) as f32,
    ]
}

/// Anything that can be evaluated at Rusinkiewicz angles: reference nets, analytic models, tables.
/// Values are RGB in 1/sr without the cosine factor.
pub trait IsotropicBrdf: Sync {
    /// BRDF at the isotropic half/difference angles.
    fn eval_angles(&self, angles: CellAngles) -> [f32; 3];

    /// Evaluate every cell of `grid` in the index range `cells` into `out` (channel-major slices of
    /// the whole table are not given; `out[i]` is the RGB of cell `cells.start + i`). The default
    /// calls [`IsotropicBrdf::eval_angles`] at lower-corner cell angles; fast sources override it.
    fn eval_cells(&self, grid: Grid, cells: std::ops::Range<usize>, out: &mut [[f32; 3]]) {
        for (o, flat) in out.iter_mut().zip(cells) {
            *o = self.eval_angles(grid.cell_angles(grid.cell(flat)));
        }
    }

    /// Like [`IsotropicBrdf::eval_cells`], but only cells with `valid[i] == true` need a value
    /// (the others are overwritten by the caller). [`tabulate`] calls this; the default evaluates
    /// every cell through [`IsotropicBrdf::eval_cells`]; fast sources skip the invalid ones.
    fn eval_cells_masked(
        &self,
        grid: Grid,
        cells: std::ops::Range<usize>,
        valid: &[bool],
        out: &mut [[f32; 3]],
    ) {
        let _ = valid;
        self.eval_cells(grid, cells, out);
    }
}

/// Options of [`tabulate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TabulateOptions {
    /// A cell is invalid when `wi.z < −tolerance` or `wo.z < −tolerance` at its angles. 0 is strict.
    pub horizon_tolerance: f64,
}

impl Default for TabulateOptions {
    fn default() -> Self {
        TabulateOptions {
            horizon_tolerance: 0.0,
        }
    }
}

/// Whether a cell's lower-corner directions (the canonical pair, φh = 0) are both above the
/// horizon (within `tolerance`): `wi.z ≥ −tolerance` and `wo.z ≥ −tolerance`.
#[inline]
pub fn cell_above_horizon(grid: Grid, flat: usize, tolerance: f64) -> bool {
    grid_trig(grid).above_horizon(grid.cell(flat), tolerance)
}

/// The validity mask of a grid under the horizon rule (`true` = valid).
pub fn horizon_mask(grid: Grid, tolerance: f64) -> Vec<bool> {
    grid_trig(grid).mask(tolerance).into_owned()
}

/// Cells per work item of [`tabulate`].
const TABULATE_CHUNK: usize = 4096;

/// Tabulate `source` on `grid` (in parallel): each cell holds the source's value at the cell's
/// lower-corner angles, or [`INVALID_VALUE`] when those directions fall below the horizon.
/// Negative or non-finite source values are clamped to 0.
pub fn tabulate(source: &dyn IsotropicBrdf, grid: Grid, options: TabulateOptions) -> BrdfTable {
    let n = grid.cell_count();
    let trig = grid_trig(grid);
    let mask = trig.mask(options.horizon_tolerance);
    let mut values = vec![0.0f32; 3 * n];
    let (r, gb) = values.split_at_mut(n);
    let (g, b) = gb.split_at_mut(n);
    r.par_chunks_mut(TABULATE_CHUNK)
        .zip(g.par_chunks_mut(TABULATE_CHUNK))
        .zip(b.par_chunks_mut(TABULATE_CHUNK))
        .zip(mask.par_chunks(TABULATE_CHUNK))
        .enumerate()
        .for_each(|(ci, (((rc, gc), bc), valid))| {
            let start = ci * TABULATE_CHUNK;
            let len = rc.len();
            let mut rgb = [[0.0f32; 3]; TABULATE_CHUNK];
            let rgb = &mut rgb[..len];
            if valid.iter().any(|v| *v) {
                source.eval_cells_masked(grid, start..start + len, valid, rgb);
            }
            for i in 0..len {
                let o = if valid[i] {
                    let mut o = rgb[i];
                    for v in o.iter_mut() {
                        if !v.is_finite() || *v < 0.0 {
                            *v = 0.0;
                        }
                    }
                    o
                } else {
                    [INVALID_VALUE; 3]
                };
                rc[i] = o[0];
                gc[i] = o[1];
                bc[i] = o[2];
            }
        });
    BrdfTable { grid, values }
}

/// The table as a renderer's BRDF: nearest-cell values (the reference reader's), sampled by the
/// cosine-weighted hemisphere (a [`crate::sampling::TableSampler`] samples it by importance).
impl Bxdf for BrdfTable {
    #[inline]
    fn eval(&self, wo_local: DVec3, wi_local: DVec3) -> [f32; 3] {
        self.eval_with(wo_local, wi_local, Interpolation::Nearest)
    }
}

impl BrdfTable {
    /// Build from channel-major values already normalised (finite; invalid cells −1 in all
    /// channels), without the validation pass of [`BrdfTable::from_channel_major`]. For producers
    /// that guarantee the invariant by construction (the file reader, which checks while
    /// converting; softpca's reconstruction, which clamps every value). The invariant is checked
    /// in debug builds only.
    pub fn from_normalized_unchecked(grid: Grid, values: Vec<f32>) -> BrdfTable {
        debug_assert!(
            values
                .iter()
                .all(|v| v.is_finite() && (*v >= 0.0 || *v == INVALID_VALUE))
        );
        debug_assert_eq!(values.len(), 3 * grid.cell_count());
        BrdfTable { grid, values }
    }

    /// A table with every cell invalid.
    pub fn invalid(grid: Grid) -> BrdfTable {
        BrdfTable {
            grid,
            values: vec![INVALID_VALUE; 3 * grid.cell_count()],
        }
    }

    /// A table with every cell set to `rgb` (a constant, i.e. Lambertian, BRDF), optionally masked
    /// by the horizon rule.
    pub fn constant(grid: Grid, rgb: [f32; 3], horizon_tolerance: Option<f64>) -> BrdfTable {
        let n = grid.cell_count();
        let mut values = Vec::with_capacity(3 * n);
        let mask = horizon_tolerance.map(|t| horizon_mask(grid, t));
        for (c, &v) in rgb.iter().enumerate() {
            let _ = c;
            values.extend((0..n).map(|i| match &mask {
                Some(m) if !m[i] => INVALID_VALUE,
                _ => v,
            }));
        }
        BrdfTable { grid, values }
    }

    /// Build from channel-major values (R block, G block, B block). Negative values mean invalid
    /// and are normalised to [`INVALID_VALUE`] in all three channels; NaN/Inf is an error.
    pub fn from_channel_major(grid: Grid, mut values: Vec<f32>) -> Result<BrdfTable, TableError> {
        let n = grid.cell_count();
        if values.len() != 3 * n {
            return Err(TableError::WrongLength {
                grid,
                expected: 3 * n,
                got: values.len(),
            });
        }
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(TableError::NotFinite {
                index,
                channel: index / n,
                cell: index % n,
                value: values[index],
            });
        }
        for i in 0..n {
            if values[i] < 0.0 || values[n + i] < 0.0 || values[2 * n + i] < 0.0 {
                values[i] = INVALID_VALUE;
                values[n + i] = INVALID_VALUE;
                values[2 * n + i] = INVALID_VALUE;
            }
        }
        Ok(BrdfTable { grid, values })
    }

    /// Build from per-cell RGB triples (negative = invalid, as in [`BrdfTable::from_channel_major`];
    /// non-finite values become invalid).
    pub fn from_rgb_cells(grid: Grid, rgb: &[[f32; 3]]) -> BrdfTable {
        let n = grid.cell_count();
        assert_eq!(rgb.len(), n, "one RGB triple per cell");
        let mut values = vec![0.0f32; 3 * n];
        let (r, gb) = values.split_at_mut(n);
        let (g, b) = gb.split_at_mut(n);
        for (i, px) in rgb.iter().enumerate() {
            let invalid = px.iter().any(|v| *v < 0.0 || !v.is_finite());
            if invalid {
                r[i] = INVALID_VALUE;
                g[i] = INVALID_VALUE;
                b[i] = INVALID_VALUE;
            } else {
                r[i] = px[0];
                g[i] = px[1];
                b[i] = px[2];
            }
        }
        BrdfTable { grid, values }
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.grid.cell_count()
    }

    /// All values, channel-major.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// Consume into channel-major values.
    pub fn into_values(self) -> Vec<f32> {
        self.values
    }

    /// One channel (0 = R, 1 = G, 2 = B) in flat cell order; invalid cells hold [`INVALID_VALUE`].
    pub fn channel(&self, c: usize) -> &[f32] {
        let n = self.cell_count();
        &self.values[c * n..(c + 1) * n]
    }

    /// Whether a cell holds a valid sample.
    #[inline]
    pub fn is_valid(&self, flat: usize) -> bool {
        self.values[flat] >= 0.0
    }

    /// Number of valid cells.
    pub fn valid_count(&self) -> usize {
        self.channel(0).iter().filter(|v| **v >= 0.0).count()
    }

    /// RGB of a cell, `None` if invalid.
    #[inline]
    pub fn cell_rgb(&self, flat: usize) -> Option<[f32; 3]> {
        let n = self.cell_count();
        let r = self.values[flat];
        if r < 0.0 {
            return None;
        }
        Some([r, self.values[n + flat], self.values[2 * n + flat]])
    }

    /// Set a cell's RGB (any negative or non-finite component marks the cell invalid).
    pub fn set_cell(&mut self, flat: usize, rgb: Option<[f32; 3]>) {
        let n = self.cell_count();
        let v = match rgb {
            Some(v) if v.iter().all(|x| x.is_finite() && *x >= 0.0) => v,
            _ => [INVALID_VALUE; 3],
        };
        self.values[flat] = v[0];
        self.values[n + flat] = v[1];
        self.values[2 * n + flat] = v[2];
    }

    /// Look a local-frame direction pair up as the reference reader does.
    /// Returns `None` for degenerate pairs (opposite or non-finite directions).
    pub fn lookup(&self, wi_local: DVec3, wo_local: DVec3) -> Option<Lookup> {
        let hd = half_diff_from_dirs(wi_local, wo_local)?;
        let angles = hd.isotropic();
        let cell = self.grid.cell_of(angles);
        let flat_index = self.grid.flat_index(cell);
        Some(Lookup {
            angles,
            cell,
            flat_index,
            rgb: self.cell_rgb(flat_index),
        })
    }

    /// `f(wo, wi)` (1/sr) with the chosen interpolation; [`Bxdf::eval`] is the nearest cell.
    /// Directions below the horizon, degenerate pairs and invalid cells give 0.
    pub fn eval_with(&self, wo_local: DVec3, wi_local: DVec3, interp: Interpolation) -> [f32; 3] {
        match lookup_angles(wi_local, wo_local) {
            Some(angles) => self.eval_angles_with(angles, interp),
            None => [0.0; 3],
        }
    }

    /// Value at Rusinkiewicz angles with the chosen interpolation; invalid cells give 0.
    pub fn eval_angles_with(&self, angles: CellAngles, interp: Interpolation) -> [f32; 3] {
        match interp {
            Interpolation::Nearest => {
                let flat = self.grid.flat_index(self.grid.cell_of(angles));
                self.cell_rgb(flat).unwrap_or([0.0; 3])
            }
            Interpolation::Trilinear => self.trilinear(angles),
        }
    }

    fn trilinear(&self, angles: CellAngles) -> [f32; 3] {
        trilinear_cells(self.grid, angles, |flat| self.cell_rgb(flat))
    }
}

/// Per-channel statistics over the valid cells of a table.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ChannelStats {
    /// Smallest value (1/sr).
    pub min: f64,
    /// Largest value (1/sr).
    pub max: f64,
    /// Mean over valid cells (1/sr).
    pub mean: f64,
}

impl BrdfTable {
    /// Min/max/mean of each channel over the valid cells (`None` when no cell is valid).
    pub fn channel_stats(&self) -> Option<[ChannelStats; 3]> {
        let n = self.cell_count();
        let mut out = [ChannelStats {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            mean: 0.0,
        }; 3];
        let mut count = 0usize;
        for flat in 0..n {
            let Some(rgb) = self.cell_rgb(flat) else {
                continue;
            };
            count += 1;
            for (o, v) in out.iter_mut().zip(rgb) {
                let v = v as f64;
                o.min = o.min.min(v);
                o.max = o.max.max(v);
                o.mean += v;
            }
        }
        if count == 0 {
            return None;
        }
        for o in out.iter_mut() {
            o.mean /= count as f64;
        }
        Some(out)
    }

    /// Directional albedo `∫ f(wo, wi) cos θi dωi` over the upper hemisphere for a fixed
    /// `wo_local`, by stratified cosine-weighted quadrature with `strata × strata` cells
    /// (midpoints; `wi = (√u·cos 2πv, √u·sin 2πv, √(1−u))`, estimate `π·mean f`), nearest lookup.
    /// For a Lambertian table `ρ/π` this gives `ρ`.
    pub fn directional_albedo(&self, wo_local: DVec3, strata: usize) -> [f64; 3] {
        let m = strata.max(1);
        let rows: Vec<[f64; 3]> = (0..m)
            .into_par_iter()
            .map(|i| {
                let u = (i as f64 + 0.5) / m as f64;
                let mut acc = [0.0f64; 3];
                for j in 0..m {
                    let v = (j as f64 + 0.5) / m as f64;
                    let r = u.sqrt();
                    let (sp, cp) = (std::f64::consts::TAU * v).sin_cos();
                    let wi = DVec3::new(r * cp, r * sp, (1.0 - u).sqrt());
                    let f = self.eval(wo_local, wi);
                    for c in 0..3 {
                        acc[c] += f[c] as f64;
                    }
                }
                acc
            })
            .collect();
        let mut sum = [0.0f64; 3];
        for r in rows {
            for c in 0..3 {
                sum[c] += r[c];
            }
        }
        sum.map(|s| s * std::f64::consts::PI / (m * m) as f64)
    }
}

impl IsotropicBrdf for BrdfTable {
    fn eval_angles(&self, angles: CellAngles) -> [f32; 3] {
        self.eval_angles_with(angles, Interpolation::Nearest)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_table_evaluates_to_constant() {
        let t = BrdfTable::constant(Grid::COARSE, [0.1, 0.2, 0.3], Some(0.0));
        let wi = DVec3::new(0.3, 0.1, 0.9);
        let wo = DVec3::new(-0.2, 0.4, 0.8);
        assert_eq!(t.eval(wo, wi), [0.1, 0.2, 0.3]);
        let tri = t.eval_with(wo, wi, Interpolation::Trilinear);
        for c in 0..3 {
            assert!((tri[c] - [0.1, 0.2, 0.3][c]).abs() < 1e-6);
        }
        assert_eq!(t.eval(DVec3::new(0.0, 0.0, -1.0), wi), [0.0; 3]);
    }

    #[test]
    fn lambert_albedo_and_stats() {
        let t = BrdfTable::constant(
            Grid::COARSE,
            [0.5 / std::f32::consts::PI, 0.1, 0.0],
            Some(0.0),
        );
        let a = t.directional_albedo(DVec3::Z, 64);
        assert!((a[0] - 0.5).abs() < 0.005, "{a:?}");
        assert!((a[1] - 0.1 * std::f64::consts::PI).abs() < 0.004, "{a:?}");
        assert_eq!(a[2], 0.0);
        let s = t.channel_stats().unwrap();
        assert!((s[1].min - 0.1).abs() < 1e-7 && (s[1].max - 0.1).abs() < 1e-7);
        assert!((s[1].mean - 0.1).abs() < 1e-7);
        assert_eq!(BrdfTable::invalid(Grid::COARSE).channel_stats(), None);
    }

    #[test]
    fn horizon_mask_marks_below_horizon_cells() {
        let g = Grid::COARSE;
        let t = BrdfTable::constant(g, [1.0; 3], Some(0.0));
        let valid = t.valid_count();
        assert!(
            valid > g.cell_count() / 2 && valid < g.cell_count(),
            "{valid}"
        );
        // Cell 0 (specular, normal incidence) is valid; θh + θd > π/2 at φd = 0 is not.
        assert!(t.is_valid(0));
        let far = g.flat_index(Cell {
            theta_h_idx: g.theta_h_res - 1,
            theta_d_idx: g.theta_d_res - 1,
            phi_d_idx: 0,
        });
        assert!(!t.is_valid(far));
    }

    #[test]
    fn from_channel_major_checks() {
        let g = Grid::new(2, 2, 2).expect("grid");
        assert!(matches!(
            BrdfTable::from_channel_major(g, vec![0.0; 5]),
            Err(TableError::WrongLength { .. })
        ));
        let mut v = vec![0.5f32; 24];
        v[9] = f32::NAN;
        assert!(matches!(
            BrdfTable::from_channel_major(g, v),
            Err(TableError::NotFinite {
                channel: 1,
                cell: 1,
                ..
            })
        ));
        let mut v = vec![0.5f32; 24];
        v[16 + 3] = -2.0; // blue of cell 3 negative → whole cell invalid
        let t = BrdfTable::from_channel_major(g, v).expect("table");
        assert!(!t.is_valid(3));
        assert_eq!(t.cell_rgb(3), None);
        assert_eq!(t.channel(0)[3], INVALID_VALUE);
    }
}
