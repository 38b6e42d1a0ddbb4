//! Timing of the importance sampler: the same loops as `softpca bench`'s `sampler_build_ms`,
//! `sample_ns` and `pdf_ns` (20,000 calls over θo = 0…85°, median and minimum of 20 passes),
//! plus `BrdfTable::eval` and the sampler's `eval` on the sampled pairs, for one table.
//!
//! ```sh
//! cargo run --release -p brdf-core --example sampler_speed -- [MATERIAL]   # MERL grid
//! COARSE=1 …                      # the coarse grid
//! ONLY=sample|dir|pdf|eval|fasteval|build|none PASSES=200 …  # one loop only (dir: the
//!                                  # direction without the value), for `perf stat -e task-clock`
//! HOT=1 …                         # with ONLY: 16 pairs repeated (all in cache)
//! ```
//!
//! On a machine shared with other work, CPU time (`perf stat -e task-clock`, the difference
//! between a mode and `none` over PASSES·20,000 calls) is steadier than wall time.
use brdf_core::bxdf::Bxdf;
use brdf_core::glam::DVec3;
use brdf_core::sampling::{SamplerOptions, TableSampler, rng::SplitMix64};
use brdf_core::{
    merl::Grid, sources::ReferenceSources, sources::SourceKind, table::TabulateOptions,
};
use std::sync::Arc;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "blue-acrylic".into());
    let t0 = Instant::now();
    let table = ReferenceSources::load_default()?.tabulate_with(
        SourceKind::Nbrdf,
        &name,
        if std::env::var_os("COARSE").is_some() {
            Grid::COARSE
        } else {
            Grid::MERL
        },
        TabulateOptions {
            horizon_tolerance: 0.01,
        },
    )?;
    eprintln!("tabulated in {:.1?}", t0.elapsed());
    let shared = Arc::new(table);
    let opts = SamplerOptions::default();
    let mut build = Vec::new();
    for _ in 0..if std::env::var_os("ONLY").is_some() {
        0
    } else {
        5
    } {
        let t = Instant::now();
        std::hint::black_box(TableSampler::new(shared.clone(), &opts));
        build.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let sampler = TableSampler::new(shared.clone(), &opts);
    let mut rng = SplitMix64::new(1);
    const CALLS: usize = 20_000;
    let wos: Vec<DVec3> = (0..CALLS)
        .map(|_| {
            let t = rng.next_f64() * 85f64.to_radians();
            let p = rng.next_f64() * std::f64::consts::TAU;
            DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
        })
        .collect();
    let us: Vec<[f64; 2]> = (0..CALLS).map(|_| rng.next_2d()).collect();
    let wis: Vec<DVec3> = wos
        .iter()
        .zip(&us)
        .map(|(wo, u)| sampler.sample(*wo, *u).map_or(DVec3::Z, |s| s.wi_local))
        .collect();
    if let Ok(mode) = std::env::var("ONLY") {
        // One loop only, 50 passes (for `perf stat`).
        let mut acc = 0.0f64;
        let passes: usize = std::env::var("PASSES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(50);
        for _ in 0..passes {
            let hot = std::env::var_os("HOT").is_some();
            for (k, (wo, u)) in wos.iter().zip(&us).enumerate() {
                let k = if hot { k % 16 } else { k };
                let (wo, u) = if hot { (&wos[k], &us[k]) } else { (wo, u) };
                let wo = std::hint::black_box(*wo);
                acc += match mode.as_str() {
                    "sample" => sampler.sample(wo, *u).map_or(0.0, |s| s.pdf),
                    "dir" => sampler
                        .distribution()
                        .sample_direction(wo, *u)
                        .map_or(0.0, |s| s.1),
                    "pdf" => sampler.pdf(wo, wis[k]),
                    "eval" => shared.eval(wo, wis[k])[0] as f64,
                    "fasteval" => sampler.eval(wo, wis[k])[0] as f64,
                    "acos" => wo.z.acos(),
                    "atan2" => wo.y.atan2(wo.x),
                    "sqrt" => wo.z.sqrt(),
                    "sincos" => {
                        let (a, b) = (wo.x * 3.0).sin_cos();
                        a + b
                    }
                    _ => 0.0,
                };
            }
        }
        if mode == "build" {
            for _ in 0..5 {
                std::hint::black_box(TableSampler::new(shared.clone(), &opts));
            }
        }
        println!("{acc}");
        return Ok(());
    }
    let (mut s_ns, mut p_ns, mut e_ns, mut f_ns) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..20 {
        let t = Instant::now();
        let mut acc = 0.0;
        for (wo, u) in wos.iter().zip(&us) {
            if let Some(s) = sampler.sample(std::hint::black_box(*wo), *u) {
                acc += s.pdf;
            }
        }
        std::hint::black_box(acc);
        s_ns.push(t.elapsed().as_secs_f64() * 1e9 / CALLS as f64);
        let t = Instant::now();
        let mut acc = 0.0;
        for (wo, wi) in wos.iter().zip(&wis) {
            acc += sampler.pdf(std::hint::black_box(*wo), *wi);
        }
        std::hint::black_box(acc);
        p_ns.push(t.elapsed().as_secs_f64() * 1e9 / CALLS as f64);
        let t = Instant::now();
        let mut acc = 0.0f32;
        for (wo, wi) in wos.iter().zip(&wis) {
            acc += shared.eval(std::hint::black_box(*wo), *wi)[0];
        }
        std::hint::black_box(acc);
        e_ns.push(t.elapsed().as_secs_f64() * 1e9 / CALLS as f64);
        let t = Instant::now();
        let mut acc = 0.0f32;
        for (wo, wi) in wos.iter().zip(&wis) {
            acc += sampler.eval(std::hint::black_box(*wo), *wi)[0];
        }
        std::hint::black_box(acc);
        f_ns.push(t.elapsed().as_secs_f64() * 1e9 / CALLS as f64);
    }
    let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
    let eps_mean = wos
        .iter()
        .map(|wo| sampler.distribution().defensive_fraction(*wo))
        .sum::<f64>()
        / CALLS as f64;
    eprintln!("mean defensive (cosine) fraction over the wo: {eps_mean:.3}");
    println!(
        "{name}: median/min build_ms {:.1}/{:.1} sample_ns {:.1}/{:.1} pdf_ns {:.1}/{:.1} table.eval_ns {:.1}/{:.1} sampler.eval_ns {:.1}/{:.1} bytes {}",
        median(build.clone()),
        min(&build),
        median(s_ns.clone()),
        min(&s_ns),
        median(p_ns.clone()),
        min(&p_ns),
        median(e_ns.clone()),
        min(&e_ns),
        median(f_ns.clone()),
        min(&f_ns),
        sampler.memory_bytes()
    );
    Ok(())
}
