//! Analytic fits of the MERL materials: the Shifted Gamma Distribution model (Bagher, Soler and
//! Holzschuch 2012) and the ABC model (Low et al. 2012), with parameters from
//! `analytic-fits/djbrdf_merl_sgd_abc_fits.json` (jdupuy's dj_brdf, public domain). They are a
//! second, independent proxy of MERL, used to cross-check the neural tables.
//!
//! Formulas (from the file's header fields; `h = normalize(wi + wo)`, all per colour channel):
//!
//! **SGD**: `f = (ρD + ρS·F·D·G / (wi.z·wo.z)) / π` with
//! - `F = f0 − c·f1 + (1 − c)⁵·(1 − f0)`, `c = wi·h`;
//! - `D = κ·exp(−a) / π / (a^p·cos⁴θh)`, `a = α + tan²θh / α`;
//! - `G = g1(wi)·g1(wo)`, `g1(k) = clamp(1 + λ·(1 − exp(c_g·max(0, acos(k.z) − θ0)^k)), 0, 1)`.
//!
//! **ABC**: `f = kD/π + F·D·G / (π·wi.z·wo.z)` with
//! - `D = A / (1 + B·(1 − cosθh))^C`;
//! - `G = min(1, 2·h.z·wi.z / (h·wi), 2·h.z·wo.z / (h·wo))`;
//! - `F` = unpolarised Fresnel reflectance of a dielectric with scalar `ior`, at `cos = wi·h`
//!   (dj_brdf's `fresnel::unpolarized`).
//!
//! Both are evaluated in f64 from the cell's canonical local-frame pair (φh = 0). The cosines in
//! the `1/(wi.z·wo.z)` factor are clamped below at [`MIN_COS`] so that grazing cells stay finite.

use crate::bxdf::Bxdf;
use crate::coords::dirs_from_angles;
use crate::grid_trig::grid_trig;
use crate::merl::{CellAngles, Grid};
use crate::table::IsotropicBrdf;
use glam::DVec3;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Lower clamp of `wi.z` and `wo.z` in the microfacet denominators.
pub const MIN_COS: f64 = 1e-3;

/// Why the analytic fits could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum AnalyticError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file is not the expected JSON.
    #[error("{path}: not a valid analytic-fits file: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },
    /// A parameter is not finite.
    #[error("{path}: material {material}: parameter {param} is not finite")]
    NotFinite {
        /// The file.
        path: PathBuf,
        /// The material.
        material: String,
        /// The parameter.
        param: &'static str,
    },
    /// The reference data folder was not found.
    #[error(transparent)]
    DataDir(#[from] crate::data::DataDirError),
}

/// SGD parameters of one material (RGB vectors).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct SgdParams {
    /// Diffuse albedo ρD.
    pub rho_d: [f64; 3],
    /// Specular weight ρS.
    pub rho_s: [f64; 3],
    /// α.
    pub alpha: [f64; 3],
    /// p.
    pub p: [f64; 3],
    /// Fresnel f0.
    pub f0: [f64; 3],
    /// Fresnel f1.
    pub f1: [f64; 3],
    /// Normalisation κ.
    pub kap: [f64; 3],
    /// Shadowing λ.
    pub lambda: [f64; 3],
    /// Shadowing c.
    pub c: [f64; 3],
    /// Shadowing exponent k.
    pub k: [f64; 3],
    /// Shadowing θ0 (radians).
    pub theta0: [f64; 3],
}

/// ABC parameters of one material.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct AbcParams {
    /// Diffuse albedo kD (RGB).
    #[serde(rename = "kD")]
    pub k_d: [f64; 3],
    /// A (RGB).
    #[serde(rename = "A")]
    pub a: [f64; 3],
    /// B.
    #[serde(rename = "B")]
    pub b: f64,
    /// C.
    #[serde(rename = "C")]
    pub c: f64,
    /// Index of refraction.
    pub ior: f64,
}

/// A named SGD material.
#[derive(Clone, Debug, PartialEq)]
pub struct Sgd {
    /// Material name.
    pub name: String,
    /// Parameters.
    pub params: SgdParams,
}

