//! Fitting a basis (data README steps 1–4), streamed over blocks of rows.
//!
//! The data matrix `X` (rows × columns, ≈ 1.1 M × 300 on the MERL grid) is never stored: the fit
//! streams over blocks of 256 rows (`kernels.rs`). Pass 1 gathers a block, takes the medians
//! (exact selection, hinted by the previous row's median), log-maps and centres it and adds its
//! Gram contribution (SYRK micro-kernel: `f32` products summed over the block, accumulated in
//! `f64`) while the block is in L2 cache. After the eigen-decomposition, pass 2 rebuilds each block
//! with the same arithmetic and multiplies it by `V_K` for the scaled PCs.

use super::error::BasisError;
use super::isa::Isa;
use super::kernels::{self, BLOCK, BlockShape, MedianSelector, PANEL};
use super::kind::EPS32;
use super::meta::{BasisMeta, GramPrecision, MedianRule, SignReference};
use super::model::{Basis, BasisArrays};
use super::params::BasisValidParams;
use crate::mapping::{self, LOG_EPS, fast_ln};
use crate::specularity::direction::SPECULARITY_THRESHOLD;
use brdf_core::merl::Grid;
use brdf_core::table::BrdfTable;
use rayon::prelude::*;

/// Number of Gram accumulators of a fit (fixed groups of blocks, summed in group order).
const FIT_GROUPS: usize = 16;

/// A stage of [`BasisValidParams::fit_with_progress`], with its fraction done.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FitStage {
    /// Mask, cosine map, medians and log mapping.
    Mapping,
    /// Accumulating the Gram matrix (fraction of rows done).
    Gram(f32),
    /// Eigen-decomposition.
    Eigen,
    /// Computing the scaled PCs.
    Components,
}

fn runs_from_mask(mask: &[bool]) -> Vec<[u32; 2]> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < mask.len() {
        if mask[i] {
            let start = i;
            while i < mask.len() && mask[i] {
                i += 1;
            }
            runs.push([start as u32, (i - start) as u32]);
        } else {
            i += 1;
        }
    }
    runs
}

impl BasisValidParams {
    /// Train on named tables (all on one grid).
    pub fn fit(&self, materials: &[(&str, &BrdfTable)]) -> Result<Basis, BasisError> {
        self.fit_with_progress(materials, &mut |_| {})
    }

