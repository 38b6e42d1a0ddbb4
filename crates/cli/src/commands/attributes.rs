//! `softpca attributes`: evaluate the 14 attribute networks of one basis at a point.

use super::common::{parse_list, print_json};
use anyhow::{Context, Result, bail};
use softpca::Attribute;
use softpca::BasisKind;
use softpca::models::ModelSet;
use softpca_basis::basis::Coefficients;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Basis choice on the command line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum BasisArg {
    /// The full basis (all 100 materials).
    #[default]
    Full,
    /// The soft basis (diffuse materials).
    Soft,
}

impl BasisArg {
    /// The library's kind.
    pub fn kind(self) -> BasisKind {
        match self {
            BasisArg::Full => BasisKind::Full,
            BasisArg::Soft => BasisKind::Soft,
        }
    }
}

/// Evaluate the 14 perceptual attribute networks (paper Table 1) at a point of a basis, with the
/// SVM frontier's verdict, hull membership and the exact specularity of the point (grey colour,
/// a* = b* = 0, since pcL carries no colour).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The 5 coordinates pcL (L* units, as in Serrano's files: e.g. `32.9,-21.9,23.1,37.2,30.8`).
    #[arg(long, value_parser = parse_pcl, allow_hyphen_values = true)]
    pub pcl: [f64; 5],
    /// Basis the coordinates are in.
    #[arg(long, value_enum, default_value_t = BasisArg::Full)]
    pub basis: BasisArg,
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

fn parse_pcl(s: &str) -> Result<[f64; 5], String> {
    let v = parse_list(s)?;
    let n = v.len();
    v.try_into()
        .map_err(|_| format!("expected five comma-separated numbers (pcL1..pcL5), got {n}"))
}

/// Load a model file given explicitly or the newest one in the cache directory.
pub fn load_models(models: Option<&Path>, cache: Option<&Path>) -> Result<(ModelSet, PathBuf)> {
    let path = match models {
        Some(p) => p.to_path_buf(),
        None => {
            let dir = softpca::models::cache_dir(cache).context("no model cache directory")?;
            softpca::models::latest_model_in(&dir).with_context(|| {
                format!(
                    "no model file in {} (run `softpca train` first, or pass --models FILE)",
                    dir.display()
                )
            })?
        }
    };
    let set = ModelSet::load(&path).context("cannot load the models")?;
    Ok((set, path))
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    let (set, path) = load_models(args.models.as_deref(), args.cache.as_deref())?;
    let Some(p) = set.perceptual.as_ref() else {
        bail!(
            "{} has no attribute networks (trained by an older softpca?): run `softpca train`",
            path.display()
        );
    };
    let kind = args.basis.kind();
    let x = args.pcl.map(|v| v / 100.0);
    let values = p.networks(kind).predict(&x);
    let verdict = p.frontier[kind].verdict(&x);
    let hull = &p.hull[kind];
    let violation = hull.max_violation(&x);
    let coeffs = Coefficients::from_pcl_grey(args.pcl);
    let spec = softpca_basis::specularity::specularity_from_coefficients(set.basis(kind), &coeffs);
    if args.json {
        let attrs: serde_json::Map<String, serde_json::Value> = Attribute::ALL
            .iter()
            .map(|a| (a.key().to_string(), serde_json::json!(values[a.index()])))
            .collect();
        return print_json(&serde_json::json!({
            "models": path.display().to_string(),
            "basis": kind.to_string(),
            "pcl": args.pcl,
            "attributes": attrs,
            "svm_verdict": verdict.to_string(),
            "inside_hull": violation <= softpca_perceptual::hull::ConvexHull::TOLERANCE,
            "hull_violation": violation,
            "specularity_grey": spec,
        }));
    }
    let mut out = std::io::stdout().lock();
    writeln!(out, "models: {}", path.display())?;
    writeln!(
        out,
        "{kind} basis, pcL = [{}]",
        args.pcl.map(|v| format!("{v:.3}")).join(", ")
    )?;
    for a in Attribute::ALL {
        writeln!(out, "  {:26} {:6.3}", a.label(), values[a.index()])?;
    }
    writeln!(
        out,
        "SVM frontier: {verdict} (the {} basis' zone)",
        if verdict == softpca_perceptual::frontier::Verdict::Specular {
            "full"
        } else {
            "soft"
        }
    )?;
    writeln!(
        out,
        "hull: {} (max violation {violation:.4})",
        if violation <= softpca_perceptual::hull::ConvexHull::TOLERANCE {
            "inside"
        } else {
            "outside"
        }
    )?;
    if let Some(s) = spec {
        writeln!(out, "specularity (exact, grey colour): {s:.4}")?;
    }
    Ok(())
}

/// What `softpca inspect` adds from the perceptual models: the 14 predicted attributes in the
/// active basis and the SVM verdicts of both frontiers. Returns (JSON, text); `None` when the
/// model set has no perceptual models.
pub fn inspect_summary(
    set: &ModelSet,
    full: &Coefficients,
    soft: &Coefficients,
    active: BasisKind,
) -> Option<(serde_json::Value, String)> {
    let p = set.perceptual.as_ref()?;
    let x = |c: &Coefficients| c.pcl().map(|v| v / 100.0);
    let (xf, xs) = (x(full), x(soft));
    let xa = match active {
        BasisKind::Full => xf,
        BasisKind::Soft => xs,
    };
    let values = p.networks(active).predict(&xa);
    let vf = p.frontier[BasisKind::Full].verdict(&xf);
    let vs = p.frontier[BasisKind::Soft].verdict(&xs);
    let inside = |k: BasisKind, x: &[f64; 5]| {
        p.hull[k].contains(x, softpca_perceptual::hull::ConvexHull::TOLERANCE)
    };
    let attrs: serde_json::Map<String, serde_json::Value> = Attribute::ALL
        .iter()
        .map(|a| (a.key().to_string(), serde_json::json!(values[a.index()])))
        .collect();
    let json = serde_json::json!({
        "active_basis": active.to_string(),
        "attributes": attrs,
        "svm_verdict_full": vf.to_string(),
        "svm_verdict_soft": vs.to_string(),
        "inside_hull_full": inside(BasisKind::Full, &xf),
        "inside_hull_soft": inside(BasisKind::Soft, &xs),
    });
    let mut text = format!("attributes ({active} basis):\n");
    for a in Attribute::ALL {
        text.push_str(&format!("  {:26} {:6.3}\n", a.label(), values[a.index()]));
    }
    text.push_str(&format!(
        "SVM frontier: full basis says {vf}, soft basis says {vs}; inside hull: full {}, soft {}\n",
        inside(BasisKind::Full, &xf),
        inside(BasisKind::Soft, &xs)
    ));
    Some((json, text))
}