/// A named ABC material.
#[derive(Clone, Debug, PartialEq)]
pub struct Abc {
    /// Material name.
    pub name: String,
    /// Parameters.
    pub params: AbcParams,
}

#[derive(Deserialize)]
struct RawFile {
    sgd: BTreeMap<String, SgdParams>,
    abc: BTreeMap<String, AbcParams>,
}

/// All fits of the file, by material name.
#[derive(Clone, Debug)]
pub struct AnalyticFits {
    sgd: BTreeMap<String, Sgd>,
    abc: BTreeMap<String, Abc>,
}

impl AnalyticFits {
    /// Load `djbrdf_merl_sgd_abc_fits.json`.
    pub fn load(path: impl AsRef<Path>) -> Result<AnalyticFits, AnalyticError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| AnalyticError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let raw: RawFile = serde_json::from_str(&text).map_err(|source| AnalyticError::Json {
            path: path.to_path_buf(),
            source,
        })?;
        let bad = |material: &str, param: &'static str| AnalyticError::NotFinite {
            path: path.to_path_buf(),
            material: material.to_string(),
            param,
        };
        let mut sgd = BTreeMap::new();
        for (name, p) in raw.sgd {
            let fields: [(&'static str, &[f64; 3]); 11] = [
                ("rhoD", &p.rho_d),
                ("rhoS", &p.rho_s),
                ("alpha", &p.alpha),
                ("p", &p.p),
                ("f0", &p.f0),
                ("f1", &p.f1),
                ("kap", &p.kap),
                ("lambda", &p.lambda),
                ("c", &p.c),
                ("k", &p.k),
                ("theta0", &p.theta0),
            ];
            for (f, v) in fields {
                if v.iter().any(|x| !x.is_finite()) {
                    return Err(bad(&name, f));
                }
            }
            if p.alpha.iter().any(|a| *a <= 0.0) {
                return Err(bad(&name, "alpha"));
            }
            sgd.insert(name.clone(), Sgd { name, params: p });
        }
        let mut abc = BTreeMap::new();
        for (name, p) in raw.abc {
            if p.k_d.iter().chain(p.a.iter()).any(|x| !x.is_finite())
                || ![p.b, p.c, p.ior].iter().all(|x| x.is_finite())
            {
                return Err(bad(&name, "kD/A/B/C/ior"));
            }
            abc.insert(name.clone(), Abc { name, params: p });
        }
        Ok(AnalyticFits { sgd, abc })
    }

    /// Load from the reference data folder ([`crate::data::data_dir`]).
    pub fn load_default() -> Result<AnalyticFits, AnalyticError> {
        let dir = crate::data::data_dir()?;
        AnalyticFits::load(dir.join(crate::data::ANALYTIC_FITS_JSON))
    }

    /// The SGD fit of a material.
    pub fn sgd(&self, name: &str) -> Option<&Sgd> {
        self.sgd.get(name)
    }

    /// The ABC fit of a material.
    pub fn abc(&self, name: &str) -> Option<&Abc> {
        self.abc.get(name)
    }

    /// Names with an SGD fit, sorted.
    pub fn sgd_names(&self) -> Vec<&str> {
        self.sgd.keys().map(String::as_str).collect()
    }

    /// Names with an ABC fit, sorted.
    pub fn abc_names(&self) -> Vec<&str> {
        self.abc.keys().map(String::as_str).collect()
    }
}

/// Unpolarised Fresnel reflectance of a dielectric (dj_brdf's `unpolarized__eval`).
pub fn fresnel_unpolarized(cos_theta: f64, ior: f64) -> f64 {
    let c = cos_theta.clamp(0.0, 1.0);
    let g2 = ior * ior + c * c - 1.0;
    if g2 <= 0.0 {
        return 1.0; // total internal reflection
    }
    let g = g2.sqrt();
    let t1 = c * (g + c) - 1.0;
    let t2 = c * (g - c) + 1.0;
    let t3 = (t1 * t1) / (t2 * t2);
    let t4 = ((g - c) * (g - c)) / ((g + c) * (g + c));
    0.5 * t4 * (1.0 + t3)
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() { v.max(0.0) } else { 0.0 }
}

