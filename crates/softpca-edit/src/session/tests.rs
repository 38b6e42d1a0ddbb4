//! Unit tests of the editing session on synthetic materials and networks.

use super::*;
use crate::models::BasisExtras;
use crate::nets::tests::{synthetic_networks, synthetic_shared_networks};
use crate::solver::{Objective, Polytope, Vec5};
use brdf_core::Grid;
use softpca_basis::basis::Basis;
use softpca_basis::basis::BasisParams;
use softpca_basis::mapping::LOG_EPS;
use softpca_basis::specularity::most_significant_direction;
use softpca_basis::testutil::{as_refs, synthetic_set};

fn box_hull(points: &[Vec5], margin: f64) -> Polytope {
    let mut a = Vec::new();
    let mut b = Vec::new();
    for i in 0..NUM_COORDS {
        let lo = points.iter().map(|p| p[i]).fold(f64::INFINITY, f64::min);
        let hi = points
            .iter()
            .map(|p| p[i])
            .fold(f64::NEG_INFINITY, f64::max);
        let mut r = [0.0; NUM_COORDS];
        r[i] = 1.0;
        a.push(r);
        b.push(hi + margin);
        r[i] = -1.0;
        a.push(r);
        b.push(-(lo - margin));
    }
    Polytope::new(&a, &b).unwrap()
}

pub(crate) fn synthetic_models() -> (Arc<EditModels>, Vec<(String, BrdfTable)>) {
    let g = Grid::new(12, 10, 20).unwrap();
    let set = synthetic_set(24, g, 11);
    let refs = as_refs(&set);
    let mut full = BasisParams::new(BasisKind::Full)
        .components(6)
        .check()
        .unwrap()
        .fit(&refs)
        .unwrap();
    let msd = most_significant_direction(&full, 5);
    full.set_specularity_reference(msd, softpca_basis::specularity::SPECULARITY_THRESHOLD);
    let soft_refs: Vec<(&str, &BrdfTable)> = refs
        .iter()
        .enumerate()
        .filter(|(i, _)| i % 3 == 0 || i % 3 == 1)
        .map(|(_, r)| *r)
        .collect();
    let mut soft = BasisParams::new(BasisKind::Soft)
        .components(6)
        .check()
        .unwrap()
        .fit(&soft_refs)
        .unwrap();
    soft.set_specularity_reference(msd, softpca_basis::specularity::SPECULARITY_THRESHOLD);
    let coords = |b: &Basis| -> Vec<Vec5> {
        set.iter()
            .map(|(_, t)| b.project(t).unwrap().pcl().map(|l| l / 100.0))
            .collect()
    };
    // Shared centres in full (like the trained networks), per-network centres in soft: the
    // tests run both evaluation paths of `FastNets`.
    let fx = BasisExtras {
        networks: synthetic_shared_networks(5),
        hull: box_hull(&coords(&full), 0.05),
        frontier: None,
        points: coords(&full),
    };
    let sx = BasisExtras {
        networks: synthetic_networks(9),
        hull: box_hull(&coords(&soft), 0.05),
        frontier: None,
        points: coords(&soft),
    };
    let m = EditModels::new(Arc::new(full), Arc::new(soft), &fx, &sx).unwrap();
    (Arc::new(m), set)
}

#[test]
fn no_op_returns_the_original_and_small_edits_stay_close() {
    let (models, set) = synthetic_models();
    let t = Arc::new(set[4].1.clone());
    let mut s = EditSession::new(models, t.clone(), EditOptions::default()).unwrap();
    let (out, _) = s.table();
    assert_eq!(out.values(), t.values());
    // Residual with weight 1 at the origin reproduces the original to float precision even
    // through the reconstruction path.
    let st = s.current().clone();
    let basis = s.models().basis(st.basis);
    let r = basis
        .reconstruct_with_residual(&st.coefficients, &s.ctx.anchors[st.basis].residual, 1.0)
        .unwrap();
    for f in basis.row_cells() {
        if let (Some(a), Some(b)) = (t.cell_rgb(f), r.cell_rgb(f)) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= 1e-4 * (1.0 + a[c]), "{a:?} {b:?}");
            }
        }
    }
    // An edit to the current value of an attribute changes (almost) nothing.
    let a = Attribute::Glossy;
    let v = s.attributes()[a.index()];
    let o = s.edit(a, v).unwrap();
    assert!((o.after[a.index()] - v).abs() < 1e-6);
    assert!(s.residual_weight(s.current()) > 0.999);
}

