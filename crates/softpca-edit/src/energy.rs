//! Energy conservation of produced tables: directional albedo
//! `ρ(ωi) = ∫ f(ωi, ωo)·cos θo dωo` per channel at a set of incident angles, and the uniform
//! scale that brings an energy-gaining table back to `ρ ≤ 1`.
//!
//! The integral is taken over the half vector, in the table's own θh parametrisation so that sharp
//! highlights (which live in the first few √-spaced θh bins) are resolved: with
//! `ωo = 2(ωi·h)h − ωi`, `dωo = 4(ωi·h) dωh`, and `θh = u²·π/2` sampled at bin midpoints of `u`,
//! `dωh = sin θh · π u du dφh`. The samples for a grid and a set of incident angles are
//! precomputed once as (cell, weight) lists (duplicates merged), so one check is a weighted sum over
//! the table — tens of microseconds on the coarse grid, well under a millisecond on the MERL grid.
//! The BRDF is read with nearest-cell lookup, as a renderer using the table reads it.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use brdf_core::coords::{dir_from_spherical, half_diff_from_dirs};
use brdf_core::{merl::Grid, table::BrdfTable};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};

/// Incident polar angles (degrees) checked by default.
pub const DEFAULT_INCIDENT_DEG: [f64; 9] = [0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 80.0];

/// Precomputed quadrature of the directional albedo on one grid.
#[derive(Clone, Debug)]
pub struct AlbedoQuadrature {
    grid: Grid,
    incident_deg: Vec<f64>,
    /// The distinct cells the samples read, sorted.
    cells: Vec<u32>,
    /// Per incident angle: (index into `cells`, weight) with weights summing to the
    /// hemisphere's projected solid angle reached through valid directions.
    samples: Vec<Vec<(u32, f64)>>,
}

/// Albedo of one table at the quadrature's incident angles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AlbedoReport {
    /// Incident polar angles, degrees.
    pub incident_deg: Vec<f64>,
    /// `[angle][channel]` directional albedo.
    pub albedo: Vec<[f64; 3]>,
}

impl AlbedoReport {
    /// Largest albedo over angles and channels.
    pub fn max(&self) -> f64 {
        self.albedo
            .iter()
            .flat_map(|a| a.iter().copied())
            .fold(0.0, f64::max)
    }

    /// Mean RGB albedo over the angles (a colour summary of the material).
    pub fn mean_rgb(&self) -> [f64; 3] {
        let n = self.albedo.len().max(1) as f64;
        let mut m = [0.0; 3];
        for a in &self.albedo {
            for c in 0..3 {
                m[c] += a[c] / n;
            }
        }
        m
    }
}

impl AlbedoQuadrature {
    /// Quadrature for `grid` at the given incident angles (degrees, in [0, 90)), with
    /// `u_steps` samples of `u = √(θh/(π/2))` and `phi_steps` of φh over [0, π] (the other half
    /// follows by the mirror symmetry of an isotropic BRDF about the plane of incidence).
    pub fn new(grid: Grid, incident_deg: &[f64], u_steps: usize, phi_steps: usize) -> Self {
        let u_steps = u_steps.max(4);
        let phi_steps = phi_steps.max(4);
        let du = 1.0 / u_steps as f64;
        let dphi = PI / phi_steps as f64;
        let samples = incident_deg
            .iter()
            .map(|&deg| {
                let theta_i = deg.to_radians().clamp(0.0, FRAC_PI_2 - 1e-6);
                let wi = dir_from_spherical(theta_i, 0.0);
                let mut acc = std::collections::HashMap::<u32, f64>::new();
                for iu in 0..u_steps {
                    let u = (iu as f64 + 0.5) * du;
                    let theta_h = u * u * FRAC_PI_2;
                    let jac = theta_h.sin() * PI * u * du * dphi * 2.0; // ×2: φh ∈ [π, 2π) mirrored
                    for ip in 0..phi_steps {
                        let phi_h = (ip as f64 + 0.5) * dphi;
                        let h = dir_from_spherical(theta_h, phi_h);
                        let wi_h = wi.dot(h);
                        if wi_h <= 0.0 {
                            continue;
                        }
                        let wo = 2.0 * wi_h * h - wi;
                        if wo.z <= 0.0 {
                            continue;
                        }
                        let Some(hd) = half_diff_from_dirs(wi, wo) else {
                            continue;
                        };
                        let flat = grid.flat_index(grid.cell_of(hd.isotropic())) as u32;
                        *acc.entry(flat).or_insert(0.0) += wo.z * 4.0 * wi_h * jac;
                    }
                }
                let mut v: Vec<(u32, f64)> = acc.into_iter().collect();
                v.sort_unstable_by_key(|p| p.0);
                v
            })
            .collect();
        let samples: Vec<Vec<(u32, f64)>> = samples;
        let mut cells: Vec<u32> = samples.iter().flatten().map(|p| p.0).collect();
        cells.sort_unstable();
        cells.dedup();
        let samples = samples
            .into_iter()
            .map(|s| {
                s.into_iter()
                    .map(|(f, w)| (cells.partition_point(|&c| c < f) as u32, w))
                    .collect()
            })
            .collect();
        AlbedoQuadrature {
            grid,
            incident_deg: incident_deg.to_vec(),
            cells,
            samples,
        }
    }

