//! Normalised Gaussian RBF networks with bias, in Serrano et al.'s form (C. McCormick's RBFN code):
//!
//! ```text
//! φk = exp(−βk ‖x − ck‖²),   ψk = φk / Σj φj,   z = Θ0 + Σk Θk ψk,   βk = 1 / (2 σ²)
//! ```
//!
//! A network may have several outputs sharing the centres (the 5 → 5 navigation networks); an
//! attribute network has one. The normalisation is evaluated as a soft-max (the largest exponent is
//! subtracted first), which is the same function but never divides 0 by 0 far from every centre.
//!
//! Training follows linfa's shape: [`RbfParams`] → [`ParamGuard::check`] → [`RbfValidParams`] →
//! [`Fit::fit`] → [`RbfNetwork`]. Centres come from k-means (linfa-clustering, k-means++ init,
//! seeded), the widths from σ, the output weights from ridge-regularised least squares (nalgebra;
//! the bias is not penalised). Model selection: [`select`] runs the paper's protocol (repeated random
//! 95 % / 5 % splits) over a grid of centres × σ × ridge; [`k_fold`] gives a K-fold estimate.
//!
//! ```
//! use softpca_perceptual::rbf::{RbfParams, RbfNetwork};
//! use linfa::prelude::*;
//! use ndarray::Array2;
//! // Learn z = x0 + x1 on a small grid.
//! let x = Array2::from_shape_fn((64, 2), |(i, j)| if j == 0 { (i % 8) as f64 / 7.0 } else { (i / 8) as f64 / 7.0 });
//! let y = Array2::from_shape_fn((64, 1), |(i, _)| x[[i, 0]] + x[[i, 1]]);
//! let net: RbfNetwork = RbfParams::new(12, 0.4).ridge(1e-9).check().unwrap()
//!     .fit(&linfa::DatasetBase::new(x, y)).unwrap();
//! assert!((net.predict_scalar(&[0.5, 0.25]) - 0.75).abs() < 0.02);
//! ```

use linfa::prelude::*;
use linfa_clustering::KMeans;
use nalgebra::DMatrix;
use ndarray::{Array2, ArrayView2, Axis};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_xoshiro::Xoshiro256Plus;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use linfa::ParamGuard;
pub use linfa::traits::Fit;

/// Errors of RBF construction, training and evaluation.
#[derive(Debug, thiserror::Error)]
pub enum RbfError {
    /// Inconsistent sizes.
    #[error("RBF shape: {0}")]
    Shape(String),
    /// A hyperparameter is out of range.
    #[error("RBF parameter: {0}")]
    Parameter(String),
    /// Too few samples for the requested centres or folds.
    #[error("RBF training: {0}")]
    NotEnoughSamples(String),
    /// A value is NaN or infinite.
    #[error("RBF: non-finite {0}")]
    NotFinite(String),
    /// k-means failed.
    #[error("RBF k-means: {0}")]
    KMeans(String),
    /// The least-squares system could not be solved.
    #[error("RBF least squares: {0}")]
    Solve(String),
    /// An error from linfa.
    #[error(transparent)]
    Linfa(#[from] linfa::Error),
}

/// A trained normalised Gaussian RBF network (see the module docs for the formula).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfNetwork {
    dim: usize,
    outputs: usize,
    /// `n × dim`, row-major.
    centres: Vec<f64>,
    /// `n` widths βk.
    betas: Vec<f64>,
    /// `outputs × (n + 1)`, row-major: `[Θ0, Θ1 … Θn]` per output.
    theta: Vec<f64>,
    /// σ the widths came from, when known (informational).
    #[serde(default)]
    sigma: Option<f64>,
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

/// Checked training hyperparameters (see [`RbfParams`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfValidParams {
    n_centres: usize,
    sigma: f64,
    ridge: f64,
    seed: u64,
    kmeans_runs: usize,
    kmeans_max_iter: u64,
}

/// Training hyperparameters: number of centres, σ (β = 1/(2σ²)), ridge λ on the output weights
/// (bias unpenalised), k-means seed/runs/iterations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfParams(RbfValidParams);

