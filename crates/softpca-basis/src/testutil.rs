//! Synthetic materials for unit tests: a Lambertian term plus a normalised Blinn–Phong-like lobe in
//! θh and a Fresnel-like rise in θd, tabulated on a grid with brdf-core's `tabulate`.

use brdf_core::merl::CellAngles;
use brdf_core::{
    merl::Grid, table::BrdfTable, table::IsotropicBrdf, table::TabulateOptions, table::tabulate,
};

/// An analytic material.
#[derive(Clone, Copy, Debug)]
pub struct Lobe {
    pub diffuse: [f32; 3],
    pub spec: [f32; 3],
    pub exponent: f32,
}

impl IsotropicBrdf for Lobe {
    fn eval_angles(&self, a: CellAngles) -> [f32; 3] {
        let ch = a.theta_h_rad.cos().max(0.0) as f32;
        let fres = 1.0 + 2.0 * (1.0 - a.theta_d_rad.cos() as f32).powi(5);
        let lobe = ch.powf(self.exponent) * (self.exponent + 2.0) / (2.0 * std::f32::consts::PI);
        std::array::from_fn(|c| self.diffuse[c] / std::f32::consts::PI + self.spec[c] * lobe * fres)
    }
}

/// Deterministic pseudo-random numbers in [0, 1).
pub struct Lcg(pub u64);
impl Lcg {
    /// The next number.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
}

/// A random material: diffuse ones have no lobe at all, specular ones a lobe of exponent 5–300.
pub fn random_lobe(rng: &mut Lcg, specular: bool) -> Lobe {
    let d = [
        0.05 + 0.8 * rng.next(),
        0.05 + 0.8 * rng.next(),
        0.05 + 0.8 * rng.next(),
    ];
    let (s, e) = if specular {
        let s = 0.02 + 0.5 * rng.next();
        (s, 5.0 + 300.0 * rng.next() * rng.next())
    } else {
        (0.002 * rng.next(), 1.0 + 2.0 * rng.next())
    };
    let tint = 0.7 + 0.3 * rng.next();
    Lobe {
        diffuse: d,
        spec: [s, s * tint, s * (2.0 - tint)],
        exponent: e,
    }
}

/// `n` named synthetic tables, every third one diffuse.
pub fn synthetic_set(n: usize, grid: Grid, seed: u64) -> Vec<(String, BrdfTable)> {
    let mut rng = Lcg(seed);
    (0..n)
        .map(|i| {
            let lobe = random_lobe(&mut rng, i % 3 != 0);
            let t = tabulate(
                &lobe,
                grid,
                TabulateOptions {
                    horizon_tolerance: 0.01,
                },
            );
            (format!("mat{i:02}"), t)
        })
        .collect()
}

/// The borrowed form fit() takes.
pub fn as_refs(v: &[(String, BrdfTable)]) -> Vec<(&str, &BrdfTable)> {
    v.iter().map(|(n, t)| (n.as_str(), t)).collect()
}
