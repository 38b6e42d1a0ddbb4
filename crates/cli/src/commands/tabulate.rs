//! `softpca tabulate`: reference materials → MERL `.binary` files.

use super::common::{GridArg, SourceArg, load_sources};
use anyhow::{Context, Result, bail};
use brdf_core::table::TabulateOptions;
use std::path::PathBuf;

/// Tabulate reference materials on a Rusinkiewicz grid and write MERL .binary files.
///
/// Each cell holds the source's BRDF (1/sr) at the cell's lower-corner angles
/// (θh = (i/n)²·π/2, θd = j/n·π/2, φd = k/nφ·π), or −1 when those directions are below the
/// horizon. Examples:
///
///   softpca tabulate --material blue-acrylic -o blue-acrylic.binary
///
///   softpca tabulate --all --source sgd --grid coarse -o tables/
#[derive(clap::Args, Debug)]
#[command(group(clap::ArgGroup::new("which").required(true).args(["material", "all"])))]
pub struct Args {
    /// The material to tabulate (see `softpca materials`).
    #[arg(short, long, value_name = "NAME")]
    pub material: Option<String>,
    /// Tabulate all 100 materials; OUTPUT is then a directory (created if missing) that
    /// receives NAME.binary files.
    #[arg(long)]
    pub all: bool,
    /// Where the values come from.
    #[arg(short, long, value_enum, default_value_t = SourceArg::Nbrdf)]
    pub source: SourceArg,
    /// The grid: merl (90×90×180, 34,992,012-byte files) or coarse (30×30×60).
    #[arg(short, long, value_enum, default_value_t = GridArg::Merl)]
    pub grid: GridArg,
    /// Horizon tolerance: a cell is invalid when wi.z or wo.z < −tolerance at its angles.
    #[arg(long, default_value_t = 0.0, value_name = "T")]
    pub horizon_tolerance: f64,
    /// Output file (or directory with --all). Existing files are replaced atomically.
    #[arg(short, long, value_name = "OUTPUT")]
    pub output: PathBuf,
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    if !(args.horizon_tolerance.is_finite() && (0.0..=1.0).contains(&args.horizon_tolerance)) {
        bail!(
            "--horizon-tolerance must be within [0, 1], got {}",
            args.horizon_tolerance
        );
    }
    let refs = load_sources()?;
    let kind = args.source.kind();
    let grid = args.grid.grid();
    let options = TabulateOptions {
        horizon_tolerance: args.horizon_tolerance,
    };
    if let Some(name) = &args.material {
        if args.output.is_dir() {
            bail!(
                "{} is a directory; give a file name such as {}/{name}.binary",
                args.output.display(),
                args.output.display()
            );
        }
        let t0 = std::time::Instant::now();
        let table = refs.tabulate_with(kind, name, grid, options)?;
        tracing::info!(
            "tabulated {name} ({kind}) on {grid} in {:.1?}",
            t0.elapsed()
        );
        brdf_core::io::write_merl(&args.output, &table).context("cannot write the table")?;
        eprintln!(
            "wrote {} ({name}, {kind}, {grid} grid, {} valid cells)",
            args.output.display(),
            table.valid_count()
        );
        return Ok(());
    }
    // --all
    if args.output.exists() && !args.output.is_dir() {
        bail!(
            "with --all, --output must be a directory; {} is a file",
            args.output.display()
        );
    }
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create the directory {}", args.output.display()))?;
    let names: Vec<String> = refs.names().iter().map(|s| s.to_string()).collect();
    let bar = indicatif::ProgressBar::new(names.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    for name in &names {
        bar.set_message(name.clone());
        let table = refs.tabulate_with(kind, name, grid, options)?;
        let path = args.output.join(format!("{name}.binary"));
        brdf_core::io::write_merl(&path, &table).context("cannot write the table")?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    eprintln!(
        "wrote {} tables ({kind}, {grid} grid) to {}",
        names.len(),
        args.output.display()
    );
    Ok(())
}
