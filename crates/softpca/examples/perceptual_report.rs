//! Trains (or loads from the cache) both bases on the 100 reference nets, runs the perceptual
//! stage (attribute networks, SVM frontiers, hulls, navigation) and prints its report as JSON.
//!
//! `cargo run --release -p softpca --example perceptual_report -- [--cache DIR] [--grid coarse|merl] [--out FILE]`
use brdf_core::merl::Grid;
use softpca::{train::TrainParams, train::TrainingSource, train::train_cached};
use softpca_basis::serrano_data::SerranoPaths;
use softpca_perceptual::train::{PerceptualParams, train_perceptual};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let get = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let data = brdf_core::data::data_dir()?;
    let grid = if get("--grid").as_deref() == Some("coarse") {
        Grid::COARSE
    } else {
        Grid::MERL
    };
    let source = TrainingSource::ReferenceNets {
        data_dir: data.clone(),
        grid,
        horizon_tolerance: 0.01,
    };
    let params = TrainParams {
        serrano_projections: Some(data.join("serrano2016/serrano2016_projections_Lab_L.csv")),
        ..Default::default()
    };
    let cache = get("--cache").map(std::path::PathBuf::from);
    let t0 = std::time::Instant::now();
    let (set, path, hit) = train_cached(&source, &params, cache.as_deref(), &mut |_| {})?;
    eprintln!(
        "bases: {} (cache hit {hit}) in {:.1}s",
        path.display(),
        t0.elapsed().as_secs_f64()
    );
    let pp = PerceptualParams::default();
    let t1 = std::time::Instant::now();
    let models = train_perceptual(
        set.trained_bases(),
        &SerranoPaths::new(&data),
        &pp,
        &mut |s| eprintln!("  stage {s:?} at {:.1}s", t1.elapsed().as_secs_f64()),
    )?;
    let json = serde_json::to_string_pretty(&models.report)?;
    if let Some(out) = get("--out") {
        std::fs::write(out, &json)?;
    } else {
        println!("{json}");
    }
    if let Some(out) = get("--save") {
        let mut s = set.clone();
        s.perceptual = Some(models);
        s.save(std::path::Path::new(&out))?;
        eprintln!("saved {out}");
    }
    Ok(())
}
