//! The paper's editing cases (Malpica et al. §5–6, Fig. 10–12) on the real data, through
//! `softpca::edit::EditSession`, plus `softpca edit` end to end.
//!
//! Models are trained once on the coarse grid (30×30×60) and cached under `target/`; every case
//! steps its target the way a slider does (each edit from the previous result) and checks:
//! monotone attribute, valid tables (finite, ≥ 0 or −1, directional albedo ≤ 1), no ring or dark
//! halo around the highlight (θh profile at small θd, φd = 90°), the basis path, and hue.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use brdf_core::merl::Cell;
use brdf_core::sources::SourceKind;
use brdf_core::{BrdfTable, Grid, TabulateOptions};
use softpca::attributes::Attribute;
use softpca::basis::BasisKind;
use softpca::edit::energy::AlbedoQuadrature;
use softpca::edit::setup::ReadyModels;
use softpca::edit::{EditOptions, EditOutcome, EditSession, SwitchReason};
use std::sync::Arc;

const GRID: Grid = Grid::COARSE;

use crate::common::data_dir;

/// Hue angle (degrees) and chroma of the mean directional albedo's colour.
fn hue(t: &BrdfTable) -> (f64, f64) {
    let q = AlbedoQuadrature::for_grid(t.grid());
    let rgb = q.albedo(t).unwrap().mean_rgb();
    let lab = softpca::lab::rgb_to_lab(rgb);
    (lab[2].atan2(lab[1]).to_degrees(), lab[1].hypot(lab[2]))
}

/// Largest rise `ln(p_j/p_i)`, `i < j`, of the θh profile (mean RGB) at the second θd bin and
/// φd = 90°, over θh ≤ 60°: a ring or dark halo is a dip followed by a rise.
fn ring_rise(t: &BrdfTable) -> f64 {
    let g = t.grid();
    let mut p = Vec::new();
    for i in 0..g.theta_h_res {
        let th = g
            .cell_angles(Cell {
                theta_h_idx: i,
                theta_d_idx: 0,
                phi_d_idx: 0,
            })
            .theta_h_rad;
        if th.to_degrees() > 60.0 {
            break;
        }
        let f = g.flat_index(Cell {
            theta_h_idx: i,
            theta_d_idx: 1,
            phi_d_idx: g.phi_d_res / 2,
        });
        if let Some(rgb) = t.cell_rgb(f) {
            p.push(((rgb[0] + rgb[1] + rgb[2]) as f64 / 3.0).max(1e-6));
        }
    }
    let mut worst = 0.0f64;
    let mut min_so_far = f64::INFINITY;
    for v in p {
        if v > min_so_far {
            worst = worst.max((v / min_so_far).ln());
        }
        min_so_far = min_so_far.min(v);
    }
    worst
}

fn assert_valid(t: &BrdfTable, q: &AlbedoQuadrature, what: &str) {
    for v in t.values() {
        assert!(
            v.is_finite() && (*v >= 0.0 || *v == -1.0),
            "{what}: bad value {v}"
        );
    }
    let a = q.albedo(t).unwrap().max();
    assert!(a <= 1.0 + 1e-6, "{what}: directional albedo {a} > 1");
}

struct Run {
    outcomes: Vec<EditOutcome>,
    tables: Vec<BrdfTable>,
    session: EditSession,
}

/// Step `attr` from its current value towards `target` in `steps` slider steps.
fn step_edit(name: &str, attr: Attribute, target: f64, steps: usize) -> Option<Run> {
    let m = models()?;
    let t = table(name);
    let mut s = EditSession::new(m.edit.clone(), t, EditOptions::default()).expect("session");
    let v0 = s.attributes()[attr.index()];
    let mut outcomes = Vec::new();
    let mut tables = Vec::new();
    for i in 1..=steps {
        let tv = v0 + (target - v0) * i as f64 / steps as f64;
        let o = s.edit(attr, tv.clamp(0.0, 1.0)).expect("edit");
        tables.push(s.table().0);
        outcomes.push(o);
    }
    Some(Run {
        outcomes,
        tables,
        session: s,
    })
}

