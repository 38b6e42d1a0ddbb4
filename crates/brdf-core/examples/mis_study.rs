//! Measurements of the path tracer (`brdf_core::pathtrace`):
//!
//! 1. convergence to the deterministic renderer (`brdf_core::render`) for a directional light,
//!    modelled as a 0.25° disk of the same irradiance: relative RMS against spp;
//! 2. under a synthetic sky with a sun, relative RMS against a high-spp MIS reference of
//!    BRDF-only, light-only and MIS sampling at equal render time.
//!
//! ```sh
//! cargo run --release -p brdf-core --example mis_study -- [MATERIAL] [coarse|merl]
//! ```

use brdf_core::envmap::{EnvMap, EnvSampler};
use brdf_core::glam::DVec3;
use brdf_core::pathtrace::{PathTraceOptions, Strategy, relative_rms, render_env};
use brdf_core::render::{DirectionalLight, RenderOptions, render_table};
use brdf_core::sampling::{SamplerOptions, TableSampler};
use brdf_core::{Grid, Interpolation, ReferenceSources, SourceKind, TabulateOptions};
use std::sync::Arc;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "blue-acrylic".into());
    let grid = match std::env::args().nth(2).as_deref() {
        Some("merl") => Grid::MERL,
        _ => Grid::COARSE,
    };
    let size = 64;
    let table = Arc::new(ReferenceSources::load_default()?.tabulate_with(
        SourceKind::Nbrdf,
        &name,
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
    println!("directional light (0.25° disk), MIS: relative RMS vs the deterministic render");
    for spp in [1, 4, 16, 64, 256] {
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
        println!("  {spp:>4} spp: {:.4}", relative_rms(&img, &det));
    }

    let sky = EnvMap::synthetic_sky(1024, DVec3::new(0.45, 0.65, 0.6), 1.5, 3000.0);
    let sky_s = EnvSampler::new(&sky);
    let run = |strategy, spp, seed| {
        let t = Instant::now();
        let img = render_env(
            &sampler,
            &sky,
            &sky_s,
            &PathTraceOptions {
                size,
                spp,
                seed,
                strategy,
                exposure_ev: 0.0,
            },
            &|_| {},
        );
        (img, t.elapsed().as_secs_f64())
    };
    let (reference, t_ref) = run(Strategy::MisPower, 4096, 999);
    println!("sky with sun: reference 4096 spp MIS in {t_ref:.1} s");
    // Time per spp of each strategy, then equal-time renders.
    let budget_s = 2.0;
    for strategy in [
        Strategy::Brdf,
        Strategy::Light,
        Strategy::MisBalance,
        Strategy::MisPower,
    ] {
        let (_, t16) = run(strategy, 16, 1);
        let spp = ((budget_s / (t16 / 16.0)) as usize).max(1);
        let (img, t) = run(strategy, spp, 2);
        println!(
            "  {strategy:?}: {spp} spp in {t:.2} s, relative RMS {:.4}",
            relative_rms(&img, &reference)
        );
    }
    Ok(())
}
