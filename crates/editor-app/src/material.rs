//! Where materials come from: the 100 MERL reference materials (tabulated from their neural BRDFs
//! by brdf-core, cached in memory), MERL `.binary` files, and built-in analytic materials (always
//! available, also without the reference data). Loading runs on a [`crate::jobs::Job`].

use crate::jobs::Progress;
use crate::state::MaterialSource;
use anyhow::{Context as _, anyhow};
use brdf_core::{
    merl::CellAngles, merl::Grid, table::BrdfTable, table::IsotropicBrdf, table::TabulateOptions,
    table::tabulate,
};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

/// A Lambert + normalised Blinn–Phong-in-θh material: `f = kd/π + ks·(n+2)/(2π)·cosⁿθh`.
/// Reciprocal, non-negative, isotropic; energy-conserving for `kd + ks ≤ 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalyticMaterial {
    /// Diffuse albedo, RGB.
    pub kd: [f32; 3],
    /// Specular weight.
    pub ks: f32,
    /// Lobe exponent.
    pub exponent: f32,
}

impl IsotropicBrdf for AnalyticMaterial {
    fn eval_angles(&self, angles: CellAngles) -> [f32; 3] {
        let c = angles.theta_h_rad.cos().max(0.0) as f32;
        let spec =
            self.ks * (self.exponent + 2.0) / (2.0 * std::f32::consts::PI) * c.powf(self.exponent);
        let inv_pi = std::f32::consts::FRAC_1_PI;
        [
            self.kd[0] * inv_pi + spec,
            self.kd[1] * inv_pi + spec,
            self.kd[2] * inv_pi + spec,
        ]
    }
}

/// The built-in analytic materials, by name.
pub fn analytic_materials() -> Vec<(&'static str, AnalyticMaterial)> {
    vec![
        (
            "red plastic",
            AnalyticMaterial {
                kd: [0.45, 0.06, 0.05],
                ks: 0.15,
                exponent: 200.0,
            },
        ),
        (
            "grey matte",
            AnalyticMaterial {
                kd: [0.5, 0.5, 0.5],
                ks: 0.0,
                exponent: 1.0,
            },
        ),
        (
            "blue satin",
            AnalyticMaterial {
                kd: [0.05, 0.12, 0.4],
                ks: 0.3,
                exponent: 30.0,
            },
        ),
    ]
}

/// Tabulate an analytic material (strict horizon mask).
pub fn tabulate_analytic(m: &AnalyticMaterial, grid: Grid) -> BrdfTable {
    tabulate(m, grid, TabulateOptions::default())
}

/// A loaded material.
#[derive(Clone, Debug)]
pub struct LoadedMaterial {
    /// Where it came from.
    pub source: MaterialSource,
    /// The table.
    pub table: Arc<BrdfTable>,
}

/// Loads materials and keeps reference tabulations in memory (they take a while on 2 cores).
#[derive(Clone, Default)]
pub struct MaterialLibrary {
    cache: Arc<Mutex<HashMap<MaterialSource, Arc<BrdfTable>>>>,
    grid: Option<Grid>,
}

impl MaterialLibrary {
    /// A library tabulating on `grid` (default: the MERL grid).
    pub fn new(grid: Option<Grid>) -> MaterialLibrary {
        MaterialLibrary {
            cache: Arc::default(),
            grid,
        }
    }

    /// The tabulation grid.
    pub fn grid(&self) -> Grid {
        self.grid.unwrap_or(Grid::MERL)
    }

    /// Names of the reference materials, or why they are unavailable.
    pub fn reference_names(&self) -> anyhow::Result<Vec<String>> {
        reference::names()
    }

    /// Whether `source` is cached.
    pub fn is_cached(&self, source: &MaterialSource) -> bool {
        self.cache
            .lock()
            .map(|c| c.contains_key(source))
            .unwrap_or(false)
    }

