//! Getting the models an editing session needs: both bases and the perceptual models on top of
//! them (networks, frontiers, hulls), trained and cached as one model set by
//! [`crate::train::train_cached`].
//! Used by `softpca edit`, `softpca demo`, the benches and the integration tests.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::{EditError, EditModels};
use crate::models::{ModelSet, cached_model_path};
use crate::train::{TrainParams, TrainingSource, cache_key, train_cached};
use brdf_core::Grid;
use softpca_perceptual::perceptual::PerceptualModels;
use softpca_perceptual::serrano::SerranoPaths;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Why the models could not be made ready.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// No trained models and training not allowed.
    #[error(
        "no trained models for the {grid} grid in {dir}: run `softpca demo` (or `softpca train`) first, or pass --models FILE"
    )]
    Missing {
        /// The grid asked for.
        grid: Grid,
        /// The cache folder searched.
        dir: String,
    },
    /// Training failed.
    #[error(transparent)]
    Train(#[from] crate::train::TrainError),
    /// Model file problem.
    #[error(transparent)]
    Model(#[from] crate::models::ModelError),
    /// Perceptual training failed.
    #[error(transparent)]
    Perceptual(#[from] softpca_perceptual::perceptual::PerceptualError),
    /// The model file has no attribute networks / frontiers / hulls.
    #[error(
        "model file {0} has no attribute networks, frontiers or hulls: retrain with `softpca train` or `softpca demo`"
    )]
    NoPerceptual(PathBuf),
    /// The assembled models are unusable.
    #[error(transparent)]
    Edit(#[from] EditError),
}

/// Where the models come from.
#[derive(Clone, Debug)]
pub struct ModelRequest {
    /// Reference data folder.
    pub data_dir: PathBuf,
    /// Grid the bases are trained on.
    pub grid: Grid,
    /// Cache folder (default: the user's cache dir or `$SOFTPCA_CACHE`).
    pub cache_dir: Option<PathBuf>,
    /// Train what is missing (otherwise a missing model is an error).
    pub allow_training: bool,
}

/// The materials of the edit set that `softpca bench` times (`edit_ms`: ±0.1 of each of
/// [`BENCH_ATTRIBUTES`] on each of these) and that `examples/edit_profile.rs` profiles.
pub const BENCH_MATERIALS: [&str; 10] = [
    "blue-acrylic",
    "red-plastic",
    "delrin",
    "violet-rubber",
    "gold-metallic-paint",
    "beige-fabric",
    "blue-fabric",
    "white-fabric",
    "pink-fabric",
    "green-latex",
];

/// The attributes of the bench's edit set (see [`BENCH_MATERIALS`]).
pub const BENCH_ATTRIBUTES: [softpca_perceptual::attributes::Attribute; 4] = [
    softpca_perceptual::attributes::Attribute::Glossy,
    softpca_perceptual::attributes::Attribute::Metallic,
    softpca_perceptual::attributes::Attribute::Bright,
    softpca_perceptual::attributes::Attribute::Rough,
];

/// The training parameters the editor's models use: defaults plus Serrano sign alignment.
pub fn editor_train_params(data_dir: &Path) -> TrainParams {
    TrainParams {
        serrano_projections: Some(
            SerranoPaths::new(data_dir)
                .dir
                .join("serrano2016_projections_Lab_L.csv"),
        ),
        ..TrainParams::default()
    }
}

/// The training source for a grid: the reference nets tabulated with the data README's −0.01
/// horizon tolerance.
pub fn editor_source(data_dir: &Path, grid: Grid) -> TrainingSource {
    TrainingSource::ReferenceNets {
        data_dir: data_dir.to_path_buf(),
        grid,
        horizon_tolerance: 0.01,
    }
}

/// Ready-to-edit models plus where they came from.
pub struct ReadyModels {
    /// For [`super::EditSession`].
    pub edit: Arc<EditModels>,
    /// The model set's training report (its bases and perceptual models were moved out).
    pub set: Arc<ModelSet>,
    /// The perceptual models.
    pub perceptual: Arc<PerceptualModels>,
    /// Model file.
    pub path: PathBuf,
    /// Whether anything was trained now.
    pub trained: bool,
}

/// Load a model file (training its perceptual stage when it lacks one and training is allowed).
pub fn load_model_file(
    path: &Path,
    data_dir: &Path,
    allow_training: bool,
    progress: &mut dyn FnMut(String),
) -> Result<ReadyModels, SetupError> {
    let mut set = ModelSet::load(path)?;
    let mut trained = false;
    if set.perceptual.is_none() {
        if !allow_training {
            return Err(SetupError::NoPerceptual(path.to_path_buf()));
        }
        // One process adds the perceptual stage; another one asking meanwhile waits and reloads.
        let _lock = crate::models::CacheLock::acquire(path);
        set = ModelSet::load(path)?;
        if set.perceptual.is_some() {
            return finish(set, path.to_path_buf(), false);
        }
        let params = editor_train_params(data_dir);
        trained = crate::train::attach_perceptual(&mut set, &params, &mut |p| {
            progress(format!("{p:?}"))
        })?;
        set.save(path)?;
    }
    finish(set, path.to_path_buf(), trained)
}

fn finish(mut set: ModelSet, path: PathBuf, trained: bool) -> Result<ReadyModels, SetupError> {
    let perceptual = set
        .perceptual
        .take()
        .ok_or_else(|| SetupError::NoPerceptual(path.clone()))?;
    let full = Arc::new(std::mem::take(&mut set.full));
    let soft = Arc::new(std::mem::take(&mut set.soft));
    let edit = EditModels::from_perceptual(full, soft, &perceptual)?;
    Ok(ReadyModels {
        edit: Arc::new(edit),
        set: Arc::new(set),
        perceptual: Arc::new(perceptual),
        path,
        trained,
    })
}

/// Find (or, when allowed, train) the models for `req`.
pub fn ensure_models(
    req: &ModelRequest,
    progress: &mut dyn FnMut(String),
) -> Result<ReadyModels, SetupError> {
    let source = editor_source(&req.data_dir, req.grid);
    let params = editor_train_params(&req.data_dir);
    let key = cache_key(&source, &params)?;
    let path = cached_model_path(req.cache_dir.as_deref(), key)?;
    if !req.allow_training && !path.is_file() {
        return Err(SetupError::Missing {
            grid: req.grid,
            dir: path
                .parent()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
        });
    }
    let (set, path, hit) = train_cached(&source, &params, req.cache_dir.as_deref(), &mut |p| {
        progress(format!("{p:?}"))
    })?;
    finish(set, path, !hit)
}
