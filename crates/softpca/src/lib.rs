//! # softpca
//!
//! Soft-PCA appearance editing of measured BRDFs (Malpica et al. 2017, building on Serrano et al.
//! 2016 and Nielsen et al. 2015): change a tabulated material (MERL format) with plain-language
//! attributes — glossy, metallic, matte, … — and get back a physically plausible measured BRDF.
//!
//! A renderer's five steps: load a table, load the models, edit, evaluate (or build the table),
//! write it.
//!
//! ```no_run
//! use softpca::brdf_core::{Grid, glam::DVec3, read_merl, write_merl};
//! use softpca::{Attribute, EditOptions, EditSession, Models};
//! use std::sync::Arc;
//! # fn main() -> Result<(), softpca::Error> {
//! let table = Arc::new(read_merl("beige-fabric.binary")?);
//! let models = Models::from_cache(Grid::MERL, None)?; // trained by `softpca demo`; no data folder
//! let mut session = EditSession::new(models.edit.clone(), table, EditOptions::default())?;
//! let outcome = session.edit(Attribute::Glossy, 0.8)?;
//! let f = session.brdf().eval(DVec3::new(0.3, 0.0, 0.95), DVec3::new(-0.3, 0.1, 0.95));
//! write_merl("glossy-beige.binary", &session.table().0)?;
//! println!("glossy {:.2} → {:.2}, f = {f:?}", outcome.before[Attribute::Glossy], outcome.after[Attribute::Glossy]);
//! # Ok(()) }
//! ```
//!
//! [`Models`] come from a model file or the cache without the reference data; training is an
//! explicit call ([`Models::ensure`] with `allow_training`, or [`train::train_cached`]).
//! [`EditSession::brdf`] is the edited material as a [`brdf_core::IsotropicBrdf`] (nearest or
//! trilinear) with an importance sampler ([`edit::EditedBrdf::sampler`]), read from the basis
//! without building a table.
//!
//! This crate holds the model set (its file format and cache) and the training pipeline, and
//! re-exports the layers below it under one roof, lowest first:
//!
//! | layer | crate | modules re-exported here |
//! |---|---|---|
//! | one tabulated BRDF | `brdf-core` | [`brdf_core`] |
//! | PCA bases | `softpca-basis` | [`mapping`], [`lab`], [`basis`], [`specularity`], [`serrano_coords`], [`serrano_data`] |
//! | perceptual models | `softpca-perceptual` | [`rbf`], [`attributes`], [`frontier`], [`hull`], [`navigation`], [`perceptual`], [`serrano`], [`values`] |
//! | editing | `softpca-edit` | [`edit`] (plus [`edit::setup`], which lives here) |
//! | models and training | `softpca` | [`models`], [`train`] |
//!
//! Fitting a basis by hand:
//!
//! ```
//! use softpca::brdf_core::{BrdfTable, Grid};
//! use softpca::basis::{BasisKind, BasisParams};
//! // Six constant (Lambertian) materials of different albedo on a tiny grid.
//! let g = Grid::new(6, 6, 12).unwrap();
//! let tables: Vec<BrdfTable> = (0..6)
//!     .map(|i| {
//!         let a = 0.05 + 0.1 * i as f32;
//!         BrdfTable::constant(g, [a, a * 0.8 + 0.01 * i as f32, a * 0.5], Some(0.0))
//!     })
//!     .collect();
//! let names = ["a", "b", "c", "d", "e", "f"];
//! let set: Vec<(&str, &BrdfTable)> = names.iter().copied().zip(tables.iter()).collect();
//! let basis = BasisParams::new(BasisKind::Full).components(5).check().unwrap().fit(&set).unwrap();
//! let coeffs = basis.project(&tables[2]).unwrap();
//! let back = basis.reconstruct(&coeffs);
//! let err = basis.log_rms_error(&tables[2], &back).unwrap();
//! assert!(err < 0.05, "{err}");
//! println!("pcL = {:?}", coeffs.pcl());
//! ```

pub use brdf_core;
pub use edit::setup::{ModelRequest, Models, SetupError};
pub use error::Error;
pub use softpca_basis::basis::BasisKind;
pub use softpca_basis::{basis, lab, mapping, serrano_coords, serrano_data, specularity};
pub use softpca_edit::solver::StopReason;
pub use softpca_edit::{EditError, EditOptions, EditOutcome, EditSession, EditedBrdf};
pub use softpca_perceptual::attributes::Attribute;
pub use softpca_perceptual::values::AttributeValues;
pub use softpca_perceptual::{
    attributes, frontier, hull, navigation, perceptual, rbf, serrano, values,
};

pub mod edit {
    //! Attribute editing (paper §5): everything of `softpca-edit` (the [`EditSession`] and its
    //! solver, options, outcomes, history and sweep), plus [`setup`]: loading, or training and
    //! caching, the models a session needs.
    //!
    //! ```no_run
    //! use softpca::attributes::Attribute;
    //! use softpca::edit::setup::{ModelRequest, Models};
    //! use softpca::edit::{EditOptions, EditSession};
    //! use std::sync::Arc;
    //! # fn main() -> Result<(), Box<dyn std::error::Error>> {
    //! let data = brdf_core::data::data_dir()?;
    //! let models = Models::ensure(
    //!     &ModelRequest { data_dir: data, grid: brdf_core::Grid::MERL, cache_dir: None, allow_training: true },
    //!     &mut |m| eprintln!("{m}"),
    //! )?;
    //! let table = Arc::new(brdf_core::read_merl("beige-fabric.binary")?);
    //! let mut s = EditSession::new(models.edit.clone(), table, EditOptions::default())?;
    //! let out = s.edit(Attribute::Glossy, 0.8)?;
    //! println!("glossy {:.2} → {:.2} via {:?}", out.before[8], out.after[8], out.basis_path);
    //! let (edited, _energy) = s.table();
    //! brdf_core::write_merl("glossy-beige.binary", &edited)?;
    //! s.undo();
    //! # Ok(()) }
    //! ```
    pub use softpca_edit::*;
    pub mod setup;
}
mod error;
pub mod models;
pub mod train;
