//! What an artist judges: a slider changes what it names and keeps the rest of the look. On the
//! MERL grid with the editor's models: highlight edits of diffuse materials keep the body colour
//! (its lightness and chromaticity, measured on the table over every body cell, independently of
//! the edit's own estimate) and the class; a drag moves the material smoothly; a second edit
//! keeps the first; asking for more never reaches less; pins hold.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::{edit_models, proptest_config, reference_table};
use brdf_core::{merl::Grid, table::BrdfTable};
use proptest::prelude::*;
use softpca::{Attribute, BasisKind};
use softpca::{EditOptions, EditSession, ReachLimit};
use softpca_edit::outcome::SwitchReason;
use softpca_edit::{
    body::BODY_LIGHTNESS_FLOOR, body::body_change, body::body_colour, body::lightness,
};
use std::sync::Arc;

fn session(name: &str, options: EditOptions) -> Option<(EditSession, Arc<BrdfTable>)> {
    let m = edit_models(Grid::MERL)?;
    let t = reference_table(name, Grid::MERL);
    Some((
        EditSession::new(m.edit.clone(), t.clone(), options).expect("session"),
        t,
    ))
}

/// Body lightness ratio and rg-chromaticity shift of a state's table against the original's.
fn body_of(
    s: &EditSession,
    original: &BrdfTable,
    state: &softpca_edit::outcome::EditState,
) -> (f64, f64) {
    let b0 = body_colour(original).expect("body cells");
    let b1 = body_colour(&s.table_of(state).0).expect("body cells");
    body_change(&b0, &b1)
}

const DIFFUSE: [&str; 4] = ["beige-fabric", "white-fabric", "pink-felt", "blue-fabric"];
const HIGHLIGHT: [Attribute; 3] = [
    Attribute::Glossy,
    Attribute::ReflectionStrength,
    Attribute::ReflectionSharpness,
];

/// Glossy, strength and sharpness of reflections → 0.85 on diffuse materials: a highlight, not a
/// dark metal. The body keeps its lightness (0.67–1.5×) and chromaticity (< 0.02), metallic rises
/// less than 0.3, and the edit either makes at least half the asked change or says it stopped to
/// keep the look.
#[test]
fn highlight_edits_of_diffuse_materials_keep_the_body_and_the_class() {
    for name in DIFFUSE {
        let Some((s, t)) = session(name, EditOptions::default()) else {
            return;
        };
        let start = s.current().clone();
        assert_eq!(start.basis, BasisKind::Soft, "{name} starts diffuse");
        for a in HIGHLIGHT {
            let v0 = start.attributes[a.index()];
            let o = s.outcome_from(&start, &[(a, 0.85)]).expect("edit");
            let (ratio, chroma) = body_of(&s, &t, &o.state);
            let metallic =
                o.after[Attribute::Metallic] - start.attributes[Attribute::Metallic.index()];
            let made = (o.after[a] - v0) / (0.85 - v0);
            eprintln!(
                "{name} {a}: {v0:.3} → {:.3} ({made:.2} of the way), body ×{ratio:.3}, chroma {chroma:.4}, metallic {metallic:+.3}, {:?}",
                o.after[a], o.reach[0].limit
            );
            assert!(
                (0.67..=1.5).contains(&ratio),
                "{name} {a}: body lightness ×{ratio:.3}"
            );
            assert!(
                chroma < 0.02,
                "{name} {a}: body chromaticity moved {chroma:.4}"
            );
            assert!(metallic < 0.3, "{name} {a}: metallic rose {metallic:.3}");
            match o.reach[0].limit {
                None => assert!((o.after[a] - 0.85).abs() <= 0.01),
                Some(l) if l.keeps_look() => {
                    let said = o.reach[0].sentence();
                    assert!(
                        said.contains("to go on"),
                        "{name} {a}: a stop to keep the look says what to release: {said}"
                    );
                }
                Some(other) => assert!(made >= 0.5, "{name} {a}: stopped at {made:.2} ({other:?})"),
            }
        }
    }
}

