//! `softpca inspect`: where a MERL table sits in both bases.

use super::attributes::load_models;
use super::common::{print_json, read_table};
use anyhow::{Context, Result};
use softpca::BasisKind;
use softpca_basis::{basis::Basis, basis::Coefficients};
use softpca_basis::{specularity::classify, specularity::specularity};
use std::io::Write;
use std::path::PathBuf;

/// Specularity and class of a MERL table, its coordinates (pcL) in the full and the soft basis, and
/// how well each basis represents it: the reconstruction error is the cosine-weighted RMS of the
/// difference of the log-mapped values ln(x·cosθi·cosθo + 0.001) over valid cells, from the 5-PC
/// projection (0.1 ≈ 10 % typical deviation).
///
///   softpca inspect white-fabric.binary
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MERL .binary file.
    pub file: PathBuf,
    /// Model file (default: the newest model file in the cache directory).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Cache directory to look in (default: $SOFTPCA_CACHE, else the user's cache dir).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

struct InBasis {
    coeffs: Coefficients,
    error: f64,
}

fn in_basis(b: &Basis, t: &brdf_core::table::BrdfTable) -> Result<InBasis> {
    let coeffs = b
        .project(t)
        .with_context(|| format!("cannot project onto the {} basis", b.kind()))?;
    let error = b
        .log_rms_error(t, &b.reconstruct(&coeffs))
        .with_context(|| format!("cannot measure the {} basis' error", b.kind()))?;
    Ok(InBasis { coeffs, error })
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    let table = read_table(&args.file)?;
    let (set, path) = load_models(args.models.as_deref(), args.cache.as_deref())?;
    let msd = set
        .full
        .meta()
        .most_significant
        .context("the model file has no most significant direction")?;
    let spec = specularity(&table, &msd).context("cannot measure the specularity")?;
    let threshold = set.full.meta().specularity_threshold;
    let class = classify(spec, threshold);
    let full = in_basis(&set.full, &table)?;
    let soft = in_basis(&set.soft, &table)?;
    let better = if soft.error < full.error {
        BasisKind::Soft
    } else {
        BasisKind::Full
    };
    let rule_basis = match class {
        softpca_basis::specularity::SpecularityClass::Diffuse => BasisKind::Soft,
        softpca_basis::specularity::SpecularityClass::Specular => BasisKind::Full,
    };
    let perceptual =
        super::attributes::inspect_summary(&set, &full.coeffs, &soft.coeffs, rule_basis);
    if args.json {
        let b = |x: &InBasis| {
            serde_json::json!({
                "pcl": x.coeffs.pcl(),
                "lab": x.coeffs.lab(),
                "rgb": x.coeffs.rgb(),
                "reconstruction_error": x.error,
            })
        };
        return print_json(&serde_json::json!({
            "file": args.file.display().to_string(),
            "models": path.display().to_string(),
            "specularity": spec,
            "specularity_threshold": threshold,
            "class": class.to_string(),
            "most_significant_direction": msd,
            "full": b(&full),
            "soft": b(&soft),
            "better_basis": better.to_string(),
            "perceptual": perceptual.as_ref().map(|p| p.0.clone()),
            "rule_basis": match class {
                softpca_basis::specularity::SpecularityClass::Diffuse => "soft",
                softpca_basis::specularity::SpecularityClass::Specular => "full",
            },
        }));
    }
    let mut out = std::io::stdout().lock();
    let pcl = |c: &Coefficients| c.pcl().map(|v| format!("{v:8.3}")).join(" ");
    writeln!(out, "file: {}", args.file.display())?;
    writeln!(out, "models: {}", path.display())?;
    writeln!(
        out,
        "specularity: {spec:.4} ({class}; threshold {threshold}) at {msd}"
    )?;
    writeln!(out, "pcL full: {}", pcl(&full.coeffs))?;
    writeln!(out, "pcL soft: {}", pcl(&soft.coeffs))?;
    writeln!(
        out,
        "reconstruction error (cos-weighted log RMS, 5 PCs): full {:.4}, soft {:.4}",
        full.error, soft.error
    )?;
    writeln!(
        out,
        "better represented by the {better} basis (soft/full error ratio {:.2}); the 0.4 rule picks the {} basis",
        soft.error / full.error,
        match class {
            softpca_basis::specularity::SpecularityClass::Diffuse => "soft",
            softpca_basis::specularity::SpecularityClass::Specular => "full",
        }
    )?;
    if let Some((_, text)) = &perceptual {
        write!(out, "{text}")?;
    }
    Ok(())
}
