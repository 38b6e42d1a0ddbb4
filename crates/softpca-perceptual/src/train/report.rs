//! What the perceptual stage measured ([`PerceptualReport`]) and its text summary.

use super::rated::YAffineMap;
use crate::frontier::{FrontierGridPoint, FrontierScores, FrontierValidParams};
use crate::navigation::{Landing, NavigationMethod};
use crate::rbf::ValidationScores;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::BasisKind;

/// Validation of the chosen attribute networks of one basis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AttributeReport {
    /// The basis.
    pub basis: BasisKind,
    /// Chosen centres.
    pub n_centres: usize,
    /// Chosen σ.
    pub sigma: f64,
    /// Chosen ridge.
    pub ridge: f64,
    /// Grid points evaluated.
    pub grid_points: usize,
    /// Repeated 95/5 hold-out scores of the chosen configuration (per attribute, Table 1 order).
    pub holdout: ValidationScores,
    /// K-fold scores of the chosen configuration.
    pub kfold: ValidationScores,
    /// K-fold scores of Serrano's recipe (10 centres, σ = 10, no ridge) in these coordinates.
    pub serrano_recipe_kfold: ValidationScores,
    /// In-sample scores of the final networks (trained on all rows).
    pub in_sample: ValidationScores,
    /// Seconds the selection took.
    pub selection_seconds: f64,
}

/// SVM frontier report of one basis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrontierReport {
    /// The basis.
    pub basis: BasisKind,
    /// Chosen parameters.
    pub params: FrontierValidParams,
    /// Stratified K-fold scores of the chosen parameters.
    pub kfold: FrontierScores,
    /// Every grid point.
    pub grid: Vec<FrontierGridPoint>,
    /// Support vectors of the final SVM.
    pub support_vectors: usize,
    /// Fraction of random edit-like points where the SVM verdict and the exact specularity (from
    /// coordinates, ≥ threshold) disagree.
    pub edited_disagreement: f64,
    /// Of those points, how many the exact measure calls specular.
    pub edited_specular_fraction: f64,
    /// Points compared.
    pub edited_points: usize,
    /// Disagreement of the exact coordinate specularity with the table specularity on the rated
    /// set (the 5-PC approximation's own error at the frontier).
    pub exact_vs_table_disagreement: f64,
    /// Seconds to train the final SVM.
    pub train_seconds: f64,
}

/// Hull report of one basis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HullReport {
    /// The basis.
    pub basis: BasisKind,
    /// Points the hull was built on.
    pub points: usize,
    /// Facets.
    pub facets: usize,
    /// Vertices.
    pub vertices: usize,
    /// Qhull's build time (ms).
    pub build_ms: f64,
    /// Facets of the hull of all 406 rated BRDFs (for comparison).
    pub facets_all_rated: usize,
}

/// Table-level errors of one navigation path in one direction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavigationPathReport {
    /// Source basis.
    pub from: BasisKind,
    /// Path label (`reproject`, `affine`, `rbf-selected`, `rbf-paper`, …).
    pub path: String,
    /// Materials evaluated.
    pub materials: usize,
    /// Median log-space RMS between the table before and after navigation.
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub median: f64,
    /// Mean.
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub mean: f64,
    /// Worst.
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub worst: f64,
    /// Name of the worst material.
    pub worst_material: String,
    /// Fraction of landing points outside the target hull.
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub outside_hull: f64,
    /// Median table-level error when the landing point is projected into the hull.
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub median_projected_into_hull: f64,
    /// Median distance (pcL/100) moved by that projection, over points outside (0 if none).
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub median_hull_distance: f64,
    /// Median time per navigation (µs), excluding the error evaluation.
    #[serde(deserialize_with = "crate::rbf::nan_serde::f64_or_nan")]
    pub time_us: f64,
}

/// Navigation network report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavigationNetReport {
    /// Source basis.
    pub from: BasisKind,
    /// Chosen centres, σ, ridge.
    pub chosen: (usize, f64, f64),
    /// Hold-out scores (coordinate RMSE in pcL/100 per output) of the chosen configuration.
    pub holdout: ValidationScores,
    /// Hold-out scores of the paper's configuration.
    pub paper_holdout: ValidationScores,
}

