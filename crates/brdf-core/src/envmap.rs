//! HDR lat-long environment maps for the path tracer ([`crate::pathtrace`]): EXR load/save,
//! synthetic skies, nearest-texel radiance lookup and importance sampling proportional to
//! luminance over solid angle.
//!
//! # Convention
//! The world frame of [`crate::render`] (`+x` right, `+y` up, `+z` towards the viewer), and the
//! editor's lat-long mapping: texel `(x, y)` of a `w × h` map covers `u ∈ [x/w, (x+1)/w)`,
//! `v ∈ [y/h, (y+1)/h)`, with `φ = (u − ½)·2π`, `θ = v·π` and
//! `dir = (sin θ sin φ, cos θ, −sin θ cos φ)`; row 0 is straight up (`+y`), the image centre
//! looks along `−z` (away from the viewer).
//!
//! Radiance is piecewise constant per texel ([`EnvMap::radiance`]); [`EnvSampler`] draws a
//! texel with probability ∝ luminance × solid angle and a point uniform in `(u, v)` inside it,
//! so [`EnvSampler::pdf`] is exact: `P(texel)·w·h / (2π² sin θ)`.

use crate::sampling::LUMINANCE;
use glam::DVec3;
use std::f64::consts::{PI, TAU};
use std::path::{Path, PathBuf};

/// Largest environment accepted from a file (texels per side).
pub const MAX_ENV_SIDE: usize = 16384;

/// Why an environment map could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum EnvMapError {
    /// The EXR could not be read or decoded (or is empty or too large).
    #[error("{path}: cannot read the OpenEXR environment: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: crate::hdr_image::ExrReadError,
    },
    /// The EXR could not be encoded.
    #[error("{path}: cannot encode the OpenEXR environment: {source}")]
    Encode {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: exr::error::Error,
    },
    /// File system error while writing.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// A linear-RGB lat-long environment map (radiance, W/(m²·sr) per channel).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvMap {
    /// Width in texels (φ).
    pub width: usize,
    /// Height in texels (θ, row 0 = up).
    pub height: usize,
    /// Row-major linear RGB radiance.
    pub rgb: Vec<[f32; 3]>,
}

/// World direction of lat-long coordinates `(u, v) ∈ [0, 1]²`.
#[inline]
pub fn dir_of_uv(u: f64, v: f64) -> DVec3 {
    let phi = (u - 0.5) * TAU;
    let theta = v * PI;
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    DVec3::new(st * sp, ct, -st * cp)
}

/// Lat-long coordinates `(u, v)` of a unit world direction.
#[inline]
pub fn uv_of_dir(d: DVec3) -> (f64, f64) {
    let u = d.x.atan2(-d.z) / TAU + 0.5;
    let v = d.y.clamp(-1.0, 1.0).acos() / PI;
    (u, v)
}

#[inline]
fn luminance(c: [f32; 3]) -> f64 {
    LUMINANCE[0] * c[0] as f64 + LUMINANCE[1] * c[1] as f64 + LUMINANCE[2] * c[2] as f64
}

impl EnvMap {
    /// A constant environment of radiance `rgb`.
    pub fn constant(width: usize, height: usize, rgb: [f32; 3]) -> EnvMap {
        let (width, height) = (width.max(1), height.max(1));
        EnvMap {
            width,
            height,
            rgb: vec![rgb; width * height],
        }
    }

