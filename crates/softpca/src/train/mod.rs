//! The training pipeline: tables → full basis → most significant direction and specularities →
//! sign alignment with Serrano's pcL → soft basis on the diffuse materials → [`ModelSet`].
//!
//! [`train_bases`] works on tables already in memory; [`load_training_tables`] produces them from a
//! [`TrainingSource`] (the 100 reference nets tabulated on a grid, or a directory of real MERL
//! `.binary` files); [`train_cached`] does both and keeps the result in the model cache, keyed by a
//! hash of the inputs. Progress is reported through a callback.

mod params;
pub(crate) mod report;
mod source;

pub use params::{NoTables, TrainError, TrainParams, TrainProgress, TrainingSource};
pub use report::{
    BasisSummary, KError, MaterialErrors, ModelOrigin, TrainingReport, error_vs_k_table,
};
pub use source::{describe, load_training_tables, merl_files, source_fingerprint};

use crate::models::ModelSet;
use crate::models::cache::CacheKey;
#[cfg(feature = "train")]
use crate::models::cache::{CacheLock, cached_model_path};
use brdf_core::table::BrdfTable;
use rayon::prelude::*;
use softpca_basis::basis::{Basis, BasisKind, Coefficients};
use softpca_basis::serrano_coords::{self, SerranoReference};
use softpca_basis::specularity;
#[cfg(feature = "train")]
use std::path::{Path, PathBuf};

/// Train both bases on named tables (one grid).
pub fn train_bases(
    tables: &[(String, BrdfTable)],
    params: &TrainParams,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<ModelSet, TrainError> {
    if tables.is_empty() {
        return Err(TrainError::NoTables(NoTables::Empty));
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
        origin: None,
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

/// The [`ModelOrigin`] of a set trained from `source` with `params` (no file is read).
pub fn model_origin(
    source: &TrainingSource,
    params: &TrainParams,
    grid: brdf_core::merl::Grid,
) -> ModelOrigin {
    let kind = match source {
        TrainingSource::ReferenceNets {
            horizon_tolerance, ..
        } => format!("reference-nets:{horizon_tolerance}"),
        TrainingSource::MerlDir(_) => "merl-files".to_string(),
    };
    let mut p = params.clone();
    let serrano = p.serrano_projections.take().is_some();
    let params_json = serde_json::to_string(&p).unwrap_or_default();
    ModelOrigin {
        source: kind,
        grid,
        params: CacheKey::of(&format!("{params_json}\nserrano:{serrano}")),
        training_revision: TRAINING_REVISION,
    }
}

#[cfg(feature = "train")]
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
    let _lock = CacheLock::acquire(&path);
    if path.is_file() {
        match ModelSet::load(&path) {
            Ok(mut set) => {
                progress(TrainProgress::CacheHit(path.clone()));
                // A set cached before the perceptual stage existed: add it and store it again;
                // likewise one cached before its origin was stored.
                let mut changed = attach_perceptual(&mut set, params, progress)?;
                if set.report.origin.is_none() {
                    set.report.origin = Some(model_origin(source, params, set.full.grid()));
                    changed = true;
                }
                if changed {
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
    set.report.origin = Some(model_origin(source, params, set.full.grid()));
    attach_perceptual(&mut set, params, progress)?;
    set.save(&path)?;
    Ok((set, path, false))
}

#[cfg(feature = "train")]
/// The hook of the training pipeline ([`train_cached`]): when the set has no
/// perceptual models yet and Serrano's files sit next to the projections file named in `params`
/// (`serrano2016/` of the data folder), trains them with the default [`PerceptualParams`](softpca_perceptual::train::PerceptualParams) and
/// attaches them. Returns whether it did.
pub fn attach_perceptual(
    set: &mut ModelSet,
    params: &TrainParams,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<bool, softpca_perceptual::train::PerceptualError> {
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
    let paths = softpca_basis::serrano_data::SerranoPaths { dir };
    if !(paths.rbf_models().is_file() && paths.training_matrix().is_file()) {
        tracing::warn!(
            "Serrano's networks or training matrix not found in {}: no attribute networks trained",
            paths.dir.display()
        );
        return Ok(false);
    }
    let models = softpca_perceptual::train::train_perceptual(
        set.trained_bases(),
        &paths,
        &softpca_perceptual::train::PerceptualParams::default(),
        &mut |s| progress(TrainProgress::Perceptual(s)),
    )?;
    set.perceptual = Some(models);
    Ok(true)
}
