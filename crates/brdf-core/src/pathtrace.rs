//! A Monte Carlo renderer of the [`crate::render`] sphere under an HDR environment
//! ([`EnvMap`]), with multiple importance sampling of the BRDF ([`TableSampler`]) and of the
//! environment ([`EnvSampler`]).
//!
//! The scene, camera and shading frame are those of [`crate::render`] (orthographic view of the
//! unit sphere from `+z`, one ray through each pixel centre). The sphere is convex, so every
//! direction above a point's tangent plane sees the environment: the image is direct lighting
//! only, `L = ∫ f·cos θi·L_env dωi`, estimated per pixel from `spp` samples of the chosen
//! [`Strategy`].
//!
//! **Reproducibility**: each pixel draws from its own [`SplitMix64`] stream seeded by
//! `(seed, pixel index)` and sums its samples in order, so the image is bit-identical whatever
//! the number of threads.
//!
//! ```
//! use brdf_core::envmap::{EnvMap, EnvSampler};
//! use brdf_core::pathtrace::{PathTraceOptions, render_env};
//! use brdf_core::sampling::{SamplerOptions, TableSampler};
//! use brdf_core::{table::BrdfTable, merl::Grid};
//! use std::sync::Arc;
//! // White furnace: a Lambertian of albedo 0.5 under a uniform environment of radiance 1
//! // reflects exactly 0.5 everywhere.
//! let t = Arc::new(BrdfTable::constant(Grid::COARSE, [0.5 / std::f32::consts::PI; 3], None));
//! let sampler = TableSampler::new(t, &SamplerOptions::default());
//! let env = EnvMap::constant(32, 16, [1.0; 3]);
//! let img = render_env(&sampler, &env, &EnvSampler::new(&env),
//!     &PathTraceOptions { size: 16, spp: 64, ..Default::default() }, &|_| {});
//! let centre = img.rgb[8 * 16 + 8][0];
//! assert!((centre - 0.5).abs() < 0.02, "{centre}");
//! ```

use crate::bxdf::Bxdf;
use crate::envmap::{EnvDensity, EnvMap, EnvSampler};
use crate::render::{LinearImage, pixel_normal, shading_frame};
use crate::sampling::TableSampler;
use crate::sampling::rng::SplitMix64;
use glam::DVec3;
use rayon::prelude::*;

/// How each sample is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Strategy {
    /// One-sample MIS (Veach 1997, §9.2.4): each sample comes from the BRDF sampler with
    /// probability `c` and from the environment otherwise, and is weighted by the balance
    /// heuristic, i.e. divided by the mixture density `c·p_brdf + (1−c)·p_env`, at the cost of
    /// one sample, not two. The environment technique uses the compensated density
    /// ([`MIXTURE_ENV`]: the sun, not the sky the BRDF sampler covers). `c` is chosen per image
    /// by a deterministic pilot ([`choose_brdf_fraction`]) minimising the estimated second
    /// moment times the cost of a sample, so a near-specular material spends almost all
    /// samples on its lobe and a diffuse one under a sun most on the environment; per-pixel
    /// fractions ([`BrdfFractionMap`]) are an option of [`render_env_with_fractions`].
    #[default]
    MisMixture,
    /// One BRDF sample and one environment sample per spp, weighted by the power heuristic
    /// (β = 2; Veach 1997).
    MisPower,
    /// As `MisPower` with the balance heuristic.
    MisBalance,
    /// BRDF sampling only (environment looked up in the sampled direction).
    Brdf,
    /// Environment sampling only (BRDF evaluated in the sampled direction).
    Light,
}

/// Options of [`render_env`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathTraceOptions {
    /// Image width and height in pixels.
    pub size: usize,
    /// Samples per pixel (each MIS sample is one BRDF and one environment sample).
    pub spp: usize,
    /// Seed of the per-pixel random streams.
    pub seed: u64,
    /// Sampling strategy.
    pub strategy: Strategy,
    /// Exposure in stops for the PNG.
    pub exposure_ev: f64,
    /// [`Strategy::MisMixture`]'s probability of a BRDF sample in every pixel; `None` chooses
    /// it by the pilot ([`choose_brdf_fraction`]).
    pub brdf_fraction: Option<f64>,
}

