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

#[cfg(test)]
mod tests {
    use super::super::rated::synthetic;
    use super::*;

    #[test]
    fn the_hull_stage_builds_the_training_hull_and_counts_the_rated_one() {
        // A 5-simplex (origin and 0.6·e_k) with interior points: 6 facets, 6 vertices.
        let mut pts: Vec<[f64; 5]> = vec![[0.0; 5]];
        for k in 0..5 {
            let mut p = [0.0; 5];
            p[k] = 0.6;
            pts.push(p);
        }
        pts.push([0.05; 5]);
        pts.push([0.1, 0.05, 0.05, 0.1, 0.02]);
        let mut rated: Vec<RatedBrdf> = pts
            .iter()
            .enumerate()
            .map(|(i, x)| synthetic::brdf(&format!("m{i}"), *x, 1.0))
            .collect();
        let training: Vec<&RatedBrdf> = rated.iter().collect();
        let (hull, report) = build_hull(BasisKind::Full, &training, &rated).unwrap();
        assert_eq!((report.facets, report.vertices, report.points), (6, 6, 8));
        assert_eq!(report.facets_all_rated, 6);
        assert_eq!(hull.facet_count(), 6);
        assert!(hull.contains(&[0.1; 5], ConvexHull::TOLERANCE));
        assert!(!hull.contains(&[0.2; 5], ConvexHull::TOLERANCE));
        // A rated point beyond the facet Σx = 0.6 only: its 5 ridges become facets (6 − 1 + 5).
        rated.push(synthetic::brdf("out", [0.2; 5], 1.0));
        let training: Vec<&RatedBrdf> = rated[..8].iter().collect();
        let (_, report) = build_hull(BasisKind::Full, &training, &rated).unwrap();
        assert_eq!((report.facets, report.facets_all_rated), (6, 10));
        // The soft coordinates (0.5·x + 0.1) are an affine image: the same combinatorics.
        let (_, soft) = build_hull(BasisKind::Soft, &training, &rated).unwrap();
        assert_eq!(
            (soft.basis, soft.facets, soft.facets_all_rated),
            (BasisKind::Soft, 6, 10)
        );
    }
}
