//! Why the perceptual stage failed.

use crate::frontier::FrontierError;
use crate::hull::HullError;
use crate::navigation::NavigationError;
use crate::rbf::RbfError;
use crate::serrano::SerranoError;
use softpca_basis::basis::BasisError;

/// Why the perceptual stage failed.
#[derive(Debug, thiserror::Error)]
pub enum PerceptualError {
    /// Serrano's files.
    #[error(transparent)]
    Serrano(#[from] SerranoError),
    /// RBF training.
    #[error(transparent)]
    Rbf(#[from] RbfError),
    /// SVM training.
    #[error(transparent)]
    Frontier(#[from] FrontierError),
    /// Hull construction.
    #[error(transparent)]
    Hull(#[from] HullError),
    /// Navigation.
    #[error(transparent)]
    Navigation(#[from] NavigationError),
    /// A basis operation.
    #[error(transparent)]
    Basis(#[from] BasisError),
    /// The model set lacks something this stage needs.
    #[error("perceptual training: {0}")]
    Input(String),
}
