//! The navigation stage: the closed-form affine maps measured, the RBF navigation networks selected
//! and trained, and every path (reproject, affine, selected RBF, the paper's RBF) evaluated at table
//! level on the MERL materials near the frontier, which gives the default method.

use super::error::PerceptualError;
use super::params::PerceptualParams;
use super::rated::{RatedBrdf, TrainedBases};
use super::report::{NavigationNetReport, NavigationPathReport, NavigationReport};
use crate::hull::ConvexHull;
use crate::navigation::{
    self, AffineNavigation, Landing, NavigationMethod, NavigationModels, RbfNavigation,
};
use crate::rbf::{self, Fit, ParamGuard, RbfNetwork, RbfParams};
use linfa::DatasetBase;
use ndarray::Array2;
use rayon::prelude::*;
use softpca_basis::basis::{BasisKind, Coefficients, NUM_COORDS, PerBasis};
use std::time::Instant;

/// Navigation models and their report. `hulls` are the attribute-training hulls of the bases (a
/// path from `from` lands in `hulls[from.other()]`).
pub(super) fn train_navigation(
    set: TrainedBases<'_>,
    rated: &[RatedBrdf],
    hulls: PerBasis<&ConvexHull>,
    params: &PerceptualParams,
) -> Result<(NavigationModels, NavigationReport), PerceptualError> {
    let affine = AffineNavigation::measure(set.bases.full, set.bases.soft, probe_step(rated))?;
    let (rbf_sel, rbf_paper, nets) = train_navigation_nets(rated, params)?;
    let near = near_frontier(rated, params.near_frontier_specularity)?;
    let max_diff = affine_vs_reproject(set, &affine, &near)?;
    let mut paths = Vec::new();
    for from in BasisKind::BOTH {
        let hull_to = hulls[from.other()];
        let rp = |c: &Coefficients| {
            navigation::reproject(set.bases[from], set.bases[from.other()], c)
                .map_err(PerceptualError::from)
        };
        paths.push(evaluate_path(
            from,
            "reproject",
            set,
            &near,
            hull_to,
            &rp,
            5,
        )?);
        let am = affine.from(from);
        let af = |c: &Coefficients| Ok(am.apply(c));
        paths.push(evaluate_path(
            from, "affine", set, &near, hull_to, &af, 2001,
        )?);
        let rs = |c: &Coefficients| Ok(rbf_sel.apply(from, c));
        paths.push(evaluate_path(
            from,
            "rbf-selected",
            set,
            &near,
            hull_to,
            &rs,
            2001,
        )?);
        let rpp = |c: &Coefficients| Ok(rbf_paper.apply(from, c));
        paths.push(evaluate_path(
            from,
            "rbf-paper",
            set,
            &near,
            hull_to,
            &rpp,
            2001,
        )?);
    }
    let (default_method, justification) = choose_default(&paths, max_diff);
    let models = NavigationModels {
        affine,
        rbf: Some(rbf_sel),
        default_method,
        landing: Landing::RelaxConstraints,
    };
    let report = NavigationReport {
        paths,
        nets,
        affine_vs_reproject_max_coeff_diff: max_diff,
        default_method,
        landing: Landing::RelaxConstraints,
        justification,
    };
    Ok((models, report))
}

/// The probe step of [`AffineNavigation::measure`]: a tenth of the MERL materials' mean |first
/// PC, green channel| in the full basis, at least 1e-3.
pub(super) fn probe_step(rated: &[RatedBrdf]) -> f64 {
    let v: Vec<f64> = rated
        .iter()
        .filter(|r| r.from_table)
        .map(|r| r.full.rgb()[0][1].abs())
        .collect();
    (0.1 * v.iter().sum::<f64>() / v.len().max(1) as f64).max(1e-3)
}