    /// A synthetic outdoor sky, `width × width/2`: a horizon-to-zenith gradient (white to blue),
    /// a dim ground and a sun disk of angular radius `sun_radius_deg` around `sun_dir` whose
    /// radiance is `sun_radiance` (the sun is where almost all the energy is: the case light
    /// sampling is for).
    pub fn synthetic_sky(
        width: usize,
        sun_dir: DVec3,
        sun_radius_deg: f64,
        sun_radiance: f32,
    ) -> EnvMap {
        let width = width.max(8);
        let height = width / 2;
        let sun = sun_dir.normalize_or(DVec3::Y);
        let sun_cos = sun_radius_deg.to_radians().cos();
        let mut rgb = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                let d = dir_of_uv(
                    (x as f64 + 0.5) / width as f64,
                    (y as f64 + 0.5) / height as f64,
                );
                let c = if d.dot(sun) >= sun_cos {
                    [sun_radiance, 0.95 * sun_radiance, 0.85 * sun_radiance]
                } else if d.y >= 0.0 {
                    let t = d.y.powf(0.6) as f32;
                    [0.95 - 0.7 * t, 0.95 - 0.5 * t, 1.0 - 0.1 * t]
                } else {
                    let t = (-d.y).sqrt() as f32;
                    [0.3 - 0.2 * t, 0.27 - 0.18 * t, 0.24 - 0.16 * t]
                };
                rgb.push(c);
            }
        }
        EnvMap { width, height, rgb }
    }

    /// A black environment holding one small disk (angular radius `radius_deg` around `dir`)
    /// scaled so that the irradiance it delivers to a surface facing it is exactly
    /// `irradiance` (summed over its texels: `Σ L·cos·dω`): the environment counterpart of a
    /// [`crate::render::DirectionalLight`], which it approaches as the radius shrinks.
    pub fn disk_light(width: usize, dir: DVec3, radius_deg: f64, irradiance: [f64; 3]) -> EnvMap {
        let width = width.max(8);
        let height = width / 2;
        let l = dir.normalize_or(DVec3::Y);
        let cos_r = radius_deg.to_radians().cos();
        let mut env = EnvMap::constant(width, height, [0.0; 3]);
        let mut e = 0.0f64;
        for y in 0..height {
            let sa = env.texel_solid_angle(y);
            for x in 0..width {
                let d = dir_of_uv(
                    (x as f64 + 0.5) / width as f64,
                    (y as f64 + 0.5) / height as f64,
                );
                let c = d.dot(l);
                if c >= cos_r {
                    env.rgb[y * width + x] = [1.0; 3];
                    e += c * sa;
                }
            }
        }
        if e > 0.0 {
            for p in env.rgb.iter_mut() {
                for (v, ir) in p.iter_mut().zip(irradiance) {
                    *v = (*v as f64 * ir / e) as f32;
                }
            }
        }
        env
    }

    /// Solid angle of a texel of row `y` (exact: `(2π/w)·(cos θ0 − cos θ1)`).
    pub fn texel_solid_angle(&self, y: usize) -> f64 {
        let t0 = y as f64 / self.height as f64 * PI;
        let t1 = (y + 1) as f64 / self.height as f64 * PI;
        TAU / self.width as f64 * (t0.cos() - t1.cos())
    }

    /// Radiance arriving from the world direction `dir` (nearest texel).
    #[inline]
    pub fn radiance(&self, dir: DVec3) -> [f32; 3] {
        let (u, v) = uv_of_dir(dir);
        self.rgb[self.texel_of(u, v)]
    }

    #[inline]
    fn texel_of(&self, u: f64, v: f64) -> usize {
        let x = ((u.rem_euclid(1.0) * self.width as f64) as usize).min(self.width - 1);
        let y = ((v * self.height as f64).max(0.0) as usize).min(self.height - 1);
        y * self.width + x
    }

    /// Read the first RGB(A) layer of an OpenEXR file ([`crate::hdr_image::read_rgb_exr`]:
    /// size-checked before allocation, negative and non-finite values become 0).
    pub fn load_exr(path: &Path) -> Result<EnvMap, EnvMapError> {
        EnvMap::load_exr_max_side(path, MAX_ENV_SIDE)
    }

    /// [`EnvMap::load_exr`] with a smaller bound on the side (a GPU's texture limit, say): a
    /// layer with a side above `max_side` (at most [`MAX_ENV_SIDE`]) is refused before any pixels
    /// are allocated.
    pub fn load_exr_max_side(path: &Path, max_side: usize) -> Result<EnvMap, EnvMapError> {
        let file = std::fs::File::open(path).map_err(|source| EnvMapError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let img = crate::hdr_image::read_rgb_exr(
            std::io::BufReader::new(file),
            max_side.min(MAX_ENV_SIDE),
            true,
        )
        .map_err(|source| EnvMapError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(EnvMap {
            width: img.width,
            height: img.height,
            rgb: img.rgb,
        })
    }

    /// Write as a 32-bit float RGB OpenEXR file, atomically.
    pub fn save_exr(&self, path: &Path) -> Result<(), EnvMapError> {
        let img = crate::hdr_image::RgbImage {
            width: self.width,
            height: self.height,
            rgb: self.rgb.clone(),
        };
        let mut bytes = std::io::Cursor::new(Vec::new());
        img.write_exr(&mut bytes)
            .map_err(|source| EnvMapError::Encode {
                path: path.to_path_buf(),
                source,
            })?;
        crate::io::persist_bytes(path, bytes.get_ref()).map_err(|source| EnvMapError::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// Importance sampling of an [`EnvMap`]: marginal CDF over rows, conditional CDF per row, on
/// luminance × texel solid angle; and, for multiple importance sampling, the same on the
/// *compensated* luminance `max(0, Y − Ȳ)` (Karlík et al. 2019, "MIS compensation": Ȳ is the
/// solid-angle mean of the map's luminance) — the environment technique then spends its
/// samples on what stands out of the mean (a sun), and leaves the smooth rest to the other
/// technique, whose density is positive there. The compensated density is zero on the dim
/// part of the sphere, so it is only for use inside a combination whose other technique covers
/// that part (never alone).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvSampler {
    width: usize,
    height: usize,
    full: EnvTables,
    compensated: EnvTables,
}

/// The CDFs of one environment density.
#[derive(Clone, Debug, PartialEq)]
struct EnvTables {
    /// Row CDF, `height + 1` values.
    marginal: Vec<f64>,
    /// Per row, column CDF, `width + 1` values.
    conditional: Vec<f64>,
    /// Whether the weights have any mass (else `sample` returns `None` and `pdf` is 0).
    has_energy: bool,
}

/// Which density of an [`EnvSampler`] to draw from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EnvDensity {
    /// ∝ luminance × solid angle (positive wherever the map is).
    Full,
    /// ∝ max(0, luminance − mean) × solid angle: MIS compensation (see [`EnvSampler`]); falls
    /// back to `Full` for a map without anything above its mean (a constant map).
    Compensated,
}

/// One sampled environment direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvSample {
    /// Unit world direction towards the environment.
    pub dir_world: DVec3,
    /// Radiance from that direction.
    pub radiance_rgb: [f32; 3],
    /// Density in solid angle (1/sr).
    pub pdf: f64,
}

fn cdf_f64(w: impl Iterator<Item = f64>, n: usize) -> (Vec<f64>, f64) {
    let mut c = Vec::with_capacity(n + 1);
    c.push(0.0);
    let mut acc = 0.0;
    for v in w {
        acc += v;
        c.push(acc);
    }
    if acc > 0.0 {
        for v in c.iter_mut() {
            *v /= acc;
        }
        if let Some(l) = c.last_mut() {
            *l = 1.0;
        }
    } else {
        for (i, v) in c.iter_mut().enumerate() {
            *v = i as f64 / n as f64;
        }
    }
    (c, acc)
}

#[inline]
fn find(cdf: &[f64], u: f64) -> usize {
    let n = cdf.len() - 1;
    cdf.partition_point(|&c| c <= u)
        .saturating_sub(1)
        .min(n - 1)
}

impl EnvTables {
    fn new(env: &EnvMap, weight: impl Fn(&[f32; 3]) -> f64) -> EnvTables {
        let (w, h) = (env.width, env.height);
        let mut conditional = Vec::with_capacity(h * (w + 1));
        let mut rows = Vec::with_capacity(h);
        for y in 0..h {
            let sa = env.texel_solid_angle(y);
            let row = &env.rgb[y * w..(y + 1) * w];
            let (c, total) = cdf_f64(row.iter().map(&weight), w);
            conditional.extend(c);
            rows.push(total * sa);
        }
        let (marginal, total) = cdf_f64(rows.into_iter(), h);
        EnvTables {
            marginal,
            conditional,
            has_energy: total > 0.0,
        }
    }
}

impl EnvSampler {
    /// Build the sampling tables of `env` (both densities).
    pub fn new(env: &EnvMap) -> EnvSampler {
        let (w, h) = (env.width, env.height);
        let full = EnvTables::new(env, |p| luminance(*p));
        // The solid-angle mean of the luminance.
        let mean = (0..h)
            .map(|y| {
                env.rgb[y * w..(y + 1) * w]
                    .iter()
                    .map(|p| luminance(*p))
                    .sum::<f64>()
                    * env.texel_solid_angle(y)
            })
            .sum::<f64>()
            / (4.0 * PI);
        let comp = EnvTables::new(env, |p| (luminance(*p) - mean).max(0.0));
        let compensated = if comp.has_energy { comp } else { full.clone() };
        EnvSampler {
            width: w,
            height: h,
            full,
            compensated,
        }
    }

    fn tables(&self, density: EnvDensity) -> &EnvTables {
        match density {
            EnvDensity::Full => &self.full,
            EnvDensity::Compensated => &self.compensated,
        }
    }

    /// Draw a direction from `u ∈ [0,1)²` (the full density).
    pub fn sample(&self, env: &EnvMap, u: [f64; 2]) -> Option<EnvSample> {
        self.sample_from(EnvDensity::Full, env, u)
    }

    /// Draw a direction from `u ∈ [0,1)²` with the chosen density.
    pub fn sample_from(&self, density: EnvDensity, env: &EnvMap, u: [f64; 2]) -> Option<EnvSample> {
        let t = self.tables(density);
        if !t.has_energy {
            return None;
        }
        let one = 1.0 - f64::EPSILON / 2.0;
        let (u0, u1) = (u[0].clamp(0.0, one), u[1].clamp(0.0, one));
        let y = find(&t.marginal, u0);
        let (m0, m1) = (t.marginal[y], t.marginal[y + 1]);
        let rv = ((u0 - m0) / (m1 - m0)).clamp(0.0, one);
        let row = &t.conditional[y * (self.width + 1)..(y + 1) * (self.width + 1)];
        let x = find(row, u1);
        let (c0, c1) = (row[x], row[x + 1]);
        let ru = ((u1 - c0) / (c1 - c0)).clamp(0.0, one);
        let uu = (x as f64 + ru) / self.width as f64;
        let vv = (y as f64 + rv) / self.height as f64;
        let dir = dir_of_uv(uu, vv);
        let st = (vv * PI).sin();
        if st <= 0.0 {
            return None;
        }
        let p_uv = (m1 - m0) * (c1 - c0) * (self.width * self.height) as f64;
        Some(EnvSample {
            dir_world: dir,
            radiance_rgb: env.rgb[y * self.width + x],
            pdf: p_uv / (2.0 * PI * PI * st),
        })
    }

    /// The density (1/sr) with which [`EnvSampler::sample`] draws the unit world direction `dir`.
    pub fn pdf(&self, dir: DVec3) -> f64 {
        self.pdf_of(EnvDensity::Full, dir)
    }

    /// The density (1/sr) with which [`EnvSampler::sample_from`] draws `dir` with `density`.
    pub fn pdf_of(&self, density: EnvDensity, dir: DVec3) -> f64 {
        let (u, v) = uv_of_dir(dir);
        self.pdf_uv(self.tables(density), u, v)
    }

    /// `(env.radiance(dir), self.pdf_of(density, dir))` with one direction-to-texel conversion
    /// (a BRDF sample in MIS needs both). `env` must be the map the sampler was built from.
    #[inline]
    pub fn radiance_and_pdf(
        &self,
        density: EnvDensity,
        env: &EnvMap,
        dir: DVec3,
    ) -> ([f32; 3], f64) {
        let (u, v) = uv_of_dir(dir);
        (
            env.rgb[env.texel_of(u, v)],
            self.pdf_uv(self.tables(density), u, v),
        )
    }

    #[inline]
    fn pdf_uv(&self, t: &EnvTables, u: f64, v: f64) -> f64 {
        if !t.has_energy {
            return 0.0;
        }
        let x = ((u.rem_euclid(1.0) * self.width as f64) as usize).min(self.width - 1);
        let y = ((v * self.height as f64).max(0.0) as usize).min(self.height - 1);
        let st = (v * PI).sin();
        if st <= 0.0 {
            return 0.0;
        }
        let row = y * (self.width + 1) + x;
        let p = (t.marginal[y + 1] - t.marginal[y]) * (t.conditional[row + 1] - t.conditional[row]);
        p * (self.width * self.height) as f64 / (2.0 * PI * PI * st)
    }

    /// Bytes held by the tables.
    pub fn memory_bytes(&self) -> usize {
        [&self.full, &self.compensated]
            .iter()
            .map(|t| (t.marginal.len() + t.conditional.len()) * 8)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::sampling::chi2::{Chi2Options, chi2_test};
    use crate::sampling::rng::SplitMix64;

    #[test]
    fn uv_round_trip_and_solid_angles() {
        let mut r = SplitMix64::new(1);
        for _ in 0..1000 {
            let (u, v) = (r.next_f64(), 0.01 + 0.98 * r.next_f64());
            let (u2, v2) = uv_of_dir(dir_of_uv(u, v));
            assert!((u - u2).abs() < 1e-9 && (v - v2).abs() < 1e-9);
        }
        assert!((dir_of_uv(0.5, 0.5) - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
        let env = EnvMap::constant(64, 32, [1.0; 3]);
        let total: f64 = (0..32).map(|y| env.texel_solid_angle(y) * 64.0).sum();
        assert!((total - 4.0 * PI).abs() < 1e-9);
    }

    #[test]
    fn disk_light_delivers_its_irradiance() {
        let l = DVec3::new(0.3, 0.5, 0.8).normalize();
        let env = EnvMap::disk_light(1024, l, 1.0, [std::f64::consts::PI; 3]);
        let mut e = 0.0;
        for y in 0..env.height {
            for x in 0..env.width {
                let d = dir_of_uv(
                    (x as f64 + 0.5) / env.width as f64,
                    (y as f64 + 0.5) / env.height as f64,
                );
                e += env.rgb[y * env.width + x][0] as f64
                    * d.dot(l).max(0.0)
                    * env.texel_solid_angle(y);
            }
        }
        assert!((e - PI).abs() < 1e-4, "{e}");
    }

    #[test]
    fn env_sampler_passes_chi2_and_matches_radiance() {
        let env = EnvMap::synthetic_sky(256, DVec3::new(0.4, 0.7, 0.5), 3.0, 500.0);
        let s = EnvSampler::new(&env);
        let mut r = SplitMix64::new(2);
        for _ in 0..1000 {
            let x = s.sample(&env, r.next_2d()).unwrap();
            assert!((s.pdf(x.dir_world) - x.pdf).abs() <= 1e-9 * x.pdf);
            assert_eq!(env.radiance(x.dir_world), x.radiance_rgb);
        }
        // χ² on the sphere: map world y (up) to the test's z, twice (upper and lower halves).
        for sign in [1.0, -1.0] {
            let to_test = |d: DVec3| DVec3::new(d.x, d.z, sign * d.y);
            let from_test = |t: DVec3| DVec3::new(t.x, sign * t.z, t.y);
            let r = chi2_test(
                &|u| s.sample(&env, u).map(|x| to_test(x.dir_world)),
                &|t| s.pdf(from_test(t)),
                &Chi2Options {
                    samples: 400_000,
                    ..Default::default()
                },
            );
            // Samples of the other hemisphere count as rejected: the test's total is 1 over
            // both calls.
            assert!(r.p_value > 0.005, "{r:?}");
        }
        // Integral of L·pdf-weighted estimator = ∫ L dω (luminance) within 1 %.
        let exact: f64 = (0..env.height)
            .map(|y| {
                (0..env.width)
                    .map(|x| luminance(env.rgb[y * env.width + x]))
                    .sum::<f64>()
                    * env.texel_solid_angle(y)
            })
            .sum();
        let n = 200_000;
        let mut est = 0.0;
        for _ in 0..n {
            let x = s.sample(&env, r.next_2d()).unwrap();
            est += luminance(x.radiance_rgb) / x.pdf / n as f64;
        }
        assert!((est - exact).abs() < 0.01 * exact, "{est} vs {exact}");
        // The compensated density: χ² against its pdf, and zero exactly on the texels at or
        // below the mean luminance (the ground, the sky away from the horizon).
        let mean = exact / (4.0 * PI);
        let c = EnvDensity::Compensated;
        for _ in 0..1000 {
            let x = s.sample_from(c, &env, r.next_2d()).unwrap();
            assert!((s.pdf_of(c, x.dir_world) - x.pdf).abs() <= 1e-9 * x.pdf);
            assert!(luminance(x.radiance_rgb) > mean);
        }
        let ground = dir_of_uv(0.1, 0.9);
        assert!(luminance(env.radiance(ground)) < mean);
        assert_eq!(s.pdf_of(c, ground), 0.0);
        assert!(s.pdf(ground) > 0.0);
        for sign in [1.0, -1.0] {
            let to_test = |d: DVec3| DVec3::new(d.x, d.z, sign * d.y);
            let from_test = |t: DVec3| DVec3::new(t.x, sign * t.z, t.y);
            let r = chi2_test(
                &|u| s.sample_from(c, &env, u).map(|x| to_test(x.dir_world)),
                &|t| s.pdf_of(c, from_test(t)),
                &Chi2Options {
                    samples: 200_000,
                    ..Default::default()
                },
            );
            assert!(r.p_value > 0.005, "{r:?}");
        }
        // A constant map has nothing above its mean: the compensated density is the full one.
        let flat = EnvMap::constant(16, 8, [1.0; 3]);
        let fs = EnvSampler::new(&flat);
        let d = DVec3::new(0.3, 0.4, 0.5).normalize();
        assert_eq!(fs.pdf_of(c, d), fs.pdf(d));
    }

    #[test]
    fn exr_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sky.exr");
        let env = EnvMap::synthetic_sky(64, DVec3::Y, 5.0, 100.0);
        env.save_exr(&p).unwrap();
        assert_eq!(EnvMap::load_exr(&p).unwrap(), env);
        assert!(EnvMap::load_exr(&dir.path().join("missing.exr")).is_err());
    }
}
