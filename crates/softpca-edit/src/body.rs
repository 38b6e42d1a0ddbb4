//! The body colour of a material: the mean RGB of its table over the cells away from the
//! specular peak (θh ≥ [`BODY_THETA_H_MIN_DEG`], θd ≤ [`BODY_THETA_D_MAX_DEG`]), its lightness
//! and its rg-chromaticity; and the few basis rows an edit evaluates it on (`BodyRows`), so the
//! objective can hold the body of the reconstructed table without building it.
//!
//! An artist judges an edit by its look: a fabric made glossy should gain a highlight and keep its
//! colour. The 14 attributes do not see the body colour (in the rated data strong, sharp
//! reflections come with dark bodies), so the edit holds it explicitly.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use brdf_core::{merl::Cell, merl::Grid, table::BrdfTable};
use softpca_basis::basis::{Basis, LogResidual, NUM_COORDS, ROW_NONE};
use softpca_basis::lab;
use softpca_basis::mapping::{LOG_EPS, exp_in_place};

/// Cells at or above this half angle are away from the specular peak (degrees).
pub const BODY_THETA_H_MIN_DEG: f64 = 25.0;
/// Cells at or below this difference angle are away from grazing (degrees).
pub const BODY_THETA_D_MAX_DEG: f64 = 45.0;
/// Lightness added to the body's before its logarithm is held (BRDF units, about 3 % albedo): a
/// black or metallic body is held in absolute terms, a lighter one in relative terms.
pub const BODY_LIGHTNESS_FLOOR: f64 = 0.01;
/// About how many body cells the edit's objective evaluates (an even spread over them).
const BODY_ROWS_TARGET: usize = 128;
/// Rows whose exponentials the body term takes in one batch (a stack buffer).
const BODY_ROWS_BATCH: usize = 64;

/// Which cells of `grid` are body cells, by their (θh, θd) bin: a cell's φd does not enter its
/// θh or θd, so the flat cell `f` is a body cell iff `bins.is_body(f)`.
struct BodyBins {
    /// Per `θh_idx·nθd + θd_idx`.
    body: Vec<bool>,
    phi_d_res: usize,
}

impl BodyBins {
    fn of(grid: Grid) -> BodyBins {
        let body = (0..grid.theta_h_res * grid.theta_d_res)
            .map(|b| {
                let a = grid.cell_angles(Cell {
                    theta_h_idx: b / grid.theta_d_res,
                    theta_d_idx: b % grid.theta_d_res,
                    phi_d_idx: 0,
                });
                a.theta_h_rad >= BODY_THETA_H_MIN_DEG.to_radians()
                    && a.theta_d_rad <= BODY_THETA_D_MAX_DEG.to_radians()
            })
            .collect();
        BodyBins {
            body,
            phi_d_res: grid.phi_d_res.max(1),
        }
    }

    fn is_body(&self, flat: usize) -> bool {
        self.body
            .get(flat / self.phi_d_res)
            .copied()
            .unwrap_or(false)
    }
}

/// The body colour of a table: mean RGB over its valid body cells (`None`: no valid body cell).
pub fn body_colour(table: &BrdfTable) -> Option<[f64; 3]> {
    let mut sum = [0.0f64; 3];
    let mut n = 0usize;
    let bins = BodyBins::of(table.grid());
    for flat in 0..table.cell_count() {
        if !bins.is_body(flat) {
            continue;
        }
        if let Some(rgb) = table.cell_rgb(flat) {
            for ch in 0..3 {
                sum[ch] += rgb[ch] as f64;
            }
            n += 1;
        }
    }
    (n > 0).then(|| sum.map(|s| s / n as f64))
}

/// Relative luminance `Y` of a linear sRGB colour (the row of [`lab::RGB_TO_XYZ`]).
pub fn lightness(rgb: &[f64; 3]) -> f64 {
    let y = lab::RGB_TO_XYZ[1];
    y[0] * rgb[0] + y[1] * rgb[1] + y[2] * rgb[2]
}