/// The cell-by-cell evaluation (what the editor's GPU preview computes) is the table: same
/// values bit for bit, same invalid cells, same energy scale, with and without the energy
/// check scaling, in both bases.
#[test]
fn evaluation_of_a_state_is_its_table_cell_by_cell() {
    let (models, set) = synthetic_models();
    let mut scaled_seen = false;
    for (limit, material) in [(1.0, 4usize), (0.02, 4), (1.0, 9), (0.02, 13)] {
        let t = Arc::new(set[material].1.clone());
        let opts = EditOptions {
            energy_limit: limit,
            ..EditOptions::default()
        };
        let mut s = EditSession::new(models.clone(), t.clone(), opts).unwrap();
        assert_eq!(s.evaluation_of(s.current()), StateEvaluation::Original);
        for (a, v) in [(Attribute::Glossy, 0.9), (Attribute::Matte, 0.8)] {
            s.edit(a, v).unwrap();
            let st = s.current().clone();
            let ev = s.evaluation_of(&st);
            let StateEvaluation::Reconstruction {
                basis,
                residual_weight,
                scale,
                ..
            } = ev
            else {
                panic!("an edited state evaluates as the original");
            };
            assert_eq!(basis, st.basis);
            assert!((0.0..=1.0).contains(&residual_weight));
            let (table, fix) = s.table_of(&st);
            assert_eq!(scale, fix.scale as f32, "energy scale");
            scaled_seen |= scale < 1.0;
            for f in 0..table.cell_count() {
                let got = s.value_at(&ev, f);
                match table.cell_rgb(f) {
                    None => assert!(
                        got.is_none(),
                        "cell {f}: {got:?} where the table is invalid"
                    ),
                    Some(want) => assert_eq!(got, Some(want), "cell {f}"),
                }
            }
        }
    }
    assert!(scaled_seen, "no state exercised the energy scale");
}

#[test]
fn objective_gradient_matches_finite_differences_including_the_carried_offset() {
    let (models, set) = synthetic_models();
    let mut opts = EditOptions::default();
    for (i, (_, t)) in set.iter().enumerate().take(12) {
        // A factor close to 1 puts the carried offset's fade right where the edit moves.
        opts.offset_fade_factor = 1.05;
        let s = EditSession::new(models.clone(), Arc::new(t.clone()), opts).unwrap();
        for basis in [BasisKind::Full, BasisKind::Soft] {
            let c = *s.origin(basis);
            let tg = [(Attribute::Glossy.index(), 0.7)];
            let hold = s.attributes();
            let carry = CarriedOffset {
                offset: [0.03; ATTRIBUTE_COUNT],
                anchor: s.current().specularity,
                return_level: None,
            };
            let reach_leg = s.leg(basis, &c, carry, &tg, Some(&hold));
            let mut x = reach_leg.x0;
            x[0] += 0.01;
            x[2] -= 0.005;
            // Both goals: the reach phase and the hold phase's augmented Lagrangian.
            let hold_goal = Goal::Hold {
                multipliers: vec![0.3],
                rho: 7.0,
            };
            for leg in [
                reach_leg.with_goal(Goal::Reach, &tg),
                reach_leg.with_goal(hold_goal, &tg),
            ] {
                let mut g = [0.0; NUM_COORDS];
                let _ = leg.eval(&x, &mut g);
                for j in 0..NUM_COORDS {
                    let h = 1e-6;
                    let mut xp = x;
                    let mut xm = x;
                    xp[j] += h;
                    xm[j] -= h;
                    let mut tmp = [0.0; NUM_COORDS];
                    let fd = (leg.eval(&xp, &mut tmp) - leg.eval(&xm, &mut tmp)) / (2.0 * h);
                    assert!(
                        (fd - g[j]).abs() < 1e-4 * (1.0 + fd.abs()),
                        "material {i} {basis} {:?} d{j}: fd {fd} vs {}",
                        leg.goal,
                        g[j]
                    );
                }
            }
            let leg = reach_leg;
            // Specularity gradient too.
            let p = leg.point(&x);
            for j in 0..NUM_COORDS {
                let h = 1e-6;
                let mut xp = x;
                let mut xm = x;
                xp[j] += h;
                xm[j] -= h;
                let fd = (leg.point(&xp).spec - leg.point(&xm).spec) / (2.0 * h);
                assert!(
                    (fd - p.dspec[j]).abs() < 1e-4 * (1.0 + fd.abs()),
                    "spec d{j}: {fd} vs {}",
                    p.dspec[j]
                );
            }
        }
    }
}

