//! The training pipeline: tables → full basis → most significant direction and specularities →
//! sign alignment with Serrano's pcL → soft basis on the diffuse materials → [`ModelSet`].
//!
//! [`train_bases`] works on tables already in memory; [`load_training_tables`] produces them from a
//! [`TrainingSource`] (the 100 reference nets tabulated on a grid, or a directory of real MERL
//! `.binary` files); [`train_cached`] does both and keeps the result in the model cache, keyed by a
//! hash of the inputs. Progress is reported through a callback.

use crate::models::{CacheKey, ModelError, ModelSet, cached_model_path};
use brdf_core::{BrdfTable, Grid};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{
    Basis, BasisError, BasisKind, BasisParams, Coefficients, FitStage, GramPrecision, MedianRule,
    NUM_COORDS,
};
use softpca_basis::mapping::CellAngleRule;
use softpca_basis::serrano_coords::{self, Agreement, SerranoReference};
use softpca_basis::specularity::{self, MostSignificantDirection, SPECULARITY_THRESHOLD};
use std::path::{Path, PathBuf};

/// Parameters of the whole pipeline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainParams {
    /// Components kept in each basis.
    pub components: usize,
    /// Tikhonov η.
    pub eta: f64,
    /// Median rule.
    pub median: MedianRule,
    /// Cosine-map angles.
    pub cos_angles: CellAngleRule,
    /// Gram arithmetic.
    pub gram: GramPrecision,
    /// Specularity threshold choosing the soft basis' members.
    pub specularity_threshold: f64,
    /// PCs the most significant direction's norm is taken over.
    pub direction_pcs: usize,
    /// Serrano's projections file for sign alignment (`None`: deterministic signs only).
    pub serrano_projections: Option<PathBuf>,
    /// Also compute each material's reconstruction error in both bases (for the report).
    pub evaluate: bool,
    /// With Serrano's file: rotate the full basis' PC5 inside the span of this many PCs from PC5
    /// on to follow Serrano's PC5 ([`serrano_coords::align_pc5_subspace`]); < 2 turns it off.
    #[serde(default)]
    pub pc5_alignment_span: usize,
}

impl Default for TrainParams {
    fn default() -> Self {
        TrainParams {
            components: softpca_basis::basis::DEFAULT_COMPONENTS,
            eta: softpca_basis::basis::DEFAULT_ETA,
            median: MedianRule::default(),
            cos_angles: CellAngleRule::default(),
            gram: GramPrecision::default(),
            specularity_threshold: SPECULARITY_THRESHOLD,
            direction_pcs: NUM_COORDS,
            serrano_projections: None,
            evaluate: true,
            pc5_alignment_span: 3,
        }
    }
}

impl TrainParams {
    fn basis_params(&self, kind: BasisKind) -> BasisParams {
        BasisParams {
            kind,
            components: self.components,
            eta: self.eta,
            median: self.median,
            cos_angles: self.cos_angles,
            gram: self.gram,
        }
    }
}

/// Where the training tables come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum TrainingSource {
    /// A directory of MERL `.binary` files (every `*.binary` in it, sorted by name).
    MerlDir(PathBuf),
    /// The reference neural BRDFs (`merl-nbrdf/merl_nbrdf.json` in a data folder) tabulated on a grid.
    ReferenceNets {
        /// The data folder.
        data_dir: PathBuf,
        /// Grid to tabulate on.
        grid: Grid,
        /// Horizon tolerance of the tabulation mask.
        horizon_tolerance: f64,
    },
}

/// Progress of the pipeline.
#[derive(Clone, Debug, PartialEq)]
pub enum TrainProgress {
    /// A table was loaded or tabulated.
    Loaded {
        /// Tables done.
        done: usize,
        /// Tables in all.
        total: usize,
        /// Its name.
        name: String,
    },
    /// A basis fit advanced.
    Fitting {
        /// Which basis.
        kind: BasisKind,
        /// The stage.
        stage: FitStage,
    },
    /// Per-material evaluation advanced.
    Evaluating {
        /// Materials done.
        done: usize,
        /// Materials in all.
        total: usize,
    },
    /// The model set was found in the cache.
    CacheHit(PathBuf),
    /// The perceptual stage (attribute networks, frontiers, hulls, navigation) advanced.
    Perceptual(softpca_perceptual::perceptual::PerceptualStage),
}

