//! Everything about the MERL tabulation: the grid, the colour scales, and the mapping between
//! Rusinkiewicz angles and cells. This module is the only place these constants are defined.
//!
//! # Conventions
//! - Angles are the Rusinkiewicz half/difference angles in radians: `theta_h_rad ∈ [0, π/2]`,
//!   `theta_d_rad ∈ [0, π/2]`, `phi_d_rad ∈ [0, π)` after the reciprocity fold.
//! - The *forward* index functions ([`Grid::theta_h_index`], [`Grid::theta_d_index`],
//!   [`Grid::phi_d_index`]) behave exactly as the reference MERL reader (`BRDFRead.cpp`): θh is indexed
//!   through a square root, `floor(sqrt(θh/(π/2))·n)`, θd and φd linearly, each clamped into range.
//! - The *inverse* ([`Grid::cell_angles`]) uses the **lower-corner** convention
//!   `θh = (i/n)²·π/2`, `θd = j/n·π/2`, `φd = k/nφ·π`, so cell 0 is the exact specular direction
//!   (θh = 0) and `index(cell_angles(c)) == c` for every cell.
//! - Values stored in a MERL file times the channel scale ([`CHANNEL_SCALE`]) give the BRDF in 1/sr.

use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};

/// Number of θh bins of the MERL grid.
pub const MERL_THETA_H_RES: usize = 90;
/// Number of θd bins of the MERL grid.
pub const MERL_THETA_D_RES: usize = 90;
/// Number of φd bins of the MERL grid (φd ∈ [0, π) after the reciprocity fold).
pub const MERL_PHI_D_RES: usize = 180;
/// Cells of the MERL grid: 90·90·180 = 1,458,000.
pub const MERL_CELL_COUNT: usize = MERL_THETA_H_RES * MERL_THETA_D_RES * MERL_PHI_D_RES;

/// Red channel scale: stored value × 1/1500 = BRDF (1/sr).
pub const RED_SCALE: f64 = 1.0 / 1500.0;
/// Green channel scale: stored value × 1.15/1500 = BRDF (1/sr).
pub const GREEN_SCALE: f64 = 1.15 / 1500.0;
/// Blue channel scale: stored value × 1.66/1500 = BRDF (1/sr).
pub const BLUE_SCALE: f64 = 1.66 / 1500.0;
/// The three channel scales in R, G, B order.
pub const CHANNEL_SCALE: [f64; 3] = [RED_SCALE, GREEN_SCALE, BLUE_SCALE];

/// Sentinel stored in tables and files for a below-horizon (invalid) sample.
pub const INVALID_VALUE: f32 = -1.0;

/// A Rusinkiewicz grid over (θh, θd, φd). MERL's is [`Grid::MERL`]; coarser grids with the same
/// index functions keep tests fast and let the whole pipeline run at any resolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Grid {
    /// θh bins (square-root spacing).
    pub theta_h_res: usize,
    /// θd bins (linear).
    pub theta_d_res: usize,
    /// φd bins (linear over [0, π)).
    pub phi_d_res: usize,
}

/// One cell of a grid, as its three bin indices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Cell {
    /// θh bin.
    pub theta_h_idx: usize,
    /// θd bin.
    pub theta_d_idx: usize,
    /// φd bin.
    pub phi_d_idx: usize,
}

/// Rusinkiewicz angles of a cell or a direction pair, radians.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CellAngles {
    /// Half-vector elevation θh.
    pub theta_h_rad: f64,
    /// Difference-vector elevation θd.
    pub theta_d_rad: f64,
    /// Difference-vector azimuth φd.
    pub phi_d_rad: f64,
}

impl Grid {
    /// The 90×90×180 MERL grid.
    pub const MERL: Grid = Grid {
        theta_h_res: MERL_THETA_H_RES,
        theta_d_res: MERL_THETA_D_RES,
        phi_d_res: MERL_PHI_D_RES,
    };
    /// A coarse 30×30×60 grid (54,000 cells) used by fast tests and previews.
    pub const COARSE: Grid = Grid {
        theta_h_res: 30,
        theta_d_res: 30,
        phi_d_res: 60,
    };