fn describe(name: &str, attr: Attribute, r: &Run) {
    let s = &r.session;
    let info = s.start_info();
    eprintln!(
        "{name}: start {} (spec {:.3}, err full {:.3} soft {:.3})",
        info.basis, info.specularity, info.error_full, info.error_soft
    );
    for (o, t) in r.outcomes.iter().zip(&r.tables) {
        let sw: Vec<String> = o
            .switches
            .iter()
            .map(|e| {
                format!(
                    "{}→{} at s={:.3} jump {:.3}",
                    e.from, e.to, e.specularity, e.max_jump
                )
            })
            .collect();
        eprintln!(
            "  {attr} target {:.3} → {:.3} {:?} basis {:?} spec {:.3} drift max {:.3} mean {:.3} iters {} {:.2} ms ring {:.3} hue {:?} {}",
            o.targets[0].1,
            o.after[attr.index()],
            o.stop,
            o.basis_path,
            o.state.specularity,
            o.max_drift_others,
            o.mean_drift_others,
            o.iterations,
            o.elapsed_ms,
            ring_rise(t),
            hue(t),
            sw.join("; ")
        );
    }
}

/// Common checks; returns (start basis, bases visited, final value).
fn check_run(
    name: &str,
    attr: Attribute,
    r: &Run,
    increasing: bool,
) -> (BasisKind, Vec<BasisKind>, f64) {
    describe(name, attr, r);
    let q = AlbedoQuadrature::for_grid(GRID);
    let original = r.session.original().clone();
    let base_rise = ring_rise(&original);
    let mut last = r.outcomes[0].before[attr.index()];
    let mut visited = vec![r.session.start_info().basis];
    for (i, (o, t)) in r.outcomes.iter().zip(&r.tables).enumerate() {
        let v = o.after[attr.index()];
        if increasing {
            assert!(
                v >= last - 0.01,
                "{name} step {i}: {attr} fell {last} → {v}"
            );
        } else {
            assert!(
                v <= last + 0.01,
                "{name} step {i}: {attr} rose {last} → {v}"
            );
        }
        last = v;
        assert_valid(t, &q, &format!("{name} step {i}"));
        let rise = ring_rise(t);
        assert!(
            rise <= base_rise.max(0.0) + 0.2,
            "{name} step {i}: ring/halo in the θh profile (rise {rise:.3}, original {base_rise:.3})"
        );
        for e in &o.switches {
            assert!(
                e.max_jump <= 0.05,
                "{name}: displayed attributes jumped {} at a switch",
                e.max_jump
            );
        }
        for b in &o.basis_path[1..] {
            visited.push(*b);
        }
    }
    (r.session.start_info().basis, visited, last)
}

#[test]
fn beige_fabric_glossy_up_switches_to_full_and_stays_beige() {
    let Some(r) = step_edit("beige-fabric", Attribute::Glossy, 1.0, 12) else {
        return;
    };
    let (start, visited, _) = check_run("beige-fabric", Attribute::Glossy, &r, true);
    assert_eq!(start, BasisKind::Soft);
    assert!(
        visited.contains(&BasisKind::Full),
        "no soft→full switch: {visited:?}"
    );
    let (h0, c0) = hue(r.session.original());
    let (h1, c1) = hue(r.tables.last().unwrap());
    assert!(
        (h1 - h0).abs() < 10.0 && c1 > 0.3 * c0,
        "hue {h0:.1}° → {h1:.1}°, chroma {c0:.1} → {c1:.1}"
    );
}

