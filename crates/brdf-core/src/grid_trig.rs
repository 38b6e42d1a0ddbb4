//! Per-grid trigonometric tables of the lower-corner cell angles, cached per [`Grid`].
//!
//! Tabulation evaluates a source at every cell of a grid; computing `sin`/`cos` of the three cell
//! angles per cell would dominate the cost, so the per-axis values are computed once per grid (from
//! exactly the angles [`Grid::cell_angles`] returns) and shared. The canonical direction pair of a
//! cell (φh = 0) then has a closed form, used by the horizon test and the analytic sources:
//!
//! - `d  = (sinθd·cosφd, sinθd·sinφd, cosθd)` (difference vector),
//! - `wi = R_y(θh)·d = (sinθd·cosφd·cosθh + cosθd·sinθh, sinθd·sinφd, cosθd·cosθh − sinθd·cosφd·sinθh)`,
//! - `h  = (sinθh, 0, cosθh)`, `wo = 2·cosθd·h − wi`,
//!
//! which is what [`crate::coords::dirs_from_angles`] computes with rotations.

use crate::merl::{Cell, Grid};
use glam::DVec3;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// Sines and cosines of the lower-corner angles of every bin of a grid (f64 and f32 copies).
#[derive(Debug)]
pub struct GridTrig {
    /// The grid.
    pub grid: Grid,
    /// `(sin θh, cos θh)` per θh bin.
    pub theta_h: Vec<(f64, f64)>,
    /// `(sin θd, cos θd)` per θd bin.
    pub theta_d: Vec<(f64, f64)>,
    /// `(sin φd, cos φd)` per φd bin.
    pub phi_d: Vec<(f64, f64)>,
    /// `[sin θh, cos θh]` per θh bin, f32 (network inputs).
    pub theta_h_f32: Vec<[f32; 2]>,
    /// `[sinθd·cosφd, sinθd·sinφd, cosθd]` per `θd_idx·nφ + φd_idx`, computed in f64, stored f32.
    pub diff_f32: Vec<[f32; 3]>,
    strict_mask: OnceLock<Vec<bool>>,
}

impl GridTrig {
    fn new(grid: Grid) -> GridTrig {
        let th = (0..grid.theta_h_res)
            .map(|i| {
                grid.cell_angles(Cell {
                    theta_h_idx: i,
                    theta_d_idx: 0,
                    phi_d_idx: 0,
                })
                .theta_h_rad
                .sin_cos()
            })
            .collect();
        let td = (0..grid.theta_d_res)
            .map(|j| {
                grid.cell_angles(Cell {
                    theta_h_idx: 0,
                    theta_d_idx: j,
                    phi_d_idx: 0,
                })
                .theta_d_rad
                .sin_cos()
            })
            .collect();
        let pd = (0..grid.phi_d_res)
            .map(|k| {
                grid.cell_angles(Cell {
                    theta_h_idx: 0,
                    theta_d_idx: 0,
                    phi_d_idx: k,
                })
                .phi_d_rad
                .sin_cos()
            })
            .collect();
        let theta_h: Vec<(f64, f64)> = th;
        let theta_d: Vec<(f64, f64)> = td;
        let phi_d: Vec<(f64, f64)> = pd;
        let theta_h_f32 = theta_h
            .iter()
            .map(|(s, c)| [*s as f32, *c as f32])
            .collect();
        let mut diff_f32 = Vec::with_capacity(grid.theta_d_res * grid.phi_d_res);
        for (sd, cd) in &theta_d {
            for (sp, cp) in &phi_d {
                diff_f32.push([(sd * cp) as f32, (sd * sp) as f32, *cd as f32]);
            }
        }
        GridTrig {
            grid,
            theta_h,
            theta_d,
            phi_d,
            theta_h_f32,
            diff_f32,
            strict_mask: OnceLock::new(),
        }
    }