impl RbfParams {
    /// `n_centres` neurons of width σ; ridge 1e-6, seed 0, 10 k-means runs of ≤ 300 iterations.
    pub fn new(n_centres: usize, sigma: f64) -> Self {
        RbfParams(RbfValidParams {
            n_centres,
            sigma,
            ridge: 1e-6,
            seed: 0,
            kmeans_runs: 10,
            kmeans_max_iter: 300,
        })
    }
    /// Ridge λ added to the normal equations of the output weights (not to the bias).
    pub fn ridge(mut self, ridge: f64) -> Self {
        self.0.ridge = ridge;
        self
    }
    /// Seed of k-means.
    pub fn seed(mut self, seed: u64) -> Self {
        self.0.seed = seed;
        self
    }
    /// Number of k-means restarts (the best inertia wins).
    pub fn kmeans_runs(mut self, runs: usize) -> Self {
        self.0.kmeans_runs = runs;
        self
    }
    /// Iteration cap of each k-means run.
    pub fn kmeans_max_iter(mut self, iters: u64) -> Self {
        self.0.kmeans_max_iter = iters;
        self
    }
}

impl ParamGuard for RbfParams {
    type Checked = RbfValidParams;
    type Error = RbfError;
    fn check_ref(&self) -> Result<&RbfValidParams, RbfError> {
        let p = &self.0;
        if p.n_centres == 0 {
            return Err(RbfError::Parameter("need at least one centre".into()));
        }
        if !(p.sigma.is_finite() && p.sigma > 0.0) {
            return Err(RbfError::Parameter(format!(
                "σ must be > 0, got {}",
                p.sigma
            )));
        }
        if !(p.ridge.is_finite() && p.ridge >= 0.0) {
            return Err(RbfError::Parameter(format!(
                "ridge must be ≥ 0, got {}",
                p.ridge
            )));
        }
        if p.kmeans_runs == 0 || p.kmeans_max_iter == 0 {
            return Err(RbfError::Parameter(
                "k-means needs ≥ 1 run and iteration".into(),
            ));
        }
        Ok(p)
    }
    fn check(self) -> Result<RbfValidParams, RbfError> {
        self.check_ref()?;
        Ok(self.0)
    }
}

impl RbfValidParams {
    /// Number of centres.
    pub fn n_centres(&self) -> usize {
        self.n_centres
    }
    /// σ.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }
    /// Ridge λ.
    pub fn ridge(&self) -> f64 {
        self.ridge
    }
    /// k-means seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// k-means centres of the rows of `x` (`n_centres × dim`).
    pub fn centres(&self, x: ArrayView2<f64>) -> Result<Array2<f64>, RbfError> {
        kmeans_centres(
            x,
            self.n_centres,
            self.seed,
            self.kmeans_runs,
            self.kmeans_max_iter,
        )
    }

    /// Fits output weights for given centres (the second half of [`Fit::fit`]).
    pub fn fit_with_centres(
        &self,
        centres: ArrayView2<f64>,
        x: ArrayView2<f64>,
        y: ArrayView2<f64>,
    ) -> Result<RbfNetwork, RbfError> {
        let beta = beta_from_sigma(self.sigma);
        let k = centres.nrows();
        let dim = centres.ncols();
        let net = RbfNetwork {
            dim,
            outputs: y.ncols(),
            centres: centres.iter().copied().collect(),
            betas: vec![beta; k],
            theta: vec![0.0; y.ncols() * (k + 1)],
            sigma: Some(self.sigma),
        };
        let h = design_matrix(&net, x);
        let theta = ridge_solve(&h, y, self.ridge)?;
        Ok(RbfNetwork { theta, ..net })
    }
}

fn check_xy(x: ArrayView2<f64>, y: ArrayView2<f64>) -> Result<(), RbfError> {
    if x.nrows() != y.nrows() {
        return Err(RbfError::Shape(format!(
            "{} input rows but {} target rows",
            x.nrows(),
            y.nrows()
        )));
    }
    if x.ncols() == 0 || y.ncols() == 0 {
        return Err(RbfError::Shape("empty inputs or targets".into()));
    }
    if x.iter().chain(y.iter()).any(|v| !v.is_finite()) {
        return Err(RbfError::NotFinite("training input or target".into()));
    }
    Ok(())
}

