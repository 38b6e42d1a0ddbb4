//! The perceptual stage of training (paper §3.2, §4.2, §5): everything that sits on top of the two
//! bases — the rated data set in both coordinate systems, the 14 attribute networks per basis, the
//! SVM frontiers, the convex hulls and the navigation models — with a report of every figure.
//!
//! [`train_perceptual`] takes the two trained bases and the 100 MERL materials' coordinates in both
//! ([`TrainedBases`], which the model set's training report holds) plus Serrano et al.'s files, and
//! returns [`PerceptualModels`], which the model set stores (`softpca::models::ModelSet::perceptual`).
//!
//! The rated set ([`build_rated_set`]) has 406 BRDFs:
//! - the 100 MERL materials: coordinates in both bases projected from their tables, specularity
//!   measured on their tables;
//! - Serrano's 306 synthesised BRDFs, whose tables nobody has: their published pcL is mapped into
//!   our full basis by an affine map fitted, in luminance (Y) space, on the MERL materials both sets
//!   share ([`YAffineMap`], R² reported); the colour of a synthesised BRDF is unknown, so each PC
//!   gets a* = b* = 0 (equal R, G, B); the table is reconstructed from the full basis, its
//!   specularity measured on it, and it is projected into the soft basis.
//!
//! Attribute networks are trained on the 346 rows of Serrano's training matrix (82 MERL + 264
//! synthesised) in each basis' coordinates.

use crate::attributes::{ATTRIBUTE_COUNT, Attribute, AttributeModels, AttributeNetworks};
use crate::frontier::{self, Frontier, FrontierGridPoint, FrontierParams, FrontierScores};
use crate::hull::ConvexHull;
use crate::navigation::{
    self, AffineNavigation, Landing, NavigationMethod, NavigationModels, RbfNavigation,
};
use crate::rbf::{self, Fit, ParamGuard, RbfNetwork, RbfParams, SelectionGrid, ValidationScores};
use crate::serrano::{self, MaterialId, SerranoPaths};
use linfa::DatasetBase;
use ndarray::Array2;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{Basis, BasisKind, Coefficients, NUM_COORDS, PerBasis};
use softpca_basis::lab;
use softpca_basis::specularity;
use std::time::Instant;

