//! The hull stage: the convex hull of a basis' attribute-training rows (Serrano's editor's choice:
//! edits stay where the networks have data), with the hull of all rated BRDFs reported beside it.

use super::error::PerceptualError;
use super::rated::RatedBrdf;
use super::report::HullReport;
use crate::hull::ConvexHull;
use softpca_basis::basis::BasisKind;

/// The hull of the training rows in `kind`'s pcL/100 and its report.
pub(super) fn build_hull(
    kind: BasisKind,
    training: &[&RatedBrdf],
    rated: &[RatedBrdf],
) -> Result<(ConvexHull, HullReport), PerceptualError> {
    let pts: Vec<[f64; 5]> = training.iter().map(|r| r.x(kind)).collect();
    let h = ConvexHull::build5(&pts)?;
    let all: Vec<[f64; 5]> = rated.iter().map(|r| r.x(kind)).collect();
    let ha = ConvexHull::build5(&all)?;
    let report = HullReport {
        basis: kind,
        points: pts.len(),
        facets: h.facet_count(),
        vertices: h.vertex_count(),
        build_ms: h.build_seconds() * 1e3,
        facets_all_rated: ha.facet_count(),
    };
    Ok((h, report))
}