impl Default for PathTraceOptions {
    fn default() -> Self {
        PathTraceOptions {
            size: 256,
            spp: 64,
            seed: 0,
            strategy: Strategy::MisMixture,
            exposure_ev: 0.0,
            brdf_fraction: None,
        }
    }
}

#[inline]
fn mis_weight(strategy: Strategy, p: f64, other: f64) -> f64 {
    match strategy {
        Strategy::MisPower => {
            let (a, b) = (p * p, other * other);
            if a + b > 0.0 { a / (a + b) } else { 0.0 }
        }
        Strategy::MisBalance => {
            if p + other > 0.0 {
                p / (p + other)
            } else {
                0.0
            }
        }
        Strategy::Brdf | Strategy::Light | Strategy::MisMixture => 1.0,
    }
}

/// Rec. 709 luminance of a product of RGB values.
#[inline]
fn luminance3(v: [f64; 3]) -> f64 {
    crate::sampling::LUMINANCE[0] * v[0]
        + crate::sampling::LUMINANCE[1] * v[1]
        + crate::sampling::LUMINANCE[2] * v[2]
}

/// The candidates of [`choose_brdf_fraction`] and [`BrdfFractionMap`] (kept inside
/// [0.02, 0.98], so neither technique is ever switched off: the mixture stays defensive).
pub const BRDF_FRACTIONS: [f64; 13] = [
    0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.98,
];

/// Cost of an environment sample relative to a BRDF sample in the mixture (its CDF searches
/// over the map's rows and columns and its trigonometry, plus the BRDF's eval and pdf, against
/// the BRDF sample, an environment lookup and pdf): `mis_study`'s light-only vs BRDF-only CPU
/// time per spp on the MERL grid with a 1024×512 map was 0.7–1.4 and 1.2–2.0 in two runs over
/// four materials once the BRDF sample and pdf lost their trigonometry (1.75–2 before), and
/// the mixture's environment sample also pays the BRDF pdf.
pub const ENV_COST: f64 = 1.25;

/// The environment density of [`Strategy::MisMixture`]: MIS compensation (Karlík et al. 2019;
/// see [`EnvSampler`]): the environment technique samples what stands above the map's mean
/// (the sun), the BRDF technique — positive over the whole hemisphere thanks to its defensive
/// cosine part — covers the rest, so the mixture stays unbiased for any `c > 0`.
pub const MIXTURE_ENV: EnvDensity = EnvDensity::Compensated;

/// Pilot pixels per image axis of [`BrdfFractionMap`] for a `size²` image: one every fourth
/// pixel row and column, between 8 and 64; with 64 + 64 samples per pilot pixel the pilot
/// costs about 8 samples per pixel whatever the size. (Fewer samples on a finer grid, 16 + 16
/// every other pixel, underestimated the heavy-tailed moments of small fractions on chrome and
/// chose them: worse than BRDF-only there.)
fn pilot_grid(size: usize) -> usize {
    (size / 4).clamp(8, 64)
}

