//! Projecting a table onto a basis: the fast 5-PC Tikhonov projection and the exact `f64` one onto
//! the first `k` PCs (data README step 5).

use super::coefficients::Coefficients;
use super::error::BasisError;
use super::isa::{LANES, has_avx2_fma};
use super::kind::{EPS32, NUM_COORDS};
use super::model::Basis;
use crate::mapping::{LOG_EPS, fast_ln};
use brdf_core::table::BrdfTable;
use rayon::prelude::*;

impl Basis {
    /// Project a table onto the first 5 PCs (Tikhonov η per channel) → [`Coefficients`].
    ///
    /// Cells the basis stores but the table marks invalid are left out of the least squares (a
    /// masked, regularised 5 × 5 solve); a table with the basis' mask takes the fast path.
    pub fn project(&self, table: &BrdfTable) -> Result<Coefficients, BasisError> {
        self.check_grid(table)?;
        if self.meta.row_count == 0 || self.meta.components < NUM_COORDS {
            return Err(BasisError::NothingToProject);
        }
        let (sums, invalid) = self.project_sums(table);
        let mut rgb = [[0.0; 3]; NUM_COORDS];
        if invalid == 0 {
            for k in 0..NUM_COORDS {
                let d = self.meta.pc_gram[k] + self.meta.eta;
                for c in 0..3 {
                    rgb[k][c] = sums[k][c] / d;
                }
            }
            return Ok(Coefficients::from_rgb(rgb));
        }
        let a = self.project_k(table, NUM_COORDS)?;
        rgb.copy_from_slice(&a[..NUM_COORDS]);
        Ok(Coefficients::from_rgb(rgb))
    }

    /// `Σ_rows Q_k · (ln(x·c+ε) − offset)` for k < 5 per channel, and the number of stored rows the
    /// table marks invalid (those contribute 0).
    fn project_sums(&self, table: &BrdfTable) -> ([[f64; 3]; NUM_COORDS], usize) {
        let chans = [table.channel(0), table.channel(1), table.channel(2)];
        let avx = has_avx2_fma();
        crate::ordered::ordered_reduce(
            self.parts.par_iter().map(|part| {
                let mut acc = [[0f64; 3]; NUM_COORDS];
                let mut invalid = 0usize;
                for run in &self.runs[part.runs.clone()] {
                    let (f0, r0, n) = (run.flat as usize, run.row as usize, run.len as usize);
                    let x = [
                        &chans[0][f0..f0 + n],
                        &chans[1][f0..f0 + n],
                        &chans[2][f0..f0 + n],
                    ];
                    let q = std::array::from_fn(|k| &self.pc(k)[r0..r0 + n]);
                    let c = &self.arrays.cos[r0..r0 + n];
                    let off = &self.offset[r0..r0 + n];
                    // (An AVX-512 build of this loop measured 5× slower: AVX2 for both.)
                    invalid += if avx {
                        // SAFETY: the CPU supports AVX2 and FMA (checked at run time).
                        unsafe { project_span_avx2(x, c, off, q, &mut acc) }
                    } else {
                        project_span(x, c, off, q, &mut acc)
                    };
                }
                (acc, invalid)
            }),
            ([[0f64; 3]; NUM_COORDS], 0),
            |(mut a, ia), (b, ib)| {
                for k in 0..NUM_COORDS {
                    for c in 0..3 {
                        a[k][c] += b[k][c];
                    }
                }
                (a, ia + ib)
            },
        )
    }