/// rg-chromaticity `(r, g) / (r + g + b)` of a colour (`[1/3, 1/3]` for black).
pub fn rg_chromaticity(rgb: &[f64; 3]) -> [f64; 2] {
    let s = rgb[0] + rgb[1] + rgb[2];
    if s <= 0.0 {
        return [1.0 / 3.0; 2];
    }
    [rgb[0] / s, rgb[1] / s]
}

/// How two body colours differ: lightness ratio `after / before` and the rg-chromaticity
/// distance.
pub fn body_change(before: &[f64; 3], after: &[f64; 3]) -> (f64, f64) {
    let ratio = lightness(after) / lightness(before).max(1e-12);
    let (c0, c1) = (rg_chromaticity(before), rg_chromaticity(after));
    (
        ratio,
        ((c1[0] - c0[0]).powi(2) + (c1[1] - c0[1]).powi(2)).sqrt(),
    )
}

/// A basis' rows at an even spread of the original's valid body cells, with the original's
/// residual there: what the edit's body term evaluates (structure of arrays, so its
/// exponentials run over the rows as wide as the CPU allows).
#[derive(Clone, Debug, Default)]
pub(crate) struct BodyRows {
    off: Vec<f64>,
    inv_cos: Vec<f64>,
    pcs: [Vec<f64>; NUM_COORDS],
    res: [Vec<f64>; 3],
}

/// The body lightness at a point and its gradient in the leg's coordinates.
pub(crate) struct BodyLightness {
    /// `ln(Y + floor)` of the mean body colour over the rows ([`BODY_LIGHTNESS_FLOOR`]).
    pub(crate) log_y: f64,
    /// `∂ ln Y / ∂x`.
    pub(crate) grad: [f64; NUM_COORDS],
}

/// An even spread of the body cells that `original` holds valid and every one of `bases` stores
/// (the same cells in every basis, so the body measured in one compares with the other's).
pub(crate) fn body_cells(original: &BrdfTable, bases: &[&Basis]) -> Vec<usize> {
    let stored = |f: usize| {
        bases
            .iter()
            .all(|b| b.row_of_cell(f).is_some_and(|r| r != ROW_NONE as usize))
    };
    let bins = BodyBins::of(original.grid());
    let cells: Vec<usize> = (0..original.cell_count())
        .filter(|&f| bins.is_body(f) && original.cell_rgb(f).is_some() && stored(f))
        .collect();
    let stride = (cells.len() / BODY_ROWS_TARGET).max(1);
    cells.into_iter().step_by(stride).collect()
}

impl BodyRows {
    /// Gather the rows of `basis` at `cells` (from [`body_cells`]).
    pub(crate) fn gather(basis: &Basis, residual: &LogResidual, cells: &[usize]) -> BodyRows {
        let arrays = basis.row_arrays();
        let n = basis.row_count();
        let mut rows = BodyRows::default();
        for r in cells.iter().filter_map(|&f| basis.row_of_cell(f)) {
            rows.off.push(arrays.offset[r] as f64);
            rows.inv_cos.push(arrays.inv_cos[r] as f64);
            for k in 0..NUM_COORDS {
                rows.pcs[k].push(arrays.pcs[k][r] as f64);
            }
            for ch in 0..3 {
                rows.res[ch].push(residual.values[ch * n + r] as f64);
            }
        }
        rows
    }

    /// Whether there is no row (a table with no valid body cell).
    pub(crate) fn is_empty(&self) -> bool {
        self.off.is_empty()
    }