impl Bxdf for Sgd {
    /// `f(wo, wi)` (1/sr) of a local-frame pair; 0 below the horizon.
    fn eval(&self, wo: DVec3, wi: DVec3) -> [f32; 3] {
        let Some(h) = (wi + wo).try_normalize() else {
            return [0.0; 3];
        };
        if wi.z < 0.0 || wo.z < 0.0 {
            return [0.0; 3];
        }
        let p = &self.params;
        let cos_h = h.z.clamp(1e-6, 1.0);
        let cos_d = wi.dot(h).clamp(0.0, 1.0);
        let tan2 = (1.0 - cos_h * cos_h) / (cos_h * cos_h);
        let cos4 = cos_h * cos_h * cos_h * cos_h;
        let denom = wi.z.max(MIN_COS) * wo.z.max(MIN_COS);
        let theta_i = wi.z.clamp(-1.0, 1.0).acos();
        let theta_o = wo.z.clamp(-1.0, 1.0).acos();
        let mut out = [0.0f32; 3];
        for ch in 0..3 {
            let f = p.f0[ch] - cos_d * p.f1[ch] + (1.0 - cos_d).powi(5) * (1.0 - p.f0[ch]);
            let a = p.alpha[ch] + tan2 / p.alpha[ch];
            let d = p.kap[ch] * (-a).exp() / PI / (a.powf(p.p[ch]) * cos4);
            let g1 = |theta: f64| -> f64 {
                let x = (theta - p.theta0[ch]).max(0.0);
                let v = 1.0 + p.lambda[ch] * (1.0 - (p.c[ch] * x.powf(p.k[ch])).exp());
                if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) }
            };
            let g = g1(theta_i) * g1(theta_o);
            let spec = finite_or_zero(f * d * g / denom);
            out[ch] = finite_or_zero((p.rho_d[ch] + p.rho_s[ch] * spec) / PI) as f32;
        }
        out
    }
}

impl Bxdf for Abc {
    /// `f(wo, wi)` (1/sr) of a local-frame pair; 0 below the horizon.
    fn eval(&self, wo: DVec3, wi: DVec3) -> [f32; 3] {
        let Some(h) = (wi + wo).try_normalize() else {
            return [0.0; 3];
        };
        if wi.z < 0.0 || wo.z < 0.0 {
            return [0.0; 3];
        }
        let p = &self.params;
        let cos_d = wi.dot(h).clamp(0.0, 1.0);
        let f = fresnel_unpolarized(cos_d, p.ior);
        let hi = h.dot(wi).max(1e-12);
        let ho = h.dot(wo).max(1e-12);
        let g = 1.0f64
            .min(2.0 * h.z * wi.z / hi)
            .min(2.0 * h.z * wo.z / ho)
            .max(0.0);
        let denom = PI * wi.z.max(MIN_COS) * wo.z.max(MIN_COS);
        let base = 1.0 + p.b * (1.0 - h.z);
        let mut out = [0.0f32; 3];
        for ch in 0..3 {
            let d = p.a[ch] / base.powf(p.c);
            let spec = finite_or_zero(f * d * g / denom);
            out[ch] = finite_or_zero(p.k_d[ch] / PI + spec) as f32;
        }
        out
    }
}

macro_rules! impl_isotropic {
    ($t:ty) => {
        impl IsotropicBrdf for $t {
            fn eval_angles(&self, angles: CellAngles) -> [f32; 3] {
                let (wi, wo) = dirs_from_angles(angles);
                self.eval(wo, wi)
            }

            fn eval_cells(&self, grid: Grid, cells: std::ops::Range<usize>, out: &mut [[f32; 3]]) {
                let trig = grid_trig(grid);
                for (o, flat) in out.iter_mut().zip(cells) {
                    let (wi, wo) = trig.canonical_dirs(grid.cell(flat));
                    *o = self.eval(wo, wi);
                }
            }

            fn eval_cells_masked(
                &self,
                grid: Grid,
                cells: std::ops::Range<usize>,
                valid: &[bool],
                out: &mut [[f32; 3]],
            ) {
                let trig = grid_trig(grid);
                for ((o, flat), v) in out.iter_mut().zip(cells).zip(valid) {
                    if *v {
                        let (wi, wo) = trig.canonical_dirs(grid.cell(flat));
                        *o = self.eval(wo, wi);
                    }
                }
            }
        }
    };
}

