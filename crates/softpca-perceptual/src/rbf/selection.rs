//! Validation and model selection: scores, the paper's repeated hold-out, K-fold and the grid
//! search over centres × σ × ridge.

use super::error::RbfError;
use super::fit::{RbfParams, RbfValidParams, check_xy, kmeans_centres};
use super::network::RbfNetwork;
use super::scores::ValidationScores;
use linfa::prelude::*;
use ndarray::{Array2, ArrayView2, Axis};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_xoshiro::Xoshiro256Plus;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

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
