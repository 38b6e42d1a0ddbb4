//! `softpca edit`: change perceptual attributes of a MERL table and write the edited table.

use super::common::{read_table, refuse_overwrite_input};
use anyhow::{Context, Result, bail};
use brdf_core::render::{RenderOptions, render_table};
use brdf_core::table::Interpolation;
use softpca::Attribute;
use softpca::{EditOptions, EditSession, ReachLimit};
use softpca::{setup::ModelRequest, setup::Models};
use softpca_edit::options::StartBasis;
use softpca_edit::request::EditRequest;
use softpca_edit::{body::body_change, body::body_colour};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Edit a measured material with the 14 perceptual attributes (Serrano et al.'s Table 1).
///
/// `--set NAME=VALUE` sets an attribute (VALUE in [0, 1]); `NAME=+D` / `NAME=-D` changes it
/// relative to its current value. Names: plastic rubber metallic fabric ceramic soft hard matte
/// glossy bright rough, "strength of reflections" (refstrng, strength), "sharpness of reflections"
/// (refsharp, sharpness), "tint of reflections" (reftint, tint).
///
///   softpca edit beige-fabric.binary --set glossy=0.8 -o glossy-beige.binary --render glossy-beige.png
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MERL .binary file to edit (never overwritten unless --in-place).
    pub input: PathBuf,
    /// NAME=VALUE (absolute, in [0,1]) or NAME=+D / NAME=-D (relative); repeatable.
    #[arg(
        long = "set",
        value_name = "NAME=VALUE",
        required = true,
        allow_hyphen_values = true
    )]
    pub set: Vec<String>,
    /// Weight of keeping the other 13 attributes where they were (0 = pure target).
    #[arg(long, default_value_t = 0.1, value_name = "W")]
    pub hold_others: f64,
    /// Attributes to hold firmly (comma-separated keys, e.g. `--pin metallic,fabric`: "glossier,
    /// not metallic"); the edit stops, and says so, where it could only go further by moving them.
    #[arg(long, value_name = "NAME,NAME", value_delimiter = ',')]
    pub pin: Vec<Attribute>,
    /// Let the body colour change (by default an edit of anything but bright, metallic or tint of
    /// reflections keeps the lightness of the material's body).
    #[arg(long)]
    pub free_body: bool,
    /// Let the material change class (by default such an edit keeps metallic within 0.25).
    #[arg(long)]
    pub free_class: bool,
    /// Start basis: auto (the paper's specularity rule), fit (lower reconstruction error), full, soft.
    #[arg(long, default_value = "auto", value_name = "auto|fit|full|soft")]
    pub start_basis: StartBasis,
    /// Output file (written atomically): a MERL table, or, when it ends in .bsdf, an RGL
    /// measured material for Mitsuba 3 and pbrt-v4 (see `softpca export`).
    #[arg(short, long, value_name = "OUT.binary|OUT.bsdf")]
    pub output: Option<PathBuf>,
    /// Overwrite the input file instead of writing -o.
    #[arg(long)]
    pub in_place: bool,
    /// Also render the edited material to this PNG.
    #[arg(long, value_name = "PNG")]
    pub render: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Model file (default: the cached models for the input's grid, trained by `softpca demo`).
    #[arg(long, value_name = "FILE")]
    pub models: Option<PathBuf>,
    /// Cache folder of trained models.
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
    /// Options of an RGL output (-o OUT.bsdf).
    #[command(flatten)]
    pub rgl: super::export::RglArgs,
}

/// Load the editing models for a grid, without training: the file given, else the cache entry of
/// the reference data's exact inputs, else (no data folder) the newest cached set trained for the
/// grid the way `softpca demo` trains.
pub fn load_models(
    models: Option<&Path>,
    cache_dir: Option<&Path>,
    grid: brdf_core::merl::Grid,
) -> Result<Models> {
    const ADVICE: &str = "run `softpca demo` (or `softpca train`) first, or pass --models FILE";
    if let Some(p) = models {
        return Models::from_file(p)
            .with_context(|| format!("cannot load the models {}", p.display()));
    }
    let loaded = match brdf_core::data::data_dir() {
        Ok(data) => Models::ensure(
            &ModelRequest {
                data_dir: data,
                grid,
                cache_dir: cache_dir.map(Path::to_path_buf),
                allow_training: false,
            },
            &mut |p| tracing::info!("models: {p}"),
        ),
        Err(e) => {
            tracing::info!("no reference data ({e}): looking for cached models of the {grid} grid");
            Models::from_cache(grid, cache_dir)
        }
    };
    loaded.with_context(|| format!("cannot load the editing models ({ADVICE})"))
}

