//! The rated set (see the [parent module](super)'s docs): the 100 MERL materials from their tables
//! and Serrano's 306 synthesised BRDFs mapped into our bases by [`YAffineMap`].

use super::error::PerceptualError;
use crate::attributes::ATTRIBUTE_COUNT;
use crate::serrano;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{Basis, BasisKind, Coefficients, NUM_COORDS, PerBasis};
use softpca_basis::lab;
use softpca_basis::serrano_data::{self, MaterialId, SerranoPaths};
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
    /// Serrano's 14 attribute means in \[0,1\], when the BRDF is in the training matrix.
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
        return Err(PerceptualError::TooFewSharedMaterials {
            found: pairs.len(),
            needed: 2 * (NUM_COORDS + 1),
        });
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
    let chol = xtx.cholesky().ok_or(PerceptualError::SingularAffineMap)?;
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
        return Err(PerceptualError::MissingCoordinates {
            full: set.coords.full.len(),
            soft: set.coords.soft.len(),
        });
    }
    let msd = set
        .bases
        .full
        .meta()
        .most_significant
        .ok_or(PerceptualError::NoMostSignificantDirection)?;
    let training = serrano::load_training_matrix(&paths.training_matrix())?;
    let projections = serrano_data::load_projections(&paths.projections())?;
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
            .ok_or_else(|| PerceptualError::NoSpecularity {
                material: name.clone(),
            })?;
        let id = MaterialId::Merl(serrano_data::normalise_name(name));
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
    let synth: Vec<&serrano_data::ProjectionRow> =
        projections.iter().filter(|p| !p.id.is_merl()).collect();
    let synth_rated: Vec<Result<RatedBrdf, PerceptualError>> = synth
        .par_iter()
        .map(|p| {
            let full = Coefficients::from_pcl_grey(map.map_pcl(&p.pcl));
            let table = set.bases.full.reconstruct(&full);
            let specularity = specularity::specularity(&table, &msd).map_err(|source| {
                PerceptualError::Specularity {
                    material: p.name.clone(),
                    source,
                }
            })?;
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

/// Synthetic rated BRDFs for the stages' tests.
#[cfg(test)]
pub(super) mod synthetic {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A MERL-like rated BRDF at pcL/100 `x` in the full basis (soft: `0.5·x + 0.1`), grey.
    pub fn brdf(name: &str, x: [f64; NUM_COORDS], specularity: f64) -> RatedBrdf {
        RatedBrdf {
            id: MaterialId::Merl(name.to_string()),
            name: name.to_string(),
            from_table: true,
            full: Coefficients::from_pcl_grey(x.map(|v| v * 100.0)),
            soft: Coefficients::from_pcl_grey(x.map(|v| (0.5 * v + 0.1) * 100.0)),
            specularity,
            ratings: None,
            serrano_x: None,
        }
    }

    /// `n` rated BRDFs uniform in `[0.1, 0.9]^5` (pcL/100), rated by `rating(x)`.
    pub fn rated_cloud(
        n: usize,
        seed: u64,
        rating: impl Fn(&[f64; NUM_COORDS]) -> [f64; ATTRIBUTE_COUNT],
    ) -> Vec<RatedBrdf> {
        let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(seed);
        (0..n)
            .map(|i| {
                let x: [f64; NUM_COORDS] = std::array::from_fn(|_| rng.gen_range(0.1..0.9));
                let mut b = brdf(&format!("m{i}"), x, 1.0);
                b.ratings = Some(rating(&x));
                b
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn r_squared_is_one_for_a_perfect_fit_and_zero_for_the_mean() {
        let truth = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(r_squared(&truth, &truth), 1.0);
        let mean = [3.75; 4];
        assert_eq!(r_squared(&mean, &truth), 0.0);
        // Residuals of half the spread: 1 − 1/4.
        let half: Vec<f64> = truth.iter().map(|t| 0.5 * (t + 3.75)).collect();
        assert!((r_squared(&half, &truth) - 0.75).abs() < 1e-12);
    }

    /// Pairs whose luminances satisfy `Y_ours = M·Y_serrano + t` exactly.
    fn affine_pairs(
        n: usize,
        m: &[[f64; NUM_COORDS]; NUM_COORDS],
        t: &[f64; NUM_COORDS],
    ) -> Vec<([f64; NUM_COORDS], Coefficients)> {
        let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(7);
        (0..n)
            .map(|_| {
                let pcl: [f64; NUM_COORDS] = std::array::from_fn(|_| rng.gen_range(20.0..80.0));
                let ys = pcl.map(lab::y_from_l_star);
                let y: [f64; NUM_COORDS] = std::array::from_fn(|k| {
                    t[k] + (0..NUM_COORDS).map(|j| m[k][j] * ys[j]).sum::<f64>()
                });
                // Grey RGB triples of luminance y.
                let grey = lab::y_of_rgb([1.0; 3]);
                (pcl, Coefficients::from_rgb(y.map(|v| [v / grey; 3])))
            })
            .collect()
    }

    #[test]
    #[allow(clippy::needless_range_loop)] // 5 × 5 comparisons
    fn fit_y_affine_recovers_a_known_map() {
        let m: [[f64; NUM_COORDS]; NUM_COORDS] = std::array::from_fn(|k| {
            std::array::from_fn(|j| {
                if k == j {
                    0.9
                } else {
                    0.05 * (k + 2 * j) as f64 / 10.0
                }
            })
        });
        let t = [0.01, 0.02, -0.01, 0.0, 0.03];
        let pairs = affine_pairs(40, &m, &t);
        let map = fit_y_affine(&pairs).unwrap();
        assert_eq!(map.materials, 40);
        for k in 0..NUM_COORDS {
            for j in 0..NUM_COORDS {
                assert!(
                    (map.m[k][j] - m[k][j]).abs() < 1e-9,
                    "m[{k}][{j}] {}",
                    map.m[k][j]
                );
            }
            assert!((map.t[k] - t[k]).abs() < 1e-9, "t[{k}] {}", map.t[k]);
            assert!((map.r2_y[k] - 1.0).abs() < 1e-12, "R² Y {}", map.r2_y[k]);
            assert!(
                (map.r2_pcl[k] - 1.0).abs() < 1e-9,
                "R² pcL {}",
                map.r2_pcl[k]
            );
        }
        // Mapping a Serrano pcL reproduces our pcL.
        for (s, c) in &pairs {
            let mapped = map.map_pcl(s);
            for k in 0..NUM_COORDS {
                assert!((mapped[k] - c.pcl()[k]).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn fit_y_affine_needs_twice_the_unknowns_and_a_regular_system() {
        let m = [[0.0; NUM_COORDS]; NUM_COORDS];
        let pairs = affine_pairs(2 * (NUM_COORDS + 1) - 1, &m, &[0.5; NUM_COORDS]);
        let e = fit_y_affine(&pairs).unwrap_err();
        assert!(
            matches!(
                e,
                PerceptualError::TooFewSharedMaterials {
                    found: 11,
                    needed: 12
                }
            ),
            "{e}"
        );
        assert!(
            e.to_string().contains("11 shared materials are too few"),
            "{e}"
        );
        // Twelve copies of one material: the normal equations are singular.
        let one = affine_pairs(1, &m, &[0.5; NUM_COORDS])[0];
        let e = fit_y_affine(&[one; 12]).unwrap_err();
        assert!(matches!(e, PerceptualError::SingularAffineMap), "{e}");
        assert!(e.to_string().contains("singular affine-map system"), "{e}");
    }

    #[test]
    fn rated_brdf_coordinates_per_basis() {
        let b = synthetic::brdf("a", [0.1, 0.2, 0.3, 0.4, 0.5], 0.5);
        assert_eq!(b.coefficients(BasisKind::Full), &b.full);
        assert_eq!(b.coefficients(BasisKind::Soft), &b.soft);
        let x = b.x(BasisKind::Full);
        let xs = b.x(BasisKind::Soft);
        for k in 0..NUM_COORDS {
            assert!((x[k] - 0.1 * (k + 1) as f64).abs() < 1e-12);
            assert!((xs[k] - (0.05 * (k + 1) as f64 + 0.1)).abs() < 1e-12);
        }
    }

    #[test]
    fn the_rated_set_needs_the_training_materials_coordinates() {
        let (full, soft) = (Basis::default(), Basis::default());
        let c = Coefficients::from_pcl_grey([50.0; NUM_COORDS]);
        let one = [("a".to_string(), c)];
        let paths = SerranoPaths::new(std::path::Path::new("/nonexistent"));
        for (coords, n) in [
            (PerBasis::new(&[][..], &[][..]), (0, 0)),
            (PerBasis::new(&one[..], &[][..]), (1, 0)),
        ] {
            let set = TrainedBases {
                bases: PerBasis::new(&full, &soft),
                coords,
                specularities: &[],
            };
            let e = build_rated_set(set, &paths).unwrap_err();
            let PerceptualError::MissingCoordinates { full: f, soft: s } = e else {
                panic!("{e}");
            };
            assert_eq!((f, s), n);
            assert!(
                e.to_string()
                    .contains("lacks the training materials' coordinates"),
                "{e}"
            );
        }
        // With coordinates, a full basis without a most significant direction is the next error
        // (before any file is read).
        let set = TrainedBases {
            bases: PerBasis::new(&full, &soft),
            coords: PerBasis::new(&one[..], &one[..]),
            specularities: &[],
        };
        let e = build_rated_set(set, &paths).unwrap_err();
        assert!(
            e.to_string().contains("no most significant direction"),
            "{e}"
        );
    }
}