    /// The validity mask of the whole grid for `tolerance` (`true` = both canonical directions
    /// above the horizon); the strict mask (tolerance 0) is computed once and cached.
    pub fn mask(&self, tolerance: f64) -> std::borrow::Cow<'_, [bool]> {
        let compute = |t: f64| -> Vec<bool> {
            CellRange::new(self.grid, 0..self.grid.cell_count())
                .map(|c| self.above_horizon(c, t))
                .collect()
        };
        if tolerance == 0.0 {
            std::borrow::Cow::Borrowed(self.strict_mask.get_or_init(|| compute(0.0)))
        } else {
            std::borrow::Cow::Owned(compute(tolerance))
        }
    }

    /// `(wi.z, wo.z)` of the canonical pair of a cell.
    #[inline]
    pub fn horizon_z(&self, cell: Cell) -> (f64, f64) {
        let (sh, ch) = self.theta_h[cell.theta_h_idx];
        let (sd, cd) = self.theta_d[cell.theta_d_idx];
        let (_, cp) = self.phi_d[cell.phi_d_idx];
        let a = cd * ch;
        let b = sd * cp * sh;
        (a - b, a + b)
    }

    /// Whether both canonical directions of a cell are above the horizon within `tolerance`.
    #[inline]
    pub fn above_horizon(&self, cell: Cell, tolerance: f64) -> bool {
        let (zi, zo) = self.horizon_z(cell);
        zi >= -tolerance && zo >= -tolerance
    }

    /// The canonical local-frame pair `(wi_local, wo_local)` of a cell (φh = 0).
    #[inline]
    pub fn canonical_dirs(&self, cell: Cell) -> (DVec3, DVec3) {
        let (sh, ch) = self.theta_h[cell.theta_h_idx];
        let (sd, cd) = self.theta_d[cell.theta_d_idx];
        let (sp, cp) = self.phi_d[cell.phi_d_idx];
        let dx = sd * cp;
        let wi = DVec3::new(dx * ch + cd * sh, sd * sp, cd * ch - dx * sh);
        let h = DVec3::new(sh, 0.0, ch);
        let wo = 2.0 * cd * h - wi;
        (wi, wo)
    }
}

/// Iterate over the cells of a flat index range in order, without a division per cell.
#[derive(Clone, Debug)]
pub struct CellRange {
    grid: Grid,
    next: Cell,
    remaining: usize,
}

impl CellRange {
    /// The cells `range.start .. range.end` of `grid` (clamped to the grid).
    pub fn new(grid: Grid, range: std::ops::Range<usize>) -> CellRange {
        let end = range.end.min(grid.cell_count());
        let start = range.start.min(end);
        CellRange {
            grid,
            next: grid.cell(start.min(grid.cell_count().saturating_sub(1))),
            remaining: end - start,
        }
    }
}

impl Iterator for CellRange {
    type Item = Cell;
    #[inline]
    fn next(&mut self) -> Option<Cell> {
        if self.remaining == 0 {
            return None;
        }
        self.remaining -= 1;
        let c = self.next;
        let mut n = c;
        n.phi_d_idx += 1;
        if n.phi_d_idx == self.grid.phi_d_res {
            n.phi_d_idx = 0;
            n.theta_d_idx += 1;
            if n.theta_d_idx == self.grid.theta_d_res {
                n.theta_d_idx = 0;
                n.theta_h_idx += 1;
            }
        }
        self.next = n;
        Some(c)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.remaining, Some(self.remaining))
    }
}

impl ExactSizeIterator for CellRange {}

/// The (cached) trigonometric tables of `grid`.
pub fn grid_trig(grid: Grid) -> Arc<GridTrig> {
    static CACHE: OnceLock<Mutex<HashMap<Grid, Arc<GridTrig>>>> = OnceLock::new();
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    let mut map = match cache.lock() {
        Ok(m) => m,
        Err(poisoned) => poisoned.into_inner(),
    };
    if map.len() > 16 {
        map.clear();
    }
    map.entry(grid)
        .or_insert_with(|| Arc::new(GridTrig::new(grid)))
        .clone()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coords::dirs_from_angles;

    #[test]
    fn cell_range_matches_division() {
        let g = Grid::new(3, 5, 7).unwrap();
        for (a, b) in [(0, 105), (4, 60), (33, 34), (100, 105), (50, 50)] {
            let v: Vec<Cell> = CellRange::new(g, a..b).collect();
            let w: Vec<Cell> = (a..b).map(|f| g.cell(f)).collect();
            assert_eq!(v, w);
        }
    }

    #[test]
    fn closed_form_matches_rotations() {
        for g in [Grid::COARSE, Grid::MERL] {
            let t = grid_trig(g);
            for flat in (0..g.cell_count()).step_by(13) {
                let c = g.cell(flat);
                let (wi, wo) = t.canonical_dirs(c);
                let (wi2, wo2) = dirs_from_angles(g.cell_angles(c));
                assert!((wi - wi2).length() < 1e-12, "{c:?} {wi} {wi2}");
                assert!((wo - wo2).length() < 1e-12, "{c:?} {wo} {wo2}");
                let (zi, zo) = t.horizon_z(c);
                assert!((zi - wi.z).abs() < 1e-12 && (zo - wo.z).abs() < 1e-12);
            }
        }
    }
}
