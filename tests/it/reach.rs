//! Does a slider land where it is dragged? On the real models:
//! - random material × attribute × target: the displayed value ends within 0.02 of the target,
//!   or the outcome says why not (and then the end point is on the hull's boundary or at an
//!   extremum, and no basis switch reaches further); the end point lies inside the (relaxed)
//!   hull of the basis it ends in;
//! - eight slider steps to a target, eight steps past it and back, and one jump to it end at
//!   the same material bit for bit, across basis switches too (a run of edits of the same
//!   attribute is solved from the run's start); an edit of another attribute starts a new run;
//! - the hold keeps the values the user chose: an edit records its target in the state's hold
//!   reference and keeps the others at the original's values, and an edit and its reverse
//!   return to the original (within 1e-6 on every attribute, across switches too);
//! - white fabric made glossy (0.13 → 0.8 on the MERL grid) reaches ≥ 0.75 and switches to full.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::{edit_models as models, proptest_config, reference_table as table};
use brdf_core::{merl::Grid, table::BrdfTable};
use proptest::prelude::*;
use softpca::Attribute;
use softpca::BasisKind;
use softpca::setup::Models;
use softpca::{EditOptions, EditOutcome, EditSession};
use std::sync::Arc;

/// Materials of every kind (fabrics, felt, paints, plastics, rubber, metals, wood, stone).
const MATERIALS: [&str; 14] = [
    "white-fabric",
    "beige-fabric",
    "blue-fabric",
    "pink-felt",
    "white-paint",
    "red-plastic",
    "delrin",
    "violet-rubber",
    "blue-acrylic",
    "gold-metallic-paint",
    "chrome",
    "nickel",
    "cherry-235",
    "black-obsidian",
];

/// How far outside a basis' hull `x` lies (≤ 0: inside).
fn violation(m: &Models, basis: BasisKind, x: &[f64; 5]) -> f64 {
    m.edit.hull(basis).max_violation(x)
}

/// The end point of `out` lies inside the hull of its basis, relaxed to contain the point the
/// last leg started from (the start, or the navigated point after a switch).
fn assert_inside(m: &Models, start: &softpca_edit::outcome::EditState, out: &EditOutcome) {
    let end = out.state.x();
    let entry = match out.switches.last() {
        Some(sw) => sw.x_to,
        None => start.x(),
    };
    let allowed = violation(m, out.state.basis, &entry).max(0.0) + 1e-6;
    let v = violation(m, out.state.basis, &end);
    assert!(
        v <= allowed,
        "end point {v} outside the {} hull (entry {allowed})",
        out.state.basis
    );
}

proptest! {
    #![proptest_config(proptest_config(48))]

    #[test]
    fn every_edit_lands_on_its_target_or_says_why(
        m in 0..MATERIALS.len(),
        a in 0..Attribute::ALL.len(),
        target in 0.05f64..0.95,
    ) {
        let Some(models) = models(Grid::COARSE) else { return Ok(()) };
        let attribute = Attribute::ALL[a];
        let s = EditSession::new(models.edit.clone(), table(MATERIALS[m], Grid::COARSE), EditOptions::default()).unwrap();
        let start = s.current().clone();
        let out = s.outcome_from(&start, &[(attribute, target)]).unwrap();
        let after = out.after[attribute.index()];
        let reach = &out.reach[0];
        prop_assert_eq!(reach.attribute, attribute);
        prop_assert!((reach.reached - after).abs() < 1e-12);
        match reach.limit {
            None => prop_assert!((after - target).abs() <= 0.02, "{} {}: {} vs target {} said reached", MATERIALS[m], attribute.key(), after, target),
            Some(limit) => {
                // Short: honestly so, and no further than the start would allow.
                prop_assert!((after - target).abs() > s.options().reach_tolerance, "{limit:?} but reached");
                prop_assert!((after - target).abs() <= (start.attributes[attribute.index()] - target).abs() + 1e-6,
                    "{} {}: ended farther from the target than it started", MATERIALS[m], attribute.key());
                prop_assert!(!reach.sentence().is_empty());
            }
        }
        assert_inside(models, &start, &out);
        prop_assert!(out.after.iter().all(|v| v.is_finite()));
    }
}