/// The MERL materials (from tables) with specularity below `threshold`: where navigation happens.
pub(super) fn near_frontier(
    rated: &[RatedBrdf],
    threshold: f64,
) -> Result<Vec<&RatedBrdf>, PerceptualError> {
    let near: Vec<&RatedBrdf> = rated
        .iter()
        .filter(|r| r.from_table && r.specularity < threshold)
        .collect();
    if near.is_empty() {
        return Err(PerceptualError::NoMaterialNearFrontier { threshold });
    }
    Ok(near)
}

/// Largest |affine − reproject| RGB coefficient difference over `near`, both directions.
fn affine_vs_reproject(
    set: TrainedBases<'_>,
    affine: &AffineNavigation,
    near: &[&RatedBrdf],
) -> Result<f64, PerceptualError> {
    let mut max_diff = 0.0f64;
    for from in BasisKind::BOTH {
        let (src, dst) = (set.bases[from], set.bases[from.other()]);
        let am = affine.from(from);
        for r in near {
            let c = *r.coefficients(from);
            let a = am.apply(&c);
            let b = navigation::reproject(src, dst, &c)?;
            for k in 0..NUM_COORDS {
                for ch in 0..3 {
                    max_diff = max_diff.max((a.rgb()[k][ch] - b.rgb()[k][ch]).abs());
                }
            }
        }
    }
    Ok(max_diff)
}

/// The default method — affine, unless it is worse than the selected RBF in a direction (median
/// table-level error) — and the report's one-line justification.
pub(super) fn choose_default(
    paths: &[NavigationPathReport],
    max_diff: f64,
) -> (NavigationMethod, String) {
    let med = |from: BasisKind, p: &str| {
        paths
            .iter()
            .find(|r| r.from == from && r.path == p)
            .map_or(f64::NAN, |r| r.median)
    };
    let affine_worse = BasisKind::BOTH
        .iter()
        .any(|&f| med(f, "affine") > med(f, "rbf-selected"));
    let default_method = if affine_worse {
        NavigationMethod::Rbf
    } else {
        NavigationMethod::Affine
    };
    let justification = format!(
        "median table-level log RMS near the frontier: full→soft affine {:.3} / reproject {:.3} / \
         rbf {:.3} / rbf-paper {:.3}; soft→full affine {:.3} / reproject {:.3} / rbf {:.3} / \
         rbf-paper {:.3}; affine equals reprojection to {:.1e} in coefficients at RBF-like cost",
        med(BasisKind::Full, "affine"),
        med(BasisKind::Full, "reproject"),
        med(BasisKind::Full, "rbf-selected"),
        med(BasisKind::Full, "rbf-paper"),
        med(BasisKind::Soft, "affine"),
        med(BasisKind::Soft, "reproject"),
        med(BasisKind::Soft, "rbf-selected"),
        med(BasisKind::Soft, "rbf-paper"),
        max_diff
    );
    (default_method, justification)
}

/// Median; 0 for an empty set (e.g. no landing point outside the hull).
pub(super) fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The selected and the paper's RBF navigation networks of both directions, and their reports.
fn train_navigation_nets(
    rated: &[RatedBrdf],
    params: &PerceptualParams,
) -> Result<(RbfNavigation, RbfNavigation, Vec<NavigationNetReport>), PerceptualError> {
    let xf = Array2::from_shape_fn((rated.len(), 5), |(i, k)| rated[i].x(BasisKind::Full)[k]);
    let xs = Array2::from_shape_fn((rated.len(), 5), |(i, k)| rated[i].x(BasisKind::Soft)[k]);
    let (f2s_selected, f2s_paper, f2s) = train_navigation_net(BasisKind::Full, &xf, &xs, params)?;
    let (s2f_selected, s2f_paper, s2f) = train_navigation_net(BasisKind::Soft, &xs, &xf, params)?;
    let selected = RbfNavigation {
        full_to_soft: f2s_selected,
        soft_to_full: s2f_selected,
    };
    let paper = RbfNavigation {
        full_to_soft: f2s_paper,
        soft_to_full: s2f_paper,
    };
    Ok((selected, paper, vec![f2s, s2f]))
}

