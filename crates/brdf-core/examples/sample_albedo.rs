//! Using the library from a renderer: load a MERL table (or tabulate a reference material),
//! build its importance sampler, and estimate the directional albedo with it and with cosine
//! sampling.
//!
//! ```sh
//! cargo run --release -p brdf-core --example sample_albedo -- chrome.binary
//! cargo run --release -p brdf-core --example sample_albedo            # tabulates chrome (needs the data)
//! ```

use brdf_core::bxdf::Bxdf;
use brdf_core::bxdf::sample_cosine;
use brdf_core::glam::DVec3;
use brdf_core::sampling::{SamplerOptions, TableSampler, rng::SplitMix64};
use brdf_core::{
    io::read_merl, merl::Grid, sources::ReferenceSources, sources::SourceKind, table::BrdfTable,
};
use std::sync::Arc;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let table: BrdfTable = match std::env::args().nth(1) {
        Some(path) => read_merl(&path)?,
        None => {
            ReferenceSources::load_default()?.tabulate(SourceKind::Nbrdf, "chrome", Grid::MERL)?
        }
    };
    let t0 = std::time::Instant::now();
    let sampler = TableSampler::new(Arc::new(table), &SamplerOptions::default());
    println!(
        "sampler built in {:.1?}, {} KiB",
        t0.elapsed(),
        sampler.memory_bytes() / 1024
    );
    // A renderer caches the distribution beside the table (serde):
    let json = serde_json::to_vec(sampler.distribution())?;
    println!("serialized distribution: {} KiB of JSON", json.len() / 1024);

    let n = 100_000;
    for theta_deg in [0.0f64, 30.0, 60.0, 80.0] {
        let t = theta_deg.to_radians();
        let wo = DVec3::new(t.sin(), 0.0, t.cos());
        let mut rng = SplitMix64::new(1);
        let (mut ours, mut ours2, mut cos, mut cos2) = (0.0, 0.0, 0.0, 0.0);
        for _ in 0..n {
            // f·cos θi / pdf, green channel
            let w = sampler
                .sample(wo, rng.next_2d())
                .map_or(0.0, |s| s.weight()[1]);
            ours += w;
            ours2 += w * w;
            let (wi, pdf) = sample_cosine(rng.next_2d());
            let w = sampler.eval(wo, wi)[1] as f64 * wi.z / pdf;
            cos += w;
            cos2 += w * w;
        }
        let nf = n as f64;
        let (m, mc) = (ours / nf, cos / nf);
        let (v, vc) = (ours2 / nf - m * m, cos2 / nf - mc * mc);
        println!(
            "θo {theta_deg:>4}°: albedo (G) {m:.4} ± {:.4} importance-sampled, {mc:.4} ± {:.4} cosine-sampled (variance {:.0}× lower)",
            (v / nf).sqrt(),
            (vc / nf).sqrt(),
            vc / v
        );
    }
    Ok(())
}
