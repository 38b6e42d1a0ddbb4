//! `softpca demo`: the headless main job — make sure the models exist (training them on the first
//! run), run the paper's editing examples (Malpica et al. Fig. 10–12) and write before/after
//! renders plus a JSON summary.

use super::common::GridArg;
use anyhow::{Context, Result};
use brdf_core::render::{RenderOptions, render_table};
use brdf_core::sources::SourceKind;
use brdf_core::{table::Interpolation, table::TabulateOptions};
use softpca::Attribute;
use softpca::{EditOptions, EditSession};
use softpca_edit::energy::AlbedoQuadrature;
use std::path::PathBuf;
use std::sync::Arc;

/// Run the paper's editing examples and write renders and a summary.
///
///   softpca demo --out demo/          # trains the models on the first run (a few minutes)
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder (created).
    #[arg(long, default_value = "softpca-demo", value_name = "DIR")]
    pub out: PathBuf,
    /// Grid of the models and tables (coarse: fast, for a quick look).
    #[arg(long, value_enum, default_value_t = GridArg::Merl)]
    pub grid: GridArg,
    /// Cache folder of trained models.
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
    /// Slider steps per example.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub steps: u32,
    /// Render size in pixels.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(16..=2048))]
    pub size: u32,
}

/// One of the paper's examples.
pub struct Case {
    /// Short id (file names).
    pub id: &'static str,
    /// MERL material.
    pub material: &'static str,
    /// Attribute edited.
    pub attribute: Attribute,
    /// Final target: absolute, or relative when `relative`.
    pub target: f64,
    /// Whether `target` is relative to the start value.
    pub relative: bool,
    /// What the paper shows.
    pub paper: &'static str,
}

impl Case {
    /// The value asked from a start value `v0`: the target, or `v0` moved by it (in [0, 1]).
    pub fn target_from(&self, v0: f64) -> f64 {
        if self.relative {
            (v0 + self.target).clamp(0.0, 1.0)
        } else {
            self.target
        }
    }
}

/// The paper's examples (Fig. 10, 11, 12).
pub const CASES: [Case; 5] = [
    Case {
        id: "beige-fabric-glossy-up",
        material: "beige-fabric",
        attribute: Attribute::Glossy,
        target: 1.0,
        relative: false,
        paper: "Fig. 11: glossy from lowest to highest, soft → full",
    },
    Case {
        id: "blue-fabric-metallic-up",
        material: "blue-fabric",
        attribute: Attribute::Metallic,
        target: 0.8,
        relative: false,
        paper: "Fig. 12 top: metallic up, soft → full, stays blue",
    },
    Case {
        id: "chrome-metallic-down",
        material: "chrome",
        attribute: Attribute::Metallic,
        target: 0.0,
        relative: false,
        paper: "Fig. 10: metallic to lowest, full → soft",
    },
    Case {
        id: "violet-rubber-sharpness-up",
        material: "violet-rubber",
        attribute: Attribute::ReflectionSharpness,
        target: 0.15,
        relative: true,
        paper: "Fig. 12 middle: sharpness of reflections up",
    },
    Case {
        id: "delrin-bright-down",
        material: "delrin",
        attribute: Attribute::Bright,
        target: 0.0,
        relative: false,
        paper: "Fig. 12 bottom: brightness down",
    },
];

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let data = brdf_core::data::data_dir().context("cannot find the reference data")?;
    let grid = args.grid.grid();
    eprintln!("models for the {grid} grid (trained and cached on the first run)…");
    let t0 = std::time::Instant::now();
    let ready = super::common::prepare_models(&data, grid, args.cache_dir.as_deref())?;
    eprintln!(
        "models ready in {:.1} s ({}, {})",
        t0.elapsed().as_secs_f64(),
        ready.path.display(),
        if ready.trained {
            "trained now"
        } else {
            "from the cache"
        }
    );
    let sources = brdf_core::sources::ReferenceSources::load(&data)
        .context("cannot load the reference materials")?;
    let quad = AlbedoQuadrature::for_grid(grid);
    let render_opts = RenderOptions {
        size: args.size as usize,
        ..RenderOptions::default()
    };
    let ctx = DemoContext {
        ready: &ready,
        sources: &sources,
        quad: &quad,
        render_opts: &render_opts,
        out: &args.out,
        steps: args.steps,
    };
    let mut cases = Vec::new();
    for case in &CASES {
        cases.push(run_case(case, grid, &ctx)?);
    }
    let differ = start_rule_differences(&ready.report);
    let summary = serde_json::json!({
        "start_rule_differences": differ,
        "grid": grid.to_string(),
        "models": ready.path,
        "trained_now": ready.trained,
        "cases": cases,
    });
    let path = args.out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary)?;
    brdf_core::io::write_atomic(&path, text.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!("{}", path.display());
    Ok(())
}

/// What every case of the demo reads.
struct DemoContext<'a> {
    ready: &'a softpca::setup::Models,
    sources: &'a brdf_core::sources::ReferenceSources,
    quad: &'a AlbedoQuadrature,
    render_opts: &'a RenderOptions,
    out: &'a std::path::Path,
    steps: u32,
}

