//! The models an editing session runs on: both bases, their attribute networks, hulls,
//! frontiers and rated materials, precomputed for the optimiser ([`EditModels`]).

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::energy::AlbedoQuadrature;
use super::nets::FastNets;
use super::polytope::{Polytope, Vec5};
use crate::error::{EditError, EditModelsError};
use softpca_basis::basis::{Basis, BasisKind, NUM_COORDS, PerBasis};
use softpca_basis::mapping::LOG_EPS;
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;
use softpca_perceptual::networks::AttributeNetworks;
use std::sync::Arc;

/// An SVM verdict function of a basis: `true` when the point is predicted specular (≥ 0.4).
pub type FrontierFn = Arc<dyn Fn(&Vec5) -> bool + Send + Sync>;

/// What the editor needs about one basis besides the basis itself.
#[derive(Clone)]
pub struct BasisExtras {
    /// The 14 attribute networks on this basis' pcL/100.
    pub networks: AttributeNetworks,
    /// The convex hull of the training coordinates, `A·x ≤ b`.
    pub hull: Polytope,
    /// The SVM frontier, recorded beside the trigger (never used as one).
    pub frontier: Option<FrontierFn>,
    /// The rated materials' coordinates in this basis (pcL/100; the points the hull spans).
    /// When a target is not reached from the start by local descent, the segments toward these
    /// (inside the hull, which is convex) are searched for it. Empty: no such search.
    pub points: Vec<Vec5>,
}

impl std::fmt::Debug for BasisExtras {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BasisExtras")
            .field("networks", &self.networks)
            .field("hull_facets", &self.hull.len())
            .field("frontier", &self.frontier.as_ref().map(|_| "<svm>"))
            .field("points", &self.points.len())
            .finish()
    }
}

impl BasisExtras {
    /// From helper types: the networks, a [`ConvexHull`](softpca_perceptual::hull::ConvexHull) (its `A·x ≤ b`)
    /// and an optional SVM [`Frontier`](softpca_perceptual::frontier::Frontier).
    pub fn from_models(
        networks: AttributeNetworks,
        hull: &softpca_perceptual::hull::ConvexHull,
        frontier: Option<softpca_perceptual::frontier::Frontier>,
    ) -> Result<BasisExtras, EditError> {
        if hull.dim() != NUM_COORDS {
            return Err(EditModelsError::HullDimension { dim: hull.dim() }.into());
        }
        let (a, b) = hull.constraints();
        let rows: Vec<Vec5> = a
            .chunks_exact(NUM_COORDS)
            .map(|r| std::array::from_fn(|i| r[i]))
            .collect();
        let hull = Polytope::new(&rows, b).map_err(crate::solver::SolverError::from)?;
        let frontier = frontier.map(|f| {
            let f: FrontierFn = Arc::new(move |x: &Vec5| f.is_specular(x));
            f
        });
        Ok(BasisExtras {
            networks,
            hull,
            frontier,
            points: Vec::new(),
        })
    }
}

#[derive(Clone)]
pub(super) struct BasisData {
    pub(super) nets: FastNets,
    pub(super) hull: Polytope,
    pub(super) frontier: Option<FrontierFn>,
    /// Rated materials' coordinates (see [`BasisExtras::points`]).
    pub(super) points: Vec<Vec5>,
    /// `s_k² / rows`: squared log-RMS change per unit coefficient change.
    pub(super) s2n: [f64; NUM_COORDS],
    /// Most significant direction: stored row, offset, PCs, 1/c.
    pub(super) msd_row: usize,
    pub(super) msd_off: f64,
    pub(super) msd_q: [f64; NUM_COORDS],
    pub(super) msd_inv_c: f64,
}

/// The models an editing session runs on: both bases (shared), their networks, hulls and
/// frontiers, precomputed for the optimiser.
pub struct EditModels {
    pub(super) bases: PerBasis<Arc<Basis>>,
    pub(super) data: PerBasis<BasisData>,
    pub(super) quadrature: AlbedoQuadrature,
    /// The quadrature's distinct cells (sorted) and, per basis, their stored rows
    /// ([`softpca_basis::basis::ROW_NONE`] where the basis does not store the cell).
    pub(super) quad_cells: Vec<u32>,
    pub(super) quad_rows: PerBasis<Vec<u32>>,
}

