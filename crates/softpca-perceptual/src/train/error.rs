//! Why the perceptual stage failed.

use crate::frontier::FrontierError;
use crate::hull::HullError;
use crate::navigation::NavigationError;
use crate::rbf::RbfError;
use softpca_basis::basis::BasisError;
use softpca_basis::serrano_data::SerranoError;
use softpca_basis::specularity::SpecularityError;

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
    /// The model set's report lacks the training materials' coordinates (none, or not as many
    /// in the soft basis as in the full one).
    #[error(
        "perceptual training: the model set's report lacks the training materials' coordinates"
    )]
    MissingCoordinates {
        /// Materials with full-basis coordinates.
        full: usize,
        /// Materials with soft-basis coordinates.
        soft: usize,
    },
    /// The full basis carries no most significant direction (no specularity can be measured).
    #[error("perceptual training: full basis has no most significant direction")]
    NoMostSignificantDirection,
    /// A training material has coordinates but no specularity in the report.
    #[error("perceptual training: no specularity for {material}")]
    NoSpecularity {
        /// The material.
        material: String,
    },
    /// The specularity of a synthesised BRDF's reconstruction could not be measured.
    #[error("perceptual training: {material}: {source}")]
    Specularity {
        /// The synthesised BRDF.
        material: String,
        /// Why.
        source: SpecularityError,
    },
    /// Too few MERL materials are in both our training set and Serrano's projections to fit the
    /// Y-space affine map.
    #[error("perceptual training: {found} shared materials are too few for the affine map")]
    TooFewSharedMaterials {
        /// Shared materials.
        found: usize,
        /// The least the fit takes (twice its unknowns per PC).
        needed: usize,
    },
    /// The affine map's normal equations are singular (e.g. repeated materials).
    #[error("perceptual training: singular affine-map system")]
    SingularAffineMap,
    /// Splitting the attribute network by output did not give one network per attribute.
    #[error("perceptual training: network split gave the wrong count")]
    AttributeNetworkCount {
        /// Networks the split gave.
        got: usize,
    },
    /// No MERL material lies below the near-frontier specularity, so navigation cannot be
    /// evaluated.
    #[error("perceptual training: no MERL material near the frontier")]
    NoMaterialNearFrontier {
        /// The specularity bound ([`super::PerceptualParams::near_frontier_specularity`]).
        threshold: f64,
    },
}