/// One of the paper's cases: the material tabulated and rendered, edited in steps to the
/// target, rendered again; its JSON record.
fn run_case(
    case: &Case,
    grid: brdf_core::merl::Grid,
    ctx: &DemoContext<'_>,
) -> Result<serde_json::Value> {
    let table = ctx
        .sources
        .tabulate_with(
            SourceKind::Nbrdf,
            case.material,
            grid,
            TabulateOptions {
                horizon_tolerance: 0.01,
            },
        )
        .with_context(|| format!("cannot tabulate {}", case.material))?;
    let before_png = ctx.out.join(format!("{}-before.png", case.id));
    render_table(&table, Interpolation::Nearest, ctx.render_opts)
        .write_png(&before_png)
        .with_context(|| format!("cannot write {}", before_png.display()))?;
    let mut s = EditSession::new(
        ctx.ready.edit.clone(),
        Arc::new(table),
        EditOptions::default(),
    )?;
    let a = case.attribute;
    let v0 = s.attributes()[a.index()];
    let target = case.target_from(v0);
    let (steps, total_ms) = edit_in_steps(&mut s, a, v0, target, ctx.steps)?;
    let (edited, energy) = s.table();
    let after_png = ctx.out.join(format!("{}-after.png", case.id));
    render_table(&edited, Interpolation::Nearest, ctx.render_opts)
        .write_png(&after_png)
        .with_context(|| format!("cannot write {}", after_png.display()))?;
    let albedo = |t: &brdf_core::table::BrdfTable| ctx.quad.albedo(t).map(|r| r.mean_rgb());
    let start = s.start_info().clone();
    let last = s.current().clone();
    eprintln!(
        "{}: {} {:.3} → {:.3} (target {:.3}), {} → {}, specularity {:.3} → {:.3}, {:.1} ms",
        case.id,
        a.key(),
        v0,
        last.attributes[a.index()],
        target,
        start.basis,
        last.basis,
        start.specularity,
        last.specularity,
        total_ms
    );
    Ok(serde_json::json!({
        "id": case.id,
        "material": case.material,
        "attribute": a,
        "paper": case.paper,
        "start": start,
        "value_before": v0,
        "target": target,
        "value_after": last.attributes[a.index()],
        "attributes_before": s.history().initial().attributes,
        "attributes_after": last.attributes,
        "final_basis": last.basis,
        "final_specularity": last.specularity,
        "albedo_before": albedo(s.original()),
        "albedo_after": albedo(&edited),
        "energy": energy,
        "steps": steps,
        "before_png": before_png,
        "after_png": after_png,
    }))
}

/// The edit of `a` from `v0` to `target` in `n` equal steps (the last exactly the target): each
/// step's JSON record, and the steps' total time (ms).
fn edit_in_steps(
    s: &mut EditSession,
    a: Attribute,
    v0: f64,
    target: f64,
    n: u32,
) -> Result<(Vec<serde_json::Value>, f64)> {
    let mut steps = Vec::new();
    let mut total_ms = 0.0;
    for i in 1..=n {
        // The last step is the target itself (v0 + (target − v0)·i/n can round outside
        // [0, 1], e.g. to −1e−16 for a target of 0 in 3 steps).
        let t = if i == n {
            target
        } else {
            (v0 + (target - v0) * i as f64 / n as f64).clamp(0.0, 1.0)
        };
        let o = s.edit(a, t)?;
        total_ms += o.elapsed_ms;
        steps.push(serde_json::json!({
            "target": t,
            "value": o.after[a.index()],
            "basis_path": o.basis_path,
            "specularity": o.state.specularity,
            "switches": o.switches.iter().map(|e| serde_json::json!({
                "reason": e.reason, "from": e.from, "to": e.to, "specularity": e.specularity,
                "specularity_after": e.specularity_after, "max_jump": e.max_jump,
                "svm_from": e.svm_from, "svm_to": e.svm_to,
            })).collect::<Vec<_>>(),
            "max_drift_others": o.max_drift_others,
            "iterations": o.iterations,
            "ms": o.elapsed_ms,
        }));
    }
    Ok((steps, total_ms))
}

/// Where the paper's start rule (specularity ≥ 0.4 → full) and the reconstruction-error rule
/// disagree, over the training materials.
fn start_rule_differences(report: &softpca::train::TrainingReport) -> Vec<serde_json::Value> {
    let differ: Vec<serde_json::Value> = report
        .errors
        .iter()
        .filter(|e| (e.specularity >= 0.4) != (e.full <= e.soft))
        .map(|e| {
            serde_json::json!({
                "material": e.name, "specularity": e.specularity,
                "error_full": e.full, "error_soft": e.soft,
                "paper_rule": if e.specularity >= 0.4 { "full" } else { "soft" },
                "fit_rule": if e.full <= e.soft { "full" } else { "soft" },
            })
        })
        .collect();
    eprintln!(
        "start rules differ on {} of {} materials",
        differ.len(),
        report.errors.len()
    );
    differ
}
