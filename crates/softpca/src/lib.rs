//! # softpca
//!
//! Soft-PCA appearance editing of measured BRDFs (Malpica et al. 2017, building on Serrano et al.
//! 2016 and Nielsen et al. 2015).
//!
//! - [`mapping`]: cosine map, log-relative mapping and its inverse, fast `exp`/`ln`;
//! - [`basis`]: [`basis::Basis`] — fit (median, offset, Gram-matrix SVD), project (Tikhonov η = 40)
//!   to 5 × 3 [`basis::Coefficients`] (with pcL), reconstruct, log-space residual;
//! - [`lab`]: RGB ↔ XYZ ↔ L*a*b* on coefficient triples;
//! - [`specularity`]: the most significant direction and the specularity measure (threshold 0.4);
//! - [`serrano_coords`]: Serrano et al.'s published pcL, sign alignment and correlation;
//! - [`models`]: [`models::ModelSet`] (both bases, versioned file, cache);
//! - [`train`]: the training pipeline ([`train::train_bases`]).
//!
//! ```
//! use brdf_core::{BrdfTable, Grid};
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

pub mod attributes;
pub mod basis;
pub mod edit;
pub mod frontier;
pub mod hull;
pub mod lab;
pub mod mapping;
pub mod models;
pub mod navigation;
mod ordered;
mod pca_kernels;
pub mod perceptual;
pub mod rbf;
pub mod serrano;
pub mod serrano_coords;
pub mod specularity;
#[cfg(test)]
mod testutil;
pub mod train;
mod train_io;
