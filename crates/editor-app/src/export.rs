//! Writing results: renders as PNG (sRGB-encoded) and EXR (linear float), edited tables as MERL.
//! Every write goes to a temporary file in the destination folder and is renamed into place, and
//! the file a material was opened from is never overwritten unless the caller says so.

use anyhow::{Context as _, bail};
use std::path::{Path, PathBuf};

fn temp_in(path: &Path) -> anyhow::Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        bail!(
            "{}: folder {} does not exist",
            path.display(),
            dir.display()
        );
    }
    tempfile::Builder::new()
        .prefix(".softpca-")
        .suffix(
            &path
                .extension()
                .map(|e| format!(".{}", e.to_string_lossy()))
                .unwrap_or_default(),
        )
        .tempfile_in(dir)
        .with_context(|| format!("creating a temporary file next to {}", path.display()))
}

fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> anyhow::Result<()> {
    tmp.persist(path)
        .map_err(|e| e.error)
        .with_context(|| format!("renaming the temporary file onto {}", path.display()))?;
    Ok(())
}

/// Refuse to write onto `protected` (the opened input) unless `overwrite_input` is set.
pub fn check_not_input(
    path: &Path,
    protected: Option<&Path>,
    overwrite_input: bool,
) -> anyhow::Result<()> {
    if overwrite_input {
        return Ok(());
    }
    if let Some(p) = protected {
        let same = match (path.canonicalize(), p.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => path == p,
        };
        if same {
            bail!(
                "{} is the file this material was opened from; choose another name \
                 (or tick \"overwrite input\")",
                path.display()
            );
        }
    }
    Ok(())
}

/// The first name `<stem>-N.<ext>` (N = 2, 3, …) next to `path` that is not taken; a stem that
/// already ends in `-N` counts on from N (`a-edited-2.binary` → `a-edited-3.binary`).
pub fn next_free_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    let (base, from) = match stem.rsplit_once('-') {
        Some((b, n)) if !b.is_empty() && !n.is_empty() && n.bytes().all(|c| c.is_ascii_digit()) => {
            (
                b.to_string(),
                n.parse::<u64>().map_or(2, |n| n.saturating_add(1)),
            )
        }
        _ => (stem, 2),
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut n = from;
    loop {
        let candidate = dir.join(format!("{base}-{n}{ext}"));
        if !candidate.exists() {
            return candidate;
        }
        n = n.saturating_add(1);
    }
}

/// A Save whose file already exists: the prompt asks whether to replace it or to save under
/// the next free numbered name.
#[derive(Clone, Debug, PartialEq)]
pub struct PendingSave {
    /// The file the Save field names (it exists).
    pub path: PathBuf,
    /// The numbered name offered instead ([`next_free_path`]).
    pub numbered: PathBuf,
}

impl PendingSave {
    /// The prompt for saving to `path`.
    pub fn new(path: PathBuf) -> PendingSave {
        let numbered = next_free_path(&path);
        PendingSave { path, numbered }
    }
}

/// sRGB OETF of a linear value, clamped to [0, 1], to 8 bits.
pub fn srgb8(x: f32) -> u8 {
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let e = if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    (e * 255.0 + 0.5).floor().clamp(0.0, 255.0) as u8
}

/// Write linear RGBA pixels (row 0 at the top) as an sRGB PNG.
pub fn write_png_srgb(
    path: &Path,
    width: usize,
    height: usize,
    rgba: &[[f32; 4]],
) -> anyhow::Result<()> {
    if rgba.len() != width * height {
        bail!(
            "image has {} pixels, expected {}×{}",
            rgba.len(),
            width,
            height
        );
    }
    let mut img = image::RgbaImage::new(width as u32, height as u32);
    for (dst, src) in img.pixels_mut().zip(rgba) {
        *dst = image::Rgba([srgb8(src[0]), srgb8(src[1]), srgb8(src[2]), 255]);
    }
    let tmp = temp_in(path)?;
    img.save_with_format(tmp.path(), image::ImageFormat::Png)
        .with_context(|| format!("encoding PNG for {}", path.display()))?;
    persist(tmp, path)
}

/// Write an RGB float OpenEXR file through `pixel(x, y)`.
pub fn write_exr_rgb(
    path: &Path,
    width: usize,
    height: usize,
    pixel: impl Sync + Fn(usize, usize) -> [f32; 3],
) -> anyhow::Result<()> {
    let tmp = temp_in(path)?;
    exr::prelude::write_rgb_file(tmp.path(), width, height, |x, y| {
        let c = pixel(x, y);
        (c[0], c[1], c[2])
    })
    .with_context(|| format!("encoding OpenEXR for {}", path.display()))?;
    persist(tmp, path)
}

