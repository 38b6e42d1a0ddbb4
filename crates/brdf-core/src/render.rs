//! CPU reference renderer: a unit sphere under directional lights, written as linear EXR and
//! tone-mapped sRGB PNG. The GPU preview reproduces exactly these conventions.
//!
//! # Conventions
//! - **World frame**: right-handed, `+x` to the right of the image, `+y` up, `+z` towards the
//!   viewer. The camera is orthographic, looks along `−z`, and frames the unit sphere centred at
//!   the origin exactly: pixel `(px, py)` of an `N×N` image (row `py = 0` at the top) has its
//!   centre at `x = (px + 0.5)/N·2 − 1`, `y = 1 − (py + 0.5)/N·2`. Pixels with `x² + y² < 1` see
//!   the sphere at normal `n = (x, y, √(1 − x² − y²))`; the others are background (0, masked).
//! - **View direction**: `wo_world = (0, 0, 1)` (towards the camera) for every pixel.
//! - **Lights**: directional, given by `(θ, φ)` in **degrees**: θ is the angle from the view
//!   axis `+z`, φ the azimuth from `+x` towards `+y`; the direction *towards* the light is
//!   `l = (sinθ·cosφ, sinθ·sinφ, cosθ)`. Each light has an RGB irradiance `E` (W/m² per unit
//!   area perpendicular to `l`); the default key light has `E = π`, so a white Lambertian
//!   surface facing it has radiance 1.
//! - **Shading frame**: `n` as local `z`, tangent `t = normalize(ŷ × n)` (or `x̂` where that
//!   degenerates, only at the poles), bitangent `b = n × t`; `wi_local = (l·t, l·b, l·n)`,
//!   `wo_local` likewise. Isotropic BRDFs do not depend on the choice of `t`.
//! - **Radiance** per pixel: `L = Σ_lights f(wi_local, wo_local) · max(cos θi, 0) · E`, linear,
//!   RGB in the table's channels; lights with `cos θi ≤ 0` contribute nothing.
//! - **Display** (PNG only): `v = L · 2^exposure_ev`, clamped to [0, 1], then the sRGB OETF
//!   (`12.92·v` below 0.0031308, else `1.055·v^(1/2.4) − 0.055`), 8 bits. The EXR holds `L`
//!   unscaled (no exposure), 32-bit float RGB.
//!
//! ```
//! use brdf_core::render::{render_table, RenderOptions};
//! use brdf_core::{table::BrdfTable, merl::Grid, table::Interpolation};
//! let t = BrdfTable::constant(Grid::COARSE, [0.2; 3], Some(0.0));
//! let img = render_table(&t, Interpolation::Nearest, &RenderOptions { size: 32, ..Default::default() });
//! assert_eq!(img.width, 32);
//! ```

use crate::table::{BrdfTable, Interpolation};
use glam::DVec3;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// A directional light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Angle from the view axis (+z), degrees.
    pub theta_deg: f64,
    /// Azimuth from +x towards +y, degrees.
    pub phi_deg: f64,
    /// RGB irradiance.
    pub irradiance: [f64; 3],
}

impl DirectionalLight {
    /// A white light of irradiance `e` from `(θ, φ)` in degrees.
    pub fn new(theta_deg: f64, phi_deg: f64, e: f64) -> DirectionalLight {
        DirectionalLight {
            theta_deg,
            phi_deg,
            irradiance: [e; 3],
        }
    }

    /// Unit world direction towards the light.
    pub fn direction_world(&self) -> DVec3 {
        let (st, ct) = self.theta_deg.to_radians().sin_cos();
        let (sp, cp) = self.phi_deg.to_radians().sin_cos();
        DVec3::new(st * cp, st * sp, ct)
    }
}

/// Default key light: θ = 35°, φ = 50° (upper right, towards the viewer), `E = π`.
pub const DEFAULT_KEY_LIGHT: DirectionalLight = DirectionalLight {
    theta_deg: 35.0,
    phi_deg: 50.0,
    irradiance: [std::f64::consts::PI; 3],
};

/// Irradiance of a fill light relative to the key light when not given.
pub const DEFAULT_FILL_RATIO: f64 = 0.25;

/// What to render.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    /// Image width and height in pixels.
    pub size: usize,
    /// The lights (key first, then optional fills).
    pub lights: Vec<DirectionalLight>,
    /// Exposure in stops applied before tone mapping (PNG only).
    pub exposure_ev: f64,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            size: 512,
            lights: vec![DEFAULT_KEY_LIGHT],
            exposure_ev: 0.0,
        }
    }
}

/// A linear RGB image with a coverage mask.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major linear RGB radiance.
    pub rgb: Vec<[f32; 3]>,
    /// Whether each pixel sees the sphere.
    pub mask: Vec<bool>,
    /// Exposure (stops) used for the PNG.
    pub exposure_ev: f64,
}

