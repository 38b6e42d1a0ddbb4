//! The tight loops of fitting a basis ([`crate::basis`]): per-direction medians, the log-relative
//! mapping of a row, the Gram matrix `XᵀX` of a block of rows and the scaled PCs `X·V` of a block.
//!
//! The data matrix `X` (rows = stored cells, columns = material channels) is never held whole:
//! the fit streams over blocks of [`BLOCK`] rows, each built (gathered, mapped, centred) in a
//! per-thread buffer that stays in L2 cache. Inside a block the layout is *panel-major*: the
//! columns are cut into panels of [`PANEL`] consecutive columns and each panel stores its
//! `BLOCK × PANEL` values row by row, so the Gram kernel streams both of its operands
//! contiguously (no packing) and padding columns (beyond `ncols`) are zero.
//!
//! The Gram kernel is a SYRK micro-kernel: `f32` products summed in registers over the rows of
//! one block (≤ [`BLOCK`] terms), the block sums accumulated in `f64`. Only tiles on or above the
//! diagonal are computed. AVX-512 (8 × 32 tiles, chosen at run time), AVX2+FMA and portable
//! versions compute the same sums.

use super::isa::Isa;
use super::meta::MedianRule;

/// Rows per block.
pub(crate) const BLOCK: usize = 256;
/// Columns per panel (a multiple of every kernel's tile width).
pub(crate) const PANEL: usize = 32;

/// Geometry of a block buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct BlockShape {
    /// Real columns.
    pub ncols: usize,
    /// Panels (`ncols` rounded up to [`PANEL`]).
    pub npanels: usize,
}

impl BlockShape {
    pub(crate) fn new(ncols: usize) -> Self {
        BlockShape {
            ncols,
            npanels: ncols.div_ceil(PANEL),
        }
    }
    /// Padded column count (`npanels · PANEL`), also the stride of the Gram accumulator.
    pub(crate) fn stride(&self) -> usize {
        self.npanels * PANEL
    }
    /// Floats in a block buffer.
    pub(crate) fn len(&self) -> usize {
        self.npanels * BLOCK * PANEL
    }
    /// Index of (row, column) in a block buffer.
    #[inline(always)]
    pub(crate) fn idx(&self, r: usize, s: usize) -> usize {
        (s / PANEL) * (BLOCK * PANEL) + r * PANEL + s % PANEL
    }
}

/// Per-direction median with a hint from the previous row: neighbouring cells have close
/// medians, so a window around the last one usually holds both middle values, found by two
/// counting passes and a sort of the few values inside; otherwise a full `select_nth_unstable`.
/// Exact either way (same result as selecting on the whole row).
#[derive(Debug)]
pub(crate) struct MedianSelector {
    hint: Option<(f32, f32)>,
    widen: f32,
    cand: Vec<u32>,
}

impl Default for MedianSelector {
    fn default() -> Self {
        MedianSelector {
            hint: None,
            widen: 0.05,
            cand: Vec::with_capacity(64),
        }
    }
}