    /// The default quadrature for a grid: [`DEFAULT_INCIDENT_DEG`], 2 samples per θh bin and
    /// 2 per φd bin over φh ∈ [0, π].
    pub fn for_grid(grid: Grid) -> Self {
        Self::new(
            grid,
            &DEFAULT_INCIDENT_DEG,
            2 * grid.theta_h_res,
            2 * grid.phi_d_res,
        )
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// Albedo of `table` (must be on this quadrature's grid; otherwise `None`). Invalid cells
    /// count as 0.
    pub fn albedo(&self, table: &BrdfTable) -> Option<AlbedoReport> {
        if table.grid() != self.grid {
            return None;
        }
        let ch = [table.channel(0), table.channel(1), table.channel(2)];
        let values: Vec<[f32; 3]> = self
            .cells
            .iter()
            .map(|&f| {
                let f = f as usize;
                [ch[0][f], ch[1][f], ch[2][f]]
            })
            .collect();
        Some(self.albedo_of_cells(&values))
    }

    /// The distinct cells the quadrature reads (sorted): the cells whose values
    /// [`AlbedoQuadrature::albedo_of_cells`] takes.
    pub fn cells(&self) -> &[u32] {
        &self.cells
    }

    /// Albedo from the BRDF's values at [`AlbedoQuadrature::cells`] (same order; RGB in 1/sr,
    /// negative = invalid): for tables that are never built, such as an edit evaluated on the
    /// GPU. The same sum as [`AlbedoQuadrature::albedo`].
    ///
    /// # Panics
    /// If `values` is not as long as [`AlbedoQuadrature::cells`].
    pub fn albedo_of_cells(&self, values: &[[f32; 3]]) -> AlbedoReport {
        assert_eq!(
            values.len(),
            self.cells.len(),
            "one value per quadrature cell"
        );
        let albedo = self
            .samples
            .iter()
            .map(|s| angle_sum(s, |i| values[i]))
            .collect();
        AlbedoReport {
            incident_deg: self.incident_deg.clone(),
            albedo,
        }
    }

    /// As [`AlbedoQuadrature::albedo_of_cells`] with the values one slice per channel (the same
    /// sums, the same bits), the angles summed in parallel.
    ///
    /// # Panics
    /// If a channel is not as long as [`AlbedoQuadrature::cells`].
    pub fn albedo_of_channels(&self, channels: [&[f32]; 3]) -> AlbedoReport {
        use rayon::prelude::*;
        assert!(
            channels.iter().all(|c| c.len() == self.cells.len()),
            "one value per quadrature cell"
        );
        let albedo = self
            .samples
            .par_iter()
            .map(|s| angle_sum(s, |i| [channels[0][i], channels[1][i], channels[2][i]]))
            .collect();
        AlbedoReport {
            incident_deg: self.incident_deg.clone(),
            albedo,
        }
    }
}

/// `Σ w·v(i)` per channel over one angle's samples, positive values only (invalid cells are
/// negative).
fn angle_sum(samples: &[(u32, f64)], value: impl Fn(usize) -> [f32; 3]) -> [f64; 3] {
    let mut a = [0.0f64; 3];
    for &(i, w) in samples {
        let v = value(i as usize);
        for c in 0..3 {
            if v[c] > 0.0 {
                a[c] += w * v[c] as f64;
            }
        }
    }
    a
}

/// What [`enforce_energy`] did.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnergyFix {
    /// Largest albedo before.
    pub max_albedo_before: f64,
    /// Uniform scale applied to all channels (1 = untouched).
    pub scale: f64,
}

/// Scale `table` uniformly (all channels by the same factor, so hue is kept) so that its largest
/// directional albedo is at most `limit`. Invalid cells stay invalid.
pub fn enforce_energy(table: &mut BrdfTable, q: &AlbedoQuadrature, limit: f64) -> EnergyFix {
    let fix = energy_fix(q.albedo(table).as_ref(), limit);
    if fix.scale != 1.0 {
        scale_table(table, fix.scale as f32);
    }
    fix
}

/// The uniform scale [`enforce_energy`] applies for an albedo report (`None`: nothing to check):
/// 1 when the largest albedo is within `limit` (or not finite), else just below `limit / max`.
pub fn energy_fix(report: Option<&AlbedoReport>, limit: f64) -> EnergyFix {
    let Some(report) = report else {
        return EnergyFix {
            max_albedo_before: f64::NAN,
            scale: 1.0,
        };
    };
    let max = report.max();
    if max <= limit || !max.is_finite() {
        return EnergyFix {
            max_albedo_before: max,
            scale: 1.0,
        };
    }
    EnergyFix {
        max_albedo_before: max,
        scale: limit / max * (1.0 - 1e-6),
    }
}

