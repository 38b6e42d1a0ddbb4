//! The specularity measure of Malpica et al. §4.1.
//!
//! The *most significant direction* is the stored cell that carries most of a basis' energy: the row
//! of the scaled-PC matrix `Q = U·diag(s)` (first [`NUM_COORDS`] columns) with the largest norm. It is
//! computed on the **full** basis. The specularity of a table is the mean of its R, G, B values
//! (1/sr) at that cell; below [`SPECULARITY_THRESHOLD`] a material is diffuse.
//!
//! Because the direction is one cell, the specularity of a point in coefficient space is exact and
//! cheap: [`specularity_from_coefficients`] evaluates the basis at that single cell (five
//! multiply-adds and an exponential per channel) instead of reconstructing a table.

pub(crate) mod direction;

pub use direction::{MostSignificantDirection, SPECULARITY_THRESHOLD};

use crate::basis::{Basis, Coefficients, NUM_COORDS};
use brdf_core::table::BrdfTable;
use serde::{Deserialize, Serialize};

/// Diffuse or specular.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SpecularityClass {
    /// Below the threshold: the soft basis' domain.
    Diffuse,
    /// At or above the threshold: the full basis' domain.
    Specular,
}

impl std::fmt::Display for SpecularityClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SpecularityClass::Diffuse => "diffuse",
            SpecularityClass::Specular => "specular",
        })
    }
}

/// Class of a specularity value under `threshold`.
pub fn classify(specularity: f64, threshold: f64) -> SpecularityClass {
    if specularity < threshold {
        SpecularityClass::Diffuse
    } else {
        SpecularityClass::Specular
    }
}

/// Why a specularity could not be measured.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SpecularityError {
    /// The table holds no valid sample at the direction.
    #[error("the table has no valid sample at the most significant direction ({0})")]
    InvalidCell(MostSignificantDirection),
}

/// The most significant direction of a basis: the stored row with the largest norm over the first
/// `pcs` scaled PCs (`pcs` is clamped to the basis' K; the paper's measure uses [`NUM_COORDS`]).
pub fn most_significant_direction(basis: &Basis, pcs: usize) -> MostSignificantDirection {
    let pcs = pcs.clamp(1, basis.components());
    let rows = basis.row_count();
    let mut best = (0usize, -1.0f64);
    for r in 0..rows {
        let n2: f64 = (0..pcs).map(|k| (basis.pc(k)[r] as f64).powi(2)).sum();
        if n2 > best.1 {
            best = (r, n2);
        }
    }
    let flat = basis.row_cells().nth(best.0).unwrap_or(0);
    let grid = basis.grid();
    let cell = grid.cell(flat);
    MostSignificantDirection {
        grid,
        flat,
        cell,
        angles: grid.cell_angles(cell),
        row_norm: best.1.max(0.0).sqrt(),
        pcs,
    }
}

/// Specularity of any table: the mean of its RGB values at the direction (the cell of the table's
/// own grid that contains the direction's angles, so other resolutions work too).
pub fn specularity(
    table: &BrdfTable,
    msd: &MostSignificantDirection,
) -> Result<f64, SpecularityError> {
    let g = table.grid();
    let flat = if g == msd.grid {
        msd.flat
    } else {
        g.flat_index(g.cell_of(msd.angles))
    };
    table
        .cell_rgb(flat)
        .map(|rgb| rgb.iter().map(|v| *v as f64).sum::<f64>() / 3.0)
        .ok_or(SpecularityError::InvalidCell(*msd))
}

/// Exact specularity of a point in a basis' coefficient space: the basis' 5-PC reconstruction at
/// the most significant direction (stored in the basis' metadata), without building a table.
/// `None` when the basis has no direction recorded or does not store that cell.
pub fn specularity_from_coefficients(basis: &Basis, coeffs: &Coefficients) -> Option<f64> {
    let msd = basis.meta().most_significant?;
    let v = basis.value_at(msd.flat, coeffs)?;
    Some((v[0] + v[1] + v[2]) / 3.0)
}

