//! Reductions whose result does not depend on the thread count or on work stealing.
//!
//! rayon's `reduce`/`fold` group partial results as the scheduler splits the work, so a float
//! sum can change in its last bits from run to run, and an optimiser started from it can then
//! take another path. Every parallel float reduction of the crate instead computes
//! one partial per *fixed* chunk (chunking that depends only on the data's size), collects
//! the partials in index order and combines them sequentially, left to right.

use rayon::prelude::*;

/// Combine the items of an indexed parallel iterator in index order: each item is produced in
/// parallel, the combination `op(op(op(identity, p0), p1), …)` runs on the calling thread. The
/// result is a deterministic function of the items, whatever the thread count.
pub fn ordered_reduce<T, I, F>(iter: I, identity: T, op: F) -> T
where
    T: Send,
    I: IndexedParallelIterator<Item = T>,
    F: FnMut(T, T) -> T,
{
    iter.collect::<Vec<T>>().into_iter().fold(identity, op)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sum whose value depends on the grouping of its terms (catastrophic cancellation): the
    /// ordered reduction equals the sequential left-to-right fold over the same chunks, bit for
    /// bit, in pools of 1, 2, 3 and 8 threads.
    #[test]
    fn ordered_reduce_is_the_sequential_fold_at_every_thread_count() {
        let xs: Vec<f64> = (0..100_000)
            .map(|i| {
                let s = if i % 2 == 0 { 1.0 } else { -1.0 };
                s * (1e16 * ((i % 7) as f64 + 1.0)) + (i as f64).sqrt()
            })
            .collect();
        let chunk = 1000;
        let seq = xs
            .chunks(chunk)
            .map(|c| c.iter().sum::<f64>())
            .fold(0.0, |a, b| a + b);
        for threads in [1, 2, 3, 8] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .expect("thread pool");
            for _ in 0..5 {
                let got = pool.install(|| {
                    ordered_reduce(
                        xs.par_chunks(chunk).map(|c| c.iter().sum::<f64>()),
                        0.0,
                        |a, b| a + b,
                    )
                });
                assert_eq!(got.to_bits(), seq.to_bits(), "{threads} threads");
            }
        }
    }
}
