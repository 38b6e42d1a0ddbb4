//! `softpca lookup`: one direction pair, as the reference MERL reader would see it.

use super::common::{parse_vec3, print_json, read_table};
use anyhow::{Context, Result, bail};
use brdf_core::bxdf::Bxdf;
use brdf_core::merl::CHANNEL_SCALE;
use glam::DVec3;
use std::io::Write;
use std::path::PathBuf;

/// Look up the BRDF value (1/sr) of a local-frame direction pair, exactly as the reference MERL
/// reader (BRDFRead.cpp) indexes the table: half/difference angles, sqrt-spaced θh bin, linear θd
/// bin, φd folded by reciprocity. Directions are in the local shading frame (z = normal) and
/// need not be normalised.
///
///   softpca lookup blue-acrylic.binary --wi 0.3,0,0.95 --wo -0.3,0,0.95
///
/// With --pairs, many pairs at once: each line of the file holds `wix wiy wiz wox woy woz`, and
/// one line `r g b` (the BRDF, 1/sr, 0 below the horizon) is printed per pair, read with
/// --interp from a MERL file, or evaluated as Mitsuba 3 does from an RGL `.bsdf` file.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MERL .binary file (or, with --pairs, an RGL .bsdf file).
    pub file: PathBuf,
    /// Incoming direction x,y,z (towards the light).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, value_name = "X,Y,Z", required_unless_present = "pairs")]
    pub wi: Option<[f64; 3]>,
    /// Outgoing direction x,y,z (towards the viewer).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true, value_name = "X,Y,Z", required_unless_present = "pairs")]
    pub wo: Option<[f64; 3]>,
    /// A file of direction pairs, one per line (see above).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["wi", "wo", "json"])]
    pub pairs: Option<PathBuf>,
    /// Table lookup for --pairs.
    #[arg(long, value_enum, default_value_t = super::render::InterpArg::Nearest, requires = "pairs")]
    pub interp: super::render::InterpArg,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Parse the pairs file: six numbers per non-empty line.
fn read_pairs(path: &std::path::Path) -> Result<Vec<(DVec3, DVec3)>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut pairs = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}:{}: not six numbers", path.display(), i + 1))?;
        if v.len() != 6 || v.iter().any(|x| !x.is_finite()) {
            bail!("{}:{}: expected six finite numbers", path.display(), i + 1);
        }
        pairs.push((DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5])));
    }
    Ok(pairs)
}

/// Evaluate every pair of the --pairs file.
fn run_pairs(args: &Args, pairs_path: &std::path::Path) -> Result<()> {
    let pairs = read_pairs(pairs_path)?;
    let values: Vec<[f32; 3]> = if super::export::is_rgl_path(&args.file) {
        let eval = brdf_core::rgl::read_rgl(&args.file)?.evaluator();
        pairs.iter().map(|&(wi, wo)| eval.eval(wi, wo)).collect()
    } else {
        let t = read_table(&args.file)?;
        let interp = match args.interp {
            super::render::InterpArg::Nearest => brdf_core::table::Interpolation::Nearest,
            super::render::InterpArg::Trilinear => brdf_core::table::Interpolation::Trilinear,
        };
        pairs
            .iter()
            .map(|&(wi, wo)| t.eval_with(wo, wi, interp))
            .collect()
    };
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    for v in values {
        writeln!(out, "{:e} {:e} {:e}", v[0], v[1], v[2]).context("cannot write to stdout")?;
    }
    out.flush().context("cannot write to stdout")
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    if let Some(p) = args.pairs.clone() {
        return run_pairs(&args, &p);
    }
    let (Some(wi), Some(wo)) = (args.wi, args.wo) else {
        bail!("give --wi and --wo, or --pairs");
    };
    let wi = DVec3::from_array(wi);
    let wo = DVec3::from_array(wo);
    for (name, v) in [("--wi", wi), ("--wo", wo)] {
        if v.length() < 1e-12 {
            bail!("{name} must be a non-zero direction, got {v}");
        }
    }
    let t = read_table(&args.file)?;
    let Some(l) = t.lookup(wi, wo) else {
        bail!("--wi and --wo are opposite directions: the half vector is undefined");
    };
    let wi_n = wi.normalize();
    let wo_n = wo.normalize();
    let below: Vec<&str> = [("wi", wi_n.z), ("wo", wo_n.z)]
        .iter()
        .filter(|(_, z)| *z < 0.0)
        .map(|(n, _)| *n)
        .collect();
    let note = if !below.is_empty() {
        Some(format!(
            "{} below the horizon (z < 0): a renderer treats the BRDF as 0 there; the value shown \
             is what the reference reader returns for the cell anyway",
            below.join(" and ")
        ))
    } else if l.rgb.is_none() {
        Some(
            "the cell is marked invalid (negative in the file: its directions fall below the \
             horizon at the cell's sample angles); the reference reader returns the stored \
             negative value times the channel scale"
                .to_string(),
        )
    } else {
        None
    };
    // What BRDFRead.cpp's lookup_brdf_val returns: stored value × scale (−1 × scale if invalid).
    let reference = l.rgb.map_or(
        [-CHANNEL_SCALE[0], -CHANNEL_SCALE[1], -CHANNEL_SCALE[2]],
        |v| v.map(f64::from),
    );
    let a = l.angles;
    if args.json {
        return print_json(&serde_json::json!({
            "file": args.file.display().to_string(),
            "wi": wi_n.to_array(), "wo": wo_n.to_array(),
            "theta_h_rad": a.theta_h_rad, "theta_d_rad": a.theta_d_rad, "phi_d_rad": a.phi_d_rad,
            "cell": { "theta_h_idx": l.cell.theta_h_idx, "theta_d_idx": l.cell.theta_d_idx,
                      "phi_d_idx": l.cell.phi_d_idx, "flat_index": l.flat_index },
            "valid": l.rgb.is_some(),
            "rgb": l.rgb,
            "reference_reader_rgb": reference,
            "note": note,
        }));
    }
    let mut out = std::io::stdout().lock();
    let mut w =
        |s: String| -> Result<()> { writeln!(out, "{s}").context("cannot write to stdout") };
    w(format!(
        "angles: θh {:.4}° θd {:.4}° φd {:.4}° (radians {:.6}, {:.6}, {:.6})",
        a.theta_h_rad.to_degrees(),
        a.theta_d_rad.to_degrees(),
        a.phi_d_rad.to_degrees(),
        a.theta_h_rad,
        a.theta_d_rad,
        a.phi_d_rad
    ))?;
    w(format!(
        "cell:   θh {} θd {} φd {} (flat index {})",
        l.cell.theta_h_idx, l.cell.theta_d_idx, l.cell.phi_d_idx, l.flat_index
    ))?;
    match l.rgb {
        Some(v) => w(format!(
            "rgb:    {:.8} {:.8} {:.8} (1/sr)",
            v[0], v[1], v[2]
        ))?,
        None => w(format!(
            "rgb:    invalid cell (reference reader: {:.8} {:.8} {:.8})",
            reference[0], reference[1], reference[2]
        ))?,
    }
    if let Some(n) = note {
        w(format!("note:   {n}"))?;
    }
    Ok(())
}