impl Fit<Array2<f64>, Array2<f64>, RbfError> for RbfValidParams {
    type Object = RbfNetwork;
    fn fit(&self, dataset: &DatasetBase<Array2<f64>, Array2<f64>>) -> Result<RbfNetwork, RbfError> {
        let x = dataset.records().view();
        let y = dataset.targets().view();
        check_xy(x, y)?;
        let centres = self.centres(x)?;
        self.fit_with_centres(centres.view(), x, y)
    }
}

/// k-means centres (linfa-clustering, k-means++ init, Xoshiro256+ seeded by `seed`).
pub fn kmeans_centres(
    x: ArrayView2<f64>,
    k: usize,
    seed: u64,
    runs: usize,
    max_iter: u64,
) -> Result<Array2<f64>, RbfError> {
    if k > x.nrows() {
        return Err(RbfError::NotEnoughSamples(format!(
            "{} centres requested from {} samples",
            k,
            x.nrows()
        )));
    }
    if k == x.nrows() {
        return Ok(x.to_owned());
    }
    let rng = Xoshiro256Plus::seed_from_u64(seed);
    let ds = DatasetBase::from(x.to_owned());
    let model = KMeans::params_with_rng(k, rng)
        .n_runs(runs)
        .max_n_iterations(max_iter)
        .tolerance(1e-8)
        .fit(&ds)
        .map_err(|e| RbfError::KMeans(e.to_string()))?;
    let c = model.centroids().to_owned();
    if c.iter().any(|v| !v.is_finite()) {
        return Err(RbfError::KMeans("non-finite centroid".into()));
    }
    Ok(c)
}

/// `[1, ψ1 … ψn]` for each row of `x`.
fn design_matrix(net: &RbfNetwork, x: ArrayView2<f64>) -> DMatrix<f64> {
    let n = net.n_centres();
    let mut h = DMatrix::zeros(x.nrows(), n + 1);
    let mut psi = vec![0.0; n];
    for (i, row) in x.outer_iter().enumerate() {
        let xr: Vec<f64> = row.to_vec();
        net.activations(&xr, &mut psi);
        h[(i, 0)] = 1.0;
        for k in 0..n {
            h[(i, k + 1)] = psi[k];
        }
    }
    h
}

/// Solves `(HᵀH + λ·diag(0,1,…,1)) Θ = HᵀY` for every column of Y; returns Θ as
/// `outputs × (n+1)` row-major.
fn ridge_solve(h: &DMatrix<f64>, y: ArrayView2<f64>, ridge: f64) -> Result<Vec<f64>, RbfError> {
    let p = h.ncols();
    let ht = h.transpose();
    let mut a = &ht * h;
    // A tiny floor keeps the system definite: ψ sums to 1, so the bias column is in the span of
    // the others and λ = 0 would leave a null direction.
    let lam = ridge.max(1e-12 * (a.trace() / p as f64).max(1e-300));
    for j in 1..p {
        a[(j, j)] += lam;
    }
    let ym = DMatrix::from_fn(y.nrows(), y.ncols(), |i, j| y[[i, j]]);
    let rhs = &ht * ym;
    let sol = match a.clone().cholesky() {
        Some(ch) => ch.solve(&rhs),
        None => a
            .svd(true, true)
            .solve(&rhs, 1e-14)
            .map_err(|e| RbfError::Solve(e.to_string()))?,
    };
    if sol.iter().any(|v| !v.is_finite()) {
        return Err(RbfError::Solve("non-finite weights".into()));
    }
    let mut theta = Vec::with_capacity(p * y.ncols());
    for o in 0..y.ncols() {
        theta.extend(sol.column(o).iter().copied());
    }
    Ok(theta)
}

/// Serde helpers: JSON has no NaN (serde_json writes it as `null`); these read `null` back as NaN.
pub mod nan_serde {
    use serde::{Deserialize, Deserializer};

