//! A flat, allocation-free copy of the 14 attribute networks of one basis for the optimiser's inner
//! loop: value and gradient of every network in one pass (the crate's
//! [`AttributeNetworks`](crate::attributes::AttributeNetworks) API evaluates them one call at a
//! time, allocating for gradients). Same formula as [`crate::rbf`]: normalised Gaussian RBF with
//! bias, `z = Θ0 + Σ Θk ψk`, `ψk = φk/Σφ`, `φk = exp(−βk‖x − ck‖²)`.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::solver::{DIM, Vec5};
use crate::attributes::{ATTRIBUTE_COUNT, AttributeNetworks};

#[derive(Clone, Debug)]
struct Net {
    centres: Vec<Vec5>,
    betas: Vec<f64>,
    bias: f64,
    weights: Vec<f64>,
}

/// The 14 networks of one basis, flattened.
#[derive(Clone, Debug)]
pub struct FastNets {
    nets: Vec<Net>,
    max_centres: usize,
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
                        let mut v = [0.0; DIM];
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
        FastNets { nets, max_centres }
    }

    /// Value of network `a` (index in `Attribute::ALL`) and, if `grad` is given, its gradient.
    #[inline]
    pub fn eval(&self, a: usize, x: &Vec5, grad: Option<&mut Vec5>) -> f64 {
        let net = &self.nets[a];
        let n = net.betas.len();
        let mut buf = [0.0f64; 128];
        let mut heap;
        let e: &mut [f64] = if n <= buf.len() {
            &mut buf[..n]
        } else {
            heap = vec![0.0; n];
            &mut heap
        };
        let mut max_e = f64::NEG_INFINITY;
        for k in 0..n {
            let c = &net.centres[k];
            let mut d2 = 0.0;
            for d in 0..DIM {
                let t = x[d] - c[d];
                d2 += t * t;
            }
            e[k] = -net.betas[k] * d2;
            max_e = max_e.max(e[k]);
        }
        let mut s = 0.0;
        let mut z = 0.0;
        for k in 0..n {
            let p = (e[k] - max_e).exp();
            e[k] = p;
            s += p;
            z += net.weights[k] * p;
        }
        let inv = 1.0 / s;
        let zbar = z * inv;
        if let Some(g) = grad {
            // ∂z/∂x = Σk (Θk − z̄) ψk gk, gk = −2βk(x − ck).
            *g = [0.0; DIM];
            for k in 0..n {
                let w = (net.weights[k] - zbar) * e[k] * inv * (-2.0 * net.betas[k]);
                let c = &net.centres[k];
                for d in 0..DIM {
                    g[d] += w * (x[d] - c[d]);
                }
            }
        }
        net.bias + zbar
    }

    /// All 14 values.
    pub fn predict(&self, x: &Vec5) -> [f64; ATTRIBUTE_COUNT] {
        let mut out = [0.0; ATTRIBUTE_COUNT];
        for (a, o) in out.iter_mut().enumerate() {
            *o = self.eval(a, x, None);
        }
        out
    }

    /// Largest number of centres of any network.
    pub fn max_centres(&self) -> usize {
        self.max_centres
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::attributes::Attribute;
    use crate::rbf::RbfNetwork;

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
                let centres: Vec<f64> = (0..k * DIM).map(|_| 0.6 * rnd()).collect();
                let betas: Vec<f64> = (0..k).map(|_| 1.0 + rnd().abs()).collect();
                let mut theta = vec![0.5];
                theta.extend((0..k).map(|_| 0.4 * rnd()));
                RbfNetwork::from_parts(DIM, 1, centres, betas, theta).unwrap()
            })
            .collect();
        let arr: [RbfNetwork; ATTRIBUTE_COUNT] = nets.try_into().unwrap();
        AttributeNetworks::new(arr).unwrap()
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
                let mut g = [0.0; DIM];
                let v = fast.eval(a.index(), x, Some(&mut g));
                assert!((v - src.predict_one(a, x)).abs() < 1e-12);
                let want = src.gradient(a, x);
                for d in 0..DIM {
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