/// Every attribute that does not mean a change of body, to either end of its range, on
/// materials of every kind: the body keeps its lightness (the table's, 0.67–1.5× with the floor
/// it is held with), whichever bases the path went through, and asking for the end of the range
/// never reaches less than asking for a value short of it.
#[test]
fn edits_that_do_not_mean_a_change_of_body_keep_it_and_are_monotone() {
    let names = [
        "beige-fabric",
        "white-fabric",
        "pink-felt",
        "white-paint",
        "violet-rubber",
        "blue-acrylic",
        "gold-metallic-paint",
    ];
    for name in names {
        let Some((s, t)) = session(name, EditOptions::default()) else {
            return;
        };
        let start = s.current().clone();
        let f = BODY_LIGHTNESS_FLOOR / lightness(&body_colour(&t).expect("body"));
        for a in Attribute::ALL.into_iter().filter(|a| !a.changes_body()) {
            for (short, end) in [(0.85, 0.95), (0.15, 0.05)] {
                let dir = end - short;
                let o = s.outcome_from(&start, &[(a, end)]).expect("edit");
                let (ratio, _) = body_of(&s, &t, &o.state);
                let held = (ratio + f) / (1.0 + f);
                assert!(
                    (0.67..=1.5).contains(&held),
                    "{name} {a} → {end}: body ×{ratio:.3} (×{held:.3} with the floor), {:?}",
                    o.basis_path
                );
                let less = s.outcome_from(&start, &[(a, short)]).expect("edit");
                assert!(
                    (o.after[a] - less.after[a]) * dir.signum() >= -0.01,
                    "{name} {a}: {end} reached {:.3}, {short} reached {:.3}",
                    o.after[a],
                    less.after[a]
                );
            }
        }
    }
}

/// Unpinning the body colour and the class lets an edit that stopped to keep them go on.
#[test]
fn unpinning_the_look_lets_a_stopped_edit_go_on() {
    let Some((s, _)) = session("pink-felt", EditOptions::default()) else {
        return;
    };
    let start = s.current().clone();
    let a = Attribute::ReflectionStrength;
    let kept = s.outcome_from(&start, &[(a, 0.95)]).expect("edit");
    let free_options = EditOptions {
        hold_body: false,
        hold_class: false,
        ..EditOptions::default()
    };
    let (free, _) = session("pink-felt", free_options).expect("session");
    let freed = free.outcome_from(&start, &[(a, 0.95)]).expect("edit");
    assert!(
        freed.after[a] >= kept.after[a] - 0.01,
        "unpinned {:.3} vs pinned {:.3}",
        freed.after[a],
        kept.after[a]
    );
}

/// A highlight edit that stops to keep the class says so (not a pin the user never set), and
/// letting the class change goes on; pinning metallic instead stops it for the pin.
#[test]
fn a_stop_for_the_class_names_the_class() {
    let free = EditOptions {
        hold_class: false,
        ..EditOptions::default()
    };
    let mut pinned = EditOptions::default();
    pinned.pins.insert(Attribute::Metallic);
    let mut class_stops = 0;
    for name in DIFFUSE {
        let Some((s, t)) = session(name, EditOptions::default()) else {
            return;
        };
        let m = s.models().clone();
        let f = EditSession::new(m.clone(), t.clone(), free).expect("session");
        let p = EditSession::new(m, t, pinned).expect("session");
        let start = s.current().clone();
        for a in HIGHLIGHT {
            let kept = s.outcome_from(&start, &[(a, 0.85)]).expect("edit");
            if kept.reach[0].limit != Some(ReachLimit::Class) {
                continue;
            }
            class_stops += 1;
            let said = kept.reach[0].sentence();
            assert!(said.contains("class"), "{name} {a}: {said}");
            let freed = f.outcome_from(&start, &[(a, 0.85)]).expect("edit");
            assert_ne!(freed.reach[0].limit, Some(ReachLimit::Class), "{name} {a}");
            assert!(
                freed.after[a] > kept.after[a] + 0.01,
                "{name} {a}: class free {:.3}, kept {:.3}",
                freed.after[a],
                kept.after[a]
            );
            let o = p.outcome_from(&start, &[(a, 0.85)]).expect("edit");
            assert_ne!(
                o.reach[0].limit,
                Some(ReachLimit::Class),
                "{name} {a}: pinned"
            );
        }
    }
    assert!(class_stops > 0, "no highlight edit stopped for the class");
}