/// Why the perceptual stage failed.
#[derive(Debug, thiserror::Error)]
pub enum PerceptualError {
    /// Serrano's files.
    #[error(transparent)]
    Serrano(#[from] serrano::SerranoError),
    /// RBF training.
    #[error(transparent)]
    Rbf(#[from] rbf::RbfError),
    /// SVM training.
    #[error(transparent)]
    Frontier(#[from] frontier::FrontierError),
    /// Hull construction.
    #[error(transparent)]
    Hull(#[from] crate::hull::HullError),
    /// Navigation.
    #[error(transparent)]
    Navigation(#[from] navigation::NavigationError),
    /// A basis operation.
    #[error(transparent)]
    Basis(#[from] softpca_basis::basis::BasisError),
    /// The model set lacks something this stage needs.
    #[error("perceptual training: {0}")]
    Input(String),
}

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

/// One rated BRDF in both coordinate systems.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RatedBrdf {
    /// Which BRDF.
    pub id: MaterialId,
    /// MERL name, or the synthesised number as text (`001`).
    pub name: String,
    /// Whether its coordinates come from a table (MERL) or from Serrano's pcL (synthesised).
    pub from_table: bool,
    /// Coordinates in the full basis.
    pub full: Coefficients,
    /// Coordinates in the soft basis.
    pub soft: Coefficients,
    /// Specularity (of the table; of the full reconstruction for synthesised BRDFs).
    pub specularity: f64,
    /// Serrano's 14 attribute means in [0,1], when the BRDF is in the training matrix.
    pub ratings: Option<[f64; ATTRIBUTE_COUNT]>,
    /// Serrano's pcL/100 (when published).
    pub serrano_x: Option<[f64; NUM_COORDS]>,
}

impl RatedBrdf {
    /// pcL/100 in a basis.
    pub fn x(&self, kind: BasisKind) -> [f64; NUM_COORDS] {
        let c = match kind {
            BasisKind::Full => &self.full,
            BasisKind::Soft => &self.soft,
        };
        c.pcl().map(|v| v / 100.0)
    }
}

/// Serrano's luminance Y per PC → ours: `Y_ours = M·Y_serrano + t`, least squares on the shared
/// MERL materials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct YAffineMap {
    /// `m[k][j]`.
    pub m: [[f64; NUM_COORDS]; NUM_COORDS],
    /// Offsets.
    pub t: [f64; NUM_COORDS],
    /// R² per PC of the fit in Y space.
    pub r2_y: [f64; NUM_COORDS],
    /// R² per PC in pcL (L*) space after mapping.
    pub r2_pcl: [f64; NUM_COORDS],
    /// Materials it was fitted on.
    pub materials: usize,
}

impl YAffineMap {
    /// Maps Serrano's pcL (L* units) to ours.
    #[allow(clippy::needless_range_loop)] // a 5 × 5 matrix product
    pub fn map_pcl(&self, pcl_serrano: &[f64; NUM_COORDS]) -> [f64; NUM_COORDS] {
        let ys = pcl_serrano.map(lab::y_from_l_star);
        let mut out = [0.0; NUM_COORDS];
        for k in 0..NUM_COORDS {
            let y = self.t[k] + (0..NUM_COORDS).map(|j| self.m[k][j] * ys[j]).sum::<f64>();
            out[k] = lab::l_star_from_y(y);
        }
        out
    }
}

fn r_squared(pred: &[f64], truth: &[f64]) -> f64 {
    let n = truth.len() as f64;
    let mean = truth.iter().sum::<f64>() / n;
    let ss_tot: f64 = truth.iter().map(|t| (t - mean).powi(2)).sum();
    let ss_res: f64 = pred.iter().zip(truth).map(|(p, t)| (p - t).powi(2)).sum();
    1.0 - ss_res / ss_tot
}

/// Fits [`YAffineMap`] on (Serrano pcL, our coefficients) pairs.
pub fn fit_y_affine(
    pairs: &[([f64; NUM_COORDS], Coefficients)],
) -> Result<YAffineMap, PerceptualError> {
    if pairs.len() < 2 * (NUM_COORDS + 1) {
        return Err(PerceptualError::Input(format!(
            "{} shared materials are too few for the affine map",
            pairs.len()
        )));
    }
    let n = pairs.len();
    let x = nalgebra::DMatrix::from_fn(n, NUM_COORDS + 1, |i, j| {
        if j == NUM_COORDS {
            1.0
        } else {
            lab::y_from_l_star(pairs[i].0[j])
        }
    });
    let xtx = x.transpose() * &x;
    let chol = xtx
        .cholesky()
        .ok_or_else(|| PerceptualError::Input("singular affine-map system".into()))?;
    let mut m = [[0.0; NUM_COORDS]; NUM_COORDS];
    let mut t = [0.0; NUM_COORDS];
    let mut r2_y = [0.0; NUM_COORDS];
    for k in 0..NUM_COORDS {
        let y = nalgebra::DVector::from_fn(n, |i, _| pairs[i].1.y()[k]);
        let w = chol.solve(&(x.transpose() * &y));
        for j in 0..NUM_COORDS {
            m[k][j] = w[j];
        }
        t[k] = w[NUM_COORDS];
        let pred: Vec<f64> = (0..n).map(|i| (x.row(i) * &w)[0]).collect();
        r2_y[k] = r_squared(&pred, y.as_slice());
    }
    let mut map = YAffineMap {
        m,
        t,
        r2_y,
        r2_pcl: [0.0; NUM_COORDS],
        materials: n,
    };
    for k in 0..NUM_COORDS {
        let pred: Vec<f64> = pairs.iter().map(|(s, _)| map.map_pcl(s)[k]).collect();
        let truth: Vec<f64> = pairs.iter().map(|(_, c)| c.pcl()[k]).collect();
        map.r2_pcl[k] = r_squared(&pred, &truth);
    }
    Ok(map)
}

/// What the perceptual stage is trained on: both fitted bases and every training material's
/// coordinates in each, in the same order (`softpca::models::ModelSet::trained_bases` gives them).
#[derive(Clone, Copy, Debug)]
pub struct TrainedBases<'a> {
    /// The full and the soft basis; the full one carries the most significant direction.
    pub bases: PerBasis<&'a Basis>,
    /// `(material, coordinates)` of every training material in each basis (sign-aligned).
    pub coords: PerBasis<&'a [(String, Coefficients)]>,
    /// `(material, specularity)` of every training material.
    pub specularities: &'a [(String, f64)],
}

/// The 406 rated BRDFs in both bases (see the module docs).
pub fn build_rated_set(
    set: TrainedBases<'_>,
    paths: &SerranoPaths,
) -> Result<(Vec<RatedBrdf>, YAffineMap), PerceptualError> {
    if set.coords.full.is_empty() || set.coords.full.len() != set.coords.soft.len() {
        return Err(PerceptualError::Input(
            "the model set's report lacks the training materials' coordinates".into(),
        ));
    }
    let msd = set.bases.full.meta().most_significant.ok_or_else(|| {
        PerceptualError::Input("full basis has no most significant direction".into())
    })?;
    let training = serrano::load_training_matrix(&paths.training_matrix())?;
    let projections = serrano::load_projections(&paths.projections())?;
    let names: Vec<String> = set.coords.full.iter().map(|(n, _)| n.clone()).collect();
    let rating_of = |id: &MaterialId| training.iter().find(|r| &r.id == id).map(|r| r.attributes);
    let serrano_of = |name: &str| {
        projections
            .iter()
            .find(|p| p.id.merl_name(&names) == Some(name))
            .map(|p| p.pcl)
    };
    let mut rated = Vec::new();
    let mut pairs = Vec::new();
    for (i, (name, full)) in set.coords.full.iter().enumerate() {
        let soft = set.coords.soft[i].1;
        let specularity = set
            .specularities
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, s)| *s)
            .ok_or_else(|| PerceptualError::Input(format!("no specularity for {name}")))?;
        let id = MaterialId::Merl(serrano::normalise_name(name));
        let sp = serrano_of(name);
        if let Some(p) = sp {
            pairs.push((p, *full));
        }
        rated.push(RatedBrdf {
            ratings: rating_of(&id),
            id,
            name: name.clone(),
            from_table: true,
            full: *full,
            soft,
            specularity,
            serrano_x: sp.map(|p| p.map(|v| v / 100.0)),
        });
    }
    let map = fit_y_affine(&pairs)?;
    let synth: Vec<&serrano::ProjectionRow> =
        projections.iter().filter(|p| !p.id.is_merl()).collect();
    let synth_rated: Vec<Result<RatedBrdf, PerceptualError>> = synth
        .par_iter()
        .map(|p| {
            let full = Coefficients::from_pcl_grey(map.map_pcl(&p.pcl));
            let table = set.bases.full.reconstruct(&full);
            let specularity = specularity::specularity(&table, &msd)
                .map_err(|e| PerceptualError::Input(format!("{}: {e}", p.name)))?;
            let soft = set.bases.soft.project(&table)?;
            Ok(RatedBrdf {
                ratings: rating_of(&p.id),
                name: p.id.to_string(),
                id: p.id.clone(),
                from_table: false,
                full,
                soft,
                specularity,
                serrano_x: Some(p.pcl.map(|v| v / 100.0)),
            })
        })
        .collect();
    for r in synth_rated {
        rated.push(r?);
    }
    Ok((rated, map))
}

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
    pub params: FrontierParams,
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

/// Everything trained on top of the bases (stored in the model set).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerceptualModels {
    /// The 14 attribute networks of each basis.
    pub attributes: AttributeModels,
    /// SVM frontier on full-basis coordinates.
    pub frontier_full: Frontier,
    /// SVM frontier on soft-basis coordinates.
    pub frontier_soft: Frontier,
    /// Hull of the attribute-training rows in full-basis pcL/100.
    pub hull_full: ConvexHull,
    /// Hull of the attribute-training rows in soft-basis pcL/100.
    pub hull_soft: ConvexHull,
    /// Navigation models.
    pub navigation: NavigationModels,
    /// The rated BRDFs in both bases (for plots and for retraining).
    pub rated: Vec<RatedBrdf>,
    /// What training measured.
    pub report: PerceptualReport,
}

