//! Pearson's χ² goodness-of-fit test of a direction sampler against its own density, the test
//! pbrt (`chi2test`) and Mitsuba 3 (`chi2.py`) run on every BSDF: draw many samples, histogram
//! them on a (cos θ, φ) grid of the upper hemisphere, integrate the claimed density over the same
//! cells (a fine polar quadrature about the direction where the density may peak), pool cells with fewer than 5 expected samples, and compute the p-value of the χ²
//! statistic. A sampler whose `pdf` is not the density it samples fails with p ≈ 0.
//!
//! Rejected samples (`None`) form one more cell whose expected count is `N·(1 − ∫pdf)`, so a
//! density that claims more or less mass than is actually produced also fails.
//!
//! ```
//! use brdf_core::sampling::chi2::{Chi2Options, chi2_test};
//! use brdf_core::bxdf::sample_cosine;
//! let r = chi2_test(
//!     &|u| Some(sample_cosine(u).0),
//!     &|wi| wi.z.max(0.0) / std::f64::consts::PI,
//!     &Chi2Options { samples: 100_000, ..Default::default() },
//! );
//! assert!(r.p_value > 0.01, "{r:?}");
//! assert!((r.pdf_integral - 1.0).abs() < 1e-3);
//! ```

use super::rng::SplitMix64;
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::{PI, TAU};

/// Parameters of [`chi2_test`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chi2Options {
    /// Cells along cos θ ∈ [0, 1].
    pub cos_theta_bins: usize,
    /// Cells along φ ∈ [0, 2π).
    pub phi_bins: usize,
    /// Number of samples.
    pub samples: usize,
    /// Seed of the sample sequence.
    pub seed: u64,
    /// Cells expecting fewer samples than this are pooled.
    pub min_expected: f64,
    /// Polar rings of the quadrature of the density (graded θ′ about the focus).
    pub quadrature_theta: usize,
    /// Points per ring of the quadrature.
    pub quadrature_phi: usize,
    /// Axis of the quadrature's polar coordinates: where the density may have a narrow peak
    /// (the mirror direction of `wo` for a tabulated BRDF); `None` is the normal.
    pub focus: Option<DVec3>,
}

impl Default for Chi2Options {
    fn default() -> Self {
        Chi2Options {
            cos_theta_bins: 32,
            phi_bins: 64,
            samples: 1_000_000,
            seed: 0x5eed,
            min_expected: 5.0,
            quadrature_theta: 3000,
            quadrature_phi: 2048,
            focus: None,
        }
    }
}

/// Result of [`chi2_test`].
#[derive(Clone, Debug, PartialEq)]
pub struct Chi2Report {
    /// The χ² statistic over the (pooled) cells.
    pub statistic: f64,
    /// Degrees of freedom (cells after pooling − 1).
    pub dof: usize,
    /// P-value of the statistic (upper tail of χ²(dof)); 0 when a sample fell where the density
    /// claims no mass at all.
    pub p_value: f64,
    /// ∫ pdf over the upper hemisphere (adaptive quadrature over the cells).
    pub pdf_integral: f64,
    /// Samples drawn.
    pub samples: usize,
    /// Samples the sampler rejected (`None`).
    pub rejected: usize,
    /// Samples that fell in a cell with zero integrated density.
    pub impossible: usize,
    /// The unpooled cells contributing most to the statistic, largest first:
    /// `(cos θ cell, φ cell, observed, expected)`; the rejected cell is `(usize::MAX, 0, …)`.
    pub worst_cells: Vec<(usize, usize, u64, f64)>,
}

/// Two unit vectors completing `n` (unit) to an orthonormal basis.
fn orthonormal_basis(n: DVec3) -> (DVec3, DVec3) {
    let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let t1 = n.cross(helper).normalize();
    (t1, n.cross(t1))
}

