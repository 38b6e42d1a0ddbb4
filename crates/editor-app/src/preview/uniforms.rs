//! The `#[repr(C)]` mirrors of the WGSL structs in `sphere.wgsl` ([`GpuLight`],
//! [`SphereUniforms`], checked against naga's layout in the tests), the shading parameters the
//! app builds them from ([`ShadeParams`]), the sampling constants the shader shares, and the
//! half-float conversion of the environment texture.

use crate::backend::BasisEvaluation;
use brdf_core::merl::Grid;
use bytemuck::{Pod, Zeroable};
use softpca::BasisKind;

/// Lights the shader can take (key + fill + environment lights). Mirrors `MAX_LIGHTS` in WGSL.
pub const MAX_LIGHTS: usize = 32;

/// Environment rings (θh strata) per batch.
pub const ENV_RINGS: u32 = 4;
/// Environment samples (φh strata) per ring per batch.
pub const ENV_PHIS: u32 = 8;
/// Batches of `ENV_RINGS × ENV_PHIS` samples that make a converged environment-lit image
/// (1,024 samples per pixel). Without the environment one batch is exact.
pub const ENV_BATCHES: u32 = 32;

/// f32 → IEEE half (round to nearest; clamped to ±65504, NaN to 0, tiny values to 0).
pub fn f32_to_f16(x: f32) -> u16 {
    let x = if x.is_nan() {
        0.0
    } else {
        x.clamp(-65504.0, 65504.0)
    };
    let bits = x.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    let exp = ((bits >> 23) & 0xff) as i32 - 127 + 15;
    let mant = bits & 0x7f_ffff;
    if exp <= 0 {
        if exp < -10 {
            return sign;
        }
        let m = (mant | 0x80_0000) >> (14 - exp);
        return sign | m as u16;
    }
    let mut h = ((exp as u32) << 10) | (mant >> 13);
    if mant & 0x1000 != 0 {
        h += 1;
    }
    sign | h.min(0x7bff) as u16
}

/// IEEE half → f32.
pub fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0f32 } else { 1.0 };
    let exp = (h >> 10) & 0x1f;
    let frac = f32::from(h & 0x3ff);
    match exp {
        0 => sign * frac * 2f32.powi(-24),
        31 => {
            if frac == 0.0 {
                sign * f32::INFINITY
            } else {
                f32::NAN
            }
        }
        e => sign * (1.0 + frac / 1024.0) * 2f32.powi(i32::from(e) - 15),
    }
}

/// Mirror of WGSL `Light`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    /// xyz: unit direction towards the light, view space; w unused.
    pub dir: [f32; 4],
    /// rgb: irradiance delivered to a surface facing the light (linear); w unused.
    pub rgb: [f32; 4],
}

/// Mirror of WGSL `Uniforms` (checked against naga's layout in the tests).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SphereUniforms {
    /// θh, θd, φd resolutions and the cell count of the bound table.
    pub grid: [u32; 4],
    /// x: light count, y: encode sRGB in shader, z: environment background, w: table bound.
    pub flags: [u32; 4],
    /// x: exposure multiplier, y: sphere radius (NDC), z: environment intensity, w: unused.
    pub params: [f32; 4],
    /// Linear background colour (when the environment background is off).
    pub background: [f32; 4],
    /// x: 1 = evaluate the BRDF from the basis and residual bound at 3–5 (the bound table then
    /// only says which cells are valid), 0 = read the table; y: the basis' stored rows; z: the
    /// basis (its position in [`BasisKind::BOTH`]).
    pub recon: [u32; 4],
    /// x: residual weight, y: energy scale, z: ε of the log mapping; w unused.
    pub recon_params: [f32; 4],
    /// The evaluation's coefficients `a[k]` (rgb; w unused).
    pub coef: [[f32; 4]; 5],
    /// x: batch index, y: environment rings per batch (0: no environment lighting), z: φ
    /// samples per ring, w: the environment's mip levels (set by the renderer).
    pub sampling: [u32; 4],
    /// x: batches of a converged image, y: batches accumulated (display pass); z, w unused.
    pub sampling_params: [f32; 4],
    /// The lights; only the first `flags[0]` are read.
    pub lights: [GpuLight; MAX_LIGHTS],
}

impl Default for SphereUniforms {
    fn default() -> Self {
        SphereUniforms::zeroed()
    }
}

impl SphereUniforms {
    /// Batches that make a converged image of these uniforms.
    pub fn batches(&self) -> u32 {
        if self.sampling[1] == 0 {
            1
        } else {
            (self.sampling_params[0] as u32).max(1)
        }
    }

    /// What the accumulated image depends on (not exposure, background or encoding, which the
    /// display pass applies), hashed.
    pub(crate) fn accumulation_key(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut u = *self;
        u.params[0] = 0.0;
        u.flags[1] = 0;
        u.flags[2] = 0;
        u.background = [0.0; 4];
        u.sampling[0] = 0;
        u.sampling_params[1] = 0.0;
        if u.sampling[1] == 0 {
            // Without environment lighting its intensity does not reach the sphere.
            u.params[2] = 0.0;
        }
        let mut h = std::collections::hash_map::DefaultHasher::new();
        bytemuck::bytes_of(&u).hash(&mut h);
        h.finish()
    }