impl PerceptualModels {
    /// The attribute networks of a basis.
    pub fn networks(&self, kind: BasisKind) -> &AttributeNetworks {
        match kind {
            BasisKind::Full => &self.attributes.full,
            BasisKind::Soft => &self.attributes.soft,
        }
    }
    /// The frontier of a basis.
    pub fn frontier(&self, kind: BasisKind) -> &Frontier {
        match kind {
            BasisKind::Full => &self.frontier_full,
            BasisKind::Soft => &self.frontier_soft,
        }
    }
    /// The hull of a basis.
    pub fn hull(&self, kind: BasisKind) -> &ConvexHull {
        match kind {
            BasisKind::Full => &self.hull_full,
            BasisKind::Soft => &self.hull_soft,
        }
    }
    /// Validates what deserialisation cannot (sizes, finiteness).
    pub fn validate(&self) -> Result<(), PerceptualError> {
        for n in self
            .attributes
            .full
            .nets
            .iter()
            .chain(&self.attributes.soft.nets)
        {
            n.validate()?;
        }
        self.hull_full.validate()?;
        self.hull_soft.validate()?;
        if let Some(r) = &self.navigation.rbf {
            r.full_to_soft.validate()?;
            r.soft_to_full.validate()?;
        }
        Ok(())
    }
}