    /// Project onto the first `k ≤ K` PCs (exact `f64` masked regularised least squares; slower
    /// than [`Basis::project`], for analysis such as the error as a function of K). Returns
    /// `[pc][channel]`.
    pub fn project_k(&self, table: &BrdfTable, k: usize) -> Result<Vec<[f64; 3]>, BasisError> {
        self.check_grid(table)?;
        if k > self.meta.components {
            return Err(BasisError::WrongCoefficientCount {
                max: self.meta.components,
                got: k,
            });
        }
        let (ata, atb, nvalid, full) = crate::ordered::ordered_reduce(
            self.parts.par_iter().map(|part| {
                let mut ata = vec![0f64; k * k];
                let mut atb = vec![[0f64; 3]; k];
                let mut nvalid = 0usize;
                let mut q = vec![0f64; k];
                for run in &self.runs[part.runs.clone()] {
                    for i in 0..run.len as usize {
                        let f = run.flat as usize + i;
                        let r = run.row as usize + i;
                        let Some(rgb) = table.cell_rgb(f) else {
                            continue;
                        };
                        nvalid += 1;
                        let c = self.arrays.cos[r] as f64;
                        let off = self.offset[r] as f64;
                        for (kk, qk) in q.iter_mut().enumerate() {
                            *qk = self.pc(kk)[r] as f64;
                        }
                        for a in 0..k {
                            for b in 0..k {
                                ata[a * k + b] += q[a] * q[b];
                            }
                        }
                        for ch in 0..3 {
                            let m = ((rgb[ch] as f64) * c + LOG_EPS).ln() - off;
                            for kk in 0..k {
                                atb[kk][ch] += q[kk] * m;
                            }
                        }
                    }
                }
                (ata, atb, nvalid, 0usize)
            }),
            (vec![0f64; k * k], vec![[0f64; 3]; k], 0, 0),
            |(mut a, mut b, n, _), (a2, b2, n2, _)| {
                for (x, y) in a.iter_mut().zip(&a2) {
                    *x += y;
                }
                for (x, y) in b.iter_mut().zip(&b2) {
                    for c in 0..3 {
                        x[c] += y[c];
                    }
                }
                (a, b, n + n2, 0)
            },
        );
        let _ = full;
        if nvalid == 0 {
            return Err(BasisError::NothingToProject);
        }
        // (QᵀQ + ηI) α = Qᵀb over the valid rows.
        let mut m = nalgebra::DMatrix::<f64>::zeros(k, k);
        for a in 0..k {
            for b in 0..k {
                m[(a, b)] = ata[a * k + b] + if a == b { self.meta.eta } else { 0.0 };
            }
        }
        let mut out = vec![[0f64; 3]; k];
        let lu = m.lu();
        for ch in 0..3 {
            let rhs = nalgebra::DVector::from_iterator(k, atb.iter().map(|v| v[ch]));
            let sol = lu.solve(&rhs).ok_or(BasisError::NothingToProject)?;
            for kk in 0..k {
                out[kk][ch] = sol[kk];
            }
        }
        Ok(out)
    }
}