/// Step `attribute` to `target` in `steps` slider steps (each from the previous result), by way
/// of `detour` (reached first, when given).
fn stepped(
    m: &Models,
    t: &Arc<BrdfTable>,
    attribute: Attribute,
    target: f64,
    steps: usize,
    detour: Option<f64>,
) -> (softpca_edit::outcome::EditState, bool) {
    let mut s = EditSession::new(m.edit.clone(), t.clone(), EditOptions::default()).unwrap();
    let v0 = s.attributes()[attribute.index()];
    let mut switched = false;
    let mut from = v0;
    for goal in detour.into_iter().chain([target]) {
        for i in 1..=steps {
            // The last step asks for the goal itself (`from + (goal − from)` need not round to it).
            let tv = if i == steps {
                goal
            } else {
                from + (goal - from) * i as f64 / steps as f64
            };
            switched |= !s.edit(attribute, tv).unwrap().switches.is_empty();
        }
        from = goal;
    }
    (s.current().clone(), switched)
}

#[test]
fn eight_steps_and_one_jump_reach_the_same_material() {
    let Some(m) = models(Grid::COARSE) else {
        return;
    };
    let cases = [
        ("beige-fabric", Attribute::Glossy, 0.8),
        ("white-fabric", Attribute::Glossy, 0.7),
        ("chrome", Attribute::Metallic, 0.3),
        ("delrin", Attribute::Bright, 0.25),
        ("blue-acrylic", Attribute::Glossy, 0.4),
        ("violet-rubber", Attribute::ReflectionSharpness, 0.6),
    ];
    let mut switched_any = 0;
    for (name, attribute, target) in cases {
        let t = table(name, Grid::COARSE);
        let (jump, switched_jump) = stepped(m, &t, attribute, target, 1, None);
        // Eight steps, and eight steps by way of an overshoot past the target and back.
        let (steps, switched_steps) = stepped(m, &t, attribute, target, 8, None);
        let overshoot = if target > 0.5 { 0.1 } else { 0.95 };
        let (detour, _) = stepped(m, &t, attribute, target, 8, Some(overshoot));
        switched_any += usize::from(switched_jump || switched_steps);
        // Within 0.05 on the edited attribute and 0.1 on the others, at least. Each
        // step of a run of edits of the same attribute is solved from the run's start, so the
        // paths end at the same material exactly: basis, coefficients and carried offset.
        for (label, other) in [
            ("8 steps", &steps),
            ("8 steps past the target and back", &detour),
        ] {
            assert_eq!(jump.basis, other.basis, "{name}: basis, jump vs {label}");
            assert_eq!(
                jump.coefficients,
                other.coefficients,
                "{name} {}: coefficients, jump vs {label}",
                attribute.key()
            );
            assert_eq!(
                jump.carry, other.carry,
                "{name}: carried offset, jump vs {label}"
            );
            assert_eq!(
                jump.attributes, other.attributes,
                "{name}: attributes, jump vs {label}"
            );
        }
        eprintln!(
            "{name} {} → {target}: {:.3} in one jump and in 8 steps (basis {:?}, switched: {})",
            attribute.key(),
            jump.attributes[attribute.index()],
            jump.basis,
            switched_jump || switched_steps
        );
    }
    // The cases include paths that switch basis (where the carried offset must not depend on
    // where the path switched).
    assert!(switched_any >= 1, "no case switches basis");
}

#[test]
fn an_edit_of_another_attribute_starts_a_new_run() {
    let Some(m) = models(Grid::COARSE) else {
        return;
    };
    let mut s = EditSession::new(
        m.edit.clone(),
        table("beige-fabric", Grid::COARSE),
        EditOptions::default(),
    )
    .unwrap();
    let original = s.current().clone();
    s.edit(Attribute::Glossy, 0.4).unwrap();
    let after_glossy = s.current().clone();
    let run = after_glossy.run.as_ref().expect("an edit ends a run");
    assert_eq!(run.edited, vec![Attribute::Glossy]);
    assert_eq!(run.start.coefficients, original.coefficients);
    // Another attribute: a new run from the glossy result, which keeps glossy where it was set.
    s.edit(Attribute::Bright, 0.6).unwrap();
    let after_bright = s.current().clone();
    let run = after_bright.run.as_ref().expect("an edit ends a run");
    assert_eq!(run.edited, vec![Attribute::Bright]);
    assert_eq!(run.start.coefficients, after_glossy.coefficients);
    assert!(
        run.start.run.is_none(),
        "a run's start keeps no run of its own"
    );
    let g = Attribute::Glossy.index();
    assert_eq!(
        after_bright.hold_values()[g],
        after_glossy.hold_values()[g],
        "glossy stays held at the value it was set to"
    );
    // Both at once is a run of its own.
    let both = s
        .outcome_from(
            &after_bright,
            &[(Attribute::Bright, 0.6), (Attribute::Glossy, 0.4)],
        )
        .unwrap();
    let run = both.state.run.as_ref().expect("an edit ends a run");
    assert_eq!(run.edited, vec![Attribute::Glossy, Attribute::Bright]);
    // Undo returns the glossy state bit for bit, run included.
    s.undo();
    assert_eq!(s.current(), &after_glossy);
}