/// Estimated second moments `∫ g²/p_c` of the one-sample mixture for each candidate `c` of
/// [`BRDF_FRACTIONS`], on a `pilot_grid(size)²` grid of pilot pixels (`g` = luminance of
/// `f·L·cos θi`, `p_c = c·p_brdf + (1−c)·p_env`): 64 stratified samples of each technique per
/// pilot pixel, importance-weighted against `½(p_brdf + p_env)` so that one set of samples
/// serves every `c`. Pixels off the sphere hold zeros. Deterministic in `seed`.
fn pilot_second_moments(
    sampler: &TableSampler,
    env: &EnvMap,
    env_sampler: &EnvSampler,
    size: usize,
    seed: u64,
) -> Vec<[f64; BRDF_FRACTIONS.len()]> {
    const STRATA: usize = 8; // 8×8 per technique
    let n = size.max(1);
    let grid = pilot_grid(n);
    (0..grid * grid)
        .into_par_iter()
        .map(|k| {
            let mut second = [0.0f64; BRDF_FRACTIONS.len()];
            let (gx, gy) = (k % grid, k / grid);
            let px = ((gx as f64 + 0.5) / grid as f64 * n as f64) as usize;
            let py = ((gy as f64 + 0.5) / grid as f64 * n as f64) as usize;
            let Some(normal) = pixel_normal(px.min(n - 1), py.min(n - 1), n) else {
                return second;
            };
            let (t, b, nn) = shading_frame(normal);
            let to_local = |v: DVec3| DVec3::new(v.dot(t), v.dot(b), v.dot(nn));
            let to_world = |v: DVec3| t * v.x + b * v.y + nn * v.z;
            let wo = to_local(DVec3::Z);
            let mut rng = SplitMix64::for_stream(seed ^ 0x9e37_79b9_7f4a_7c15, k as u64);
            let mut add = |g: f64, pb: f64, pe: f64| {
                if g <= 0.0 {
                    return;
                }
                let q = 0.5 * (pb + pe);
                for (s, c) in second.iter_mut().zip(BRDF_FRACTIONS) {
                    *s += g * g / ((c * pb + (1.0 - c) * pe) * q);
                }
            };
            for a in 0..STRATA {
                for bb in 0..STRATA {
                    let j = rng.next_2d();
                    let u = [
                        (a as f64 + j[0]) / STRATA as f64,
                        (bb as f64 + j[1]) / STRATA as f64,
                    ];
                    if let Some(s) = sampler.sample(wo, u) {
                        let wi_world = to_world(s.wi_local);
                        let (le, pe) = env_sampler.radiance_and_pdf(MIXTURE_ENV, env, wi_world);
                        let g = luminance3(std::array::from_fn(|c| {
                            s.value_rgb[c] as f64 * le[c] as f64 * s.wi_local.z
                        }));
                        add(g, s.pdf, pe);
                    }
                    if let Some(l) = env_sampler.sample_from(MIXTURE_ENV, env, u) {
                        let wi = to_local(l.dir_world);
                        if wi.z > 0.0 {
                            let f = sampler.eval(wo, wi);
                            let g = luminance3(std::array::from_fn(|c| {
                                f[c] as f64 * l.radiance_rgb[c] as f64 * wi.z
                            }));
                            add(g, sampler.pdf(wo, wi), l.pdf);
                        }
                    }
                }
            }
            second
        })
        .collect()
}

