//! Renders what a slider does to a material's look: the original followed by edits of one
//! attribute to 0.2, 0.4, 0.6 and 0.8 (each from the original, as one slider drag), one strip
//! per case, with the body colour's lightness ratio and chromaticity shift printed.
//!
//! `cargo run --release -p softpca --example look_ramps -- [--out DIR] [--size PX]
//! [CASE ...]` with `CASE` = `material:attribute` (default: beige-fabric:glossy,
//! white-fabric:glossy, blue-acrylic:matte); writes `DIR/<material>-<attribute>-ramp.png`.
use brdf_core::render::{LinearImage, RenderOptions, render_table};
use brdf_core::sources::SourceKind;
use brdf_core::{merl::Grid, table::Interpolation, table::TabulateOptions};
use softpca::{Attribute, EditOptions, EditSession};
use softpca::{setup::ModelRequest, setup::Models};
use softpca_edit::{body::body_change, body::body_colour};
use std::path::PathBuf;
use std::sync::Arc;

/// The images side by side, top-aligned.
fn strip(images: &[LinearImage]) -> LinearImage {
    let height = images.iter().map(|i| i.height).max().unwrap_or(0);
    let width: usize = images.iter().map(|i| i.width).sum();
    let mut out = LinearImage {
        width,
        height,
        rgb: vec![[0.0; 3]; width * height],
        mask: vec![false; width * height],
        exposure_ev: images.first().map_or(0.0, |i| i.exposure_ev),
    };
    let mut x0 = 0;
    for im in images {
        for y in 0..im.height {
            for x in 0..im.width {
                out.rgb[y * width + x0 + x] = im.rgb[y * im.width + x];
                out.mask[y * width + x0 + x] = im.mask[y * im.width + x];
            }
        }
        x0 += im.width;
    }
    out
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |f: &str| {
        args.iter()
            .position(|a| a == f)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let out_dir = PathBuf::from(value("--out").unwrap_or_else(|| "assets".into()));
    let size: usize = value("--size").and_then(|v| v.parse().ok()).unwrap_or(192);
    let mut cases: Vec<String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| !a.starts_with("--") && (*i == 0 || !args[i - 1].starts_with("--")))
        .map(|(_, a)| a.clone())
        .collect();
    if cases.is_empty() {
        cases = [
            "beige-fabric:glossy",
            "white-fabric:glossy",
            "blue-acrylic:matte",
        ]
        .map(String::from)
        .to_vec();
    }
    let data = brdf_core::data::data_dir()?;
    let ready = Models::ensure(
        &ModelRequest {
            data_dir: data.clone(),
            grid: Grid::MERL,
            cache_dir: None,
            allow_training: true,
        },
        &mut |m| eprintln!("  {m}"),
    )?;
    let sources = brdf_core::sources::ReferenceSources::load(&data)?;
    let render = RenderOptions {
        size,
        ..RenderOptions::default()
    };
    std::fs::create_dir_all(&out_dir)?;
    for case in cases {
        let (name, key) = case.split_once(':').ok_or("CASE is material:attribute")?;
        let attribute: Attribute = key.parse()?;
        let table = Arc::new(sources.tabulate_with(
            SourceKind::Nbrdf,
            name,
            Grid::MERL,
            TabulateOptions {
                horizon_tolerance: 0.01,
            },
        )?);
        let s = EditSession::new(ready.edit.clone(), table.clone(), EditOptions::default())?;
        let start = s.current().clone();
        let b0 = body_colour(&table).ok_or("no body cell")?;
        let mut images = vec![render_table(&table, Interpolation::Nearest, &render)];
        println!(
            "{name} {key}: start {:.3} ({})",
            start.attributes[attribute.index()],
            start.basis
        );
        for target in [0.2, 0.4, 0.6, 0.8] {
            let o = s.outcome_from(&start, &[(attribute, target)])?;
            let (edited, _) = s.table_of(&o.state);
            let (ratio, chroma) = body_change(&b0, &body_colour(&edited).ok_or("no body cell")?);
            println!(
                "  {target:.1}: reached {:.3} in {}, body ×{ratio:.3}, chroma {chroma:.4}, metallic {:.3} → {:.3}{}",
                o.after[attribute],
                o.state.basis,
                start.attributes[Attribute::Metallic.index()],
                o.after[Attribute::Metallic],
                o.reach
                    .first()
                    .filter(|r| !r.is_reached())
                    .map(|r| format!(" ({})", r.sentence()))
                    .unwrap_or_default()
            );
            images.push(render_table(&edited, Interpolation::Nearest, &render));
        }
        let path = out_dir.join(format!("{name}-{}-ramp.png", attribute.key()));
        strip(&images).write_png(&path)?;
        println!("  wrote {}", path.display());
    }
    Ok(())
}
