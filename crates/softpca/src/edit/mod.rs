//! Attribute editing (paper §5): an [`EditSession`](session::EditSession) moves a material's
//! coordinates so that a perceptual attribute reaches a target, with argmin inside the active
//! basis' convex hull, switching between the full and soft bases with hysteresis.
//!
//! - [`solver`]: the optimiser core (L-BFGS + quadratic penalty + ratio test over `A·x ≤ b`);
//! - [`switching`]: hysteresis thresholds, the continuity blend of the two bases' predictions;
//! - [`history`]: undo/redo;
//! - [`request`]: `NAME=VALUE` / `NAME=±D` parsing;
//! - [`energy`]: directional albedo and the no-energy-gain fix;
//! - [`nets`]: the 14 networks flattened for the inner loop;
//! - [`session`]: [`EditSession`], [`EditModels`], states, outcomes, switch events.

pub mod energy;
pub mod history;
pub mod nets;
pub mod request;
pub mod session;
pub mod setup;
pub mod solver;
pub mod switching;

pub use session::{
    BasisExtras, EditError, EditModels, EditOptions, EditOutcome, EditSession, EditState,
    PathPoint, SavedSession, StartBasis, StartInfo, SwitchEvent,
};
pub use solver::{Polytope, Vec5};
pub use switching::Hysteresis;
