//! Quickhull in general dimension (Barber, Dobkin & Huhdanpaa 1996, *The Quickhull algorithm for
//! convex hulls*), in f64, on joggled input, with every facet then refit to the unperturbed points
//! and checked against them.
//!
//! # Tolerance strategy
//! All tolerances are relative to the input's scale `s`, the largest `|x_k − m_k|` over points
//! and coordinates, where `m` is the centre of the bounding box; the algorithm works on
//! `y = (x − m)/s ∈ [−1, 1]^d`.
//!
//! 1. **Rank.** The initial simplex is chosen greedily (each next vertex is the point farthest
//!    from the affine span of those chosen). If that distance drops below [`RANK_TOL`] the points
//!    are lower-dimensional within tolerance: [`HullError::Degenerate`] says which dimension they
//!    span.
//! 2. **Joggle** (Qhull's `QJ`). Each coordinate is moved by a uniform random amount in
//!    `±JOGGLE[attempt]` (deterministic seeds). Duplicates, points on facets and other exact
//!    degeneracies become general position at a scale (≥ 5e-12) far above the round-off of the
//!    orientation tests (~1e-15), so Quickhull needs no facet merging: a point is above a facet
//!    when its distance exceeds [`VISIBLE_EPS`]. A new facet's hyperplane is taken from the pencil
//!    of the two facets at its horizon ridge (O(d)) when it passes through all its vertices to
//!    [`PENCIL_TOL`], else computed by elimination.
//! 3. **Refit.** Each facet of the joggled hull gets the hyperplane through its *unperturbed*
//!    vertices (Gaussian elimination with complete pivoting; its smallest pivot is the facet's
//!    *width*). A facet whose vertices are affinely dependent within [`MIN_WIDTH`] (e.g. a sliver
//!    between two copies of a point, or three points on one edge) is dropped: its constraint is
//!    implied by the facets around it. Every other facet is checked against the input points:
//!    it is kept when no point lies more than [`FACET_TOL`] outside. With the first joggle
//!    (`2√d·JOGGLE[0] ≤ FACET_TOL/4`, so d ≤ 6) only the joggled hull's vertices are checked, with
//!    `FACET_TOL/2`: every other point is inside the joggled hull, so in the unperturbed
//!    coordinates it is within `2√d·JOGGLE[0]` (plus round-off) of the hull of those vertices, and
//!    satisfies `FACET_TOL`. Otherwise all points are checked. A violated facet whose vertices are
//!    well spread (width ≥ [`SLIVER_WIDTH`]) means the joggled hull was wrong (round-off beat the
//!    joggle): the build is retried with the next, larger joggle. A violated thin facet is a tilted
//!    sliver and is dropped.
//! 4. **Merge.** Facets whose hyperplanes agree (normals within [`NORMAL_MERGE`], offsets within
//!    [`FACET_TOL`]) are one facet: a square face of a cube comes out once, not as two triangles.
//!    On points in general position nothing merges and the facets are the simplicial facets of the
//!    hull (as Qhull's triangulated output).
//! 5. **Vertices.** A point is a vertex when the facets it lies on (within [`FACET_TOL`]) have
//!    normals of full rank; of points that coincide within `FACET_TOL` the first is kept.
//!
//! So every input point satisfies every facet within `FACET_TOL · s`, and every facet passes
//! through `d` affinely independent input points.
//!
//! Files: `tolerances.rs` (the constants), `geometry.rs` (shared geometry), `graph.rs` (step 2),
//! `refit.rs` (steps 3–5), `error.rs` ([`AttemptError`]); this file runs the attempts.

pub(crate) mod error;
mod geometry;
mod graph;
mod refit;
mod tolerances;

pub use error::AttemptError;
pub use tolerances::{
    FACET_TOL, JOGGLE, MAX_DIM, MIN_WIDTH, NORMAL_MERGE, PENCIL_TOL, RANK_TOL, SLIVER_WIDTH,
    VISIBLE_EPS,
};

use self::geometry::{Dim, Dynamic, Fixed, dot, frame, initial_simplex, joggle};
use self::graph::quickhull;
use self::refit::refit;
use crate::hull::error::HullError;

/// The facets of a hull in the caller's coordinates.
#[derive(Debug)]
pub struct Facets {
    /// `m × d` unit outward normals, row-major.
    pub normals: Vec<f64>,
    /// `m` offsets: inside is `normal · x ≤ offset`.
    pub offsets: Vec<f64>,
    /// Indices of the input points that are vertices, ascending.
    pub vertices: Vec<usize>,
    /// Joggle attempts used (1 when the first succeeded).
    pub attempts: usize,
}

/// The hull of `n` points of dimension `d` stored row-major in `x` (finite, `n > d ≥ 2`; the
/// caller checks that).
pub fn hull(x: &[f64], n: usize, d: usize) -> Result<Facets, HullError> {
    debug_assert_eq!(x.len(), n * d);
    let (centre, scale) = frame(x, n, d);
    if scale == 0.0 || !scale.is_finite() {
        return Err(HullError::Degenerate {
            dim: d,
            affine_dim: 0,
        });
    }
    let y: Vec<f64> = x
        .chunks_exact(d)
        .flat_map(|p| p.iter().zip(&centre).map(|(v, c)| (v - c) / scale))
        .collect();
    let simplex = initial_simplex(&y, n, d)?;
    // The dimensions met in practice get code with `d` a constant (loops unrolled, no bounds
    // checks); the arithmetic is the same for every `d`.
    match d {
        2 => attempts(Fixed::<2>, &y, n, &simplex, &centre, scale),
        3 => attempts(Fixed::<3>, &y, n, &simplex, &centre, scale),
        4 => attempts(Fixed::<4>, &y, n, &simplex, &centre, scale),
        5 => attempts(Fixed::<5>, &y, n, &simplex, &centre, scale),
        6 => attempts(Fixed::<6>, &y, n, &simplex, &centre, scale),
        _ => attempts(Dynamic(d), &y, n, &simplex, &centre, scale),
    }
}

/// Steps 2–5 of the module docs, joggle after joggle, on the normalised points `y`.
fn attempts<Dm: Dim>(
    dm: Dm,
    y: &[f64],
    n: usize,
    simplex: &[usize],
    centre: &[f64],
    scale: f64,
) -> Result<Facets, HullError> {
    let d = dm.get();
    let attempt = |attempt: usize| -> Result<Facets, AttemptError> {
        let amp = JOGGLE[attempt];
        let z = joggle(y, amp, 0x5eed_0000 + attempt as u64);
        let raw = quickhull(&z, n, dm, simplex)?;
        let (normals, offsets, vertices) = refit(y, n, dm, simplex, &raw, amp)?;
        // Back to the caller's frame: n·(x − m)/s ≤ b  ⇔  n·x ≤ s·b + n·m.
        let offsets = offsets
            .iter()
            .zip(normals.chunks_exact(d))
            .map(|(b, nr)| scale * b + dot(nr, centre))
            .collect();
        Ok(Facets {
            normals,
            offsets,
            vertices,
            attempts: attempt + 1,
        })
    };
    let mut last = match attempt(0) {
        Ok(f) => return Ok(f),
        Err(e) => e,
    };
    for i in 1..JOGGLE.len() {
        match attempt(i) {
            Ok(f) => return Ok(f),
            Err(e) => last = e,
        }
    }
    Err(HullError::Numerical {
        joggles: JOGGLE.len(),
        max_joggle: JOGGLE[JOGGLE.len() - 1],
        last,
    })
}