    /// Train, reporting the stages through `progress`: the rows valid in every table, pass 1
    /// (medians, means, Gram matrix), the leading eigenvectors, pass 2 (the components), the
    /// basis with its sign convention.
    pub fn fit_with_progress(
        &self,
        materials: &[(&str, &BrdfTable)],
        progress: &mut dyn FnMut(FitStage),
    ) -> Result<Basis, BasisError> {
        let p = self;
        let k = p.components;
        let grid = check_inputs(materials, k)?;
        let ncols = 3 * materials.len();
        progress(FitStage::Mapping);
        let t_start = std::time::Instant::now();
        let tables: Vec<&BrdfTable> = materials.iter().map(|m| m.1).collect();
        let mask = common_mask(&tables, grid.cell_count());
        let run_list = runs_from_mask(&mask);
        drop(mask);
        let valid_flat: Vec<u32> = run_list.iter().flat_map(|&[s, l]| s..s + l).collect();
        let rows = valid_flat.len();
        if rows <= k {
            return Err(BasisError::NoCommonValidCells(rows));
        }
        let cos: Vec<f32> = valid_flat
            .par_iter()
            .with_min_len(4096)
            .map(|&f| mapping::cosine_map(grid, f as usize, p.cos_angles) as f32)
            .collect();
        let t_mask = t_start.elapsed().as_secs_f64();

        let isa = Isa::detect();
        let shape = BlockShape::new(ncols);
        // One Gram accumulator per fixed group of blocks (not per thread): each group adds its
        // blocks in row order, and the groups are summed in group order, so the Gram matrix —
        // and everything fitted from it — is the same whatever the thread count.
        let workers: Vec<std::sync::Mutex<FitWorker>> = (0..FIT_GROUPS)
            .map(|_| std::sync::Mutex::new(FitWorker::new(shape, true)))
            .collect();
        let ctx = BlockContext {
            tables: &tables,
            flats: &valid_flat,
            cos: &cos,
            shape,
        };
        let (median, mean, g) = p.gram_pass(&ctx, isa, &workers, progress);
        let t_pass1 = t_start.elapsed().as_secs_f64();

        progress(FitStage::Eigen);
        let (eigenvalues, v) = leading_eigenvectors(&g, shape.stride(), ncols, k);
        drop(g);
        let t_eig = t_start.elapsed().as_secs_f64();

        progress(FitStage::Components);
        let pcs = components_pass(&ctx, isa, &workers, &median, &mean, &v, k);
        drop(workers);
        drop(valid_flat);
        let t_pcs = t_start.elapsed().as_secs_f64();
        tracing::debug!(
            "{} basis ({rows} rows × {ncols} columns): mask+cos {t_mask:.3} s, pass 1 (map+Gram) {:.3} s, eigen {:.3} s, pass 2 (PCs) {:.3} s",
            p.kind,
            t_pass1 - t_mask,
            t_eig - t_pass1,
            t_pcs - t_eig
        );
        let meta = BasisMeta {
            kind: p.kind,
            grid,
            components: k,
            eta: p.eta,
            log_eps: LOG_EPS,
            cos_clip_min: mapping::COS_CLIP_MIN,
            median_rule: p.median,
            cos_angles: p.cos_angles,
            gram: p.gram,
            materials: materials.iter().map(|m| m.0.to_string()).collect(),
            eigenvalues,
            sign_flips: vec![1; k],
            sign_reference: SignReference::LargestEntryPositive,
            most_significant: None,
            specularity_threshold: SPECULARITY_THRESHOLD,
            row_count: rows,
            pc_gram: Vec::new(),
            pc5_rotation: None,
        };
        let arrays = BasisArrays {
            runs: run_list,
            cos,
            mean,
            median,
            pcs,
            train_coords: v,
        };
        let mut basis =
            Basis::from_parts(meta, arrays).map_err(|_| BasisError::NoCommonValidCells(rows))?;
        largest_entry_positive(&mut basis, k);
        Ok(basis)
    }

    /// Pass 1, streamed over blocks of rows: gather the cosine-weighted columns, take the
    /// per-direction medians, log-map and centre each row, add the block's Gram contribution
    /// into its group's accumulator. X is never stored whole. Returns the medians, the means
    /// and the Gram matrix (upper triangle and diagonal tiles, `stride × stride`).
    fn gram_pass(
        &self,
        ctx: &BlockContext<'_>,
        isa: Isa,
        workers: &[std::sync::Mutex<FitWorker>],
        progress: &mut dyn FnMut(FitStage),
    ) -> (Vec<f32>, Vec<f32>, Vec<f64>) {
        let rows = ctx.flats.len();
        let stride = ctx.shape.stride();
        let mut median = vec![0f32; rows];
        let mut mean = vec![0f32; rows];
        let nblocks = rows.div_ceil(BLOCK);
        let chunk_rows = nblocks.div_ceil(16).max(1) * BLOCK;
        for (ci, (med_c, mean_c)) in median
            .chunks_mut(chunk_rows)
            .zip(mean.chunks_mut(chunk_rows))
            .enumerate()
        {
            let base = ci * chunk_rows;
            let group_rows = med_c.len().div_ceil(BLOCK).div_ceil(FIT_GROUPS).max(1) * BLOCK;
            med_c
                .par_chunks_mut(group_rows)
                .zip(mean_c.par_chunks_mut(group_rows))
                .enumerate()
                .for_each(|(gi, (medg, meang))| {
                    let mut w = lock_worker(workers, gi);
                    let w = &mut *w;
                    for (b, (medb, meanb)) in medg
                        .chunks_mut(BLOCK)
                        .zip(meang.chunks_mut(BLOCK))
                        .enumerate()
                    {
                        let r0 = base + gi * group_rows + b * BLOCK;
                        ctx.pass1(isa, w, r0, medb, meanb, self.median, self.gram);
                    }
                });
            progress(FitStage::Gram(
                ((base + med_c.len()) as f64 / rows as f64) as f32,
            ));
        }
        let mut g = vec![0f64; stride * stride];
        for w in workers {
            let mut w = w.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            for (a, b) in g.iter_mut().zip(&w.g) {
                *a += b;
            }
            w.g = Vec::new();
        }
        (median, mean, g)
    }
}