/// A stage of [`train_perceptual`].
#[derive(Clone, Debug, PartialEq)]
pub enum PerceptualStage {
    /// Building the rated set.
    RatedSet,
    /// Selecting and training the attribute networks of a basis.
    Attributes(BasisKind),
    /// Training a frontier.
    Frontier(BasisKind),
    /// Building the hulls.
    Hulls,
    /// Training and evaluating navigation.
    Navigation,
}

fn xy_of(rows: &[&RatedBrdf], kind: BasisKind) -> (Array2<f64>, Array2<f64>) {
    let x = Array2::from_shape_fn((rows.len(), NUM_COORDS), |(i, k)| rows[i].x(kind)[k]);
    let y = Array2::from_shape_fn((rows.len(), ATTRIBUTE_COUNT), |(i, a)| {
        rows[i].ratings.map_or(f64::NAN, |r| r[a])
    });
    (x, y)
}

fn mean_rmse_of(
    nets: &[RbfNetwork; ATTRIBUTE_COUNT],
    xs: &[[f64; 5]],
    ys: &[[f64; ATTRIBUTE_COUNT]],
) -> Vec<f64> {
    Attribute::ALL
        .iter()
        .map(|a| {
            let se: f64 = xs
                .iter()
                .zip(ys)
                .map(|(x, y)| (nets[a.index()].predict_scalar(x) - y[a.index()]).powi(2))
                .sum();
            (se / xs.len() as f64).sqrt()
        })
        .collect()
}

fn train_attributes(
    kind: BasisKind,
    rows: &[&RatedBrdf],
    params: &PerceptualParams,
) -> Result<(AttributeNetworks, AttributeReport), PerceptualError> {
    let (x, y) = xy_of(rows, kind);
    let t0 = Instant::now();
    let sel = rbf::select(&params.attribute_grid, x.view(), y.view())?;
    let selection_seconds = t0.elapsed().as_secs_f64();
    let b = sel.best().clone();
    let chosen = RbfParams::new(b.n_centres, b.sigma)
        .ridge(b.ridge)
        .seed(params.seed)
        .check()?;
    let kfold = rbf::k_fold(&chosen, x.view(), y.view(), params.cv_folds, params.seed)?;
    let recipe = RbfParams::new(10, 10.0)
        .ridge(0.0)
        .seed(params.seed)
        .check()?;
    let serrano_recipe_kfold =
        rbf::k_fold(&recipe, x.view(), y.view(), params.cv_folds, params.seed)?;
    let net = chosen.fit(&DatasetBase::new(x.clone(), y.clone()))?;
    let in_sample = rbf::evaluate(&net, x.view(), y.view());
    let split: Vec<RbfNetwork> = net.split_outputs();
    let nets: [RbfNetwork; ATTRIBUTE_COUNT] = split
        .try_into()
        .map_err(|_| PerceptualError::Input("network split gave the wrong count".into()))?;
    Ok((
        AttributeNetworks::new(nets)?,
        AttributeReport {
            basis: kind,
            n_centres: b.n_centres,
            sigma: b.sigma,
            ridge: b.ridge,
            grid_points: sel.points.len(),
            holdout: b.scores,
            kfold,
            serrano_recipe_kfold,
            in_sample,
            selection_seconds,
        },
    ))
}