/// Run the test on a sampler `sample(u) -> wi` (for one fixed outgoing direction) and its claimed
/// solid-angle density `pdf(wi)`. Sampling and integration run in parallel; the result does not
/// depend on the thread count.
pub fn chi2_test(
    sample: &(dyn Fn([f64; 2]) -> Option<DVec3> + Sync),
    pdf: &(dyn Fn(DVec3) -> f64 + Sync),
    options: &Chi2Options,
) -> Chi2Report {
    let nc = options.cos_theta_bins.max(1);
    let np = options.phi_bins.max(1);
    let n = options.samples.max(1);
    let cells = nc * np;
    // Histogram (cell index nc·np = rejected), in fixed chunks with their own RNG streams.
    const CHUNK: usize = 1 << 16;
    let chunks = n.div_ceil(CHUNK);
    let hist: Vec<u64> = (0..chunks)
        .into_par_iter()
        .map(|ci| {
            let mut h = vec![0u64; cells + 1];
            let mut rng = SplitMix64::for_stream(options.seed, ci as u64);
            let count = CHUNK.min(n - ci * CHUNK);
            for _ in 0..count {
                match sample(rng.next_2d()) {
                    Some(w) if w.z > 0.0 => {
                        let w = w.normalize();
                        let ic = ((w.z * nc as f64) as usize).min(nc - 1);
                        let phi = w.y.atan2(w.x).rem_euclid(TAU);
                        let ip = ((phi / TAU * np as f64) as usize).min(np - 1);
                        h[ic * np + ip] += 1;
                    }
                    _ => h[cells] += 1,
                }
            }
            h
        })
        .reduce(
            || vec![0u64; cells + 1],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += y;
                }
                a
            },
        );
    // Expected cell probabilities: a midpoint quadrature of the density over the whole sphere in
    // polar coordinates (θ′, φ′) about the focus direction, each point's weight
    // `pdf·sin θ′·Δθ′·Δφ′` accumulated into the cell it falls in. θ′ is graded quadratically
    // (θ′ = π·x²), so rings around the focus as narrow as a table's first θh bins are resolved,
    // and far from it the spacing (≈ 2π/n) is small against the cells.
    let nf = n as f64;
    let axis = options
        .focus
        .and_then(|v| v.try_normalize())
        .unwrap_or(DVec3::Z);
    let (t1, t2) = orthonormal_basis(axis);
    let n_theta = options.quadrature_theta.max(8);
    let n_phi = options.quadrature_phi.max(8);
    let dphi = TAU / n_phi as f64;
    let probs: Vec<f64> = (0..n_theta)
        .into_par_iter()
        .map(|i| {
            let mut acc = vec![0.0f64; cells];
            for j in 0..n_phi {
                // Each point sits at its own offset inside the ring (a golden-ratio sequence
                // over φ′), so a cell boundary that coincides with a ring (the normal as
                // focus) is not crossed coherently by a whole ring of points.
                let r = ((j as f64 + 0.5) * 0.618_033_988_749_894_9).fract();
                let x = (i as f64 + r) / n_theta as f64;
                let a = PI * x * x;
                let w_ring = a.sin() * TAU * x / n_theta as f64 * dphi;
                let (st, ct) = a.sin_cos();
                let (sp, cp) = ((j as f64 + 0.5) * dphi).sin_cos();
                let w = axis * ct + (t1 * cp + t2 * sp) * st;
                if w.z <= 0.0 {
                    continue;
                }
                let p = pdf(w);
                if p <= 0.0 {
                    continue;
                }
                let ic = ((w.z * nc as f64) as usize).min(nc - 1);
                let phi = w.y.atan2(w.x).rem_euclid(TAU);
                let ip = ((phi / TAU * np as f64) as usize).min(np - 1);
                acc[ic * np + ip] += p * w_ring;
            }
            acc
        })
        .reduce(
            || vec![0.0f64; cells],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(b) {
                    *x += y;
                }
                a
            },
        );
    let pdf_integral: f64 = probs.iter().sum();

    let mut expected: Vec<(f64, u64)> = probs
        .iter()
        .map(|p| p * nf)
        .zip(hist.iter().copied())
        .collect();
    // The rejected cell's expectation comes from the quadrature's total, whose error may push it
    // to 0: it is never "impossible", only pooled.
    let rejected_expected = (1.0 - pdf_integral).max(0.0) * nf;
    expected.push((rejected_expected.max(f64::MIN_POSITIVE), hist[cells]));
    let mut worst: Vec<(usize, usize, u64, f64)> = expected
        .iter()
        .enumerate()
        .filter(|(_, (e, _))| *e >= options.min_expected)
        .map(|(c, &(e, o))| {
            let (ic, ip) = if c == cells {
                (usize::MAX, 0)
            } else {
                (c / np, c % np)
            };
            (ic, ip, o, e)
        })
        .collect();
    let dev = |x: &(usize, usize, u64, f64)| (x.2 as f64 - x.3).powi(2) / x.3;
    worst.sort_by(|a, b| dev(b).total_cmp(&dev(a)));
    worst.truncate(6);
    let mut impossible = 0usize;
    let mut stat = 0.0;
    let mut kept = 0usize;
    let (mut pool_e, mut pool_o) = (0.0f64, 0u64);
    expected.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Ascending order: the cells expecting fewer than `min_expected` come first and are pooled;
    // a pool still too small is merged into the smallest cell that stands alone.
    for (e, o) in expected {
        if e <= 0.0 {
            impossible += o as usize;
            continue;
        }
        if e < options.min_expected {
            pool_e += e;
            pool_o += o;
            continue;
        }
        let (mut e, mut o) = (e, o);
        if pool_e > 0.0 && pool_e < options.min_expected {
            e += pool_e;
            o += pool_o;
            (pool_e, pool_o) = (0.0, 0);
        } else if pool_e > 0.0 {
            stat += (pool_o as f64 - pool_e).powi(2) / pool_e;
            kept += 1;
            (pool_e, pool_o) = (0.0, 0);
        }
        stat += (o as f64 - e).powi(2) / e;
        kept += 1;
    }
    if pool_e > 0.0 {
        stat += (pool_o as f64 - pool_e).powi(2) / pool_e;
        kept += 1;
    }
    let dof = kept.saturating_sub(1);
    let p_value = if impossible > 0 {
        0.0
    } else if dof == 0 {
        1.0
    } else {
        gamma_q(dof as f64 / 2.0, stat / 2.0)
    };
    Chi2Report {
        statistic: stat,
        dof,
        p_value,
        pdf_integral,
        samples: n,
        rejected: hist[cells] as usize,
        impossible,
        worst_cells: worst,
    }
}