/// The checks before anything is allocated: enough columns for `k` components, one grid, a grid
/// whose cells fit `u32`. Returns the grid.
fn check_inputs(materials: &[(&str, &BrdfTable)], k: usize) -> Result<Grid, BasisError> {
    let ncols = 3 * materials.len();
    if ncols < k + 1 {
        return Err(BasisError::TooFewMaterials {
            components: k,
            needed: k + 1,
            got: ncols,
        });
    }
    let grid = materials[0].1.grid();
    for (name, t) in materials {
        if t.grid() != grid {
            return Err(BasisError::GridMismatch {
                name: name.to_string(),
                expected: grid,
                got: t.grid(),
            });
        }
    }
    if grid.cell_count() >= u32::MAX as usize {
        return Err(BasisError::GridTooLarge(grid));
    }
    Ok(grid)
}

/// Worker `i` of the fixed groups (a poisoned lock is still usable: the worker holds buffers).
fn lock_worker(
    workers: &[std::sync::Mutex<FitWorker>],
    i: usize,
) -> std::sync::MutexGuard<'_, FitWorker> {
    workers[i % FIT_GROUPS]
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The eigenvalues of the Gram matrix, largest first (clamped at 0), and its `k` leading
/// eigenvectors as `V_K`, `ncols × k` row-major.
fn leading_eigenvectors(g: &[f64], stride: usize, ncols: usize, k: usize) -> (Vec<f64>, Vec<f64>) {
    // The kernels fill the upper triangle (and the diagonal tiles): mirror it.
    let gm = nalgebra::DMatrix::from_fn(ncols, ncols, |i, j| {
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        g[a * stride + b]
    });
    let eig = nalgebra::SymmetricEigen::new(gm);
    let mut order: Vec<usize> = (0..ncols).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let eigenvalues: Vec<f64> = order.iter().map(|&i| eig.eigenvalues[i].max(0.0)).collect();
    let mut v = vec![0f64; ncols * k];
    for (kk, &i) in order.iter().take(k).enumerate() {
        for r in 0..ncols {
            v[r * k + kk] = eig.eigenvectors[(r, i)];
        }
    }
    (eigenvalues, v)
}

/// Pass 2: rebuild each block of X (same arithmetic as pass 1, medians and means known) and
/// multiply it by `V_K`. Returns the components, component-major (`k × rows`).
fn components_pass(
    ctx: &BlockContext<'_>,
    isa: Isa,
    workers: &[std::sync::Mutex<FitWorker>],
    median: &[f32],
    mean: &[f32],
    v: &[f64],
    k: usize,
) -> Vec<f32> {
    let rows = ctx.flats.len();
    let ncols = ctx.shape.ncols;
    let stride = ctx.shape.stride();
    let mut vt = vec![0f32; k * stride];
    for kk in 0..k {
        for s in 0..ncols {
            vt[kk * stride + s] = v[s * k + kk] as f32;
        }
    }
    let mut pcs_rm = vec![0f32; rows * k];
    pcs_rm
        .par_chunks_mut(BLOCK * k)
        .zip(median.par_chunks(BLOCK).zip(mean.par_chunks(BLOCK)))
        .enumerate()
        .for_each(|(b, (out, (medb, meanb)))| {
            // Scratch buffers only (pass 2 accumulates nothing across blocks).
            let mut w = lock_worker(workers, rayon::current_thread_index().unwrap_or(0));
            let w = &mut *w;
            ctx.pass2(isa, w, b * BLOCK, medb, meanb, &vt, k, out);
        });
    let mut pcs = vec![0f32; k * rows];
    pcs.par_chunks_mut(rows).enumerate().for_each(|(kk, q)| {
        for (r, d) in q.iter_mut().enumerate() {
            *d = pcs_rm[r * k + kk];
        }
    });
    pcs
}

/// The deterministic sign convention: each PC's largest entry positive.
fn largest_entry_positive(basis: &mut Basis, k: usize) {
    let flips: Vec<bool> = (0..k)
        .map(|kk| {
            let q = basis.pc(kk);
            let (mut best, mut val) = (0f32, 0f32);
            for &a in q {
                if a.abs() > best {
                    best = a.abs();
                    val = a;
                }
            }
            val < 0.0
        })
        .collect();
    for (kk, f) in flips.into_iter().enumerate() {
        if f {
            basis.flip_pc(kk);
        }
    }
}