#[test]
fn linear_navigation_equals_reconstruct_and_reproject() {
    let (models, set) = synthetic_models();
    for (_, t) in set.iter().take(8) {
        let s =
            EditSession::new(models.clone(), Arc::new(t.clone()), EditOptions::default()).unwrap();
        for from in [BasisKind::Full, BasisKind::Soft] {
            let to = from.other();
            // At the origin with the full residual, the displayed table is the original, so
            // navigation must give the original's own projection in the other basis.
            let ab = s.linear_nav(from).apply(s.origin(from).rgb(), 1.0);
            let direct = s.origin(to).rgb();
            // And for an edited point: compare against an explicit reconstruct → project.
            let mut alpha = *s.origin(from).rgb();
            alpha[0][0] += 0.002;
            alpha[1][1] -= 0.001;
            let c = Coefficients::from_rgb(alpha);
            let tab = models
                .basis(from)
                .reconstruct_with_residual(&c, &s.ctx.anchors[from].residual, 0.5)
                .unwrap();
            let proj = models.basis(to).project(&tab).unwrap();
            let lin = s.linear_nav(from).apply(&alpha, 0.5);
            for k in 0..NUM_COORDS {
                for ch in 0..3 {
                    let scale = 1e-3 + direct[k][ch].abs();
                    assert!(
                        (ab[k][ch] - direct[k][ch]).abs() < 2e-3 * scale.max(0.01),
                        "{from}: {ab:?} vs {direct:?}"
                    );
                    assert!(
                        (lin[k][ch] - proj.rgb()[k][ch]).abs()
                            < 2e-3 * (1e-3 + proj.rgb()[k][ch].abs()).max(0.01)
                    );
                }
            }
        }
    }
}

