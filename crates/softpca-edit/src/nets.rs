//! A flat, allocation-free copy of the 14 attribute networks of one basis for the optimiser's inner
//! loop: value and gradient of every network in one pass (the crate's
//! [`softpca_perceptual::networks::AttributeNetworks`] API evaluates them one call at a
//! time, allocating for gradients). Same formula as [`softpca_perceptual::rbf`]: normalised Gaussian RBF with
//! bias, `z = Θ0 + Σ Θk ψk`, `ψk = φk/Σφ`, `φk = exp(−βk‖x − ck‖²)`.
//!
//! # Shared centres
//! The trained networks of a basis share their centres and widths (k-means depends only on the
//! inputs), so the activations `ψ` — the exponentials, which dominate the cost — are computed once
//! for all 14 ([`FastNets::eval_weighted`]; measured on the MERL models, 100 centres: one
//! objective evaluation went from 14 × 100 to 100 exponentials). The optimiser never needs the 14
//! gradients one by one, only their weighted sum `Σa ca ∇za` (the objective is a weighted sum of
//! squared attribute errors), and with shared centres that is one pass over the centres:
//! `Σa ca ∇za = Σk (Σa ca (Θak − z̄a)) ψk (−2βk)(x − ck)`. Networks with different centres (tests,
//! foreign models) take the per-network path, with the same results.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::polytope::Vec5;
use softpca_basis::basis::NUM_COORDS;
use softpca_basis::mapping::exp_in_place;
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;
use softpca_perceptual::networks::AttributeNetworks;

#[derive(Clone, Debug)]
struct Net {
    centres: Vec<Vec5>,
    betas: Vec<f64>,
    bias: f64,
    weights: Vec<f64>,
}

/// The networks' common centres and widths, with the 14 output weights side by side per centre.
#[derive(Clone, Debug)]
struct Shared {
    centres: Vec<Vec5>,
    betas: Vec<f64>,
    bias: [f64; ATTRIBUTE_COUNT],
    /// `weights[k][a]`: Θ of attribute `a` at centre `k`.
    weights: Vec<[f64; ATTRIBUTE_COUNT]>,
}

/// Centres handled on the stack; more fall back to a heap buffer (one allocation per call).
const STACK_CENTRES: usize = 256;

/// The 14 networks of one basis, flattened.
#[derive(Clone, Debug)]
pub struct FastNets {
    nets: Vec<Net>,
    shared: Option<Shared>,
    max_centres: usize,
}

/// Unnormalised activations `φk·e^{m}` of `centres`/`betas` at `x` into `e`, and their sum (the
/// largest exponent is subtracted first, so the sum is ≥ 1 and never overflows).
#[inline]
fn activations(centres: &[Vec5], betas: &[f64], x: &Vec5, e: &mut [f64]) -> f64 {
    let mut max_e = f64::NEG_INFINITY;
    for k in 0..e.len() {
        let c = &centres[k];
        let mut d2 = 0.0;
        for d in 0..NUM_COORDS {
            let t = x[d] - c[d];
            d2 += t * t;
        }
        e[k] = -betas[k] * d2;
        max_e = max_e.max(e[k]);
    }
    let mut s = 0.0;
    for v in e.iter_mut() {
        *v -= max_e;
    }
    exp_in_place(e);
    for v in e.iter() {
        s += *v;
    }
    s
}

impl FastNets {
    /// Copy the networks (5-D inputs, single output, checked by [`AttributeNetworks::new`]).
    pub fn new(src: &AttributeNetworks) -> FastNets {
        let nets: Vec<Net> = src
            .nets
            .iter()
            .map(|n| {
                let k = n.n_centres();
                let centres = (0..k)
                    .map(|i| {
                        let c = n.centre(i);
                        let mut v = [0.0; NUM_COORDS];
                        for (d, o) in v.iter_mut().enumerate() {
                            *o = c.get(d).copied().unwrap_or(0.0);
                        }
                        v
                    })
                    .collect();
                let th = n.theta(0);
                Net {
                    centres,
                    betas: n.betas().to_vec(),
                    bias: th[0],
                    weights: th[1..].to_vec(),
                }
            })
            .collect();
        let max_centres = nets.iter().map(|n| n.betas.len()).max().unwrap_or(0);
        let shared = match nets.first() {
            Some(first)
                if nets.len() == ATTRIBUTE_COUNT
                    && nets
                        .iter()
                        .all(|n| n.centres == first.centres && n.betas == first.betas) =>
            {
                let k = first.betas.len();
                Some(Shared {
                    centres: first.centres.clone(),
                    betas: first.betas.clone(),
                    bias: std::array::from_fn(|a| nets[a].bias),
                    weights: (0..k)
                        .map(|i| std::array::from_fn(|a| nets[a].weights[i]))
                        .collect(),
                })
            }
            _ => None,
        };
        FastNets {
            nets,
            shared,
            max_centres,
        }
    }

    /// Whether the 14 networks share centres and widths (the fast path of
    /// [`FastNets::eval_weighted`]).
    pub fn shares_centres(&self) -> bool {
        self.shared.is_some()
    }

