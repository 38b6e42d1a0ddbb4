//! Attribute editing (paper §5): an [`EditSession`](session::EditSession) moves a material's
//! coordinates so that a perceptual attribute reaches a target, with argmin inside the active
//! basis' convex hull, switching between the full and soft bases with hysteresis.
//!
//! - [`solver`] — the optimiser core (L-BFGS + quadratic penalty + ratio test over `A·x ≤ b`);
//! - [`switching`] — hysteresis thresholds, the offset carried across a switch (continuity);
//! - [`history`] — undo/redo;
//! - [`request`] — `NAME=VALUE` / `NAME=±D` parsing;
//! - [`energy`] — directional albedo and the no-energy-gain fix;
//! - [`nets`] — the 14 networks flattened for the inner loop;
//! - [`session`] — [`EditSession`]: the original, history, tables of states, save/resume;
//! - `reach` — one edit: the reach phase (targets alone, basis switches, segment search) and
//!   the hold phase (augmented Lagrangian on the targets' level set); `leg` — its objective;
//! - [`models`] — [`EditModels`]: bases, networks, hulls, frontiers, rated materials;
//! - [`options`] — [`EditOptions`]; [`outcome`] — states, [`EditOutcome`], [`TargetReach`];
//! - [`linear_nav`] — closed-form navigation between the bases;
//! - [`setup`] — loading (or training and caching) the models a session needs;
//! - [`sweep`] — the reach sweep (material × attribute × target; does a slider land?).
//!
//! ```no_run
//! use softpca::attributes::Attribute;
//! use softpca::edit::setup::{ModelRequest, ensure_models};
//! use softpca::edit::{EditOptions, EditSession};
//! use std::sync::Arc;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let data = brdf_core::data::data_dir()?;
//! let models = ensure_models(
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

pub mod energy;
pub mod history;
mod leg;
pub mod linear_nav;
pub mod models;
pub mod nets;
pub mod options;
pub mod outcome;
mod reach;
pub mod request;
pub mod session;
pub mod setup;
pub mod solver;
pub mod sweep;
pub mod switching;

pub use linear_nav::LinearNav;
pub use models::{BasisExtras, EditModels, FrontierFn};
pub use options::{EditOptions, StartBasis};
pub use outcome::{
    EditOutcome, EditRun, EditState, PathPoint, ReachLimit, StartInfo, StateEvaluation,
    SwitchEvent, SwitchReason, TargetReach,
};
pub use session::{EditError, EditSession, SavedSession};
pub use solver::{Polytope, Vec5};
pub use switching::Hysteresis;
