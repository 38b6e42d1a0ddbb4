//! The hyperparameters of the perceptual stage.

use crate::rbf::SelectionGrid;
use serde::{Deserialize, Serialize};

/// Hyperparameters of the stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerceptualParams {
    /// Grid and protocol for the attribute networks (paper: 10 × 95 %/5 % splits).
    pub attribute_grid: SelectionGrid,
    /// Folds of the cross-validation reported beside the hold-out.
    pub cv_folds: usize,
    /// Kernel ε values tried for the SVMs.
    pub frontier_eps: Vec<f64>,
    /// C values tried for the SVMs.
    pub frontier_c: Vec<f64>,
    /// Class-balanced SVM weights.
    pub frontier_balanced: bool,
    /// Grid for the navigation networks.
    pub navigation_grid: SelectionGrid,
    /// The paper's navigation network (centres, σ), trained and reported beside the selected one.
    pub navigation_paper: (usize, f64),
    /// Materials with table specularity below this are "near the frontier" for the navigation
    /// evaluation.
    pub near_frontier_specularity: f64,
    /// Random edit-like points per basis for the SVM vs exact-specularity comparison.
    pub edited_points: usize,
    /// Seed of everything random.
    pub seed: u64,
}

impl Default for PerceptualParams {
    fn default() -> Self {
        PerceptualParams {
            attribute_grid: SelectionGrid {
                centres: vec![5, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60, 80, 100],
                ..SelectionGrid::default()
            },
            cv_folds: 10,
            frontier_eps: vec![0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0],
            frontier_c: vec![0.1, 1.0, 10.0, 100.0, 1000.0],
            frontier_balanced: true,
            navigation_grid: SelectionGrid {
                centres: vec![10, 25, 50, 100],
                sigmas: vec![0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 100.0],
                ridges: vec![1e-8, 1e-4],
                repetitions: 10,
                validation_fraction: 0.05,
                seed: 4242,
            },
            navigation_paper: (100, 100.0),
            near_frontier_specularity: 2.0,
            edited_points: 4000,
            seed: 2017,
        }
    }
}
