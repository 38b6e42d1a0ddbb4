//! Our coordinates against Serrano et al.'s published pcL (`serrano2016_projections_Lab_L.csv`,
//! loaded by [`crate::serrano_data::load_projections`]): PC sign alignment and per-PC agreement.
//!
//! SVD signs are arbitrary. The alignment happens in coefficient space, on luminance Y, *before*
//! L*: L* is not an odd function (every negative Y falls on its linear branch), so flipping a PC
//! changes pcL non-linearly. For each PC we correlate our Y with the Y recovered from Serrano's L*
//! ([`crate::lab::y_from_l_star`]) over the MERL materials both sets share and flip the PC when the
//! correlation is negative. The flip is applied to the basis itself (and recorded in its metadata),
//! so every coefficient it produces afterwards is in Serrano's sign convention and his ratings and
//! networks apply.

use crate::basis::{Basis, Coefficients, NUM_COORDS, SignReference};
use crate::lab;
use crate::serrano_data::{self as serrano, SerranoError};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Serrano's pcL for the MERL materials we also have.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SerranoReference {
    /// (our material name, Serrano's pcL).
    pub materials: Vec<(String, [f64; NUM_COORDS])>,
}

impl SerranoReference {
    /// Load the projections file and keep the MERL rows naming one of `our_names`.
    pub fn load(path: &Path, our_names: &[String]) -> Result<Self, SerranoError> {
        let rows = serrano::load_projections(path)?;
        let materials = rows
            .iter()
            .filter_map(|r| r.id.merl_name(our_names).map(|n| (n.to_string(), r.pcl)))
            .collect();
        Ok(SerranoReference { materials })
    }

    /// Serrano's pcL of a material.
    pub fn pcl(&self, name: &str) -> Option<[f64; NUM_COORDS]> {
        self.materials
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, p)| *p)
    }
}

/// Agreement of our coordinates with Serrano's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Agreement {
    /// Materials compared.
    pub materials: usize,
    /// Per-PC Pearson correlation of Y before sign alignment.
    pub y_correlation_raw: [f64; NUM_COORDS],
    /// Per-PC Pearson correlation of pcL after alignment.
    pub pcl_correlation: [f64; NUM_COORDS],
    /// Per-PC Pearson correlation of Y after alignment.
    pub y_correlation: [f64; NUM_COORDS],
    /// Per-PC least-squares slope of Serrano's Y on ours (1 = same scale).
    pub y_slope: [f64; NUM_COORDS],
    /// Per-PC RMS difference of pcL (L* units).
    pub pcl_rms_diff: [f64; NUM_COORDS],
    /// Per-PC pcL correlation before PC5 was rotated ([`align_pc5_subspace`]), if it was.
    #[serde(default)]
    pub pcl_correlation_unrotated: Option<[f64; NUM_COORDS]>,
}

/// Pearson correlation (NaN for fewer than 2 points or zero variance).
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 2 {
        return f64::NAN;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (da, db) = (a[i] - ma, b[i] - mb);
        sab += da * db;
        saa += da * da;
        sbb += db * db;
    }
    sab / (saa * sbb).sqrt()
}

fn per_pc<F: Fn(usize) -> f64>(f: F) -> [f64; NUM_COORDS] {
    std::array::from_fn(f)
}

/// Compare coordinates (our name, coefficients) with the reference, without changing anything.
pub fn agreement(
    ours: &[(String, Coefficients)],
    reference: &SerranoReference,
    y_correlation_raw: Option<[f64; NUM_COORDS]>,
) -> Agreement {
    let pairs: Vec<(&Coefficients, [f64; NUM_COORDS])> = ours
        .iter()
        .filter_map(|(n, c)| reference.pcl(n).map(|p| (c, p)))
        .collect();
    let get = |k: usize, y: bool| -> (Vec<f64>, Vec<f64>) {
        pairs
            .iter()
            .map(|(c, p)| {
                if y {
                    (c.y()[k], lab::y_from_l_star(p[k]))
                } else {
                    (c.pcl()[k], p[k])
                }
            })
            .unzip()
    };
    let y_corr = per_pc(|k| {
        let (a, b) = get(k, true);
        pearson(&a, &b)
    });
    Agreement {
        materials: pairs.len(),
        y_correlation_raw: y_correlation_raw.unwrap_or(y_corr),
        pcl_correlation: per_pc(|k| {
            let (a, b) = get(k, false);
            pearson(&a, &b)
        }),
        y_correlation: y_corr,
        y_slope: per_pc(|k| {
            let (a, b) = get(k, true);
            let sab: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            let saa: f64 = a.iter().map(|x| x * x).sum();
            sab / saa
        }),
        pcl_rms_diff: per_pc(|k| {
            let (a, b) = get(k, false);
            (a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len().max(1) as f64)
                .sqrt()
        }),
        pcl_correlation_unrotated: None,
    }
}

