//! What an editing session knows of its original in each basis ([`Anchor`]) and the read-only
//! part of a session that every leg of an edit reads ([`EditContext`]): the models, the anchors,
//! the closed-form navigation between the bases and the options. [`crate::leg`] and
//! [`crate::session`] both import this file; it imports neither.

use crate::body::BodyRows;
use crate::energy::{AlbedoQuadrature, AlbedoReport};
use crate::error::EditError;
use crate::models::EditModels;
use crate::options::EditOptions;
use brdf_core::table::BrdfTable;
use rayon::prelude::*;
use softpca_basis::basis::{
    Basis, BasisKind, Coefficients, LogResidual, NUM_COORDS, PerBasis, ResidualSpan,
};
use softpca_perceptual::navigation::LinearNav;
use std::sync::Arc;

/// The parts of a session an edit's legs read.
pub(crate) struct EditContext {
    pub(crate) models: Arc<EditModels>,
    /// The original in each basis.
    pub(crate) anchors: PerBasis<Anchor>,
    /// `nav[from]`: from → other.
    pub(crate) nav: PerBasis<LinearNav>,
    pub(crate) options: EditOptions,
}

/// Per-basis data of the original table.
#[derive(Clone, Debug)]
pub(crate) struct Anchor {
    pub(crate) origin: Coefficients,
    pub(crate) residual: LogResidual,
    pub(crate) res_msd: [f64; 3],
    pub(crate) error: f64,
    /// The basis rows and residual at the albedo quadrature's cells, gathered for the
    /// table-free energy check of `EditSession::evaluation_of`.
    pub(crate) quad: QuadSubset,
    /// The basis rows and residual at the original's body cells (the edit's body term).
    pub(crate) body: BodyRows,
}

impl Anchor {
    /// The original's projection, residual and quadrature subset in `kind`.
    pub(crate) fn new(
        models: &EditModels,
        kind: BasisKind,
        original: &BrdfTable,
        body_cells: &[usize],
    ) -> Result<Anchor, EditError> {
        let basis = models.basis(kind);
        let origin = basis.project(original)?;
        let residual = basis.log_residual(original, &origin)?;
        let row = models.data[kind].msd_row;
        let rows = basis.row_count();
        let res_msd = std::array::from_fn(|ch| residual.values[ch * rows + row] as f64);
        let error = basis.log_rms_error(original, &basis.reconstruct(&origin))?;
        let quad = QuadSubset::gather(
            basis,
            &residual,
            original,
            &models.quad_rows[kind],
            &models.quad_cells,
        );
        let body = BodyRows::gather(basis, &residual, body_cells);
        Ok(Anchor {
            origin,
            residual,
            res_msd,
            error,
            quad,
            body,
        })
    }
}

/// A basis' per-row arrays and one material's residual at every cell of the albedo
/// quadrature, in the quadrature's order (structure of arrays, so the check streams like the
/// reconstruction does). A cell the basis does not store or the original holds invalid has all
/// arrays 0 there, so its value is exactly 0 and it adds nothing, as an invalid cell does.
#[derive(Clone, Debug)]
pub(crate) struct QuadSubset {
    pub(crate) off: Vec<f32>,
    pub(crate) inv_cos: Vec<f32>,
    pub(crate) pcs: [Vec<f32>; NUM_COORDS],
    pub(crate) res: [Vec<f32>; 3],
}

impl QuadSubset {
    pub(crate) fn gather(
        basis: &Basis,
        residual: &LogResidual,
        original: &BrdfTable,
        rows: &[u32],
        cells: &[u32],
    ) -> Self {
        let arrays = basis.row_arrays();
        let n = basis.row_count();
        let len = rows.len();
        let mut q = QuadSubset {
            off: vec![0.0; len],
            inv_cos: vec![0.0; len],
            pcs: std::array::from_fn(|_| vec![0.0; len]),
            res: std::array::from_fn(|_| vec![0.0; len]),
        };
        for (i, (&r, &f)) in rows.iter().zip(cells).enumerate() {
            if r == softpca_basis::basis::ROW_NONE || original.cell_rgb(f as usize).is_none() {
                continue;
            }
            let r = r as usize;
            q.off[i] = arrays.offset[r];
            q.inv_cos[i] = arrays.inv_cos[r];
            for k in 0..NUM_COORDS {
                q.pcs[k][i] = arrays.pcs[k][r];
            }
            for c in 0..3 {
                q.res[c][i] = residual.values[c * n + r];
            }
        }
        q
    }

    /// The albedo of the reconstruction with coefficients `a` and residual weight `w` at the
    /// quadrature's incident angles: the values at every quadrature cell with the arithmetic of
    /// [`Basis::value_with_residual_at_row`] (the same bits), summed by `quadrature`.
    pub(crate) fn albedo(
        &self,
        a: &[[f32; 3]; NUM_COORDS],
        w: f32,
        quadrature: &AlbedoQuadrature,
    ) -> AlbedoReport {
        const CHUNK: usize = 16 * 1024;
        let n = self.off.len();
        let [mut r, mut g, mut b] = [vec![0f32; n], vec![0f32; n], vec![0f32; n]];
        r.par_chunks_mut(CHUNK)
            .zip(g.par_chunks_mut(CHUNK))
            .zip(b.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(c, ((r, g), b))| {
                let (lo, hi) = (c * CHUNK, c * CHUNK + r.len());
                ResidualSpan {
                    off: &self.off[lo..hi],
                    weight: w,
                    res: std::array::from_fn(|ch| &self.res[ch][lo..hi]),
                    a,
                    q: std::array::from_fn(|k| &self.pcs[k][lo..hi]),
                    inv_c: &self.inv_cos[lo..hi],
                }
                .write([r, g, b]);
            });
        quadrature.albedo_of_channels([&r, &g, &b])
    }
}
