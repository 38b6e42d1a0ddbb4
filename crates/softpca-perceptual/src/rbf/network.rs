//! The network itself: construction from parts, evaluation, gradients and output splitting.

use super::error::RbfError;
use ndarray::{Array2, ArrayView2};
use serde::{Deserialize, Serialize};

/// A trained normalised Gaussian RBF network (see the module docs for the formula).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfNetwork {
    pub(super) dim: usize,
    pub(super) outputs: usize,
    /// `n × dim`, row-major.
    pub(super) centres: Vec<f64>,
    /// `n` widths βk.
    pub(super) betas: Vec<f64>,
    /// `outputs × (n + 1)`, row-major: `[Θ0, Θ1 … Θn]` per output.
    pub(super) theta: Vec<f64>,
    /// σ the widths came from, when known (informational).
    #[serde(default)]
    pub(super) sigma: Option<f64>,
}

/// β of Serrano's convention: `1 / (2σ²)` (their file: σ = 10, β = 0.005).
pub fn beta_from_sigma(sigma: f64) -> f64 {
    1.0 / (2.0 * sigma * sigma)
}

impl RbfNetwork {
    /// Builds a network from its parts: `centres` is `n × dim` row-major, `betas` has `n` entries,
    /// `theta` is `outputs × (n + 1)` row-major with the bias first.
    pub fn from_parts(
        dim: usize,
        outputs: usize,
        centres: Vec<f64>,
        betas: Vec<f64>,
        theta: Vec<f64>,
    ) -> Result<Self, RbfError> {
        let net = RbfNetwork {
            dim,
            outputs,
            centres,
            betas,
            theta,
            sigma: None,
        };
        net.validate()?;
        Ok(net)
    }

    /// Checks sizes and finiteness (used after deserialising untrusted files too).
    pub fn validate(&self) -> Result<(), RbfError> {
        if self.dim == 0 || self.outputs == 0 {
            return Err(RbfError::Shape("zero input or output dimension".into()));
        }
        let n = self.betas.len();
        if n == 0 {
            return Err(RbfError::Shape("no centres".into()));
        }
        if self.centres.len() != n * self.dim {
            return Err(RbfError::Shape(format!(
                "{} centre values for {} centres of dimension {}",
                self.centres.len(),
                n,
                self.dim
            )));
        }
        if self.theta.len() != self.outputs * (n + 1) {
            return Err(RbfError::Shape(format!(
                "{} weights for {} outputs × ({} centres + bias)",
                self.theta.len(),
                self.outputs,
                n
            )));
        }
        if self
            .centres
            .iter()
            .chain(&self.theta)
            .any(|v| !v.is_finite())
        {
            return Err(RbfError::NotFinite("centre or weight".into()));
        }
        if self.betas.iter().any(|b| !b.is_finite() || *b <= 0.0) {
            return Err(RbfError::NotFinite("β (must be finite and > 0)".into()));
        }
        Ok(())
    }

    /// Records the σ the widths came from.
    pub fn with_sigma(mut self, sigma: f64) -> Self {
        self.sigma = Some(sigma);
        self
    }

    /// Input dimension.
    pub fn input_dim(&self) -> usize {
        self.dim
    }
    /// Number of outputs.
    pub fn output_dim(&self) -> usize {
        self.outputs
    }
    /// Number of centres (neurons).
    pub fn n_centres(&self) -> usize {
        self.betas.len()
    }
    /// σ, when known.
    pub fn sigma(&self) -> Option<f64> {
        self.sigma
    }
    /// Centre `k`.
    pub fn centre(&self, k: usize) -> &[f64] {
        &self.centres[k * self.dim..(k + 1) * self.dim]
    }
    /// The widths βk.
    pub fn betas(&self) -> &[f64] {
        &self.betas
    }
    /// Weights of output `o`: `[Θ0, Θ1 … Θn]`.
    pub fn theta(&self, o: usize) -> &[f64] {
        let w = self.n_centres() + 1;
        &self.theta[o * w..(o + 1) * w]
    }

    /// Whether `other` has the same centres and widths (so one ψ serves both).
    pub fn same_centres(&self, other: &RbfNetwork) -> bool {
        self.dim == other.dim && self.betas == other.betas && self.centres == other.centres
    }