    /// Evaluate from a basis (`Some`, with that basis' stored row count and ε) or from the table.
    pub fn with_evaluation(mut self, eval: Option<(&BasisEvaluation, usize, f32)>) -> Self {
        match eval {
            Some((e, rows, eps)) => {
                self.recon = [1, rows as u32, shader_basis_index(e.basis), 0];
                self.recon_params = [e.residual_weight, e.scale, eps, 0.0];
                for (dst, a) in self.coef.iter_mut().zip(e.coefficients) {
                    *dst = [a[0], a[1], a[2], 0.0];
                }
            }
            None => {
                self.recon = [0; 4];
                self.recon_params = [0.0; 4];
                self.coef = [[0.0; 4]; 5];
            }
        }
        self
    }
}

/// The shader's index of a basis (`recon.z`: its position in [`BasisKind::BOTH`]).
fn shader_basis_index(b: BasisKind) -> u32 {
    match b {
        BasisKind::Full => 0,
        BasisKind::Soft => 1,
    }
}

/// A directional light in view space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction from the surface towards the light (x right, y up, +z towards the viewer).
    pub dir_view: [f32; 3],
    /// Irradiance at normal incidence, linear RGB.
    pub irradiance_rgb: [f32; 3],
}

/// Everything the shader needs besides the table: built by the app from its UI state each frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ShadeParams {
    /// Lights (truncated to [`MAX_LIGHTS`]).
    pub lights: Vec<DirectionalLight>,
    /// Linear exposure multiplier (2^EV).
    pub exposure: f32,
    /// Draw the environment behind the sphere.
    pub env_background: bool,
    /// Light the sphere with the environment (integrated over all directions).
    pub env_lighting: bool,
    /// Multiplier of the environment's radiance (lighting and background).
    pub env_intensity: f32,
    /// Flat background colour, linear.
    pub background_rgb: [f32; 3],
    /// Sphere radius in NDC units (1 = touches the viewport edges).
    pub radius: f32,
}

impl Default for ShadeParams {
    fn default() -> Self {
        ShadeParams {
            lights: vec![DirectionalLight {
                dir_view: [0.0, 0.0, 1.0],
                irradiance_rgb: [1.0; 3],
            }],
            exposure: 1.0,
            env_background: false,
            env_lighting: false,
            env_intensity: 1.0,
            background_rgb: [0.02; 3],
            radius: 1.0,
        }
    }
}

impl ShadeParams {
    /// The uniform block for a table on `grid` (or none) and a target that does (`encode_srgb`
    /// true: non-sRGB window or kittest target) or does not need the shader to encode gamma.
    pub fn uniforms(&self, grid: Option<Grid>, encode_srgb: bool) -> SphereUniforms {
        let mut u = SphereUniforms::zeroed();
        if let Some(g) = grid {
            u.grid = [
                g.theta_h_res as u32,
                g.theta_d_res as u32,
                g.phi_d_res as u32,
                g.cell_count() as u32,
            ];
        }
        let n = self.lights.len().min(MAX_LIGHTS);
        for (dst, l) in u.lights.iter_mut().zip(self.lights.iter().take(n)) {
            let d = glam::Vec3::from(l.dir_view).normalize_or(glam::Vec3::Z);
            dst.dir = [d.x, d.y, d.z, 0.0];
            dst.rgb = [
                l.irradiance_rgb[0],
                l.irradiance_rgb[1],
                l.irradiance_rgb[2],
                0.0,
            ];
        }
        u.flags = [
            n as u32,
            u32::from(encode_srgb),
            u32::from(self.env_background),
            u32::from(grid.is_some()),
        ];
        u.params = [
            self.exposure,
            self.radius.max(1e-3),
            self.env_intensity,
            0.0,
        ];
        u.background = [
            self.background_rgb[0],
            self.background_rgb[1],
            self.background_rgb[2],
            1.0,
        ];
        if self.env_lighting {
            u.sampling = [0, ENV_RINGS, ENV_PHIS, 0];
            u.sampling_params = [ENV_BATCHES as f32, 0.0, 0.0, 0.0];
        } else {
            u.sampling_params = [1.0, 0.0, 0.0, 0.0];
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halves_round_trip() {
        for v in [0.0f32, 1.0, -2.0, 0.333, 400.0, 65504.0, 1e-3, 6e-5, 3e-7] {
            let back = f16_to_f32(f32_to_f16(v));
            assert!((back - v).abs() <= v.abs() * 1e-3 + 6e-8, "{v} -> {back}");
        }
        assert_eq!(f16_to_f32(f32_to_f16(1e6)), 65504.0);
        assert_eq!(f32_to_f16(f32::NAN), 0);
    }

    #[test]
    fn half_floats_decode() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x3555), 0.333_251_95);
        assert_eq!(f16_to_f32(0x0001), 2f32.powi(-24));
        assert!(f16_to_f32(0x7c00).is_infinite());
        assert!(f16_to_f32(0x7e00).is_nan());
    }
}
