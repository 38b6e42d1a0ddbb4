//! The microfacet distribution the writer warps its tables by: an isotropic NDF `D(θm)` estimated
//! from the material's back-scattering, and the projected area `σ(θi) = ∫ D(m) max(0, ωi·m) dm`.
//!
//! **Estimate.** Dupuy et al. 2015 ("Extracting microfacet-based BRDF parameters from arbitrary
//! materials with power iterations"), the method Dupuy & Jakob 2018 use for the RGL database: in
//! the back-scattering configuration `ωi = ωo = k` a microfacet BRDF is `f(k, k) = F·D(k)·G1(k) /
//! (4 cos²θk)` with `G1(k) = cos θk / σ(k)`, so `D(k) ∝ f(k, k)·cos θk·σ(k)`: a positive linear
//! operator on `D` whose fixed point power iteration finds. It needs only the θd = 0 slice of a
//! table, which every measured table has, assumes nothing about the lobe's shape, and for a
//! microfacet material returns its NDF; for others it is a distribution whose peak follows the
//! material's highlight. Only the efficiency of the parameterisation depends on it: the file
//! stores `f·cos θo·4σ/D`, and readers multiply `D/(4σ)` back (the format's Jacobian flag), so any
//! positive `D` reproduces the BRDF at the table nodes.
//!
//! **Coverage.** The tables are warped by a mixture of three distributions: the estimate itself
//! (weight `1 − β − α`), so a highlight keeps the smooth microfacet reduction that makes its
//! core exact; the estimate's square root, renormalised (weight β, [`TEMPERED_FRACTION`] by
//! default), which halves its dynamic range in log space and so keeps nodes in the highlight's
//! tails, where a sharp material departs most from the microfacet model (a chrome's haze at large
//! θd); and the uniform distribution `1/π` (weight α, [`UNIFORM_FRACTION`]), so every direction
//! of the hemisphere has nodes. Warping by the estimate alone leaves a chrome's tails with a few
//! nodes; warping by its square root alone spreads a clear coat's peak over too many.
//!
//! `D` is piecewise linear in `u = √(2θ/π)` between `n` nodes `u_k = k/(n−1)` — exactly how
//! renderers interpolate the file's `ndf` table — and normalised so that `∫ D cos θm dm = 1`.

use std::f64::consts::PI;

/// Exponent of the tempered component of the mixture (see the module documentation).
pub const TEMPER_EXPONENT: f64 = 0.5;
/// Default weight of the tempered component of the mixture.
pub const TEMPERED_FRACTION: f64 = 0.4;
/// Default weight of the uniform component of the mixture.
pub const UNIFORM_FRACTION: f64 = 0.1;
/// Power iterations (the estimate converges in far fewer for every material tried).
const ITERATIONS: usize = 60;
/// Sub-intervals per node interval in the σ quadrature.
const QUADRATURE: usize = 8;

/// θ (radians) of node `k` of `n` on the `u = √(2θ/π)` axis.
pub fn node_theta_rad(k: usize, n: usize) -> f64 {
    let u = k as f64 / (n - 1) as f64;
    u * u * PI / 2.0
}

/// `∫₀^{2π} max(0, a + b·cos φ) dφ` for `b ≥ 0`.
fn clamped_cosine_integral(a: f64, b: f64) -> f64 {
    if a >= b {
        2.0 * PI * a
    } else if a <= -b {
        0.0
    } else {
        let phi0 = (-a / b).acos();
        2.0 * (a * phi0 + b * phi0.sin())
    }
}

/// The matrix `M` with `σ(θ_row) = Σ_k M[row][k]·D_k` for `D` piecewise linear in `u` on `n`
/// nodes, at the incidence angles `theta_rad`.
pub fn sigma_matrix(theta_rad: &[f64], n: usize) -> Vec<Vec<f64>> {
    let du = 1.0 / (n - 1) as f64;
    theta_rad
        .iter()
        .map(|&ti| {
            let (si, ci) = ti.sin_cos();
            let mut row = vec![0.0; n];
            for k in 0..n - 1 {
                for q in 0..QUADRATURE {
                    let t = (q as f64 + 0.5) / QUADRATURE as f64;
                    let u = (k as f64 + t) * du;
                    let theta_m = u * u * PI / 2.0;
                    let (sm, cm) = theta_m.sin_cos();
                    // dω = sin θ dθ dφ, dθ = π·u du.
                    let w = clamped_cosine_integral(ci * cm, si * sm) * sm * PI * u * du
                        / QUADRATURE as f64;
                    row[k] += (1.0 - t) * w;
                    row[k + 1] += t * w;
                }
            }
            row
        })
        .collect()
}

/// σ at `theta_rad` for the NDF `d` (node values).
pub fn sigma(d: &[f64], theta_rad: &[f64]) -> Vec<f64> {
    sigma_matrix(theta_rad, d.len())
        .iter()
        .map(|row| row.iter().zip(d).map(|(m, v)| m * v).sum())
        .collect()
}