#[allow(clippy::needless_range_loop)] // PC × channel interpolation
/// Random edit-like points of a basis: segments between two rated points (inside the hull by
/// convexity), a* and b* interpolated too.
fn edited_points(rated: &[RatedBrdf], kind: BasisKind, n: usize, seed: u64) -> Vec<Coefficients> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let i = rng.gen_range(0..rated.len());
            let j = rng.gen_range(0..rated.len());
            let t: f64 = rng.gen_range(0.0..1.0);
            let (a, b) = match kind {
                BasisKind::Full => (&rated[i].full, &rated[j].full),
                BasisKind::Soft => (&rated[i].soft, &rated[j].soft),
            };
            let mut lab = [[0.0; 3]; NUM_COORDS];
            for k in 0..NUM_COORDS {
                for c in 0..3 {
                    lab[k][c] = (1.0 - t) * a.lab()[k][c] + t * b.lab()[k][c];
                }
            }
            Coefficients::from_lab(lab)
        })
        .collect()
}

fn train_frontier(
    kind: BasisKind,
    basis: &Basis,
    rated: &[RatedBrdf],
    params: &PerceptualParams,
) -> Result<(Frontier, FrontierReport), PerceptualError> {
    let x: Vec<[f64; 5]> = rated.iter().map(|r| r.x(kind)).collect();
    let s: Vec<f64> = rated.iter().map(|r| r.specularity).collect();
    let base = FrontierParams {
        balanced: params.frontier_balanced,
        ..FrontierParams::default()
    };
    let (best, grid) = frontier::select(
        &x,
        &s,
        &base,
        &params.frontier_eps,
        &params.frontier_c,
        params.cv_folds,
        params.seed,
    )?;
    let kfold = grid
        .iter()
        .find(|g| g.params == best)
        .map(|g| g.scores.clone())
        .unwrap_or_default();
    let t0 = Instant::now();
    let f = Frontier::fit(&x, &s, &best)?;
    let train_seconds = t0.elapsed().as_secs_f64();
    let thr = best.threshold;
    let pts = edited_points(rated, kind, params.edited_points, params.seed ^ 0x5eed);
    let (mut disagree, mut spec, mut n) = (0usize, 0usize, 0usize);
    for c in &pts {
        let Some(exact) = specularity::specularity_from_coefficients(basis, c) else {
            continue;
        };
        let xe = c.pcl().map(|v| v / 100.0);
        n += 1;
        spec += usize::from(exact >= thr);
        disagree += usize::from((exact >= thr) != f.is_specular(&xe));
    }
    let mut evt = 0usize;
    for r in rated {
        let c = match kind {
            BasisKind::Full => &r.full,
            BasisKind::Soft => &r.soft,
        };
        if let Some(e) = specularity::specularity_from_coefficients(basis, c) {
            evt += usize::from((e >= thr) != (r.specularity >= thr));
        }
    }
    Ok((
        f.clone(),
        FrontierReport {
            basis: kind,
            params: best,
            kfold,
            grid,
            support_vectors: f.support_vectors(),
            edited_disagreement: disagree as f64 / n.max(1) as f64,
            edited_specular_fraction: spec as f64 / n.max(1) as f64,
            edited_points: n,
            exact_vs_table_disagreement: evt as f64 / rated.len().max(1) as f64,
            train_seconds,
        },
    ))
}