    /// `ln(Y + floor)` of the mean body colour of the table with coefficients `alpha` and residual weight
    /// `w`, and its gradient given `∂α_k,ch/∂x_k = g_k` (all channels) and `∂w/∂x = dw`.
    pub(crate) fn log_lightness(
        &self,
        alpha: &[[f64; 3]; NUM_COORDS],
        g: &[f64; NUM_COORDS],
        w: f64,
        dw: &[f64; NUM_COORDS],
    ) -> BodyLightness {
        let yrow = lab::RGB_TO_XYZ[1];
        let n = self.off.len();
        // Y = Σ yrow·v over rows and channels; ∂Y/∂x_k = g_k·Σ s·q_k + dw_k·Σ s·res with
        // s = yrow·e/c the derivative of v in the exponent m (where v > 0).
        let mut y = 0.0;
        let mut sq = [0.0; NUM_COORDS];
        let mut sr = 0.0;
        let mut e = [0.0f64; BODY_ROWS_BATCH];
        let mut terms = [[0.0f64; BODY_ROWS_BATCH]; 2 + NUM_COORDS];
        for lo in (0..n).step_by(BODY_ROWS_BATCH) {
            let rows = lo..(lo + BODY_ROWS_BATCH).min(n);
            let e = &mut e[..rows.len()];
            for ch in 0..3 {
                let a: [f64; NUM_COORDS] = std::array::from_fn(|k| alpha[k][ch]);
                for (j, i) in rows.clone().enumerate() {
                    let mut m = self.off[i] + w * self.res[ch][i];
                    for k in 0..NUM_COORDS {
                        m += a[k] * self.pcs[k][i];
                    }
                    e[j] = m.min(80.0);
                }
                exp_in_place(e);
                // The products a batch at a time (rows where v ≤ 0 add nothing), then the sums in
                // row order.
                let inv_cos = &self.inv_cos[rows.clone()];
                let res = &self.res[ch][rows.clone()];
                for (j, (&c, &r)) in inv_cos.iter().zip(res).enumerate() {
                    let v = (e[j] - LOG_EPS) * c;
                    let s = yrow[ch] * c * e[j];
                    let on = v > 0.0;
                    terms[0][j] = if on { yrow[ch] * v } else { 0.0 };
                    terms[1][j] = if on { s * r } else { 0.0 };
                    e[j] = if on { s } else { 0.0 };
                }
                for k in 0..NUM_COORDS {
                    let pk = &self.pcs[k][rows.clone()];
                    for (j, &q) in pk.iter().enumerate() {
                        terms[2 + k][j] = e[j] * q;
                    }
                }
                for j in 0..e.len() {
                    y += terms[0][j];
                    sr += terms[1][j];
                    for k in 0..NUM_COORDS {
                        sq[k] += terms[2 + k][j];
                    }
                }
            }
        }
        let count = n.max(1) as f64;
        let y = y / count + BODY_LIGHTNESS_FLOOR;
        let dy: [f64; NUM_COORDS] = std::array::from_fn(|k| (g[k] * sq[k] + dw[k] * sr) / count);
        BodyLightness {
            log_y: y.ln(),
            grad: dy.map(|d| d / y),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bins' verdict is the per-cell definition (θh ≥ 25°, θd ≤ 45° of the cell's angles)
    /// for every cell, on grids whose bins do and do not line up with the bounds.
    #[test]
    fn body_bins_are_the_cell_definition_cell_by_cell() {
        for grid in [Grid::MERL, Grid::COARSE, Grid::new(7, 5, 3).expect("grid")] {
            let bins = BodyBins::of(grid);
            let mut body = 0;
            for flat in 0..grid.cell_count() {
                let a = grid.cell_angles(grid.cell(flat));
                let by_cell = a.theta_h_rad >= BODY_THETA_H_MIN_DEG.to_radians()
                    && a.theta_d_rad <= BODY_THETA_D_MAX_DEG.to_radians();
                assert_eq!(bins.is_body(flat), by_cell, "{grid:?} cell {flat}");
                body += usize::from(by_cell);
            }
            assert!(body > 0 && body < grid.cell_count(), "{grid:?}: {body}");
        }
    }
}