/// The navigation section of the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavigationReport {
    /// Every (direction, path).
    pub paths: Vec<NavigationPathReport>,
    /// The RBF networks' selection.
    pub nets: Vec<NavigationNetReport>,
    /// Largest |affine − reproject| coefficient difference over the evaluated materials.
    pub affine_vs_reproject_max_coeff_diff: f64,
    /// The default chosen and why.
    pub default_method: NavigationMethod,
    /// Landing policy chosen.
    pub landing: Landing,
    /// One-line justification.
    pub justification: String,
}

/// Everything the stage measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerceptualReport {
    /// The Y-space affine map of Serrano's coordinates into ours.
    pub affine_map: YAffineMap,
    /// Rated BRDFs (MERL, synthesised).
    pub rated: (usize, usize),
    /// Attribute-training rows (MERL, synthesised).
    pub training_rows: (usize, usize),
    /// Serrano's networks, in-sample mean RMSE on their own coordinates.
    pub serrano_nets_on_their_coords: f64,
    /// Serrano's networks, in-sample mean RMSE on our full-basis coordinates.
    pub serrano_nets_on_our_coords: f64,
    /// Per-attribute in-sample RMSE of Serrano's networks on our coordinates.
    pub serrano_nets_on_our_coords_per_attribute: Vec<f64>,
    /// Attribute networks, per basis.
    pub attributes: Vec<AttributeReport>,
    /// Frontiers, per basis.
    pub frontiers: Vec<FrontierReport>,
    /// Hulls, per basis.
    pub hulls: Vec<HullReport>,
    /// Navigation.
    pub navigation: NavigationReport,
    /// Seconds for the whole stage.
    pub seconds: f64,
}

impl PerceptualReport {
    /// A human-readable summary (what `softpca train` prints).
    pub fn to_text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let m = &self.affine_map;
        let _ = writeln!(
            s,
            "rated BRDFs: {} MERL (from tables) + {} synthesised (Serrano's pcL mapped by a Y-space \
             affine map, R² per PC {}; grey colour assumed)",
            self.rated.0,
            self.rated.1,
            m.r2_y.map(|v| format!("{v:.4}")).join("/")
        );
        let _ = writeln!(
            s,
            "Serrano's networks, in-sample mean RMSE: {:.4} on their coordinates, {:.4} on ours",
            self.serrano_nets_on_their_coords, self.serrano_nets_on_our_coords
        );
        for a in &self.attributes {
            let _ = writeln!(
                s,
                "{} attribute networks: {} centres, σ {}, ridge {:e}: 10×95/5 hold-out mean RMSE {:.4} \
                 (per-split {:.4}), {}-fold {:.4} (Serrano's recipe {:.4})",
                a.basis,
                a.n_centres,
                a.sigma,
                a.ridge,
                a.holdout.mean_rmse,
                a.holdout.mean_split_rmse,
                a.kfold.rmse.len().min(10),
                a.kfold.mean_rmse,
                a.serrano_recipe_kfold.mean_rmse
            );
        }
        for f in &self.frontiers {
            let _ = writeln!(
                s,
                "{} frontier SVM (ε {}, C {}): 10-fold accuracy {:.3}, balanced {:.3}; disagrees with \
                 the exact specularity on {:.1} % of {} edit-like points",
                f.basis,
                f.params.kernel_eps,
                f.params.c,
                f.kfold.accuracy,
                f.kfold.balanced_accuracy,
                100.0 * f.edited_disagreement,
                f.edited_points
            );
        }
        for h in &self.hulls {
            let _ = writeln!(
                s,
                "{} hull: {} facets, {} vertices of {} points, {:.1} ms",
                h.basis, h.facets, h.vertices, h.points, h.build_ms
            );
        }
        let n = &self.navigation;
        let _ = writeln!(
            s,
            "navigation default: {} (landing: {:?}); {}",
            n.default_method, n.landing, n.justification
        );
        s
    }
}