/// One direction's networks: the grid's best (`xin` → `xout`) and the paper's configuration.
fn train_navigation_net(
    from: BasisKind,
    xin: &Array2<f64>,
    xout: &Array2<f64>,
    params: &PerceptualParams,
) -> Result<(RbfNetwork, RbfNetwork, NavigationNetReport), PerceptualError> {
    let sel = rbf::select(&params.navigation_grid, xin.view(), xout.view())?;
    let b = sel.best().clone();
    let chosen = RbfParams::new(b.n_centres, b.sigma)
        .ridge(b.ridge)
        .seed(params.seed)
        .check()?;
    let (pc, ps) = params.navigation_paper;
    let paper_p = RbfParams::new(pc.min(xin.nrows()), ps)
        .ridge(1e-8)
        .seed(params.seed)
        .check()?;
    let paper_holdout = rbf::repeated_holdout(
        &paper_p,
        xin.view(),
        xout.view(),
        params.navigation_grid.repetitions,
        params.navigation_grid.validation_fraction,
        params.navigation_grid.seed,
    )?;
    let ds = DatasetBase::new(xin.clone(), xout.clone());
    let selected = chosen.fit(&ds)?;
    let paper = paper_p.fit(&ds)?;
    let report = NavigationNetReport {
        from,
        chosen: (b.n_centres, b.sigma, b.ridge),
        holdout: b.scores,
        paper_holdout,
    };
    Ok((selected, paper, report))
}

/// Per-call timing (µs): median of `reps` batches.
fn time_us<F: FnMut()>(mut f: F, reps: usize) -> f64 {
    let mut v: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    median(&mut v)
}

/// The table-level errors of one path (`nav`) from `from` on the `near` materials, the landing
/// points' position against `hull_to` and the path's time per call.
#[allow(clippy::too_many_arguments)]
fn evaluate_path(
    from: BasisKind,
    label: &str,
    set: TrainedBases<'_>,
    near: &[&RatedBrdf],
    hull_to: &ConvexHull,
    nav: &(dyn Fn(&Coefficients) -> Result<Coefficients, PerceptualError> + Sync),
    timing_reps: usize,
) -> Result<NavigationPathReport, PerceptualError> {
    let (src, dst) = (set.bases[from], set.bases[from.other()]);
    type PerMaterial = Result<(f64, f64, Option<f64>, String), PerceptualError>;
    let results: Vec<PerMaterial> = near
        .par_iter()
        .map(|r| {
            let c = *r.coefficients(from);
            let out = nav(&c)?;
            let err = navigation::table_level_error(src, &c, dst, &out)?;
            let x: Vec<f64> = out.pcl().iter().map(|v| v / 100.0).collect();
            let (err_proj, dist) = if hull_to.contains(&x, ConvexHull::TOLERANCE) {
                (err, None)
            } else {
                let p = hull_to.project(&x);
                let pcl: [f64; NUM_COORDS] = std::array::from_fn(|k| p.point[k] * 100.0);
                let moved = out.with_pcl(pcl);
                (
                    navigation::table_level_error(src, &c, dst, &moved)?,
                    Some(p.distance),
                )
            };
            Ok((err, err_proj, dist, r.name.clone()))
        })
        .collect();
    let mut errs = Vec::new();
    let mut errs_proj = Vec::new();
    let mut dists = Vec::new();
    let mut worst = (f64::NEG_INFINITY, String::new());
    for r in results {
        let (e, ep, d, name) = r?;
        if e > worst.0 {
            worst = (e, name);
        }
        errs.push(e);
        errs_proj.push(ep);
        if let Some(d) = d {
            dists.push(d);
        }
    }
    let n = errs.len();
    let mean = errs.iter().sum::<f64>() / n.max(1) as f64;
    let outside = dists.len() as f64 / n.max(1) as f64;
    let c0 = *near[0].coefficients(from);
    let time = time_us(
        || {
            let _ = std::hint::black_box(nav(std::hint::black_box(&c0)));
        },
        timing_reps,
    );
    Ok(NavigationPathReport {
        from,
        path: label.to_string(),
        materials: n,
        median: median(&mut errs),
        mean,
        worst: worst.0,
        worst_material: worst.1,
        outside_hull: outside,
        median_projected_into_hull: median(&mut errs_proj),
        median_hull_distance: median(&mut dists),
        time_us: time,
    })
}