/// The candidate `c` minimising `second[c] × cost(c)`, the squared error at equal time with
/// `cost(c) = c + ENV_COST·(1−c)` (in BRDF samples); `None` without a finite positive total.
fn best_fraction(second: &[f64; BRDF_FRACTIONS.len()]) -> Option<f64> {
    second
        .iter()
        .zip(BRDF_FRACTIONS)
        .map(|(v, c)| (v * (c + ENV_COST * (1.0 - c)), c))
        .filter(|(v, _)| v.is_finite() && *v > 0.0)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

/// The cost-weighted moments `second[c]·cost(c)` divided by their minimum (1 at the best `c`);
/// `None` without a finite positive value. Non-finite entries become +∞.
fn relative_curve(second: &[f64; BRDF_FRACTIONS.len()]) -> Option<[f64; BRDF_FRACTIONS.len()]> {
    let costed: [f64; BRDF_FRACTIONS.len()] = std::array::from_fn(|i| {
        let (v, c) = (second[i], BRDF_FRACTIONS[i]);
        let x = v * (c + ENV_COST * (1.0 - c));
        if x.is_finite() && x > 0.0 {
            x
        } else {
            f64::INFINITY
        }
    });
    let min = costed.iter().cloned().fold(f64::INFINITY, f64::min);
    (min.is_finite() && min > 0.0).then(|| costed.map(|x| x / min))
}

/// The candidate with the smallest (already cost-weighted) value.
fn best_fraction_of_costed(v: &[f64; BRDF_FRACTIONS.len()]) -> Option<f64> {
    v.iter()
        .zip(BRDF_FRACTIONS)
        .filter(|(x, _)| x.is_finite())
        .min_by(|a, b| a.0.total_cmp(b.0))
        .map(|(_, c)| c)
}

/// [`Strategy::MisMixture`]'s BRDF-sample probability for the whole image: the candidate of
/// [`BRDF_FRACTIONS`] whose pilot second moment ([`BrdfFractionMap`]'s pilot), summed over the
/// pilot pixels, times the cost of a sample is lowest (0.5 when nothing reflects light).
/// Deterministic in `seed`.
pub fn choose_brdf_fraction(
    sampler: &TableSampler,
    env: &EnvMap,
    env_sampler: &EnvSampler,
    size: usize,
    seed: u64,
) -> f64 {
    let sums = pilot_second_moments(sampler, env, env_sampler, size, seed);
    let mut total = [0.0f64; BRDF_FRACTIONS.len()];
    for s in &sums {
        for (t, v) in total.iter_mut().zip(s) {
            *t += v;
        }
    }
    best_fraction(&total).unwrap_or(0.5)
}

/// Per-pixel BRDF-sample probabilities of [`Strategy::MisMixture`] (one-sample MIS with a
/// spatially varying selection probability): where the sphere faces away from the sun only the
/// BRDF sampler finds the light that reaches the pixel, where it faces it the environment
/// sampler does, and a sharp lobe wants its own samples wherever it looks. Each pixel
/// interpolates the pilot's moments bilinearly from the four nearest pilot pixels (the moments
/// vary smoothly with the normal; interpolating them, not the choices, also smooths the
/// pilot's noise) and turns them into a relative efficiency curve (second moment × cost over
/// its minimum); that curve is shrunk toward the image-wide one (their sum is minimised): a
/// pilot pixel estimates the heavy-tailed moments of small `c` from 64 samples and can
/// underestimate them, which on chrome chose fractions worse than BRDF-only. Pixels without a
/// pilot pixel near take the image-wide choice.
#[derive(Clone, Debug, PartialEq)]
pub struct BrdfFractionMap {
    size: usize,
    /// Per pixel (row-major), the probability of a BRDF sample.
    fractions: Vec<f64>,
}

impl BrdfFractionMap {
    /// Run the pilot for a `size × size` image and choose each pixel's fraction. Deterministic
    /// in `seed`.
    pub fn new(
        sampler: &TableSampler,
        env: &EnvMap,
        env_sampler: &EnvSampler,
        size: usize,
        seed: u64,
    ) -> BrdfFractionMap {
        let n = size.max(1);
        let pilot = pilot_second_moments(sampler, env, env_sampler, n, seed);
        let mut total = [0.0f64; BRDF_FRACTIONS.len()];
        for s in &pilot {
            for (t, v) in total.iter_mut().zip(s) {
                *t += v;
            }
        }
        let global = best_fraction(&total).unwrap_or(0.5);
        let global_curve = relative_curve(&total);
        let grid = pilot_grid(n);
        let g = grid as f64;
        let fractions = (0..n * n)
            .into_par_iter()
            .map(|i| {
                let (px, py) = (i % n, i / n);
                // Pilot pixel k sits at ((k + ½)/G)·n in image coordinates.
                let fx = ((px as f64 + 0.5) / n as f64 * g - 0.5).clamp(0.0, g - 1.0);
                let fy = ((py as f64 + 0.5) / n as f64 * g - 0.5).clamp(0.0, g - 1.0);
                let (x0, y0) = (fx as usize, fy as usize);
                let (x1, y1) = ((x0 + 1).min(grid - 1), (y0 + 1).min(grid - 1));
                let (tx, ty) = (fx - x0 as f64, fy - y0 as f64);
                let mut m = [0.0f64; BRDF_FRACTIONS.len()];
                for (x, y, w) in [
                    (x0, y0, (1.0 - tx) * (1.0 - ty)),
                    (x1, y0, tx * (1.0 - ty)),
                    (x0, y1, (1.0 - tx) * ty),
                    (x1, y1, tx * ty),
                ] {
                    for (a, v) in m.iter_mut().zip(&pilot[y * grid + x]) {
                        *a += w * v;
                    }
                }
                // Shrink the pixel's relative efficiency curve toward the image's: each is the
                // cost-weighted moment over its minimum (≥ 1, 1 at its best c), and the pixel
                // takes the c minimising their sum.
                let (Some(local), Some(image)) = (relative_curve(&m), global_curve.as_ref()) else {
                    return global;
                };
                let mut both = [0.0f64; BRDF_FRACTIONS.len()];
                for ((b, l), g) in both.iter_mut().zip(&local).zip(image) {
                    *b = l + g;
                }
                best_fraction_of_costed(&both).unwrap_or(global)
            })
            .collect();
        BrdfFractionMap { size: n, fractions }
    }

    /// The BRDF-sample probability of pixel `(px, py)` (clamped into the image).
    pub fn at(&self, px: usize, py: usize) -> f64 {
        let n = self.size;
        self.fractions[py.min(n - 1) * n + px.min(n - 1)]
    }

    /// The mean fraction over the pixels on the sphere (for reports).
    pub fn mean_on_sphere(&self) -> f64 {
        let n = self.size;
        let (mut s, mut k) = (0.0, 0usize);
        for py in 0..n {
            for px in 0..n {
                if pixel_normal(px, py, n).is_some() {
                    s += self.at(px, py);
                    k += 1;
                }
            }
        }
        if k > 0 { s / k as f64 } else { f64::NAN }
    }
}

/// Radiance estimate of one pixel (linear RGB) from `spp` samples of its own stream
/// ([`Strategy::MisMixture`] uses `options.brdf_fraction`, 0.5 when `None`: [`render_env`]
/// resolves it first).
pub fn pixel_radiance(
    sampler: &TableSampler,
    env: &EnvMap,
    env_sampler: &EnvSampler,
    normal: DVec3,
    options: &PathTraceOptions,
    rng: &mut SplitMix64,
) -> [f64; 3] {
    let (t, b, n) = shading_frame(normal);
    let to_local = |v: DVec3| DVec3::new(v.dot(t), v.dot(b), v.dot(n));
    let to_world = |v: DVec3| t * v.x + b * v.y + n * v.z;
    let wo = to_local(DVec3::Z);
    let strategy = options.strategy;
    if strategy == Strategy::MisMixture {
        // c > 0 keeps the mixture unbiased with the compensated environment density.
        let c = options.brdf_fraction.unwrap_or(0.5).clamp(1e-3, 1.0);
        let mut acc = [0.0f64; 3];
        for _ in 0..options.spp {
            let u = rng.next_2d();
            if u[0] < c {
                let u = [(u[0] / c).min(1.0 - f64::EPSILON / 2.0), u[1]];
                if let Some(s) = sampler.sample(wo, u) {
                    let wi_world = to_world(s.wi_local);
                    let (le, pe) = env_sampler.radiance_and_pdf(MIXTURE_ENV, env, wi_world);
                    let p = c * s.pdf + (1.0 - c) * pe;
                    let k = s.wi_local.z / p;
                    for c in 0..3 {
                        acc[c] += s.value_rgb[c] as f64 * le[c] as f64 * k;
                    }
                }
            } else {
                let u = [((u[0] - c) / (1.0 - c)).min(1.0 - f64::EPSILON / 2.0), u[1]];
                if let Some(l) = env_sampler.sample_from(MIXTURE_ENV, env, u) {
                    let wi = to_local(l.dir_world);
                    if wi.z > 0.0 {
                        let f = sampler.eval(wo, wi);
                        let p = c * sampler.pdf(wo, wi) + (1.0 - c) * l.pdf;
                        let k = wi.z / p;
                        for c in 0..3 {
                            acc[c] += f[c] as f64 * l.radiance_rgb[c] as f64 * k;
                        }
                    }
                }
            }
        }
        let inv = 1.0 / options.spp.max(1) as f64;
        return acc.map(|v| v * inv);
    }
    let use_brdf = strategy != Strategy::Light;
    let use_light = strategy != Strategy::Brdf;
    let mut acc = [0.0f64; 3];
    for _ in 0..options.spp {
        if use_brdf {
            if let Some(s) = sampler.sample(wo, rng.next_2d()) {
                let wi_world = to_world(s.wi_local);
                let (le, w) = if use_light {
                    let (le, pe) = env_sampler.radiance_and_pdf(EnvDensity::Full, env, wi_world);
                    (le, mis_weight(strategy, s.pdf, pe))
                } else {
                    (env.radiance(wi_world), 1.0)
                };
                let k = w * s.wi_local.z / s.pdf;
                for c in 0..3 {
                    acc[c] += s.value_rgb[c] as f64 * le[c] as f64 * k;
                }
            }
        } else {
            // Keep the stream aligned between strategies.
            rng.next_2d();
        }
        if use_light {
            if let Some(l) = env_sampler.sample(env, rng.next_2d()) {
                let wi = to_local(l.dir_world);
                if wi.z > 0.0 {
                    let f = sampler.eval(wo, wi);
                    let w = if use_brdf {
                        mis_weight(strategy, l.pdf, sampler.pdf(wo, wi))
                    } else {
                        1.0
                    };
                    let k = w * wi.z / l.pdf;
                    for c in 0..3 {
                        acc[c] += f[c] as f64 * l.radiance_rgb[c] as f64 * k;
                    }
                }
            }
        } else {
            rng.next_2d();
        }
    }
    let inv = 1.0 / options.spp.max(1) as f64;
    acc.map(|v| v * inv)
}

/// Render the sphere under `env`; `progress(rows_done)` is called after each finished row (from
/// worker threads). [`Strategy::MisMixture`] without a fixed `brdf_fraction` runs the pilot of
/// [`choose_brdf_fraction`] first (one fraction for the image: on chrome the per-pixel
/// fractions of [`BrdfFractionMap`], available through [`render_env_with_fractions`], were
/// worse than it; see the README).
pub fn render_env(
    sampler: &TableSampler,
    env: &EnvMap,
    env_sampler: &EnvSampler,
    options: &PathTraceOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> LinearImage {
    let n = options.size.max(1);
    let mut options = *options;
    if options.strategy == Strategy::MisMixture && options.brdf_fraction.is_none() {
        options.brdf_fraction = Some(choose_brdf_fraction(
            sampler,
            env,
            env_sampler,
            n,
            options.seed,
        ));
    }
    render_env_with_fractions(sampler, env, env_sampler, &options, None, progress)
}

/// [`render_env`] with the mixture's per-pixel fractions given (`fractions`, built for this
/// image size, overrides `options.brdf_fraction`; `None`: the options' fraction, 0.5 when
/// unset).
pub fn render_env_with_fractions(
    sampler: &TableSampler,
    env: &EnvMap,
    env_sampler: &EnvSampler,
    options: &PathTraceOptions,
    fractions: Option<&BrdfFractionMap>,
    progress: &(dyn Fn(usize) + Sync),
) -> LinearImage {
    let n = options.size.max(1);
    let map = fractions;
    let mut rgb = vec![[0.0f32; 3]; n * n];
    let mut mask = vec![false; n * n];
    let done = std::sync::atomic::AtomicUsize::new(0);
    rgb.par_chunks_mut(n)
        .zip(mask.par_chunks_mut(n))
        .enumerate()
        .for_each(|(py, (row, mrow))| {
            for px in 0..n {
                let Some(normal) = pixel_normal(px, py, n) else {
                    continue;
                };
                mrow[px] = true;
                let mut rng = SplitMix64::for_stream(options.seed, (py * n + px) as u64);
                let mut o = *options;
                if let Some(m) = &map {
                    o.brdf_fraction = Some(m.at(px, py));
                }
                let l = pixel_radiance(sampler, env, env_sampler, normal, &o, &mut rng);
                row[px] = [l[0] as f32, l[1] as f32, l[2] as f32];
            }
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(d);
        });
    LinearImage {
        width: n,
        height: n,
        rgb,
        mask,
        exposure_ev: options.exposure_ev,
    }
}

/// Relative RMS difference of two images over the pixels both cover:
/// `√(Σ|a − b|²) / √(Σ|b|²)` over all channels (`b` is the reference).
pub fn relative_rms(a: &LinearImage, reference: &LinearImage) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for i in 0..a.rgb.len().min(reference.rgb.len()) {
        if !(a.mask[i] && reference.mask[i]) {
            continue;
        }
        for c in 0..3 {
            let (x, y) = (a.rgb[i][c] as f64, reference.rgb[i][c] as f64);
            num += (x - y) * (x - y);
            den += y * y;
        }
    }
    if den > 0.0 {
        (num / den).sqrt()
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::render::{DirectionalLight, RenderOptions, render_table};
    use crate::sampling::SamplerOptions;
    use crate::{merl::Grid, table::BrdfTable, table::Interpolation};
    use std::sync::Arc;

    fn glossy() -> Arc<BrdfTable> {
        lobe_table(300, 20.0)
    }

    /// A diffuse base plus a θh lobe `a·cos^k θh` on the coarse grid.
    fn lobe_table(k: i32, amp: f32) -> Arc<BrdfTable> {
        let g = Grid::COARSE;
        let cells: Vec<[f32; 3]> = (0..g.cell_count())
            .map(|flat| {
                let a = g.cell_angles(g.cell(flat));
                let lobe = amp * a.theta_h_rad.cos().powi(k) as f32;
                [0.1 + lobe, 0.06 + lobe, 0.03 + lobe]
            })
            .collect();
        Arc::new(BrdfTable::from_rgb_cells(g, &cells))
    }

    #[test]
    fn bit_reproducible_across_thread_counts() {
        let s = TableSampler::new(glossy(), &SamplerOptions::default());
        let env = EnvMap::synthetic_sky(64, DVec3::new(0.3, 0.8, 0.5), 4.0, 200.0);
        let es = EnvSampler::new(&env);
        let o = PathTraceOptions {
            size: 24,
            spp: 4,
            seed: 7,
            ..Default::default()
        };
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| render_env(&s, &env, &es, &o, &|_| {}));
        let many = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap()
            .install(|| render_env(&s, &env, &es, &o, &|_| {}));
        assert_eq!(one, many);
    }

    #[test]
    fn disk_light_converges_to_the_directional_render() {
        // A broad lobe: the nearest-cell table is then nearly constant over the disk.
        let t = lobe_table(20, 2.0);
        let s = TableSampler::new(t.clone(), &SamplerOptions::default());
        let light = DirectionalLight::new(35.0, 50.0, std::f64::consts::PI);
        let reference = render_table(
            &t,
            Interpolation::Nearest,
            &RenderOptions {
                size: 32,
                lights: vec![light],
                exposure_ev: 0.0,
            },
        );
        let env = EnvMap::disk_light(2048, light.direction_world(), 0.25, light.irradiance);
        let es = EnvSampler::new(&env);
        let mut last = f64::INFINITY;
        for spp in [4, 16, 64, 256] {
            let img = render_env(
                &s,
                &env,
                &es,
                &PathTraceOptions {
                    size: 32,
                    spp,
                    ..Default::default()
                },
                &|_| {},
            );
            let e = relative_rms(&img, &reference);
            eprintln!("disk light, {spp} spp: relative RMS {e:.4}");
            assert!(e < last, "{spp}: {e}");
            last = e;
        }
        assert!(last < 0.05, "{last}");
    }
}