pub(super) fn basis_data(basis: &Basis, extras: &BasisExtras) -> Result<BasisData, EditError> {
    if basis.components() < NUM_COORDS {
        return Err(EditModelsError::TooFewComponents {
            kind: basis.kind(),
            components: basis.components(),
        }
        .into());
    }
    let msd = basis
        .meta()
        .most_significant
        .ok_or_else(|| EditModelsError::NoMostSignificantDirection { kind: basis.kind() })?;
    let row = basis
        .row_of_cell(msd.flat)
        .ok_or_else(|| EditModelsError::MostSignificantCellMissing { kind: basis.kind() })?;
    let (cos, mean, median) = basis.row_mapping(row);
    let rows = basis.row_count().max(1) as f64;
    let ev = &basis.meta().eigenvalues;
    let s2n = std::array::from_fn(|k| ev.get(k).copied().unwrap_or(0.0) / rows);
    let nets = FastNets::new(&extras.networks);
    Ok(BasisData {
        nets,
        hull: extras.hull.clone(),
        frontier: extras.frontier.clone(),
        points: extras.points.clone(),
        s2n,
        msd_row: row,
        msd_off: mean as f64 + (median as f64 + LOG_EPS).ln(),
        msd_q: std::array::from_fn(|k| basis.pc(k)[row] as f64),
        msd_inv_c: 1.0 / (cos as f64),
    })
}

impl std::fmt::Debug for EditModels {
    /// A summary (the bases and networks are large): grid, components, hull facets, rated points
    /// and whether a frontier is present, per basis.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut d = f.debug_struct("EditModels");
        d.field("grid", &self.bases.full.grid());
        for (kind, b) in self.bases.iter() {
            let data = &self.data[kind];
            d.field(
                match kind {
                    BasisKind::Full => "full",
                    BasisKind::Soft => "soft",
                },
                &format_args!(
                    "{} components, {} hull facets, {} rated points, frontier: {}",
                    b.components(),
                    data.hull.len(),
                    data.points.len(),
                    data.frontier.is_some()
                ),
            );
        }
        d.field("quadrature_cells", &self.quad_cells.len()).finish()
    }
}

impl EditModels {
    /// Assemble from both bases and their extras. Fails when a basis lacks the most significant
    /// direction or the two bases live on different grids.
    pub fn new(
        full: Arc<Basis>,
        soft: Arc<Basis>,
        full_extras: &BasisExtras,
        soft_extras: &BasisExtras,
    ) -> Result<EditModels, EditError> {
        if full.grid() != soft.grid() {
            return Err(EditModelsError::GridsDiffer {
                full: full.grid(),
                soft: soft.grid(),
            }
            .into());
        }
        let data = PerBasis::new(
            basis_data(&full, full_extras)?,
            basis_data(&soft, soft_extras)?,
        );
        let quadrature = AlbedoQuadrature::for_grid(full.grid());
        let quad_cells = quadrature.cells().to_vec();
        let rows_of = |b: &Basis| {
            quad_cells
                .iter()
                .map(|&f| {
                    b.row_of_cell(f as usize)
                        .map_or(softpca_basis::basis::ROW_NONE, |r| r as u32)
                })
                .collect::<Vec<u32>>()
        };
        let quad_rows = PerBasis::new(rows_of(&full), rows_of(&soft));
        Ok(EditModels {
            bases: PerBasis::new(full, soft),
            data,
            quadrature,
            quad_cells,
            quad_rows,
        })
    }

    /// From both bases and the perceptual models of the model set (networks, SVM frontiers,
    /// hulls).
    pub fn from_perceptual(
        full: Arc<Basis>,
        soft: Arc<Basis>,
        p: &softpca_perceptual::models::PerceptualModels,
    ) -> Result<EditModels, EditError> {
        let points = |kind: BasisKind| -> Vec<Vec5> {
            p.rated
                .iter()
                .filter(|r| r.ratings.is_some())
                .map(|r| r.x(kind))
                .collect()
        };
        let mut fx = BasisExtras::from_models(
            p.attributes.full.clone(),
            &p.hull.full,
            Some(p.frontier.full.clone()),
        )?;
        fx.points = points(BasisKind::Full);
        let mut sx = BasisExtras::from_models(
            p.attributes.soft.clone(),
            &p.hull.soft,
            Some(p.frontier.soft.clone()),
        )?;
        sx.points = points(BasisKind::Soft);
        EditModels::new(full, soft, &fx, &sx)
    }

    /// The basis of a kind.
    pub fn basis(&self, k: BasisKind) -> &Basis {
        &self.bases[k]
    }

    /// The hull of a basis.
    pub fn hull(&self, k: BasisKind) -> &Polytope {
        &self.data[k].hull
    }

    /// All 14 networks of a basis at `x` (raw, not blended).
    pub fn predict(&self, k: BasisKind, x: &Vec5) -> [f64; ATTRIBUTE_COUNT] {
        self.data[k].nets.predict(x)
    }

    /// The albedo quadrature used for the energy check.
    pub fn quadrature(&self) -> &AlbedoQuadrature {
        &self.quadrature
    }
}