/// Why an image could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// File system error.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// PNG encoding error.
    #[error("{path}: PNG encoding failed: {source}")]
    Png {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: image::ImageError,
    },
    /// EXR encoding error.
    #[error("{path}: EXR encoding failed: {source}")]
    Exr {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: exr::error::Error,
    },
    /// Bad options.
    #[error("invalid render options: {0}")]
    Options(String),
}

/// The surface normal seen by pixel `(px, py)` of an `n×n` image, or `None` off the sphere.
#[inline]
pub fn pixel_normal(px: usize, py: usize, n: usize) -> Option<DVec3> {
    let x = (px as f64 + 0.5) / n as f64 * 2.0 - 1.0;
    let y = 1.0 - (py as f64 + 0.5) / n as f64 * 2.0;
    let r2 = x * x + y * y;
    if r2 >= 1.0 {
        return None;
    }
    Some(DVec3::new(x, y, (1.0 - r2).sqrt()))
}

/// The local shading frame `(t, b, n)` of a normal (see the module doc).
#[inline]
pub fn shading_frame(n: DVec3) -> (DVec3, DVec3, DVec3) {
    let t = DVec3::Y.cross(n).try_normalize().unwrap_or(DVec3::X);
    let b = n.cross(t);
    (t, b, n)
}

/// Render with any local-frame BRDF `f(wi_local, wo_local)` (RGB, 1/sr).
pub fn render_with(
    f: &(dyn Fn(DVec3, DVec3) -> [f32; 3] + Sync),
    options: &RenderOptions,
) -> LinearImage {
    let n = options.size.max(1);
    let lights: Vec<(DVec3, [f64; 3])> = options
        .lights
        .iter()
        .map(|l| (l.direction_world(), l.irradiance))
        .collect();
    let mut rgb = vec![[0.0f32; 3]; n * n];
    let mut mask = vec![false; n * n];
    rgb.par_chunks_mut(n)
        .zip(mask.par_chunks_mut(n))
        .enumerate()
        .for_each(|(py, (row, mrow))| {
            for px in 0..n {
                let Some(normal) = pixel_normal(px, py, n) else {
                    continue;
                };
                mrow[px] = true;
                let (t, b, nn) = shading_frame(normal);
                let to_local = |v: DVec3| DVec3::new(v.dot(t), v.dot(b), v.dot(nn));
                let wo_local = to_local(DVec3::Z);
                let mut acc = [0.0f64; 3];
                for (l, e) in &lights {
                    let wi_local = to_local(*l);
                    let cos_i = wi_local.z;
                    if cos_i <= 0.0 {
                        continue;
                    }
                    let fr = f(wi_local, wo_local);
                    for c in 0..3 {
                        acc[c] += fr[c] as f64 * cos_i * e[c];
                    }
                }
                row[px] = [acc[0] as f32, acc[1] as f32, acc[2] as f32];
            }
        });
    LinearImage {
        width: n,
        height: n,
        rgb,
        mask,
        exposure_ev: options.exposure_ev,
    }
}

/// Render a table (nearest or trilinear lookup).
pub fn render_table(
    table: &BrdfTable,
    interp: Interpolation,
    options: &RenderOptions,
) -> LinearImage {
    render_with(&|wi, wo| table.eval_with(wo, wi, interp), options)
}

/// The sRGB OETF of a linear value in [0, 1].
#[inline]
pub fn srgb_oetf(v: f64) -> f64 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

impl LinearImage {
    /// Tone-mapped 8-bit sRGB pixels (row-major RGB), exposure applied.
    pub fn to_srgb8(&self) -> Vec<u8> {
        let k = 2f64.powf(self.exposure_ev);
        let mut out = Vec::with_capacity(3 * self.rgb.len());
        for p in &self.rgb {
            for c in p {
                let v = if c.is_finite() { *c as f64 * k } else { 0.0 };
                out.push((srgb_oetf(v) * 255.0 + 0.5).floor() as u8);
            }
        }
        out
    }

    /// Write the tone-mapped sRGB PNG (atomically).
    pub fn write_png(&self, path: &Path) -> Result<(), RenderError> {
        let buf = image::RgbImage::from_raw(self.width as u32, self.height as u32, self.to_srgb8())
            .ok_or_else(|| RenderError::Options("image buffer size mismatch".into()))?;
        let mut bytes = std::io::Cursor::new(Vec::new());
        buf.write_to(&mut bytes, image::ImageFormat::Png)
            .map_err(|source| RenderError::Png {
                path: path.to_path_buf(),
                source,
            })?;
        write_bytes_atomic(path, bytes.get_ref())
    }

