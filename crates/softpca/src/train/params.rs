//! The training pipeline's parameters, sources, progress and errors.

use crate::models::error::ModelError;
use brdf_core::merl::Grid;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{
    BasisError, BasisKind, BasisParams, FitStage, GramPrecision, MedianRule, NUM_COORDS,
};
use softpca_basis::mapping::CellAngleRule;
use softpca_basis::specularity::{self, SPECULARITY_THRESHOLD};
use std::path::PathBuf;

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
    /// on to follow Serrano's PC5 ([`softpca_basis::serrano_coords::align_pc5_subspace`]); < 2 turns it off.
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
    pub(super) fn basis_params(&self, kind: BasisKind) -> BasisParams {
        BasisParams::new(kind)
            .components(self.components)
            .eta(self.eta)
            .median(self.median)
            .cos_angles(self.cos_angles)
            .gram(self.gram)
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
    Perceptual(softpca_perceptual::train::PerceptualStage),
}

impl std::fmt::Display for TrainProgress {
    /// One line for people: `loaded 12/100 (alum-bronze)`, `full basis: Gram 40 %`, `cached: PATH`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TrainProgress::Loaded { done, total, name } => {
                write!(f, "loaded {done}/{total} ({name})")
            }
            TrainProgress::Fitting { kind, stage } => match stage {
                FitStage::Mapping => write!(f, "{kind} basis: mapping"),
                FitStage::Gram(x) => write!(f, "{kind} basis: Gram {:.0} %", 100.0 * x),
                FitStage::Eigen => write!(f, "{kind} basis: eigen-decomposition"),
                FitStage::Components => write!(f, "{kind} basis: components"),
            },
            TrainProgress::Evaluating { done, total } => write!(f, "evaluated {done}/{total}"),
            TrainProgress::CacheHit(path) => write!(f, "cached: {}", path.display()),
            TrainProgress::Perceptual(stage) => write!(f, "perceptual: {stage:?}"),
        }
    }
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
    /// No tables to train on.
    #[error("no training tables ({0})")]
    NoTables(NoTables),
    /// A MERL file of the source could not be read.
    #[error(transparent)]
    Merl(#[from] brdf_core::io::MerlError),
    /// The reference sources of the data folder could not be loaded or tabulated.
    #[error(transparent)]
    Sources(#[from] brdf_core::sources::SourceError),
    /// A file or folder of the source could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Serrano's file could not be read.
    #[error(transparent)]
    Serrano(#[from] softpca_basis::serrano_data::SerranoError),
    /// Model file / cache.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The perceptual stage failed.
    #[error(transparent)]
    Perceptual(Box<softpca_perceptual::train::PerceptualError>),
    /// A table's specularity could not be measured.
    #[error("{name}: {source}")]
    Specularity {
        /// Material.
        name: String,
        /// Error.
        source: specularity::SpecularityError,
    },
}

/// Why there was nothing to train on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoTables {
    /// [`super::train_bases`] was given no tables.
    #[error("empty input")]
    Empty,
    /// A folder without `*.binary` files.
    #[error("no .binary files in {}", dir.display())]
    NoMerlFiles {
        /// The folder.
        dir: PathBuf,
    },
}

impl From<softpca_perceptual::train::PerceptualError> for TrainError {
    /// Boxed: the perceptual stage's errors carry enough detail to make every result large.
    fn from(e: softpca_perceptual::train::PerceptualError) -> Self {
        TrainError::Perceptual(Box::new(e))
    }
}