    /// An `f64` that may be `null` (→ NaN).
    pub fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }

    /// A `Vec<f64>` whose entries may be `null` (→ NaN).
    pub fn vec_f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Option<f64>>::deserialize(d)?
            .into_iter()
            .map(|v| v.unwrap_or(f64::NAN))
            .collect())
    }
}

/// Validation scores of one configuration, per output and averaged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValidationScores {
    /// RMSE per output over all pooled held-out predictions.
    #[serde(deserialize_with = "nan_serde::vec_f64_or_nan")]
    pub rmse: Vec<f64>,
    /// Pearson correlation per output between pooled held-out predictions and targets.
    #[serde(deserialize_with = "nan_serde::vec_f64_or_nan")]
    pub correlation: Vec<f64>,
    /// Mean of [`ValidationScores::rmse`] over outputs (the selection criterion).
    #[serde(deserialize_with = "nan_serde::f64_or_nan")]
    pub mean_rmse: f64,
    /// Mean over outputs and splits of the per-split RMSE (a second convention, slightly lower).
    #[serde(deserialize_with = "nan_serde::f64_or_nan")]
    pub mean_split_rmse: f64,
    /// Number of held-out predictions pooled per output.
    pub n_predictions: usize,
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    if a.len() < 2 {
        return f64::NAN;
    }
    let ma = a.iter().sum::<f64>() / n;
    let mb = b.iter().sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa <= 0.0 || sbb <= 0.0 {
        return f64::NAN;
    }
    sab / (saa * sbb).sqrt()
}

/// Pooled held-out predictions → scores. `splits[s]` = (predictions, targets) per output, each a
/// `Vec<(pred, target)>`.
struct Pool {
    outputs: usize,
    pred: Vec<Vec<f64>>,
    targ: Vec<Vec<f64>>,
    split_rmse_sum: f64,
    n_splits: usize,
}

impl Pool {
    fn new(outputs: usize) -> Self {
        Pool {
            outputs,
            pred: vec![Vec::new(); outputs],
            targ: vec![Vec::new(); outputs],
            split_rmse_sum: 0.0,
            n_splits: 0,
        }
    }
    fn add_split(&mut self, pred: &Array2<f64>, targ: ArrayView2<f64>) {
        let mut s = 0.0;
        for o in 0..self.outputs {
            let mut se = 0.0;
            for i in 0..pred.nrows() {
                let p = pred[[i, o]];
                let t = targ[[i, o]];
                self.pred[o].push(p);
                self.targ[o].push(t);
                se += (p - t) * (p - t);
            }
            s += (se / pred.nrows().max(1) as f64).sqrt();
        }
        self.split_rmse_sum += s / self.outputs as f64;
        self.n_splits += 1;
    }
    fn scores(&self) -> ValidationScores {
        let rmse: Vec<f64> = (0..self.outputs)
            .map(|o| {
                let n = self.pred[o].len().max(1) as f64;
                (self.pred[o]
                    .iter()
                    .zip(&self.targ[o])
                    .map(|(p, t)| (p - t) * (p - t))
                    .sum::<f64>()
                    / n)
                    .sqrt()
            })
            .collect();
        let correlation = (0..self.outputs)
            .map(|o| pearson(&self.pred[o], &self.targ[o]))
            .collect();
        let mean_rmse = rmse.iter().sum::<f64>() / self.outputs as f64;
        ValidationScores {
            rmse,
            correlation,
            mean_rmse,
            mean_split_rmse: self.split_rmse_sum / self.n_splits.max(1) as f64,
            n_predictions: self.pred.first().map_or(0, Vec::len),
        }
    }
}

fn take_rows(a: ArrayView2<f64>, idx: &[usize]) -> Array2<f64> {
    a.select(Axis(0), idx)
}

/// Scores of a trained network on given data (in-sample or a test set).
pub fn evaluate(net: &RbfNetwork, x: ArrayView2<f64>, y: ArrayView2<f64>) -> ValidationScores {
    let mut pool = Pool::new(y.ncols());
    pool.add_split(&net.predict_rows(x), y);
    pool.scores()
}

