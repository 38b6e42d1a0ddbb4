//! The reference materials: the 100 MERL materials from three sources — the neural nets
//! ([`SourceKind::Nbrdf`]) and the two analytic fits ([`SourceKind::Sgd`], [`SourceKind::Abc`]) —
//! tabulated by name onto any grid.
//!
//! ```no_run
//! use brdf_core::sources::{ReferenceSources, SourceKind};
//! use brdf_core::merl::Grid;
//! let refs = ReferenceSources::load_default().unwrap();
//! let t = refs.tabulate(SourceKind::Nbrdf, "blue-acrylic", Grid::COARSE).unwrap();
//! assert_eq!(t.grid(), Grid::COARSE);
//! // All 100 materials on the full grid (each tabulation runs on all cores).
//! let all = refs.tabulate_all(SourceKind::Nbrdf, Grid::MERL, &|_, _| {}).unwrap();
//! assert_eq!(all.len(), 100);
//! ```

use crate::analytic::{AnalyticError, AnalyticFits};
use crate::merl::Grid;
use crate::nbrdf::{NbrdfError, NbrdfSet};
use crate::table::{BrdfTable, IsotropicBrdf, TabulateOptions, tabulate};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Where a reference material's values come from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SourceKind {
    /// The neural BRDF of Sztrajman et al. (closest to the measurements).
    #[default]
    Nbrdf,
    /// The Shifted Gamma Distribution fit.
    Sgd,
    /// The ABC fit.
    Abc,
}

impl SourceKind {
    /// All kinds.
    pub const ALL: [SourceKind; 3] = [SourceKind::Nbrdf, SourceKind::Sgd, SourceKind::Abc];

    /// Lower-case name (`nbrdf`, `sgd`, `abc`).
    pub fn as_str(&self) -> &'static str {
        match self {
            SourceKind::Nbrdf => "nbrdf",
            SourceKind::Sgd => "sgd",
            SourceKind::Abc => "abc",
        }
    }
}

impl std::fmt::Display for SourceKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for SourceKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "nbrdf" => Ok(SourceKind::Nbrdf),
            "sgd" => Ok(SourceKind::Sgd),
            "abc" => Ok(SourceKind::Abc),
            _ => Err(format!("unknown source {s:?} (expected nbrdf, sgd or abc)")),
        }
    }
}

/// Why a reference material could not be produced.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// Loading the neural nets failed.
    #[error(transparent)]
    Nbrdf(#[from] NbrdfError),
    /// Loading the analytic fits failed.
    #[error(transparent)]
    Analytic(#[from] AnalyticError),
    /// No material of that name.
    #[error("unknown material {name:?} for source {kind}{}", suggest(.suggestions))]
    UnknownMaterial {
        /// The name asked for.
        name: String,
        /// The source.
        kind: SourceKind,
        /// Close names, best first.
        suggestions: Vec<String>,
    },
}

fn suggest(s: &[String]) -> String {
    if s.is_empty() {
        "; run `softpca materials` for the list".to_string()
    } else {
        format!("; did you mean: {}?", s.join(", "))
    }
}

/// Levenshtein distance (for suggestions).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// Up to `max` names close to `name` (edit distance, or containing / contained in it).
pub fn close_names<'a>(
    name: &str,
    names: impl IntoIterator<Item = &'a str>,
    max: usize,
) -> Vec<String> {
    let lower = name.to_ascii_lowercase();
    let mut scored: Vec<(usize, &str)> = names
        .into_iter()
        .filter_map(|n| {
            let d = edit_distance(&lower, n);
            let related = n.contains(&lower)
                || (lower.len() >= 3 && lower.contains(n))
                || lower
                    .split(['-', '_', ' '])
                    .any(|w| w.len() >= 3 && n.contains(w));
            let limit = (lower.len() / 3).max(2);
            (d <= limit || related).then_some((if related { d.min(limit) } else { d }, n))
        })
        .collect();
    scored.sort();
    scored
        .into_iter()
        .take(max)
        .map(|(_, n)| n.to_string())
        .collect()
}

/// The three reference sources of the 100 MERL materials.
#[derive(Clone, Debug)]
pub struct ReferenceSources {
    nbrdf: NbrdfSet,
    fits: AnalyticFits,
}

