//! Reconstruction errors: the log-space RMS error of a reconstruction and the error as a function of
//! the number of components K.

use super::error::BasisError;
use super::isa::{LANES, has_avx2_fma};
use super::kind::EPS32;
use super::model::{Basis, Part, Run};
use crate::mapping::{LOG_EPS, fast_ln};
use brdf_core::table::BrdfTable;
use rayon::prelude::*;

/// The component counts an error-vs-K table reports: those of 1, 2, 3, 5, 8, 12, 20, 30, 50, 80,
/// 120, 200, 300 below `k_max`, then `k_max` itself.
pub fn error_k_list(k_max: usize) -> Vec<usize> {
    const STEPS: [usize; 13] = [1, 2, 3, 5, 8, 12, 20, 30, 50, 80, 120, 200, 300];
    let mut v: Vec<usize> = STEPS.iter().copied().filter(|&k| k < k_max).collect();
    if k_max > 0 {
        v.push(k_max);
    }
    v
}

impl Basis {
    /// Reconstruction error of `reconstructed` against `original`: the cosine-weighted RMS of the
    /// difference of the log-mapped values `ln(x·c + ε)` over the cells both tables and the basis
    /// hold valid, `sqrt(Σ c·Σ_ch Δ² / (3·Σ c))`. Dimensionless (a log ratio): 0.1 ≈ 10 %.
    pub fn log_rms_error(
        &self,
        original: &BrdfTable,
        reconstructed: &BrdfTable,
    ) -> Result<f64, BasisError> {
        self.check_grid(original)?;
        self.check_grid(reconstructed)?;
        let (num, den) = crate::ordered::ordered_reduce(
            self.parts.par_iter().map(|part| {
                let (mut num, mut den) = (0f64, 0f64);
                for run in &self.runs[part.runs.clone()] {
                    for i in 0..run.len as usize {
                        let f = run.flat as usize + i;
                        let r = run.row as usize + i;
                        let (Some(a), Some(b)) = (original.cell_rgb(f), reconstructed.cell_rgb(f))
                        else {
                            continue;
                        };
                        let c = self.arrays.cos[r] as f64;
                        let mut s = 0.0;
                        for ch in 0..3 {
                            let d = ((a[ch] as f64) * c + LOG_EPS).ln()
                                - ((b[ch] as f64) * c + LOG_EPS).ln();
                            s += d * d;
                        }
                        num += c * s;
                        den += 3.0 * c;
                    }
                }
                (num, den)
            }),
            (0.0, 0.0),
            |a, b| (a.0 + b.0, a.1 + b.1),
        );
        if den <= 0.0 {
            return Err(BasisError::NothingToProject);
        }
        Ok((num / den).sqrt())
    }

