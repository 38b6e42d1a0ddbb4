//! Reconstructing a table from coefficients, and the log-space residual of a table beyond its 5-PC
//! approximation (added back during edits).

use super::coefficients::Coefficients;
use super::error::BasisError;
use super::isa::Isa;
use super::kind::{BasisKind, EPS32, NUM_COORDS};
use super::model::Basis;
use crate::mapping::{LOG_EPS, fast_exp};
use brdf_core::merl::INVALID_VALUE;
use brdf_core::{merl::Grid, table::BrdfTable};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::mem::MaybeUninit;

/// What the first 5 PCs of a basis do not capture of one table: the log-space residual
/// `ln(x·c + ε) − offset − Σ α_k Q_k` per stored cell and channel, for adding back during edits
/// (see [`Basis::reconstruct_with_residual`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LogResidual {
    /// Basis it belongs to.
    pub kind: BasisKind,
    /// Grid of the basis.
    pub grid: Grid,
    /// Channel-major residual over the basis' rows (`3 × rows`); 0 where the table was invalid.
    pub values: Vec<f32>,
    /// Rows where the original table was invalid (restored as invalid).
    pub invalid_rows: Vec<u32>,
}

impl LogResidual {
    /// RMS of the residual over valid rows and channels.
    pub fn rms(&self) -> f64 {
        let n = self.values.len() as f64 - 3.0 * self.invalid_rows.len() as f64;
        if n <= 0.0 {
            return 0.0;
        }
        (self.values.iter().map(|v| (*v as f64).powi(2)).sum::<f64>() / n).sqrt()
    }
}

impl Basis {
    /// One stored row of [`Basis::reconstruct_with_residual`] (the same `f32` arithmetic, so the
    /// same bits as the table): `a` = [`Coefficients::rgb_f32`], `residual` from
    /// [`Basis::log_residual`] (its rows the original marked invalid are the caller's to skip).
    #[inline]
    pub fn value_with_residual_at_row(
        &self,
        r: usize,
        a: &[[f32; 3]; NUM_COORDS],
        residual: &LogResidual,
        weight: f32,
    ) -> [f32; 3] {
        let rows = self.meta.row_count;
        let q: [f32; NUM_COORDS] = std::array::from_fn(|k| self.pc(k)[r]);
        std::array::from_fn(|ch| {
            residual_channel_value(
                self.offset[r],
                weight,
                residual.values[ch * rows + r],
                &a.map(|ak| ak[ch]),
                &q,
                self.inv_cos[r],
            )
        })
    }

    /// Reconstruct a full table from 5 × 3 coefficients: cells the basis stores get
    /// `max((exp(offset + Σ α Q) − ε)/c, 0)`, all other cells are invalid (−1). Never NaN.
    pub fn reconstruct(&self, coeffs: &Coefficients) -> BrdfTable {
        let a = coeffs.rgb_f32();
        self.reconstruct_with(&a, None, 0.0)
    }

    /// Reconstruct from the first `k = coeffs.len() ≤ K` components (`[pc][channel]`).
    pub fn reconstruct_k(&self, coeffs: &[[f64; 3]]) -> Result<BrdfTable, BasisError> {
        let k = coeffs.len();
        if k > self.meta.components {
            return Err(BasisError::WrongCoefficientCount {
                max: self.meta.components,
                got: k,
            });
        }
        let n = self.meta.grid.cell_count();
        let mut values = vec![INVALID_VALUE; 3 * n];
        for (r, f) in self.row_cells().enumerate() {
            for ch in 0..3 {
                let mut m = self.offset[r] as f64;
                for (kk, c) in coeffs.iter().enumerate() {
                    m += c[ch] * self.pc(kk)[r] as f64;
                }
                let v = ((m.min(80.0).exp() - LOG_EPS) * self.inv_cos[r] as f64).max(0.0);
                values[ch * n + f] = v as f32;
            }
        }
        Ok(self.table_from_values(values))
    }

    fn table_from_values(&self, values: Vec<f32>) -> BrdfTable {
        // Every value written is finite (the exponent is clamped, 1/c ≤ 100) and either ≥ 0 or
        // −1 in all three channels of a cell (cells outside the basis), so the validation pass of
        // `from_channel_major` (≈ 8 ms on the MERL grid) is not needed.
        BrdfTable::from_normalized_unchecked(self.meta.grid, values)
    }