/// Why training failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A basis could not be fitted.
    #[error("{kind} basis: {source}")]
    Basis {
        /// Which basis.
        kind: BasisKind,
        /// The error.
        source: BasisError,
    },
    /// Too few diffuse materials for the soft basis.
    #[error(
        "only {found} materials have specularity below {threshold}; the soft basis needs at least {needed}"
    )]
    TooFewDiffuse {
        /// Found.
        found: usize,
        /// Needed.
        needed: usize,
        /// Threshold.
        threshold: f64,
    },
    /// No tables.
    #[error("no training tables ({0})")]
    NoTables(String),
    /// Loading the inputs failed.
    #[error("{0}")]
    Input(String),
    /// Serrano's file could not be read.
    #[error(transparent)]
    Serrano(#[from] softpca_perceptual::serrano::SerranoError),
    /// Model file / cache.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The perceptual stage failed.
    #[error(transparent)]
    Perceptual(#[from] softpca_perceptual::perceptual::PerceptualError),
    /// A table's specularity could not be measured.
    #[error("{name}: {source}")]
    Specularity {
        /// Material.
        name: String,
        /// Error.
        source: specularity::SpecularityError,
    },
}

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
    fn of(b: &Basis) -> Self {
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
}

/// Train both bases on named tables (one grid).
pub fn train_bases(
    tables: &[(String, BrdfTable)],
    params: &TrainParams,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<ModelSet, TrainError> {
    if tables.is_empty() {
        return Err(TrainError::NoTables("empty input".into()));
    }
    let t0 = std::time::Instant::now();
    let all: Vec<(&str, &BrdfTable)> = tables.iter().map(|(n, t)| (n.as_str(), t)).collect();
    let fit = |kind: BasisKind,
               set: &[(&str, &BrdfTable)],
               progress: &mut dyn FnMut(TrainProgress)|
     -> Result<Basis, TrainError> {
        params
            .basis_params(kind)
            .check()
            .and_then(|p| {
                p.fit_with_progress(set, &mut |stage| {
                    progress(TrainProgress::Fitting { kind, stage })
                })
            })
            .map_err(|source| TrainError::Basis { kind, source })
    };
    let mut full = fit(BasisKind::Full, &all, progress)?;
    let msd = specularity::most_significant_direction(&full, params.direction_pcs);
    full.set_specularity_reference(msd, params.specularity_threshold);
    let mut spec = Vec::with_capacity(tables.len());
    for (n, t) in &all {
        let s = specularity::specularity(t, &msd).map_err(|source| TrainError::Specularity {
            name: n.to_string(),
            source,
        })?;
        spec.push((n.to_string(), s));
    }
    let mut coords_full = coordinates(&full, &all)?;
    let serrano = match &params.serrano_projections {
        Some(path) => {
            let names: Vec<String> = tables.iter().map(|(n, _)| n.clone()).collect();
            let reference = SerranoReference::load(path, &names)?;
            let signed = serrano_coords::align_signs(&mut full, &mut coords_full, &reference);
            if serrano_coords::align_pc5_subspace(
                &mut full,
                &mut coords_full,
                &reference,
                params.pc5_alignment_span,
            )
            .is_some()
            {
                let mut a = serrano_coords::agreement(
                    &coords_full,
                    &reference,
                    Some(signed.y_correlation_raw),
                );
                a.pcl_correlation_unrotated = Some(signed.pcl_correlation);
                Some(a)
            } else {
                Some(signed)
            }
        }
        None => None,
    };
    let soft_set: Vec<(&str, &BrdfTable)> = all
        .iter()
        .zip(&spec)
        .filter(|(_, (_, s))| *s < params.specularity_threshold)
        .map(|(m, _)| *m)
        .collect();
    let needed = (params.components + 1).div_ceil(3).max(2);
    if soft_set.len() < needed {
        return Err(TrainError::TooFewDiffuse {
            found: soft_set.len(),
            needed,
            threshold: params.specularity_threshold,
        });
    }
    let mut soft = fit(BasisKind::Soft, &soft_set, progress)?;
    soft.set_specularity_reference(msd, params.specularity_threshold);
    let fit_seconds = t0.elapsed().as_secs_f64();
    let coords_soft = coordinates(&soft, &all)?;
    let mut errors = Vec::new();
    if params.evaluate {
        for (i, ((n, t), (_, s))) in all.iter().zip(&spec).enumerate() {
            let e = |b: &Basis, c: &Coefficients| b.log_rms_error(t, &b.reconstruct(c));
            let kind_err = |kind, source| TrainError::Basis { kind, source };
            errors.push(MaterialErrors {
                name: n.to_string(),
                specularity: *s,
                full: e(&full, &coords_full[i].1).map_err(|x| kind_err(BasisKind::Full, x))?,
                soft: e(&soft, &coords_soft[i].1).map_err(|x| kind_err(BasisKind::Soft, x))?,
            });
            progress(TrainProgress::Evaluating {
                done: i + 1,
                total: all.len(),
            });
        }
    }
    let (mut full_summary, mut soft_summary) = (BasisSummary::of(&full), BasisSummary::of(&soft));
    if params.evaluate {
        let kind_err = |kind, source| TrainError::Basis { kind, source };
        full_summary.error_vs_k =
            error_vs_k_table(&full, &all).map_err(|e| kind_err(BasisKind::Full, e))?;
        soft_summary.error_vs_k =
            error_vs_k_table(&soft, &all).map_err(|e| kind_err(BasisKind::Soft, e))?;
    }
    spec.sort_by(|a, b| a.1.total_cmp(&b.1));
    let report = TrainingReport {
        source: String::new(),
        cache_key: None,
        most_significant: Some(msd),
        specularities: spec,
        specularity_threshold: params.specularity_threshold,
        soft_members: soft_set.iter().map(|(n, _)| n.to_string()).collect(),
        full: full_summary,
        soft: soft_summary,
        coords_full,
        coords_soft,
        serrano,
        errors,
        fit_seconds,
    };
    Ok(ModelSet {
        full,
        soft,
        report,
        perceptual: None,
    })
}

/// Coordinates of every table in a basis: for its training members straight from the
/// eigen-decomposition (`α_k = λ_k/(λ_k+η)·V_jk`, exactly what projecting the table gives), for the
/// others by projection.
fn coordinates(
    basis: &Basis,
    all: &[(&str, &BrdfTable)],
) -> Result<Vec<(String, Coefficients)>, TrainError> {
    all.par_iter()
        .map(|(n, t)| {
            if let Some(c) = basis.training_member_coefficients(n) {
                return Ok((n.to_string(), c));
            }
            basis
                .project(t)
                .map(|c| (n.to_string(), c))
                .map_err(|source| TrainError::Basis {
                    kind: basis.kind(),
                    source,
                })
        })
        .collect()
}

/// A stable text describing the source's contents (for the cache key): the weights file's checksum,
/// or the names, sizes and modification times of the MERL files.
pub fn source_fingerprint(source: &TrainingSource) -> Result<String, TrainError> {
    match source {
        TrainingSource::ReferenceNets {
            data_dir,
            grid,
            horizon_tolerance,
        } => {
            let path = data_dir.join(brdf_core::data::NBRDF_JSON);
            let bytes = std::fs::read(&path)
                .map_err(|e| TrainError::Input(format!("{}: {e}", path.display())))?;
            Ok(format!(
                "nets:{:016x}:{}:{}:{horizon_tolerance}",
                crate::models::checksum(&bytes),
                bytes.len(),
                grid
            ))
        }
        TrainingSource::MerlDir(dir) => {
            let mut parts = Vec::new();
            for p in merl_files(dir)? {
                let md = std::fs::metadata(&p)
                    .map_err(|e| TrainError::Input(format!("{}: {e}", p.display())))?;
                let mtime = md
                    .modified()
                    .ok()
                    .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                    .map(|d| d.as_nanos())
                    .unwrap_or(0);
                parts.push(format!(
                    "{}:{}:{mtime}",
                    p.file_name()
                        .map(|s| s.to_string_lossy())
                        .unwrap_or_default(),
                    md.len()
                ));
            }
            Ok(format!("merl:{}", parts.join(",")))
        }
    }
}

/// The `*.binary` files of a directory, sorted.
pub fn merl_files(dir: &Path) -> Result<Vec<PathBuf>, TrainError> {
    let rd =
        std::fs::read_dir(dir).map_err(|e| TrainError::Input(format!("{}: {e}", dir.display())))?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "binary"))
        .collect();
    v.sort();
    if v.is_empty() {
        return Err(TrainError::NoTables(format!(
            "no .binary files in {}",
            dir.display()
        )));
    }
    Ok(v)
}

