//! Write the seed corpora of the fuzz targets, made by our own code from the real data on small
//! grids (each file ≤ 64 KiB): `make_fuzz_seeds [DIR]` (default `fuzz/corpus`), one folder per
//! target.
//!
//! `cargo run --release -p softpca-tests --example make_fuzz_seeds -- fuzz/corpus` (stable, the
//! workspace's own build; `scripts/fuzz-smoke.sh` runs it). The fixtures are the fuzz targets' own
//! (`fuzz/common/src/lib.rs`, included here).

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "../../fuzz/common/src/lib.rs"]
#[allow(dead_code)]
mod common;

use brdf_core::hdr_image::RgbImage;
use brdf_core::merl::Grid;
use std::path::{Path, PathBuf};

const MAX_SEED_BYTES: usize = 64 * 1024;

fn put(dir: &Path, target: &str, name: &str, bytes: &[u8]) -> Result<(), String> {
    if bytes.len() > MAX_SEED_BYTES {
        return Err(format!("seed {target}/{name} is {} bytes", bytes.len()));
    }
    let d = dir.join(target);
    std::fs::create_dir_all(&d).map_err(|e| e.to_string())?;
    std::fs::write(d.join(name), bytes).map_err(|e| e.to_string())
}

fn exr_bytes(img: &RgbImage, encoding: Option<exr::prelude::Encoding>) -> Result<Vec<u8>, String> {
    use exr::prelude::*;
    let mut c = std::io::Cursor::new(Vec::new());
    match encoding {
        None => img.write_exr(&mut c).map_err(|e| e.to_string())?,
        Some(enc) => {
            let (w, h) = (img.width, img.height);
            let channels = SpecificChannels::rgba(|p: Vec2<usize>| {
                let v = img.rgb[p.y() * w + p.x()];
                (f16::from_f32(v[0]), v[1], v[2], 1.0f32)
            });
            let layer = Layer::new((w, h), LayerAttributes::named("env"), enc, channels);
            Image::from_layer(layer)
                .write()
                .non_parallel()
                .to_buffered(&mut c)
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(c.into_inner())
}

fn run() -> Result<(), String> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus"));
    let data = common::data_dir().ok_or("reference data not found (set SOFTPCA_DATA)")?;

    // MERL reader: real materials tabulated on small grids, written by write_merl.
    let tmp = std::env::temp_dir().join(format!("softpca-seeds-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).map_err(|e| e.to_string())?;
    for (name, dims) in [
        ("chrome", (1, 1, 1)),
        ("blue-acrylic", (2, 2, 4)),
        ("beige-fabric", (4, 4, 8)),
        ("gold-metallic-paint", (6, 6, 12)),
        ("white-fabric", (3, 5, 7)),
    ] {
        let g = Grid::new(dims.0, dims.1, dims.2).ok_or("grid")?;
        let t = common::tabulate(&data, name, g)?;
        let p = tmp.join("t.binary");
        brdf_core::io::write_merl(&p, &t).map_err(|e| e.to_string())?;
        let bytes = std::fs::read(&p).map_err(|e| e.to_string())?;
        put(
            &dir,
            "merl_reader",
            &format!("{name}-{}x{}x{}.binary", dims.0, dims.1, dims.2),
            &bytes,
        )?;
    }
    let _ = std::fs::remove_dir_all(&tmp);

    // RGL reader: real materials exported at small resolutions (≤ 64 KiB), RGB and spectral.
    for (name, colour, res) in [
        ("blue-acrylic", brdf_core::rgl::RglColour::Rgb, (4, 8, 6)),
        ("chrome", brdf_core::rgl::RglColour::Spectral, (3, 6, 4)),
    ] {
        let t = common::tabulate(&data, name, Grid::new(8, 8, 16).ok_or("grid")?)?;
        let options = brdf_core::rgl::RglOptions {
            theta_i_count: res.0,
            vndf_res: res.1,
            sample_res: res.2,
            colour,
            ..Default::default()
        };
        let b = brdf_core::rgl::export_rgl(&t, &options, name);
        put(
            &dir,
            "rgl_reader",
            &format!("{name}-{colour:?}.bsdf"),
            &b.to_bytes(),
        )?;
    }

    // Model set loader: a model set trained on real materials on a tiny grid. The target's first
    // byte says whether it fixes the checksum up (odd) or checks the file as is (even).
    let set = common::tiny_model_set(&data, Grid::new(4, 4, 8).ok_or("grid")?)?;
    let bytes = set.to_bytes().map_err(|e| e.to_string())?;
    for (flag, name) in [(1u8, "tiny-4x4x8-fixup.spca"), (0u8, "tiny-4x4x8-raw.spca")] {
        let mut b = vec![flag];
        b.extend_from_slice(&bytes);
        put(&dir, "model_set", name, &b)?;
    }

    // Session resume: a real saved session (two edits, one undone) on the session fixture's grid.
    let fx = common::resume_fixture().ok_or("no session fixture")?;
    let json = serde_json::to_vec_pretty(&fx.saved).map_err(|e| e.to_string())?;
    put(
        &dir,
        "session_resume",
        "blue-acrylic-glossy-metallic-undo.json",
        &json,
    )?;
    let mut fresh = fx.saved.clone();
    fresh.history = {
        // Only the start state.
        let mut h = fresh.history.clone();
        while h.undo().is_some() {}
        h
    };
    let json = serde_json::to_vec(&fresh).map_err(|e| e.to_string())?;
    put(&dir, "session_resume", "blue-acrylic-start.json", &json)?;

    // EXR environment maps: a small sky as the editor saves it, and other encodings.
    let (w, h) = (16, 8);
    let img = RgbImage {
        width: w,
        height: h,
        rgb: (0..w * h)
            .map(|i| {
                let y = (i / w) as f32 / h as f32;
                if i == 21 {
                    [400.0, 380.0, 340.0]
                } else {
                    [0.9 - 0.6 * y, 0.9 - 0.4 * y, 1.0 - 0.1 * y]
                }
            })
            .collect(),
    };
    put(
        &dir,
        "envmap_exr",
        "sky-16x8-default.exr",
        &exr_bytes(&img, None)?,
    )?;
    for (enc, name) in [
        (
            exr::prelude::Encoding::UNCOMPRESSED,
            "sky-16x8-rgba-uncompressed.exr",
        ),
        (
            exr::prelude::Encoding::FAST_LOSSLESS,
            "sky-16x8-rgba-rle.exr",
        ),
        (
            exr::prelude::Encoding::SMALL_LOSSLESS,
            "sky-16x8-rgba-zip.exr",
        ),
    ] {
        put(&dir, "envmap_exr", name, &exr_bytes(&img, Some(enc))?)?;
    }

    // --set requests, one per line, as users type them.
    for (i, text) in [
        "glossy=0.8",
        "metal=-0.2\nrough=+0.1",
        " Sharpness = +0.25 ",
        "strength of reflections=0",
        "refsharp=1\nbright=0.5\nplastic=1e-1",
    ]
    .iter()
    .enumerate()
    {
        put(
            &dir,
            "set_request",
            &format!("request-{i}.txt"),
            text.as_bytes(),
        )?;
    }
    eprintln!("seeds written under {}", dir.display());
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