/// Flip the PCs of `basis` whose Y correlates negatively with Serrano's, update `ours` (the
/// coordinates of the training materials in this basis) accordingly, record the alignment in the
/// basis' metadata and return the agreement after alignment.
pub fn align_signs(
    basis: &mut Basis,
    ours: &mut [(String, Coefficients)],
    reference: &SerranoReference,
) -> Agreement {
    let before = agreement(ours, reference, None);
    for k in 0..NUM_COORDS {
        if before.y_correlation[k] < 0.0 {
            basis.flip_pc(k);
            for (_, c) in ours.iter_mut() {
                let mut rgb = *c.rgb();
                rgb[k] = rgb[k].map(|v| -v);
                *c = Coefficients::from_rgb(rgb);
            }
        }
    }
    basis.meta_mut().sign_reference = SignReference::SerranoPcl {
        materials: before.materials,
        y_correlation: before.y_correlation.to_vec(),
    };
    agreement(ours, reference, Some(before.y_correlation))
}

/// Align PC5 with Serrano's by a rotation inside the span of our PCs 5 … 4+`span`.
///
/// Why: PC5 and PC6 of the full basis have close eigenvalues (λ5/λ6 ≈ 1.5 on the reference nets),
/// so the small differences between the nets and the measurements Serrano used rotate PC5 within
/// that plane: regressing Serrano's Y5 on ours gives ≈ 0.98·Y5 − 0.15·Y6 + 0.07·Y7 (a unit vector,
/// i.e. a rotation by ≈ 9°), and the plain PC5 correlates at only ≈ 0.978. We fit Serrano's Y5 by
/// least squares on our Y5 … Y(4+span) over the shared training materials, normalise the weights to
/// a unit vector `w` and replace PC5 by `Σ w_j PC_{5+j}` ([`Basis`] keeps PCs 1–4 orthogonal to it,
/// so projection stays a diagonal solve). Recorded in the basis' metadata (`pc5_rotation`).
/// `ours` (coordinates of the basis' training materials) is updated. Returns `w`, or `None` when
/// the span is < 2, the basis keeps too few PCs, or fewer than 10 materials are shared.
pub fn align_pc5_subspace(
    basis: &mut Basis,
    ours: &mut [(String, Coefficients)],
    reference: &SerranoReference,
    span: usize,
) -> Option<Vec<f64>> {
    let k0 = NUM_COORDS - 1;
    let kk = basis.components();
    let span = span.min(kk.saturating_sub(k0));
    if span < 2 {
        return None;
    }
    let meta = basis.meta();
    let (eta, gram) = (meta.eta, meta.pc_gram.clone());
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    for (i, name) in meta.materials.iter().enumerate() {
        let Some(p) = reference.pcl(name) else {
            continue;
        };
        let y: Vec<f64> = (0..span)
            .map(|j| {
                let k = k0 + j;
                let rgb: [f64; 3] = std::array::from_fn(|ch| {
                    gram[k] / (gram[k] + eta) * basis.training_coordinates(3 * i + ch)[k]
                });
                lab::y_of_rgb(rgb)
            })
            .collect();
        rows.push((y, lab::y_from_l_star(p[k0])));
    }
    if rows.len() < 10 {
        return None;
    }
    let a = nalgebra::DMatrix::from_fn(rows.len(), span, |i, j| rows[i].0[j]);
    let b = nalgebra::DVector::from_fn(rows.len(), |i, _| rows[i].1);
    let beta = a.svd(true, true).solve(&b, 1e-12).ok()?;
    let mut w: Vec<f64> = beta.iter().copied().collect();
    if w[0] < 0.0 {
        // Keep the sign alignment: PC5' stays positively correlated with Serrano's PC5.
        w.iter_mut().for_each(|v| *v = -*v);
    }
    basis.rotate_pc5(&w);
    for (n, c) in ours.iter_mut() {
        if let Some(nc) = basis.training_member_coefficients(n) {
            *c = nc;
        }
    }
    basis.meta().pc5_rotation.clone()
}