/// A slider's frames from `v0` toward `end`, 0.025 apart (`v0` itself excluded).
fn drag_frames(v0: f64, end: f64) -> Vec<f64> {
    let n = ((end - v0).abs() / 0.025) as usize;
    let dir = (end - v0).signum();
    (1..=n).map(|k| v0 + dir * 0.025 * k as f64).collect()
}

/// What the frames of a monotone drag reach, frames on and between grid levels alike: no frame
/// reaches less than an earlier one, and a frame that says it stopped is where the drag stops (no
/// later frame goes on past it).
struct DragReach<'a> {
    name: &'a str,
    attribute: Attribute,
    dir: f64,
    farthest: f64,
    stopped: Option<(f64, f64)>,
}

impl<'a> DragReach<'a> {
    fn new(name: &'a str, attribute: Attribute, v0: f64, dir: f64) -> Self {
        DragReach {
            name,
            attribute,
            dir,
            farthest: v0,
            stopped: None,
        }
    }

    fn frame(&mut self, target: f64, o: &softpca::EditOutcome) {
        let (name, a, dir) = (self.name, self.attribute, self.dir);
        let reached = o.after[a];
        assert!(
            (reached - self.farthest) * dir >= -0.01,
            "{name} {a}: {target:.3} reached {reached:.3}, an earlier frame {:.3}",
            self.farthest
        );
        if (reached - self.farthest) * dir > 0.0 {
            self.farthest = reached;
        }
        if let Some((at, value)) = self.stopped {
            assert!(
                (reached - value) * dir <= 0.01,
                "{name} {a}: {at:.3} stopped at {value:.3}, {target:.3} reached {reached:.3}"
            );
        } else if o.reach[0].limit.is_some() {
            self.stopped = Some((target, reached));
        }
    }
}

/// A slider dragged over its range in frames 0.025 apart: no frame moves another attribute by
/// more than 0.1 or the body lightness (of the table) by more than 25 % in all but a few frames
/// (where a drag its start basis cannot continue is taken over by the other basis' path), the
/// frames reach as [`DragReach`] says, and each monotone drag switches basis at most once.
#[test]
fn a_drag_moves_the_material_smoothly() {
    let (mut frames, mut all_jumps) = (0usize, 0usize);
    for (name, a) in [
        ("beige-fabric", Attribute::Glossy),
        ("white-fabric", Attribute::Matte),
        ("blue-acrylic", Attribute::Matte),
        ("gold-metallic-paint", Attribute::Rough),
    ] {
        let Some((s, t)) = session(name, EditOptions::default()) else {
            return;
        };
        let start = s.current().clone();
        let v0 = start.attributes[a.index()];
        for end in [0.9, 0.1] {
            let body0 = 1.0 + BODY_LIGHTNESS_FLOOR / lightness(&body_colour(&t).expect("body"));
            let (mut prev, mut prev_body, mut basis) = (start.attributes, body0, start.basis);
            let (mut switches, mut jumps) = (0, 0);
            let targets = drag_frames(v0, end);
            let mut reach = DragReach::new(name, a, v0, (end - v0).signum());
            for &target in &targets {
                let o = s.outcome_from(&start, &[(a, target)]).expect("edit");
                reach.frame(target, &o);
                // Lightness plus the floor the edit holds it with: a metal's near-black body
                // does not count noise as a jump.
                let (ratio, _) = body_of(&s, &t, &o.state);
                let body =
                    ratio + BODY_LIGHTNESS_FLOOR / lightness(&body_colour(&t).expect("body"));
                let other = (0..14)
                    .filter(|&b| b != a.index())
                    .map(|b| (o.state.attributes[b] - prev[b]).abs())
                    .fold(0.0, f64::max);
                let switched = o.state.basis != basis;
                if other > 0.1 || (body / prev_body - 1.0).abs() > 0.25 {
                    jumps += 1;
                    eprintln!(
                        "{name} {a} at {target:.3}: another attribute moved {other:.3}, body ×{:.3} in one frame (switched: {switched})",
                        body / prev_body
                    );
                }
                switches += usize::from(switched);
                (prev, prev_body, basis) = (o.state.attributes, body, o.state.basis);
            }
            assert!(
                switches <= 1,
                "{name} {a} toward {end}: {switches} switches"
            );
            frames += targets.len();
            all_jumps += jumps;
        }
    }
    assert!(
        all_jumps * 20 <= frames,
        "{all_jumps} of {frames} frames jump (more than 5 %)"
    );
}