/// Write linear RGBA pixels (row 0 at the top) as an RGB float EXR.
pub fn write_exr_linear(
    path: &Path,
    width: usize,
    height: usize,
    rgba: &[[f32; 4]],
) -> anyhow::Result<()> {
    if rgba.len() != width * height {
        bail!(
            "image has {} pixels, expected {}×{}",
            rgba.len(),
            width,
            height
        );
    }
    write_exr_rgb(path, width, height, |x, y| {
        let p = rgba[y * width + x];
        [p[0], p[1], p[2]]
    })
}

/// Save a table as a MERL `.binary`, or, when `path` ends in `.bsdf`, as an RGL measured file
/// that Mitsuba 3 and pbrt-v4 render (brdf-core writes a temporary file and renames it).
pub fn save_table(path: &Path, table: &brdf_core::table::BrdfTable) -> anyhow::Result<()> {
    let rgl = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bsdf"));
    if rgl {
        let name = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        let brdf = brdf_core::rgl::export_rgl(
            table,
            &brdf_core::rgl::RglOptions::default(),
            &format!("softpca-editor: {}", name.unwrap_or_default()),
        );
        brdf_core::rgl::write_rgl(path, &brdf)?;
    } else {
        brdf_core::io::write_merl(path, table)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_encoding_endpoints_and_midpoint() {
        assert_eq!(srgb8(0.0), 0);
        assert_eq!(srgb8(1.0), 255);
        assert_eq!(srgb8(2.0), 255);
        assert_eq!(srgb8(f32::NAN), 0);
        // Linear 0.2140 is sRGB 0.5 (127.5).
        assert!((srgb8(0.214) as i32 - 128).abs() <= 1);
    }

    #[test]
    fn a_bsdf_name_saves_an_rgl_file_renderers_read() {
        let dir = tempfile::tempdir().expect("tempdir");
        let g = brdf_core::merl::Grid::new(8, 6, 12).expect("grid");
        let table = brdf_core::table::BrdfTable::constant(g, [0.05, 0.1, 0.2], None);
        let path = dir.path().join("edited.bsdf");
        save_table(&path, &table).expect("save");
        // The file is what brdf-core's reader takes as an RGL measured BRDF, byte for byte.
        let read = brdf_core::rgl::read_rgl(&path).expect("an RGL file");
        assert_eq!(read.to_bytes(), std::fs::read(&path).expect("bytes"));
        let merl = dir.path().join("edited.binary");
        save_table(&merl, &table).expect("save");
        assert_eq!(brdf_core::io::read_merl(&merl).expect("MERL").grid(), g);
    }

    #[test]
    fn numbered_names_skip_taken_ones() {
        let dir = tempfile::tempdir().expect("tempdir");
        let a = dir.path().join("beige-fabric-edited.binary");
        assert_eq!(
            next_free_path(&a),
            dir.path().join("beige-fabric-edited-2.binary")
        );
        std::fs::write(dir.path().join("beige-fabric-edited-2.binary"), b"x").expect("write");
        assert_eq!(
            next_free_path(&a),
            dir.path().join("beige-fabric-edited-3.binary")
        );
        // A numbered name counts on from its number.
        let n = dir.path().join("beige-fabric-edited-7.binary");
        assert_eq!(
            next_free_path(&n),
            dir.path().join("beige-fabric-edited-8.binary")
        );
        // No extension, and a name that is only a number.
        assert_eq!(next_free_path(Path::new("out")), Path::new("out-2"));
        assert_eq!(next_free_path(Path::new("-5.bin")), Path::new("-5-2.bin"));
    }

    #[test]
    fn png_and_exr_round_trip_and_input_is_protected() {
        let dir = tempfile::tempdir().expect("tempdir");
        let px: Vec<[f32; 4]> = (0..6).map(|i| [i as f32 / 5.0, 0.5, 2.0, 1.0]).collect();
        let png = dir.path().join("a.png");
        write_png_srgb(&png, 3, 2, &px).expect("png");
        let back = image::open(&png).expect("open").to_rgba8();
        assert_eq!(back.dimensions(), (3, 2));
        assert_eq!(back.get_pixel(0, 0).0, [0, srgb8(0.5), 255, 255]);
        let exr_path = dir.path().join("a.exr");
        write_exr_linear(&exr_path, 3, 2, &px).expect("exr");
        let img = image::open(&exr_path).expect("open exr").to_rgba32f();
        assert!(
            (img.get_pixel(2, 1).0[2] - 2.0).abs() < 1e-6,
            "HDR value kept"
        );
        assert!(check_not_input(&png, Some(&png), false).is_err());
        assert!(check_not_input(&png, Some(&png), true).is_ok());
        assert!(check_not_input(&exr_path, Some(&png), false).is_ok());
        assert!(write_png_srgb(&dir.path().join("nope/x.png"), 3, 2, &px).is_err());
        // No temporary files left behind.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("ls")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }
}
