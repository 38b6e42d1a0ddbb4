//! Benchmarks of the perceptual stage: all 14 attribute networks at one point, convex
//! hull build, hull membership and projection, SVM frontier training and prediction, and the three
//! navigation paths — on the model set trained from the reference nets (full MERL grid by default,
//! cached under `target/softpca-test-cache` like the integration tests).
//!
//! `cargo bench -p softpca --bench perceptual` (needs the reference data; `SOFTPCA_BENCH_GRID=coarse`
//! for a quick run on the 30×30×60 grid).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use brdf_core::merl::Grid;
use criterion::{Criterion, criterion_group, criterion_main};
use softpca::BasisKind;
use softpca::models::ModelSet;
use softpca::{train::TrainParams, train::TrainingSource, train::train_cached};
use softpca_perceptual::frontier::Frontier;
use softpca_perceptual::hull::ConvexHull;
use softpca_perceptual::navigation;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

fn model_set() -> ModelSet {
    let data = brdf_core::data::data_dir().expect("reference data (set SOFTPCA_DATA)");
    let grid = match std::env::var("SOFTPCA_BENCH_GRID").as_deref() {
        Ok("coarse") => Grid::COARSE,
        _ => Grid::MERL,
    };
    let source = TrainingSource::ReferenceNets {
        data_dir: data.clone(),
        grid,
        horizon_tolerance: 0.01,
    };
    let params = TrainParams {
        serrano_projections: Some(data.join("serrano2016/serrano2016_projections_Lab_L.csv")),
        ..TrainParams::default()
    };
    let cache = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/softpca-test-cache");
    train_cached(&source, &params, Some(&cache), &mut |_| {})
        .expect("models")
        .0
}

fn benches(c: &mut Criterion) {
    let set = model_set();
    let p = set.perceptual.as_ref().expect("perceptual models");
    let training: Vec<_> = p.rated.iter().filter(|r| r.ratings.is_some()).collect();
    let beige = p
        .rated
        .iter()
        .find(|r| r.name == "beige-fabric")
        .expect("beige-fabric");
    let mut g = c.benchmark_group("perceptual");
    g.sample_size(50).measurement_time(Duration::from_secs(3));
    for kind in [BasisKind::Full, BasisKind::Soft] {
        let x = beige.x(kind);
        let nets = p.networks(kind);
        g.bench_function(format!("rbf_eval_14_{kind}"), |b| {
            b.iter(|| black_box(nets.predict(black_box(&x))))
        });
        g.bench_function(format!("rbf_gradient_glossy_{kind}"), |b| {
            b.iter(|| black_box(nets.gradient(softpca::Attribute::Glossy, black_box(&x))))
        });
        let pts: Vec<[f64; 5]> = training.iter().map(|r| r.x(kind)).collect();
        g.bench_function(format!("hull_build_{kind}"), |b| {
            b.iter(|| black_box(ConvexHull::build5(black_box(&pts)).unwrap()))
        });
        let hull = &p.hull[kind];
        g.bench_function(format!("hull_contains_{kind}"), |b| {
            b.iter(|| black_box(hull.contains(black_box(&x), ConvexHull::TOLERANCE)))
        });
        let outside: Vec<f64> = x.iter().map(|v| v * 1.6 + 0.3).collect();
        g.bench_function(format!("hull_project_outside_{kind}"), |b| {
            b.iter(|| black_box(hull.project(black_box(&outside))))
        });
        let all: Vec<[f64; 5]> = p.rated.iter().map(|r| r.x(kind)).collect();
        let spec: Vec<f64> = p.rated.iter().map(|r| r.specularity).collect();
        let fparams = p.frontier[kind].params().clone();
        g.bench_function(format!("svm_train_{kind}"), |b| {
            b.iter(|| black_box(Frontier::fit(black_box(&all), &spec, &fparams).unwrap()))
        });
        let f = &p.frontier[kind];
        g.bench_function(format!("svm_predict_{kind}"), |b| {
            b.iter(|| black_box(f.is_specular(black_box(&x))))
        });
    }
    let aff = &p.navigation.affine;
    let rbf = p.navigation.rbf.as_ref().expect("rbf navigation");
    g.bench_function("navigate_affine_full_to_soft", |b| {
        b.iter(|| black_box(aff.full_to_soft.apply(black_box(&beige.full))))
    });
    g.bench_function("navigate_affine_soft_to_full", |b| {
        b.iter(|| black_box(aff.soft_to_full.apply(black_box(&beige.soft))))
    });
    g.bench_function("navigate_rbf_full_to_soft", |b| {
        b.iter(|| black_box(rbf.apply(BasisKind::Full, black_box(&beige.full))))
    });
    g.bench_function("navigate_rbf_soft_to_full", |b| {
        b.iter(|| black_box(rbf.apply(BasisKind::Soft, black_box(&beige.soft))))
    });
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.bench_function("navigate_reproject_full_to_soft", |b| {
        b.iter(|| {
            black_box(navigation::reproject(&set.full, &set.soft, black_box(&beige.full)).unwrap())
        })
    });
    g.bench_function("navigate_reproject_soft_to_full", |b| {
        b.iter(|| {
            black_box(navigation::reproject(&set.soft, &set.full, black_box(&beige.soft)).unwrap())
        })
    });
    g.finish();
}

criterion_group!(perceptual, benches);
criterion_main!(perceptual);
