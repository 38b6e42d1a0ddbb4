//! What an editing session knows of its original in each basis ([`Anchor`]) and the read-only
//! part of a session that every leg of an edit reads ([`EditContext`]): the models, the anchors,
//! the closed-form navigation between the bases and the options. [`crate::leg`] and
//! [`crate::session`] both import this file; it imports neither.

use crate::body::BodyRows;
use crate::error::EditError;
use crate::linear_nav::LinearNav;
use crate::models::EditModels;
use crate::options::EditOptions;
use brdf_core::BrdfTable;
use rayon::prelude::*;
use softpca_basis::basis::{Basis, BasisKind, Coefficients, LogResidual, NUM_COORDS, PerBasis};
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

/// A basis' per-row arrays and one material's residual at the quadrature cells the original
/// holds valid and the basis stores (structure of arrays, so the check streams like the
/// reconstruction does).
#[derive(Clone, Debug)]
pub(crate) struct QuadSubset {
    /// Index into the quadrature's cells.
    pub(crate) at: Vec<u32>,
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
        let mut q = QuadSubset {
            at: Vec::new(),
            off: Vec::new(),
            inv_cos: Vec::new(),
            pcs: std::array::from_fn(|_| Vec::new()),
            res: std::array::from_fn(|_| Vec::new()),
        };
        for (i, (&r, &f)) in rows.iter().zip(cells).enumerate() {
            if r == softpca_basis::basis::ROW_NONE || original.cell_rgb(f as usize).is_none() {
                continue;
            }
            let r = r as usize;
            q.at.push(i as u32);
            q.off.push(arrays.offset[r]);
            q.inv_cos.push(arrays.inv_cos[r]);
            for k in 0..NUM_COORDS {
                q.pcs[k].push(arrays.pcs[k][r]);
            }
            for c in 0..3 {
                q.res[c].push(residual.values[c * n + r]);
            }
        }
        q
    }

    /// Values at every quadrature cell (−1 where invalid), with the arithmetic of
    /// [`Basis::value_with_residual_at_row`] (the same bits).
    pub(crate) fn values(&self, a: &[[f32; 3]; NUM_COORDS], w: f32, cells: usize) -> Vec<[f32; 3]> {
        const CHUNK: usize = 16 * 1024;
        let n = self.at.len();
        let mut per_channel = [vec![0f32; n], vec![0f32; n], vec![0f32; n]];
        // (channel, chunk) tasks; each is a straight loop the compiler vectorises.
        let mut tasks = Vec::new();
        for (ch, v) in per_channel.iter_mut().enumerate() {
            for (c, out) in v.chunks_mut(CHUNK).enumerate() {
                tasks.push((ch, c * CHUNK, out));
            }
        }
        tasks.into_par_iter().for_each(|(ch, lo, out)| {
            let len = out.len();
            let off = &self.off[lo..lo + len];
            let ic = &self.inv_cos[lo..lo + len];
            let res = &self.res[ch][lo..lo + len];
            let [q0, q1, q2, q3, q4] = std::array::from_fn(|k| &self.pcs[k][lo..lo + len]);
            let a_ch = a.map(|ak| ak[ch]);
            for j in 0..len {
                let q = [q0[j], q1[j], q2[j], q3[j], q4[j]];
                out[j] = softpca_basis::basis::residual_channel_value(
                    off[j], w, res[j], &a_ch, &q, ic[j],
                );
            }
        });
        let mut out = vec![[-1.0f32; 3]; cells];
        let vals = (0..n).map(|j| [per_channel[0][j], per_channel[1][j], per_channel[2][j]]);
        for (&i, v) in self.at.iter().zip(vals) {
            out[i as usize] = v;
        }
        out
    }
}
