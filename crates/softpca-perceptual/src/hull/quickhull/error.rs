//! Why one joggled attempt failed.

/// Why one joggled attempt failed: round-off broke the facet graph or the refit (the next, larger
/// joggle usually succeeds; [`HullError::Numerical`](crate::hull::HullError::Numerical) carries the last one).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AttemptError {
    /// A facet of the initial simplex holds a vertex that is not in the simplex (internal).
    #[error("initial simplex")]
    InitialSimplex,
    /// A new facet's vertices are affinely dependent after joggling.
    #[error("degenerate joggled facet {0:?}")]
    DegenerateFacet(Vec<u32>),
    /// A horizon neighbour does not link back to the visible facet.
    #[error("horizon facet does not point back")]
    HorizonFacet,
    /// The cone of new facets has an odd number of ridges.
    #[error("odd number of cone ridges")]
    OddConeRidges,
    /// A cone ridge was found in more than two new facets.
    #[error("cone ridge shared by more than two facets")]
    RidgeSharedByMore,
    /// A cone ridge has no partner.
    #[error("cone ridge not shared by exactly two facets")]
    RidgeUnpaired,
    /// A point lies outside a facet wider than a sliver after the refit.
    #[error("a point lies {violation:e} (relative) outside a facet of width {width:e}")]
    PointOutside {
        /// Relative violation.
        violation: f64,
        /// Relative width of the facet.
        width: f64,
    },
    /// The refit kept no more facets than the dimension.
    #[error("only {0} facets survived the refit")]
    TooFewFacets(usize),
}