    /// The log-space residual of `table` beyond its 5-PC approximation `coeffs` in this basis.
    pub fn log_residual(
        &self,
        table: &BrdfTable,
        coeffs: &Coefficients,
    ) -> Result<LogResidual, BasisError> {
        self.check_grid(table)?;
        let rows = self.meta.row_count;
        let mut values = vec![0f32; 3 * rows];
        let mut invalid_rows = Vec::new();
        let a = coeffs.rgb();
        for (r, f) in self.row_cells().enumerate() {
            let Some(rgb) = table.cell_rgb(f) else {
                invalid_rows.push(r as u32);
                continue;
            };
            let c = self.arrays.cos[r] as f64;
            for ch in 0..3 {
                let mut model = self.offset[r] as f64;
                for (k, ak) in a.iter().enumerate() {
                    model += ak[ch] * self.pc(k)[r] as f64;
                }
                let m = ((rgb[ch] as f64) * c + LOG_EPS).ln();
                values[ch * rows + r] = (m - model) as f32;
            }
        }
        Ok(LogResidual {
            kind: self.meta.kind,
            grid: self.meta.grid,
            values,
            invalid_rows,
        })
    }

    /// Reconstruct with `weight × residual` added in log space: weight 1 and the coefficients the
    /// residual was computed with give the original table back (to float precision); cells the
    /// original marked invalid stay invalid.
    pub fn reconstruct_with_residual(
        &self,
        coeffs: &Coefficients,
        residual: &LogResidual,
        weight: f32,
    ) -> Result<BrdfTable, BasisError> {
        if residual.kind != self.meta.kind
            || residual.grid != self.meta.grid
            || residual.values.len() != 3 * self.meta.row_count
        {
            return Err(BasisError::ResidualMismatch {
                kind: residual.kind,
                grid: residual.grid,
            });
        }
        let a = coeffs.rgb_f32();
        let rows = self.meta.row_count;
        let res = [
            &residual.values[..rows],
            &residual.values[rows..2 * rows],
            &residual.values[2 * rows..],
        ];
        let mut t = self.reconstruct_with(&a, Some(res), weight);
        for &r in &residual.invalid_rows {
            if let Some(f) = self.cell_of_row(r as usize) {
                t.set_cell(f, None);
            }
        }
        Ok(t)
    }

    fn reconstruct_with(
        &self,
        a: &[[f32; 3]; NUM_COORDS],
        residual: Option<[&[f32]; 3]>,
        weight: f32,
    ) -> BrdfTable {
        let n = self.meta.grid.cell_count();
        if self.parts.is_empty() || self.meta.components < NUM_COORDS {
            return BrdfTable::invalid(self.meta.grid);
        }
        // Every element is written below (the parts tile the grid; inside a part, runs get the
        // model and the gaps −1), so the buffer is not zeroed first (that memset was a quarter
        // of the reconstruction time).
        let mut values: Vec<f32> = Vec::with_capacity(3 * n);
        {
            let (r_all, gb) = values.spare_capacity_mut()[..3 * n].split_at_mut(n);
            let (g_all, b_all) = gb.split_at_mut(n);
            let mut slices = Vec::with_capacity(self.parts.len());
            let (mut r_rest, mut g_rest, mut b_rest) = (r_all, g_all, b_all);
            for part in &self.parts {
                let len = part.flat_end - part.flat_start;
                let (r0, r1) = r_rest.split_at_mut(len);
                let (g0, g1) = g_rest.split_at_mut(len);
                let (b0, b1) = b_rest.split_at_mut(len);
                slices.push((part, [r0, g0, b0]));
                r_rest = r1;
                g_rest = g1;
                b_rest = b1;
            }
            let isa = Isa::detect();
            const INVALID: MaybeUninit<f32> = MaybeUninit::new(INVALID_VALUE);
            let covered: usize = slices.iter().map(|(_, o)| o[0].len()).sum();
            assert_eq!(covered, n, "the parts must tile the grid");
            slices.into_par_iter().for_each(|(part, mut out)| {
                let mut pos = part.flat_start;
                for run in &self.runs[part.runs.clone()] {
                    let (f0, r0, len) = (run.flat as usize, run.row as usize, run.len as usize);
                    for o in out.iter_mut() {
                        o[pos - part.flat_start..f0 - part.flat_start].fill(INVALID);
                    }
                    let lo = f0 - part.flat_start;
                    let [or, og, ob] = &mut out;
                    let outs = [
                        &mut or[lo..lo + len],
                        &mut og[lo..lo + len],
                        &mut ob[lo..lo + len],
                    ];
                    let q = std::array::from_fn(|k| &self.pc(k)[r0..r0 + len]);
                    let off = &self.offset[r0..r0 + len];
                    let ic = &self.inv_cos[r0..r0 + len];
                    match residual {
                        None => match isa {
                            // SAFETY: AVX-512F, AVX2 and FMA are available (detected at run time).
                            Isa::Avx512 => unsafe { reconstruct_span_avx512(a, q, off, ic, outs) },
                            // SAFETY: AVX2 and FMA are available (detected at run time).
                            Isa::Avx2 => unsafe { reconstruct_span_avx2(a, q, off, ic, outs) },
                            Isa::Portable => reconstruct_span(a, q, off, ic, outs),
                        },
                        Some(res) => {
                            let rs = [
                                &res[0][r0..r0 + len],
                                &res[1][r0..r0 + len],
                                &res[2][r0..r0 + len],
                            ];
                            reconstruct_span_residual(a, q, off, ic, rs, weight, outs)
                        }
                    }
                    pos = f0 + len;
                }
                for o in out.iter_mut() {
                    o[pos - part.flat_start..].fill(INVALID);
                }
            });
        }
        // SAFETY: all 3·n elements were initialised above (the parts cover 0..n, asserted, and
        // every cell of a part is written in each channel).
        unsafe { values.set_len(3 * n) };
        self.table_from_values(values)
    }

