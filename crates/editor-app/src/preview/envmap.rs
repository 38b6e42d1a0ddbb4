//! HDR lat-long environment maps: a procedural default (sky gradient, ground, sun), EXR load/save
//! through the `exr` crate, and a median-cut reduction to a few directional lights that the sphere
//! shader sums (Debevec 2005), so an environment costs a fixed number of table lookups per pixel.
//!
//! Convention (shared with `sphere.wgsl`): view space, y up, viewer on +z; texel (x, y) of a
//! `w × h` map covers `u = (x + ½)/w`, `v = (y + ½)/h`, direction
//! `φ = (u − ½)·2π`, `θ = v·π`, `dir = (sin θ sin φ, cos θ, −sin θ cos φ)`.

use anyhow::Context as _;
use std::f32::consts::PI;
use std::path::Path;

use super::uniforms::DirectionalLight;

/// Largest environment accepted from a file (texels per side), bounding allocations.
pub const MAX_ENV_SIDE: usize = 8192;

/// A linear-RGB lat-long environment map.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvMap {
    /// Width in texels (φ).
    pub width: usize,
    /// Height in texels (θ, row 0 = up).
    pub height: usize,
    /// Row-major linear RGB radiance.
    pub rgb: Vec<[f32; 3]>,
}

/// Direction of a lat-long position (u, v in [0, 1]).
pub fn dir_of_uv(u: f32, v: f32) -> [f32; 3] {
    let phi = (u - 0.5) * 2.0 * PI;
    let theta = v * PI;
    [
        theta.sin() * phi.sin(),
        theta.cos(),
        -theta.sin() * phi.cos(),
    ]
}

/// Lat-long position (u, v) of a unit direction.
pub fn uv_of_dir(d: [f32; 3]) -> (f32, f32) {
    let u = d[0].atan2(-d[2]) / (2.0 * PI) + 0.5;
    let v = d[1].clamp(-1.0, 1.0).acos() / PI;
    (u, v)
}

