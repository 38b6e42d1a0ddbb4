//! The tolerances of the hull (relative to the points' scale) and the joggle amplitudes.

/// Below this distance (relative to the scale) from the span of the chosen simplex vertices the
/// points count as lower-dimensional.
pub const RANK_TOL: f64 = 1e-9;
/// How far (relative to the scale) an input point may lie outside a facet.
pub const FACET_TOL: f64 = 1e-10;
/// Joggle amplitude per attempt (relative to the scale).
pub const JOGGLE: [f64; 3] = [5e-12, 1e-10, 1e-9];

/// Distance above a facet (joggled, relative) from which a point sees it.
pub const VISIBLE_EPS: f64 = 1e-15;
/// Facets whose unperturbed vertices are affinely dependent within this width are dropped.
pub const MIN_WIDTH: f64 = 1e-9;
/// A violated facet thinner than this is a sliver (dropped); a wider one fails the attempt.
pub const SLIVER_WIDTH: f64 = 1e-5;
/// Largest difference of unit-normal components for two facets to be one.
pub const NORMAL_MERGE: f64 = 1e-8;
/// Largest dimension supported.
pub const MAX_DIM: usize = 32;
/// Largest residual (relative) at a new facet's vertices of its hyperplane from the pencil of its
/// parents before it is recomputed by elimination.
pub const PENCIL_TOL: f64 = 1e-14;
/// Smallest residual of a facet normal against the span of the others at a point for the point
/// to be a vertex.
pub(super) const VERTEX_RANK_TOL: f64 = 1e-9;
