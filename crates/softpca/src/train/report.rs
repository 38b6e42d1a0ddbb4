//! What training found ([`TrainingReport`], stored in the model set): specularities, soft members,
//! per-basis summaries, error vs K, agreement with Serrano's coordinates, and its text form.

use crate::models::cache::CacheKey;
use brdf_core::table::BrdfTable;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{Basis, BasisError, Coefficients, NUM_COORDS};
use softpca_basis::serrano_coords::Agreement;
use softpca_basis::specularity::MostSignificantDirection;

/// Reconstruction errors of one material in both bases ([`Basis::log_rms_error`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MaterialErrors {
    /// Material.
    pub name: String,
    /// Its specularity.
    pub specularity: f64,
    /// Error of the 5-PC reconstruction in the full basis.
    pub full: f64,
    /// Error of the 5-PC reconstruction in the soft basis.
    pub soft: f64,
}

/// Reconstruction error with K components ([`Basis::error_vs_k`]) over a basis' own training
/// materials.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct KError {
    /// Components.
    pub k: usize,
    /// Mean of the materials' errors (cosine-weighted log RMS, [`Basis::log_rms_error`]).
    pub mean: f64,
    /// Largest of them.
    pub max: f64,
}

/// Summary of one basis.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BasisSummary {
    /// Training materials.
    pub materials: usize,
    /// Stored cells.
    pub rows: usize,
    /// First singular values (up to 20).
    pub singular_values: Vec<f64>,
    /// Explained variance ratio of the same components.
    pub explained_variance: Vec<f64>,
    /// Reconstruction error vs K (K = 1, 2, 3, 5, 8, 12, 20, … up to the kept K; when evaluated).
    #[serde(default)]
    pub error_vs_k: Vec<KError>,
}

impl BasisSummary {
    pub(crate) fn of(b: &Basis) -> Self {
        let n = 20.min(b.meta().eigenvalues.len());
        BasisSummary {
            materials: b.materials().len(),
            rows: b.row_count(),
            singular_values: b.singular_values()[..n].to_vec(),
            explained_variance: b.explained_variance_ratio()[..n].to_vec(),
            error_vs_k: Vec::new(),
        }
    }
}

/// [`KError`]s of a basis over its training members (found by name in `all`).
pub fn error_vs_k_table(
    basis: &Basis,
    all: &[(&str, &BrdfTable)],
) -> Result<Vec<KError>, BasisError> {
    let members: Vec<&BrdfTable> = basis
        .materials()
        .iter()
        .filter_map(|m| all.iter().find(|(n, _)| n == m).map(|(_, t)| *t))
        .collect();
    if members.is_empty() {
        return Ok(Vec::new());
    }
    let ks = softpca_basis::basis::error_k_list(basis.components());
    let errs = basis.error_vs_k(&members, &ks)?;
    Ok(ks
        .iter()
        .enumerate()
        .map(|(i, &k)| KError {
            k,
            mean: errs.iter().map(|e| e[i]).sum::<f64>() / errs.len() as f64,
            max: errs.iter().map(|e| e[i]).fold(0.0, f64::max),
        })
        .collect())
}

/// What training found; stored in the model set.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingReport {
    /// Description of the source.
    pub source: String,
    /// Cache key of the inputs.
    pub cache_key: Option<CacheKey>,
    /// The most significant direction (full basis).
    pub most_significant: Option<MostSignificantDirection>,
    /// (material, specularity), ascending.
    pub specularities: Vec<(String, f64)>,
    /// Threshold used.
    pub specularity_threshold: f64,
    /// Members of the soft basis.
    pub soft_members: Vec<String>,
    /// Full basis summary.
    pub full: BasisSummary,
    /// Soft basis summary.
    pub soft: BasisSummary,
    /// Coordinates of every training material in the full basis (sign-aligned).
    pub coords_full: Vec<(String, Coefficients)>,
    /// Coordinates of every training material in the soft basis.
    pub coords_soft: Vec<(String, Coefficients)>,
    /// Agreement of the full basis' pcL with Serrano's (when his file was given).
    pub serrano: Option<Agreement>,
    /// Per-material reconstruction errors (when evaluated).
    pub errors: Vec<MaterialErrors>,
    /// Seconds spent fitting the two bases (excluding loading and evaluation).
    pub fit_seconds: f64,
    /// What the set was trained from, in terms that need no input files to compare
    /// (`softpca::setup::Models::from_cache` finds a set by it). `None` in files written before it
    /// was stored; the cache adds it the next time the set is asked for with its inputs.
    #[serde(default)]
    pub origin: Option<ModelOrigin>,
}

/// What a trained set was trained from, without paths or file contents: the kind of source and its
/// grid, a key of the parameters (paths left out) and the training revision. Two sets with equal
/// origins were trained the same way from the same kind of input; which input files (and their
/// checksums) is what [`TrainingReport::cache_key`] adds.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct ModelOrigin {
    /// `reference-nets` (the data folder's neural BRDFs tabulated on a grid) or `merl-files`.
    pub source: String,
    /// The grid of the tables (for `merl-files`, the grid of the files).
    pub grid: brdf_core::merl::Grid,
    /// Hash of the training parameters with paths replaced by whether they are given.
    pub params: CacheKey,
    /// [`super::TRAINING_REVISION`] of the build that trained the set.
    pub training_revision: u32,
}

