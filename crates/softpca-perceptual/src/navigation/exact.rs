//! Navigation between the bases in closed form ([`LinearNav`]): reconstruct-and-reproject of the
//! displayed table (5-PC part and the faded residual) as an affine map of the coefficients.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::AffineMap;
use brdf_core::table::BrdfTable;
use rayon::prelude::*;
use softpca_basis::basis::{Basis, LogResidual, NUM_COORDS};
use softpca_basis::mapping::LOG_EPS;

/// Reconstruct-and-reproject from basis A to B in closed form. With the log mapping shared by both
/// bases, `ln(x·c + ε)` of A's displayed table is `off_A + Σ Q_A α + w·r_A`, and B's projection is
/// linear in it: `α_B = G⁻¹ Q_Bᵀ(off_A − off_B + Q_A α + w·r_A)` over the cells both bases store and
/// the original holds valid, `G = Q_BᵀQ_B + ηI` (exactly `Basis::project`'s masked solve). The only
/// thing left out is the clamp at 0 of cells A reconstructs below zero.
///
/// That is [`AffineMap`]'s `α_B = A·α + t` (here computed exactly on this table's valid cells
/// instead of measured by probes over all cells, `probe` = 0) plus the residual term `w·ρ`.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearNav {
    /// `A = G⁻¹ Q_BᵀQ_A` and `t = G⁻¹ Q_Bᵀ(off_A − off_B)` (the same in every channel).
    pub map: AffineMap,
    /// `G⁻¹ Q_Bᵀ r_A` per channel, `[k][ch]`.
    pub rho: [[f64; 3]; NUM_COORDS],
}

impl LinearNav {
    /// The map from `a` to `b` on the cells both bases store and `original` holds valid, with
    /// `res_a`, the original's log residual beyond its projection on `a`.
    pub fn build(a: &Basis, b: &Basis, original: &BrdfTable, res_a: &LogResidual) -> LinearNav {
        let n = a.grid().cell_count();
        let mut row_a = vec![u32::MAX; n];
        for (r, f) in a.row_cells().enumerate() {
            row_a[f] = r as u32;
        }
        let cells_b: Vec<usize> = b.row_cells().collect();
        let rows_a = a.row_count();
        let off = |basis: &Basis, r: usize| {
            let (_, mean, median) = basis.row_mapping(r);
            mean as f64 + (median as f64 + LOG_EPS).ln()
        };
        type Acc = ([[f64; 5]; 5], [[f64; 5]; 5], [f64; 5], [[f64; 3]; 5]);
        let zero: Acc = ([[0.0; 5]; 5], [[0.0; 5]; 5], [0.0; 5], [[0.0; 3]; 5]);
        let (g, mq, tv, rv) = softpca_basis::ordered::ordered_reduce(
            cells_b.par_chunks(8192).enumerate().map(|(ci, chunk)| {
                let mut acc = zero;
                for (i, &f) in chunk.iter().enumerate() {
                    let rb = ci * 8192 + i;
                    let ra = row_a[f];
                    if ra == u32::MAX || !original.is_valid(f) {
                        continue;
                    }
                    let ra = ra as usize;
                    let qb: [f64; 5] = std::array::from_fn(|k| b.pc(k)[rb] as f64);
                    let qa: [f64; 5] = std::array::from_fn(|k| a.pc(k)[ra] as f64);
                    let d_off = off(a, ra) - off(b, rb);
                    let res: [f64; 3] =
                        std::array::from_fn(|ch| res_a.values[ch * rows_a + ra] as f64);
                    for k in 0..5 {
                        for j in 0..5 {
                            acc.0[k][j] += qb[k] * qb[j];
                            acc.1[k][j] += qb[k] * qa[j];
                        }
                        acc.2[k] += qb[k] * d_off;
                        for ch in 0..3 {
                            acc.3[k][ch] += qb[k] * res[ch];
                        }
                    }
                }
                acc
            }),
            zero,
            |mut x, y| {
                for k in 0..5 {
                    for j in 0..5 {
                        x.0[k][j] += y.0[k][j];
                        x.1[k][j] += y.1[k][j];
                    }
                    x.2[k] += y.2[k];
                    for ch in 0..3 {
                        x.3[k][ch] += y.3[k][ch];
                    }
                }
                x
            },
        );
        let eta = b.meta().eta;
        let mut gm = nalgebra::Matrix5::<f64>::zeros();
        for k in 0..5 {
            for j in 0..5 {
                gm[(k, j)] = g[k][j] + if k == j { eta } else { 0.0 };
            }
        }
        let ginv = gm
            .try_inverse()
            .unwrap_or_else(|| nalgebra::Matrix5::identity() * (1.0 / eta.max(1e-12)));
        let mut m = [[0.0; 5]; 5];
        let mut t = [0.0; 5];
        let mut rho = [[0.0; 3]; 5];
        for k in 0..5 {
            for l in 0..5 {
                let gi = ginv[(k, l)];
                for j in 0..5 {
                    m[k][j] += gi * mq[l][j];
                }
                t[k] += gi * tv[l];
                for ch in 0..3 {
                    rho[k][ch] += gi * rv[l][ch];
                }
            }
        }
        LinearNav {
            map: AffineMap {
                from: a.kind(),
                to: b.kind(),
                a: m,
                t: t.map(|v| [v; 3]),
                probe: 0.0,
            },
            rho,
        }
    }

    /// `α_B` for A's coefficients `alpha` and residual weight `w`.
    pub fn apply(&self, alpha: &[[f64; 3]; NUM_COORDS], w: f64) -> [[f64; 3]; NUM_COORDS] {
        let mut out = self.map.apply_rgb(alpha);
        for k in 0..NUM_COORDS {
            for ch in 0..3 {
                out[k][ch] += w * self.rho[k][ch];
            }
        }
        out
    }
}