/// Repeated random hold-out (the paper's protocol): `repetitions` times, `validation_fraction` of
/// the rows (at least 1) held out, the rest trained on.
pub fn repeated_holdout(
    params: &RbfValidParams,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    repetitions: usize,
    validation_fraction: f64,
    seed: u64,
) -> Result<ValidationScores, RbfError> {
    check_xy(x, y)?;
    let splits = holdout_splits(x.nrows(), repetitions, validation_fraction, seed)?;
    score_splits(params, x, y, &splits)
}

/// K-fold cross-validation over a seeded random permutation.
pub fn k_fold(
    params: &RbfValidParams,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    folds: usize,
    seed: u64,
) -> Result<ValidationScores, RbfError> {
    check_xy(x, y)?;
    let splits = kfold_splits(x.nrows(), folds, seed)?;
    score_splits(params, x, y, &splits)
}

/// (train, validation) index sets.
pub type Split = (Vec<usize>, Vec<usize>);

/// `repetitions` random splits holding out `round(n · fraction)` (≥ 1) rows each.
pub fn holdout_splits(
    n: usize,
    repetitions: usize,
    fraction: f64,
    seed: u64,
) -> Result<Vec<Split>, RbfError> {
    if !(fraction > 0.0 && fraction < 1.0) || repetitions == 0 || n < 2 {
        return Err(RbfError::Parameter(format!(
            "hold-out needs 0 < fraction < 1, ≥ 1 repetition, ≥ 2 rows (got {fraction}, {repetitions}, {n})"
        )));
    }
    let n_val = ((n as f64 * fraction).round() as usize).clamp(1, n - 1);
    let mut rng = Xoshiro256Plus::seed_from_u64(seed);
    Ok((0..repetitions)
        .map(|_| {
            let mut idx: Vec<usize> = (0..n).collect();
            idx.shuffle(&mut rng);
            let val = idx[..n_val].to_vec();
            let train = idx[n_val..].to_vec();
            (train, val)
        })
        .collect())
}

/// K folds of a seeded random permutation.
pub fn kfold_splits(n: usize, folds: usize, seed: u64) -> Result<Vec<Split>, RbfError> {
    if folds < 2 || folds > n {
        return Err(RbfError::Parameter(format!(
            "{folds}-fold cross-validation of {n} rows"
        )));
    }
    let mut rng = Xoshiro256Plus::seed_from_u64(seed);
    let mut idx: Vec<usize> = (0..n).collect();
    idx.shuffle(&mut rng);
    Ok((0..folds)
        .map(|f| {
            let lo = f * n / folds;
            let hi = (f + 1) * n / folds;
            let val = idx[lo..hi].to_vec();
            let train = idx[..lo].iter().chain(&idx[hi..]).copied().collect();
            (train, val)
        })
        .collect())
}

fn score_splits(
    params: &RbfValidParams,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
    splits: &[Split],
) -> Result<ValidationScores, RbfError> {
    let mut pool = Pool::new(y.ncols());
    for (s, (train, val)) in splits.iter().enumerate() {
        let xt = take_rows(x, train);
        let yt = take_rows(y, train);
        let p = RbfValidParams {
            seed: params.seed.wrapping_add(s as u64),
            ..params.clone()
        };
        let centres = p.centres(xt.view())?;
        let net = p.fit_with_centres(centres.view(), xt.view(), yt.view())?;
        let xv = take_rows(x, val);
        let yv = take_rows(y, val);
        pool.add_split(&net.predict_rows(xv.view()), yv.view());
    }
    Ok(pool.scores())
}

/// The grid and protocol of [`select`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SelectionGrid {
    /// Numbers of centres tried.
    pub centres: Vec<usize>,
    /// σ values tried.
    pub sigmas: Vec<f64>,
    /// Ridge values tried.
    pub ridges: Vec<f64>,
    /// Repetitions of the random split (paper: 10).
    pub repetitions: usize,
    /// Held-out fraction (paper: 5 %).
    pub validation_fraction: f64,
    /// Seed of the splits and of k-means.
    pub seed: u64,
}