/// Median; 0 for an empty set (e.g. no landing point outside the hull).
fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn train_navigation_nets(
    rated: &[RatedBrdf],
    params: &PerceptualParams,
) -> Result<(RbfNavigation, RbfNavigation, Vec<NavigationNetReport>), PerceptualError> {
    let xf = Array2::from_shape_fn((rated.len(), 5), |(i, k)| rated[i].x(BasisKind::Full)[k]);
    let xs = Array2::from_shape_fn((rated.len(), 5), |(i, k)| rated[i].x(BasisKind::Soft)[k]);
    let mut selected = Vec::new();
    let mut paper = Vec::new();
    let mut reports = Vec::new();
    for (from, xin, xout) in [(BasisKind::Full, &xf, &xs), (BasisKind::Soft, &xs, &xf)] {
        let sel = rbf::select(&params.navigation_grid, xin.view(), xout.view())?;
        let b = sel.best().clone();
        let chosen = RbfParams::new(b.n_centres, b.sigma)
            .ridge(b.ridge)
            .seed(params.seed)
            .check()?;
        let (pc, ps) = params.navigation_paper;
        let paper_p = RbfParams::new(pc.min(rated.len()), ps)
            .ridge(1e-8)
            .seed(params.seed)
            .check()?;
        let paper_holdout = rbf::repeated_holdout(
            &paper_p,
            xin.view(),
            xout.view(),
            params.navigation_grid.repetitions,
            params.navigation_grid.validation_fraction,
            params.navigation_grid.seed,
        )?;
        let ds = DatasetBase::new(xin.clone(), xout.clone());
        selected.push(chosen.fit(&ds)?);
        paper.push(paper_p.fit(&ds)?);
        reports.push(NavigationNetReport {
            from,
            chosen: (b.n_centres, b.sigma, b.ridge),
            holdout: b.scores,
            paper_holdout,
        });
    }
    let mut it = selected.into_iter();
    let mut ip = paper.into_iter();
    let take = |i: &mut std::vec::IntoIter<RbfNetwork>| {
        i.next()
            .ok_or_else(|| PerceptualError::Input("navigation network missing".into()))
    };
    let sel = RbfNavigation {
        full_to_soft: take(&mut it)?,
        soft_to_full: take(&mut it)?,
    };
    let pap = RbfNavigation {
        full_to_soft: take(&mut ip)?,
        soft_to_full: take(&mut ip)?,
    };
    Ok((sel, pap, reports))
}

/// Per-call timing (µs): median of `reps` batches.
fn time_us<F: FnMut()>(mut f: F, reps: usize) -> f64 {
    let mut v: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    median(&mut v)
}

#[allow(clippy::too_many_arguments)]
fn evaluate_path(
    from: BasisKind,
    label: &str,
    set: TrainedBases<'_>,
    near: &[&RatedBrdf],
    hull_to: &ConvexHull,
    nav: &(dyn Fn(&Coefficients) -> Result<Coefficients, PerceptualError> + Sync),
    timing_reps: usize,
) -> Result<NavigationPathReport, PerceptualError> {
    let (src, dst) = match from {
        BasisKind::Full => (set.bases.full, set.bases.soft),
        BasisKind::Soft => (set.bases.soft, set.bases.full),
    };
    type PerMaterial = Result<(f64, f64, Option<f64>, String), PerceptualError>;
    let results: Vec<PerMaterial> = near
        .par_iter()
        .map(|r| {
            let c = match from {
                BasisKind::Full => r.full,
                BasisKind::Soft => r.soft,
            };
            let out = nav(&c)?;
            let err = navigation::table_level_error(src, &c, dst, &out)?;
            let x: Vec<f64> = out.pcl().iter().map(|v| v / 100.0).collect();
            let (err_proj, dist) = if hull_to.contains(&x, ConvexHull::TOLERANCE) {
                (err, None)
            } else {
                let p = hull_to.project(&x);
                let pcl: [f64; NUM_COORDS] = std::array::from_fn(|k| p.point[k] * 100.0);
                let moved = out.with_pcl(pcl);
                (
                    navigation::table_level_error(src, &c, dst, &moved)?,
                    Some(p.distance),
                )
            };
            Ok((err, err_proj, dist, r.name.clone()))
        })
        .collect();
    let mut errs = Vec::new();
    let mut errs_proj = Vec::new();
    let mut dists = Vec::new();
    let mut worst = (f64::NEG_INFINITY, String::new());
    for r in results {
        let (e, ep, d, name) = r?;
        if e > worst.0 {
            worst = (e, name);
        }
        errs.push(e);
        errs_proj.push(ep);
        if let Some(d) = d {
            dists.push(d);
        }
    }
    let n = errs.len();
    let mean = errs.iter().sum::<f64>() / n.max(1) as f64;
    let outside = dists.len() as f64 / n.max(1) as f64;
    let c0 = match from {
        BasisKind::Full => near[0].full,
        BasisKind::Soft => near[0].soft,
    };
    let time = time_us(
        || {
            let _ = std::hint::black_box(nav(std::hint::black_box(&c0)));
        },
        timing_reps,
    );
    Ok(NavigationPathReport {
        from,
        path: label.to_string(),
        materials: n,
        median: median(&mut errs),
        mean,
        worst: worst.0,
        worst_material: worst.1,
        outside_hull: outside,
        median_projected_into_hull: median(&mut errs_proj),
        median_hull_distance: median(&mut dists),
        time_us: time,
    })
}

