//! Measurements of the path tracer (`brdf_core::pathtrace`):
//!
//! 1. convergence to the deterministic renderer (`brdf_core::render`) for a directional light,
//!    modelled as a 0.25° disk of the same irradiance: relative RMS against spp;
//! 2. under a synthetic sky with a sun, relative RMS against a high-spp reference (two
//!    independent two-sample balance renders averaged; their difference gives the reference's
//!    own noise, also removed from each error in quadrature) of BRDF-only,
//!    light-only, two-sample MIS (balance, power) and one-sample mixture MIS at equal render
//!    CPU time (process CPU seconds, all threads; each strategy's cost per spp is the minimum of
//!    three 32-spp runs, so a loaded machine skews it less; `RENDERS` renders per strategy, 3 by
//!    default, their RMS and spread printed). The mixture runs twice: with the image-wide
//!    fraction of `choose_brdf_fraction` (the default of `render_env`) and with the per-pixel
//!    fractions of `BrdfFractionMap`, whose pilot's CPU time is taken out of its budget;
//!    `MIXTURE_C=0.5,0.95` adds the mixture at fixed fractions.
//!
//! ```sh
//! cargo run --release -p brdf-core --example mis_study -- [MATERIAL,...] [coarse|merl] [SECONDS]
//! ```

use brdf_core::envmap::{EnvMap, EnvSampler};
use brdf_core::glam::DVec3;
use brdf_core::pathtrace::{
    BrdfFractionMap, PathTraceOptions, Strategy, choose_brdf_fraction, relative_rms, render_env,
    render_env_with_fractions,
};
use brdf_core::render::{DirectionalLight, RenderOptions, render_table};
use brdf_core::sampling::{SamplerOptions, TableSampler};
use brdf_core::{
    merl::Grid, sources::ReferenceSources, sources::SourceKind, table::BrdfTable,
    table::Interpolation, table::TabulateOptions,
};
use std::sync::Arc;
use std::time::Instant;

/// CPU seconds used by this process so far (all threads: the sum of the on-CPU nanoseconds in
/// `/proc/self/task/*/schedstat`, Linux), or `None` elsewhere: on a machine shared with other
/// work this is steadier than wall time, and unlike `/proc/self/stat`'s 10 ms ticks it resolves
/// a short render.
fn cpu_seconds() -> Option<f64> {
    let mut ns = 0u64;
    for entry in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(entry.ok()?.path().join("schedstat")).ok()?;
        ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(ns as f64 * 1e-9)
}

/// Elapsed CPU seconds (wall seconds where CPU time is unavailable) of `f`.
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let (c0, t0) = (cpu_seconds(), Instant::now());
    let r = f();
    let dt = match (c0, cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => t0.elapsed().as_secs_f64(),
    };
    (r, dt)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let names = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "chrome,blue-acrylic,beige-fabric".into());
    let grid = match std::env::args().nth(2).as_deref() {
        Some("coarse") => Grid::COARSE,
        _ => Grid::MERL,
    };
    let budget_s: f64 = std::env::args()
        .nth(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2.0);
    let size = 64;
    let sources = ReferenceSources::load_default()?;
    let sky = EnvMap::synthetic_sky(1024, DVec3::new(0.45, 0.65, 0.6), 1.5, 3000.0);
    let sky_s = EnvSampler::new(&sky);
    for name in names.split(',') {
        let table = Arc::new(sources.tabulate_with(
            SourceKind::Nbrdf,
            name,
            grid,
            TabulateOptions {
                horizon_tolerance: 0.01,
            },
        )?);
        let sampler = TableSampler::new(table.clone(), &SamplerOptions::default());
        println!("{name} on the {grid} grid, {size}² pixels");

        directional_light_convergence(&sampler, &table, size);
        sky_at_equal_time(&sampler, &sky, &sky_s, size, budget_s)?;
    }
    Ok(())
}

/// A directional light (as a 0.25° disk) rendered by the path tracer's mixture MIS at growing
/// sample counts, against the deterministic render of the same light.
fn directional_light_convergence(sampler: &TableSampler, table: &BrdfTable, size: usize) {
    let light = DirectionalLight::new(35.0, 50.0, std::f64::consts::PI);
    let det = render_table(
        table,
        Interpolation::Nearest,
        &RenderOptions {
            size,
            lights: vec![light],
            exposure_ev: 0.0,
        },
    );
    let disk = EnvMap::disk_light(2048, light.direction_world(), 0.25, light.irradiance);
    let disk_s = EnvSampler::new(&disk);
    print!(
        "  directional light (0.25° disk), mixture MIS, relative RMS vs the deterministic render:"
    );
    for spp in [1, 4, 16, 64, 256, 1024] {
        let img = render_env(
            sampler,
            &disk,
            &disk_s,
            &PathTraceOptions {
                size,
                spp,
                ..Default::default()
            },
            &|_| {},
        );
        print!(" {spp} spp {:.4};", relative_rms(&img, &det));
    }
    println!();
}