impl Default for SelectionGrid {
    /// 5…60 centres × σ 0.1…10 × ridge 1e-8…1e-2, 10 × 95/5 splits.
    fn default() -> Self {
        SelectionGrid {
            centres: vec![5, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60],
            sigmas: vec![
                0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0,
            ],
            ridges: vec![1e-8, 1e-6, 1e-4, 1e-3, 1e-2],
            repetitions: 10,
            validation_fraction: 0.05,
            seed: 2017,
        }
    }
}

/// One grid point of a selection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridPoint {
    /// Centres.
    pub n_centres: usize,
    /// σ.
    pub sigma: f64,
    /// Ridge λ.
    pub ridge: f64,
    /// Its validation scores.
    pub scores: ValidationScores,
}

/// Result of [`select`]: every grid point and the best (lowest pooled mean RMSE).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// Every grid point, in grid order.
    pub points: Vec<GridPoint>,
    /// Index of the best point in [`Selection::points`].
    pub best: usize,
}

impl Selection {
    /// The best grid point.
    pub fn best(&self) -> &GridPoint {
        &self.points[self.best]
    }
    /// Training parameters of the best point (with the grid's seed).
    pub fn best_params(&self, seed: u64) -> RbfParams {
        let b = self.best();
        RbfParams::new(b.n_centres, b.sigma)
            .ridge(b.ridge)
            .seed(seed)
    }
}

