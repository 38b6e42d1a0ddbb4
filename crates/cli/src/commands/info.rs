//! `softpca info`: what a MERL file holds.

use super::common::{print_json, read_table};
use anyhow::{Context, Result};
use glam::DVec3;
use std::io::Write;
use std::path::PathBuf;

/// Show a MERL .binary file's dims, valid cells, per-channel min/max/mean (over valid cells, in
/// 1/sr) and its directional albedo at normal incidence (∫ f(wi, n)·cos θi dωi for wo = n,
/// stratified quadrature over the hemisphere).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MERL .binary file.
    pub file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Quadrature strata per axis for the albedo (strata² samples).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub strata: u32,
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    let t = read_table(&args.file)?;
    let g = t.grid();
    let valid = t.valid_count();
    let stats = t.channel_stats();
    let albedo = t.directional_albedo(DVec3::Z, args.strata as usize);
    let size = brdf_core::io::expected_file_size(g);
    if args.json {
        let stats_json = stats.map(|s| {
            serde_json::json!({
                "red": s[0], "green": s[1], "blue": s[2],
            })
        });
        return print_json(&serde_json::json!({
            "file": args.file.display().to_string(),
            "dims": [g.theta_h_res, g.theta_d_res, g.phi_d_res],
            "is_merl_grid": g == brdf_core::merl::Grid::MERL,
            "file_bytes": size,
            "cells": g.cell_count(),
            "valid_cells": valid,
            "invalid_cells": g.cell_count() - valid,
            "channels": stats_json,
            "albedo_normal_incidence": albedo,
        }));
    }
    let mut out = std::io::stdout().lock();
    let w = |out: &mut std::io::StdoutLock<'_>, s: String| -> Result<()> {
        writeln!(out, "{s}").context("cannot write to stdout")
    };
    w(&mut out, format!("file:         {}", args.file.display()))?;
    w(
        &mut out,
        format!(
            "dims:         {} × {} × {} (θh × θd × φd){}",
            g.theta_h_res,
            g.theta_d_res,
            g.phi_d_res,
            if g == brdf_core::merl::Grid::MERL {
                ", MERL grid"
            } else {
                ""
            }
        ),
    )?;
    w(&mut out, format!("file size:    {size} bytes"))?;
    w(
        &mut out,
        format!(
            "valid cells:  {valid} of {} ({:.1}%)",
            g.cell_count(),
            100.0 * valid as f64 / g.cell_count() as f64
        ),
    )?;
    match stats {
        Some(s) => {
            w(&mut out, "channel stats over valid cells (1/sr):".into())?;
            for (name, c) in ["red", "green", "blue"].iter().zip(s) {
                w(
                    &mut out,
                    format!(
                        "  {name:<6} min {:<12.6} max {:<12.6} mean {:.6}",
                        c.min, c.max, c.mean
                    ),
                )?;
            }
        }
        None => w(&mut out, "no valid cells".into())?,
    }
    w(
        &mut out,
        format!(
            "albedo at normal incidence (wo = n): R {:.4}  G {:.4}  B {:.4}",
            albedo[0], albedo[1], albedo[2]
        ),
    )?;
    Ok(())
}
