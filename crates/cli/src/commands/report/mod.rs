//! `softpca report`: the paper's figures and tables (Malpica et al. 2017), regenerated from our own
//! cached models, as one offline HTML page with PNG figures beside it and `report.json` holding
//! every number the page shows.
//!
//! `sections` computes the figure sections (Fig. 1–8, 10–12), `tables` the tables (pcL
//! correlation, RBF RMSE, SVM accuracy, reconstruction errors, error vs K, edit reach, timings),
//! `figures` draws the plots (plotters, embedded font) and `html` writes the page.

mod figures;
mod html;
mod sections;
mod tables;

use super::common::GridArg;
use anyhow::{Context, Result, bail};
use brdf_core::render::{RenderOptions, render_table};
use brdf_core::sources::SourceKind;
use brdf_core::{
    merl::Grid, sources::ReferenceSources, table::BrdfTable, table::Interpolation,
    table::TabulateOptions,
};
use softpca::setup::Models;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Write the report: the paper's figures and tables from our models, with what the paper shows
/// beside each and where we differ.
///
///   softpca report --out softpca-report/ --open
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder (created): index.html, the PNG figures and report.json.
    #[arg(long, default_value = "softpca-report", value_name = "DIR")]
    pub out: PathBuf,
    /// Open index.html in the desktop's browser when done (xdg-open / open).
    #[arg(long)]
    pub open: bool,
    /// Grid of the models and tables (coarse: fast, for a quick look and the tests).
    #[arg(long, value_enum, default_value_t = GridArg::Merl)]
    pub grid: GridArg,
    /// Cache folder of trained models.
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
    /// Render size of the spheres in pixels.
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(32..=1024))]
    pub size: u32,
    /// Materials of the edit-reach sweep run here (spread over the specularity range; 0 skips
    /// it; 100 is the full sweep, minutes on the MERL grid).
    #[arg(long, default_value_t = 6, value_parser = clap::value_parser!(u32).range(0..=100))]
    pub sweep_materials: u32,
    /// Use a saved sweep instead of running one: the JSON that
    /// `cargo run --release -p softpca --example reach_sweep -- --cases FILE` writes.
    #[arg(long, value_name = "FILE")]
    pub sweep_cases: Option<PathBuf>,
}

/// What the sections share: the models, the data, the output folder and the tables tabulated
/// so far.
pub struct Ctx {
    /// Output folder.
    pub out: PathBuf,
    /// Grid.
    pub grid: Grid,
    /// The models.
    pub ready: Models,
    /// The reference materials.
    pub sources: ReferenceSources,
    /// Sphere render options.
    pub render: RenderOptions,
    /// Tables tabulated so far, by material.
    tables: HashMap<String, Arc<BrdfTable>>,
    /// Seconds per report step (shown in the timings table).
    pub steps: Vec<(String, f64)>,
}

impl Ctx {
    /// The reference table of a material on the report's grid (tabulated once).
    pub fn table(&mut self, name: &str) -> Result<Arc<BrdfTable>> {
        if let Some(t) = self.tables.get(name) {
            return Ok(t.clone());
        }
        let t = self
            .sources
            .tabulate_with(
                SourceKind::Nbrdf,
                name,
                self.grid,
                TabulateOptions {
                    horizon_tolerance: 0.01,
                },
            )
            .with_context(|| format!("cannot tabulate {name}"))?;
        let t = Arc::new(t);
        self.tables.insert(name.to_string(), t.clone());
        Ok(t)
    }

    /// Render a table to `file` (beside index.html) under the default key light; returns `file`.
    pub fn render_png(&self, table: &BrdfTable, file: &str) -> Result<String> {
        let path = self.out.join(file);
        render_table(table, Interpolation::Nearest, &self.render)
            .write_png(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        Ok(file.to_string())
    }

    /// A path beside index.html.
    pub fn path(&self, file: &str) -> PathBuf {
        self.out.join(file)
    }
}

/// A number for report.json: finite numbers as numbers, anything else as the string "n/a" (the
/// page shows the same).
pub fn num(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!(x)
    } else {
        serde_json::json!("n/a")
    }
}