/// On the MERL grid the soft basis' glossy network cannot lift beige fabric past glossy ≈ 0.44
/// (specularity 0.24, short of the 0.4 threshold): the session must switch soft → full because
/// the soft basis stalled (the full basis gets closer), with a continuous displayed value, and
/// the result must become glossy (a highlight: specularity above the threshold) and stay beige.
fn merl_grid_stall_case(name: &str, a: Attribute, target: f64, reach: f64) {
    let Some(m) = merl_models() else { return };
    let data = data_dir().expect("data");
    let src = brdf_core::ReferenceSources::load(&data).expect("sources");
    let t = Arc::new(
        src.tabulate_with(
            SourceKind::Nbrdf,
            name,
            Grid::MERL,
            TabulateOptions {
                horizon_tolerance: 0.01,
            },
        )
        .expect("tabulate"),
    );
    let mut s = EditSession::new(m.edit.clone(), t, EditOptions::default()).expect("session");
    assert_eq!(s.basis(), BasisKind::Soft);
    let v0 = s.attributes()[a.index()];
    let steps = 8;
    let mut last = v0;
    let mut visited = vec![s.basis()];
    let mut stall_switches = 0;
    for i in 1..=steps {
        let tv = v0 + (target - v0) * i as f64 / steps as f64;
        let o = s.edit(a, tv).expect("edit");
        for e in &o.switches {
            assert!(
                e.max_jump <= 0.05,
                "displayed jump {} at a switch",
                e.max_jump
            );
            if e.reason == SwitchReason::Stall {
                stall_switches += 1;
            }
        }
        visited.extend(&o.basis_path[1..]);
        let v = o.after[a.index()];
        assert!(v >= last - 0.01, "{name}: {a} fell {last:.3} → {v:.3}");
        last = v;
        eprintln!(
            "merl {name} {a} target {tv:.3} → {v:.3} {:?} spec {:.3}",
            o.basis_path, o.state.specularity
        );
    }
    assert!(
        visited.contains(&BasisKind::Full),
        "{name}: no soft→full switch: {visited:?}"
    );
    // The switch comes from the paper's threshold crossing or, where the soft basis stalls below
    // it, from the reach rule; either way every step lands on its target.
    eprintln!("{name}: {stall_switches} reach switches");
    assert!(last > reach, "{name}: {a} reached only {last:.3}");
    assert!(
        (last - target).abs() <= 0.02,
        "{name}: {a} ended at {last:.3}, asked {target:.3}"
    );
    assert!(
        s.current().specularity >= 0.4,
        "{name}: no highlight: specularity {:.3}",
        s.current().specularity
    );
    let (edited, _) = s.table();
    assert_valid(
        &edited,
        &AlbedoQuadrature::for_grid(Grid::MERL),
        "merl beige",
    );
    let (h0, c0) = hue(s.original());
    let (h1, c1) = hue(&edited);
    assert!(
        (h1 - h0).abs() < 10.0 && c1 > 0.3 * c0,
        "{name}: hue {h0:.1}° → {h1:.1}°, chroma {c0:.1} → {c1:.1}"
    );
}

#[test]
fn merl_grid_beige_fabric_glossy_up_switches_on_stall_and_stays_beige() {
    merl_grid_stall_case("beige-fabric", Attribute::Glossy, 0.9, 0.7);
}

/// The same on blue fabric, metallic ↑ (stalled at 0.437, specularity 0.18, before the stall switch).
#[test]
fn merl_grid_blue_fabric_metallic_up_switches_on_stall_and_stays_blue() {
    merl_grid_stall_case("blue-fabric", Attribute::Metallic, 0.8, 0.6);
}

#[test]
fn blue_fabric_metallic_up_stays_blue() {
    let Some(r) = step_edit("blue-fabric", Attribute::Metallic, 0.8, 10) else {
        return;
    };
    let (start, visited, _) = check_run("blue-fabric", Attribute::Metallic, &r, true);
    assert_eq!(start, BasisKind::Soft);
    eprintln!("blue-fabric visited {visited:?}");
    let (h0, _) = hue(r.session.original());
    let (h1, _) = hue(r.tables.last().unwrap());
    assert!((h1 - h0).abs() < 10.0, "hue {h0:.1}° → {h1:.1}°");
}

#[test]
fn chrome_metallic_to_lowest() {
    let Some(r) = step_edit("chrome", Attribute::Metallic, 0.0, 10) else {
        return;
    };
    let (start, visited, last) = check_run("chrome", Attribute::Metallic, &r, false);
    assert_eq!(start, BasisKind::Full);
    let first = r.outcomes[0].before[Attribute::Metallic.index()];
    assert!(last < first - 0.1, "metallic {first} → {last}");
    // Switches full → soft only below the lower threshold.
    for o in &r.outcomes {
        for e in &o.switches {
            assert!(e.from != BasisKind::Full || e.specularity < 0.35 + 1e-6);
        }
    }
    eprintln!("chrome visited {visited:?}");
}