    /// Write the linear radiance as a 32-bit float RGB EXR (atomically).
    pub fn write_exr(&self, path: &Path) -> Result<(), RenderError> {
        use exr::prelude::*;
        let w = self.width;
        let img = Image::from_channels(
            (self.width, self.height),
            SpecificChannels::rgb(|p: Vec2<usize>| {
                let v = self.rgb[p.y() * w + p.x()];
                (v[0], v[1], v[2])
            }),
        );
        let mut bytes = std::io::Cursor::new(Vec::new());
        img.write()
            .to_buffered(&mut bytes)
            .map_err(|source| RenderError::Exr {
                path: path.to_path_buf(),
                source,
            })?;
        write_bytes_atomic(path, bytes.get_ref())
    }
}

fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    crate::io::persist_bytes(path, bytes).map_err(|source| RenderError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::merl::Grid;
    use std::f64::consts::PI;

    #[test]
    fn lambert_table_matches_analytic_shading() {
        let rho = [0.8f32, 0.5, 0.2];
        let f = rho.map(|r| r / std::f32::consts::PI);
        let t = BrdfTable::constant(Grid::COARSE, f, Some(0.0));
        let opts = RenderOptions {
            size: 96,
            lights: vec![
                DirectionalLight::new(40.0, 30.0, PI),
                DirectionalLight {
                    theta_deg: 70.0,
                    phi_deg: 200.0,
                    irradiance: [0.5, 1.0, 2.0],
                },
            ],
            exposure_ev: 0.0,
        };
        for interp in [Interpolation::Nearest, Interpolation::Trilinear] {
            let img = render_table(&t, interp, &opts);
            let mut covered = 0;
            for py in 0..96 {
                for px in 0..96 {
                    let i = py * 96 + px;
                    let Some(n) = pixel_normal(px, py, 96) else {
                        assert!(!img.mask[i]);
                        assert_eq!(img.rgb[i], [0.0; 3]);
                        continue;
                    };
                    assert!(img.mask[i]);
                    covered += 1;
                    for c in 0..3 {
                        let mut want = 0.0f64;
                        for l in &opts.lights {
                            let cos = n.dot(l.direction_world()).max(0.0);
                            want += rho[c] as f64 / PI * cos * l.irradiance[c];
                        }
                        let got = img.rgb[i][c] as f64;
                        assert!(
                            (got - want).abs() <= 1e-5 * want.max(1e-3),
                            "{interp:?} px {px},{py} c{c}: {got} vs {want}"
                        );
                    }
                }
            }
            // Area of the disc ≈ π/4 of the square.
            let frac = covered as f64 / (96.0 * 96.0);
            assert!((frac - PI / 4.0).abs() < 0.01, "{frac}");
        }
    }

    #[test]
    fn frame_is_orthonormal_and_view_is_local_normal_at_centre() {
        for n in [
            DVec3::Z,
            DVec3::new(0.6, 0.0, 0.8),
            DVec3::new(0.0, 1.0, 0.0),
        ] {
            let (t, b, nn) = shading_frame(n);
            assert!((t.length() - 1.0).abs() < 1e-12 && (b.length() - 1.0).abs() < 1e-12);
            assert!(t.dot(b).abs() < 1e-12 && t.dot(nn).abs() < 1e-12);
            assert!((t.cross(b) - nn).length() < 1e-12, "right-handed");
        }
        // Light straight from the viewer, at the centre pixel: cos θi ≈ 1.
        let l = DirectionalLight::new(0.0, 0.0, 1.0).direction_world();
        assert!((l - DVec3::Z).length() < 1e-12);
        // φ = 90° means +y (up in the image).
        let up = DirectionalLight::new(90.0, 90.0, 1.0).direction_world();
        assert!((up - DVec3::Y).length() < 1e-12);
    }

    #[test]
    fn writes_png_and_exr() {
        let dir = tempfile::tempdir().unwrap();
        let t = BrdfTable::constant(Grid::COARSE, [0.1, 0.2, 0.3], Some(0.0));
        let img = render_table(
            &t,
            Interpolation::Nearest,
            &RenderOptions {
                size: 40,
                ..Default::default()
            },
        );
        let png = dir.path().join("a.png");
        let exr_path = dir.path().join("a.exr");
        img.write_png(&png).unwrap();
        img.write_exr(&exr_path).unwrap();
        let back = image::open(&png).unwrap().to_rgb8();
        assert_eq!(back.dimensions(), (40, 40));
        assert_eq!(back.as_raw(), &img.to_srgb8());
        let e = image::open(&exr_path).unwrap().to_rgb32f();
        assert_eq!(e.dimensions(), (40, 40));
        for (a, b) in e.as_raw().chunks(3).zip(&img.rgb) {
            assert_eq!([a[0], a[1], a[2]], *b);
        }
        assert!(img.write_png(dir.path()).is_err());
    }

    #[test]
    fn srgb_oetf_values() {
        assert_eq!(srgb_oetf(0.0), 0.0);
        assert!((srgb_oetf(1.0) - 1.0).abs() < 1e-12);
        assert!((srgb_oetf(0.18) - 0.4613).abs() < 1e-3);
        assert_eq!(srgb_oetf(5.0), srgb_oetf(1.0));
    }
}