/// Runs the whole stage (see the module docs).
pub fn train_perceptual(
    set: TrainedBases<'_>,
    paths: &SerranoPaths,
    params: &PerceptualParams,
    progress: &mut dyn FnMut(PerceptualStage),
) -> Result<PerceptualModels, PerceptualError> {
    let t0 = Instant::now();
    progress(PerceptualStage::RatedSet);
    let (rated, affine_map) = build_rated_set(set, paths)?;
    let training: Vec<&RatedBrdf> = rated.iter().filter(|r| r.ratings.is_some()).collect();
    let training_rows = (
        training.iter().filter(|r| r.from_table).count(),
        training.iter().filter(|r| !r.from_table).count(),
    );
    // Serrano's networks on their coordinates and on ours.
    let serrano_nets = serrano::load_rbf_models(&paths.rbf_models())?;
    let ys: Vec<[f64; ATTRIBUTE_COUNT]> = training.iter().filter_map(|r| r.ratings).collect();
    let x_theirs: Vec<[f64; 5]> = training
        .iter()
        .map(|r| r.serrano_x.unwrap_or([f64::NAN; 5]))
        .collect();
    let x_ours: Vec<[f64; 5]> = training.iter().map(|r| r.x(BasisKind::Full)).collect();
    let theirs = mean_rmse_of(&serrano_nets, &x_theirs, &ys);
    let ours = mean_rmse_of(&serrano_nets, &x_ours, &ys);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;

    progress(PerceptualStage::Attributes(BasisKind::Full));
    let (full_nets, full_rep) = train_attributes(BasisKind::Full, &training, params)?;
    progress(PerceptualStage::Attributes(BasisKind::Soft));
    let (soft_nets, soft_rep) = train_attributes(BasisKind::Soft, &training, params)?;

    progress(PerceptualStage::Frontier(BasisKind::Full));
    let (frontier_full, ff_rep) = train_frontier(BasisKind::Full, set.bases.full, &rated, params)?;
    progress(PerceptualStage::Frontier(BasisKind::Soft));
    let (frontier_soft, fs_rep) = train_frontier(BasisKind::Soft, set.bases.soft, &rated, params)?;

    progress(PerceptualStage::Hulls);
    let mut hulls = Vec::new();
    let mut hull_reports = Vec::new();
    for kind in [BasisKind::Full, BasisKind::Soft] {
        // The hull of the attribute-training rows (Serrano's editor's choice): edits stay where
        // the networks have data. The hull of all rated BRDFs is reported for comparison.
        let pts: Vec<[f64; 5]> = training.iter().map(|r| r.x(kind)).collect();
        let h = ConvexHull::build5(&pts)?;
        let all: Vec<[f64; 5]> = rated.iter().map(|r| r.x(kind)).collect();
        let ha = ConvexHull::build5(&all)?;
        hull_reports.push(HullReport {
            basis: kind,
            points: pts.len(),
            facets: h.facet_count(),
            vertices: h.vertex_count(),
            build_ms: h.build_seconds() * 1e3,
            facets_all_rated: ha.facet_count(),
        });
        hulls.push(h);
    }
    let hull_soft = hulls
        .pop()
        .ok_or_else(|| PerceptualError::Input("hull".into()))?;
    let hull_full = hulls
        .pop()
        .ok_or_else(|| PerceptualError::Input("hull".into()))?;

    progress(PerceptualStage::Navigation);
    let probe = {
        let v: Vec<f64> = rated
            .iter()
            .filter(|r| r.from_table)
            .map(|r| r.full.rgb()[0][1].abs())
            .collect();
        (0.1 * v.iter().sum::<f64>() / v.len().max(1) as f64).max(1e-3)
    };
    let affine = AffineNavigation::measure(set.bases.full, set.bases.soft, probe)?;
    let (rbf_sel, rbf_paper, net_reports) = train_navigation_nets(&rated, params)?;
    let near: Vec<&RatedBrdf> = rated
        .iter()
        .filter(|r| r.from_table && r.specularity < params.near_frontier_specularity)
        .collect();
    if near.is_empty() {
        return Err(PerceptualError::Input(
            "no MERL material near the frontier".into(),
        ));
    }
    let mut paths_rep = Vec::new();
    let mut max_diff = 0.0f64;
    for from in [BasisKind::Full, BasisKind::Soft] {
        let (src, dst, hull_to) = match from {
            BasisKind::Full => (set.bases.full, set.bases.soft, &hull_soft),
            BasisKind::Soft => (set.bases.soft, set.bases.full, &hull_full),
        };
        let am = affine.from(from);
        for r in &near {
            let c = match from {
                BasisKind::Full => r.full,
                BasisKind::Soft => r.soft,
            };
            let a = am.apply(&c);
            let b = navigation::reproject(src, dst, &c)?;
            for k in 0..NUM_COORDS {
                for ch in 0..3 {
                    max_diff = max_diff.max((a.rgb()[k][ch] - b.rgb()[k][ch]).abs());
                }
            }
        }
        let rp =
            |c: &Coefficients| navigation::reproject(src, dst, c).map_err(PerceptualError::from);
        paths_rep.push(evaluate_path(
            from,
            "reproject",
            set,
            &near,
            hull_to,
            &rp,
            5,
        )?);
        let af = |c: &Coefficients| Ok(am.apply(c));
        paths_rep.push(evaluate_path(
            from, "affine", set, &near, hull_to, &af, 2001,
        )?);
        let rs = |c: &Coefficients| Ok(rbf_sel.apply(from, c));
        paths_rep.push(evaluate_path(
            from,
            "rbf-selected",
            set,
            &near,
            hull_to,
            &rs,
            2001,
        )?);
        let rpp = |c: &Coefficients| Ok(rbf_paper.apply(from, c));
        paths_rep.push(evaluate_path(
            from,
            "rbf-paper",
            set,
            &near,
            hull_to,
            &rpp,
            2001,
        )?);
    }
    let med = |from: BasisKind, p: &str| {
        paths_rep
            .iter()
            .find(|r| r.from == from && r.path == p)
            .map_or(f64::NAN, |r| r.median)
    };
    let affine_worse = [BasisKind::Full, BasisKind::Soft]
        .iter()
        .any(|&f| med(f, "affine") > med(f, "rbf-selected"));
    let default_method = if affine_worse {
        NavigationMethod::Rbf
    } else {
        NavigationMethod::Affine
    };
    let justification = format!(
        "median table-level log RMS near the frontier: full→soft affine {:.3} / reproject {:.3} / \
         rbf {:.3} / rbf-paper {:.3}; soft→full affine {:.3} / reproject {:.3} / rbf {:.3} / \
         rbf-paper {:.3}; affine equals reprojection to {:.1e} in coefficients at RBF-like cost",
        med(BasisKind::Full, "affine"),
        med(BasisKind::Full, "reproject"),
        med(BasisKind::Full, "rbf-selected"),
        med(BasisKind::Full, "rbf-paper"),
        med(BasisKind::Soft, "affine"),
        med(BasisKind::Soft, "reproject"),
        med(BasisKind::Soft, "rbf-selected"),
        med(BasisKind::Soft, "rbf-paper"),
        max_diff
    );
    let navigation_models = NavigationModels {
        affine,
        rbf: Some(rbf_sel),
        default_method,
        landing: Landing::RelaxConstraints,
    };
    let report = PerceptualReport {
        affine_map,
        rated: (
            rated.iter().filter(|r| r.from_table).count(),
            rated.iter().filter(|r| !r.from_table).count(),
        ),
        training_rows,
        serrano_nets_on_their_coords: mean(&theirs),
        serrano_nets_on_our_coords: mean(&ours),
        serrano_nets_on_our_coords_per_attribute: ours,
        attributes: vec![full_rep, soft_rep],
        frontiers: vec![ff_rep, fs_rep],
        hulls: hull_reports,
        navigation: NavigationReport {
            paths: paths_rep,
            nets: net_reports,
            affine_vs_reproject_max_coeff_diff: max_diff,
            default_method,
            landing: Landing::RelaxConstraints,
            justification,
        },
        seconds: t0.elapsed().as_secs_f64(),
    };
    Ok(PerceptualModels {
        attributes: AttributeModels {
            full: full_nets,
            soft: soft_nets,
        },
        frontier_full,
        frontier_soft,
        hull_full,
        hull_soft,
        navigation: navigation_models,
        rated,
        report,
    })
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