/// The common valid mask of the tables (a cell is valid where channel 0 is ≥ 0).
fn common_mask(tables: &[&BrdfTable], n: usize) -> Vec<bool> {
    const CHUNK: usize = 1 << 14;
    let mut mask = vec![true; n];
    mask.par_chunks_mut(CHUNK).enumerate().for_each(|(c, m)| {
        let f0 = c * CHUNK;
        let n = m.len();
        for t in tables {
            for (v, x) in m.iter_mut().zip(&t.channel(0)[f0..f0 + n]) {
                *v &= *x >= 0.0;
            }
        }
    });
    mask
}

/// Per-thread buffers of a fit: one block of X (panel-major, see `kernels.rs`), the median
/// keys of a row, and the Gram accumulator.
struct FitWorker {
    xb: Vec<f32>,
    keys: Vec<u32>,
    known: Vec<f32>,
    sel: MedianSelector,
    g: Vec<f64>,
}

impl FitWorker {
    fn new(shape: BlockShape, gram: bool) -> Self {
        let st = shape.stride();
        FitWorker {
            xb: vec![0f32; shape.len()],
            keys: vec![0u32; shape.ncols],
            known: Vec::with_capacity(2 * BLOCK),
            sel: MedianSelector::default(),
            g: if gram {
                vec![0f64; st * st]
            } else {
                Vec::new()
            },
        }
    }
}

/// What building a block of X needs.
struct BlockContext<'a> {
    tables: &'a [&'a BrdfTable],
    flats: &'a [u32],
    cos: &'a [f32],
    shape: BlockShape,
}