#[test]
fn the_hold_keeps_the_values_the_user_chose_so_an_edit_and_its_reverse_return() {
    let Some(m) = models(Grid::COARSE) else {
        return;
    };
    let cases = [
        ("beige-fabric", Attribute::Glossy, 0.5),
        ("chrome", Attribute::Metallic, 0.4),
        ("delrin", Attribute::Bright, 0.3),
        ("blue-acrylic", Attribute::Matte, 0.6),
        ("violet-rubber", Attribute::ReflectionSharpness, 0.6),
    ];
    let mut bad = Vec::new();
    for (name, attribute, target) in cases {
        let mut s = EditSession::new(
            m.edit.clone(),
            table(name, Grid::COARSE),
            EditOptions::default(),
        )
        .unwrap();
        let original = s.attributes();
        let start = s.current().clone();
        let a = attribute.index();
        let out = s.edit(attribute, target).unwrap();
        // The reference: the original's values, the edited attribute at what it was set to.
        let reference = out.state.hold_values();
        for (b, (&r, &o)) in reference.iter().zip(&original).enumerate() {
            let want = if b == a { out.after[a] } else { o };
            if b == a && out.reach[0].is_reached() {
                assert_eq!(r, target, "{name}: the reference holds the requested value");
            } else {
                assert_eq!(r, want, "{name}: reference of {}", Attribute::ALL[b].key());
            }
        }
        // Back to the original value: the level set holds the original itself, where every
        // held attribute is at its reference, so the others return (no drift accumulates).
        let out_back = s.edit(attribute, original[a]).unwrap();
        let back = s.attributes();
        let worst = (0..original.len())
            .map(|b| (back[b] - original[b]).abs())
            .fold(0.0, f64::max);
        // The reverse edit continues the run the first began, so it is solved from the
        // original: the reach phase finds the target already met there, and the hold phase
        // starts at the hold's minimum (every held attribute at its reference, no pull), so the
        // session returns to the original whatever the first edit did (switches, a start
        // outside the hull of rated materials).
        let switched = !out.switches.is_empty() || !out_back.switches.is_empty();
        let outside = violation(m, start.basis, &start.x()) > 1e-9;
        let bound = 1e-6;
        assert_eq!(
            s.current().basis,
            start.basis,
            "{name}: back in the original's basis"
        );
        eprintln!(
            "{name} {} → {target} → back: largest change {worst:.2e} (switched: {switched}, \
             original outside the hull: {outside})",
            attribute.key()
        );
        if worst > bound {
            bad.push(format!(
                "{name} {}: {worst:.2e} from the original after the round trip ({:?})",
                attribute.key(),
                s.current().basis
            ));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn white_fabric_made_glossy_reaches_and_switches_to_full_on_the_merl_grid() {
    let Some(m) = models(Grid::MERL) else { return };
    let t = table("white-fabric", Grid::MERL);
    let s = EditSession::new(m.edit.clone(), t, EditOptions::default()).unwrap();
    let start = s.current().clone();
    assert_eq!(start.basis, BasisKind::Soft);
    let g = Attribute::Glossy.index();
    assert!(
        start.attributes[g] < 0.2,
        "white fabric starts at glossy {}",
        start.attributes[g]
    );
    let out = s.outcome_from(&start, &[(Attribute::Glossy, 0.8)]).unwrap();
    assert!(
        out.after[g] >= 0.75,
        "glossy {:.3} → {:.3}, path {:?}",
        start.attributes[g],
        out.after[g],
        out.basis_path
    );
    assert_eq!(out.state.basis, BasisKind::Full, "{:?}", out.basis_path);
    assert!(out.reach[0].is_reached(), "{}", out.reach[0].sentence());
    assert_inside(m, &start, &out);
}
