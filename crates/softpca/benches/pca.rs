//! Benchmarks of the bases: training both bases from tabulated tables, projecting one
//! table, reconstructing one table from 5 × 3 coefficients, and loading a model file — on the full
//! MERL grid, from the 100 reference nets (tabulated once, outside the timings).
//!
//! `cargo bench -p softpca --bench pca` (needs the reference data; `SOFTPCA_BENCH_GRID=coarse` for a
//! quick run on the 30×30×60 grid).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use brdf_core::sources::{ReferenceSources, SourceKind};
use brdf_core::{merl::Grid, table::BrdfTable, table::TabulateOptions};
use criterion::{Criterion, criterion_group, criterion_main};
use softpca::BasisKind;
use softpca::models::ModelSet;
use softpca::{train::TrainParams, train::train_bases};
use std::hint::black_box;
use std::time::Duration;

fn grid() -> Grid {
    match std::env::var("SOFTPCA_BENCH_GRID").as_deref() {
        Ok("coarse") => Grid::COARSE,
        _ => Grid::MERL,
    }
}

fn tables() -> Vec<(String, BrdfTable)> {
    let refs = ReferenceSources::load_default().expect("reference data (set SOFTPCA_DATA)");
    let g = grid();
    refs.names()
        .iter()
        .map(|n| {
            let t = refs
                .tabulate_with(
                    SourceKind::Nbrdf,
                    n,
                    g,
                    TabulateOptions {
                        horizon_tolerance: 0.01,
                    },
                )
                .expect("tabulate");
            (n.to_string(), t)
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    let tables = tables();
    let data = brdf_core::data::data_dir().expect("data");
    let params = TrainParams {
        serrano_projections: Some(data.join("serrano2016/serrano2016_projections_Lab_L.csv")),
        evaluate: false,
        ..TrainParams::default()
    };
    let mut g = c.benchmark_group("pca");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("train_both_bases", |b| {
        b.iter(|| black_box(train_bases(&tables, &params, &mut |_| {}).expect("train")))
    });
    let set = train_bases(&tables, &params, &mut |_| {}).expect("train");
    let table = &tables
        .iter()
        .find(|(n, _)| n == "red-specular-plastic")
        .expect("material")
        .1;
    let coeffs = set.full.project(table).expect("project");
    g.sample_size(50).measurement_time(Duration::from_secs(5));
    for kind in [BasisKind::Full, BasisKind::Soft] {
        let basis = set.basis(kind);
        g.bench_function(format!("project_one_table_{kind}"), |b| {
            b.iter(|| black_box(basis.project(black_box(table)).expect("project")))
        });
        g.bench_function(format!("reconstruct_one_table_{kind}"), |b| {
            b.iter(|| black_box(basis.reconstruct(black_box(&coeffs))))
        });
    }
    g.bench_function("specularity_from_coefficients", |b| {
        b.iter(|| {
            black_box(softpca_basis::specularity::specularity_from_coefficients(
                &set.full,
                black_box(&coeffs),
            ))
        })
    });
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("models.spca");
    set.save(&path).expect("save");
    g.sample_size(10);
    g.bench_function("load_model_file_both_bases", |b| {
        b.iter(|| black_box(ModelSet::load(&path).expect("load")))
    });
    g.finish();
}

criterion_group!(pca, benches);
criterion_main!(pca);
