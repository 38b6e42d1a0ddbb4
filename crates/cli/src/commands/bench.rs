//! `softpca bench`: medians of the pipeline's steps, the same steps a numpy/scipy implementation
//! is timed on (one JSON object with `--json`).

use super::common::GridArg;
use anyhow::{Context, Result};
use brdf_core::bxdf::Bxdf;
use brdf_core::sources::SourceKind;
use brdf_core::{table::BrdfTable, table::TabulateOptions};
use softpca::Attribute;
use softpca::BasisKind;
use softpca::setup::editor_train_params;
use softpca::{EditOptions, EditSession};
use softpca_perceptual::hull::ConvexHull;
use softpca_perceptual::{frontier::Frontier, frontier::FrontierParams};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

/// Time the pipeline's steps and print their medians.
///
/// Keys (ms unless named otherwise): tabulate_one_ms, merl_read_ms, merl_write_ms, pca_train_s,
/// project_ms, reconstruct_ms, rbf_eval_us (all 14 networks at one point), hull_build_ms (one
/// convex hull of a model's training rows, the slower basis),
/// edit_ms (one attribute edit to convergence without a switch, median over ≥ 20 start
/// points/attributes), edit_switch_ms (one edit that switches basis), edit_drag_step_ms (a drag
/// frame: a value 0.004 on from the last along a cached path), edit_table_ms (building an
/// edited state's table: reconstruction, residual, energy check), edit_evaluation_ms (what the
/// GPU preview needs instead: coefficients, residual weight and the energy check on the
/// quadrature's cells), svm_train_ms, svm_predict_us, sampler_build_ms (the importance sampler
/// of one table, `brdf_core::sampling`), sample_ns and pdf_ns (one `TableSampler::sample` /
/// `pdf` call, over θo = 0…85°), sampler_bytes (memory of one sampler's distribution),
/// rgl_export_ms (building and writing one table's RGL measured file, default resolutions,
/// spectral).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Grid of the tables and models.
    #[arg(long, value_enum, default_value_t = GridArg::Merl)]
    pub grid: GridArg,
    /// Repetitions of the cheap steps.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(3..=10000))]
    pub repeats: u32,
    /// Skip training the bases from scratch (pca_train_s is then null).
    #[arg(long)]
    pub skip_train: bool,
    /// Cache folder of trained models.
    #[arg(long, value_name = "DIR")]
    pub cache_dir: Option<PathBuf>,
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn time_ms<T>(f: impl FnOnce() -> T) -> (f64, T) {
    let t = Instant::now();
    let r = f();
    (t.elapsed().as_secs_f64() * 1e3, r)
}