    /// Load (or fetch from the cache) a material. Runs on a worker thread.
    pub fn load(
        &self,
        source: &MaterialSource,
        progress: &Progress,
    ) -> anyhow::Result<LoadedMaterial> {
        if let Some(t) = self.cache.lock().ok().and_then(|c| c.get(source).cloned()) {
            return Ok(LoadedMaterial {
                source: source.clone(),
                table: t,
            });
        }
        let table = match source {
            MaterialSource::Analytic(name) => {
                let (_, m) = analytic_materials()
                    .into_iter()
                    .find(|(n, _)| n == name)
                    .ok_or_else(|| anyhow!("no built-in analytic material named {name:?}"))?;
                progress.set(0.3);
                tabulate_analytic(&m, self.grid())
            }
            MaterialSource::Reference(name) => reference::tabulate(name, self.grid(), progress)?,
            MaterialSource::File(path) => {
                reference::read_merl(path).with_context(|| format!("opening {}", path.display()))?
            }
        };
        let table = Arc::new(table);
        if !matches!(source, MaterialSource::File(_))
            && let Ok(mut c) = self.cache.lock()
        {
            c.insert(source.clone(), table.clone());
        }
        Ok(LoadedMaterial {
            source: source.clone(),
            table,
        })
    }
}

/// Reference materials and MERL files through brdf-core.
mod reference {
    use super::*;
    use brdf_core::nbrdf::NbrdfSet;
    use std::sync::OnceLock;

    /// The neural BRDF set, parsed once per process.
    fn set() -> anyhow::Result<&'static NbrdfSet> {
        static SET: OnceLock<Result<NbrdfSet, String>> = OnceLock::new();
        SET.get_or_init(|| NbrdfSet::load_default().map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| anyhow!("reference materials unavailable: {e}"))
    }

    /// The 100 names, sorted.
    pub fn names() -> anyhow::Result<Vec<String>> {
        Ok(set()?.names().into_iter().map(str::to_string).collect())
    }

    /// Tabulate one reference material from its neural BRDF (strict horizon mask).
    pub fn tabulate(name: &str, grid: Grid, progress: &Progress) -> anyhow::Result<BrdfTable> {
        let set = set()?;
        let net = set
            .get(name)
            .ok_or_else(|| anyhow!("no reference material named {name:?}"))?;
        progress.set(0.05);
        Ok(brdf_core::table::tabulate(
            net,
            grid,
            TabulateOptions::default(),
        ))
    }

    /// Read a MERL file (typed errors from brdf-core name the file and the problem).
    pub fn read_merl(path: &std::path::Path) -> anyhow::Result<BrdfTable> {
        Ok(brdf_core::io::read_merl(path)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brdf_core::bxdf::Bxdf;
    use glam::DVec3;

    #[test]
    fn analytic_material_is_reciprocal_and_matches_its_formula() {
        let m = analytic_materials()[0].1;
        let t = tabulate_analytic(&m, Grid::COARSE);
        let wi = DVec3::new(0.3, 0.1, 0.95).normalize();
        let wo = DVec3::new(-0.2, -0.3, 0.9).normalize();
        let a = t.eval(wo, wi);
        let b = t.eval(wi, wo);
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() <= 1e-6 * a[c].max(1.0), "{a:?} {b:?}");
        }
        // Normal incidence and exit: θh = 0, cell 0 holds kd/π + ks(n+2)/2π exactly.
        let f0 = t.cell_rgb(0).expect("valid");
        let expect = m.kd[0] / std::f32::consts::PI
            + m.ks * (m.exponent + 2.0) / (2.0 * std::f32::consts::PI);
        assert!((f0[0] - expect).abs() < 1e-4 * expect, "{f0:?} vs {expect}");
    }

    #[test]
    fn library_caches_and_reports_unknown_names() {
        let lib = MaterialLibrary::new(Some(Grid::new(8, 8, 16).expect("grid")));
        let src = MaterialSource::Analytic("grey matte".into());
        let p = Progress::default();
        let a = lib.load(&src, &p).expect("load");
        assert!(lib.is_cached(&src));
        let b = lib.load(&src, &p).expect("load again");
        assert!(Arc::ptr_eq(&a.table, &b.table));
        let err = lib
            .load(&MaterialSource::Analytic("no such".into()), &p)
            .expect_err("unknown");
        assert!(err.to_string().contains("no such"));
    }
}