    /// The reconstruction error as a function of K: for each `K` of `ks` (each in 1..=components)
    /// and each table, the [`Basis::log_rms_error`] of [`Basis::reconstruct_k`] of
    /// [`Basis::project_k`] with `K` components. Returns `[table][ks index]`.
    ///
    /// Tables valid on every stored cell (e.g. the training materials) take a fast path: `QᵀQ`
    /// once, `Qᵀb` per table, the regularised `K × K` solves, then one pass over the cells for all
    /// K (log-mapped values in `f32`, sums in `f64`). Others go through the exact functions.
    pub fn error_vs_k(
        &self,
        tables: &[&BrdfTable],
        ks: &[usize],
    ) -> Result<Vec<Vec<f64>>, BasisError> {
        let kmax = ks.iter().copied().max().unwrap_or(0);
        if kmax > self.meta.components || ks.contains(&0) {
            return Err(BasisError::WrongCoefficientCount {
                max: self.meta.components,
                got: kmax,
            });
        }
        for t in tables {
            self.check_grid(t)?;
        }
        if self.meta.row_count == 0 {
            return Err(BasisError::NothingToProject);
        }
        // QᵀQ over all stored rows (f64).
        let qtq = crate::ordered::ordered_reduce(
            self.parts.par_iter().map(|part| {
                let mut a = vec![0f64; kmax * kmax];
                for run in &self.runs[part.runs.clone()] {
                    let (r0, n) = (run.row as usize, run.len as usize);
                    for i in 0..kmax {
                        for j in i..kmax {
                            let (qi, qj) = (&self.pc(i)[r0..r0 + n], &self.pc(j)[r0..r0 + n]);
                            a[i * kmax + j] +=
                                qi.iter().zip(qj).map(|(x, y)| (x * y) as f64).sum::<f64>();
                        }
                    }
                }
                a
            }),
            vec![0f64; kmax * kmax],
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(&b) {
                    *x += y;
                }
                a
            },
        );
        let mut out = Vec::with_capacity(tables.len());
        for t in tables {
            let complete = self.runs.iter().all(|r| {
                t.channel(0)[r.flat as usize..(r.flat + r.len) as usize]
                    .iter()
                    .all(|v| *v >= 0.0)
            });
            if !complete {
                let mut e = Vec::with_capacity(ks.len());
                for &k in ks {
                    let c = self.project_k(t, k)?;
                    e.push(self.log_rms_error(t, &self.reconstruct_k(&c)?)?);
                }
                out.push(e);
                continue;
            }
            // Qᵀ(L − offset) per channel, L = ln(x·c + ε).
            let avx = has_avx2_fma();
            let qtb = crate::ordered::ordered_reduce(
                self.parts.par_iter().map(|part| {
                    let mut acc = vec![[0f64; 3]; kmax];
                    if avx {
                        // SAFETY: AVX2 and FMA are available (checked at run time).
                        unsafe { self.qtb_part_avx2(part, t, &mut acc) }
                    } else {
                        self.qtb_part(part, t, &mut acc)
                    }
                    acc
                }),
                vec![[0f64; 3]; kmax],
                |mut a, b| {
                    for (x, y) in a.iter_mut().zip(&b) {
                        for c in 0..3 {
                            x[c] += y[c];
                        }
                    }
                    a
                },
            );
            // Coefficients per K: (QᵀQ + ηI)_{K×K} α = (Qᵀb)_K, per channel (f32 for the pass).
            let mut alphas: Vec<Vec<[f32; 3]>> = Vec::with_capacity(ks.len());
            for &k in ks {
                let m = nalgebra::DMatrix::<f64>::from_fn(k, k, |i, j| {
                    let (a, b) = if i <= j { (i, j) } else { (j, i) };
                    qtq[a * kmax + b] + if i == j { self.meta.eta } else { 0.0 }
                });
                let lu = m.lu();
                let mut al = vec![[0f32; 3]; k];
                for ch in 0..3 {
                    let rhs = nalgebra::DVector::from_iterator(k, qtb[..k].iter().map(|v| v[ch]));
                    let sol = lu.solve(&rhs).ok_or(BasisError::NothingToProject)?;
                    for kk in 0..k {
                        al[kk][ch] = sol[kk] as f32;
                    }
                }
                alphas.push(al);
            }
            let (num, den) = crate::ordered::ordered_reduce(
                self.parts.par_iter().map(|part| {
                    let mut num = vec![0f64; ks.len()];
                    let den = if avx {
                        // SAFETY: AVX2 and FMA are available (checked at run time).
                        unsafe { self.error_part_avx2(part, t, &alphas, &mut num) }
                    } else {
                        self.error_part(part, t, &alphas, &mut num)
                    };
                    (num, den)
                }),
                (vec![0f64; ks.len()], 0.0),
                |(mut a, da), (b, db)| {
                    for (x, y) in a.iter_mut().zip(&b) {
                        *x += y;
                    }
                    (a, da + db)
                },
            );
            if den <= 0.0 {
                return Err(BasisError::NothingToProject);
            }
            out.push(num.iter().map(|v| (v / den).sqrt()).collect());
        }
        Ok(out)
    }

    /// `L − offset = ln(x·c + ε) − offset` of one run of a table, per channel, into `l` (padded
    /// with zeros to a multiple of the lane count).
    #[inline(always)]
    fn run_logs(&self, t: &BrdfTable, run: &Run, l: &mut [Vec<f32>; 3]) {
        let (f0, r0, n) = (run.flat as usize, run.row as usize, run.len as usize);
        let c = &self.arrays.cos[r0..r0 + n];
        let off = &self.offset[r0..r0 + n];
        for (ch, dst) in l.iter_mut().enumerate() {
            dst.resize(n.next_multiple_of(LANES), 0.0);
            let src = &t.channel(ch)[f0..f0 + n];
            let (sc, st) = src.as_chunks::<LANES>();
            let (cc, ct) = c.as_chunks::<LANES>();
            let (oc, ot) = off.as_chunks::<LANES>();
            let (dc, dt) = dst.as_chunks_mut::<LANES>();
            for (((d, x), c), o) in dc.iter_mut().zip(sc).zip(cc).zip(oc) {
                for i in 0..LANES {
                    d[i] = fast_ln(x[i] * c[i] + EPS32) - o[i];
                }
            }
            debug_assert!(dt.is_empty());
            let tail = &mut dc[sc.len()..];
            if let Some(d) = tail.first_mut() {
                for i in 0..LANES {
                    d[i] = if i < st.len() {
                        fast_ln(st[i] * ct[i] + EPS32) - ot[i]
                    } else {
                        0.0
                    };
                }
            }
        }
    }

    /// `acc[k][ch] += Σ Q_k·(L − offset)` over one part.
    #[inline(always)]
    fn qtb_part(&self, part: &Part, t: &BrdfTable, acc: &mut [[f64; 3]]) {
        let mut l: [Vec<f32>; 3] = Default::default();
        for run in &self.runs[part.runs.clone()] {
            self.run_logs(t, run, &mut l);
            let (r0, n) = (run.row as usize, run.len as usize);
            let np = n.next_multiple_of(LANES);
            for (k, a) in acc.iter_mut().enumerate() {
                let q = &self.pc(k)[r0..r0 + n];
                let (qc, qt) = q.as_chunks::<LANES>();
                for (ch, lc) in l.iter().enumerate() {
                    let (lcc, _) = lc[..np].as_chunks::<LANES>();
                    let mut lanes = [0f32; LANES];
                    for (qv, lv) in qc.iter().zip(lcc) {
                        for i in 0..LANES {
                            lanes[i] += qv[i] * lv[i];
                        }
                    }
                    let mut sum: f64 = lanes.iter().map(|v| *v as f64).sum();
                    if let Some(lv) = lcc.get(qc.len()) {
                        for (i, qv) in qt.iter().enumerate() {
                            sum += (qv * lv[i]) as f64;
                        }
                    }
                    a[ch] += sum;
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn qtb_part_avx2(&self, part: &Part, t: &BrdfTable, acc: &mut [[f64; 3]]) {
        self.qtb_part(part, t, acc)
    }

    #[cfg(not(target_arch = "x86_64"))]
    unsafe fn qtb_part_avx2(&self, part: &Part, t: &BrdfTable, acc: &mut [[f64; 3]]) {
        self.qtb_part(part, t, acc)
    }

    /// Over one part: `num[i] += Σ c·Σ_ch (L − max(m_i, ln ε))²` for the reconstruction `m_i` from
    /// `alphas[i]`; returns `Σ 3c`.
    #[inline(always)]
    fn error_part(
        &self,
        part: &Part,
        t: &BrdfTable,
        alphas: &[Vec<[f32; 3]>],
        num: &mut [f64],
    ) -> f64 {
        let ln_eps = EPS32.ln();
        let mut l: [Vec<f32>; 3] = Default::default();
        let (mut m, mut s, mut opad) = (Vec::new(), Vec::new(), Vec::new());
        let mut den = 0f64;
        for run in &self.runs[part.runs.clone()] {
            self.run_logs(t, run, &mut l);
            let (r0, n) = (run.row as usize, run.len as usize);
            let c = &self.arrays.cos[r0..r0 + n];
            den += 3.0 * c.iter().map(|v| *v as f64).sum::<f64>();
            // Whole chunks of lanes; the padded tail has c = 0 (and L − offset = 0).
            let np = n.next_multiple_of(LANES);
            let nc = np / LANES;
            opad.clear();
            opad.extend_from_slice(&self.offset[r0..r0 + n]);
            opad.resize(np, 0f32);
            m.resize(np, 0f32);
            s.resize(np, 0f32);
            for (ki, al) in alphas.iter().enumerate() {
                s.fill(0.0);
                for (ch, lc) in l.iter().enumerate() {
                    // m ← Σ α_k Q_k (the offset is already taken out of L).
                    m.fill(0.0);
                    for (k, a) in al.iter().enumerate() {
                        let q = &self.pc(k)[r0..r0 + n];
                        let ak = a[ch];
                        let (qc, qt) = q.as_chunks::<LANES>();
                        let (mc, _) = m.as_chunks_mut::<LANES>();
                        for (mv, qv) in mc.iter_mut().zip(qc) {
                            for i in 0..LANES {
                                mv[i] += ak * qv[i];
                            }
                        }
                        if let Some(mv) = mc.get_mut(qc.len()) {
                            for (i, qv) in qt.iter().enumerate() {
                                mv[i] += ak * qv;
                            }
                        }
                    }
                    let (mc, _) = m.as_chunks::<LANES>();
                    let (sc, _) = s.as_chunks_mut::<LANES>();
                    let (lcc, _) = lc[..np].as_chunks::<LANES>();
                    let (oc, _) = opad.as_chunks::<LANES>();
                    for j in 0..nc {
                        let o = &oc[j];
                        for i in 0..LANES {
                            // L − max(offset + Σ α Q, ln ε), with L stored minus the offset.
                            let d = lcc[j][i] + o[i] - (mc[j][i] + o[i]).max(ln_eps);
                            sc[j][i] += d * d;
                        }
                    }
                }
                let (sc, _) = s.as_chunks::<LANES>();
                let (ccs, cts) = c.as_chunks::<LANES>();
                let mut lanes = [0f32; LANES];
                for (sv, cv) in sc.iter().zip(ccs) {
                    for i in 0..LANES {
                        lanes[i] += sv[i] * cv[i];
                    }
                }
                let mut sum: f64 = lanes.iter().map(|v| *v as f64).sum();
                if let Some(sv) = sc.get(ccs.len()) {
                    for (i, cv) in cts.iter().enumerate() {
                        sum += (sv[i] * cv) as f64;
                    }
                }
                num[ki] += sum;
            }
        }
        den
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn error_part_avx2(
        &self,
        part: &Part,
        t: &BrdfTable,
        alphas: &[Vec<[f32; 3]>],
        num: &mut [f64],
    ) -> f64 {
        self.error_part(part, t, alphas, num)
    }

    #[cfg(not(target_arch = "x86_64"))]
    unsafe fn error_part_avx2(
        &self,
        part: &Part,
        t: &BrdfTable,
        alphas: &[Vec<[f32; 3]>],
        num: &mut [f64],
    ) -> f64 {
        self.error_part(part, t, alphas, num)
    }

    /// Project `table`, reconstruct it from 5 PCs and return the [`Basis::log_rms_error`].
    pub fn reconstruction_error(&self, table: &BrdfTable) -> Result<f64, BasisError> {
        let c = self.project(table)?;
        self.log_rms_error(table, &self.reconstruct(&c))
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::super::fit::fit_for_tests as fit;
    use super::*;
    use crate::testutil::{Lcg, random_lobe, synthetic_set};
    use brdf_core::{merl::Grid, table::TabulateOptions, table::tabulate};

    #[test]
    fn error_vs_k_matches_the_exact_path_and_falls_with_k() {
        let set = synthetic_set(24, Grid::COARSE, 11);
        let b = fit(&set, 20);
        let ks = error_k_list(20);
        assert_eq!(ks, vec![1, 2, 3, 5, 8, 12, 20]);
        let tables: Vec<&BrdfTable> = set.iter().map(|(_, t)| t).collect();
        let fast = b.error_vs_k(&tables, &ks).unwrap();
        // Independently: exact f64 masked least squares, f64 reconstruction, the error function.
        let mut mean = vec![0.0; ks.len()];
        let mut mean_fast = vec![0.0; ks.len()];
        for (i, t) in tables.iter().enumerate() {
            for (ki, &k) in ks.iter().enumerate() {
                let c = b.project_k(t, k).unwrap();
                let want = b.log_rms_error(t, &b.reconstruct_k(&c).unwrap()).unwrap();
                let got = fast[i][ki];
                assert!(
                    (got - want).abs() < 1e-4 * (1.0 + want),
                    "material {i} K {k}: {got} vs {want}"
                );
                mean[ki] += want / tables.len() as f64;
                mean_fast[ki] += got / tables.len() as f64;
            }
        }
        for m in [&mean, &mean_fast] {
            for w in m.windows(2) {
                assert!(w[1] < w[0], "mean error must fall with K: {m:?}");
            }
        }
        assert!(mean[ks.len() - 1] < 0.5 * mean[0], "{mean:?}");
        // A table with cells the basis stores but it lacks takes the exact path.
        let mut t = set[0].1.clone();
        let f = b.row_cells().nth(10).unwrap();
        t.set_cell(f, None);
        let e = b.error_vs_k(&[&t], &[3]).unwrap();
        let c = b.project_k(&t, 3).unwrap();
        let want = b.log_rms_error(&t, &b.reconstruct_k(&c).unwrap()).unwrap();
        assert_eq!(e[0][0], want);
        assert!(b.error_vs_k(&[&t], &[21]).is_err());
    }

    #[test]
    fn error_decreases_with_k() {
        let set = synthetic_set(24, Grid::COARSE, 11);
        let b = fit(&set, 12);
        let mut rng = Lcg(5);
        for specular in [false, true] {
            let t = tabulate(
                &random_lobe(&mut rng, specular),
                Grid::COARSE,
                TabulateOptions {
                    horizon_tolerance: 0.01,
                },
            );
            let errs: Vec<f64> = (1..=12)
                .map(|k| {
                    let c = b.project_k(&t, k).unwrap();
                    b.log_rms_error(&t, &b.reconstruct_k(&c).unwrap()).unwrap()
                })
                .collect();
            // The weighted, clamped table error falls overall...
            assert!(errs[11] < errs[4] && errs[4] < 0.5 * errs[0], "{errs:?}");
            // ...and the least-squares objective (unweighted log-space residual) at every step.
            let ls: Vec<f64> = (1..=12)
                .map(|k| {
                    let c = b.project_k(&t, k).unwrap();
                    let mut s = 0.0;
                    for (r, f) in b.row_cells().enumerate() {
                        let (cos, _, _) = b.row_mapping(r);
                        let rgb = t.cell_rgb(f).unwrap();
                        for ch in 0..3 {
                            let mut m = b.offset[r] as f64;
                            for (kk, ck) in c.iter().enumerate() {
                                m += ck[ch] * b.pc(kk)[r] as f64;
                            }
                            let d = ((rgb[ch] as f64) * cos as f64 + LOG_EPS).ln() - m;
                            s += d * d;
                        }
                    }
                    s
                })
                .collect();
            for w in ls.windows(2) {
                assert!(w[1] <= w[0] * (1.0 + 1e-6), "{ls:?}");
            }
            // The fast 5-PC path gives the same error as the exact one.
            let e5 = b.reconstruction_error(&t).unwrap();
            assert!(
                (e5 - errs[4]).abs() < 1e-3 * (1.0 + errs[4]),
                "{e5} vs {}",
                errs[4]
            );
        }
    }
}