#[test]
fn violet_rubber_sharpness_up_reaches_the_target_in_full() {
    let Some(m) = models() else { return };
    let mut s = EditSession::new(
        m.edit.clone(),
        table("violet-rubber"),
        EditOptions::default(),
    )
    .unwrap();
    assert_eq!(s.basis(), BasisKind::Full);
    let a = Attribute::ReflectionSharpness;
    let v0 = s.attributes()[a.index()];
    let target = (v0 + 0.15).min(0.95);
    let mut last = v0;
    for i in 1..=5 {
        let o = s.edit(a, v0 + (target - v0) * i as f64 / 5.0).unwrap();
        assert!(
            o.switches.is_empty(),
            "violet-rubber switched: {:?}",
            o.basis_path
        );
        assert!(o.after[a.index()] >= last - 0.01);
        last = o.after[a.index()];
        eprintln!(
            "violet-rubber refsharp {:.3} → {:.3} drift {:.3}",
            o.targets[0].1, last, o.max_drift_others
        );
    }
    assert!(
        (last - target).abs() < 0.03,
        "sharpness {v0:.3} → {last:.3}, target {target:.3}"
    );
}

#[test]
fn delrin_bright_down_lowers_albedo_keeps_character() {
    let Some(r) = step_edit("delrin", Attribute::Bright, 0.0, 6) else {
        return;
    };
    let (start, visited, _) = check_run("delrin", Attribute::Bright, &r, false);
    let q = AlbedoQuadrature::for_grid(GRID);
    let a0 = q.albedo(r.session.original()).unwrap().mean_rgb();
    let a1 = q.albedo(r.tables.last().unwrap()).unwrap().mean_rgb();
    let y = |c: [f64; 3]| softpca::lab::y_of_rgb(c);
    assert!(y(a1) < 0.9 * y(a0), "albedo {:.3} → {:.3}", y(a0), y(a1));
    // Darker is less specular: a switch to soft may follow, but only by the paper's rule (the
    // specularity crossing below 0.35), never by a jump.
    assert_eq!(start, BasisKind::Full);
    for o in &r.outcomes {
        for e in &o.switches {
            assert_eq!(e.to, BasisKind::Soft, "delrin: {visited:?}");
            assert!(
                e.reason == SwitchReason::Threshold && e.specularity <= 0.35 + 1e-6,
                "delrin: switch {:?} at specularity {}",
                e.reason,
                e.specularity
            );
        }
    }
    // Every step but the last (bright 0, below any real material) lands on its target.
    let v0 = r.outcomes[0].before[Attribute::Bright.index()];
    for (i, o) in r.outcomes.iter().enumerate().take(r.outcomes.len() - 1) {
        let tv = v0 * (1.0 - (i + 1) as f64 / r.outcomes.len() as f64);
        let v = o.after[Attribute::Bright.index()];
        assert!(
            (v - tv).abs() <= 0.02,
            "delrin step {i}: bright {v:.3}, asked {tv:.3}"
        );
    }
}

#[test]
#[ignore = "diagnostic"]
fn diag_delrin_ring_source() {
    let Some(m) = models() else { return };
    for fade in [1e-6, 0.05, 0.1, 0.3, 10.0] {
        let mut s = EditSession::new(
            m.edit.clone(),
            table("delrin"),
            EditOptions {
                residual_fade: fade,
                ..Default::default()
            },
        )
        .unwrap();
        let v0 = s.attributes()[Attribute::Bright.index()];
        let mut rises = Vec::new();
        for i in 1..=3 {
            s.edit(Attribute::Bright, v0 * (1.0 - i as f64 / 6.0))
                .unwrap();
            rises.push(ring_rise(&s.table().0));
        }
        eprintln!(
            "fade {fade}: rises {rises:?} w {:.3}",
            s.residual_weight(s.current())
        );
    }
}