/// Under a sky with a sun: a two-render reference, then each strategy (and mixture fraction) at
/// the same time budget, with the reference's own noise removed.
fn sky_at_equal_time(
    sampler: &TableSampler,
    sky: &EnvMap,
    sky_s: &EnvSampler,
    size: usize,
    budget_s: f64,
) -> Result<(), Box<dyn std::error::Error>> {
    let c = choose_brdf_fraction(sampler, sky, sky_s, size, 0);
    // The per-pixel fractions' pilot, timed: its cost is charged to the mixture's budget.
    let (map, t_pilot) = (0..3)
        .map(|_| timed(|| BrdfFractionMap::new(sampler, sky, sky_s, size, 0)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or("no pilot")?;
    // c < 0: the per-pixel map.
    let run_c = |strategy, spp, seed, c: f64| {
        timed(|| {
            render_env_with_fractions(
                sampler,
                sky,
                sky_s,
                &PathTraceOptions {
                    size,
                    spp,
                    seed,
                    strategy,
                    exposure_ev: 0.0,
                    brdf_fraction: Some(c.max(0.0)),
                },
                (c < 0.0).then_some(&map),
                &|_| {},
            )
        })
    };
    let run = |strategy, spp, seed| run_c(strategy, spp, seed, c);
    // The reference: two independent 2048-spp two-sample balance renders (no compensation,
    // image-wide c unused), averaged. Their difference estimates the reference's own
    // relative noise σ_ref = RMS(a − b)/2, which adds in quadrature to every error below
    // (independent errors): each error is also printed with it removed,
    // √(rms² − σ_ref²).
    let (ref_a, ta) = run(Strategy::MisBalance, 2048, 999);
    let (ref_b, tb) = run(Strategy::MisBalance, 2048, 1999);
    let sigma_ref = 0.5 * relative_rms(&ref_a, &ref_b);
    let mut reference = ref_a.clone();
    for (r, b) in reference.rgb.iter_mut().zip(&ref_b.rgb) {
        for c in 0..3 {
            r[c] = 0.5 * (r[c] + b[c]);
        }
    }
    println!(
        "  sky with sun: reference 2×2048 spp two-sample MIS (balance) in {:.1} s, its relative noise {sigma_ref:.4}; mixture BRDF fraction: image-wide c = {c}, per pixel mean {:.2} (pilot {:.0} ms, charged to the per-pixel mixture)",
        ta + tb,
        map.mean_on_sphere(),
        t_pilot * 1e3
    );
    // The pilot's c, then fixed fractions for comparison (MIXTURE_C=0.5,0.95).
    let extra: Vec<f64> = std::env::var("MIXTURE_C")
        .ok()
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_default();
    let mut rows: Vec<(Strategy, f64)> = [
        Strategy::Brdf,
        Strategy::Light,
        Strategy::MisBalance,
        Strategy::MisPower,
        Strategy::MisMixture,
    ]
    .into_iter()
    .map(|s| (s, c))
    .collect();
    // The default: per-pixel fractions (the row above is the image-wide c).
    rows.push((Strategy::MisMixture, -1.0));
    rows.extend(extra.iter().map(|&x| (Strategy::MisMixture, x)));
    let renders: u64 = std::env::var("RENDERS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    for (strategy, c) in rows {
        let run = |strategy, spp, seed| run_c(strategy, spp, seed, c);
        let t16 = (0..3)
            .map(|k| run(strategy, 32, 10 + k).1 / 2.0)
            .fold(f64::INFINITY, f64::min);
        // The per-pixel mixture's pilot comes out of its budget.
        let pilot = if c < 0.0 { t_pilot } else { 0.0 };
        let spp = (((budget_s - pilot) / (t16 / 16.0)) as usize).max(1);
        // Three independent renders: the RMS of a heavy-tailed estimator varies from one
        // render to the next; their root-mean-square is reported with the spread.
        let errs: Vec<(f64, f64)> = (0..renders)
            .map(|k| {
                let (img, t) = run(strategy, spp, 2 + k);
                (relative_rms(&img, &reference), t + pilot)
            })
            .collect();
        let nr = errs.len() as f64;
        let rms = (errs.iter().map(|e| e.0 * e.0).sum::<f64>() / nr).sqrt();
        let (lo, hi) = errs.iter().fold((f64::INFINITY, 0.0f64), |(a, b), e| {
            (a.min(e.0), b.max(e.0))
        });
        let t = errs.iter().map(|e| e.1).sum::<f64>() / nr;
        let label = if c < 0.0 {
            "per pixel".to_string()
        } else {
            format!("{c}")
        };
        let net = (rms * rms - sigma_ref * sigma_ref).max(0.0).sqrt();
        // The spp came from a timing on a shared machine; the renders' own CPU time says
        // what they cost. The error of an unbiased estimator goes as 1/√time, so the error
        // at exactly the budget is rms·√(t/budget): the equal-time figure.
        let at_budget = net * (t / budget_s).sqrt();
        println!(
            "    {strategy:?} (c {label}): {:.0} µs/spp/image, {spp} spp in {t:.2} s, relative RMS {rms:.4} (renders {lo:.4}…{hi:.4}; without the reference's noise {net:.4}; at {budget_s} s: {at_budget:.4})",
            t16 / 16.0 * 1e6,
        );
    }
    Ok(())
}
