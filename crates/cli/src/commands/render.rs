//! `softpca render`: a lit sphere of a MERL table.

use super::common::{parse_list, read_table, refuse_overwrite_input};
use anyhow::{Context, Result, bail};
use brdf_core::render::{
    DEFAULT_FILL_RATIO, DEFAULT_KEY_LIGHT, DirectionalLight, RenderOptions, render_table,
};
use brdf_core::table::Interpolation;
use std::path::PathBuf;

/// How the table is read per pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum InterpArg {
    /// The cell the reference reader picks.
    #[default]
    Nearest,
    /// Trilinear between cell sample points.
    Trilinear,
}

/// Render an orthographic unit sphere of the material seen from +z under a directional key light
/// (and an optional fill light), to a tone-mapped sRGB PNG and optionally a linear EXR.
///
/// Light angles are in degrees: θ from the view axis, φ from the image's +x (right) towards +y
/// (up). The key light has irradiance π (a white Lambertian facing it has radiance 1).
///
///   softpca render blue-acrylic.binary -o blue-acrylic.png --light 30,60 --fill 60,200
///
/// With --path-trace the sphere is rendered by Monte Carlo under an HDR environment (--env), with
/// the table importance-sampled (brdf_core::sampling) and the environment too:
///
///   softpca render chrome.binary --path-trace --env sky.exr --spp 256 -o chrome.png
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MERL .binary file.
    pub file: PathBuf,
    /// Output PNG (sRGB, 8 bit, exposure applied).
    #[arg(short, long, value_name = "PNG")]
    pub output: PathBuf,
    /// Also write the linear radiance as a 32-bit float EXR (no exposure).
    #[arg(long, value_name = "EXR")]
    pub exr: Option<PathBuf>,
    /// Key light direction THETA,PHI in degrees.
    #[arg(long, value_parser = parse_angles, allow_hyphen_values = true, value_name = "THETA,PHI")]
    pub light: Option<(f64, f64, f64)>,
    /// Fill light THETA,PHI[,RATIO] in degrees; RATIO is its irradiance relative to the key light
    /// (default 0.25).
    #[arg(long, value_parser = parse_angles, allow_hyphen_values = true, value_name = "THETA,PHI[,RATIO]")]
    pub fill: Option<(f64, f64, f64)>,
    /// Exposure in stops (PNG only): pixel × 2^EV before tone mapping.
    #[arg(
        long,
        default_value_t = 0.0,
        allow_hyphen_values = true,
        value_name = "EV"
    )]
    pub exposure: f64,
    /// Image width and height in pixels.
    #[arg(long, default_value_t = 512, value_parser = clap::value_parser!(u32).range(8..=8192))]
    pub size: u32,
    /// Table lookup per pixel.
    #[arg(long, value_enum, default_value_t = InterpArg::Nearest)]
    pub interp: InterpArg,
    /// Render the table's 5-PC reconstruction in this basis instead of the table itself (the
    /// paper's Figures 1 and 2).
    #[arg(long, value_enum, value_name = "BASIS")]
    pub reconstruct: Option<super::attributes::BasisArg>,
    /// Model file for --reconstruct (default: the newest model file in the cache directory).
    #[arg(long, requires = "reconstruct")]
    pub models: Option<PathBuf>,
    /// Path trace the sphere under an HDR environment instead (Monte Carlo with multiple
    /// importance sampling of the BRDF and the environment; bit-reproducible for a --seed).
    /// Without --env: the --light direction as a small disk light of the same irradiance if
    /// given, else a synthetic sky with a sun.
    #[arg(long)]
    pub path_trace: bool,
    /// HDR lat-long environment (OpenEXR) for --path-trace.
    #[arg(long, value_name = "ENV.exr", requires = "path_trace")]
    pub env: Option<PathBuf>,
    /// Samples per pixel for --path-trace.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub spp: u32,
    /// Seed of the per-pixel random streams for --path-trace.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Sampling strategy for --path-trace.
    #[arg(long, value_enum, default_value_t = StrategyArg::Mis)]
    pub strategy: StrategyArg,
}

/// Sampling strategy of `--path-trace`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum StrategyArg {
    /// One sample per spp from the BRDF or the environment (probability chosen by a pilot),
    /// balance heuristic (one-sample MIS).
    #[default]
    Mis,
    /// One BRDF and one environment sample per spp, power heuristic.
    MisPower,
    /// One BRDF and one environment sample per spp, balance heuristic.
    MisBalance,
    /// BRDF sampling only.
    Brdf,
    /// Environment sampling only.
    Light,
}