    /// Value (1/sr) of the 5-PC reconstruction at one cell, without building a table: five
    /// multiply-adds and an exponential per channel. `None` if the basis does not store the cell.
    pub fn value_at(&self, flat: usize, coeffs: &Coefficients) -> Option<[f64; 3]> {
        let r = self.row_of_cell(flat)?;
        Some(self.value_at_row(r, coeffs))
    }

    /// As [`Basis::value_at`], by stored row.
    pub fn value_at_row(&self, r: usize, coeffs: &Coefficients) -> [f64; 3] {
        let a = coeffs.rgb();
        let mut out = [0.0; 3];
        for (ch, o) in out.iter_mut().enumerate() {
            let mut m = self.offset[r] as f64;
            for (k, ak) in a.iter().enumerate() {
                m += ak[ch] * self.pc(k)[r] as f64;
            }
            *o = ((m.min(80.0).exp() - LOG_EPS) * self.inv_cos[r] as f64).max(0.0);
        }
        out
    }
}

#[inline(always)]
fn reconstruct_span(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    let n = off.len();
    let [o0, o1, o2] = out;
    let (o0, o1, o2) = (&mut o0[..n], &mut o1[..n], &mut o2[..n]);
    let (q0, q1, q2, q3, q4) = (&q[0][..n], &q[1][..n], &q[2][..n], &q[3][..n], &q[4][..n]);
    let inv_c = &inv_c[..n];
    // No closures here: a closure inside a `#[target_feature]` function is compiled without the
    // feature and called per element (measured: 4× slower than plain SSE2).
    let [a0, a1, a2, a3, a4] = *a;
    for i in 0..n {
        let base = off[i];
        let ic = inv_c[i];
        let (x0, x1, x2, x3, x4) = (q0[i], q1[i], q2[i], q3[i], q4[i]);
        let m0 = base + a0[0] * x0 + a1[0] * x1 + a2[0] * x2 + a3[0] * x3 + a4[0] * x4;
        let m1 = base + a0[1] * x0 + a1[1] * x1 + a2[1] * x2 + a3[1] * x3 + a4[1] * x4;
        let m2 = base + a0[2] * x0 + a1[2] * x1 + a2[2] * x2 + a3[2] * x3 + a4[2] * x4;
        o0[i] = MaybeUninit::new(((fast_exp(m0) - EPS32) * ic).max(0.0));
        o1[i] = MaybeUninit::new(((fast_exp(m1) - EPS32) * ic).max(0.0));
        o2[i] = MaybeUninit::new(((fast_exp(m2) - EPS32) * ic).max(0.0));
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn reconstruct_span_avx2(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    reconstruct_span(a, q, off, inv_c, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn reconstruct_span_avx512(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    reconstruct_span(a, q, off, inv_c, out)
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn reconstruct_span_avx2(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    reconstruct_span(a, q, off, inv_c, out)
}

#[cfg(not(target_arch = "x86_64"))]
unsafe fn reconstruct_span_avx512(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    reconstruct_span(a, q, off, inv_c, out)
}

fn reconstruct_span_residual(
    a: &[[f32; 3]; NUM_COORDS],
    q: [&[f32]; NUM_COORDS],
    off: &[f32],
    inv_c: &[f32],
    res: [&[f32]; 3],
    weight: f32,
    out: [&mut [MaybeUninit<f32>]; 3],
) {
    let span = ResidualSpan {
        off,
        weight,
        res,
        a,
        q,
        inv_c,
    };
    span.write_with(Isa::detect(), out);
}

/// The reconstruction with residual over a run of rows, in structure-of-arrays form (every
/// slice as long as `off`): what [`residual_channel_value`] gives row by row and channel by
/// channel, the same bits, computed as wide as the CPU allows.
#[derive(Clone, Copy, Debug)]
pub struct ResidualSpan<'a> {
    /// The basis offset per row.
    pub off: &'a [f32],
    /// Weight of the residual.
    pub weight: f32,
    /// The residual per channel and row.
    pub res: [&'a [f32]; 3],
    /// The coefficients (`a[k][channel]`).
    pub a: &'a [[f32; 3]; NUM_COORDS],
    /// The basis' first five components per row.
    pub q: [&'a [f32]; NUM_COORDS],
    /// `1/c` (the inverse cosine weight) per row.
    pub inv_c: &'a [f32],
}

impl ResidualSpan<'_> {
    /// The values, one slice per channel (each as long as `off`).
    ///
    /// # Panics
    /// If a slice is shorter than `off` or an output is not as long as it.
    pub fn write(&self, out: [&mut [f32]; 3]) {
        // SAFETY: `f32` and `MaybeUninit<f32>` have the same layout; every element is written.
        let out = out.map(|o| unsafe { &mut *(o as *mut [f32] as *mut [MaybeUninit<f32>]) });
        self.write_with(Isa::detect(), out)
    }

    fn write_with(&self, isa: Isa, out: [&mut [MaybeUninit<f32>]; 3]) {
        let n = self.off.len();
        assert!(
            out.iter().all(|o| o.len() == n)
                && self.res.iter().all(|r| r.len() >= n)
                && self.inv_c.len() >= n
                && self.q.iter().all(|q| q.len() >= n),
            "a residual span's slices must be as long as its offsets"
        );
        match isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX-512F, AVX2 and FMA are available (detected at run time).
            Isa::Avx512 => unsafe { residual_span_avx512(self, out) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 and FMA are available (detected at run time).
            Isa::Avx2 => unsafe { residual_span_avx2(self, out) },
            _ => residual_span(self, out),
        }
    }
}

#[inline(always)]
fn residual_span(s: &ResidualSpan<'_>, out: [&mut [MaybeUninit<f32>]; 3]) {
    let [o0, o1, o2] = out;
    let n = o0.len();
    let (o1, o2) = (&mut o1[..n], &mut o2[..n]);
    let (off, inv_c) = (&s.off[..n], &s.inv_c[..n]);
    let (r0, r1, r2) = (&s.res[0][..n], &s.res[1][..n], &s.res[2][..n]);
    let (q0, q1, q2, q3, q4) = (
        &s.q[0][..n],
        &s.q[1][..n],
        &s.q[2][..n],
        &s.q[3][..n],
        &s.q[4][..n],
    );
    let w = s.weight;
    let a: [[f32; NUM_COORDS]; 3] = std::array::from_fn(|ch| s.a.map(|ak| ak[ch]));
    // One pass reads each row's components once for the three channels. No closures here:
    // inside a `#[target_feature]` function a closure is compiled without the feature.
    for i in 0..n {
        let qi = [q0[i], q1[i], q2[i], q3[i], q4[i]];
        let (b, ic) = (off[i], inv_c[i]);
        o0[i] = MaybeUninit::new(residual_channel_value(b, w, r0[i], &a[0], &qi, ic));
        o1[i] = MaybeUninit::new(residual_channel_value(b, w, r1[i], &a[1], &qi, ic));
        o2[i] = MaybeUninit::new(residual_channel_value(b, w, r2[i], &a[2], &qi, ic));
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn residual_span_avx2(s: &ResidualSpan<'_>, out: [&mut [MaybeUninit<f32>]; 3]) {
    residual_span(s, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn residual_span_avx512(s: &ResidualSpan<'_>, out: [&mut [MaybeUninit<f32>]; 3]) {
    residual_span(s, out)
}

/// One channel of one row of the reconstruction with residual:
/// `max((exp(off + w·res + Σ_k a_k·q_k) − ε)·(1/c), 0)`. The one definition the table path
/// ([`Basis::reconstruct_with_residual`]), the per-row evaluation
/// ([`Basis::value_with_residual_at_row`]) and the edit's table-free energy check share, so they
/// agree bit for bit.
#[inline(always)]
pub fn residual_channel_value(
    off: f32,
    weight: f32,
    res: f32,
    a: &[f32; NUM_COORDS],
    q: &[f32; NUM_COORDS],
    inv_c: f32,
) -> f32 {
    let mut m = off + weight * res;
    for k in 0..NUM_COORDS {
        m += a[k] * q[k];
    }
    ((fast_exp(m) - EPS32) * inv_c).max(0.0)
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::super::fit::fit_for_tests as fit;
    use super::super::model::ROW_NONE;
    use super::*;
    use crate::mapping;
    use crate::testutil::synthetic_set;

    /// The renderer-facing layout (`row_of_flat`, `row_arrays`, `value_with_residual_at_row`)
    /// describes the same reconstruction as the table path, cell for cell.
    /// The wide span kernel gives the row formula's bits on every instruction set this CPU
    /// runs, for lengths that are not a multiple of any vector width.
    #[test]
    fn residual_span_matches_the_row_formula_on_every_isa() {
        let mut seed = 7u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
        };
        for n in [1usize, 7, 8, 17, 67] {
            let col = |rnd: &mut dyn FnMut() -> f32, s: f32| -> Vec<f32> {
                (0..n).map(|_| s * rnd()).collect()
            };
            let off = col(&mut rnd, 3.0);
            let inv_c: Vec<f32> = col(&mut rnd, 1.0).iter().map(|v| 1.0 + v.abs()).collect();
            let q: [Vec<f32>; NUM_COORDS] = std::array::from_fn(|_| col(&mut rnd, 0.5));
            let res: [Vec<f32>; 3] = std::array::from_fn(|_| col(&mut rnd, 0.3));
            let a: [[f32; 3]; NUM_COORDS] = std::array::from_fn(|_| [rnd(), rnd(), rnd()]);
            let span = ResidualSpan {
                off: &off,
                weight: 0.7,
                res: std::array::from_fn(|c| res[c].as_slice()),
                a: &a,
                q: std::array::from_fn(|k| q[k].as_slice()),
                inv_c: &inv_c,
            };
            for isa in Isa::all_supported() {
                let mut out = [
                    vec![MaybeUninit::new(f32::NAN); n],
                    vec![MaybeUninit::new(f32::NAN); n],
                    vec![MaybeUninit::new(f32::NAN); n],
                ];
                let [o0, o1, o2] = &mut out;
                span.write_with(
                    isa,
                    [o0.as_mut_slice(), o1.as_mut_slice(), o2.as_mut_slice()],
                );
                for (ch, o) in out.iter().enumerate() {
                    let a_ch = a.map(|ak| ak[ch]);
                    for i in 0..n {
                        let qi = std::array::from_fn(|k| q[k][i]);
                        let want =
                            residual_channel_value(off[i], 0.7, res[ch][i], &a_ch, &qi, inv_c[i]);
                        // SAFETY: written by the kernel (NaN-filled before; compared by bits).
                        let got = unsafe { o[i].assume_init() };
                        assert_eq!(got.to_bits(), want.to_bits(), "{isa:?} n={n} ch={ch} i={i}");
                    }
                }
            }
        }
    }

    #[test]
    fn row_layout_reproduces_the_reconstruction_with_residual() {
        let set = synthetic_set(12, Grid::COARSE, 5);
        let basis = fit(&set, 6);
        let t = &set[3].1;
        let c = basis.project(t).unwrap();
        let res = basis.log_residual(t, &c).unwrap();
        let a = c.rgb_f32();
        let map = basis.row_of_flat();
        let rows = basis.row_arrays();
        assert_eq!(rows.offset.len(), basis.row_count());
        assert!(rows.pcs.iter().all(|p| p.len() == basis.row_count()));
        for w in [0.0f32, 0.4, 1.0] {
            let table = basis.reconstruct_with_residual(&c, &res, w).unwrap();
            let mut stored = 0;
            for (f, &r) in map.iter().enumerate() {
                assert_eq!(
                    basis.row_of_cell(f),
                    (r != ROW_NONE).then_some(r as usize),
                    "cell {f}"
                );
                if r == ROW_NONE || t.cell_rgb(f).is_none() {
                    continue;
                }
                stored += 1;
                let v = basis.value_with_residual_at_row(r as usize, &a, &res, w);
                assert_eq!(table.cell_rgb(f), Some(v), "cell {f}, weight {w}");
            }
            assert!(stored > 1000, "{stored} cells compared");
        }
    }

    fn assert_valid_output(basis: &Basis, t: &BrdfTable) {
        let mask = basis.valid_mask();
        for (i, v) in t.values().iter().enumerate() {
            assert!(v.is_finite(), "value {i} not finite");
            let cell = i % t.cell_count();
            if mask[cell] {
                assert!(*v >= 0.0, "stored cell {cell} negative: {v}");
            } else {
                assert_eq!(
                    *v, INVALID_VALUE,
                    "cell {cell} outside the basis must be invalid"
                );
            }
        }
    }

    #[test]
    fn reconstruction_is_always_valid() {
        let set = synthetic_set(9, Grid::COARSE, 5);
        let b = fit(&set, 5);
        let c = b.project(&set[1].1).unwrap();
        assert_valid_output(&b, &b.reconstruct(&c));
        // Wild coefficients: exp overflow and underflow are clamped, never NaN or negative.
        for scale in [-1e4, -30.0, 30.0, 1e4] {
            let wild = Coefficients::from_rgb([[scale, -scale, scale * 0.5]; NUM_COORDS]);
            assert_valid_output(&b, &b.reconstruct(&wild));
        }
    }

    #[test]
    fn reconstruction_matches_reference_formula() {
        let set = synthetic_set(9, Grid::COARSE, 8);
        let b = fit(&set, 5);
        let c = b.project(&set[4].1).unwrap();
        let t = b.reconstruct(&c);
        for (r, f) in b.row_cells().enumerate().step_by(97) {
            let (cos, mean, med) = b.row_mapping(r);
            for ch in 0..3 {
                let mut m = mean as f64;
                for k in 0..NUM_COORDS {
                    m += c.rgb()[k][ch] * b.pc(k)[r] as f64;
                }
                let want = mapping::inverse_log_relative(m, cos as f64, med as f64);
                let got = t.channel(ch)[f] as f64;
                assert!(
                    (got - want).abs() <= 2e-5 * (1.0 + want),
                    "cell {f}: {got} vs {want}"
                );
                let v = b.value_at(f, &c).unwrap()[ch];
                assert!((v - want).abs() <= 2e-5 * (1.0 + want));
            }
        }
    }

    #[test]
    fn residual_restores_the_original() {
        let set = synthetic_set(9, Grid::COARSE, 21);
        let b = fit(&set, 5);
        let mut t = set[2].1.clone();
        // An extra invalid cell the basis stores: it must stay invalid.
        let hole = b.row_cells().nth(500).unwrap();
        t.set_cell(hole, None);
        let c = b.project(&t).unwrap();
        let res = b.log_residual(&t, &c).unwrap();
        assert_eq!(res.invalid_rows.len(), 1);
        let back = b.reconstruct_with_residual(&c, &res, 1.0).unwrap();
        assert!(!back.is_valid(hole));
        let err = b.log_rms_error(&t, &back).unwrap();
        assert!(err < 1e-5, "{err}");
        let half = b.reconstruct_with_residual(&c, &res, 0.0).unwrap();
        let plain = b.log_rms_error(&t, &half).unwrap();
        assert!(plain > 10.0 * err.max(1e-7));
    }
}
