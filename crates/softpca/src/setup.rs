//! Getting the models an editing session needs ([`Models`]): both bases and the perceptual models
//! on top of them (networks, frontiers, hulls), trained and cached as one model set by
//! [`crate::train::train_cached`].
//! Used by `softpca edit`, `softpca demo`, the benches and the integration tests.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use crate::models::ModelSet;
#[cfg(feature = "train")]
use crate::models::cached_model_path;
use crate::train::{ModelOrigin, TrainParams, TrainingReport, TrainingSource, model_origin};
#[cfg(feature = "train")]
use crate::train::{TrainProgress, cache_key, train_cached};
use brdf_core::merl::Grid;
use softpca_basis::serrano_data::SerranoPaths;
use softpca_edit::error::EditError;
use softpca_edit::models::EditModels;
use softpca_perceptual::models::PerceptualModels;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Why the models could not be made ready.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// No trained models for the grid, and training was not asked for.
    #[error("no trained models for the {grid} grid in {}", dir.display())]
    Missing {
        /// The grid asked for.
        grid: Grid,
        /// The cache folder searched.
        dir: PathBuf,
    },
    /// Training failed.
    #[error(transparent)]
    Train(#[from] crate::train::TrainError),
    /// Model file problem.
    #[error(transparent)]
    Model(#[from] crate::models::ModelError),
    /// Perceptual training failed.
    #[error(transparent)]
    Perceptual(Box<softpca_perceptual::train::PerceptualError>),
    /// The model file holds the bases only (no attribute networks, frontiers or hulls).
    #[error("model file {} has no attribute networks, frontiers or hulls", .0.display())]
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

/// Ready-to-edit models: both bases with their attribute networks, frontiers and hulls, what
/// training found, and the file they came from.
///
/// - [`Models::from_file`]: a model file (no data folder, no training);
/// - [`Models::from_cache`]: the newest model file of the cache trained for a grid as the editor
///   trains it (no data folder, no training);
/// - [`Models::ensure`]: from the cache by the exact key of the inputs, training what is missing
///   when [`ModelRequest::allow_training`] says so (needs the data folder).
pub struct Models {
    /// For [`softpca_edit::session::EditSession`].
    pub edit: Arc<EditModels>,
    /// What training found (specularities, soft members, agreement with Serrano, errors, origin).
    pub report: Arc<TrainingReport>,
    /// The perceptual models (networks, frontiers, hulls, rated materials).
    pub perceptual: Arc<PerceptualModels>,
    /// Model file.
    pub path: PathBuf,
    /// Whether anything was trained now.
    pub trained: bool,
}

impl std::fmt::Debug for Models {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Models")
            .field("path", &self.path)
            .field("trained", &self.trained)
            .field("source", &self.report.source)
            .field("edit", &self.edit)
            .finish()
    }
}

impl Models {
    /// Load a model file that holds the perceptual models. Needs no data folder and never trains.
    pub fn from_file(path: &Path) -> Result<Models, SetupError> {
        finish(ModelSet::load(path)?, path.to_path_buf(), false)
    }

    /// The newest model file in the cache folder (`cache_dir`, else `$SOFTPCA_CACHE`, else the
    /// user's cache folder) trained on `grid` the way the editor and `softpca demo` train (the
    /// reference nets, Serrano's alignment, this build's training revision). Reads only the
    /// files' headers to choose; needs no data folder and never trains.
    pub fn from_cache(grid: Grid, cache_dir: Option<&Path>) -> Result<Models, SetupError> {
        let dir = crate::models::cache_dir(cache_dir)?;
        let want = editor_origin(grid);
        for path in crate::models::model_files_newest_first(&dir) {
            match ModelSet::summary(&path) {
                Ok(s)
                    if s.grid == grid
                        && s.has_perceptual
                        && s.report.origin == Some(want.clone()) =>
                {
                    return Models::from_file(&path);
                }
                Ok(_) => {}
                Err(e) => tracing::debug!("skipping {}: {e}", path.display()),
            }
        }
        Err(SetupError::Missing { grid, dir })
    }

    #[cfg(feature = "train")]
    /// Find the models for `req` in the cache by the key of its inputs, or (when
    /// [`ModelRequest::allow_training`]) train and cache them. Progress of loading or training
    /// arrives as [`TrainProgress`].
    pub fn ensure(
        req: &ModelRequest,
        progress: &mut dyn FnMut(&TrainProgress),
    ) -> Result<Models, SetupError> {
        let source = editor_source(&req.data_dir, req.grid);
        let params = editor_train_params(&req.data_dir);
        if !req.allow_training {
            // Only to tell a missing entry apart before `train_cached`, which keys it again.
            let path = cached_model_path(req.cache_dir.as_deref(), cache_key(&source, &params)?)?;
            if !path.is_file() {
                return Err(SetupError::Missing {
                    grid: req.grid,
                    dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
                });
            }
        }
        let (set, path, hit) =
            train_cached(&source, &params, req.cache_dir.as_deref(), &mut |p| {
                progress(&p)
            })?;
        finish(set, path, !hit)
    }
}

/// The origin of the sets the editor trains on `grid` ([`editor_source`], [`editor_train_params`]).
fn editor_origin(grid: Grid) -> ModelOrigin {
    let nowhere = Path::new("");
    model_origin(
        &editor_source(nowhere, grid),
        &editor_train_params(nowhere),
        grid,
    )
}

fn finish(mut set: ModelSet, path: PathBuf, trained: bool) -> Result<Models, SetupError> {
    let perceptual = set
        .perceptual
        .take()
        .ok_or_else(|| SetupError::NoPerceptual(path.clone()))?;
    let full = Arc::new(std::mem::take(&mut set.full));
    let soft = Arc::new(std::mem::take(&mut set.soft));
    let edit = EditModels::from_perceptual(full, soft, &perceptual)?;
    Ok(Models {
        edit: Arc::new(edit),
        report: Arc::new(set.report),
        perceptual: Arc::new(perceptual),
        path,
        trained,
    })
}

impl From<softpca_perceptual::train::PerceptualError> for SetupError {
    /// Boxed: the perceptual stage's errors carry enough detail to make every result large.
    fn from(e: softpca_perceptual::train::PerceptualError) -> Self {
        SetupError::Perceptual(Box::new(e))
    }
}
