//! The rated set (see the [parent module](super)'s docs): the 100 MERL materials from their tables
//! and Serrano's 306 synthesised BRDFs mapped into our bases by [`YAffineMap`].

use super::error::PerceptualError;
use crate::attributes::ATTRIBUTE_COUNT;
use crate::serrano::{self, MaterialId, SerranoPaths};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{Basis, BasisKind, Coefficients, NUM_COORDS, PerBasis};
use softpca_basis::lab;
use softpca_basis::specularity;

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
    /// Coordinates in a basis.
    pub fn coefficients(&self, kind: BasisKind) -> &Coefficients {
        match kind {
            BasisKind::Full => &self.full,
            BasisKind::Soft => &self.soft,
        }
    }

    /// pcL/100 in a basis.
    pub fn x(&self, kind: BasisKind) -> [f64; NUM_COORDS] {
        self.coefficients(kind).pcl().map(|v| v / 100.0)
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
