//! Helpers shared by the subcommands: loading the reference data and tables, parsing vectors,
//! grids and sources, printing.

use anyhow::{Context, Result, bail};
use brdf_core::sources::{ReferenceSources, SourceKind};
use brdf_core::{merl::Grid, table::BrdfTable};
use softpca::{setup::ModelRequest, setup::Models};
use std::path::Path;

/// Grid choice on the command line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum GridArg {
    /// The 90×90×180 MERL grid (34,992,012-byte files).
    #[default]
    Merl,
    /// A coarse 30×30×60 grid (fast previews and tests).
    Coarse,
}

impl GridArg {
    /// The grid.
    pub fn grid(self) -> Grid {
        match self {
            GridArg::Merl => Grid::MERL,
            GridArg::Coarse => Grid::COARSE,
        }
    }
}

/// Source choice on the command line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum SourceArg {
    /// The neural BRDFs (Sztrajman et al. 2021), closest to the measurements.
    #[default]
    Nbrdf,
    /// The Shifted Gamma Distribution analytic fits.
    Sgd,
    /// The ABC analytic fits.
    Abc,
}

impl SourceArg {
    /// The library's kind.
    pub fn kind(self) -> SourceKind {
        match self {
            SourceArg::Nbrdf => SourceKind::Nbrdf,
            SourceArg::Sgd => SourceKind::Sgd,
            SourceArg::Abc => SourceKind::Abc,
        }
    }
}

/// Load the reference sources from the data folder, with context.
pub fn load_sources() -> Result<ReferenceSources> {
    let dir = brdf_core::data::data_dir().context("cannot find the reference data")?;
    tracing::info!("reference data: {}", dir.display());
    ReferenceSources::load(&dir).context("cannot load the reference materials")
}

/// Read a MERL file, with context.
pub fn read_table(path: &Path) -> Result<BrdfTable> {
    let t = brdf_core::io::read_merl(path).context("cannot read the BRDF table")?;
    tracing::info!(
        "read {} ({} grid, {} valid cells)",
        path.display(),
        t.grid(),
        t.valid_count()
    );
    Ok(t)
}

/// Parse `a,b,c` (finite numbers).
pub fn parse_vec3(s: &str) -> Result<[f64; 3], String> {
    let v = parse_list(s)?;
    match v.as_slice() {
        [a, b, c] => Ok([*a, *b, *c]),
        _ => Err(format!(
            "expected three comma-separated numbers x,y,z, got {s:?}"
        )),
    }
}

/// Parse a comma-separated list of finite numbers.
pub fn parse_list(s: &str) -> Result<Vec<f64>, String> {
    s.split(',')
        .map(|p| {
            let p = p.trim();
            let v: f64 = p
                .parse()
                .map_err(|_| format!("{p:?} is not a number (in {s:?})"))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("{p:?} is not a finite number"))
            }
        })
        .collect()
}

/// Refuse to write `output` over `input`.
pub fn refuse_overwrite_input(input: &Path, output: &Path) -> Result<()> {
    if let (Ok(a), Ok(b)) = (input.canonicalize(), output.canonicalize())
        && a == b
    {
        bail!(
            "refusing to overwrite the input {} with the output",
            input.display()
        );
    }
    Ok(())
}

/// Print a JSON value (pretty) on stdout.
pub fn print_json(v: &serde_json::Value) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    serde_json::to_writer_pretty(&mut out, v).context("cannot write JSON to stdout")?;
    writeln!(out).context("cannot write to stdout")?;
    Ok(())
}

/// The editing models for `grid` from the cache (or `cache_dir`), training and caching them on the
/// first run; progress goes to stderr.
pub fn prepare_models(data: &Path, grid: Grid, cache_dir: Option<&Path>) -> Result<Models> {
    Models::ensure(
        &ModelRequest {
            data_dir: data.to_path_buf(),
            grid,
            cache_dir: cache_dir.map(Path::to_path_buf),
            allow_training: true,
        },
        &mut |m| eprintln!("  {m}"),
    )
    .context("cannot prepare the models")
}