/// Multiply every valid value by `s` (≥ 0), keeping −1 on invalid cells.
pub fn scale_table(table: &mut BrdfTable, s: f32) {
    let grid = table.grid();
    let n = table.cell_count();
    let mut values = std::mem::replace(table, BrdfTable::invalid(grid)).into_values();
    for i in 0..n {
        if values[i] >= 0.0 {
            values[i] *= s;
            values[n + i] *= s;
            values[2 * n + i] *= s;
        }
    }
    *table =
        BrdfTable::from_channel_major(grid, values).unwrap_or_else(|_| BrdfTable::invalid(grid));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-channel sums are the interleaved ones, bit for bit (invalid cells skipped).
    #[test]
    fn channel_sums_are_the_cell_sums() {
        let q = AlbedoQuadrature::for_grid(Grid::COARSE);
        let n = q.cells().len();
        let values: Vec<[f32; 3]> = (0..n)
            .map(|i| {
                let v = ((i * 2654435761) % 1000) as f32 / 500.0 - 0.2;
                [v, 0.5 * v, if i % 7 == 0 { -1.0 } else { v * v }]
            })
            .collect();
        let ch: [Vec<f32>; 3] = std::array::from_fn(|c| values.iter().map(|v| v[c]).collect());
        let a = q.albedo_of_cells(&values);
        let b = q.albedo_of_channels([&ch[0], &ch[1], &ch[2]]);
        assert_eq!(a, b);
        assert!(a.max() > 0.0);
    }

    #[test]
    fn lambertian_albedo_is_its_rho() {
        let g = Grid::COARSE;
        let q = AlbedoQuadrature::for_grid(g);
        for rho in [0.25f32, 0.8] {
            let t = BrdfTable::constant(g, [rho / PI as f32, 0.5 * rho / PI as f32, 0.0], None);
            let r = q.albedo(&t).unwrap();
            for a in &r.albedo {
                assert!((a[0] - rho as f64).abs() < 0.01 * rho as f64, "{a:?}");
                assert!((a[1] - 0.5 * rho as f64).abs() < 0.01 * rho as f64);
                assert_eq!(a[2], 0.0);
            }
        }
    }

    #[test]
    fn sharp_specular_lobe_is_resolved() {
        // All energy in θh-bin 0 (θh < (1/30)²·π/2 ≈ 0.1°): a mirror-like lobe. Its albedo at
        // normal incidence is value × ∫_{bin 0} cos θo dωo ≈ value × 4·π·θmax² (small angles),
        // with θo = 2θh — check the quadrature against that closed form.
        let g = Grid::COARSE;
        let mut t = BrdfTable::constant(g, [0.0; 3], None);
        for flat in 0..g.cell_count() {
            if g.cell(flat).theta_h_idx == 0 {
                t.set_cell(flat, Some([1000.0; 3]));
            }
        }
        let q = AlbedoQuadrature::new(g, &[0.0], 4 * g.theta_h_res, 64);
        let got = q.albedo(&t).unwrap().albedo[0][0];
        let theta_max = (1.0 / 30.0f64).powi(2) * FRAC_PI_2;
        // ∫ over h with θh < θmax of cos θo · 4 cos θh dωh, θo = 2θh at normal incidence.
        let want = 1000.0 * 4.0 * PI * theta_max * theta_max;
        assert!((got - want).abs() < 0.05 * want, "{got} vs {want}");
    }

    #[test]
    fn enforce_energy_scales_uniformly() {
        let g = Grid::COARSE;
        let q = AlbedoQuadrature::for_grid(g);
        let mut t = BrdfTable::constant(
            g,
            [1.5 / PI as f32, 0.75 / PI as f32, 0.3 / PI as f32],
            Some(0.0),
        );
        let before = t.clone();
        let fix = enforce_energy(&mut t, &q, 1.0);
        assert!(fix.scale < 1.0 && fix.max_albedo_before > 1.0);
        assert!(q.albedo(&t).unwrap().max() <= 1.0);
        // Same factor on every channel and cell; invalid cells untouched.
        for f in (0..g.cell_count()).step_by(37) {
            match (before.cell_rgb(f), t.cell_rgb(f)) {
                (Some(a), Some(b)) => {
                    for c in 0..3 {
                        assert!((b[c] as f64 - a[c] as f64 * fix.scale).abs() < 1e-6);
                    }
                }
                (None, None) => {}
                other => panic!("validity changed: {other:?}"),
            }
        }
        // A table under the limit is left alone.
        let mut dim = BrdfTable::constant(g, [0.1; 3], None);
        assert_eq!(enforce_energy(&mut dim, &q, 1.0).scale, 1.0);
    }
}
