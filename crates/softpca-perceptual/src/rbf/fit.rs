//! Training (linfa's shape): [`RbfParams`] → [`ParamGuard::check`] → [`RbfValidParams`] →
//! [`Fit::fit`]; k-means centres and the ridge least-squares output weights.

use super::error::RbfError;
use super::network::{RbfNetwork, beta_from_sigma};
use linfa::prelude::*;
use linfa_clustering::KMeans;
use nalgebra::DMatrix;
use ndarray::{Array2, ArrayView2};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256Plus;
use serde::{Deserialize, Serialize};

/// Checked training hyperparameters (see [`RbfParams`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfValidParams {
    pub(super) n_centres: usize,
    pub(super) sigma: f64,
    pub(super) ridge: f64,
    pub(super) seed: u64,
    pub(super) kmeans_runs: usize,
    pub(super) kmeans_max_iter: u64,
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

pub(super) fn check_xy(x: ArrayView2<f64>, y: ArrayView2<f64>) -> Result<(), RbfError> {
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