/// Run the command: each stage of the pipeline timed in turn, one JSON object of medians.
pub fn run(args: Args) -> Result<()> {
    let grid = args.grid.grid();
    let n = args.repeats as usize;
    let data = brdf_core::data::data_dir().context("cannot find the reference data")?;
    let ready = super::common::prepare_models(&data, grid, args.cache_dir.as_deref())?;
    let sources = brdf_core::sources::ReferenceSources::load(&data)?;
    let opts = TabulateOptions {
        horizon_tolerance: 0.01,
    };
    let tab = |name: &str| -> Result<BrdfTable> {
        Ok(sources.tabulate_with(SourceKind::Nbrdf, name, grid, opts)?)
    };
    eprintln!("tabulate…");
    let mut v = Vec::new();
    for name in ["blue-acrylic", "beige-fabric", "chrome"] {
        v.push(time_ms(|| tab(name)).0);
    }
    let tabulate_one_ms = median(v);
    let table = tab("blue-acrylic")?;

    eprintln!("BRDF sampler…");
    let (sampler_build_ms, sample_ns, pdf_ns, sampler_bytes) = bench_sampler(&table, n);
    eprintln!("MERL read/write…");
    let files = bench_files(&table, n)?;
    let pca_train_s = if args.skip_train {
        None
    } else {
        eprintln!("training both bases from tabulated tables (tabulation not timed)…");
        Some(bench_training(&sources, &tab, &data)?)
    };
    eprintln!("project/reconstruct…");
    let full = ready.edit.basis(BasisKind::Full);
    let c = full.project(&table)?;
    let (mut p, mut rc) = (Vec::new(), Vec::new());
    for _ in 0..n {
        p.push(time_ms(|| full.project(&table)).0);
        rc.push(time_ms(|| full.reconstruct(&c)).0);
    }
    eprintln!("networks, hull, SVM…");
    let perceptual = bench_perceptual(&ready.perceptual, c.pcl().map(|l| l / 100.0), n);
    eprintln!("edits…");
    let edits = bench_edits(&ready, &tab)?;
    let v = serde_json::json!({
        "tabulate_one_ms": tabulate_one_ms,
        "merl_read_ms": files.merl_read_ms,
        "merl_write_ms": files.merl_write_ms,
        "pca_train_s": pca_train_s,
        "project_ms": median(p),
        "reconstruct_ms": median(rc),
        "rbf_eval_us": perceptual.rbf_eval_us,
        "hull_build_ms": perceptual.hull_build_ms,
        "edit_ms": median(edits.plain.clone()),
        "edit_switch_ms": if edits.switching.is_empty() { None } else { Some(median(edits.switching.clone())) },
        "edit_drag_step_ms": median(edits.drag_ms),
        "edit_table_ms": median(edits.table_ms),
        "edit_evaluation_ms": median(edits.eval_ms),
        "svm_train_ms": perceptual.svm_train_ms,
        "svm_predict_us": perceptual.svm_predict_us,
        "sampler_build_ms": sampler_build_ms,
        "sample_ns": sample_ns,
        "pdf_ns": pdf_ns,
        "sampler_bytes": sampler_bytes,
        "rgl_export_ms": files.rgl_export_ms,
    });
    eprintln!(
        "({} plain edits, {} switching edits timed; grid {grid})",
        edits.plain.len(),
        edits.switching.len()
    );
    if args.json {
        println!("{}", serde_json::to_string(&v)?);
    } else {
        println!("{}", serde_json::to_string_pretty(&v)?);
    }
    Ok(())
}

/// Medians (ms) of writing and reading a MERL file and of exporting and writing an RGL one.
struct FileTimes {
    merl_read_ms: f64,
    merl_write_ms: f64,
    rgl_export_ms: f64,
}

fn bench_files(table: &BrdfTable, n: usize) -> Result<FileTimes> {
    let dir = tempfile::tempdir()?;
    let file = dir.path().join("t.binary");
    let mut w = Vec::new();
    let mut r = Vec::new();
    for _ in 0..5.min(n) {
        w.push(time_ms(|| brdf_core::io::write_merl(&file, table)).0);
        r.push(time_ms(|| brdf_core::io::read_merl(&file)).0);
    }
    brdf_core::io::read_merl(&file)?;
    let rgl_file = dir.path().join("t.bsdf");
    let mut rgl = Vec::new();
    for _ in 0..5.min(n) {
        rgl.push(
            time_ms(|| {
                let b = brdf_core::rgl::export_rgl(table, &Default::default(), "bench");
                brdf_core::rgl::write_rgl(&rgl_file, &b)
            })
            .0,
        );
    }
    brdf_core::rgl::read_rgl(&rgl_file)?;
    Ok(FileTimes {
        merl_read_ms: median(r),
        merl_write_ms: median(w),
        rgl_export_ms: median(rgl),
    })
}

/// Seconds to train both bases on all reference materials (tabulation not timed).
fn bench_training(
    sources: &brdf_core::sources::ReferenceSources,
    tab: &dyn Fn(&str) -> Result<BrdfTable>,
    data: &std::path::Path,
) -> Result<f64> {
    let names: Vec<String> = sources.names().iter().map(|s| s.to_string()).collect();
    let mut tables = Vec::with_capacity(names.len());
    for name in &names {
        tables.push((name.clone(), tab(name)?));
    }
    let params = softpca::train::TrainParams {
        evaluate: false,
        ..editor_train_params(data)
    };
    let (ms, res) = time_ms(|| softpca::train::train_bases(&tables, &params, &mut |_| {}));
    res?;
    Ok(ms / 1e3)
}

