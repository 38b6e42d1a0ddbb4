//! Training the perceptual models (paper §3.2, §4.2, §5): everything that sits on top of the two
//! bases — the rated data set in both coordinate systems, the 14 attribute networks per basis, the
//! SVM frontiers, the convex hulls and the navigation models — with a report of every figure.
//!
//! [`train_perceptual`] takes the two trained bases and the 100 MERL materials' coordinates in both
//! ([`TrainedBases`], which the model set's training report holds) plus Serrano et al.'s files, and
//! returns [`crate::models::PerceptualModels`], which the model set stores (`softpca::models::ModelSet::perceptual`).
//!
//! The rated set ([`build_rated_set`]) has 406 BRDFs:
//! - the 100 MERL materials: coordinates in both bases projected from their tables, specularity
//!   measured on their tables;
//! - Serrano's 306 synthesised BRDFs, whose tables nobody has: their published pcL is mapped into
//!   our full basis by an affine map fitted, in luminance (Y) space, on the MERL materials both sets
//!   share ([`YAffineMap`], R² reported); the colour of a synthesised BRDF is unknown, so each PC
//!   gets a* = b* = 0 (equal R, G, B); the table is reconstructed from the full basis, its
//!   specularity measured on it, and it is projected into the soft basis.
//!
//! Attribute networks are trained on the 346 rows of Serrano's training matrix (82 MERL + 264
//! synthesised) in each basis' coordinates.
//!
//! One file per stage, each a function [`train_perceptual`] calls in turn:
//! - `rated.rs`: the rated set ([`build_rated_set`], [`fit_y_affine`]);
//! - `attributes.rs`: Serrano's networks scored on both coordinate systems, and the 14 attribute
//!   networks of each basis selected and trained;
//! - `frontier.rs`: the SVM frontier of each basis, compared with the exact specularity;
//! - `hulls.rs`: the convex hull of each basis' attribute-training rows;
//! - `navigation.rs`: the navigation models, each path evaluated at table level;
//! - `report.rs`: what was measured ([`PerceptualReport`], [`PerceptualReport::to_text`]);
//! - `params.rs`, `error.rs`: [`PerceptualParams`], [`PerceptualError`].

#[cfg(feature = "train")]
mod attributes;
pub(crate) mod error;
#[cfg(feature = "train")]
mod frontier;
#[cfg(feature = "train")]
mod hulls;
#[cfg(feature = "train")]
mod navigation;
#[cfg(feature = "train")]
mod params;
pub(crate) mod rated;
pub(crate) mod report;

pub use error::PerceptualError;
#[cfg(feature = "train")]
pub use params::PerceptualParams;
pub use rated::{RatedBrdf, TrainedBases, YAffineMap, build_rated_set, fit_y_affine};
pub use report::{
    AttributeReport, FrontierReport, HullReport, NavigationNetReport, NavigationPathReport,
    NavigationReport, PerceptualReport,
};

#[cfg(feature = "train")]
use crate::models::PerceptualModels;
use softpca_basis::basis::BasisKind;
#[cfg(feature = "train")]
use softpca_basis::basis::PerBasis;
#[cfg(feature = "train")]
use softpca_basis::serrano_data::SerranoPaths;
#[cfg(feature = "train")]
use std::time::Instant;

/// A stage of [`train_perceptual`].
#[derive(Clone, Debug, PartialEq)]
pub enum PerceptualStage {
    /// Building the rated set.
    RatedSet,
    /// Selecting and training the attribute networks of a basis.
    Attributes(BasisKind),
    /// Training a frontier.
    Frontier(BasisKind),
    /// Building the hulls.
    Hulls,
    /// Training and evaluating navigation.
    Navigation,
}

/// Runs the whole stage (see the module docs). Needs the `train` feature.
#[cfg(feature = "train")]
pub fn train_perceptual(
    set: TrainedBases<'_>,
    paths: &SerranoPaths,
    params: &PerceptualParams,
    progress: &mut dyn FnMut(PerceptualStage),
) -> Result<PerceptualModels, PerceptualError> {
    let t0 = Instant::now();
    progress(PerceptualStage::RatedSet);
    let (rated, affine_map) = build_rated_set(set, paths)?;
    let training: Vec<&RatedBrdf> = rated.iter().filter(|r| r.ratings.is_some()).collect();
    let serrano_nets = attributes::serrano_nets_rmse(&training, paths)?;

    progress(PerceptualStage::Attributes(BasisKind::Full));
    let (full_nets, full_rep) = attributes::train_attributes(BasisKind::Full, &training, params)?;
    progress(PerceptualStage::Attributes(BasisKind::Soft));
    let (soft_nets, soft_rep) = attributes::train_attributes(BasisKind::Soft, &training, params)?;

    progress(PerceptualStage::Frontier(BasisKind::Full));
    let (frontier_full, ff_rep) =
        frontier::train_frontier(BasisKind::Full, set.bases.full, &rated, params)?;
    progress(PerceptualStage::Frontier(BasisKind::Soft));
    let (frontier_soft, fs_rep) =
        frontier::train_frontier(BasisKind::Soft, set.bases.soft, &rated, params)?;

    progress(PerceptualStage::Hulls);
    let (hull_full, hf_rep) = hulls::build_hull(BasisKind::Full, &training, &rated)?;
    let (hull_soft, hs_rep) = hulls::build_hull(BasisKind::Soft, &training, &rated)?;

    progress(PerceptualStage::Navigation);
    let (navigation, navigation_report) =
        navigation::train_navigation(set, &rated, PerBasis::new(&hull_full, &hull_soft), params)?;

    let count = |rows: &mut dyn Iterator<Item = &RatedBrdf>| {
        rows.fold(
            (0, 0),
            |(t, s), r| if r.from_table { (t + 1, s) } else { (t, s + 1) },
        )
    };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let report = PerceptualReport {
        affine_map,
        rated: count(&mut rated.iter()),
        training_rows: count(&mut training.iter().copied()),
        serrano_nets_on_their_coords: mean(&serrano_nets.theirs),
        serrano_nets_on_our_coords: mean(&serrano_nets.ours),
        serrano_nets_on_our_coords_per_attribute: serrano_nets.ours,
        attributes: vec![full_rep, soft_rep],
        frontiers: vec![ff_rep, fs_rep],
        hulls: vec![hf_rep, hs_rep],
        navigation: navigation_report,
        seconds: t0.elapsed().as_secs_f64(),
    };
    Ok(PerceptualModels {
        attributes: PerBasis::new(full_nets, soft_nets),
        frontier: PerBasis::new(frontier_full, frontier_soft),
        hull: PerBasis::new(hull_full, hull_soft),
        navigation,
        rated,
        report,
    })
}
