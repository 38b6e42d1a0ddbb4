//! The interface a renderer uses to shade with a BRDF, as pbrt-v4's `BxDF`: [`Bxdf::eval`],
//! [`Bxdf::sample`] and [`Bxdf::pdf`], each taking the outgoing direction `wo_local` (towards the
//! viewer) first, then the incident one `wi_local` (towards the light), both unit vectors in the
//! local shading frame (z = normal). A table ([`crate::table::BrdfTable`]), its importance
//! sampler ([`crate::sampling::TableSampler`]), the sampler of any cell source
//! ([`crate::sampling::SourceSampler`]), the analytic fits ([`crate::analytic`]), an RGL
//! material ([`crate::rgl::RglEvaluator`]) and the editor's edited material implement it; a type
//! without its own distribution samples the cosine-weighted hemisphere.
//!
//! The coordinate conversions ([`crate::coords`]) keep Rusinkiewicz's `(wi, wo)` order; only
//! this interface is the renderer's.
//!
//! ```
//! use brdf_core::bxdf::Bxdf;
//! use brdf_core::{merl::Grid, table::BrdfTable};
//! use glam::DVec3;
//! // A Lambertian table: f = ρ/π everywhere above the horizon, sampled by cosine.
//! let t = BrdfTable::constant(Grid::COARSE, [0.5 / std::f32::consts::PI; 3], Some(0.0));
//! let wo = DVec3::new(0.3, 0.0, 0.95).normalize();
//! let s = t.sample(wo, [0.3, 0.6]).unwrap();
//! assert!((s.pdf - t.pdf(wo, s.wi_local)).abs() < 1e-12);
//! assert!((s.weight()[0] - 0.5).abs() < 1e-6); // f·cos θi / pdf = ρ
//! assert_eq!(t.eval(wo, s.wi_local), t.eval(s.wi_local, wo)); // reciprocity
//! ```

use glam::DVec3;
use std::f64::consts::PI;

/// One sampled incident direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrdfSample {
    /// Unit incident direction in the local frame (z = normal), above the horizon.
    pub wi_local: DVec3,
    /// `f(wo, wi)` (RGB, 1/sr): [`Bxdf::eval`] there.
    pub value_rgb: [f32; 3],
    /// Density of `wi_local` in solid angle (1/sr): [`Bxdf::pdf`] there.
    pub pdf: f64,
}

impl BrdfSample {
    /// The estimator weight `f·cos θi / pdf` per channel (the sample's contribution to the
    /// directional albedo, or the factor on incident radiance in a path tracer).
    #[inline]
    pub fn weight(&self) -> [f64; 3] {
        let k = self.wi_local.z / self.pdf;
        self.value_rgb.map(|v| v as f64 * k)
    }
}

/// A BRDF a renderer evaluates and samples, in pbrt-v4's argument order (outgoing direction
/// first).
pub trait Bxdf {
    /// `f(wo, wi)` (RGB, 1/sr, no cosine); 0 below either horizon, for degenerate pairs and where
    /// the material is undefined.
    fn eval(&self, wo_local: DVec3, wi_local: DVec3) -> [f32; 3];

    /// An incident direction for `wo_local` drawn from `u ∈ [0,1)²`, with `f` and the density
    /// there; `None` when `wo_local` is below the horizon or nothing can be drawn. The default
    /// samples the cosine-weighted hemisphere ([`sample_cosine`]).
    fn sample(&self, wo_local: DVec3, u: [f64; 2]) -> Option<BrdfSample> {
        if wo_local.z <= 0.0 {
            return None;
        }
        let (wi_local, pdf) = sample_cosine(u);
        Some(BrdfSample {
            wi_local,
            value_rgb: self.eval(wo_local, wi_local),
            pdf,
        })
    }

    /// The density (1/sr) [`Bxdf::sample`] draws `wi_local` with for `wo_local`; the default is the
    /// cosine-weighted hemisphere's `cos θi/π` (0 below either horizon).
    fn pdf(&self, wo_local: DVec3, wi_local: DVec3) -> f64 {
        if wo_local.z <= 0.0 || wi_local.z <= 0.0 {
            0.0
        } else {
            wi_local.z / PI
        }
    }
}

/// Cosine-weighted hemisphere sampling (the baseline a sampler is compared with): `wi` and its
/// density `cos θi/π`.
#[inline]
pub fn sample_cosine(u: [f64; 2]) -> (DVec3, f64) {
    let r2 = u[0].clamp(0.0, 1.0 - f64::EPSILON);
    let r = r2.sqrt();
    let (sp, cp) = (std::f64::consts::TAU * u[1]).sin_cos();
    let z = (1.0 - r2).sqrt();
    (DVec3::new(r * cp, r * sp, z), z / PI)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Lambertian BRDF that gives only `eval`: the defaults sample and weigh it.
    struct Lambert(f32);

    impl Bxdf for Lambert {
        fn eval(&self, wo_local: DVec3, wi_local: DVec3) -> [f32; 3] {
            if wo_local.z <= 0.0 || wi_local.z <= 0.0 {
                [0.0; 3]
            } else {
                [self.0 / std::f32::consts::PI; 3]
            }
        }
    }

    #[test]
    fn the_default_sampler_is_the_cosine_hemisphere_and_its_pdf_matches() {
        let b = Lambert(0.6);
        let wo = DVec3::new(0.4, -0.2, 0.89).normalize();
        let n = 4096;
        let mut albedo = 0.0;
        for i in 0..n {
            let u = [
                (i as f64 + 0.5) / n as f64,
                ((i * 2654435761usize) % n) as f64 / n as f64,
            ];
            let s = b.sample(wo, u).expect("a sample above the horizon");
            assert!(s.wi_local.z > 0.0 && (s.wi_local.length() - 1.0).abs() < 1e-12);
            assert!((s.pdf - b.pdf(wo, s.wi_local)).abs() < 1e-12 * s.pdf.max(1.0));
            assert_eq!(s.value_rgb, b.eval(wo, s.wi_local));
            albedo += s.weight()[0] / n as f64;
        }
        // f·cos θi / pdf = ρ exactly for every cosine sample of a Lambertian.
        assert!((albedo - 0.6).abs() < 1e-6, "{albedo}");
        let below = DVec3::new(0.3, 0.0, -0.95);
        assert!(b.sample(below, [0.5, 0.5]).is_none());
        assert_eq!(b.pdf(below, DVec3::Z), 0.0);
        assert_eq!(b.pdf(wo, below), 0.0);
    }
}