    /// A grid with the given resolutions (each at least 1).
    pub fn new(theta_h_res: usize, theta_d_res: usize, phi_d_res: usize) -> Option<Grid> {
        if theta_h_res == 0 || theta_d_res == 0 || phi_d_res == 0 {
            return None;
        }
        theta_h_res
            .checked_mul(theta_d_res)
            .and_then(|v| v.checked_mul(phi_d_res))?;
        Some(Grid {
            theta_h_res,
            theta_d_res,
            phi_d_res,
        })
    }

    /// Number of cells.
    pub fn cell_count(&self) -> usize {
        self.theta_h_res * self.theta_d_res * self.phi_d_res
    }

    /// Flat index of a cell: `φd_idx + θd_idx·nφ + θh_idx·nφ·nθd` (MERL's order).
    #[inline]
    pub fn flat_index(&self, cell: Cell) -> usize {
        cell.phi_d_idx
            + cell.theta_d_idx * self.phi_d_res
            + cell.theta_h_idx * self.phi_d_res * self.theta_d_res
    }

    /// The cell of a flat index (inverse of [`Grid::flat_index`]).
    #[inline]
    pub fn cell(&self, flat: usize) -> Cell {
        let phi_d_idx = flat % self.phi_d_res;
        let rest = flat / self.phi_d_res;
        Cell {
            phi_d_idx,
            theta_d_idx: rest % self.theta_d_res,
            theta_h_idx: rest / self.theta_d_res,
        }
    }

    /// θh bin as the reference reader computes it: 0 for θh ≤ 0, else
    /// `floor(sqrt(θh/(π/2))·n)` clamped to `[0, n−1]`.
    #[inline]
    pub fn theta_h_index(&self, theta_h_rad: f64) -> usize {
        if theta_h_rad <= 0.0 || theta_h_rad.is_nan() {
            return 0;
        }
        let t = (theta_h_rad / FRAC_PI_2).sqrt() * self.theta_h_res as f64;
        clamp_index(t, self.theta_h_res)
    }

    /// θd bin: `floor(θd/(π/2)·n)` clamped to `[0, n−1]`.
    #[inline]
    pub fn theta_d_index(&self, theta_d_rad: f64) -> usize {
        clamp_index(
            theta_d_rad / FRAC_PI_2 * self.theta_d_res as f64,
            self.theta_d_res,
        )
    }

    /// φd bin: fold by reciprocity (φd < 0 → φd + π), then `floor(φd/π·n)` clamped to `[0, n−1]`.
    #[inline]
    pub fn phi_d_index(&self, phi_d_rad: f64) -> usize {
        let mut phi = phi_d_rad;
        if phi < 0.0 {
            phi += PI;
        }
        clamp_index(phi / PI * self.phi_d_res as f64, self.phi_d_res)
    }

    /// The cell containing the given angles (reference reader semantics).
    #[inline]
    pub fn cell_of(&self, angles: CellAngles) -> Cell {
        Cell {
            theta_h_idx: self.theta_h_index(angles.theta_h_rad),
            theta_d_idx: self.theta_d_index(angles.theta_d_rad),
            phi_d_idx: self.phi_d_index(angles.phi_d_rad),
        }
    }