/// A run changes basis at most once, so a monotone drag does too, frames between grid levels
/// included: drags whose path sits on the frontier (the specularity wanders about 0.35–0.4 as
/// they go), where the end's basis could flip back and forth. And a frame that says it stopped
/// is where the drag stops: no later frame goes on past it (a value between grid levels whose
/// step stops where the next level's step goes on is taken back from that level).
#[test]
fn a_monotone_drag_changes_basis_at_most_once_each_way() {
    for (name, a) in [
        ("beige-fabric", Attribute::Rough),
        ("red-fabric", Attribute::Hard),
        ("white-fabric", Attribute::ReflectionTint),
        ("red-fabric", Attribute::Plastic),
        ("beige-fabric", Attribute::Plastic),
    ] {
        let Some((s, _)) = session(name, EditOptions::default()) else {
            return;
        };
        let start = s.current().clone();
        let v0 = start.attributes[a.index()];
        for end in [0.9, 0.1] {
            let mut bases = vec![start.basis];
            let mut reach = DragReach::new(name, a, v0, (end - v0).signum());
            for target in drag_frames(v0, end) {
                let o = s.outcome_from(&start, &[(a, target)]).expect("edit");
                assert!(o.switches.len() <= 1, "{name} {a}: {:?}", o.basis_path);
                bases.push(o.state.basis);
                reach.frame(target, &o);
            }
            let changes = bases.windows(2).filter(|w| w[0] != w[1]).count();
            assert!(changes <= 1, "{name} {a} toward {end}: {bases:?}");
        }
    }
}

/// Metallic and tint of reflections mean a change of body, and the edit changes it no more than
/// the value asked needs: with the body's light hold the lightness moves less than with the body
/// free, and the edit gets as far.
#[test]
fn a_change_of_body_is_no_larger_than_the_value_asked_needs() {
    for (name, a, target) in [
        ("white-fabric", Attribute::ReflectionTint, 0.7),
        ("beige-fabric", Attribute::Metallic, 0.6),
    ] {
        let Some((held, t)) = session(name, EditOptions::default()) else {
            return;
        };
        let (free, _) = session(
            name,
            EditOptions {
                hold_body: false,
                ..EditOptions::default()
            },
        )
        .expect("session");
        let oh = held
            .outcome_from(held.current(), &[(a, target)])
            .expect("edit");
        let of = free
            .outcome_from(free.current(), &[(a, target)])
            .expect("edit");
        let (rh, _) = body_of(&held, &t, &oh.state);
        let (rf, _) = body_of(&free, &t, &of.state);
        eprintln!(
            "{name} {a} → {target}: reached {:.3}, body ×{rh:.3} held lightly; reached {:.3}, ×{rf:.3} free",
            oh.after[a], of.after[a]
        );
        let dir = (target - held.current().attributes[a.index()]).signum();
        assert!(
            (oh.after[a] - of.after[a]) * dir >= -0.02,
            "{name} {a}: reached {:.3} held lightly vs {:.3} free",
            oh.after[a],
            of.after[a]
        );
        assert!(
            rh.ln().abs() < rf.ln().abs(),
            "{name} {a}: body ×{rh:.3} held lightly vs ×{rf:.3} free"
        );
    }
}

/// Less tint of reflections does not mean a darker body: where white fabric could only go on
/// by turning dark (the rated materials with less tint there are dark), the edit stops, keeping
/// the body within its band, and says so.
#[test]
fn a_change_of_body_goes_only_the_way_the_attribute_means() {
    let Some((s, t)) = session("white-fabric", EditOptions::default()) else {
        return;
    };
    let a = Attribute::ReflectionTint;
    let o = s.outcome_from(s.current(), &[(a, 0.2)]).expect("edit");
    let (ratio, _) = body_of(&s, &t, &o.state);
    eprintln!(
        "white-fabric tint → 0.2: reached {:.3}, body ×{ratio:.3}, {:?}",
        o.after[a], o.reach[0].limit
    );
    assert!(ratio > 0.75, "body ×{ratio:.3}");
    assert!(
        o.after[a] < s.current().attributes[a.index()] - 0.02,
        "{:.3}",
        o.after[a]
    );
    assert_eq!(o.reach[0].limit, Some(ReachLimit::BodyColour));
}