impl MedianSelector {
    /// Median of non-negative floats given as bit patterns (which then order like the floats).
    #[inline(always)]
    pub(crate) fn select(&mut self, v: &mut [u32], rule: MedianRule) -> f32 {
        let n = v.len();
        let k_hi = n / 2;
        let k_lo = if n.is_multiple_of(2) {
            k_hi.saturating_sub(1)
        } else {
            k_hi
        };
        let mut found = None;
        if let Some((lo, hi)) = self.hint {
            let lo_b = (lo / (1.0 + self.widen)).to_bits();
            let hi_b = (hi * (1.0 + self.widen)).to_bits();
            let (mut below, mut upto) = (0u32, 0u32);
            for &b in v.iter() {
                below += (b < lo_b) as u32;
                upto += (b <= hi_b) as u32;
            }
            let (below, upto) = (below as usize, upto as usize);
            if below <= k_lo && upto > k_hi {
                self.cand.clear();
                self.cand
                    .extend(v.iter().copied().filter(|&b| b >= lo_b && b <= hi_b));
                let m = self.cand.len();
                let cand = &mut self.cand[..];
                cand.sort_unstable();
                found = Some((cand[k_lo - below], cand[k_hi - below]));
                if m > 40 {
                    self.widen = (self.widen * 0.7).max(1e-4);
                }
            } else {
                self.widen = (self.widen * 2.0).min(8.0);
            }
        }
        let (lower, upper) = match found {
            Some(p) => p,
            None => {
                let (left, upper, _) = v.select_nth_unstable(k_hi);
                let upper = *upper;
                let lower = if k_lo == k_hi {
                    upper
                } else {
                    left.iter().copied().max().unwrap_or(0)
                };
                (lower, upper)
            }
        };
        let (lower, upper) = (f32::from_bits(lower), f32::from_bits(upper));
        self.hint = Some((lower, upper));
        if n % 2 == 1 {
            return upper;
        }
        match rule {
            MedianRule::Midpoint => ((lower as f64 + upper as f64) * 0.5) as f32,
            MedianRule::Lower => lower,
            MedianRule::Upper => upper,
        }
    }
}

/// Bit pattern of `max(v, 0)` with the sign cleared (−0 → +0), for [`MedianSelector::select`].
#[inline(always)]
pub(crate) fn median_key(v: f32) -> u32 {
    v.max(0.0).to_bits() & 0x7fff_ffff
}

/// The Gram contribution of one block (`nr ≤ BLOCK` rows), added to the upper triangle (and the
/// diagonal tiles) of `g` (`stride × stride`, row-major).
pub(crate) fn syrk_block(isa: Isa, xb: &[f32], nr: usize, shape: BlockShape, g: &mut [f64]) {
    debug_assert!(xb.len() >= shape.len() && g.len() >= shape.stride() * shape.stride());
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX-512F is available (detected at run time); the lengths are checked above.
        Isa::Avx512 => unsafe { syrk_block_avx512(xb, nr, shape, g) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX2 and FMA are available (detected at run time).
        Isa::Avx2 => unsafe { syrk_block_avx2(xb, nr, shape, g) },
        _ => syrk_block_portable::<f32>(xb, nr, shape, g),
    }
}