    /// Value of network `a` (index in `Attribute::ALL`) and, if `grad` is given, its gradient.
    #[inline]
    pub fn eval(&self, a: usize, x: &Vec5, grad: Option<&mut Vec5>) -> f64 {
        let net = &self.nets[a];
        let n = net.betas.len();
        let mut buf = [0.0f64; STACK_CENTRES];
        let mut heap;
        let e: &mut [f64] = if n <= buf.len() {
            &mut buf[..n]
        } else {
            heap = vec![0.0; n];
            &mut heap
        };
        let s = activations(&net.centres, &net.betas, x, e);
        let mut z = 0.0;
        for k in 0..n {
            z += net.weights[k] * e[k];
        }
        let inv = 1.0 / s;
        let zbar = z * inv;
        if let Some(g) = grad {
            // ∂z/∂x = Σk (Θk − z̄) ψk gk, gk = −2βk(x − ck).
            *g = [0.0; NUM_COORDS];
            for k in 0..n {
                let w = (net.weights[k] - zbar) * e[k] * inv * (-2.0 * net.betas[k]);
                let c = &net.centres[k];
                for d in 0..NUM_COORDS {
                    g[d] += w * (x[d] - c[d]);
                }
            }
        }
        net.bias + zbar
    }

    /// The values of the networks in `want` at `x` (0 for the others), and the weighted sum of
    /// their gradients `Σa ca ∇za` for the weights `c = coef(values)` (0 outside `want`). One pass
    /// over the shared centres when the networks share them (see the module docs).
    pub fn eval_weighted<F>(
        &self,
        x: &Vec5,
        want: &[bool; ATTRIBUTE_COUNT],
        coef: F,
    ) -> ([f64; ATTRIBUTE_COUNT], Vec5)
    where
        F: FnOnce(&[f64; ATTRIBUTE_COUNT]) -> [f64; ATTRIBUTE_COUNT],
    {
        let Some(sh) = &self.shared else {
            let mut v = [0.0; ATTRIBUTE_COUNT];
            let mut g = [[0.0; NUM_COORDS]; ATTRIBUTE_COUNT];
            for a in 0..ATTRIBUTE_COUNT {
                if want[a] {
                    v[a] = self.eval(a, x, Some(&mut g[a]));
                }
            }
            let c = coef(&v);
            let mut grad = [0.0; NUM_COORDS];
            for a in 0..ATTRIBUTE_COUNT {
                if want[a] && c[a] != 0.0 {
                    for d in 0..NUM_COORDS {
                        grad[d] += c[a] * g[a][d];
                    }
                }
            }
            return (v, grad);
        };
        let n = sh.betas.len();
        let mut buf = [0.0f64; STACK_CENTRES];
        let mut heap;
        let e: &mut [f64] = if n <= buf.len() {
            &mut buf[..n]
        } else {
            heap = vec![0.0; n];
            &mut heap
        };
        let inv = 1.0 / activations(&sh.centres, &sh.betas, x, e);
        // ψ, then z̄a = Σk Θak ψk for every attribute at once (14 lanes per centre).
        let mut zbar = [0.0; ATTRIBUTE_COUNT];
        for k in 0..n {
            e[k] *= inv;
            let w = &sh.weights[k];
            let p = e[k];
            for a in 0..ATTRIBUTE_COUNT {
                zbar[a] += w[a] * p;
            }
        }
        let mut v = [0.0; ATTRIBUTE_COUNT];
        for a in 0..ATTRIBUTE_COUNT {
            if want[a] {
                v[a] = sh.bias[a] + zbar[a];
            }
        }
        let mut c = coef(&v);
        let mut cz = 0.0;
        for a in 0..ATTRIBUTE_COUNT {
            if !want[a] {
                c[a] = 0.0;
            }
            cz += c[a] * zbar[a];
        }
        let mut grad = [0.0; NUM_COORDS];
        if c.iter().all(|&ca| ca == 0.0) {
            return (v, grad);
        }
        for k in 0..n {
            let w = &sh.weights[k];
            let mut sk = -cz;
            for a in 0..ATTRIBUTE_COUNT {
                sk += c[a] * w[a];
            }
            let u = sk * e[k] * (-2.0 * sh.betas[k]);
            let ck = &sh.centres[k];
            for d in 0..NUM_COORDS {
                grad[d] += u * (x[d] - ck[d]);
            }
        }
        (v, grad)
    }

    /// The values of the networks in `want` at `x` (0 for the others).
    pub fn values(&self, x: &Vec5, want: &[bool; ATTRIBUTE_COUNT]) -> [f64; ATTRIBUTE_COUNT] {
        if self.shared.is_some() {
            return self.eval_weighted(x, want, |_| [0.0; ATTRIBUTE_COUNT]).0;
        }
        let mut out = [0.0; ATTRIBUTE_COUNT];
        for a in 0..ATTRIBUTE_COUNT {
            if want[a] {
                out[a] = self.eval(a, x, None);
            }
        }
        out
    }

    /// All 14 values.
    pub fn predict(&self, x: &Vec5) -> [f64; ATTRIBUTE_COUNT] {
        self.values(x, &[true; ATTRIBUTE_COUNT])
    }