/// A number for the page with `digits` decimals ("n/a" when not finite).
pub fn fmt(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "n/a".to_string()
    }
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    let t_all = Instant::now();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let data = brdf_core::data::data_dir().context("cannot find the reference data")?;
    let grid = args.grid.grid();
    eprintln!("models for the {grid} grid (trained and cached on the first run)…");
    let t0 = Instant::now();
    let ready = super::common::prepare_models(&data, grid, args.cache_dir.as_deref())?;
    let models_s = t0.elapsed().as_secs_f64();
    eprintln!(
        "models ready in {models_s:.1} s ({}, {})",
        ready.path.display(),
        if ready.trained {
            "trained now"
        } else {
            "from the cache"
        }
    );
    let sources = ReferenceSources::load(&data).context("cannot load the reference materials")?;
    let mut ctx = Ctx {
        out: args.out.clone(),
        grid,
        ready,
        sources,
        render: RenderOptions {
            size: args.size as usize,
            ..RenderOptions::default()
        },
        tables: HashMap::new(),
        steps: vec![("load models".into(), models_s)],
    };
    let mut out_sections = Vec::new();
    let mut json = serde_json::Map::new();
    type Step = fn(&mut Ctx) -> Result<(html::Section, serde_json::Value)>;
    let steps: [(&str, Step); 6] = [
        ("Fig. 1–2 reconstructions", sections::reconstructions),
        ("Fig. 3 PC slices", sections::pc_slices),
        (
            "Fig. 4–6 most significant direction",
            sections::significant_direction,
        ),
        ("Fig. 7 coordinates", sections::coordinates),
        (
            "Fig. 8 chrome strength of reflections",
            sections::chrome_strength,
        ),
        ("Fig. 10–12 the paper's edits", sections::paper_edits),
    ];
    for (label, step) in steps {
        let t = Instant::now();
        eprintln!("{label}…");
        let (section, numbers) = step(&mut ctx).with_context(|| format!("section {label}"))?;
        ctx.steps
            .push((label.to_string(), t.elapsed().as_secs_f64()));
        json.insert(section.id.clone(), numbers);
        out_sections.push(section);
    }
    let t = Instant::now();
    eprintln!("tables…");
    let sweep = tables::SweepChoice {
        materials: args.sweep_materials as usize,
        cases_file: args.sweep_cases.clone(),
    };
    for (section, numbers) in tables::all(&mut ctx, &sweep, t_all)? {
        json.insert(section.id.clone(), numbers);
        out_sections.push(section);
    }
    ctx.steps.push(("tables".into(), t.elapsed().as_secs_f64()));
    let total_s = t_all.elapsed().as_secs_f64();
    json.insert(
        "report".into(),
        serde_json::json!({
            "grid": grid.to_string(),
            "models": ctx.ready.path,
            "trained_now": ctx.ready.trained,
            "render_size_px": args.size,
            "step_seconds": ctx.steps.iter().map(|(k, v)| serde_json::json!({"step": k, "seconds": num(*v)})).collect::<Vec<_>>(),
            "total_seconds_before_writing": num(total_s),
        }),
    );
    let intro = vec![
        format!(
            "Malpica et al. 2017, Improved Intuitive Appearance Editing based on Soft PCA — each \
             figure and table regenerated from our own models ({grid} grid, {}, {}); every number \
             shown is in report.json beside this page.",
            ctx.ready.path.display(),
            if ctx.ready.trained {
                "trained now"
            } else {
                "from the cache"
            }
        ),
        format!(
            "Renders: our CPU sphere renderer (brdf_core::render), one key light, nearest lookup, \
             {} px. Written in {total_s:.1} s.",
            args.size
        ),
    ];
    html::write_page(
        &ctx.path("index.html"),
        "softpca report: the paper's figures from our models",
        &intro,
        &out_sections,
    )?;
    let text = serde_json::to_string_pretty(&serde_json::Value::Object(json))?;
    let json_path = ctx.path("report.json");
    brdf_core::io::write_atomic(&json_path, text.as_bytes())
        .with_context(|| format!("cannot write {}", json_path.display()))?;
    let index = ctx.path("index.html");
    eprintln!("report written in {:.1} s", t_all.elapsed().as_secs_f64());
    println!("{}", index.display());
    if args.open {
        open_in_browser(&index)?;
    }
    Ok(())
}

/// Open a file with the desktop's handler.
fn open_in_browser(path: &Path) -> Result<()> {
    let opener = if cfg!(target_os = "macos") {
        "open"
    } else if cfg!(target_os = "windows") {
        "explorer"
    } else {
        "xdg-open"
    };
    let abs = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    match std::process::Command::new(opener).arg(&abs).spawn() {
        Ok(_) => Ok(()),
        Err(e) => bail!(
            "the report is written, but {opener} could not open it ({e}); open {} in a browser",
            abs.display()
        ),
    }
}