/// Specularities of named tables, sorted ascending.
pub fn sorted_specularities(
    tables: &[(&str, &BrdfTable)],
    msd: &MostSignificantDirection,
) -> Vec<(String, f64)> {
    let mut v: Vec<(String, f64)> = tables
        .iter()
        .map(|(n, t)| (n.to_string(), specularity(t, msd).unwrap_or(f64::NAN)))
        .collect();
    v.sort_by(|a, b| a.1.total_cmp(&b.1));
    v
}

const _: () = assert!(NUM_COORDS == 5);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::{Basis, BasisKind, BasisParams};
    use crate::testutil::{Lobe, as_refs, synthetic_set};
    use brdf_core::merl::Grid;
    use brdf_core::merl::{Cell, CellAngles};
    use brdf_core::{table::TabulateOptions, table::tabulate};

    #[test]
    fn direction_and_measure_separate_diffuse_from_specular() {
        let tables = synthetic_set(24, Grid::COARSE, 31);
        // The two bases as training fits them: the full one on all materials, the soft one on
        // those whose specularity at the full basis' most significant direction is below 0.4.
        let fit = |kind: BasisKind, set: &[(&str, &BrdfTable)]| -> Basis {
            BasisParams::new(kind)
                .components(6)
                .check()
                .unwrap()
                .fit(set)
                .unwrap()
        };
        let mut full = fit(BasisKind::Full, &as_refs(&tables));
        let msd = most_significant_direction(&full, NUM_COORDS);
        // As training does: the bases record the direction, so they measure specularity alone.
        full.set_specularity_reference(msd, SPECULARITY_THRESHOLD);
        // The lobes differ most at the specular peak: the direction lies at small θh.
        assert!(msd.angles.theta_h_rad < 0.2, "{msd}");
        let spec = sorted_specularities(&as_refs(&tables), &msd);
        // Our diffuse materials (every third) have no lobe: they must be the lowest values, and below
        // the strong lobes by a wide margin.
        let diffuse: Vec<f64> = tables
            .iter()
            .step_by(3)
            .map(|(_, t)| specularity(t, &msd).unwrap())
            .collect();
        let max_diffuse = diffuse.iter().cloned().fold(0.0, f64::max);
        let n_above = spec.iter().filter(|(_, s)| *s > max_diffuse).count();
        assert_eq!(n_above, tables.len() - diffuse.len(), "{spec:?}");
        let soft_set: Vec<(&str, &BrdfTable)> = as_refs(&tables)
            .into_iter()
            .filter(|(_, t)| specularity(t, &msd).unwrap() < SPECULARITY_THRESHOLD)
            .collect();
        assert!(
            soft_set.len() >= diffuse.len(),
            "{} soft members",
            soft_set.len()
        );
        let mut soft = fit(BasisKind::Soft, &soft_set);
        soft.set_specularity_reference(msd, SPECULARITY_THRESHOLD);
        // Exact specularity from coefficients = specularity of the reconstructed table.
        for (_, t) in &tables[..6] {
            for b in [&full, &soft] {
                let c = b.project(t).unwrap();
                let exact = specularity_from_coefficients(b, &c).unwrap();
                let via_table = specularity(&b.reconstruct(&c), &msd).unwrap();
                assert!(
                    (exact - via_table).abs() < 1e-5 * (1.0 + via_table),
                    "{exact} vs {via_table}"
                );
            }
        }
    }

    /// A direction found on the coarse grid, measured on finer grids: the value is the source
    /// material at the lower corner of the finer grid's cell that holds the direction, with that
    /// cell found here from MERL's index formulas (θh index = ⌊√(θh/90°)·n⌋, θd and φd linear),
    /// and the analytic lobe evaluated there, not read from a table. Cells away from cell 0 (which
    /// is cell 0 on every grid): on the 60×60×120 grid the corners coincide with the coarse ones,
    /// on 45×45×90 they do not.
    #[test]
    fn specularity_works_on_other_grids() {
        use brdf_core::table::IsotropicBrdf;
        let lobe = Lobe {
            diffuse: [0.2, 0.25, 0.3],
            spec: [0.3; 3],
            exponent: 50.0,
        };
        let coarse = tabulate(&lobe, Grid::COARSE, TabulateOptions::default());
        let lobe_mean = |a: CellAngles| {
            let v = lobe.eval_angles(a);
            v.iter().map(|x| *x as f64).sum::<f64>() / 3.0
        };
        for cell in [
            Cell {
                theta_h_idx: 3,
                theta_d_idx: 10,
                phi_d_idx: 30,
            },
            Cell {
                theta_h_idx: 7,
                theta_d_idx: 25,
                phi_d_idx: 59,
            },
        ] {
            let g0 = Grid::COARSE;
            let msd = MostSignificantDirection {
                grid: g0,
                flat: g0.flat_index(cell),
                cell,
                angles: g0.cell_angles(cell),
                row_norm: 1.0,
                pcs: 5,
            };
            let want0 = lobe_mean(msd.angles);
            let a = specularity(&coarse, &msd).unwrap();
            assert!((a - want0).abs() < 1e-6 * want0, "{a} vs {want0}");
            for (n_h, n_d, n_p) in [(60, 60, 120), (45, 45, 90)] {
                let g = Grid::new(n_h, n_d, n_p).unwrap();
                let fine = tabulate(&lobe, g, TabulateOptions::default());
                // The cell holding msd.angles, by the index formulas (a little slack upward so an
                // exact shared corner lands in the cell it starts).
                let ang = msd.angles;
                let ih = ((ang.theta_h_rad / std::f64::consts::FRAC_PI_2).sqrt() * n_h as f64
                    + 1e-9)
                    .floor() as usize;
                let id = (ang.theta_d_rad / std::f64::consts::FRAC_PI_2 * n_d as f64 + 1e-9).floor()
                    as usize;
                let ip =
                    (ang.phi_d_rad / std::f64::consts::PI * n_p as f64 + 1e-9).floor() as usize;
                let corner = CellAngles {
                    theta_h_rad: (ih as f64 / n_h as f64).powi(2) * std::f64::consts::FRAC_PI_2,
                    theta_d_rad: id as f64 / n_d as f64 * std::f64::consts::FRAC_PI_2,
                    phi_d_rad: ip as f64 / n_p as f64 * std::f64::consts::PI,
                };
                let want = lobe_mean(corner);
                let b = specularity(&fine, &msd).unwrap();
                assert!(
                    (b - want).abs() < 1e-5 * want,
                    "{g}: {b} vs the lobe at cell ({ih}, {id}, {ip}): {want}"
                );
                if n_h == 60 {
                    assert!(
                        (b - want0).abs() < 1e-5 * want0,
                        "shared corner: {b} vs {want0}"
                    );
                }
            }
        }
        assert_eq!(
            classify(0.39, SPECULARITY_THRESHOLD),
            SpecularityClass::Diffuse
        );
        assert_eq!(
            classify(0.4, SPECULARITY_THRESHOLD),
            SpecularityClass::Specular
        );
        // An invalid cell at the direction is an error, not a value.
        let cell = Grid::COARSE.cell(4321);
        let msd = MostSignificantDirection {
            grid: Grid::COARSE,
            flat: 4321,
            cell,
            angles: Grid::COARSE.cell_angles(cell),
            row_norm: 1.0,
            pcs: 5,
        };
        let mut t = coarse.clone();
        assert!(specularity(&t, &msd).is_ok());
        t.set_cell(4321, None);
        assert!(specularity(&t, &msd).is_err());
    }
}