/// `∫ g(w) dω` over the sphere by the χ² test's quadrature: midpoints of a polar grid about
/// `axis` with `n_theta` rings graded quadratically (θ′ = π·x²) and `n_phi` points per ring.
/// Resolves a narrow peak at `axis` (e.g. a directional albedo `g = f·cos θi` about the mirror
/// direction, where a cosine-stratified quadrature misses a mirror-like lobe).
pub fn polar_quadrature(
    g: &(dyn Fn(DVec3) -> f64 + Sync),
    axis: DVec3,
    n_theta: usize,
    n_phi: usize,
) -> f64 {
    let axis = axis.try_normalize().unwrap_or(DVec3::Z);
    let (t1, t2) = orthonormal_basis(axis);
    let (n_theta, n_phi) = (n_theta.max(1), n_phi.max(1));
    let dphi = TAU / n_phi as f64;
    let rings: Vec<f64> = (0..n_theta)
        .into_par_iter()
        .map(|i| {
            let (x0, x1) = (i as f64 / n_theta as f64, (i + 1) as f64 / n_theta as f64);
            let (a0, a1) = (PI * x0 * x0, PI * x1 * x1);
            let w_ring = (a0.cos() - a1.cos()) * dphi;
            let (st, ct) = (0.5 * (a0 + a1)).sin_cos();
            let mut acc = 0.0;
            for j in 0..n_phi {
                let (sp, cp) = ((j as f64 + 0.5) * dphi).sin_cos();
                acc += g(axis * ct + (t1 * cp + t2 * sp) * st);
            }
            acc * w_ring
        })
        .collect();
    rings.iter().sum()
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms; |error| < 1e-13).
pub fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return (PI / (PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (TAU).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularized upper incomplete gamma function Q(a, x) = Γ(a, x)/Γ(a) (series below a + 1,
/// Lentz continued fraction above; Numerical Recipes §6.2).
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let ln_pre = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        let mut sum = 1.0 / a;
        let mut del = sum;
        let mut ap = a;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (1.0 - sum * ln_pre.exp()).clamp(0.0, 1.0)
    } else {
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (ln_pre.exp() * h).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_functions_match_known_values() {
        // Γ(5) = 24, Γ(½) = √π.
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - PI.sqrt().ln()).abs() < 1e-12);
        // Q(1, x) = e^{−x}; χ²(2 dof) upper tail at 2·x.
        for x in [0.1, 1.0, 3.0, 20.0] {
            assert!((gamma_q(1.0, x) - (-x).exp()).abs() < 1e-12, "{x}");
        }
        // χ²(10) 95th percentile is 18.307: Q(5, 9.1535) = 0.05.
        assert!((gamma_q(5.0, 18.307 / 2.0) - 0.05).abs() < 1e-4);
        // χ²(100) 99th percentile is 135.807.
        assert!((gamma_q(50.0, 135.807 / 2.0) - 0.01).abs() < 1e-4);
    }

    #[test]
    fn detects_a_wrong_density() {
        // Uniform hemisphere samples checked against the cosine density: must fail.
        let uniform = |u: [f64; 2]| {
            let z = u[0];
            let r = (1.0 - z * z).max(0.0).sqrt();
            let (s, c) = (TAU * u[1]).sin_cos();
            Some(DVec3::new(r * c, r * s, z))
        };
        let opts = Chi2Options {
            samples: 100_000,
            ..Default::default()
        };
        let bad = chi2_test(&uniform, &|w| w.z.max(0.0) / PI, &opts);
        assert!(bad.p_value < 1e-6, "{bad:?}");
        let good = chi2_test(
            &uniform,
            &|w| if w.z > 0.0 { 1.0 / TAU } else { 0.0 },
            &opts,
        );
        assert!(good.p_value > 0.01, "{good:?}");
        // A density that claims 10 % more mass than is sampled fails through the rejected cell.
        let half = |u: [f64; 2]| {
            if u[0] < 0.9 {
                uniform([u[0] / 0.9, u[1]])
            } else {
                None
            }
        };
        let r = chi2_test(&half, &|w| if w.z > 0.0 { 1.0 / TAU } else { 0.0 }, &opts);
        assert!(r.p_value < 1e-6 && r.rejected > 9000, "{r:?}");
        let ok = chi2_test(&half, &|w| if w.z > 0.0 { 0.9 / TAU } else { 0.0 }, &opts);
        assert!(ok.p_value > 0.01, "{ok:?}");
    }
}