/// As [`syrk_block`] with `f64` products (the slow reference arithmetic).
pub(crate) fn syrk_block_f64(xb: &[f32], nr: usize, shape: BlockShape, g: &mut [f64]) {
    syrk_block_portable::<f64>(xb, nr, shape, g)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn syrk_block_avx512(xb: &[f32], nr: usize, shape: BlockShape, g: &mut [f64]) {
    use std::arch::x86_64::*;
    const MR: usize = 8;
    let stride = shape.stride();
    let pan = BLOCK * PANEL;
    let xp = xb.as_ptr();
    let mut tmp = [0f32; PANEL];
    for i0 in (0..shape.ncols).step_by(MR) {
        let pi = i0 / PANEL;
        // SAFETY (whole block): every pointer stays inside panel pi or p of `xb`, rows < nr ≤
        // BLOCK, columns < PANEL; i0 + MR ≤ stride since MR divides PANEL.
        let ap = unsafe { xp.add(pi * pan + i0 % PANEL) };
        for p in pi..shape.npanels {
            let bp = unsafe { xp.add(p * pan) };
            let mut acc = [_mm512_setzero_ps(); 2 * MR];
            for r in 0..nr {
                let (b0, b1) = unsafe {
                    (
                        _mm512_loadu_ps(bp.add(r * PANEL)),
                        _mm512_loadu_ps(bp.add(r * PANEL + 16)),
                    )
                };
                for a in 0..MR {
                    let x = _mm512_set1_ps(unsafe { *ap.add(r * PANEL + a) });
                    acc[2 * a] = _mm512_fmadd_ps(x, b0, acc[2 * a]);
                    acc[2 * a + 1] = _mm512_fmadd_ps(x, b1, acc[2 * a + 1]);
                }
            }
            for a in 0..MR {
                let i = i0 + a;
                if i >= shape.ncols {
                    break;
                }
                unsafe {
                    _mm512_storeu_ps(tmp.as_mut_ptr(), acc[2 * a]);
                    _mm512_storeu_ps(tmp.as_mut_ptr().add(16), acc[2 * a + 1]);
                }
                let row = &mut g[i * stride + p * PANEL..i * stride + (p + 1) * PANEL];
                for (d, s) in row.iter_mut().zip(&tmp) {
                    *d += *s as f64;
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn syrk_block_avx2(xb: &[f32], nr: usize, shape: BlockShape, g: &mut [f64]) {
    syrk_block_portable::<f32>(xb, nr, shape, g)
}

/// Accumulator arithmetic of the portable kernel.
trait Acc: Copy + Default + std::ops::Add<Output = Self> + std::ops::Mul<Output = Self> {
    fn of(v: f32) -> Self;
    fn to_f64(self) -> f64;
}

impl Acc for f32 {
    #[inline(always)]
    fn of(v: f32) -> Self {
        v
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
}

impl Acc for f64 {
    #[inline(always)]
    fn of(v: f32) -> Self {
        v as f64
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
}

#[inline(always)]
fn syrk_block_portable<T: Acc>(xb: &[f32], nr: usize, shape: BlockShape, g: &mut [f64]) {
    const MR: usize = 4;
    const NR: usize = 16;
    let stride = shape.stride();
    let pan = BLOCK * PANEL;
    for i0 in (0..shape.ncols).step_by(MR) {
        let pi = i0 / PANEL;
        let a_pan = &xb[pi * pan..(pi + 1) * pan];
        let ao = i0 % PANEL;
        for j0 in (pi * PANEL..stride).step_by(NR) {
            let p = j0 / PANEL;
            let bo = j0 % PANEL;
            let b_pan = &xb[p * pan..(p + 1) * pan];
            let mut acc = [[T::default(); NR]; MR];
            for r in 0..nr {
                let a: &[f32; MR] = a_pan[r * PANEL + ao..r * PANEL + ao + MR]
                    .try_into()
                    .unwrap_or(&[0.0; MR]);
                let b: &[f32; NR] = b_pan[r * PANEL + bo..r * PANEL + bo + NR]
                    .try_into()
                    .unwrap_or(&[0.0; NR]);
                for (acc_a, &xa) in acc.iter_mut().zip(a) {
                    let xa = T::of(xa);
                    for (s, &xb) in acc_a.iter_mut().zip(b) {
                        *s = *s + xa * T::of(xb);
                    }
                }
            }
            for (a, acc_a) in acc.iter().enumerate() {
                let i = i0 + a;
                if i >= shape.ncols {
                    break;
                }
                for (d, s) in g[i * stride + j0..i * stride + j0 + NR]
                    .iter_mut()
                    .zip(acc_a)
                {
                    *d += s.to_f64();
                }
            }
        }
    }
}

/// Scaled-PC values of one block: `out[r·k + c] = Σ_s X[r, s]·vt[c·stride + s]` for `c < k`
/// (`vt` holds `Vᵀ`, zero-padded to `stride` columns).
pub(crate) fn pcs_block(
    isa: Isa,
    xb: &[f32],
    nr: usize,
    shape: BlockShape,
    vt: &[f32],
    k: usize,
    out: &mut [f32],
) {
    match isa {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX-512F is available (detected at run time).
        Isa::Avx512 => unsafe { pcs_block_avx512(xb, nr, shape, vt, k, out) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: AVX2 and FMA are available (detected at run time).
        Isa::Avx2 => unsafe { pcs_block_avx2(xb, nr, shape, vt, k, out) },
        _ => pcs_block_portable(xb, nr, shape, vt, k, out),
    }
}

#[inline(always)]
fn pcs_block_portable(
    xb: &[f32],
    nr: usize,
    shape: BlockShape,
    vt: &[f32],
    k: usize,
    out: &mut [f32],
) {
    let stride = shape.stride();
    let pan = BLOCK * PANEL;
    for r in 0..nr {
        for c in 0..k {
            let mut acc = [0f32; PANEL];
            for p in 0..shape.npanels {
                let xs = &xb[p * pan + r * PANEL..p * pan + (r + 1) * PANEL];
                let vs = &vt[c * stride + p * PANEL..c * stride + (p + 1) * PANEL];
                for ((a, &x), &v) in acc.iter_mut().zip(xs).zip(vs) {
                    *a += x * v;
                }
            }
            out[r * k + c] = hsum(acc);
        }
    }
}

/// Pairwise sum of a panel's lanes (vectorises, unlike a sequential sum).
#[inline(always)]
fn hsum(a: [f32; PANEL]) -> f32 {
    let mut h = [0f32; 16];
    for i in 0..16 {
        h[i] = a[i] + a[i + 16];
    }
    let mut q = [0f32; 8];
    for i in 0..8 {
        q[i] = h[i] + h[i + 8];
    }
    let mut e = [0f32; 4];
    for i in 0..4 {
        e[i] = q[i] + q[i + 4];
    }
    (e[0] + e[2]) + (e[1] + e[3])
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn pcs_block_avx512(
    xb: &[f32],
    nr: usize,
    shape: BlockShape,
    vt: &[f32],
    k: usize,
    out: &mut [f32],
) {
    use std::arch::x86_64::*;
    let stride = shape.stride();
    let pan = BLOCK * PANEL;
    assert!(xb.len() >= shape.len() && vt.len() >= k * stride && out.len() >= nr * k);
    for r in 0..nr {
        for c in 0..k {
            let mut a0 = _mm512_setzero_ps();
            let mut a1 = _mm512_setzero_ps();
            for p in 0..shape.npanels {
                // SAFETY: p·pan + r·PANEL + 32 ≤ xb.len() and c·stride + p·PANEL + 32 ≤ vt.len()
                // (asserted above, r < nr ≤ BLOCK).
                unsafe {
                    let x = xb.as_ptr().add(p * pan + r * PANEL);
                    let v = vt.as_ptr().add(c * stride + p * PANEL);
                    a0 = _mm512_fmadd_ps(_mm512_loadu_ps(x), _mm512_loadu_ps(v), a0);
                    a1 =
                        _mm512_fmadd_ps(_mm512_loadu_ps(x.add(16)), _mm512_loadu_ps(v.add(16)), a1);
                }
            }
            out[r * k + c] = _mm512_reduce_add_ps(_mm512_add_ps(a0, a1));
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn pcs_block_avx2(
    xb: &[f32],
    nr: usize,
    shape: BlockShape,
    vt: &[f32],
    k: usize,
    out: &mut [f32],
) {
    pcs_block_portable(xb, nr, shape, vt, k, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Lcg;

    fn random_block(shape: BlockShape, nr: usize, seed: u64) -> (Vec<f32>, Vec<Vec<f32>>) {
        let mut rng = Lcg(seed);
        let mut xb = vec![0f32; shape.len()];
        let mut rows = vec![vec![0f32; shape.ncols]; nr];
        for (r, row) in rows.iter_mut().enumerate() {
            for (s, v) in row.iter_mut().enumerate() {
                *v = rng.next() * 4.0 - 2.0;
                xb[shape.idx(r, s)] = *v;
            }
        }
        (xb, rows)
    }

    #[test]
    fn syrk_kernels_match_f64_reference() {
        for (ncols, nr) in [(300, BLOCK), (54, 37), (7, 1), (65, 200)] {
            let shape = BlockShape::new(ncols);
            let (xb, rows) = random_block(shape, nr, ncols as u64);
            let st = shape.stride();
            for isa in Isa::all_supported() {
                let mut g = vec![0f64; st * st];
                syrk_block(isa, &xb, nr, shape, &mut g);
                let mut g64 = vec![0f64; st * st];
                syrk_block_f64(&xb, nr, shape, &mut g64);
                for i in 0..ncols {
                    for j in i..ncols {
                        let want: f64 = rows.iter().map(|r| r[i] as f64 * r[j] as f64).sum();
                        let tol = 1e-5 * (1.0 + want.abs()) * (nr as f64).sqrt();
                        assert!(
                            (g[i * st + j] - want).abs() < tol,
                            "{isa:?} ({i},{j}): {} vs {want}",
                            g[i * st + j]
                        );
                        assert!((g64[i * st + j] - want).abs() < 1e-9 * (1.0 + want.abs()));
                    }
                }
            }
        }
    }

    #[test]
    fn pcs_kernel_matches_reference() {
        let (ncols, nr, k) = (70, 33, 6);
        let shape = BlockShape::new(ncols);
        let (xb, rows) = random_block(shape, nr, 3);
        let mut rng = Lcg(9);
        let mut vt = vec![0f32; k * shape.stride()];
        for c in 0..k {
            for s in 0..ncols {
                vt[c * shape.stride() + s] = rng.next() - 0.5;
            }
        }
        for isa in Isa::all_supported() {
            let mut out = vec![0f32; nr * k];
            pcs_block(isa, &xb, nr, shape, &vt, k, &mut out);
            for r in 0..nr {
                for c in 0..k {
                    let want: f64 = (0..ncols)
                        .map(|s| rows[r][s] as f64 * vt[c * shape.stride() + s] as f64)
                        .sum();
                    assert!((out[r * k + c] as f64 - want).abs() < 1e-4, "{isa:?}");
                }
            }
        }
    }

    #[test]
    fn median_selector_is_exact() {
        let mut rng = Lcg(5);
        for n in [300usize, 301, 54, 2, 1] {
            let mut sel = MedianSelector::default();
            let mut base: Vec<f32> = (0..n).map(|_| rng.next() * 10.0).collect();
            for row in 0..400 {
                // Slowly drifting rows (as neighbouring cells), with ties, zeros and jumps.
                for v in base.iter_mut() {
                    *v = (*v * (1.0 + 0.05 * (rng.next() - 0.5))).max(0.0);
                    if rng.next() < 0.02 {
                        *v = 0.0;
                    }
                }
                if row % 97 == 0 {
                    for v in base.iter_mut() {
                        *v *= 1000.0;
                    }
                }
                if row % 50 == 7 {
                    let x = base[0];
                    for v in base.iter_mut().take(n / 2) {
                        *v = x;
                    }
                }
                for rule in [MedianRule::Midpoint, MedianRule::Lower, MedianRule::Upper] {
                    let mut keys: Vec<u32> = base.iter().map(|&v| median_key(v)).collect();
                    let got = sel.select(&mut keys, rule);
                    let mut s = base.clone();
                    s.sort_by(f32::total_cmp);
                    let (lo, hi) = if n % 2 == 0 {
                        (s[n / 2 - 1], s[n / 2])
                    } else {
                        (s[n / 2], s[n / 2])
                    };
                    let want = match (n % 2, rule) {
                        (1, _) => hi,
                        (_, MedianRule::Midpoint) => ((lo as f64 + hi as f64) * 0.5) as f32,
                        (_, MedianRule::Lower) => lo,
                        (_, MedianRule::Upper) => hi,
                    };
                    assert_eq!(got.to_bits(), want.to_bits(), "n {n} row {row} {rule:?}");
                }
            }
        }
    }
}
