//! Criterion benchmarks of brdf-core: tabulating one NBRDF material on the full MERL grid,
//! reading and writing a MERL file, and per-call lookup.

use brdf_core::bxdf::Bxdf;
use brdf_core::nbrdf::NbrdfSet;
use brdf_core::{io, merl::Grid, table::TabulateOptions, table::tabulate};
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use std::hint::black_box;

fn load() -> Option<NbrdfSet> {
    match NbrdfSet::load_default() {
        Ok(s) => Some(s),
        Err(e) => {
            eprintln!("skipping benches that need the reference data: {e}");
            None
        }
    }
}

fn benches(c: &mut Criterion) {
    let Some(set) = load() else { return };
    let Some(net) = set.get("blue-acrylic") else {
        return;
    };
    let mut g = c.benchmark_group("brdf-core");
    g.sample_size(30);
    g.bench_function("tabulate_nbrdf_full_grid", |b| {
        b.iter(|| tabulate(black_box(net), Grid::MERL, TabulateOptions::default()))
    });
    let table = tabulate(net, Grid::MERL, TabulateOptions::default());
    let dir = match tempfile::tempdir() {
        Ok(d) => d,
        Err(e) => {
            eprintln!("no temp dir: {e}");
            return;
        }
    };
    let path = dir.path().join("blue-acrylic.binary");
    if let Err(e) = io::write_merl(&path, &table) {
        eprintln!("cannot write: {e}");
        return;
    }
    g.bench_function("read_merl_full_grid", |b| {
        b.iter(|| io::read_merl(black_box(&path)))
    });
    let out = dir.path().join("out.binary");
    g.bench_function("write_merl_full_grid", |b| {
        b.iter(|| io::write_merl(black_box(&out), black_box(&table)))
    });
    // Per-call lookup over a fixed set of 1024 direction pairs.
    let mut s = 12345u64;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let pairs: Vec<(DVec3, DVec3)> = (0..1024)
        .map(|_| {
            let mut d = || {
                let (t, p) = (rnd() * 1.5, rnd() * std::f64::consts::TAU);
                DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
            };
            (d(), d())
        })
        .collect();
    let mut k = 0usize;
    g.bench_function("lookup_nearest_per_call", |b| {
        b.iter(|| {
            k = (k + 1) & 1023;
            let (wi, wo) = pairs[k];
            table.eval(black_box(wo), black_box(wi))
        })
    });
    g.finish();
}

criterion_group!(brdf, benches);
criterion_main!(brdf);