impl ReferenceSources {
    /// Load both files from a data folder.
    pub fn load(data_dir: &Path) -> Result<ReferenceSources, SourceError> {
        Ok(ReferenceSources {
            nbrdf: NbrdfSet::load(data_dir.join(crate::data::NBRDF_JSON))?,
            fits: AnalyticFits::load(data_dir.join(crate::data::ANALYTIC_FITS_JSON))?,
        })
    }

    /// Load from [`crate::data::data_dir`].
    pub fn load_default() -> Result<ReferenceSources, SourceError> {
        let dir = crate::data::data_dir().map_err(NbrdfError::from)?;
        ReferenceSources::load(&dir)
    }

    /// The neural nets.
    pub fn nbrdf(&self) -> &NbrdfSet {
        &self.nbrdf
    }

    /// The analytic fits.
    pub fn analytic(&self) -> &AnalyticFits {
        &self.fits
    }

    /// The 100 material names (sorted, those of the neural nets).
    pub fn names(&self) -> Vec<&str> {
        self.nbrdf.names()
    }

    /// The evaluator of a material from a source.
    pub fn source(&self, kind: SourceKind, name: &str) -> Result<&dyn IsotropicBrdf, SourceError> {
        let found: Option<&dyn IsotropicBrdf> = match kind {
            SourceKind::Nbrdf => self.nbrdf.get(name).map(|n| n as &dyn IsotropicBrdf),
            SourceKind::Sgd => self.fits.sgd(name).map(|n| n as &dyn IsotropicBrdf),
            SourceKind::Abc => self.fits.abc(name).map(|n| n as &dyn IsotropicBrdf),
        };
        found.ok_or_else(|| SourceError::UnknownMaterial {
            name: name.to_string(),
            kind,
            suggestions: close_names(name, self.names(), 5),
        })
    }

    /// Tabulate one material onto `grid` (strict horizon mask).
    pub fn tabulate(
        &self,
        kind: SourceKind,
        name: &str,
        grid: Grid,
    ) -> Result<BrdfTable, SourceError> {
        self.tabulate_with(kind, name, grid, TabulateOptions::default())
    }

    /// Tabulate one material with explicit options.
    pub fn tabulate_with(
        &self,
        kind: SourceKind,
        name: &str,
        grid: Grid,
        options: TabulateOptions,
    ) -> Result<BrdfTable, SourceError> {
        Ok(tabulate(self.source(kind, name)?, grid, options))
    }

    /// Tabulate all 100 materials (sorted by name). Each tabulation is parallel over cells;
    /// `progress(done, name)` is called after each material.
    pub fn tabulate_all(
        &self,
        kind: SourceKind,
        grid: Grid,
        progress: &(dyn Fn(usize, &str) + Sync),
    ) -> Result<Vec<(String, BrdfTable)>, SourceError> {
        let names: Vec<String> = self.names().iter().map(|s| s.to_string()).collect();
        let mut out = Vec::with_capacity(names.len());
        for (i, name) in names.into_iter().enumerate() {
            let t = self.tabulate(kind, &name, grid)?;
            progress(i + 1, &name);
            out.push((name, t));
        }
        Ok(out)
    }
}

