//! Measurements of the path tracer (`brdf_core::pathtrace`):
//!
//! 1. convergence to the deterministic renderer (`brdf_core::render`) for a directional light,
//!    modelled as a 0.25° disk of the same irradiance: relative RMS against spp;
//! 2. under a synthetic sky with a sun, relative RMS against a high-spp reference of BRDF-only,
//!    light-only, two-sample MIS (balance, power) and one-sample mixture MIS at equal render
//!    CPU time (process CPU seconds, all threads; each strategy's cost per spp is the minimum of three 32-spp runs, so a loaded
//!    machine skews it less; `RENDERS` renders per strategy, 3 by default, their RMS and
//!    spread printed; `MIXTURE_C=0.5,0.95` adds the mixture at fixed BRDF fractions).
//!
//! ```sh
//! cargo run --release -p brdf-core --example mis_study -- [MATERIAL,...] [coarse|merl] [SECONDS]
//! ```

use brdf_core::envmap::{EnvMap, EnvSampler};
use brdf_core::glam::DVec3;
use brdf_core::pathtrace::{
    PathTraceOptions, Strategy, choose_brdf_fraction, relative_rms, render_env,
};
use brdf_core::render::{DirectionalLight, RenderOptions, render_table};
use brdf_core::sampling::{SamplerOptions, TableSampler};
use brdf_core::{Grid, Interpolation, ReferenceSources, SourceKind, TabulateOptions};
use std::sync::Arc;
use std::time::Instant;

/// CPU seconds used by this process so far (all threads; Linux `/proc/self/stat`, 100 Hz ticks),
/// or `None` elsewhere: on a machine shared with other work this is steadier than wall time.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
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

        let light = DirectionalLight::new(35.0, 50.0, std::f64::consts::PI);
        let det = render_table(
            &table,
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
                &sampler,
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

        let c = choose_brdf_fraction(&sampler, &sky, &sky_s, size, 0);
        let run_c = |strategy, spp, seed, c: f64| {
            timed(|| {
                render_env(
                    &sampler,
                    &sky,
                    &sky_s,
                    &PathTraceOptions {
                        size,
                        spp,
                        seed,
                        strategy,
                        exposure_ev: 0.0,
                        brdf_fraction: Some(c),
                    },
                    &|_| {},
                )
            })
        };
        let run = |strategy, spp, seed| run_c(strategy, spp, seed, c);
        let (reference, t_ref) = run(Strategy::MisBalance, 4096, 999);
        println!(
            "  sky with sun: reference 4096 spp two-sample MIS (balance) in {t_ref:.1} s; mixture BRDF fraction c = {c}"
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
            let spp = ((budget_s / (t16 / 16.0)) as usize).max(1);
            // Three independent renders: the RMS of a heavy-tailed estimator varies from one
            // render to the next; their root-mean-square is reported with the spread.
            let errs: Vec<(f64, f64)> = (0..renders)
                .map(|k| {
                    let (img, t) = run(strategy, spp, 2 + k);
                    (relative_rms(&img, &reference), t)
                })
                .collect();
            let nr = errs.len() as f64;
            let rms = (errs.iter().map(|e| e.0 * e.0).sum::<f64>() / nr).sqrt();
            let (lo, hi) = errs.iter().fold((f64::INFINITY, 0.0f64), |(a, b), e| {
                (a.min(e.0), b.max(e.0))
            });
            let t = errs.iter().map(|e| e.1).sum::<f64>() / nr;
            println!(
                "    {strategy:?} (c {c}): {:.0} µs/spp/image, {spp} spp in {t:.2} s, relative RMS {rms:.4} (renders {lo:.4}…{hi:.4})",
                t16 / 16.0 * 1e6,
            );
        }
    }
    Ok(())
}
