//! Criterion benches of the editor: an edit without reconstruction, an edit with the full
//! reconstruction of its table, and an edit that switches basis.
//!
//! Models come from the same cache as the integration tests (trained on first use).
//! `SOFTPCA_BENCH_GRID=merl` benches on the 90×90×180 grid (the targets' grid; models trained and
//! cached on first use, several minutes), default `coarse` (30×30×60).
#![allow(missing_docs, clippy::expect_used, clippy::unwrap_used)]

use brdf_core::sources::SourceKind;
use brdf_core::{merl::Grid, table::TabulateOptions};
use criterion::{Criterion, criterion_group, criterion_main};
use softpca::Attribute;
use softpca::{EditOptions, EditSession};
use softpca::{setup::ModelRequest, setup::Models};
use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;

fn bench_edit(c: &mut Criterion) {
    let Ok(data) = brdf_core::data::data_dir() else {
        eprintln!("skipping edit benches: reference data not found");
        return;
    };
    let grid = match std::env::var("SOFTPCA_BENCH_GRID").as_deref() {
        Ok("merl") => Grid::MERL,
        _ => Grid::COARSE,
    };
    let cache = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/softpca-test-cache");
    let ready = match Models::ensure(
        &ModelRequest {
            data_dir: data.clone(),
            grid,
            cache_dir: Some(cache),
            allow_training: true,
        },
        &mut |m| eprintln!("models: {m}"),
    ) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("skipping edit benches: {e}");
            return;
        }
    };
    let Ok(sources) = brdf_core::sources::ReferenceSources::load(&data) else {
        return;
    };
    let tab = |name: &str| {
        Arc::new(
            sources
                .tabulate_with(
                    SourceKind::Nbrdf,
                    name,
                    grid,
                    TabulateOptions {
                        horizon_tolerance: 0.01,
                    },
                )
                .expect("tabulate"),
        )
    };
    let mut g = c.benchmark_group(format!("edit-{grid}"));
    // Plain edits: several materials and attributes, ±0.1 from the start (no switch).
    let sessions: Vec<EditSession> = ["blue-acrylic", "delrin", "violet-rubber", "white-fabric"]
        .iter()
        .map(|n| {
            EditSession::new(ready.edit.clone(), tab(n), EditOptions::default()).expect("session")
        })
        .collect();
    let jobs: Vec<(usize, Attribute, f64)> = (0..sessions.len())
        .flat_map(|i| {
            [
                Attribute::Glossy,
                Attribute::Metallic,
                Attribute::Bright,
                Attribute::Rough,
            ]
            .into_iter()
            .flat_map(move |a| [(i, a, 0.1), (i, a, -0.1)])
        })
        .collect();
    let mut k = 0usize;
    g.bench_function("edit_no_switch", |b| {
        b.iter(|| {
            let (i, a, d) = jobs[k % jobs.len()];
            k += 1;
            let s = &sessions[i];
            let st = s.current();
            let t = (st.attributes[a.index()] + d).clamp(0.0, 1.0);
            black_box(s.outcome_from(st, &[(a, t)]).expect("edit"))
        })
    });
    let s = &sessions[0];
    g.bench_function("edit_plus_reconstruction", |b| {
        b.iter(|| {
            let st = s.current();
            let t = (st.attributes[Attribute::Glossy.index()] + 0.1).min(1.0);
            let o = s.outcome_from(st, &[(Attribute::Glossy, t)]).expect("edit");
            black_box(s.table_of(&o.state))
        })
    });
    // A switching edit: step beige fabric's glossy up like a slider until the next step crosses
    // the frontier, then bench that step.
    let mut beige = EditSession::new(
        ready.edit.clone(),
        tab("beige-fabric"),
        EditOptions::default(),
    )
    .expect("session");
    let mut target = beige.attributes()[Attribute::Glossy.index()];
    let mut found = None;
    for _ in 0..40 {
        target = (target + 0.05).min(1.0);
        let o = beige
            .outcome_from(beige.current(), &[(Attribute::Glossy, target)])
            .expect("edit");
        if !o.switches.is_empty() {
            found = Some(target);
            break;
        }
        beige.apply(&o);
    }
    match found {
        Some(t) => {
            g.bench_function("edit_switch", |b| {
                b.iter(|| {
                    black_box(
                        beige
                            .outcome_from(beige.current(), &[(Attribute::Glossy, t)])
                            .expect("edit"),
                    )
                })
            });
        }
        None => eprintln!("no switching edit found on this grid: edit_switch not benched"),
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(4));
    targets = bench_edit
}
criterion_main!(benches);
