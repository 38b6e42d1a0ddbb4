//! The perceptual models a model set stores ([`PerceptualModels`]): each basis' attribute
//! networks, SVM frontier and hull, the navigation models, the rated BRDFs and what training
//! measured. Training them is [`crate::train`].

use crate::frontier::Frontier;
use crate::hull::ConvexHull;
use crate::navigation::NavigationModels;
use crate::networks::AttributeNetworks;
use crate::train::error::PerceptualError;
use crate::train::rated::RatedBrdf;
use crate::train::report::PerceptualReport;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{BasisKind, PerBasis};

/// Everything trained on top of the bases (stored in the model set). Serialised with the
/// frontiers and hulls as `frontier_full` … `hull_soft` fields, as model files have always held
/// them ([`PerceptualModelsFile`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(from = "PerceptualModelsFile")]
pub struct PerceptualModels {
    /// The 14 attribute networks of each basis.
    pub attributes: PerBasis<AttributeNetworks>,
    /// The SVM frontier of each basis, on its coordinates.
    pub frontier: PerBasis<Frontier>,
    /// The hull of the attribute-training rows of each basis, in its pcL/100.
    pub hull: PerBasis<ConvexHull>,
    /// Navigation models.
    pub navigation: NavigationModels,
    /// The rated BRDFs in both bases (for plots and for retraining).
    pub rated: Vec<RatedBrdf>,
    /// What training measured.
    pub report: PerceptualReport,
}

/// The serialised form of [`PerceptualModels`] (field names of the model file).
#[derive(Deserialize)]
#[doc(hidden)]
pub struct PerceptualModelsFile {
    attributes: PerBasis<AttributeNetworks>,
    frontier_full: Frontier,
    frontier_soft: Frontier,
    hull_full: ConvexHull,
    hull_soft: ConvexHull,
    navigation: NavigationModels,
    rated: Vec<RatedBrdf>,
    report: PerceptualReport,
}

impl From<PerceptualModelsFile> for PerceptualModels {
    fn from(f: PerceptualModelsFile) -> Self {
        PerceptualModels {
            attributes: f.attributes,
            frontier: PerBasis::new(f.frontier_full, f.frontier_soft),
            hull: PerBasis::new(f.hull_full, f.hull_soft),
            navigation: f.navigation,
            rated: f.rated,
            report: f.report,
        }
    }
}

impl Serialize for PerceptualModels {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct FileRef<'a> {
            attributes: &'a PerBasis<AttributeNetworks>,
            frontier_full: &'a Frontier,
            frontier_soft: &'a Frontier,
            hull_full: &'a ConvexHull,
            hull_soft: &'a ConvexHull,
            navigation: &'a NavigationModels,
            rated: &'a Vec<RatedBrdf>,
            report: &'a PerceptualReport,
        }
        FileRef {
            attributes: &self.attributes,
            frontier_full: &self.frontier.full,
            frontier_soft: &self.frontier.soft,
            hull_full: &self.hull.full,
            hull_soft: &self.hull.soft,
            navigation: &self.navigation,
            rated: &self.rated,
            report: &self.report,
        }
        .serialize(s)
    }
}

impl PerceptualModels {
    /// The attribute networks of a basis.
    pub fn networks(&self, kind: BasisKind) -> &AttributeNetworks {
        &self.attributes[kind]
    }
    /// Validates what deserialisation cannot (sizes, finiteness).
    pub fn validate(&self) -> Result<(), PerceptualError> {
        for n in self
            .attributes
            .full
            .nets
            .iter()
            .chain(&self.attributes.soft.nets)
        {
            n.validate()?;
        }
        self.hull.full.validate()?;
        self.hull.soft.validate()?;
        if let Some(r) = &self.navigation.rbf {
            r.full_to_soft.validate()?;
            r.soft_to_full.validate()?;
        }
        Ok(())
    }
}
