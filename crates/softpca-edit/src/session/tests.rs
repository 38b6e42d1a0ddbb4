//! Unit tests of the editing session on synthetic materials and networks.

use super::*;
use crate::models::BasisExtras;
use crate::nets::tests::{synthetic_networks, synthetic_shared_networks};
use crate::outcome::ReachLimit;
use crate::polytope::{Polytope, Vec5};
use crate::solver::Objective;
use brdf_core::merl::Grid;
use softpca_basis::basis::Basis;
use softpca_basis::basis::BasisParams;
use softpca_basis::mapping::LOG_EPS;
use softpca_basis::specularity::most_significant_direction;
use softpca_basis::testutil::{as_refs, synthetic_set};

/// `grad` agrees with the central differences of `f` at `x` (step 1e-6, relative 1e-4).
fn assert_gradient(f: impl Fn(&Vec5) -> f64, x: &Vec5, grad: &Vec5, what: &str) {
    let h = 1e-6;
    for j in 0..NUM_COORDS {
        let (mut xp, mut xm) = (*x, *x);
        xp[j] += h;
        xm[j] -= h;
        let fd = (f(&xp) - f(&xm)) / (2.0 * h);
        assert!(
            (fd - grad[j]).abs() < 1e-4 * (1.0 + fd.abs()),
            "{what} d{j}: fd {fd} vs {}",
            grad[j]
        );
    }
}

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
            let mut reach_leg = s.leg(basis, &c, carry, &tg, Some(&hold));
            // The body term away from its reference, and a pinned attribute.
            let p0 = reach_leg.point(&reach_leg.x0);
            let y0 = s.ctx.anchors[basis]
                .body
                .log_lightness(&p0.alpha, &p0.g, p0.w, &p0.dw)
                .log_y;
            reach_leg.body = Some(y0 - 0.2);
            reach_leg.weights[Attribute::Metallic.index()] = 10.0;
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
                let f = |x: &Vec5| leg.eval(x, &mut [0.0; NUM_COORDS]);
                assert_gradient(f, &x, &g, &format!("material {i} {basis} {:?}", leg.goal));
            }
            let leg = reach_leg;
            // Body lightness gradient too.
            let body = |x: &Vec5| leg.body_lightness(&leg.point(x)).unwrap();
            assert_gradient(|x| body(x).log_y, &x, &body(&x).grad, "body");
            // Specularity gradient too.
            let spec = |x: &Vec5| leg.point(x).spec;
            assert_gradient(spec, &x, &leg.point(&x).dspec, "spec");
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
        Some(crate::outcome::ReachLimit::HullBoundary) => {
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

/// A version-1 file (its table checked by the byte-wise digest of the values) still resumes on its
/// table, and only on it; a version this build does not know is refused by name.
#[test]
fn a_version_one_session_resumes_and_an_unknown_version_is_refused() {
    let (models, set) = synthetic_models();
    let t = Arc::new(set[2].1.clone());
    let mut s = EditSession::new(models.clone(), t.clone(), EditOptions::default()).unwrap();
    s.edit(Attribute::Glossy, 0.3).unwrap();
    let mut v1 = s.save();
    assert_eq!(v1.table_digest, t.digest());
    v1.version = 1;
    assert!(EditSession::resume(models.clone(), t.clone(), v1.clone()).is_err());
    v1.table_digest = digest_f32(t.values());
    let r = EditSession::resume(models.clone(), t.clone(), v1.clone()).unwrap();
    assert_eq!(r.current(), s.current());
    assert!(EditSession::resume(models.clone(), Arc::new(set[3].1.clone()), v1).is_err());
    let mut future = s.save();
    future.version = SESSION_FORMAT_VERSION + 1;
    assert!(matches!(
        EditSession::resume(models, t, future),
        Err(EditError::Mismatch(SessionMismatch::Format { found, .. })) if found == SESSION_FORMAT_VERSION + 1
    ));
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

/// The body rows measure what the table holds: the lightness ratio between two states from the
/// rows equals the ratio of the tables' body colours over every body cell (the definition), in
/// both bases; chromaticity of the body is kept by an edit inside one basis.
#[test]
fn body_rows_measure_the_tables_body_colour() {
    use crate::body::{body_change, body_colour};
    let (models, set) = synthetic_models();
    let opts = EditOptions {
        hold_body: false,
        hold_class: false,
        ..EditOptions::default()
    };
    for m in [2usize, 5, 11] {
        let t = Arc::new(set[m].1.clone());
        let s = EditSession::new(models.clone(), t.clone(), opts).unwrap();
        let start = s.current().clone();
        let b0 = body_colour(&t).unwrap();
        let y0 = s.body_lightness(&start).unwrap();
        for (a, v) in [(Attribute::Glossy, 0.8), (Attribute::Bright, 0.2)] {
            let o = s.outcome_from(&start, &[(a, v)]).unwrap();
            let (tab, fix) = s.table_of(&o.state);
            let b1 = body_colour(&tab).unwrap();
            let (ratio, chroma) = body_change(&b0, &b1);
            let est = s.body_lightness(&o.state).unwrap() / y0 * fix.scale;
            assert!(
                (est / ratio - 1.0).abs() < 0.02,
                "material {m} {a}: rows {est:.4} vs table {ratio:.4}"
            );
            if o.switches.is_empty() {
                assert!(chroma < 0.02, "material {m} {a}: chroma moved {chroma}");
            }
        }
    }
}

/// The continuation is continuous in the value asked and path-independent: neighbouring
/// targets land on neighbouring materials, eight steps end where one jump does (bit for bit),
/// asking for more never ends nearer the start, and the path cache changes nothing.
#[test]
fn continuation_is_continuous_monotone_and_cached_exactly() {
    let (models, set) = synthetic_models();
    for m in [1usize, 4, 9] {
        let t = Arc::new(set[m].1.clone());
        let s = EditSession::new(models.clone(), t.clone(), EditOptions::default()).unwrap();
        let start = s.current().clone();
        let a = Attribute::Glossy;
        let v0 = start.attributes[a.index()];
        let target = if v0 < 0.5 { 0.9 } else { 0.1 };
        let jump = s.outcome_from(&start, &[(a, target)]).unwrap();
        // Cold cache: a new session gives the same state.
        let fresh = EditSession::new(models.clone(), t.clone(), EditOptions::default()).unwrap();
        let cold = fresh.outcome_from(&start, &[(a, target)]).unwrap();
        assert_eq!(
            jump.state, cold.state,
            "material {m}: the cache changed the result"
        );
        // Eight steps, each an edit from the last.
        let mut st = start.clone();
        for i in 1..=8 {
            let ti = if i == 8 {
                target
            } else {
                v0 + (target - v0) * i as f64 / 8.0
            };
            st = s.outcome_from(&st, &[(a, ti)]).unwrap().state;
        }
        assert_eq!(
            st.coefficients, jump.state.coefficients,
            "material {m}: steps vs jump"
        );
        // Neighbouring values, neighbouring materials; more asked, at least as far reached.
        let mut last: Option<EditOutcome> = None;
        for k in 0..=20 {
            let tk = v0 + (target - v0) * k as f64 / 20.0;
            let o = s.outcome_from(&start, &[(a, tk)]).unwrap();
            if let Some(l) = &last {
                let moved = (o.after[a] - l.after[a]) * (target - v0).signum();
                // Within the reach tolerance (a target counts as reached within it).
                assert!(
                    moved >= -EditOptions::default().reach_tolerance,
                    "material {m}: {a} went back by {moved}"
                );
                if o.state.basis == l.state.basis {
                    let jumpy = (0..ATTRIBUTE_COUNT)
                        .map(|b| (o.after.0[b] - l.after.0[b]).abs())
                        .fold(0.0, f64::max);
                    assert!(
                        jumpy < 0.15,
                        "material {m}: step {k} moved an attribute {jumpy}"
                    );
                }
            }
            last = Some(o);
        }
    }
}

/// A pinned attribute stays within its band (or the edit says it stopped for it), and an
/// attribute set by an earlier edit is held by the next edit of another attribute.
#[test]
fn pins_and_set_attributes_are_held() {
    let (models, set) = synthetic_models();
    let t = Arc::new(set[4].1.clone());
    let mut opts = EditOptions::default();
    opts.pins.insert(Attribute::Metallic);
    let s = EditSession::new(models.clone(), t.clone(), opts).unwrap();
    let start = s.current().clone();
    let mi = Attribute::Metallic.index();
    for (a, v) in [
        (Attribute::Glossy, 0.9),
        (Attribute::Rough, 0.1),
        (Attribute::Matte, 0.9),
    ] {
        let o = s.outcome_from(&start, &[(a, v)]).unwrap();
        let moved = (o.after.0[mi] - start.attributes[mi]).abs();
        assert!(
            moved <= opts.pin_band + 0.01,
            "{a}: pinned metallic moved {moved}"
        );
        if !o.reach[0].is_reached() && moved > opts.pin_band - 0.02 {
            assert_eq!(
                o.reach[0].limit,
                Some(ReachLimit::Pinned(Attribute::Metallic))
            );
        }
    }
    let mut s = EditSession::new(models, t, EditOptions::default()).unwrap();
    let g = Attribute::Glossy;
    let v0 = s.attributes()[g];
    let set_to = (v0 + 0.2).min(0.95);
    let first = s.edit(g, set_to).unwrap();
    assert_eq!(s.current().set_attributes, vec![g]);
    let kept = first.after[g];
    let second = s.edit(Attribute::Rough, 0.2).unwrap();
    assert!(
        (second.after[g] - kept).abs() <= EditOptions::default().pin_band + 0.01,
        "glossy {kept:.3} → {:.3} when rough was edited",
        second.after[g]
    );
}

#[test]
fn step_levels_lie_on_a_grid_from_the_start() {
    let (levels, on_grid) = super::super::continuation::step_levels(&[0.12], &[(8, 0.4)], 0.05);
    assert_eq!(on_grid, 5);
    assert_eq!(levels.len(), 6);
    for (k, l) in levels.iter().take(5).enumerate() {
        assert!((l[0] - (0.12 + 0.05 * (k + 1) as f64)).abs() < 1e-12);
    }
    assert_eq!(levels[5], vec![0.4]);
    let (down, _) = super::super::continuation::step_levels(&[0.5], &[(8, 0.3)], 0.05);
    assert!((down[0][0] - 0.45).abs() < 1e-12 && down.last() == Some(&vec![0.3]));
    // Several targets move together in equal fractions.
    let (multi, on_grid) =
        super::super::continuation::step_levels(&[0.2, 0.8], &[(8, 0.5), (2, 0.6)], 0.1);
    assert_eq!(on_grid, 0);
    assert_eq!(multi.len(), 3);
    assert!((multi[0][0] - 0.3).abs() < 1e-12 && (multi[0][1] - 0.7333333333333334).abs() < 1e-9);
}
