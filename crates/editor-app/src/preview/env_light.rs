//! How the preview lights with an environment: the map is split into its compact bright sources
//! (the sun, lamps: texels far above the map's mean, reduced by median cut to a few directional
//! lights, exact for small sources) and the rest, capped at that level, which the shader
//! integrates against the table by jittered half-vector quadrature over a mip chain (smooth for
//! a glossy material, no blotches). Their sum is the whole map: no energy is added or lost.

use super::envmap::PreviewEnv;
use super::uniforms::DirectionalLight;
use brdf_core::envmap::EnvMap;
use std::f32::consts::PI;

/// Texels brighter than this multiple of the map's mean luminance (over the sphere) go to the
/// bright part.
pub const BRIGHT_FACTOR: f32 = 20.0;

/// Median-cut levels of the bright part: up to 2^3 = 8 lights.
pub const BRIGHT_LEVELS: u32 = 3;

/// An environment ready for the preview.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvLighting {
    /// The map without its bright excess (luminance capped at the threshold), for the
    /// quadrature and the background.
    pub smooth: EnvMap,
    /// The bright excess as directional lights (view space; irradiance at normal incidence).
    pub lights: Vec<DirectionalLight>,
    /// The luminance threshold used.
    pub threshold: f32,
}

fn luminance(c: [f32; 3]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Split `env` as described in the module docs.
pub fn split_environment(env: &EnvMap) -> EnvLighting {
    let (w, h) = (env.width, env.height);
    if w == 0 || h == 0 || env.rgb.len() != w * h {
        return EnvLighting {
            smooth: env.clone(),
            lights: Vec::new(),
            threshold: f32::INFINITY,
        };
    }
    let solid = |y: usize| {
        let theta = (y as f32 + 0.5) / h as f32 * PI;
        (2.0 * PI / w as f32) * (PI / h as f32) * theta.sin()
    };
    let (mut sum, mut area) = (0.0f64, 0.0f64);
    for y in 0..h {
        let sa = f64::from(solid(y));
        for x in 0..w {
            sum += f64::from(luminance(env.rgb[y * w + x])) * sa;
            area += sa;
        }
    }
    let threshold = BRIGHT_FACTOR * (sum / area.max(1e-12)) as f32;
    let mut smooth = env.clone();
    let mut bright = EnvMap {
        width: w,
        height: h,
        rgb: vec![[0.0; 3]; w * h],
    };
    let mut any = false;
    for (i, c) in env.rgb.iter().enumerate() {
        let l = luminance(*c);
        if l > threshold && threshold > 0.0 {
            let keep = threshold / l;
            smooth.rgb[i] = c.map(|v| v * keep);
            bright.rgb[i] = c.map(|v| v * (1.0 - keep));
            any = true;
        }
    }
    let lights = if any {
        bright.median_cut_lights(BRIGHT_LEVELS, 1.0)
    } else {
        Vec::new()
    };
    EnvLighting {
        smooth,
        lights: lights
            .into_iter()
            .filter(|l| l.irradiance_rgb.iter().any(|&v| v > 0.0))
            .collect(),
        threshold,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parts add up to the map: the smooth part's power plus the lights' irradiance is the
    /// map's power (per channel, solid-angle weighted), the sun becomes lights near its
    /// direction, and the smooth part is capped.
    #[test]
    fn split_conserves_power_and_extracts_the_sun() {
        let env = crate::preview::envmap::procedural_sky(128);
        let s = split_environment(&env);
        let (w, h) = (env.width, env.height);
        let power = |m: &EnvMap| {
            let mut p = [0.0f64; 3];
            for y in 0..h {
                let theta = (y as f64 + 0.5) / h as f64 * std::f64::consts::PI;
                let sa = (2.0 * std::f64::consts::PI / w as f64)
                    * (std::f64::consts::PI / h as f64)
                    * theta.sin();
                for x in 0..w {
                    for (pc, v) in p.iter_mut().zip(m.rgb[y * w + x]) {
                        *pc += f64::from(v) * sa;
                    }
                }
            }
            p
        };
        let (full, smooth) = (power(&env), power(&s.smooth));
        assert!(
            !s.lights.is_empty() && s.lights.len() <= 8,
            "{}",
            s.lights.len()
        );
        for c in 0..3 {
            let lights: f64 = s
                .lights
                .iter()
                .map(|l| f64::from(l.irradiance_rgb[c]))
                .sum();
            let total = smooth[c] + lights;
            assert!(
                (total - full[c]).abs() < 1e-3 * full[c],
                "channel {c}: {total} vs {full:?}"
            );
        }
        let sun = glam::Vec3::new(0.55, 0.6, 0.58).normalize();
        for l in &s.lights {
            let d = glam::Vec3::from(l.dir_view).normalize();
            assert!(d.dot(sun) > 0.99, "light {d:?} far from the sun");
        }
        let max_smooth = s
            .smooth
            .rgb
            .iter()
            .map(|c| luminance(*c))
            .fold(0.0, f32::max);
        assert!(
            max_smooth <= s.threshold * 1.0001,
            "{max_smooth} > {}",
            s.threshold
        );
        // A map without bright sources is left alone.
        let flat = EnvMap {
            width: 8,
            height: 4,
            rgb: vec![[0.5; 3]; 32],
        };
        let f = split_environment(&flat);
        assert!(f.lights.is_empty());
        assert_eq!(f.smooth, flat);
    }
}