/// Medians of the perceptual stage: the 14 networks at one point (µs), a model hull's build
/// (ms; the slower basis), training the SVM frontier (ms) and one verdict (µs).
struct PerceptualTimes {
    rbf_eval_us: f64,
    hull_build_ms: f64,
    svm_train_ms: f64,
    svm_predict_us: f64,
}

fn bench_perceptual(
    models: &softpca_perceptual::models::PerceptualModels,
    x: [f64; 5],
    n: usize,
) -> PerceptualTimes {
    let nets = &models.attributes.full;
    let mut e = Vec::new();
    for _ in 0..n {
        let t = Instant::now();
        let mut acc = 0.0;
        for _ in 0..100 {
            acc += nets.predict(&std::hint::black_box(x))[0];
        }
        std::hint::black_box(acc);
        e.push(t.elapsed().as_secs_f64() * 1e6 / 100.0);
    }
    let rated = &models.rated;
    let pts: Vec<[f64; 5]> = rated.iter().map(|r| r.x(BasisKind::Full)).collect();
    let spec: Vec<f64> = rated.iter().map(|r| r.specularity).collect();
    // The model hulls: the attribute-training rows in each basis; the slower basis' median.
    let mut h_by_basis = Vec::new();
    for kind in [BasisKind::Full, BasisKind::Soft] {
        let hp: Vec<[f64; 5]> = rated
            .iter()
            .filter(|r| r.ratings.is_some())
            .map(|r| r.x(kind))
            .collect();
        let mut h = Vec::new();
        for _ in 0..n.max(5) {
            h.push(time_ms(|| ConvexHull::build5(&hp)).0);
        }
        h_by_basis.push(median(h));
    }
    let fparams: FrontierParams = models.frontier.full.params().clone();
    let mut st = Vec::new();
    for _ in 0..3 {
        st.push(time_ms(|| Frontier::fit(&pts, &spec, &fparams)).0);
    }
    let fr = &models.frontier.full;
    let mut sp = Vec::new();
    for _ in 0..n {
        let t = Instant::now();
        let mut k = 0usize;
        for q in pts.iter().take(100) {
            k += fr.is_specular(std::hint::black_box(q)) as usize;
        }
        std::hint::black_box(k);
        sp.push(t.elapsed().as_secs_f64() * 1e6 / pts.len().min(100) as f64);
    }
    PerceptualTimes {
        rbf_eval_us: median(e),
        hull_build_ms: h_by_basis.iter().copied().fold(0.0, f64::max),
        svm_train_ms: median(st),
        svm_predict_us: median(sp),
    }
}

/// Edit times (ms): plain edits, edits that switch basis, drag frames, and what a preview needs
/// of an edit (its evaluation, its table).
struct EditTimes {
    plain: Vec<f64>,
    switching: Vec<f64>,
    drag_ms: Vec<f64>,
    eval_ms: Vec<f64>,
    table_ms: Vec<f64>,
}