    /// Largest number of centres of any network.
    pub fn max_centres(&self) -> usize {
        self.max_centres
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use softpca_perceptual::attributes::Attribute;
    use softpca_perceptual::rbf::RbfNetwork;

    /// 14 smooth synthetic networks with different centres and widths.
    pub(crate) fn synthetic_networks(seed: u64) -> AttributeNetworks {
        let mut s = seed;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let nets: Vec<RbfNetwork> = (0..ATTRIBUTE_COUNT)
            .map(|_| {
                let k = 6;
                let centres: Vec<f64> = (0..k * NUM_COORDS).map(|_| 0.6 * rnd()).collect();
                let betas: Vec<f64> = (0..k).map(|_| 1.0 + rnd().abs()).collect();
                let mut theta = vec![0.5];
                theta.extend((0..k).map(|_| 0.4 * rnd()));
                RbfNetwork::from_parts(NUM_COORDS, 1, centres, betas, theta).unwrap()
            })
            .collect();
        let arr: [RbfNetwork; ATTRIBUTE_COUNT] = nets.try_into().unwrap();
        AttributeNetworks::new(arr).unwrap()
    }

    /// 14 networks on shared centres and widths (like the trained ones), different weights.
    pub(crate) fn synthetic_shared_networks(seed: u64) -> AttributeNetworks {
        let mut s = seed;
        let mut rnd = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let k = 9;
        let centres: Vec<f64> = (0..k * NUM_COORDS).map(|_| 0.6 * rnd()).collect();
        let betas: Vec<f64> = (0..k).map(|_| 1.0 + rnd().abs()).collect();
        let nets: Vec<RbfNetwork> = (0..ATTRIBUTE_COUNT)
            .map(|_| {
                let mut theta = vec![0.5];
                theta.extend((0..k).map(|_| 0.4 * rnd()));
                RbfNetwork::from_parts(NUM_COORDS, 1, centres.clone(), betas.clone(), theta)
                    .unwrap()
            })
            .collect();
        let arr: [RbfNetwork; ATTRIBUTE_COUNT] = nets.try_into().unwrap();
        AttributeNetworks::new(arr).unwrap()
    }

    #[test]
    fn weighted_gradients_match_per_network_gradients_on_both_paths() {
        for (src, shared) in [
            (synthetic_shared_networks(4), true),
            (synthetic_networks(4), false),
        ] {
            let fast = FastNets::new(&src);
            assert_eq!(fast.shares_centres(), shared);
            let mut want = [true; ATTRIBUTE_COUNT];
            want[3] = false;
            want[10] = false;
            let coef: [f64; ATTRIBUTE_COUNT] = std::array::from_fn(|a| 0.3 - 0.05 * a as f64);
            for x in [[0.1, -0.2, 0.3, 0.0, 0.05], [0.5, 0.5, -0.5, 0.2, -0.1]] {
                let mut seen = None;
                let (v, g) = fast.eval_weighted(&x, &want, |v| {
                    seen = Some(*v);
                    coef
                });
                assert_eq!(seen, Some(v));
                let mut gw = [0.0; NUM_COORDS];
                for a in Attribute::ALL {
                    let i = a.index();
                    if !want[i] {
                        assert_eq!(v[i], 0.0);
                        continue;
                    }
                    assert!((v[i] - src.predict_one(a, &x)).abs() < 1e-12, "{a}");
                    let ga = src.gradient(a, &x);
                    for d in 0..NUM_COORDS {
                        gw[d] += coef[i] * ga[d];
                    }
                }
                for d in 0..NUM_COORDS {
                    assert!(
                        (g[d] - gw[d]).abs() < 1e-10,
                        "shared {shared}: {g:?} vs {gw:?}"
                    );
                }
                let p = fast.predict(&x);
                for a in Attribute::ALL {
                    assert!((p[a.index()] - src.predict_one(a, &x)).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn matches_the_crate_networks_and_their_gradients() {
        let src = synthetic_networks(3);
        let fast = FastNets::new(&src);
        let pts = [
            [0.1, -0.2, 0.3, 0.0, 0.05],
            [0.5, 0.5, -0.5, 0.2, -0.1],
            [2.0, -3.0, 0.0, 1.0, 0.0],
        ];
        for x in &pts {
            for a in Attribute::ALL {
                let mut g = [0.0; NUM_COORDS];
                let v = fast.eval(a.index(), x, Some(&mut g));
                assert!((v - src.predict_one(a, x)).abs() < 1e-12);
                let want = src.gradient(a, x);
                for d in 0..NUM_COORDS {
                    assert!((g[d] - want[d]).abs() < 1e-10, "{a}: {g:?} vs {want:?}");
                    // And against central differences.
                    let mut xp = *x;
                    let mut xm = *x;
                    xp[d] += 1e-6;
                    xm[d] -= 1e-6;
                    let fd =
                        (fast.eval(a.index(), &xp, None) - fast.eval(a.index(), &xm, None)) / 2e-6;
                    assert!((fd - g[d]).abs() < 1e-6);
                }
            }
        }
    }
}