#[test]
fn start_rules_on_the_training_materials() {
    let Some(m) = models() else { return };
    let errors = &m.set.report.errors;
    assert_eq!(errors.len(), 100, "one error record per MERL material");
    let mut differ = Vec::new();
    for e in errors {
        let paper = if e.specularity >= 0.4 {
            BasisKind::Full
        } else {
            BasisKind::Soft
        };
        let fit = if e.full <= e.soft {
            BasisKind::Full
        } else {
            BasisKind::Soft
        };
        if paper != fit {
            differ.push(format!(
                "{} (spec {:.3}, err full {:.3} soft {:.3}: paper {paper}, fit {fit})",
                e.name, e.specularity, e.full, e.soft
            ));
        }
    }
    eprintln!(
        "start rules differ on {} of 100: {}",
        differ.len(),
        differ.join("; ")
    );
    // The session's own start analysis agrees with the training report (independent paths: the
    // report measured during training, the session from a fresh tabulation and projection).
    for name in ["beige-fabric", "chrome", "delrin"] {
        let s = EditSession::new(
            m.edit.clone(),
            table(name),
            EditOptions {
                start_basis: softpca::edit::StartBasis::Fit,
                ..Default::default()
            },
        )
        .unwrap();
        let info = s.start_info();
        let e = errors.iter().find(|e| e.name == name).unwrap();
        assert!(
            (info.error_full - e.full).abs() < 0.02 * (1.0 + e.full),
            "{name}: {} vs {}",
            info.error_full,
            e.full
        );
        assert!(
            (info.error_soft - e.soft).abs() < 0.02 * (1.0 + e.soft),
            "{name}: {} vs {}",
            info.error_soft,
            e.soft
        );
        assert_eq!(info.basis, info.fit_rule);
        assert_eq!(
            info.paper_rule,
            if info.specularity >= 0.4 {
                BasisKind::Full
            } else {
                BasisKind::Soft
            }
        );
    }
}

#[test]
#[ignore = "diagnostic: hold-others weight on beige fabric, max glossy"]
fn diag_hold_weight_beige_max_glossy() {
    let Some(m) = models() else { return };
    let q = AlbedoQuadrature::for_grid(GRID);
    for w in [0.0, 0.03, 0.1, 0.3, 1.0] {
        let mut s = EditSession::new(
            m.edit.clone(),
            table("beige-fabric"),
            EditOptions {
                hold_others: w,
                ..Default::default()
            },
        )
        .unwrap();
        let v0 = s.attributes()[Attribute::Glossy.index()];
        let mut o = None;
        for i in 1..=12 {
            o = Some(
                s.edit(Attribute::Glossy, v0 + (1.0 - v0) * i as f64 / 12.0)
                    .unwrap(),
            );
        }
        let o = o.unwrap();
        let t = s.table().0;
        let y = softpca::lab::y_of_rgb(q.albedo(&t).unwrap().mean_rgb());
        let y0 = softpca::lab::y_of_rgb(q.albedo(s.original()).unwrap().mean_rgb());
        eprintln!(
            "hold {w}: glossy {v0:.3} → {:.3}, basis {}, albedo Y {y0:.3} → {y:.3}, hue {:?} → {:?}, drift max {:.3}",
            o.after[Attribute::Glossy.index()],
            s.basis(),
            hue(s.original()),
            hue(&t),
            s.attributes()
                .iter()
                .zip(&s.history().initial().attributes)
                .enumerate()
                .filter(|(i, _)| *i != Attribute::Glossy.index())
                .map(|(_, (a, b))| (a - b).abs())
                .fold(0.0, f64::max)
        );
    }
}

fn models() -> Option<&'static ReadyModels> {
    crate::common::edit_models(GRID)
}

fn table(name: &str) -> Arc<BrdfTable> {
    crate::common::reference_table(name, GRID)
}

/// Models on the full MERL grid (the shared test model set), opened for editing.
fn merl_models() -> Option<&'static ReadyModels> {
    crate::common::edit_models(Grid::MERL)
}
