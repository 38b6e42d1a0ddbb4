//! `softpca train`: tabulate (or read) the training tables and train the full and soft bases.

use super::common::{GridArg, print_json};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use softpca::{
    train::TrainParams, train::TrainProgress, train::TrainingSource, train::train_cached,
};
use softpca_basis::basis::FitStage;
use std::path::PathBuf;

/// Train the full basis (all materials) and the soft basis (diffuse materials, specularity below
/// 0.4) of the paper and store them in the model cache (reused when the inputs have not changed).
///
/// By default the 100 reference neural BRDFs of the data folder are tabulated on the MERL grid
/// (horizon tolerance 0.01, as Serrano's pipeline); `--merl-dir` trains on real MERL `.binary` files
/// instead. PC signs are aligned with Serrano et al.'s published pcL when the data folder holds it.
///
///   softpca train
///   softpca train --merl-dir ~/merl --out ./models
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Reference data folder (default: $SOFTPCA_DATA, else ../shared/data).
    #[arg(long, value_name = "DIR", conflicts_with = "merl_dir")]
    pub data: Option<PathBuf>,
    /// Train on every *.binary MERL file in this directory instead of the reference nets.
    #[arg(long, value_name = "DIR")]
    pub merl_dir: Option<PathBuf>,
    /// Directory for the model file (default: $SOFTPCA_CACHE, else the user's cache dir).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Grid the reference nets are tabulated on.
    #[arg(long, value_enum, default_value_t = GridArg::Merl)]
    pub grid: GridArg,
    /// Components kept per basis (≥ 5).
    #[arg(long, default_value_t = softpca_basis::basis::DEFAULT_COMPONENTS)]
    pub components: usize,
    /// Retrain even if the cache holds a model for these inputs.
    #[arg(long)]
    pub force: bool,
    /// Print the training report as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    if args.components < softpca_basis::basis::NUM_COORDS {
        bail!(
            "--components must be at least {}, got {}",
            softpca_basis::basis::NUM_COORDS,
            args.components
        );
    }
    let data_dir = match &args.data {
        Some(d) => d.clone(),
        None => brdf_core::data::data_dir().context("cannot find the reference data")?,
    };
    let projections = data_dir.join("serrano2016/serrano2016_projections_Lab_L.csv");
    let mut params = TrainParams {
        components: args.components,
        ..TrainParams::default()
    };
    if projections.is_file() {
        params.serrano_projections = Some(projections);
    } else {
        eprintln!(
            "note: {} not found: PC signs follow the largest-entry convention, not Serrano's",
            projections.display()
        );
    }
    let source = match &args.merl_dir {
        Some(d) => {
            if !d.is_dir() {
                bail!("--merl-dir {} is not a directory", d.display());
            }
            TrainingSource::MerlDir(d.clone())
        }
        None => TrainingSource::ReferenceNets {
            data_dir: data_dir.clone(),
            grid: args.grid.grid(),
            horizon_tolerance: 0.01,
        },
    };
    if args.force {
        let key = softpca::train::cache_key(&source, &params)?;
        let path = softpca::models::cached_model_path(args.out.as_deref(), key)?;
        if path.is_file() {
            std::fs::remove_file(&path)
                .with_context(|| format!("cannot remove the cached {}", path.display()))?;
        }
    }
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg:40} [{bar:30}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let t0 = std::time::Instant::now();
    let (set, path, hit) = train_cached(&source, &params, args.out.as_deref(), &mut |p| match p {
        TrainProgress::Loaded { done, total, name } => {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
            bar.set_message(format!("loading {name}"));
        }
        TrainProgress::Fitting { kind, stage } => {
            bar.set_length(100);
            let (msg, pos) = match stage {
                FitStage::Mapping => ("mapping", 0.0),
                FitStage::Gram(f) => ("Gram matrix", f * 90.0),
                FitStage::Eigen => ("eigen-decomposition", 92.0),
                FitStage::Components => ("principal components", 96.0),
            };
            bar.set_position(pos as u64);
            bar.set_message(format!("{kind} basis: {msg}"));
        }
        TrainProgress::Evaluating { done, total } => {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
            bar.set_message("reconstruction errors".to_string());
        }
        TrainProgress::CacheHit(p) => bar.set_message(format!("cached: {}", p.display())),
        TrainProgress::Perceptual(stage) => bar.set_message(format!("perceptual: {stage:?}")),
    })?;
    bar.finish_and_clear();
    let mut set = set;
    if set.report.full.error_vs_k.is_empty() || set.report.soft.error_vs_k.is_empty() {
        // A set cached before the report carried the error-vs-K table: add it (needs the tables).
        eprintln!("adding the reconstruction error vs K to the cached report…");
        let tables = softpca::train::load_training_tables(&source, &mut |_| {})?;
        let all: Vec<(&str, &brdf_core::table::BrdfTable)> =
            tables.iter().map(|(n, t)| (n.as_str(), t)).collect();
        set.report.full.error_vs_k = softpca::train::error_vs_k_table(&set.full, &all)?;
        set.report.soft.error_vs_k = softpca::train::error_vs_k_table(&set.soft, &all)?;
        drop(tables);
        set.save(&path)
            .with_context(|| format!("cannot update {}", path.display()))?;
    }
    if args.json {
        return print_json(&serde_json::json!({
            "model_file": path.display().to_string(),
            "from_cache": hit,
            "seconds": t0.elapsed().as_secs_f64(),
            "report": set.report,
            "perceptual": set.perceptual.as_ref().map(|p| &p.report),
        }));
    }
    print!("{}", set.report.to_text());
    if let Some(p) = &set.perceptual {
        print!("{}", p.report.to_text());
    }
    println!(
        "model file: {} ({})",
        path.display(),
        if hit { "from cache" } else { "trained now" }
    );
    Ok(())
}
