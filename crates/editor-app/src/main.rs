//! `softpca-editor`: the native editor. Options:
//! `--demo-backend` (FAKE editing backend, to try the UI without trained models),
//! `--coarse` (tabulate on the 30×30×60 grid), `--material NAME` (reference material to open),
//! `--open PATH` (MERL file to open), `--fresh` (ignore the saved UI state),
//! `--preview-size POINTS`, `--window-size WxH`, `--bench-frames N` (move a slider for N frames, print timings, quit;
//! with `SOFTPCA_BENCH_REPAINT_ONLY=1` it only repaints, the baseline without edits),
//! `--cpu-tables` (preview edits from CPU-built tables instead of evaluating the basis on the GPU),
//! `--environment` (start with the environment lighting on), `--path-traced` (start with the
//! edited sphere path traced on the CPU, refined in the background).

use anyhow::bail;
use softpca_editor::{AppOptions, app::one_line, run_native, state::MaterialSource};

/// Errors are expected conditions here (no display, a bad argument): one sentence on stderr and
/// exit status 1, never a backtrace (`RUST_BACKTRACE` only matters for panics).
fn main() {
    if let Err(e) = run() {
        eprintln!("softpca-editor: {}", one_line(&e));
        std::process::exit(1);
    }
}

fn run() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn,softpca_editor=info")),
        )
        .init();
    let mut options = AppOptions::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--demo-backend" => options.demo_backend = true,
            "--coarse" => options.grid = Some(brdf_core::merl::Grid::COARSE),
            "--fresh" => options.restore_state = false,
            "--cpu-tables" => options.gpu_reconstruction = false,
            "--environment" => options.environment = true,
            "--path-traced" => options.path_traced = true,
            "--bench-frames" => match args.next().and_then(|n| n.parse().ok()) {
                Some(n) => options.bench_frames = Some(n),
                None => bail!("--bench-frames needs a frame count"),
            },
            "--preview-size" => match args.next().and_then(|n| n.parse().ok()) {
                Some(n) => options.preview_size = Some(n),
                None => bail!("--preview-size needs a size in points"),
            },
            "--window-size" => match args.next().and_then(|s| {
                let (w, h) = s.split_once('x')?;
                Some([w.parse().ok()?, h.parse().ok()?])
            }) {
                Some(wh) => options.window_size = Some(wh),
                None => bail!("--window-size needs WIDTHxHEIGHT in points, e.g. 1280x800"),
            },
            "--material" => match args.next() {
                Some(n) => options.start_material = Some(MaterialSource::Reference(n)),
                None => bail!("--material needs a reference material name"),
            },
            "--analytic" => match args.next() {
                Some(n) => options.start_material = Some(MaterialSource::Analytic(n)),
                None => bail!("--analytic needs a name"),
            },
            "--open" => match args.next() {
                Some(p) => options.start_material = Some(MaterialSource::File(p.into())),
                None => bail!("--open needs a path"),
            },
            "-h" | "--help" => {
                println!(
                    "softpca-editor [--demo-backend] [--coarse] [--fresh] \
                     [--material NAME | --analytic NAME | --open PATH] [--preview-size POINTS] \
                     [--window-size WxH] [--bench-frames N] [--cpu-tables] [--environment] \
                     [--path-traced]"
                );
                return Ok(());
            }
            other => bail!("unknown argument {other:?} (see --help)"),
        }
    }
    run_native(options)
}