    /// Lower-corner angles of a cell: `θh = (i/n)²·π/2`, `θd = j/n·π/2`, `φd = k/nφ·π`.
    ///
    /// The corners lie exactly on bin boundaries, where floating-point rounding could make the
    /// reference index functions pick the bin below; each angle is therefore nudged up by the few
    /// ulps needed so that `cell_of(cell_angles(c)) == c` holds exactly.
    #[inline]
    pub fn cell_angles(&self, cell: Cell) -> CellAngles {
        let u = cell.theta_h_idx as f64 / self.theta_h_res as f64;
        let mut theta_h_rad = u * u * FRAC_PI_2;
        while cell.theta_h_idx > 0 && self.theta_h_index(theta_h_rad) < cell.theta_h_idx {
            theta_h_rad = theta_h_rad.next_up();
        }
        let mut theta_d_rad = cell.theta_d_idx as f64 / self.theta_d_res as f64 * FRAC_PI_2;
        while self.theta_d_index(theta_d_rad) < cell.theta_d_idx {
            theta_d_rad = theta_d_rad.next_up();
        }
        let mut phi_d_rad = cell.phi_d_idx as f64 / self.phi_d_res as f64 * PI;
        while self.phi_d_index(phi_d_rad) < cell.phi_d_idx {
            phi_d_rad = phi_d_rad.next_up();
        }
        CellAngles {
            theta_h_rad,
            theta_d_rad,
            phi_d_rad,
        }
    }

    /// Continuous (fractional) bin coordinates of the angles, used by trilinear lookup: the value
    /// `x` such that bin `floor(x)` is the reference bin and `x − floor(x)` is the position inside it.
    /// φd is folded into [0, π) first.
    #[inline]
    pub fn continuous_coords(&self, angles: CellAngles) -> [f64; 3] {
        let th = if angles.theta_h_rad <= 0.0 {
            0.0
        } else {
            (angles.theta_h_rad / FRAC_PI_2).sqrt() * self.theta_h_res as f64
        };
        let td = angles.theta_d_rad / FRAC_PI_2 * self.theta_d_res as f64;
        let mut phi = angles.phi_d_rad;
        if phi < 0.0 {
            phi += PI;
        }
        let pd = phi / PI * self.phi_d_res as f64;
        [th, td, pd]
    }
}

impl Default for Grid {
    fn default() -> Self {
        Grid::MERL
    }
}

impl std::fmt::Display for Grid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}×{}×{}",
            self.theta_h_res, self.theta_d_res, self.phi_d_res
        )
    }
}

#[inline]
fn clamp_index(x: f64, n: usize) -> usize {
    if x.is_nan() || x <= 0.0 {
        return 0;
    }
    let i = x.floor();
    if i >= (n - 1) as f64 {
        n - 1
    } else {
        i as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merl_cell_count() {
        assert_eq!(Grid::MERL.cell_count(), 1_458_000);
        assert_eq!(MERL_CELL_COUNT, 1_458_000);
    }

    #[test]
    fn flat_index_round_trip() {
        for g in [Grid::MERL, Grid::COARSE, Grid::new(3, 5, 7).expect("grid")] {
            for flat in (0..g.cell_count()).step_by(997) {
                assert_eq!(g.flat_index(g.cell(flat)), flat);
            }
        }
    }

    #[test]
    fn cell_angles_map_back_to_the_cell() {
        for g in [Grid::MERL, Grid::COARSE] {
            for flat in 0..g.cell_count() {
                let c = g.cell(flat);
                assert_eq!(g.cell_of(g.cell_angles(c)), c, "cell {c:?}");
            }
        }
    }

    #[test]
    fn reference_reader_indices() {
        let g = Grid::MERL;
        // θh = 0 → bin 0; negative → bin 0; θh = π/2 → clamped to 89.
        assert_eq!(g.theta_h_index(0.0), 0);
        assert_eq!(g.theta_h_index(-0.1), 0);
        assert_eq!(g.theta_h_index(FRAC_PI_2), 89);
        // sqrt spacing: θh = (10/90)²·π/2 + ε lands in bin 10.
        assert_eq!(
            g.theta_h_index((10.0f64 / 90.0).powi(2) * FRAC_PI_2 + 1e-12),
            10
        );
        assert_eq!(g.theta_d_index(FRAC_PI_2), 89);
        assert_eq!(g.theta_d_index(0.5 * FRAC_PI_2), 45);
        // φd fold: −π/2 → π/2 → bin 90.
        assert_eq!(g.phi_d_index(-FRAC_PI_2), 90);
        assert_eq!(g.phi_d_index(PI), 179);
        assert_eq!(g.phi_d_index(0.0), 0);
    }
}