/// Grid search with the paper's protocol: every (centres, σ, ridge) is scored on the same
/// `repetitions` random splits; k-means runs once per (split, centres) and is shared by all σ and
/// ridges. Parallel over centre counts.
pub fn select(
    grid: &SelectionGrid,
    x: ArrayView2<f64>,
    y: ArrayView2<f64>,
) -> Result<Selection, RbfError> {
    check_xy(x, y)?;
    if grid.centres.is_empty() || grid.sigmas.is_empty() || grid.ridges.is_empty() {
        return Err(RbfError::Parameter("empty selection grid".into()));
    }
    for s in &grid.sigmas {
        RbfParams::new(1, *s).check()?;
    }
    for r in &grid.ridges {
        RbfParams::new(1, 1.0).ridge(*r).check()?;
    }
    let splits = holdout_splits(
        x.nrows(),
        grid.repetitions,
        grid.validation_fraction,
        grid.seed,
    )?;
    let per_k: Vec<Result<Vec<GridPoint>, RbfError>> = grid
        .centres
        .par_iter()
        .map(|&k| {
            let mut pools: Vec<Pool> = (0..grid.sigmas.len() * grid.ridges.len())
                .map(|_| Pool::new(y.ncols()))
                .collect();
            for (s, (train, val)) in splits.iter().enumerate() {
                let xt = take_rows(x, train);
                let yt = take_rows(y, train);
                let xv = take_rows(x, val);
                let yv = take_rows(y, val);
                let centres =
                    kmeans_centres(xt.view(), k, grid.seed.wrapping_add(s as u64), 10, 300)?;
                for (si, &sigma) in grid.sigmas.iter().enumerate() {
                    for (ri, &ridge) in grid.ridges.iter().enumerate() {
                        let p = RbfParams::new(k, sigma).ridge(ridge).check()?;
                        let net = p.fit_with_centres(centres.view(), xt.view(), yt.view())?;
                        pools[si * grid.ridges.len() + ri]
                            .add_split(&net.predict_rows(xv.view()), yv.view());
                    }
                }
            }
            let mut pts = Vec::new();
            for (si, &sigma) in grid.sigmas.iter().enumerate() {
                for (ri, &ridge) in grid.ridges.iter().enumerate() {
                    pts.push(GridPoint {
                        n_centres: k,
                        sigma,
                        ridge,
                        scores: pools[si * grid.ridges.len() + ri].scores(),
                    });
                }
            }
            Ok(pts)
        })
        .collect();
    let mut points = Vec::new();
    for r in per_k {
        points.extend(r?);
    }
    let best = points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.scores.mean_rmse.is_finite())
        .min_by(|a, b| a.1.scores.mean_rmse.total_cmp(&b.1.scores.mean_rmse))
        .map(|(i, _)| i)
        .ok_or_else(|| RbfError::Solve("no grid point gave finite errors".into()))?;
    Ok(Selection { points, best })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toy(n: usize) -> (Array2<f64>, Array2<f64>) {
        let mut rng = Xoshiro256Plus::seed_from_u64(7);
        use rand::Rng;
        let x: Array2<f64> = Array2::from_shape_fn((n, 3), |_| rng.gen_range(-1.0..1.0));
        let y = Array2::from_shape_fn((n, 2), |(i, o)| {
            let r = x.row(i);
            if o == 0 {
                (r[0] * 2.0).sin() + 0.5 * r[1]
            } else {
                r[2] * r[2]
            }
        });
        (x, y)
    }

    #[test]
    fn beta_convention_matches_serrano_file() {
        assert!((beta_from_sigma(10.0) - 0.005).abs() < 1e-15);
    }

    #[test]
    fn fit_learns_smooth_function_and_generalises() {
        let (x, y) = toy(300);
        let p = RbfParams::new(60, 0.3).ridge(1e-8).check().unwrap();
        let net = p.fit(&DatasetBase::new(x.clone(), y.clone())).unwrap();
        let s = evaluate(&net, x.view(), y.view());
        assert!(s.mean_rmse < 0.05, "{s:?}");
        let cv = k_fold(&p, x.view(), y.view(), 5, 1).unwrap();
        assert!(cv.mean_rmse < 0.08, "{cv:?}");
        assert!(cv.correlation.iter().all(|c| *c > 0.95), "{cv:?}");
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let (x, y) = toy(100);
        let net = RbfParams::new(10, 0.5)
            .check()
            .unwrap()
            .fit(&DatasetBase::new(x, y))
            .unwrap();
        let x0 = [0.1, -0.3, 0.4];
        let mut g = [0.0; 3];
        net.gradient_scalar(&x0, &mut g);
        for d in 0..3 {
            let h = 1e-6;
            let mut a = x0;
            let mut b = x0;
            a[d] += h;
            b[d] -= h;
            let fd = (net.predict_scalar(&a) - net.predict_scalar(&b)) / (2.0 * h);
            assert!(
                (fd - g[d]).abs() < 1e-5 * (1.0 + fd.abs()),
                "{d}: {fd} vs {}",
                g[d]
            );
        }
    }

    #[test]
    fn far_points_stay_finite() {
        let net =
            RbfNetwork::from_parts(1, 1, vec![0.0, 1.0], vec![50.0, 50.0], vec![0.5, 1.0, 2.0])
                .unwrap();
        // exp(−50·100²) underflows for every centre; the soft-max form still gives the nearest one.
        assert!((net.predict_scalar(&[100.0]) - 2.5).abs() < 1e-12);
        assert!((net.predict_scalar(&[-100.0]) - 1.5).abs() < 1e-12);
    }

    #[test]
    fn bad_parameters_and_shapes_are_typed_errors() {
        assert!(RbfParams::new(0, 1.0).check().is_err());
        assert!(RbfParams::new(3, -1.0).check().is_err());
        assert!(RbfParams::new(3, 1.0).ridge(f64::NAN).check().is_err());
        assert!(RbfNetwork::from_parts(2, 1, vec![0.0; 3], vec![1.0], vec![0.0, 0.0]).is_err());
        let (x, y) = toy(5);
        let p = RbfParams::new(6, 1.0).check().unwrap();
        assert!(matches!(
            p.fit(&DatasetBase::new(x, y)),
            Err(RbfError::NotEnoughSamples(_))
        ));
    }

    #[test]
    fn selection_prefers_reasonable_width() {
        let (x, y) = toy(200);
        let grid = SelectionGrid {
            centres: vec![5, 25],
            sigmas: vec![0.02, 0.4],
            ridges: vec![1e-6],
            repetitions: 4,
            validation_fraction: 0.1,
            seed: 3,
        };
        let sel = select(&grid, x.view(), y.view()).unwrap();
        assert_eq!(sel.points.len(), 4);
        let b = sel.best();
        assert_eq!((b.n_centres, b.sigma), (25, 0.4), "{sel:?}");
    }
}
