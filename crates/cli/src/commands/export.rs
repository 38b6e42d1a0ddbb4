//! `softpca export`: a MERL table → an RGL measured material (`.bsdf`) for Mitsuba 3 and pbrt-v4.

use super::common::{read_table, refuse_overwrite_input};
use anyhow::{Context, Result, bail};
use brdf_core::rgl::{RglColour, RglOptions, export_rgl, write_rgl};
use brdf_core::table::BrdfTable;
use std::path::{Path, PathBuf};

/// Colour table of the written file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum ColourArg {
    /// Spectra over 360–830 nm upsampled from RGB: Mitsuba 3's spectral variants and pbrt-v4.
    #[default]
    Spectral,
    /// Linear sRGB: Mitsuba 3's RGB variants (`scalar_rgb`, `llvm_ad_rgb`, …).
    Rgb,
}

/// The RGL format's resolutions and colour, shared by `export` and `edit -o OUT.bsdf`.
#[derive(clap::Args, Debug, Clone)]
pub struct RglArgs {
    /// Colour table: spectral (Mitsuba 3 spectral variants, pbrt-v4) or rgb (Mitsuba 3 RGB
    /// variants). A file holds one of the two.
    #[arg(long, value_enum, default_value_t = ColourArg::Spectral)]
    pub colour: ColourArg,
    /// θi nodes (uniform on 0–88°).
    #[arg(long, default_value_t = RglOptions::default().theta_i_count as u32, value_parser = clap::value_parser!(u32).range(2..=256))]
    pub theta_i: u32,
    /// Nodes per side of the NDF and VNDF tables.
    #[arg(long, default_value_t = RglOptions::default().vndf_res as u32, value_parser = clap::value_parser!(u32).range(2..=512))]
    pub vndf_res: u32,
    /// Nodes per side of the luminance and colour tables.
    #[arg(long, default_value_t = RglOptions::default().sample_res as u32, value_parser = clap::value_parser!(u32).range(2..=256))]
    pub sample_res: u32,
    /// How the table is read between its cells: nearest (the reference reader's cell, what
    /// `softpca render` and the path tracer use) or trilinear (smoother).
    #[arg(long, value_enum, default_value_t = super::render::InterpArg::Nearest)]
    pub interp: super::render::InterpArg,
    /// Also write a Mitsuba 3 scene beside the material: a sphere under an environment map
    /// (`--mitsuba-env`, else a constant white environment) with this material.
    #[arg(long, value_name = "SCENE.xml")]
    pub mitsuba_scene: Option<PathBuf>,
    /// Environment map (lat-long EXR) named in the scene file.
    #[arg(long, value_name = "ENV.exr", requires = "mitsuba_scene")]
    pub mitsuba_env: Option<PathBuf>,
}

impl RglArgs {
    /// The writer's options.
    pub fn options(&self) -> RglOptions {
        RglOptions {
            theta_i_count: self.theta_i as usize,
            vndf_res: self.vndf_res as usize,
            sample_res: self.sample_res as usize,
            colour: match self.colour {
                ColourArg::Spectral => RglColour::Spectral,
                ColourArg::Rgb => RglColour::Rgb,
            },
            interpolation: match self.interp {
                super::render::InterpArg::Nearest => brdf_core::table::Interpolation::Nearest,
                super::render::InterpArg::Trilinear => brdf_core::table::Interpolation::Trilinear,
            },
            ..RglOptions::default()
        }
    }
}

/// Export a MERL .binary table as an RGL measured material (`.bsdf`, Dupuy & Jakob 2018), the
/// format of Mitsuba 3's `measured` BSDF and pbrt-v4's `measured` material:
///
///   softpca export blue-acrylic.binary --rgl -o blue-acrylic.bsdf
///
///   softpca export edited.binary --rgl --colour rgb -o edited.bsdf --mitsuba-scene scene.xml
///
/// Render it in Mitsuba 3 with `<bsdf type="measured"><string name="filename"
/// value="blue-acrylic.bsdf"/></bsdf>` (a spectral variant for the default spectral file, an RGB
/// variant with --colour rgb), or in pbrt-v4 with `Material "measured" "string filename"
/// "blue-acrylic.bsdf"` (spectral files).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The MERL .binary file.
    pub file: PathBuf,
    /// Write the RGL measured format (the only export format; implied by an output ending in
    /// .bsdf).
    #[arg(long)]
    pub rgl: bool,
    /// Output .bsdf file (replaced atomically).
    #[arg(short, long, value_name = "OUT.bsdf")]
    pub output: PathBuf,
    /// Format options.
    #[command(flatten)]
    pub format: RglArgs,
}

