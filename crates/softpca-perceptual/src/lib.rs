//! # softpca-perceptual
//!
//! The perceptual layer of softpca: what a material's coordinates *look like* and where the method
//! may take them (Serrano et al. 2016 §3–4, Malpica et al. 2017 §4–5). It sits on `softpca-basis`
//! and knows nothing of editing or of the model file.
//!
//! - [`rbf`]: normalised Gaussian RBF networks, k-means centres, model selection (linfa's
//!   parameter → checked → fit shape);
//! - [`attributes`]: the 14 attributes ([`attributes::Attribute`]) and a material's 14 values
//!   ([`attributes::AttributeValues`]);
//! - [`networks`]: one basis' 14 attribute networks;
//! - [`frontier`]: the SVM frontier between the bases;
//! - [`hull`]: convex hulls as `A·x ≤ b` and the general-dimension Quickhull;
//! - [`navigation`]: moving a material between the bases;
//! - [`train`]: training all of the above on Serrano's ratings ([`train::train_perceptual`]);
//! - [`models`]: what training gives and a model set stores ([`models::PerceptualModels`]);
//! - [`serrano`]: the loaders of Serrano's ratings and networks;
//!
//! ```
//! use softpca_perceptual::attributes::Attribute;
//! // The 14 attributes in the order of Serrano et al.'s Table 1, each with its own name.
//! assert_eq!(Attribute::ALL.len(), 14);
//! let glossy: Attribute = "glossy".parse().unwrap();
//! assert_eq!(Attribute::ALL[glossy.index()], glossy);
//! ```

pub mod attributes;
pub mod frontier;
pub mod hull;
pub mod models;
pub mod navigation;
pub mod networks;
pub mod rbf;
pub mod serrano;
pub mod train;