    /// Normalised activations ψ at `x` into `psi` (length n). Panics if sizes differ (internal).
    pub(crate) fn activations(&self, x: &[f64], psi: &mut [f64]) {
        let mut max_e = f64::NEG_INFINITY;
        for (k, p) in psi.iter_mut().enumerate() {
            let c = self.centre(k);
            let d2: f64 = x.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum();
            let e = -self.betas[k] * d2;
            *p = e;
            if e > max_e {
                max_e = e;
            }
        }
        let mut s = 0.0;
        for p in psi.iter_mut() {
            *p = (*p - max_e).exp();
            s += *p;
        }
        let inv = 1.0 / s;
        for p in psi.iter_mut() {
            *p *= inv;
        }
    }

    /// Evaluates every output at `x` into `out`. `x` must have [`RbfNetwork::input_dim`] entries
    /// and `out` [`RbfNetwork::output_dim`] (checked; mismatches fill `out` with NaN).
    pub fn predict_into(&self, x: &[f64], out: &mut [f64]) {
        if x.len() != self.dim || out.len() != self.outputs {
            out.iter_mut().for_each(|o| *o = f64::NAN);
            return;
        }
        let n = self.n_centres();
        let mut buf = [0.0f64; 64];
        let mut heap;
        let psi: &mut [f64] = if n <= buf.len() {
            &mut buf[..n]
        } else {
            heap = vec![0.0; n];
            &mut heap
        };
        self.activations(x, psi);
        for (o, out_o) in out.iter_mut().enumerate() {
            let th = self.theta(o);
            *out_o = th[0]
                + th[1..]
                    .iter()
                    .zip(psi.iter())
                    .map(|(t, p)| t * p)
                    .sum::<f64>();
        }
    }

    /// Evaluates every output at `x`.
    pub fn predict_vec(&self, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.outputs];
        self.predict_into(x, &mut out);
        out
    }

    /// The first output at `x` (the only one of an attribute network).
    pub fn predict_scalar(&self, x: &[f64]) -> f64 {
        if self.outputs == 1 {
            let mut o = [0.0];
            self.predict_into(x, &mut o);
            o[0]
        } else {
            self.predict_vec(x).first().copied().unwrap_or(f64::NAN)
        }
    }

    /// Predicts every row of `x` (`m × dim`) into an `m × outputs` array.
    pub fn predict_rows(&self, x: ArrayView2<f64>) -> Array2<f64> {
        let mut out = Array2::zeros((x.nrows(), self.outputs));
        for (row, mut o) in x.outer_iter().zip(out.outer_iter_mut()) {
            let xr: Vec<f64> = row.to_vec();
            let mut buf = vec![0.0; self.outputs];
            self.predict_into(&xr, &mut buf);
            o.assign(&ndarray::ArrayView1::from(&buf));
        }
        out
    }

    /// Gradient of the first output with respect to `x` into `grad` (length dim):
    /// `∂z/∂x = Σk Θk ψk (gk − ḡ)`, `gk = −2βk (x − ck)`, `ḡ = Σj ψj gj`.
    pub fn gradient_scalar(&self, x: &[f64], grad: &mut [f64]) {
        if x.len() != self.dim || grad.len() != self.dim {
            grad.iter_mut().for_each(|g| *g = f64::NAN);
            return;
        }
        let n = self.n_centres();
        let mut psi = vec![0.0; n];
        self.activations(x, &mut psi);
        let th = self.theta(0);
        let mut gbar = vec![0.0; self.dim];
        for (k, p) in psi.iter().enumerate() {
            let c = self.centre(k);
            for d in 0..self.dim {
                gbar[d] += p * (-2.0 * self.betas[k] * (x[d] - c[d]));
            }
        }
        grad.iter_mut().for_each(|g| *g = 0.0);
        for (k, p) in psi.iter().enumerate() {
            let c = self.centre(k);
            let w = th[k + 1] * p;
            for d in 0..self.dim {
                grad[d] += w * (-2.0 * self.betas[k] * (x[d] - c[d]) - gbar[d]);
            }
        }
    }

    /// Splits a multi-output network into single-output networks sharing the same centres.
    pub fn split_outputs(&self) -> Vec<RbfNetwork> {
        (0..self.outputs)
            .map(|o| RbfNetwork {
                dim: self.dim,
                outputs: 1,
                centres: self.centres.clone(),
                betas: self.betas.clone(),
                theta: self.theta(o).to_vec(),
                sigma: self.sigma,
            })
            .collect()
    }
}