/// Accumulate `Σ q_k · (ln(x·c+ε) − off)` over one span; returns the number of invalid cells.
#[inline(always)]
fn project_span(
    x: [&[f32]; 3],
    c: &[f32],
    off: &[f32],
    q: [&[f32]; NUM_COORDS],
    acc: &mut [[f64; 3]; NUM_COORDS],
) -> usize {
    let n = c.len();
    let (cc, ct) = c.as_chunks::<LANES>();
    let (oc, _) = off.as_chunks::<LANES>();
    let xc: [&[[f32; LANES]]; 3] = std::array::from_fn(|ch| x[ch].as_chunks::<LANES>().0);
    let qc: [&[[f32; LANES]]; NUM_COORDS] = std::array::from_fn(|k| q[k].as_chunks::<LANES>().0);
    let mut a = [[[0f32; LANES]; 3]; NUM_COORDS];
    let mut bad = [0u32; LANES];
    for i in 0..cc.len() {
        let ci = &cc[i];
        let oi = &oc[i];
        let mut m = [[0f32; LANES]; 3];
        for ch in 0..3 {
            let xi = &xc[ch][i];
            for l in 0..LANES {
                let v = xi[l];
                let valid = v >= 0.0;
                let mm = fast_ln(v.max(0.0) * ci[l] + EPS32) - oi[l];
                m[ch][l] = if valid { mm } else { 0.0 };
                if ch == 0 {
                    bad[l] += (!valid) as u32;
                }
            }
        }
        for k in 0..NUM_COORDS {
            let qi = &qc[k][i];
            for ch in 0..3 {
                for l in 0..LANES {
                    a[k][ch][l] += qi[l] * m[ch][l];
                }
            }
        }
    }
    for k in 0..NUM_COORDS {
        for ch in 0..3 {
            acc[k][ch] += a[k][ch].iter().map(|v| *v as f64).sum::<f64>();
        }
    }
    let mut invalid = bad.iter().sum::<u32>() as usize;
    for j in n - ct.len()..n {
        if x[0][j] < 0.0 {
            invalid += 1;
            continue;
        }
        for ch in 0..3 {
            let m = (fast_ln(x[ch][j] * c[j] + EPS32) - off[j]) as f64;
            for k in 0..NUM_COORDS {
                acc[k][ch] += q[k][j] as f64 * m;
            }
        }
    }
    invalid
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn project_span_avx2(
    x: [&[f32]; 3],
    c: &[f32],
    off: &[f32],
    q: [&[f32]; NUM_COORDS],
    acc: &mut [[f64; 3]; NUM_COORDS],
) -> usize {
    project_span(x, c, off, q, acc)
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn project_span_avx2(
    x: [&[f32]; 3],
    c: &[f32],
    off: &[f32],
    q: [&[f32]; NUM_COORDS],
    acc: &mut [[f64; 3]; NUM_COORDS],
) -> usize {
    project_span(x, c, off, q, acc)
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::super::fit::fit_for_tests as fit;
    use super::*;
    use crate::testutil::{Lcg, random_lobe, synthetic_set};
    use brdf_core::{merl::Grid, table::TabulateOptions, table::tabulate};

    #[test]
    fn projection_of_training_column_equals_gram_coordinates() {
        let set = synthetic_set(12, Grid::COARSE, 7);
        let b = fit(&set, 6);
        let eta = b.meta().eta;
        for (j, (_, t)) in set.iter().enumerate() {
            let c = b.project(t).unwrap();
            for k in 0..NUM_COORDS {
                let lam = b.meta().pc_gram[k];
                for ch in 0..3 {
                    let want = lam / (lam + eta) * b.training_coordinates(3 * j + ch)[k];
                    let got = c.rgb()[k][ch];
                    assert!(
                        (got - want).abs() < 2e-4 * (1.0 + want.abs()),
                        "material {j} pc {k} ch {ch}: {got} vs {want}"
                    );
                }
            }
        }
        // Training coordinates are orthonormal columns of V.
        for a in 0..6 {
            for bb in 0..6 {
                let d: f64 = (0..36)
                    .map(|r| b.training_coordinates(r)[a] * b.training_coordinates(r)[bb])
                    .sum();
                assert!(
                    (d - if a == bb { 1.0 } else { 0.0 }).abs() < 1e-9,
                    "{a} {bb} {d}"
                );
            }
        }
    }

    #[test]
    fn fast_projection_matches_exact_f64_projection() {
        let set = synthetic_set(12, Grid::COARSE, 3);
        let b = fit(&set, 8);
        let mut rng = Lcg(99);
        let t = tabulate(
            &random_lobe(&mut rng, true),
            Grid::COARSE,
            TabulateOptions {
                horizon_tolerance: 0.01,
            },
        );
        let fast = b.project(&t).unwrap();
        let exact = b.project_k(&t, NUM_COORDS).unwrap();
        for k in 0..NUM_COORDS {
            for ch in 0..3 {
                let (f, e) = (fast.rgb()[k][ch], exact[k][ch]);
                assert!(
                    (f - e).abs() < 1e-4 * (1.0 + e.abs()),
                    "pc {k} ch {ch}: {f} vs {e}"
                );
            }
        }
    }

    #[test]
    fn masked_projection_is_close_to_unmasked() {
        let set = synthetic_set(12, Grid::COARSE, 4);
        let b = fit(&set, 6);
        let t = &set[5].1;
        let full = b.project(t).unwrap();
        let mut holes = t.clone();
        for f in b.row_cells().step_by(50) {
            holes.set_cell(f, None);
        }
        let masked = b.project(&holes).unwrap();
        for k in 0..NUM_COORDS {
            for ch in 0..3 {
                let (a, m) = (full.rgb()[k][ch], masked.rgb()[k][ch]);
                assert!(
                    (a - m).abs() < 0.05 * (0.1 + a.abs()),
                    "pc {k} ch {ch}: {a} vs {m}"
                );
            }
        }
    }

    #[test]
    fn grid_mismatch_is_an_error() {
        let set = synthetic_set(6, Grid::COARSE, 2);
        let b = fit(&set, 5);
        let other = BrdfTable::constant(Grid::new(10, 10, 20).unwrap(), [0.1; 3], Some(0.0));
        assert!(matches!(
            b.project(&other),
            Err(BasisError::TableGrid { .. })
        ));
    }
}