/// Revision of what training computes: part of every cache key, so a model set cached by a build
/// whose training gave other results is not reused. Bump it whenever the training code changes
/// its output (not for speed-ups that reproduce it). 4: pure-Rust convex hulls.
pub const TRAINING_REVISION: u32 = 4;

/// Cache key of a source and parameters (and [`TRAINING_REVISION`]).
pub fn cache_key(source: &TrainingSource, params: &TrainParams) -> Result<CacheKey, TrainError> {
    let fp = source_fingerprint(source)?;
    let serrano_fp = match &params.serrano_projections {
        Some(p) => std::fs::read(p)
            .map(|b| format!("{:016x}", crate::models::checksum(&b)))
            .unwrap_or_else(|_| "missing".into()),
        None => "none".into(),
    };
    let mut p = params.clone();
    p.serrano_projections = None;
    let params_json = serde_json::to_string(&p).unwrap_or_default();
    Ok(CacheKey::of(&format!(
        "{fp}\n{params_json}\nserrano:{serrano_fp}\nrevision:{TRAINING_REVISION}"
    )))
}

/// Load (or tabulate) the training tables of a source.
pub fn load_training_tables(
    source: &TrainingSource,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<Vec<(String, BrdfTable)>, TrainError> {
    match source {
        TrainingSource::MerlDir(dir) => {
            let files = merl_files(dir)?;
            let total = files.len();
            let mut out = Vec::with_capacity(total);
            for (i, p) in files.iter().enumerate() {
                let t = crate::train_io::read_merl_table(p)?;
                let name = p
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                progress(TrainProgress::Loaded {
                    done: i + 1,
                    total,
                    name: name.clone(),
                });
                out.push((name, t));
            }
            Ok(out)
        }
        TrainingSource::ReferenceNets {
            data_dir,
            grid,
            horizon_tolerance,
        } => {
            crate::train_io::tabulate_reference_nets(data_dir, *grid, *horizon_tolerance, progress)
        }
    }
}

/// Load the set for `source`/`params` from the cache, or train it and store it there. Returns the
/// set, its file and whether it came from the cache.
pub fn train_cached(
    source: &TrainingSource,
    params: &TrainParams,
    cache_dir: Option<&Path>,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<(ModelSet, PathBuf, bool), TrainError> {
    let key = cache_key(source, params)?;
    let path = cached_model_path(cache_dir, key)?;
    // Held until the set is loaded or written: a second process asking for the same set waits
    // here and then finds the first one's file.
    let _lock = crate::models::CacheLock::acquire(&path);
    if path.is_file() {
        match ModelSet::load(&path) {
            Ok(mut set) => {
                progress(TrainProgress::CacheHit(path.clone()));
                // A set cached before the perceptual stage existed: add it and store it again.
                if attach_perceptual(&mut set, params, progress)? {
                    set.save(&path)?;
                }
                return Ok((set, path, true));
            }
            Err(e) => tracing::warn!("ignoring unreadable cached model: {e}"),
        }
    }
    let tables = load_training_tables(source, progress)?;
    let mut set = train_bases(&tables, params, progress)?;
    drop(tables);
    set.report.source = describe(source);
    set.report.cache_key = Some(key);
    attach_perceptual(&mut set, params, progress)?;
    set.save(&path)?;
    Ok((set, path, false))
}

/// Human-readable description of a source.
pub fn describe(source: &TrainingSource) -> String {
    match source {
        TrainingSource::MerlDir(d) => format!("MERL files in {}", d.display()),
        TrainingSource::ReferenceNets {
            data_dir,
            grid,
            horizon_tolerance,
        } => format!(
            "reference nets in {} tabulated on {grid} (horizon tolerance {horizon_tolerance})",
            data_dir.display()
        ),
    }
}

/// The hook of the training pipeline ([`train_cached`]): when the set has no
/// perceptual models yet and Serrano's files sit next to the projections file named in `params`
/// (`serrano2016/` of the data folder), trains them with the default [`PerceptualParams`](softpca_perceptual::perceptual::PerceptualParams) and
/// attaches them. Returns whether it did.
pub fn attach_perceptual(
    set: &mut ModelSet,
    params: &TrainParams,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<bool, softpca_perceptual::perceptual::PerceptualError> {
    if set.perceptual.is_some() {
        return Ok(false);
    }
    let Some(dir) = params
        .serrano_projections
        .as_ref()
        .and_then(|p| p.parent())
        .map(std::path::Path::to_path_buf)
    else {
        return Ok(false);
    };
    let paths = softpca_perceptual::serrano::SerranoPaths { dir };
    if !(paths.rbf_models().is_file() && paths.training_matrix().is_file()) {
        tracing::warn!(
            "Serrano's networks or training matrix not found in {}: no attribute networks trained",
            paths.dir.display()
        );
        return Ok(false);
    }
    let models = softpca_perceptual::perceptual::train_perceptual(
        set.trained_bases(),
        &paths,
        &softpca_perceptual::perceptual::PerceptualParams::default(),
        &mut |s| progress(TrainProgress::Perceptual(s)),
    )?;
    set.perceptual = Some(models);
    Ok(true)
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