/// A second edit keeps the first: glossy set, then rough dragged, keeps glossy within the pin
/// band; resetting rough (an edit back to its loaded value) resets only rough.
#[test]
fn a_second_edit_keeps_the_first_and_a_reset_resets_only_its_attribute() {
    let Some((mut s, _)) = session("beige-fabric", EditOptions::default()) else {
        return;
    };
    let (g, r) = (Attribute::Glossy, Attribute::Rough);
    let loaded_rough = s.attributes()[r];
    let set = s.edit(g, 0.38).expect("glossy").after[g];
    let second = s.edit(r, (loaded_rough - 0.15).max(0.0)).expect("rough");
    let band = EditOptions::default().pin_band;
    assert!(
        (second.after[g] - set).abs() <= band + 0.01,
        "glossy {set:.3} → {:.3}",
        second.after[g]
    );
    // The reset moves rough back toward its loaded value as far as it can while glossy stays
    // where it was set (or says which held attribute stopped it).
    let reset = s.edit(r, loaded_rough).expect("reset rough");
    assert!(
        (reset.after[g] - set).abs() <= band + 0.01,
        "glossy {set:.3} → {:.3} on reset",
        reset.after[g]
    );
    let back = (reset.after[r] - second.after[r]) / (loaded_rough - second.after[r]);
    match reset.reach[0].limit {
        None => assert!((reset.after[r] - loaded_rough).abs() <= 0.01),
        Some(l) => {
            assert!(back > 0.0, "the reset moved rough away ({back:.2}, {l:?})");
            assert!(
                reset.reach[0].sentence().contains("held")
                    || reset.reach[0].sentence().contains("unpin"),
                "{}",
                reset.reach[0].sentence()
            );
        }
    }
}

proptest! {
    #![proptest_config(proptest_config(12))]

    /// Over material × attribute × target: asking for more never ends nearer the start than
    /// asking for less, a value a hair away lands on a neighbouring material, and an edit of an
    /// attribute that does not mean a change of body keeps the body (the table's, 0.67–1.5×).
    #[test]
    fn edits_are_monotone_continuous_and_keep_the_body(
        m in 0usize..6, a in 0usize..14, target in 0.05f64..0.95,
    ) {
        let names = ["beige-fabric", "blue-acrylic", "pink-felt", "gold-metallic-paint", "white-paint", "violet-rubber"];
        let Some((s, t)) = session(names[m], EditOptions::default()) else { return Ok(()) };
        let a = Attribute::ALL[a];
        let start = s.current().clone();
        let v0 = start.attributes[a.index()];
        let dir = (target - v0).signum();
        let o = s.outcome_from(&start, &[(a, target)]).expect("edit");
        let more = s.outcome_from(&start, &[(a, (target + 0.1 * dir).clamp(0.0, 1.0))]).expect("edit");
        prop_assert!((more.after[a] - o.after[a]) * dir >= -0.01, "more asked reached less: {} vs {}", more.after[a], o.after[a]);
        let near = s.outcome_from(&start, &[(a, (target - 0.002 * dir).clamp(0.0, 1.0))]).expect("edit");
        let restarts = |o: &softpca::EditOutcome| {
            o.switches.iter().filter(|e| e.reason == SwitchReason::Restart).count()
        };
        if near.state.basis == o.state.basis && restarts(&near) == restarts(&o) {
            let d = (0..14).map(|b| (near.state.attributes[b] - o.state.attributes[b]).abs()).fold(0.0, f64::max);
            prop_assert!(d <= 0.1, "0.002 apart, {d:.3} apart");
        }
        if !a.changes_body() {
            // The lightness plus the floor the edit holds it with: a dark body is held in
            // absolute terms.
            let (ratio, _) = body_of(&s, &t, &o.state);
            let f = BODY_LIGHTNESS_FLOOR / lightness(&body_colour(&t).expect("body"));
            let held = (ratio + f) / (1.0 + f);
            prop_assert!((0.67..=1.5).contains(&held), "{a} → {target:.3}: body ×{ratio:.3} (×{held:.3} with the floor)");
        }
    }
}
