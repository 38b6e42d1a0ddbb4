//! # softpca-basis
//!
//! The PCA layer of softpca (Malpica et al. 2017, building on Serrano et al. 2016 and Nielsen et al.
//! 2015): everything that turns a tabulated BRDF into the few coordinates the method edits, and
//! back. It depends on `brdf-core` only; the perceptual models, the editor and training sit in the
//! crates above it (`softpca-perceptual`, `softpca-edit`, `softpca`).
//!
//! - [`mapping`]: cosine map, log-relative mapping and its inverse, fast `exp`/`ln`;
//! - [`basis`]: [`basis::Basis`] — fit (median, offset, Gram-matrix SVD), project (Tikhonov η = 40)
//!   to 5 × 3 [`basis::Coefficients`] (with pcL), reconstruct, log-space residual; [`basis::BasisKind`]
//!   and [`basis::PerBasis`] (one value per basis);
//! - [`lab`]: RGB ↔ XYZ ↔ L*a*b* on coefficient triples;
//! - [`specularity`]: the most significant direction and the specularity measure (threshold 0.4);
//! - [`serrano_coords`]: Serrano et al.'s published pcL, sign alignment and correlation;
//! - [`serrano_data`]: where Serrano's files are, the names they use, their projections file;
//! - [`ordered`]: deterministic parallel reductions.
//!
//! ```
//! use brdf_core::{table::BrdfTable, merl::Grid};
//! use softpca_basis::basis::{BasisKind, BasisParams};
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

pub mod basis;
pub mod lab;
pub mod mapping;
pub mod ordered;
pub mod serrano_coords;
pub mod serrano_data;
pub mod specularity;
#[cfg(any(test, feature = "testutil"))]
#[doc(hidden)]
pub mod testutil;