impl_isotropic!(Sgd);
impl_isotropic!(Abc);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coords::{dir_from_spherical, half_diff_from_dirs};

    fn fits() -> Option<AnalyticFits> {
        let d = crate::skip::data_or_skip()?;
        Some(AnalyticFits::load(d.join(crate::data::ANALYTIC_FITS_JSON)).unwrap())
    }

    #[test]
    fn fresnel_limits() {
        // Normal incidence: ((n−1)/(n+1))².
        let n = 1.5f64;
        assert!((fresnel_unpolarized(1.0, n) - ((n - 1.0) / (n + 1.0)).powi(2)).abs() < 1e-12);
        // Grazing: 1.
        assert!((fresnel_unpolarized(0.0, n) - 1.0).abs() < 1e-12);
        // Monotone decreasing in cos on [0, 1] for n > 1.
        let mut prev = 2.0;
        for i in 0..=100 {
            let f = fresnel_unpolarized(i as f64 / 100.0, n);
            assert!(f <= prev + 1e-12);
            prev = f;
        }
    }

    #[test]
    fn analytic_models_are_reciprocal_and_nonnegative() {
        let Some(f) = fits() else { return };
        assert_eq!(f.sgd_names().len(), 100);
        assert_eq!(f.abc_names().len(), 100);
        let mut s = 5u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for name in [
            "blue-acrylic",
            "chrome",
            "white-fabric",
            "gold-metallic-paint",
        ] {
            let sgd = f.sgd(name).unwrap();
            let abc = f.abc(name).unwrap();
            for _ in 0..2000 {
                let wi = dir_from_spherical(rnd() * 1.5, rnd() * std::f64::consts::TAU);
                let wo = dir_from_spherical(rnd() * 1.5, rnd() * std::f64::consts::TAU);
                for (a, b) in [
                    (sgd.eval(wo, wi), sgd.eval(wi, wo)),
                    (abc.eval(wo, wi), abc.eval(wi, wo)),
                ] {
                    for c in 0..3 {
                        assert!(a[c] >= 0.0 && a[c].is_finite());
                        assert!((a[c] - b[c]).abs() <= 1e-5 * a[c].abs().max(1e-3), "{name}");
                    }
                }
                // Isotropic: depends only on the half/difference angles.
                let hd = half_diff_from_dirs(wi, wo).unwrap();
                let v = sgd.eval_angles(hd.isotropic());
                let d = sgd.eval(wo, wi);
                for c in 0..3 {
                    assert!((v[c] - d[c]).abs() <= 1e-4 * d[c].abs().max(1e-3), "{name}");
                }
            }
        }
    }

    /// Unpolarised Fresnel reflectance from the s and p amplitudes (Snell's law), not dj_brdf's
    /// closed form.
    fn fresnel_sp(cos_i: f64, n: f64) -> f64 {
        let sin_t = (1.0 - cos_i * cos_i).max(0.0).sqrt() / n;
        if sin_t >= 1.0 {
            return 1.0;
        }
        let cos_t = (1.0 - sin_t * sin_t).sqrt();
        let rs = (cos_i - n * cos_t) / (cos_i + n * cos_t);
        let rp = (n * cos_i - cos_t) / (n * cos_i + cos_t);
        0.5 * (rs * rs + rp * rp)
    }

    /// Every SGD and ABC fit equals an f64 re-implementation of the formulas written in the
    /// file's own `sgd_model` / `abc_model` header fields, with the parameters read from the JSON
    /// by name (serde_json values, not the crate's structs), at random direction pairs away from
    /// the horizon (where the crate clamps cosines at `MIN_COS`). The one documented deviation:
    /// a negative specular term (a fit's Fresnel factor can go below 0) is clamped to 0.
    #[test]
    fn sgd_and_abc_match_the_header_formulas() {
        let Some(dir) = crate::skip::data_or_skip() else {
            return;
        };
        let path = dir.join(crate::data::ANALYTIC_FITS_JSON);
        let f = AnalyticFits::load(&path).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let header = |k: &str| v[k].as_str().unwrap().to_string();
        // The formulas implemented below are the ones the file states.
        assert!(header("sgd_model").starts_with("f = (rhoD + rhoS * F*D*G/(wi.z*wo.z))/pi"));
        assert!(header("abc_model").starts_with("f = kD/pi + F*D*G/(pi*wi.z*wo.z)"));
        let rgb = |m: &serde_json::Value, k: &str, c: usize| m[k][c].as_f64().unwrap();
        let num = |m: &serde_json::Value, k: &str| m[k].as_f64().unwrap();
        let mut s = 11u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let names = f.sgd_names();
        assert_eq!(names.len(), 100);
        let (mut checked, mut worst) = (0usize, 0.0f64);
        for name in names {
            let ms = &v["sgd"][name];
            let ma = &v["abc"][name];
            let (sgd, abc) = (f.sgd(name).unwrap(), f.abc(name).unwrap());
            for _ in 0..40 {
                // θ up to 75° (cos ≥ 0.26, far above MIN_COS).
                let wi = dir_from_spherical(rnd() * 1.31, rnd() * std::f64::consts::TAU);
                let wo = dir_from_spherical(rnd() * 1.31, rnd() * std::f64::consts::TAU);
                let h = (wi + wo).normalize();
                let cd = wi.dot(h);
                let th = h.z.acos();
                let (ti, to) = (wi.z.acos(), wo.z.acos());
                let got_s = sgd.eval(wo, wi);
                let got_a = abc.eval(wo, wi);
                for c in 0..3 {
                    // SGD, term by term from the header.
                    let fr = rgb(ms, "f0", c) - cd * rgb(ms, "f1", c)
                        + (1.0 - cd).powi(5) * (1.0 - rgb(ms, "f0", c));
                    let alpha = rgb(ms, "alpha", c);
                    let ax = alpha + th.tan().powi(2) / alpha;
                    let d = rgb(ms, "kap", c) * (-ax).exp()
                        / PI
                        / (ax.powf(rgb(ms, "p", c)) * th.cos().powi(4));
                    let g1 = |t: f64| {
                        let x = (t - rgb(ms, "theta0", c)).max(0.0);
                        (1.0 + rgb(ms, "lambda", c)
                            * (1.0 - (rgb(ms, "c", c) * x.powf(rgb(ms, "k", c))).exp()))
                        .clamp(0.0, 1.0)
                    };
                    let spec = (fr * d * g1(ti) * g1(to) / (wi.z * wo.z)).max(0.0);
                    let want_s = (rgb(ms, "rhoD", c) + rgb(ms, "rhoS", c) * spec) / PI;
                    // ABC.
                    let da =
                        rgb(ma, "A", c) / (1.0 + num(ma, "B") * (1.0 - h.z)).powf(num(ma, "C"));
                    let ga = 1.0f64
                        .min(2.0 * h.z * wi.z / h.dot(wi))
                        .min(2.0 * h.z * wo.z / h.dot(wo));
                    let want_a = rgb(ma, "kD", c) / PI
                        + fresnel_sp(cd, num(ma, "ior")) * da * ga / (PI * wi.z * wo.z);
                    for (got, want) in [(got_s[c] as f64, want_s), (got_a[c] as f64, want_a)] {
                        let rel = (got - want).abs() / want.abs().max(1e-6);
                        worst = worst.max(rel);
                        assert!(
                            rel < 1e-5,
                            "{name} channel {c}: crate {got} vs header formula {want}"
                        );
                    }
                    checked += 1;
                }
            }
        }
        eprintln!("{checked} channel values of both models; worst relative error {worst:.2e}");
        // f ≥ ρD/π everywhere and → ρD/π far from the peak, for the diffuse-dominated fit.
        let w = f.sgd("white-fabric").unwrap();
        let far = w.eval(dir_from_spherical(1.2, 0.3), dir_from_spherical(0.2, 0.0));
        let near = w.eval(dir_from_spherical(0.3, PI), dir_from_spherical(0.3, 0.0));
        for c in 0..3 {
            let diffuse = w.params.rho_d[c] / PI;
            assert!(far[c] as f64 >= diffuse * (1.0 - 1e-6) && near[c] as f64 >= far[c] as f64);
        }
    }
}
