//! # softpca-edit
//!
//! The editing layer of softpca. Attribute editing (paper §5): an [`EditSession`](session::EditSession) moves a material's
//! coordinates so that a perceptual attribute reaches a target, with argmin inside the active
//! basis' convex hull, switching between the full and soft bases with hysteresis.
//!
//! - [`brdf`] — [`EditedBrdf`](brdf::EditedBrdf): a state as a BRDF a renderer evaluates and samples, no table built;
//! - [`solver`] — the optimiser core (L-BFGS + quadratic penalty + ratio test over `A·x ≤ b`);
//! - [`switching`] — hysteresis thresholds, the offset carried across a switch (continuity);
//! - [`history`] — undo/redo;
//! - [`request`] — `NAME=VALUE` / `NAME=±D` parsing;
//! - [`energy`] — directional albedo and the no-energy-gain fix;
//! - [`nets`] — the 14 networks flattened for the inner loop;
//! - [`session`] — [`EditSession`](session::EditSession): the original, history, tables of states, save/resume;
//! - `continuation` — one edit: the constrained optimum followed from the run's start to the
//!   target in small steps (each an augmented Lagrangian on that step's level set, warm-started
//!   from the last), switching basis on the way, with the path cached for a slider drag;
//!   `reach` — one step's solve and the basis switches; `leg` — the objective in one basis;
//! - [`body`] — the body colour of a table and the rows the edit holds it on;
//! - [`models`] — [`EditModels`](models::EditModels): bases, networks, hulls, frontiers, rated materials;
//! - [`options`] — [`EditOptions`](options::EditOptions); [`outcome`] — states, [`EditOutcome`](outcome::EditOutcome), [`TargetReach`](outcome::TargetReach);
//! - [`sweep`] — the reach sweep (material × attribute × target; does a slider land, and does
//!   the material keep its look?); [`drag`] — the drag sweep (does it move smoothly?).
//!
//! ```
//! use softpca_edit::request::{EditRequest, Target};
//! use softpca_perceptual::attributes::Attribute;
//! // What a user types after `--set`: an absolute target or a change of the current value.
//! let r = EditRequest::parse("glossy=+0.2").unwrap();
//! assert_eq!(r.attribute, Attribute::Glossy);
//! assert!(matches!(r.target, Target::Relative(d) if (d - 0.2).abs() < 1e-12));
//! let mut current = [0.5; 14];
//! current[Attribute::Glossy.index()] = 0.3;
//! assert!((r.resolve(&current) - 0.5).abs() < 1e-12);
//! assert!(EditRequest::parse("shiny=0.5").is_err());
//! ```
//!
//! Loading the models a session needs (from the cache, or by training) is `softpca::setup`,
//! in the crate above this one.

pub mod body;
pub mod brdf;
mod context;
mod continuation;
pub mod drag;
pub mod energy;
pub mod error;
pub mod history;
mod leg;
pub mod models;
pub mod nets;
pub mod options;
pub mod outcome;
mod path_cache;
pub mod polytope;
mod reach;
pub mod request;
pub mod session;
pub mod solver;
pub mod sweep;
pub mod switching;