impl EnvMap {
    /// The project's default environment: a blue-to-white sky, a dim warm ground and a sun
    /// (3° radius) up and to the front-right of the viewer. `width` ≥ 8, `height = width / 2`.
    pub fn procedural_sky(width: usize) -> EnvMap {
        let width = width.max(8);
        let height = width / 2;
        let sun = normalize([0.55, 0.6, 0.58]);
        let sun_cos = (3.0f32).to_radians().cos();
        let mut rgb = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                let d = dir_of_uv(
                    (x as f32 + 0.5) / width as f32,
                    (y as f32 + 0.5) / height as f32,
                );
                let up = d[1];
                let mut c = if up >= 0.0 {
                    let t = up.powf(0.6);
                    lerp3([0.95, 0.95, 1.0], [0.25, 0.45, 0.9], t)
                } else {
                    let t = (-up).powf(0.5);
                    lerp3([0.35, 0.32, 0.28], [0.12, 0.1, 0.08], t)
                };
                if dot(d, sun) >= sun_cos {
                    c = [400.0, 380.0, 340.0];
                }
                rgb.push(c);
            }
        }
        EnvMap { width, height, rgb }
    }

    /// Read the first RGB(A) layer of an OpenEXR file (through
    /// [`brdf_core::hdr_image::read_rgb_exr`], which the fuzz target `envmap_exr` exercises). A
    /// layer with a side above [`MAX_ENV_SIDE`] is refused before any pixels are allocated.
    pub fn load_exr(path: &Path) -> anyhow::Result<EnvMap> {
        let file = std::fs::File::open(path)
            .with_context(|| format!("{}: cannot open", path.display()))?;
        let img =
            brdf_core::hdr_image::read_rgb_exr(std::io::BufReader::new(file), MAX_ENV_SIDE, true)
                .with_context(|| format!("{}: cannot load the environment map", path.display()))?;
        Ok(EnvMap {
            width: img.width,
            height: img.height,
            rgb: img.rgb,
        })
    }

    /// Write as an RGB OpenEXR file (32-bit float), atomically (temp file + rename).
    pub fn save_exr(&self, path: &Path) -> anyhow::Result<()> {
        crate::export::write_exr_rgb(path, self.width, self.height, |x, y| {
            self.rgb[y * self.width + x]
        })
    }

    /// Radiance towards `dir` (unit, y up), bilinear between texel centres, wrapping in φ and
    /// clamped at the poles: what the preview's sampler reads at mip level 0.
    pub fn radiance_bilinear(&self, dir: [f32; 3]) -> [f32; 3] {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 || self.rgb.len() != w * h {
            return [0.0; 3];
        }
        let (u, v) = uv_of_dir(dir);
        let x = u * w as f32 - 0.5;
        let y = (v * h as f32 - 0.5).clamp(0.0, (h - 1) as f32);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let col = |i: f32| (i as i64).rem_euclid(w as i64) as usize;
        let (c0, c1) = (col(x0), col(x0 + 1.0));
        let r0 = y0 as usize;
        let r1 = (r0 + 1).min(h - 1);
        let t = |r: usize, c: usize| self.rgb[r * w + c];
        let mut out = [0.0; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let top = t(r0, c0)[k] * (1.0 - fx) + t(r0, c1)[k] * fx;
            let bottom = t(r1, c0)[k] * (1.0 - fx) + t(r1, c1)[k] * fx;
            *o = top * (1.0 - fy) + bottom * fy;
        }
        out
    }

    /// What the preview shows behind the sphere at `ndc` (x right, y up, −1…1 over the view): a
    /// narrow perspective look into the map, as `fs_display` in `sphere.wgsl` draws it.
    pub fn backdrop(&self, ndc: [f32; 2]) -> [f32; 3] {
        let d = glam::Vec3::new(ndc[0] * 0.5, ndc[1] * 0.5, -1.0).normalize();
        self.radiance_bilinear([d.x, d.y, d.z])
    }

    /// RGBA f32 texels for the GPU (alpha 1).
    pub fn to_rgba(&self) -> Vec<f32> {
        self.rgb
            .iter()
            .flat_map(|c| [c[0], c[1], c[2], 1.0])
            .collect()
    }

    fn texel_solid_angle(&self, y: usize) -> f32 {
        let theta = (y as f32 + 0.5) / self.height as f32 * PI;
        (2.0 * PI / self.width as f32) * (PI / self.height as f32) * theta.sin()
    }

    /// Reduce the map to `2^levels` directional lights by median cut on energy
    /// (luminance × solid angle). Each light carries the summed irradiance `Σ L·dω` of its region
    /// in the energy-weighted mean direction; `scale` multiplies all of them.
    pub fn median_cut_lights(&self, levels: u32, scale: f32) -> Vec<DirectionalLight> {
        let w = self.width;
        let h = self.height;
        if w == 0 || h == 0 || self.rgb.len() != w * h {
            return Vec::new();
        }
        // Energy per texel, and a summed-area table for O(1) region sums.
        let energy: Vec<f64> = (0..h)
            .flat_map(|y| {
                let sa = self.texel_solid_angle(y) as f64;
                (0..w).map(move |x| (y, x, sa))
            })
            .map(|(y, x, sa)| luminance(self.rgb[y * w + x]) as f64 * sa)
            .collect();
        let mut regions = vec![(0usize, 0usize, w, h)];
        for _ in 0..levels {
            let mut next = Vec::with_capacity(regions.len() * 2);
            for (x0, y0, x1, y1) in regions {
                // Split the longer side (width weighted by sin θ at the region's middle).
                let mid_theta = ((y0 + y1) as f32 * 0.5 / h as f32 * PI).sin().max(0.05);
                let wide = (x1 - x0) as f32 * mid_theta >= (y1 - y0) as f32;
                if wide && x1 - x0 >= 2 {
                    let total: f64 = (y0..y1)
                        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                        .map(|(x, y)| energy[y * w + x])
                        .sum();
                    let mut acc = 0.0;
                    let mut cut = x0 + 1;
                    for x in x0..x1 - 1 {
                        acc += (y0..y1).map(|y| energy[y * w + x]).sum::<f64>();
                        cut = x + 1;
                        if acc >= total * 0.5 {
                            break;
                        }
                    }
                    next.push((x0, y0, cut, y1));
                    next.push((cut, y0, x1, y1));
                } else if y1 - y0 >= 2 {
                    let total: f64 = (y0..y1)
                        .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                        .map(|(x, y)| energy[y * w + x])
                        .sum();
                    let mut acc = 0.0;
                    let mut cut = y0 + 1;
                    for y in y0..y1 - 1 {
                        acc += (x0..x1).map(|x| energy[y * w + x]).sum::<f64>();
                        cut = y + 1;
                        if acc >= total * 0.5 {
                            break;
                        }
                    }
                    next.push((x0, y0, x1, cut));
                    next.push((x0, cut, x1, y1));
                } else {
                    next.push((x0, y0, x1, y1));
                }
            }
            regions = next;
        }
        let mut lights = Vec::with_capacity(regions.len());
        for (x0, y0, x1, y1) in regions {
            let mut irr = [0.0f64; 3];
            let mut dir = [0.0f64; 3];
            for y in y0..y1 {
                let sa = self.texel_solid_angle(y) as f64;
                for x in x0..x1 {
                    let c = self.rgb[y * w + x];
                    for k in 0..3 {
                        irr[k] += c[k] as f64 * sa;
                    }
                    let e = energy[y * w + x].max(1e-12);
                    let d = dir_of_uv((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                    for k in 0..3 {
                        dir[k] += d[k] as f64 * e;
                    }
                }
            }
            let d = normalize([dir[0] as f32, dir[1] as f32, dir[2] as f32]);
            lights.push(DirectionalLight {
                dir_view: d,
                irradiance_rgb: [
                    irr[0] as f32 * scale,
                    irr[1] as f32 * scale,
                    irr[2] as f32 * scale,
                ],
            });
        }
        lights
    }

    /// Total irradiance `∫ L dω` over the whole sphere (for tests: median cut preserves it).
    pub fn total_power(&self) -> [f64; 3] {
        let mut s = [0.0f64; 3];
        for y in 0..self.height {
            let sa = self.texel_solid_angle(y) as f64;
            for x in 0..self.width {
                let c = self.rgb[y * self.width + x];
                for k in 0..3 {
                    s[k] += c[k] as f64 * sa;
                }
            }
        }
        s
    }
}

fn luminance(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalize(a: [f32; 3]) -> [f32; 3] {
    let l = dot(a, a).sqrt();
    if l > 0.0 {
        [a[0] / l, a[1] / l, a[2] / l]
    } else {
        [0.0, 0.0, 1.0]
    }
}

fn lerp3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uv_direction_round_trip() {
        for &(u, v) in &[(0.1f32, 0.2f32), (0.5, 0.5), (0.9, 0.8), (0.3, 0.05)] {
            let d = dir_of_uv(u, v);
            let (u2, v2) = uv_of_dir(d);
            assert!(
                (u - u2).abs() < 1e-5 && (v - v2).abs() < 1e-5,
                "{u},{v} -> {u2},{v2}"
            );
        }
        // u = ½ looks down −z (behind the sphere, away from the viewer), v = 0 is up.
        let d = dir_of_uv(0.5, 0.5);
        assert!((d[2] + 1.0).abs() < 1e-6);
        assert!((dir_of_uv(0.3, 0.0)[1] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn median_cut_preserves_power_and_finds_the_sun() {
        let env = EnvMap::procedural_sky(128);
        let total = env.total_power();
        let lights = env.median_cut_lights(4, 1.0);
        assert_eq!(lights.len(), 16);
        for (k, t) in total.iter().enumerate() {
            let s: f64 = lights.iter().map(|l| l.irradiance_rgb[k] as f64).sum();
            assert!((s - t).abs() < 1e-3 * t, "channel {k}: {s} vs {t}");
        }
        // The brightest light points at the sun.
        let sun = normalize([0.55, 0.6, 0.58]);
        let brightest = lights
            .iter()
            .max_by(|a, b| a.irradiance_rgb[1].total_cmp(&b.irradiance_rgb[1]))
            .expect("lights");
        assert!(
            dot(brightest.dir_view, sun) > 0.98,
            "{:?}",
            brightest.dir_view
        );
    }

    #[test]
    fn exr_round_trip() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("env.exr");
        let env = EnvMap::procedural_sky(32);
        env.save_exr(&p).expect("save");
        let back = EnvMap::load_exr(&p).expect("load");
        assert_eq!((back.width, back.height), (32, 16));
        for (a, b) in env.rgb.iter().zip(&back.rgb) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() <= 1e-6 * a[k].abs().max(1.0));
            }
        }
        let bad = dir.path().join("bad.exr");
        std::fs::write(&bad, b"not an exr").expect("write");
        let err = EnvMap::load_exr(&bad).expect_err("must fail");
        assert!(err.to_string().contains("bad.exr"), "{err}");
    }
}