/// Median, over valid cells and the three channels, of the absolute cosine-weighted log
/// difference `|ln(a·c + ε) − ln(b·c + ε)|` with `c = clip(cosθi·cosθo, 0.01, 1)` at the cell's
/// canonical pair and ε = 0.001 — the mapping of Nielsen et al. that the PCA works in. Cells
/// invalid in either table are skipped; `None` when the grids differ or nothing is valid.
pub fn median_cosine_log_difference(a: &BrdfTable, b: &BrdfTable) -> Option<f64> {
    if a.grid() != b.grid() {
        return None;
    }
    let grid = a.grid();
    let trig = crate::grid_trig::grid_trig(grid);
    let mut diffs = Vec::with_capacity(3 * grid.cell_count());
    for flat in 0..grid.cell_count() {
        let (Some(x), Some(y)) = (a.cell_rgb(flat), b.cell_rgb(flat)) else {
            continue;
        };
        let (zi, zo) = trig.horizon_z(grid.cell(flat));
        let c = (zi * zo).clamp(0.01, 1.0);
        for ch in 0..3 {
            let d = ((x[ch] as f64 * c + 1e-3).ln() - (y[ch] as f64 * c + 1e-3).ln()).abs();
            diffs.push(d);
        }
    }
    if diffs.is_empty() {
        return None;
    }
    let mid = diffs.len() / 2;
    let (_, m, _) = diffs.select_nth_unstable_by(mid, |p, q| p.total_cmp(q));
    Some(*m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestions() {
        let names = [
            "blue-acrylic",
            "blue-fabric",
            "green-acrylic",
            "chrome",
            "chrome-steel",
        ];
        assert_eq!(close_names("blue-acrylc", names, 3)[0], "blue-acrylic");
        assert!(close_names("chrom", names, 3).contains(&"chrome".to_string()));
        assert!(close_names("acrylic", names, 5).contains(&"green-acrylic".to_string()));
        assert!(close_names("zzzzzzzz", names, 3).is_empty());
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!("sgd".parse::<SourceKind>(), Ok(SourceKind::Sgd));
        assert!("x".parse::<SourceKind>().is_err());
    }

    /// NBRDF and SGD are independent proxies of the same measurements: on the cosine-weighted
    /// log scale the PCA works in, diffuse materials must agree closely and much better than
    /// sharp metals (the nets are weakest there, and SGD fits of mirror-like lobes are poor).
    /// Measured on the coarse grid (median |Δ ln|): white/beige/blue fabric 0.049/0.049/0.080,
    /// chrome/aluminium/gold-metallic-paint 0.55/0.72/0.11 (printed by the test). The diffuse
    /// bound is 2× the worst measured diffuse value.
    #[test]
    fn nbrdf_and_sgd_agree_on_diffuse_materials() {
        let Some(dir) = crate::skip::data_or_skip() else {
            return;
        };
        let refs = ReferenceSources::load(&dir).unwrap();
        let g = if std::env::var_os("SOFTPCA_FULL_GRID").is_some() {
            Grid::MERL
        } else {
            Grid::COARSE
        };
        let diff = |name: &str| {
            let a = refs.tabulate(SourceKind::Nbrdf, name, g).unwrap();
            let b = refs.tabulate(SourceKind::Sgd, name, g).unwrap();
            let c = refs.tabulate(SourceKind::Abc, name, g).unwrap();
            let d_sgd = median_cosine_log_difference(&a, &b).unwrap();
            let d_abc = median_cosine_log_difference(&a, &c).unwrap();
            eprintln!("{name:<22} nbrdf-vs-sgd {d_sgd:.4}  nbrdf-vs-abc {d_abc:.4}");
            d_sgd
        };
        let diffuse: Vec<f64> = ["white-fabric", "beige-fabric", "blue-fabric"]
            .iter()
            .map(|n| diff(n))
            .collect();
        let metallic: Vec<f64> = ["chrome", "aluminium", "gold-metallic-paint"]
            .iter()
            .map(|n| diff(n))
            .collect();
        let max_diffuse = diffuse.iter().cloned().fold(0.0, f64::max);
        let mean_metallic = metallic.iter().sum::<f64>() / 3.0;
        assert!(max_diffuse < DIFFUSE_BOUND, "diffuse {diffuse:?}");
        assert!(
            mean_metallic > max_diffuse,
            "metals should agree worse: {metallic:?} {diffuse:?}"
        );
    }

    /// See [`nbrdf_and_sgd_agree_on_diffuse_materials`].
    const DIFFUSE_BOUND: f64 = 0.16;

    #[test]
    fn median_log_difference_of_identical_and_scaled_tables() {
        let g = Grid::COARSE;
        let a = BrdfTable::constant(g, [0.1, 0.2, 0.3], Some(0.0));
        assert_eq!(median_cosine_log_difference(&a, &a), Some(0.0));
        let b = BrdfTable::constant(g, [1.0, 2.0, 3.0], Some(0.0));
        let d = median_cosine_log_difference(&a, &b).unwrap();
        // ×10 with ε small against a·c: close to ln 10, a bit less because of ε.
        assert!(d > 1.5 && d < 2.31, "{d}");
        assert_eq!(
            median_cosine_log_difference(&a, &BrdfTable::constant(Grid::MERL, [0.0; 3], None)),
            None
        );
    }
}