/// Whether `path` names an RGL file (extension `.bsdf`, any case).
pub fn is_rgl_path(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bsdf"))
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    if !args.rgl && !is_rgl_path(&args.output) {
        bail!(
            "give --rgl (the RGL measured format, .bsdf) or an output ending in .bsdf; {} is neither",
            args.output.display()
        );
    }
    refuse_overwrite_input(&args.file, &args.output)?;
    let table = read_table(&args.file)?;
    let name = args
        .file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    write_exported(&table, &name, &args.output, &args.format)
}

/// Export `table` to `output` (and the scene file if asked), reporting what was written.
pub fn write_exported(
    table: &BrdfTable,
    name: &str,
    output: &Path,
    format: &RglArgs,
) -> Result<()> {
    let t0 = std::time::Instant::now();
    let brdf = export_rgl(
        table,
        &format.options(),
        &format!("softpca export of {name}"),
    );
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    write_rgl(output, &brdf).context("cannot write the RGL file")?;
    let bytes = std::fs::metadata(output).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "wrote {} ({} colour, {} θi × {}² VNDF × {}² nodes, {:.1} MB, built in {ms:.0} ms)",
        output.display(),
        match format.colour {
            ColourArg::Spectral => "spectral",
            ColourArg::Rgb => "RGB",
        },
        format.theta_i,
        format.vndf_res,
        format.sample_res,
        bytes as f64 / 1e6
    );
    if let Some(scene) = &format.mitsuba_scene {
        write_scene(scene, output, format.mitsuba_env.as_deref(), format.colour)?;
        eprintln!("wrote {}", scene.display());
    }
    Ok(())
}

/// A Mitsuba 3 scene: the unit sphere seen from +z (as `softpca render` shows it) under an
/// environment map, with the material.
fn write_scene(scene: &Path, material: &Path, env: Option<&Path>, colour: ColourArg) -> Result<()> {
    // Paths relative to the scene's folder when inside it, else absolute.
    let base = scene.parent().unwrap_or(Path::new(""));
    let rel = |p: &Path| -> String {
        let shown = match p.strip_prefix(base) {
            Ok(r) if !base.as_os_str().is_empty() => r.to_path_buf(),
            _ => std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf()),
        };
        shown
            .to_string_lossy()
            .replace('&', "&amp;")
            .replace('"', "&quot;")
            .replace('<', "&lt;")
    };
    let emitter = match env {
        // softpca's lat-long u is Mitsuba's turned by half a turn about the vertical axis.
        Some(e) => [
            "    <emitter type=\"envmap\">".to_string(),
            format!("        <string name=\"filename\" value=\"{}\"/>", rel(e)),
            "        <transform name=\"to_world\"><rotate y=\"1\" angle=\"180\"/></transform>"
                .into(),
            "    </emitter>".into(),
        ],
        None => [
            "    <emitter type=\"constant\">".to_string(),
            "        <rgb name=\"radiance\" value=\"1.0\"/>".into(),
            "    </emitter>".into(),
            String::new(),
        ],
    };
    let variant = match colour {
        ColourArg::Spectral => "scalar_spectral",
        ColourArg::Rgb => "scalar_rgb",
    };
    let name = scene
        .file_name()
        .map(|s| s.to_string_lossy())
        .unwrap_or_default();
    let mut lines = vec![
        format!("<!-- Render with: mitsuba -m {variant} {name} (or mi.load_file in Python). -->"),
        "<scene version=\"3.0.0\">".into(),
        "    <integrator type=\"path\"/>".into(),
        "    <sensor type=\"orthographic\">".into(),
        "        <transform name=\"to_world\">".into(),
        "            <lookat origin=\"0, 0, 5\" target=\"0, 0, 0\" up=\"0, 1, 0\"/>".into(),
        "        </transform>".into(),
        "        <sampler type=\"independent\"><integer name=\"sample_count\" value=\"256\"/></sampler>".into(),
        "        <film type=\"hdrfilm\">".into(),
        "            <integer name=\"width\" value=\"256\"/>".into(),
        "            <integer name=\"height\" value=\"256\"/>".into(),
        "            <rfilter type=\"box\"/>".into(),
        "        </film>".into(),
        "    </sensor>".into(),
    ];
    lines.extend(emitter.into_iter().filter(|l| !l.is_empty()));
    lines.extend([
        "    <shape type=\"sphere\">".to_string(),
        "        <bsdf type=\"measured\">".into(),
        format!(
            "            <string name=\"filename\" value=\"{}\"/>",
            rel(material)
        ),
        "        </bsdf>".into(),
        "    </shape>".into(),
        "</scene>".into(),
        String::new(),
    ]);
    let xml = lines.join("\n");
    brdf_core::io::write_atomic(scene, xml.as_bytes())
        .with_context(|| format!("cannot write {}", scene.display()))
}
