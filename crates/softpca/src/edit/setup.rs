//! Getting the models an editing session needs: both bases (trained and cached by
//! [`crate::train::train_cached`]) and the perceptual models on top of them (networks, frontiers,
//! hulls, trained by [`crate::perceptual::train_perceptual`]), cached next to the model file.
//! Used by `softpca edit`, `softpca demo`, the benches and the integration tests.

use super::session::{EditError, EditModels};
use crate::models::{ModelSet, cached_model_path};
use crate::perceptual::{PerceptualModels, PerceptualParams, train_perceptual};
use crate::serrano::SerranoPaths;
use crate::train::{TrainParams, TrainingSource, cache_key, train_cached};
use brdf_core::Grid;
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
    Perceptual(#[from] crate::perceptual::PerceptualError),
    /// The cached perceptual models could not be read or written.
    #[error("perceptual models file {path}: {message}")]
    PerceptualFile {
        /// File.
        path: PathBuf,
        /// Problem.
        message: String,
    },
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
    /// The model set's training report and metadata (its bases were moved into `edit`).
    pub set: Arc<ModelSet>,
    /// The perceptual models.
    pub perceptual: Arc<PerceptualModels>,
    /// Model file.
    pub path: PathBuf,
    /// Whether anything was trained now.
    pub trained: bool,
}

/// The perceptual side file of a model file.
pub fn perceptual_path(model: &Path) -> PathBuf {
    let mut s = model.as_os_str().to_owned();
    s.push(".perceptual.json");
    PathBuf::from(s)
}

fn load_perceptual(path: &Path) -> Result<PerceptualModels, SetupError> {
    let bytes = std::fs::read(path).map_err(|e| SetupError::PerceptualFile {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    serde_json::from_slice(&bytes).map_err(|e| SetupError::PerceptualFile {
        path: path.to_path_buf(),
        message: format!("corrupt or of another version: {e}"),
    })
}

fn save_perceptual(path: &Path, p: &PerceptualModels) -> Result<(), SetupError> {
    let err = |message: String| SetupError::PerceptualFile {
        path: path.to_path_buf(),
        message,
    };
    let bytes = serde_json::to_vec(p).map_err(|e| err(e.to_string()))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(|e| err(e.to_string()))?;
    std::io::Write::write_all(&mut tmp, &bytes).map_err(|e| err(e.to_string()))?;
    tmp.persist(path).map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// Load a model file (and its perceptual side file, training that when allowed).
pub fn load_model_file(
    path: &Path,
    data_dir: &Path,
    allow_training: bool,
    progress: &mut dyn FnMut(String),
) -> Result<ReadyModels, SetupError> {
    let set = ModelSet::load(path)?;
    finish(
        set,
        path.to_path_buf(),
        data_dir,
        allow_training,
        false,
        progress,
    )
}

fn finish(
    set: ModelSet,
    path: PathBuf,
    data_dir: &Path,
    allow_training: bool,
    mut trained: bool,
    progress: &mut dyn FnMut(String),
) -> Result<ReadyModels, SetupError> {
    let ppath = perceptual_path(&path);
    let mut set = set;
    // `train_cached` now stores the perceptual models in the model set itself.
    let perceptual = if let Some(p) = set.perceptual.take() {
        p
    } else if ppath.is_file() {
        load_perceptual(&ppath)?
    } else if allow_training {
        progress("training attribute networks, frontiers and hulls".into());
        let p = train_perceptual(
            &set,
            &SerranoPaths::new(data_dir),
            &PerceptualParams::default(),
            &mut |stage| progress(format!("{stage:?}")),
        )?;
        save_perceptual(&ppath, &p)?;
        trained = true;
        p
    } else {
        return Err(SetupError::PerceptualFile {
            path: ppath,
            message: "missing: run `softpca demo` first".into(),
        });
    };
    let mut set = set;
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
    finish(set, path, &req.data_dir, req.allow_training, !hit, progress)
}