impl TrainingReport {
    /// The error-vs-K table of both bases as text (empty when not evaluated).
    pub fn error_vs_k_text(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        if self.full.error_vs_k.is_empty() && self.soft.error_vs_k.is_empty() {
            return s;
        }
        let mut ks: Vec<usize> = self
            .full
            .error_vs_k
            .iter()
            .chain(&self.soft.error_vs_k)
            .map(|e| e.k)
            .collect();
        ks.sort_unstable();
        ks.dedup();
        let _ = writeln!(
            s,
            "reconstruction error vs K (cos-weighted log RMS over each basis' own training materials):"
        );
        let _ = writeln!(
            s,
            "  {:>4}  {:>10} {:>10}  {:>10} {:>10}",
            "K", "full mean", "full max", "soft mean", "soft max"
        );
        let _ = writeln!(
            s,
            "  {:>4}  {:>21}  {:>21}",
            "",
            format!("({} materials)", self.full.materials),
            format!("({} materials)", self.soft.materials)
        );
        let cell = |v: &[KError], k: usize| -> (String, String) {
            match v.iter().find(|e| e.k == k) {
                Some(e) => (format!("{:.4}", e.mean), format!("{:.4}", e.max)),
                None => ("-".into(), "-".into()),
            }
        };
        for k in ks {
            let (fm, fx) = cell(&self.full.error_vs_k, k);
            let (sm, sx) = cell(&self.soft.error_vs_k, k);
            let _ = writeln!(s, "  {k:>4}  {fm:>10} {fx:>10}  {sm:>10} {sx:>10}");
        }
        s
    }

    /// A plain-text summary: singular values, explained variance, most significant direction,
    /// sorted specularities, soft members, agreement with Serrano, reconstruction errors.
    pub fn to_text(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::new();
        let _ = writeln!(s, "source: {}", self.source);
        for (name, b) in [("full", &self.full), ("soft", &self.soft)] {
            let _ = writeln!(
                s,
                "{name} basis: {} materials, {} cells",
                b.materials, b.rows
            );
            let sv: Vec<String> = b
                .singular_values
                .iter()
                .take(10)
                .map(|v| format!("{v:.1}"))
                .collect();
            let _ = writeln!(s, "  singular values: {}", sv.join(" "));
            let ev: Vec<String> = b
                .explained_variance
                .iter()
                .take(10)
                .map(|v| format!("{:.2}%", 100.0 * v))
                .collect();
            let cum: f64 = b.explained_variance.iter().take(5).sum();
            let _ = writeln!(
                s,
                "  explained variance: {} (first 5: {:.2}%)",
                ev.join(" "),
                100.0 * cum
            );
        }
        let _ = write!(s, "{}", self.error_vs_k_text());
        if let Some(m) = &self.most_significant {
            let _ = writeln!(s, "most significant direction: {m}");
        }
        let _ = writeln!(
            s,
            "specularity (sorted, threshold {}):",
            self.specularity_threshold
        );
        for (n, v) in &self.specularities {
            let mark = if *v < self.specularity_threshold {
                "diffuse "
            } else {
                "specular"
            };
            let _ = writeln!(s, "  {v:>12.4}  {mark}  {n}");
        }
        let _ = writeln!(
            s,
            "soft basis members ({}): {}",
            self.soft_members.len(),
            self.soft_members.join(", ")
        );
        if let Some(a) = &self.serrano {
            let f = |v: &[f64; NUM_COORDS]| {
                v.iter()
                    .map(|x| format!("{x:.4}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            let _ = writeln!(
                s,
                "agreement with Serrano's pcL ({} MERL materials):",
                a.materials
            );
            let _ = writeln!(
                s,
                "  Y correlation before alignment: {}",
                f(&a.y_correlation_raw)
            );
            let _ = writeln!(
                s,
                "  pcL correlation after:          {}",
                f(&a.pcl_correlation)
            );
            let _ = writeln!(
                s,
                "  Y correlation after:            {}",
                f(&a.y_correlation)
            );
            let _ = writeln!(s, "  Y slope (theirs on ours):       {}", f(&a.y_slope));
            let _ = writeln!(
                s,
                "  pcL RMS difference (L*):        {}",
                f(&a.pcl_rms_diff)
            );
            if let Some(u) = &a.pcl_correlation_unrotated {
                let _ = writeln!(s, "  pcL correlation, PC5 unrotated: {}", f(u));
            }
        }
        if !self.errors.is_empty() {
            let _ = writeln!(
                s,
                "reconstruction error (cos-weighted log RMS, 5 PCs): specularity  full  soft  soft/full"
            );
            let mut e = self.errors.clone();
            e.sort_by(|a, b| a.specularity.total_cmp(&b.specularity));
            for m in &e {
                let _ = writeln!(
                    s,
                    "  {:<28} {:>10.4} {:>8.4} {:>8.4} {:>6.2}",
                    m.name,
                    m.specularity,
                    m.full,
                    m.soft,
                    m.soft / m.full
                );
            }
            let diffuse: Vec<&MaterialErrors> = e
                .iter()
                .filter(|m| m.specularity < self.specularity_threshold)
                .collect();
            let specular: Vec<&MaterialErrors> = e
                .iter()
                .filter(|m| m.specularity >= self.specularity_threshold)
                .collect();
            let median = |mut v: Vec<f64>| -> f64 {
                if v.is_empty() {
                    return f64::NAN;
                }
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            let _ = writeln!(
                s,
                "  diffuse: soft better on {}/{}, median soft/full {:.3}; specular: full better on {}/{}, median soft/full {:.3}",
                diffuse.iter().filter(|m| m.soft < m.full).count(),
                diffuse.len(),
                median(diffuse.iter().map(|m| m.soft / m.full).collect()),
                specular.iter().filter(|m| m.full < m.soft).count(),
                specular.len(),
                median(specular.iter().map(|m| m.soft / m.full).collect()),
            );
        }
        let _ = writeln!(s, "fit time (both bases): {:.2} s", self.fit_seconds);
        s
    }
}
