//! The preview's side of an HDR lat-long environment ([`brdf_core::envmap::EnvMap`]): the
//! procedural default (sky gradient, ground, sun), loading within the GPU's texture limit, the
//! bilinear lookup and backdrop the shader draws, and a median-cut reduction to a few directional
//! lights that the sphere shader sums (Debevec 2005), so an environment costs a fixed number of
//! table lookups per pixel.
//!
//! Convention (shared with `sphere.wgsl` and [`brdf_core::envmap::dir_of_uv`]): view space, y up,
//! viewer on +z; texel (x, y) of a `w × h` map covers `u = (x + ½)/w`, `v = (y + ½)/h`,
//! direction `φ = (u − ½)·2π`, `θ = v·π`, `dir = (sin θ sin φ, cos θ, −sin θ cos φ)`.

use anyhow::Context as _;
use brdf_core::envmap::{EnvMap, dir_of_uv, uv_of_dir};
use std::f32::consts::PI;
use std::path::Path;

use super::uniforms::DirectionalLight;

/// Largest environment side the preview accepts from a file (texels): the 2-D texture limit of
/// wgpu's default device limits; a larger layer is refused before any pixels are allocated.
pub const GPU_MAX_ENV_SIDE: usize = 8192;

/// Direction of lat-long coordinates as the shader's `vec3<f32>`.
fn dir_f32(u: f64, v: f64) -> [f32; 3] {
    dir_of_uv(u, v).as_vec3().to_array()
}

/// The project's default environment: a blue-to-white sky, a dim warm ground and a sun (3°
/// radius) up and to the front-right of the viewer. `width` ≥ 8, `height = width / 2`.
pub fn procedural_sky(width: usize) -> EnvMap {
    let width = width.max(8);
    let height = width / 2;
    let sun = normalize([0.55, 0.6, 0.58]);
    let sun_cos = (3.0f32).to_radians().cos();
    let mut rgb = Vec::with_capacity(width * height);
    for y in 0..height {
        for x in 0..width {
            let d = dir_f32(
                (x as f64 + 0.5) / width as f64,
                (y as f64 + 0.5) / height as f64,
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

/// Read the first RGB(A) layer of an OpenEXR file ([`EnvMap::load_exr_max_side`], which the fuzz
/// target `envmap_exr` exercises through the same reader), at most [`GPU_MAX_ENV_SIDE`] a side.
pub fn load_exr(path: &Path) -> anyhow::Result<EnvMap> {
    EnvMap::load_exr_max_side(path, GPU_MAX_ENV_SIDE)
        .with_context(|| format!("{}: cannot load the environment map", path.display()))
}

/// What the preview reads of an environment map.
pub trait PreviewEnv {
    /// Radiance towards `dir` (unit, y up), bilinear between texel centres, wrapping in φ and
    /// clamped at the poles: what the preview's sampler reads at mip level 0.
    fn radiance_bilinear(&self, dir: [f32; 3]) -> [f32; 3];
    /// What the preview shows behind the sphere at `ndc` (x right, y up, −1…1 over the view): a
    /// narrow perspective look into the map, as `fs_display` in `sphere.wgsl` draws it.
    fn backdrop(&self, ndc: [f32; 2]) -> [f32; 3];
    /// RGBA f32 texels for the GPU (alpha 1).
    fn to_rgba(&self) -> Vec<f32>;
    /// Reduce the map to `2^levels` directional lights by median cut on energy (luminance × solid
    /// angle). Each light carries the summed irradiance `Σ L·dω` of its region in the
    /// energy-weighted mean direction; `scale` multiplies all of them.
    fn median_cut_lights(&self, levels: u32, scale: f32) -> Vec<DirectionalLight>;
    /// Total irradiance `∫ L dω` over the whole sphere (median cut preserves it).
    fn total_power(&self) -> [f64; 3];
}

impl PreviewEnv for EnvMap {
    fn radiance_bilinear(&self, dir: [f32; 3]) -> [f32; 3] {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 || self.rgb.len() != w * h {
            return [0.0; 3];
        }
        let (u, v) = uv_of_dir(glam::Vec3::from(dir).as_dvec3());
        let (u, v) = (u as f32, v as f32);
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

    fn backdrop(&self, ndc: [f32; 2]) -> [f32; 3] {
        let d = glam::Vec3::new(ndc[0] * 0.5, ndc[1] * 0.5, -1.0).normalize();
        self.radiance_bilinear([d.x, d.y, d.z])
    }

    fn to_rgba(&self) -> Vec<f32> {
        self.rgb
            .iter()
            .flat_map(|c| [c[0], c[1], c[2], 1.0])
            .collect()
    }

    fn median_cut_lights(&self, levels: u32, scale: f32) -> Vec<DirectionalLight> {
        let w = self.width;
        let h = self.height;
        if w == 0 || h == 0 || self.rgb.len() != w * h {
            return Vec::new();
        }
        // Energy per texel, and a summed-area table for O(1) region sums.
        let energy: Vec<f64> = (0..h)
            .flat_map(|y| {
                let sa = self.texel_solid_angle(y);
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
                let sa = self.texel_solid_angle(y);
                for x in x0..x1 {
                    let c = self.rgb[y * w + x];
                    for k in 0..3 {
                        irr[k] += c[k] as f64 * sa;
                    }
                    let e = energy[y * w + x].max(1e-12);
                    let d = dir_f32((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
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

    fn total_power(&self) -> [f64; 3] {
        let mut s = [0.0f64; 3];
        for y in 0..self.height {
            let sa = self.texel_solid_angle(y);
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
    fn the_preview_reads_the_convention_of_the_shader() {
        // u = ½ looks down −z (behind the sphere, away from the viewer), v = 0 is up.
        assert!((dir_f32(0.5, 0.5)[2] + 1.0).abs() < 1e-6);
        assert!((dir_f32(0.3, 0.0)[1] - 1.0).abs() < 1e-6);
        // The bilinear lookup at a texel centre reads that texel.
        let env = procedural_sky(64);
        for (x, y) in [(3usize, 2usize), (40, 20), (63, 31)] {
            let d = dir_f32((x as f64 + 0.5) / 64.0, (y as f64 + 0.5) / 32.0);
            let got = env.radiance_bilinear(d);
            let want = env.rgb[y * 64 + x];
            for k in 0..3 {
                assert!(
                    (got[k] - want[k]).abs() <= 1e-3 * want[k].max(1.0),
                    "{x},{y}: {got:?} vs {want:?}"
                );
            }
        }
    }

    #[test]
    fn median_cut_preserves_power_and_finds_the_sun() {
        let env = procedural_sky(128);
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
        let env = procedural_sky(32);
        env.save_exr(&p).expect("save");
        let back = load_exr(&p).expect("load");
        assert_eq!((back.width, back.height), (32, 16));
        for (a, b) in env.rgb.iter().zip(&back.rgb) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() <= 1e-6 * a[k].abs().max(1.0));
            }
        }
        let bad = dir.path().join("bad.exr");
        std::fs::write(&bad, b"not an exr").expect("write");
        let err = load_exr(&bad).expect_err("must fail");
        assert!(err.to_string().contains("bad.exr"), "{err}");
    }
}