#[test]
fn edit_reaches_reachable_targets_and_keeps_hue() {
    let (models, set) = synthetic_models();
    let t = Arc::new(set[7].1.clone());
    let mut s = EditSession::new(
        models,
        t.clone(),
        EditOptions {
            hold_others: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    let a = Attribute::Metallic;
    let v0 = s.attributes()[a.index()];
    let target = (v0 + 0.08).min(1.0);
    let x0 = s.current().x();
    let o = s.edit(a, target).unwrap();
    let after = o.after[a.index()];
    // Arrival: within 0.02 when the outcome says reached; short only at the hull's boundary,
    // on a facet (of the hull relaxed to contain the leg's entry point) whose outward normal
    // the attribute's gradient (central differences of the network) points along — the
    // first-order condition of a boundary maximum.
    match o.reach[0].limit {
        None => assert!(
            (after - target).abs() <= 0.02,
            "{v0} -> {after} (target {target}) said reached"
        ),
        Some(crate::ReachLimit::HullBoundary) => {
            let basis = o.state.basis;
            let entry = o.switches.last().map_or(x0, |e| e.x_to);
            let hull = s.models().hull(basis).relaxed_to_contain(&entry);
            let x = s.current().x();
            let grad: Vec5 = std::array::from_fn(|j| {
                let (mut p, mut q) = (x, x);
                p[j] += 1e-6;
                q[j] -= 1e-6;
                (s.models().predict(basis, &p)[a.index()]
                    - s.models().predict(basis, &q)[a.index()])
                    / 2e-6
            });
            let dot = |u: &Vec5, v: &Vec5| u.iter().zip(v).map(|(p, q)| p * q).sum::<f64>();
            let best = hull
                .normals()
                .iter()
                .zip(hull.offsets())
                .filter(|(n, d)| dot(n, &x) - **d >= -1e-6)
                .map(|(n, _)| dot(n, &grad))
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                best > 0.0,
                "{v0} -> {after} (target {target}) stopped at the hull's boundary, but on no \
                 facet facing the gradient (best n·∇ {best})"
            );
        }
        Some(limit) => panic!("{v0} -> {after} (target {target}): {limit:?}"),
    }
    let (tab, _) = s.table();
    // Chromaticity of (x·c + ε) is exactly kept by the equal-RGB rule in the same basis when
    // the residual is not in play: compare channel ratios of the 5-PC parts.
    let basis = s.models().basis(s.basis());
    let before = basis.reconstruct(s.origin(s.basis()));
    let after = basis.reconstruct(&s.current().coefficients);
    let mut worst = 0.0f64;
    for (r, f) in basis.row_cells().enumerate().step_by(7) {
        let (c, _, _) = basis.row_mapping(r);
        let (Some(b), Some(a2)) = (before.cell_rgb(f), after.cell_rgb(f)) else {
            continue;
        };
        let lb = |v: [f32; 3], i: usize| ((v[i] as f64) * c as f64 + LOG_EPS).ln();
        let d = (lb(b, 0) - lb(b, 1)) - (lb(a2, 0) - lb(a2, 1));
        if b.iter().chain(a2.iter()).all(|v| *v > 0.0) {
            worst = worst.max(d.abs());
        }
    }
    assert!(worst < 1e-3, "log chromaticity changed by {worst}");
    assert!(
        tab.values()
            .iter()
            .all(|v| v.is_finite() && (*v >= 0.0 || *v == -1.0))
    );
    // Undo brings the original back exactly.
    assert!(s.undo());
    assert_eq!(s.table().0.values(), t.values());
    assert!(s.redo());
}

#[test]
fn session_save_resume_round_trip_and_mismatch() {
    let (models, set) = synthetic_models();
    let t = Arc::new(set[2].1.clone());
    let mut s = EditSession::new(models.clone(), t.clone(), EditOptions::default()).unwrap();
    s.edit(Attribute::Glossy, 0.3).unwrap();
    s.edit(Attribute::Matte, 0.6).unwrap();
    s.undo();
    let saved = s.save();
    let json = serde_json::to_string(&saved).unwrap();
    let back: SavedSession = serde_json::from_str(&json).unwrap();
    let r = EditSession::resume(models.clone(), t.clone(), back.clone()).unwrap();
    assert_eq!(r.current(), s.current());
    assert_eq!(r.history().len(), 3);
    assert!(EditSession::resume(models, Arc::new(set[3].1.clone()), back).is_err());
}

#[test]
fn bad_targets_are_errors() {
    let (models, set) = synthetic_models();
    let mut s =
        EditSession::new(models, Arc::new(set[1].1.clone()), EditOptions::default()).unwrap();
    assert!(matches!(
        s.edit(Attribute::Glossy, 1.5),
        Err(EditError::BadTarget { .. })
    ));
    assert!(matches!(
        s.edit(Attribute::Glossy, f64::NAN),
        Err(EditError::BadTarget { .. })
    ));
    assert!(matches!(
        s.edit_many(&[(Attribute::Glossy, 0.5), (Attribute::Glossy, 0.6)]),
        Err(EditError::Duplicate(_))
    ));
    assert_eq!(s.history().len(), 1);
}
