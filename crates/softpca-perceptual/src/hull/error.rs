//! Why a hull could not be built.

#[cfg(feature = "train")]
use crate::hull::quickhull::error::AttemptError;

/// Why a hull could not be built.
#[derive(Debug, thiserror::Error)]
pub enum HullError {
    /// No points at all.
    #[error("convex hull input: no points")]
    NoPoints,
    /// The points' dimension is below 2 or above `quickhull::MAX_DIM`.
    #[error("convex hull input: dimension {dim} outside 2..={max}")]
    Dimension {
        /// Dimension of the first point.
        dim: usize,
        /// `quickhull::MAX_DIM`.
        max: usize,
    },
    /// Fewer than dimension + 1 points.
    #[error("convex hull input: {points} points cannot span {dim} dimensions")]
    TooFewPoints {
        /// Points given.
        points: usize,
        /// Their dimension.
        dim: usize,
    },
    /// A point's dimension differs from the first point's.
    #[error("convex hull input: point {index} has {len} coordinates, expected {dim}")]
    Ragged {
        /// The point.
        index: usize,
        /// Its coordinates.
        len: usize,
        /// The first point's dimension.
        dim: usize,
    },
    /// A point has a NaN or infinite coordinate.
    #[error("convex hull input: point {index} is not finite")]
    NonFinite {
        /// The point.
        index: usize,
    },
    /// The points lie in a lower-dimensional affine subspace (within
    /// `quickhull::RANK_TOL` of their coordinate range), so they have no full-dimensional hull.
    #[error(
        "convex hull: the points span only a {affine_dim}-dimensional affine subspace of \
         {dim}-D space (a {dim}-D hull needs full dimension)"
    )]
    Degenerate {
        /// Dimension of the points.
        dim: usize,
        /// Dimension of the affine subspace they span.
        affine_dim: usize,
    },
    /// Round-off defeated every joggle (see `hull::quickhull`); not seen on real inputs.
    #[cfg(feature = "train")]
    #[error(
        "convex hull: numerical failure: no consistent hull after {joggles} joggles up to \
         {max_joggle:e}: {last}"
    )]
    Numerical {
        /// Joggles tried (`quickhull::JOGGLE`).
        joggles: usize,
        /// The largest joggle amplitude.
        max_joggle: f64,
        /// Why the last one failed.
        last: AttemptError,
    },
    /// Qhull reported an error (only with the `qhull` feature).
    #[cfg(feature = "qhull")]
    #[error("qhull: {0}")]
    Qhull(String),
    /// The deserialised hull is inconsistent.
    #[error("convex hull: {0}")]
    Corrupt(String),
}
