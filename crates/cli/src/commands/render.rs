//! `softpca render`: a lit sphere of a MERL table.

use super::common::{parse_list, read_table, refuse_overwrite_input};
use anyhow::{Context, Result, bail};
use brdf_core::Interpolation;
use brdf_core::render::{
    DEFAULT_FILL_RATIO, DEFAULT_KEY_LIGHT, DirectionalLight, RenderOptions, render_table,
};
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
