//! # brdf-core
//!
//! Everything about one tabulated isotropic BRDF, with no machine learning and no GUI:
//!
//! - [`merl`]: the MERL grid, colour scales and the cell ↔ angle mapping (the only place they live);
//! - [`bxdf`]: [`bxdf::Bxdf`], what a renderer calls (`eval`, `sample`, `pdf`, outgoing direction
//!   first, as pbrt-v4's `BxDF`), implemented by every BRDF here;
//! - [`coords`]: Rusinkiewicz half/difference ↔ local-frame direction pairs;
//! - [`table`]: [`table::BrdfTable`], a grid-generic 3-channel table with an invalid-cell mask, nearest and
//!   trilinear lookup, and [`table::tabulate`] for any [`table::IsotropicBrdf`] source;
//! - [`io`]: MERL `.binary` read/write (validated, typed errors, atomic writes);
//! - [`nbrdf`]: the neural BRDFs of the 100 MERL materials (SIMD tabulation kernel);
//! - [`analytic`]: the SGD and ABC analytic fits of the same materials;
//! - [`sources`]: [`sources::ReferenceSources`] — tabulate any reference material by name;
//! - [`render`]: the CPU reference sphere renderer (linear EXR, sRGB PNG);
//! - [`pathtrace`]: the same sphere under an HDR environment, Monte Carlo with MIS (BRDF and
//!   environment sampling), bit-reproducible per pixel;
//! - [`sampling`]: importance sampling of a table (`sample(wo, u)`, exact `pdf`) for renderers,
//!   and the χ² test that checks it;
//! - [`hdr_image`]: linear-RGB images from OpenEXR, size-checked before allocation;
//! - [`grid_trig`]: cached per-grid trigonometry and the closed-form canonical cell directions;
//! - [`envmap`]: HDR lat-long environment maps (EXR, synthetic skies) and their importance sampling;
//! - [`data`]: where the reference data lives (`SOFTPCA_DATA`, else `../shared/data`);
//! - [`skip`]: visible test skips (missing data fails unless `SOFTPCA_ALLOW_SKIP=1`).
//!
//! ```
//! use brdf_core::bxdf::Bxdf;
//! use brdf_core::{table::BrdfTable, merl::Grid};
//! use glam::DVec3;
//! // A Lambertian table with albedo 0.5 on a coarse grid, horizon-masked.
//! let rho = 0.5f32;
//! let t = BrdfTable::constant(Grid::COARSE, [rho / std::f32::consts::PI; 3], Some(0.0));
//! let f = t.eval(DVec3::new(0.2, 0.1, 0.97), DVec3::new(-0.3, 0.2, 0.93));
//! assert!((f[0] - rho / std::f32::consts::PI).abs() < 1e-7);
//! ```

//! # Using the library from a renderer
//!
//! Read a table, build its importance sampler ([`sampling::TableSampler`]) and use
//! `sample`/`pdf`/`eval` in a Monte Carlo integrator; here it estimates the directional albedo
//! of a coarse Lambertian table written to and read back from a MERL file, against the table's
//! own quadrature:
//!
//! ```
//! use brdf_core::bxdf::Bxdf;
//! use brdf_core::sampling::{SamplerOptions, TableSampler, rng::SplitMix64};
//! use brdf_core::{table::BrdfTable, merl::Grid, io::read_merl, io::write_merl};
//! use glam::DVec3;
//! use std::sync::Arc;
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("grey.binary");
//! write_merl(&path, &BrdfTable::constant(Grid::COARSE, [0.18; 3], Some(0.0)))?;
//! let table = Arc::new(read_merl(&path)?);
//! let sampler = TableSampler::new(table.clone(), &SamplerOptions::default());
//! let wo = DVec3::new(0.6, 0.0, 0.8);
//! let mut rng = SplitMix64::new(7);
//! let n = 50_000;
//! let mut albedo = 0.0;
//! for _ in 0..n {
//!     if let Some(s) = sampler.sample(wo, rng.next_2d()) {
//!         albedo += s.weight()[0] / n as f64; // f·cos θi / pdf
//!     }
//! }
//! let quadrature = table.directional_albedo(wo, 256)[0];
//! assert!((albedo - quadrature).abs() < 0.01 * quadrature, "{albedo} vs {quadrature}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// Index loops over RGB channels and SIMD lanes read more clearly as ranges.
#![allow(clippy::needless_range_loop)]

pub mod analytic;
pub mod bxdf;
pub mod coords;
pub mod data;
pub mod envmap;
pub mod grid_trig;
pub mod hdr_image;
pub mod io;
pub mod merl;
pub mod nbrdf;
pub mod pathtrace;
pub mod render;
pub mod rgl;
pub mod sampling;
pub mod skip;
pub mod sources;
pub mod table;

/// Re-export of the vector library used in the API (`glam::DVec3` for local-frame directions).
pub use glam;