#[cfg(test)]
mod tests {
    use super::super::rated::synthetic;
    use super::*;

    #[test]
    fn median_of_odd_even_and_empty_sets() {
        assert_eq!(median(&mut []), 0.0);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&mut [-1.0]), -1.0);
    }

    #[test]
    fn near_frontier_keeps_the_diffuse_materials_from_tables() {
        let mut rated = vec![
            synthetic::brdf("a", [0.1; 5], 1.0),
            synthetic::brdf("b", [0.2; 5], 3.0),
            synthetic::brdf("c", [0.3; 5], 0.5),
        ];
        rated[2].from_table = false;
        let near = near_frontier(&rated, 2.0).unwrap();
        assert_eq!(near.len(), 1);
        assert_eq!(near[0].name, "a");
        let e = near_frontier(&rated, 0.5).unwrap_err();
        assert!(
            matches!(
                e,
                PerceptualError::NoMaterialNearFrontier { threshold: 0.5 }
            ),
            "{e}"
        );
        assert!(
            e.to_string().contains("no MERL material near the frontier"),
            "{e}"
        );
    }

    #[test]
    fn probe_step_is_a_tenth_of_the_mean_first_green_coefficient() {
        let at = |g: f64, table: bool| {
            let mut b = synthetic::brdf("x", [0.5; 5], 1.0);
            let mut rgb = [[0.0; 3]; NUM_COORDS];
            rgb[0] = [9.0, g, 9.0];
            b.full = Coefficients::from_rgb(rgb);
            b.from_table = table;
            b
        };
        // |−0.2| and 0.6 average to 0.4; the synthesised BRDF is ignored.
        let rated = [at(-0.2, true), at(0.6, true), at(100.0, false)];
        assert!((probe_step(&rated) - 0.04).abs() < 1e-15);
        assert_eq!(probe_step(&[at(1e-6, true)]), 1e-3);
        assert_eq!(probe_step(&[]), 1e-3);
    }

    fn path(from: BasisKind, p: &str, median: f64) -> NavigationPathReport {
        NavigationPathReport {
            from,
            path: p.to_string(),
            materials: 1,
            median,
            mean: median,
            worst: median,
            worst_material: String::new(),
            outside_hull: 0.0,
            median_projected_into_hull: median,
            median_hull_distance: 0.0,
            time_us: 1.0,
        }
    }

    #[test]
    fn the_default_is_affine_unless_the_rbf_beats_it() {
        let paths = |soft_affine: f64| {
            let mut v = Vec::new();
            for (from, affine) in [(BasisKind::Full, 0.1), (BasisKind::Soft, soft_affine)] {
                v.push(path(from, "reproject", 0.1));
                v.push(path(from, "affine", affine));
                v.push(path(from, "rbf-selected", 0.3));
                v.push(path(from, "rbf-paper", 0.4));
            }
            v
        };
        let (m, why) = choose_default(&paths(0.2), 2e-9);
        assert_eq!(m, NavigationMethod::Affine);
        assert!(
            why.starts_with(
                "median table-level log RMS near the frontier: full→soft affine 0.100 / \
                 reproject 0.100 / rbf 0.300 / rbf-paper 0.400; soft→full affine 0.200"
            ),
            "{why}"
        );
        assert!(why.contains("to 2.0e-9 in coefficients"), "{why}");
        let (m, _) = choose_default(&paths(0.35), 0.0);
        assert_eq!(m, NavigationMethod::Rbf);
        // A missing path compares as NaN: never worse.
        let (m, why) = choose_default(&[], 0.0);
        assert_eq!(m, NavigationMethod::Affine);
        assert!(why.contains("affine NaN"), "{why}");
    }
}