impl BlockContext<'_> {
    /// Pass 1 on rows `r0..r0 + med.len()`: gather, map, add the Gram contribution.
    #[allow(clippy::too_many_arguments)]
    fn pass1(
        &self,
        isa: Isa,
        w: &mut FitWorker,
        r0: usize,
        med: &mut [f32],
        mean: &mut [f32],
        rule: MedianRule,
        gram: GramPrecision,
    ) {
        match isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX-512F, AVX2 and FMA are available (detected at run time).
            Isa::Avx512 => unsafe { self.build_avx512(w, r0, med, mean, Some(rule)) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 and FMA are available (detected at run time).
            Isa::Avx2 => unsafe { self.build_avx2(w, r0, med, mean, Some(rule)) },
            _ => self.build(w, r0, med, mean, Some(rule)),
        }
        let nr = med.len();
        match gram {
            GramPrecision::F32Blocks => kernels::syrk_block(isa, &w.xb, nr, self.shape, &mut w.g),
            GramPrecision::F64 => kernels::syrk_block_f64(&w.xb, nr, self.shape, &mut w.g),
        }
    }

    /// Pass 2 on rows `r0..r0 + med.len()`: rebuild the block of X, multiply by `Vᵀ`.
    #[allow(clippy::too_many_arguments)]
    fn pass2(
        &self,
        isa: Isa,
        w: &mut FitWorker,
        r0: usize,
        med: &[f32],
        mean: &[f32],
        vt: &[f32],
        k: usize,
        out: &mut [f32],
    ) {
        // The medians and means are inputs here (`None` rule): copy them into scratch slices.
        let nr = med.len();
        let mut mm = std::mem::take(&mut w.known);
        mm.clear();
        mm.extend_from_slice(med);
        mm.extend_from_slice(mean);
        let (md, mu) = mm.split_at_mut(nr);
        match isa {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX-512F, AVX2 and FMA are available (detected at run time).
            Isa::Avx512 => unsafe { self.build_avx512(w, r0, md, mu, None) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: AVX2 and FMA are available (detected at run time).
            Isa::Avx2 => unsafe { self.build_avx2(w, r0, md, mu, None) },
            _ => self.build(w, r0, md, mu, None),
        }
        w.known = mm;
        kernels::pcs_block(isa, &w.xb, nr, self.shape, vt, k, out);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn build_avx512(
        &self,
        w: &mut FitWorker,
        r0: usize,
        med: &mut [f32],
        mean: &mut [f32],
        rule: Option<MedianRule>,
    ) {
        self.build(w, r0, med, mean, rule)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn build_avx2(
        &self,
        w: &mut FitWorker,
        r0: usize,
        med: &mut [f32],
        mean: &mut [f32],
        rule: Option<MedianRule>,
    ) {
        self.build(w, r0, med, mean, rule)
    }

    /// Gather and map one block: with a median rule, compute the medians and means (pass 1);
    /// without, use the given ones (pass 2).
    #[inline(always)]
    fn build(
        &self,
        w: &mut FitWorker,
        r0: usize,
        med: &mut [f32],
        mean: &mut [f32],
        rule: Option<MedianRule>,
    ) {
        self.gather(r0, med.len(), &mut w.xb);
        match rule {
            Some(rule) => self.map_rows(&mut w.xb, med, mean, rule, &mut w.keys, &mut w.sel),
            None => self.remap_rows(&mut w.xb, med, mean),
        }
    }

    #[inline(always)]
    /// `xb ← x·c` for rows `r0..r0 + nr` (column `3j + ch` = table j, channel ch).
    fn gather(&self, r0: usize, nr: usize, xb: &mut [f32]) {
        let flats = &self.flats[r0..r0 + nr];
        let cb = &self.cos[r0..r0 + nr];
        // Cells of the next block (approximately: its first to last cell).
        let next = match (
            self.flats.get(r0 + nr),
            self.flats.get((r0 + nr + BLOCK).min(self.flats.len()) - 1),
        ) {
            (Some(&a), Some(&b)) if b >= a => a as usize..b as usize + 1,
            _ => 0..0,
        };
        // Rows of a block are consecutive cells within runs: read each table's three channels
        // as contiguous slices per run.
        let mut i0 = 0;
        while i0 < nr {
            let f0 = flats[i0] as usize;
            let mut len = 1;
            while i0 + len < nr && flats[i0 + len] as usize == f0 + len {
                len += 1;
            }
            let c = &cb[i0..i0 + len];
            for (j, t) in self.tables.iter().enumerate() {
                for ch in 0..3 {
                    let s = 3 * j + ch;
                    let chan = t.channel(ch);
                    // The tables are far larger than the caches and read as 3·n streams at once,
                    // too many for the hardware prefetchers: fetch this stream's part of the
                    // following block (usually this thread's next one) while working on this one.
                    if i0 == 0 {
                        prefetch_next(chan, next.clone());
                    }
                    let src = &chan[f0..f0 + len];
                    let o = self.shape.idx(i0, s);
                    let dst = &mut xb[o..o + (len - 1) * PANEL + 1];
                    for (i, (x, c)) in src.iter().zip(c).enumerate() {
                        dst[i * PANEL] = x * c;
                    }
                }
            }
            i0 += len;
        }
    }

    #[inline(always)]
    /// Pass 1 on a gathered block: per row the median (`med`), then
    /// `ln(x·c + ε) − ln(median + ε)` centred by its mean (`mean`).
    fn map_rows(
        &self,
        xb: &mut [f32],
        med: &mut [f32],
        mean: &mut [f32],
        rule: MedianRule,
        keys: &mut [u32],
        sel: &mut MedianSelector,
    ) {
        let sh = self.shape;
        for (i, (md, mu)) in med.iter_mut().zip(mean.iter_mut()).enumerate() {
            for p in 0..sh.npanels {
                let seg = row_segment(xb, sh, i, p);
                for (key, v) in keys[p * PANEL..].iter_mut().zip(seg.iter()) {
                    *key = kernels::median_key(*v);
                }
            }
            *md = sel.select(keys, rule);
            let lmed = ((*md as f64) + LOG_EPS).ln() as f32;
            let mut lanes = [0f32; PANEL];
            for p in 0..sh.npanels {
                let seg = row_segment(xb, sh, i, p);
                for (v, l) in seg.iter_mut().zip(lanes.iter_mut()) {
                    *v = fast_ln(*v + EPS32) - lmed;
                    *l += *v;
                }
            }
            let sum: f64 = lanes.iter().map(|v| *v as f64).sum();
            let m = (sum / sh.ncols as f64) as f32;
            for p in 0..sh.npanels {
                for v in row_segment(xb, sh, i, p) {
                    *v -= m;
                }
            }
            *mu = m;
        }
    }

    #[inline(always)]
    /// Pass 2 on a gathered block: the same mapping as [`BlockContext::map_rows`] with the
    /// medians and means known.
    fn remap_rows(&self, xb: &mut [f32], med: &mut [f32], mean: &[f32]) {
        let sh = self.shape;
        // med ← ln(median + ε) (a scratch copy).
        for m in med.iter_mut() {
            *m = ((*m as f64) + LOG_EPS).ln() as f32;
        }
        for p in 0..sh.npanels {
            let w = PANEL.min(sh.ncols - p * PANEL);
            let pan = &mut xb[p * BLOCK * PANEL..(p + 1) * BLOCK * PANEL];
            for ((seg, lmed), mu) in pan.chunks_exact_mut(PANEL).zip(med.iter()).zip(mean) {
                for v in &mut seg[..w] {
                    *v = (fast_ln(*v + EPS32) - *lmed) - *mu;
                }
            }
        }
    }
}

/// Prefetch `v[range]` into the caches (a no-op off x86-64).
#[inline(always)]
fn prefetch_next(v: &[f32], range: std::ops::Range<usize>) {
    #[cfg(target_arch = "x86_64")]
    {
        let end = range.end.min(v.len());
        let mut i = range.start;
        while i < end {
            // SAFETY: i < v.len(); prefetching has no architectural effect.
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T1 }>(
                    v.as_ptr().add(i) as *const i8,
                )
            };
            i += 16;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (v, range);
}

/// The real (unpadded) columns of row `i` in panel `p` of a block buffer.
#[inline(always)]
fn row_segment(xb: &mut [f32], sh: BlockShape, i: usize, p: usize) -> &mut [f32] {
    let o = p * BLOCK * PANEL + i * PANEL;
    let w = PANEL.min(sh.ncols - p * PANEL);
    &mut xb[o..o + w]
}

/// A full basis of `k` components fitted on `set` (for the tests of the basis files).
#[cfg(test)]
pub(super) fn fit_for_tests(set: &[(String, BrdfTable)], k: usize) -> Basis {
    super::params::BasisParams::new(super::kind::BasisKind::Full)
        .components(k)
        .check()
        .unwrap()
        .fit(&crate::testutil::as_refs(set))
        .unwrap()
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::testutil::synthetic_set;
    use brdf_core::merl::Grid;
    use fit_for_tests as fit;

    /// The eigenvalues behind `explained_variance_ratio` (from the Gram matrix `XᵀX`) against
    /// the stored scaled PCs (pass 2: `Q = X·V`, rebuilt from the tables): `‖Q_k‖² = λ_k` and
    /// `Q_jᵀQ_k = 0`, two computations that share only `X`; and the ratios are over *all*
    /// components, so the five kept ones explain less than the whole of a 24-column set.
    #[test]
    fn explained_variance_matches_the_stored_components() {
        let set = synthetic_set(8, Grid::COARSE, 9);
        let b = fit(&set, 5);
        let ev = b.explained_variance_ratio();
        let s = b.singular_values();
        assert_eq!(
            ev.len(),
            24,
            "one eigenvalue per column (8 materials × 3 channels)"
        );
        let total: f64 = s.iter().map(|v| v * v).sum();
        let q: Vec<Vec<f64>> = (0..5)
            .map(|k| b.pc(k).iter().map(|v| *v as f64).collect())
            .collect();
        let dot = |a: &[f64], c: &[f64]| a.iter().zip(c).map(|(x, y)| x * y).sum::<f64>();
        for k in 0..5 {
            let n2 = dot(&q[k], &q[k]);
            assert!(
                (n2 - s[k] * s[k]).abs() < 1e-4 * s[k] * s[k],
                "PC {k}: ‖Q‖² {n2} vs λ {}",
                s[k] * s[k]
            );
            assert!((ev[k] - n2 / total).abs() < 1e-4 * ev[k], "ratio {k}");
            for j in 0..k {
                let c = dot(&q[j], &q[k]) / (s[j] * s[k]);
                assert!(c.abs() < 1e-4, "PCs {j} and {k} not orthogonal: {c}");
            }
        }
        let kept: f64 = ev[..5].iter().sum();
        assert!(kept < 1.0 - 1e-6 && kept > 0.5, "five of 24 explain {kept}");
        assert!(ev.windows(2).all(|w| w[0] >= w[1]));
    }
}