fn parse_angles(s: &str) -> Result<(f64, f64, f64), String> {
    let v = parse_list(s)?;
    let (t, p, r) = match v.as_slice() {
        [t, p] => (*t, *p, f64::NAN),
        [t, p, r] => (*t, *p, *r),
        _ => {
            return Err(format!(
                "expected THETA,PHI in degrees (e.g. 30,60), got {s:?}"
            ));
        }
    };
    if !(0.0..=180.0).contains(&t) {
        return Err(format!("THETA must be within [0, 180] degrees, got {t}"));
    }
    if !r.is_nan() && r < 0.0 {
        return Err(format!("RATIO must be non-negative, got {r}"));
    }
    Ok((t, p, r))
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    if !args.exposure.is_finite() || args.exposure.abs() > 64.0 {
        bail!(
            "--exposure must be a number of stops within [-64, 64], got {}",
            args.exposure
        );
    }
    refuse_overwrite_input(&args.file, &args.output)?;
    if let Some(e) = &args.exr {
        refuse_overwrite_input(&args.file, e)?;
    }
    let mut t = read_table(&args.file)?;
    if let Some(b) = args.reconstruct {
        let (set, _) = super::attributes::load_models(args.models.as_deref(), None)?;
        let basis = set.basis(b.kind());
        let c = basis
            .project(&t)
            .with_context(|| format!("cannot project onto the {} basis", b.kind()))?;
        t = basis.reconstruct(&c);
    }
    if args.path_trace {
        return path_trace(&args, t);
    }
    let mut key = DEFAULT_KEY_LIGHT;
    if let Some((th, ph, _)) = args.light {
        key.theta_deg = th;
        key.phi_deg = ph;
    }
    let mut lights = vec![key];
    if let Some((th, ph, r)) = args.fill {
        let r = if r.is_nan() { DEFAULT_FILL_RATIO } else { r };
        lights.push(DirectionalLight {
            theta_deg: th,
            phi_deg: ph,
            irradiance: key.irradiance.map(|e| e * r),
        });
    }
    let options = RenderOptions {
        size: args.size as usize,
        lights,
        exposure_ev: args.exposure,
    };
    let interp = match args.interp {
        InterpArg::Nearest => Interpolation::Nearest,
        InterpArg::Trilinear => Interpolation::Trilinear,
    };
    let t0 = std::time::Instant::now();
    let img = render_table(&t, interp, &options);
    tracing::info!("rendered {}² in {:.1?}", args.size, t0.elapsed());
    img.write_png(&args.output)
        .context("cannot write the PNG")?;
    eprintln!("wrote {}", args.output.display());
    if let Some(e) = &args.exr {
        img.write_exr(e).context("cannot write the EXR")?;
        eprintln!("wrote {}", e.display());
    }
    Ok(())
}

/// `--path-trace`: build the sampler, load or make the environment, render with a progress bar.
fn path_trace(args: &Args, table: brdf_core::table::BrdfTable) -> Result<()> {
    use brdf_core::envmap::{EnvMap, EnvSampler};
    use brdf_core::pathtrace::{PathTraceOptions, Strategy, render_env};
    use brdf_core::sampling::{SamplerOptions, TableSampler};
    let env = match (&args.env, args.light) {
        (Some(p), _) => EnvMap::load_exr(p)?,
        (None, Some((th, ph, _))) => {
            let l = DirectionalLight::new(th, ph, DEFAULT_KEY_LIGHT.irradiance[0]);
            EnvMap::disk_light(2048, l.direction_world(), 0.25, l.irradiance)
        }
        (None, None) => EnvMap::synthetic_sky(1024, glam::DVec3::new(0.45, 0.65, 0.6), 1.5, 3000.0),
    };
    let t0 = std::time::Instant::now();
    let sampler = TableSampler::new(std::sync::Arc::new(table), &SamplerOptions::default());
    let env_sampler = EnvSampler::new(&env);
    tracing::info!(
        "sampler and environment tables built in {:.1?}",
        t0.elapsed()
    );
    let options = PathTraceOptions {
        size: args.size as usize,
        spp: args.spp as usize,
        seed: args.seed,
        strategy: match args.strategy {
            StrategyArg::Mis => Strategy::MisMixture,
            StrategyArg::MisPower => Strategy::MisPower,
            StrategyArg::MisBalance => Strategy::MisBalance,
            StrategyArg::Brdf => Strategy::Brdf,
            StrategyArg::Light => Strategy::Light,
        },
        exposure_ev: args.exposure,
        brdf_fraction: None,
    };
    let bar = indicatif::ProgressBar::new(args.size as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "path tracing [{bar:40}] {pos}/{len} rows {elapsed}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let img = render_env(&sampler, &env, &env_sampler, &options, &|_| bar.inc(1));
    bar.finish_and_clear();
    eprintln!(
        "path traced {}² at {} spp in {:.1?}",
        args.size,
        args.spp,
        t0.elapsed()
    );
    img.write_png(&args.output)
        .context("cannot write the PNG")?;
    eprintln!("wrote {}", args.output.display());
    if let Some(e) = &args.exr {
        img.write_exr(e).context("cannot write the EXR")?;
        eprintln!("wrote {}", e.display());
    }
    Ok(())
}