fn fmt_attrs(v: &[f64; 14]) -> String {
    Attribute::ALL
        .iter()
        .map(|a| format!("{}={:.3}", a.key(), v[a.index()]))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The option of this command that releases what an edit stopped to keep.
fn release_flag(limit: ReachLimit) -> Option<String> {
    match limit {
        ReachLimit::BodyColour => Some("--free-body".into()),
        ReachLimit::Class => Some("--free-class".into()),
        ReachLimit::Pinned(a) => Some(format!("leave {} out of --pin", a.key())),
        ReachLimit::HullBoundary | ReachLimit::NetworkRange | ReachLimit::Iterations => None,
    }
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    // Validate everything that needs no file first.
    let requests = EditRequest::parse_all(&args.set)?;
    if !args.hold_others.is_finite() || args.hold_others < 0.0 {
        bail!(
            "--hold-others must be a finite number ≥ 0, got {}",
            args.hold_others
        );
    }
    let output = match (&args.output, args.in_place) {
        (Some(_), true) => bail!("give either -o OUT.binary or --in-place, not both"),
        (None, false) => {
            bail!("missing output: give -o OUT.binary (or --in-place to overwrite the input)")
        }
        (Some(o), false) => {
            refuse_overwrite_input(&args.input, o)?;
            o.clone()
        }
        (None, true) => args.input.clone(),
    };
    if let Some(r) = &args.render {
        refuse_overwrite_input(&args.input, r)?;
    }
    let table = read_table(&args.input)?;
    let ready = load_models(
        args.models.as_deref(),
        args.cache_dir.as_deref(),
        table.grid(),
    )?;
    if ready.edit.basis(softpca::BasisKind::Full).grid() != table.grid() {
        bail!(
            "{} is on grid {}, the models on {}",
            args.input.display(),
            table.grid(),
            ready.edit.basis(softpca::BasisKind::Full).grid()
        );
    }
    let options = EditOptions {
        hold_others: args.hold_others,
        start_basis: args.start_basis,
        pins: args.pin.iter().copied().collect(),
        hold_body: !args.free_body,
        hold_class: !args.free_class,
        ..EditOptions::default()
    };
    let t0 = std::time::Instant::now();
    let mut session = EditSession::new(ready.edit.clone(), Arc::new(table), options)
        .context("cannot start the editing session")?;
    let t_session = t0.elapsed().as_secs_f64() * 1e3;
    let outcome = session.edit_requests(&requests)?;
    let t1 = std::time::Instant::now();
    let (edited, energy) = session.table();
    let t_table = t1.elapsed().as_secs_f64() * 1e3;
    if super::export::is_rgl_path(&output) {
        let name = args
            .input
            .file_stem()
            .map(|s| format!("{} (edited)", s.to_string_lossy()))
            .unwrap_or_default();
        super::export::write_exported(&edited, &name, &output, &args.rgl)?;
    } else {
        brdf_core::io::write_merl(&output, &edited)
            .with_context(|| format!("cannot write {}", output.display()))?;
    }
    if let Some(png) = &args.render {
        let img = render_table(&edited, Interpolation::Nearest, &RenderOptions::default());
        img.write_png(png)
            .with_context(|| format!("cannot write {}", png.display()))?;
    }
    let start = session.start_info().clone();
    let body = match (body_colour(session.original()), body_colour(&edited)) {
        (Some(b0), Some(b1)) => Some(body_change(&b0, &b1)),
        _ => None,
    };
    if args.json {
        let v = serde_json::json!({
            "input": args.input,
            "output": output,
            "requests": args.set,
            "start": start,
            "outcome": outcome,
            "energy": energy,
            "residual_weight": session.residual_weight(session.current()),
            "body": body.map(|(ratio, chroma)| serde_json::json!({
                "lightness_ratio": ratio, "rg_chromaticity_shift": chroma
            })),
            "time_ms": { "session": t_session, "edit": outcome.elapsed_ms, "table": t_table },
        });
        super::common::print_json(&v)?;
    } else {
        println!(
            "{} → {}: start basis {} (specularity {:.3}; paper rule {}, fit rule {})",
            args.input.display(),
            output.display(),
            start.basis,
            start.specularity,
            start.paper_rule,
            start.fit_rule
        );
        for (a, t) in &outcome.targets {
            println!(
                "  {}: {:.3} → {:.3} (target {:.3})",
                a.label(),
                outcome.before[a.index()],
                outcome.after[a.index()],
                t
            );
        }
        for r in outcome.reach.iter().filter(|r| !r.is_reached()) {
            println!("  {}", r.sentence());
            if let Some(flag) = r.limit.and_then(release_flag) {
                println!("    (to go on: {flag})");
            }
        }
        println!("  before: {}", fmt_attrs(&outcome.before));
        println!("  after:  {}", fmt_attrs(&outcome.after));
        println!(
            "  drift of the other attributes: max {:.3}, mean {:.3}",
            outcome.max_drift_others, outcome.mean_drift_others
        );
        if let Some((ratio, chroma)) = body {
            println!("  body colour: lightness ×{ratio:.3}, rg-chromaticity moved {chroma:.4}");
        }
        let path: Vec<String> = outcome.basis_path.iter().map(|b| b.to_string()).collect();
        println!("  basis path: {}", path.join(" → "));
        for e in &outcome.switches {
            println!(
                "  switch {} → {} at specularity {:.3} (after {:.3}), displayed jump {:.4}, SVM {:?}/{:?}",
                e.from, e.to, e.specularity, e.specularity_after, e.max_jump, e.svm_from, e.svm_to
            );
        }
        println!(
            "  {} iterations ({:?}), {:.2} ms optimising, {:.1} ms reconstructing, specularity {:.3}",
            outcome.iterations,
            outcome.stop,
            outcome.elapsed_ms,
            t_table,
            outcome.state.specularity
        );
        if energy.scale < 1.0 {
            println!(
                "  energy: albedo {:.3} > 1, scaled by {:.4}",
                energy.max_albedo_before, energy.scale
            );
        }
    }
    Ok(())
}