/// The bench set: ≥ 20 (material, attribute, ±0.1) edits that do not switch, drag frames a
/// few pixels on along a cached path, and large moves that cross the frontier.
fn bench_edits(
    ready: &softpca::setup::Models,
    tab: &dyn Fn(&str) -> Result<BrdfTable>,
) -> Result<EditTimes> {
    let mut out = EditTimes {
        plain: Vec::new(),
        switching: Vec::new(),
        drag_ms: Vec::new(),
        eval_ms: Vec::new(),
        table_ms: Vec::new(),
    };
    let attrs = softpca::setup::BENCH_ATTRIBUTES;
    for name in softpca::setup::BENCH_MATERIALS {
        let Ok(t) = tab(name) else { continue };
        let t = Arc::new(t);
        let s = EditSession::new(ready.edit.clone(), t.clone(), EditOptions::default())?;
        let start = s.current().clone();
        for a in attrs {
            for d in [0.1, -0.1] {
                let target = (start.attributes[a.index()] + d).clamp(0.0, 1.0);
                let o = s.outcome_from(&start, &[(a, target)])?;
                if o.switches.is_empty() {
                    out.plain.push(o.elapsed_ms);
                }
                // What a preview needs of the edit: its table, or (GPU preview) its evaluation.
                if d > 0.0 {
                    out.eval_ms.push(time_ms(|| s.evaluation_of(&o.state)).0);
                    out.table_ms.push(time_ms(|| s.table_of(&o.state)).0);
                }
            }
        }
        // A drag frame: a new value a few pixels on from the last, on the path the last cached.
        for a in attrs {
            let v0 = start.attributes[a.index()];
            let dir = if v0 < 0.5 { 1.0 } else { -1.0 };
            s.outcome_from(&start, &[(a, v0 + dir * 0.2)])?;
            for k in 1..=4 {
                let t = v0 + dir * (0.2 + 0.004 * k as f64);
                out.drag_ms
                    .push(s.outcome_from(&start, &[(a, t)])?.elapsed_ms);
            }
        }
        // Large moves of glossy/metallic from diffuse materials cross the frontier.
        for a in [Attribute::Glossy, Attribute::Metallic] {
            for target in [1.0, 0.0] {
                let o = s.outcome_from(&start, &[(a, target)])?;
                if !o.switches.is_empty() {
                    out.switching.push(o.elapsed_ms);
                }
            }
        }
    }
    Ok(out)
}

/// Median build time (ms) of one table's importance sampler, per-call sample and pdf times (ns)
/// over outgoing directions θo = 0…85°, and the distribution's bytes.
fn bench_sampler(table: &BrdfTable, repeats: usize) -> (f64, f64, f64, usize) {
    use brdf_core::glam::DVec3;
    use brdf_core::sampling::{SamplerOptions, TableSampler, rng::SplitMix64};
    let shared = Arc::new(table.clone());
    let opts = SamplerOptions::default();
    let mut build = Vec::new();
    for _ in 0..5.min(repeats) {
        build.push(time_ms(|| TableSampler::new(shared.clone(), &opts)).0);
    }
    let sampler = TableSampler::new(shared, &opts);
    let mut rng = SplitMix64::new(1);
    const CALLS: usize = 20_000;
    let wos: Vec<DVec3> = (0..CALLS)
        .map(|_| {
            let t = rng.next_f64() * 85f64.to_radians();
            let p = rng.next_f64() * std::f64::consts::TAU;
            DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
        })
        .collect();
    let us: Vec<[f64; 2]> = (0..CALLS).map(|_| rng.next_2d()).collect();
    let wis: Vec<DVec3> = wos
        .iter()
        .zip(&us)
        .map(|(wo, u)| sampler.sample(*wo, *u).map_or(DVec3::Z, |s| s.wi_local))
        .collect();
    let (mut s_ns, mut p_ns) = (Vec::new(), Vec::new());
    for _ in 0..repeats.min(20) {
        let t = Instant::now();
        let mut acc = 0.0;
        for (wo, u) in wos.iter().zip(&us) {
            if let Some(s) = sampler.sample(std::hint::black_box(*wo), *u) {
                acc += s.pdf;
            }
        }
        std::hint::black_box(acc);
        s_ns.push(t.elapsed().as_secs_f64() * 1e9 / CALLS as f64);
        let t = Instant::now();
        let mut acc = 0.0;
        for (wo, wi) in wos.iter().zip(&wis) {
            acc += sampler.pdf(std::hint::black_box(*wo), *wi);
        }
        std::hint::black_box(acc);
        p_ns.push(t.elapsed().as_secs_f64() * 1e9 / CALLS as f64);
    }
    (
        median(build),
        median(s_ns),
        median(p_ns),
        sampler.memory_bytes(),
    )
}
