//! The editor's two environment previews against each other: the GPU preview's environment lighting (the map's bright sources as lights plus
//! jittered half-vector quadrature of the rest, every batch accumulated as an idle preview
//! converges) and brdf-core's path tracer (one-sample MIS of the table's importance sampler and
//! the whole map's), on the same map, camera and table. The path tracer's own noise is measured
//! from two seeds so the difference can be read against it. GPU tests skip with a printed
//! `SKIPPED` line when no adapter exists (unless `CI` is set).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use brdf_core::merl::Grid;
use brdf_core::pathtrace::{PathTraceOptions, relative_rms, render_env};
use brdf_core::render::{LinearImage, pixel_normal};
use brdf_core::sampling::{SamplerOptions, TableSampler};
use softpca_editor::material::{AnalyticMaterial, tabulate_analytic};
use softpca_editor::preview::sphere::Slot;
use softpca_editor::preview::uniforms::ShadeParams;
use std::sync::Arc;

mod common;
use common::{device_or_skip, sky_renderer};

/// Keep the pixels well inside the disc (the silhouette's sub-pixel coverage differs).
fn inner(size: usize, rgb: Vec<[f32; 3]>) -> LinearImage {
    let mask = (0..size * size)
        .map(|i| {
            pixel_normal(i % size, i / size, size).is_some_and(|n| n.x * n.x + n.y * n.y < 0.9)
        })
        .collect();
    LinearImage {
        width: size,
        height: size,
        rgb,
        mask,
        exposure_ev: 0.0,
    }
}

#[test]
fn gpu_environment_lighting_matches_the_path_tracer() {
    let Some((_adapter, device, queue)) =
        device_or_skip("gpu_environment_lighting_matches_the_path_tracer")
    else {
        return;
    };
    let (env, split, mut r) = sky_renderer(&device, &queue);
    let whole = brdf_core::envmap::EnvMap {
        width: env.width,
        height: env.height,
        rgb: env.rgb.clone(),
    };
    let env_sampler = brdf_core::envmap::EnvSampler::new(&whole);
    let size = 64usize;
    let mut failures = Vec::new();
    for (name, m, bound) in [
        (
            "glossy",
            AnalyticMaterial {
                kd: [0.05, 0.05, 0.05],
                ks: 0.8,
                exponent: 120.0,
            },
            0.10,
        ),
        (
            "sharp glossy",
            AnalyticMaterial {
                kd: [0.02, 0.02, 0.02],
                ks: 0.9,
                exponent: 1000.0,
            },
            0.15,
        ),
    ] {
        let t = Arc::new(tabulate_analytic(&m, Grid::MERL));
        r.upload_table(&device, &queue, Slot::Edited, Some(t.as_ref()))
            .expect("upload");
        let params = ShadeParams {
            lights: split.lights.clone(),
            env_lighting: true,
            exposure: 1.0,
            background_rgb: [0.0; 3],
            radius: 1.0,
            ..ShadeParams::default()
        };
        let gpu = r
            .render_offscreen(&device, &queue, Slot::Edited, &params, size as u32, None)
            .expect("render");
        let gpu = inner(size, gpu.iter().map(|p| [p[0], p[1], p[2]]).collect());
        let sampler = TableSampler::new(t.clone(), &SamplerOptions::default());
        let trace = |seed| {
            let img = render_env(
                &sampler,
                &whole,
                &env_sampler,
                &PathTraceOptions {
                    size,
                    spp: 1024,
                    seed,
                    ..Default::default()
                },
                &|_| {},
            );
            inner(size, img.rgb)
        };
        let (a, b) = (trace(1), trace(2));
        // Two independent renders differ by √2 × one render's noise.
        let noise = relative_rms(&a, &b) / std::f64::consts::SQRT_2;
        let diff = relative_rms(&gpu, &a);
        println!(
            "{name}: GPU environment preview vs path tracer (1024 spp): relative RMS {diff:.4} \
             (path tracer noise {noise:.4})"
        );
        if diff >= bound {
            failures.push(format!("{name}: relative RMS {diff:.4} (bound {bound})"));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