/// The warping distribution at `n` nodes from the back-scattering luminance `retro(θ)` (`f(k, k)`
/// at θk): the NDF by power iteration mixed with its tempered self and the uniform distribution
/// by the given weights (clamped so the estimate keeps a weight ≥ 0), normalised (see the
/// module documentation).
pub fn estimate_ndf(
    retro: impl Fn(f64) -> f64,
    n: usize,
    [tempered_fraction, uniform_fraction]: [f64; 2],
) -> Vec<f64> {
    let thetas: Vec<f64> = (0..n).map(|k| node_theta_rad(k, n)).collect();
    let m = sigma_matrix(&thetas, n);
    let r: Vec<f64> = thetas
        .iter()
        .map(|&t| {
            let v = retro(t) * t.cos();
            if v.is_finite() { v.max(0.0) } else { 0.0 }
        })
        .collect();
    let uniform = vec![1.0 / PI; n];
    let normalise = |d: &mut Vec<f64>| {
        let s0: f64 = m[0].iter().zip(d.iter()).map(|(a, b)| a * b).sum();
        if s0 > 0.0 && s0.is_finite() {
            d.iter_mut().for_each(|v| *v /= s0);
            true
        } else {
            false
        }
    };
    let mut d = uniform.clone();
    for _ in 0..ITERATIONS {
        let s: Vec<f64> = m
            .iter()
            .map(|row| row.iter().zip(&d).map(|(a, b)| a * b).sum())
            .collect();
        let mut next: Vec<f64> = r.iter().zip(&s).map(|(a, b)| a * b).collect();
        if !normalise(&mut next) {
            // No back-scattering at all (an empty table): the uniform distribution.
            d = uniform.clone();
            break;
        }
        d = next;
    }
    let uniform_fraction = uniform_fraction.clamp(0.0, 1.0);
    let tempered_fraction = tempered_fraction.clamp(0.0, 1.0 - uniform_fraction);
    let mut tempered: Vec<f64> = d.iter().map(|v| v.powf(TEMPER_EXPONENT)).collect();
    normalise(&mut tempered);
    let mut mixed: Vec<f64> = d
        .iter()
        .zip(&tempered)
        .zip(&uniform)
        .map(|((e, t), u)| {
            (1.0 - uniform_fraction - tempered_fraction) * e
                + tempered_fraction * t
                + uniform_fraction * u
        })
        .collect();
    normalise(&mut mixed);
    mixed
}

#[cfg(test)]
mod tests {
    use super::*;

    /// GGX (Trowbridge–Reitz) NDF with roughness `alpha`.
    fn ggx(theta: f64, alpha: f64) -> f64 {
        let c2 = theta.cos().powi(2);
        let t = c2 * (alpha * alpha - 1.0) + 1.0;
        alpha * alpha / (PI * t * t)
    }

    #[test]
    fn sigma_of_uniform_and_ggx_match_closed_forms() {
        let n = 96;
        // Uniform D = 1/π: σ(θ) = (1 + cos θ)/2 (projected area of a hemisphere of facets).
        let d = vec![1.0 / PI; n];
        let thetas = [0.0, 0.5, 1.0, 1.4];
        for (s, &t) in sigma(&d, &thetas).iter().zip(&thetas) {
            assert!((s - (1.0 + t.cos()) / 2.0).abs() < 2e-3, "{s} at {t}");
        }
        // GGX: σ(θ) = cos θ·(1 + Λ(θ)), Λ = (−1 + √(1 + α² tan²θ))/2.
        let alpha = 0.3;
        let d: Vec<f64> = (0..n).map(|k| ggx(node_theta_rad(k, n), alpha)).collect();
        for (s, &t) in sigma(&d, &thetas).iter().zip(&thetas) {
            let lambda = (-1.0 + (1.0 + (alpha * t.tan()).powi(2)).sqrt()) / 2.0;
            let want = t.cos() * (1.0 + lambda);
            assert!((s - want).abs() < 0.01 * want, "{s} vs {want} at {t}");
        }
    }

    #[test]
    fn power_iteration_recovers_a_microfacet_ndf() {
        // Back-scattering of a GGX microfacet BRDF with G2(k,k) = G1(k), F = 1.
        let alpha = 0.25;
        let n = 96;
        let lambda = |t: f64| (-1.0 + (1.0 + (alpha * t.tan()).powi(2)).sqrt()) / 2.0;
        let retro = |t: f64| {
            let g1 = 1.0 / (1.0 + lambda(t));
            ggx(t, alpha) * g1 / (4.0 * t.cos().powi(2))
        };
        // Unmixed, the estimate is the NDF itself; fully tempered, its normalised square root.
        let d = estimate_ndf(retro, n, [0.0, 0.0]);
        let dt = estimate_ndf(retro, n, [1.0, 0.0]);
        let tempered: Vec<f64> = (0..n)
            .map(|k| ggx(node_theta_rad(k, n), alpha).powf(TEMPER_EXPONENT))
            .collect();
        let scale = sigma(&tempered, &[0.0])[0];
        for k in (0..n - 8).step_by(7) {
            let t = node_theta_rad(k, n);
            let want = ggx(t, alpha);
            assert!(
                (d[k] - want).abs() < 0.03 * want,
                "θ={t}: {} vs {want}",
                d[k]
            );
            let want = tempered[k] / scale;
            assert!(
                (dt[k] - want).abs() < 0.03 * want,
                "θ={t}: {} vs {want}",
                dt[k]
            );
        }
    }
}
