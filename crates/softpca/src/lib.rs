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
//! use brdf_core::bxdf::Bxdf;
//! use brdf_core::{merl::Grid, glam::DVec3, io::read_merl, io::write_merl};
//! use softpca::setup::Models;
//! use softpca::{Attribute, EditOptions, EditSession};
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
//! [`setup::Models`] come from a model file or the cache without the reference data; training is
//! an explicit call ([`setup::Models::ensure`] with `allow_training`, or
//! [`train::train_cached`]). [`EditSession::brdf`] is the edited material as a
//! [`brdf_core::table::IsotropicBrdf`] (nearest or trilinear) with an importance sampler
//! ([`EditedBrdf::sampler`]), read from the basis without building a table.
//!
//! This crate holds the model set ([`models`]: its file format and cache), the training pipeline
//! ([`train`]) and the loading of the models a session needs ([`setup`]). Its root re-exports the
//! few types an editing program names; everything else is used from the layer crate that owns
//! it, through that crate's modules, lowest first:
//!
//! | layer | crate |
//! |---|---|
//! | one tabulated BRDF | `brdf-core` (re-exported as [`brdf_core`]) |
//! | PCA bases, pcL, specularity | `softpca-basis` |
//! | attribute networks, frontiers, hulls, navigation | `softpca-perceptual` |
//! | the editing session and its solver | `softpca-edit` |
//! | models and training | `softpca` |
//!
//! Fitting a basis by hand:
//!
//! ```
//! use brdf_core::{table::BrdfTable, merl::Grid};
//! use softpca::BasisKind;
//! use softpca_basis::basis::BasisParams;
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
pub use error::Error;
pub use softpca_basis::basis::BasisKind;
pub use softpca_edit::brdf::EditedBrdf;
pub use softpca_edit::error::EditError;
pub use softpca_edit::options::{EditOptions, Pins};
pub use softpca_edit::outcome::{EditOutcome, ReachLimit};
pub use softpca_edit::session::EditSession;
pub use softpca_edit::solver::StopReason;
pub use softpca_perceptual::attributes::Attribute;
pub use softpca_perceptual::attributes::AttributeValues;

mod error;
pub mod models;
pub mod setup;
pub mod train;
