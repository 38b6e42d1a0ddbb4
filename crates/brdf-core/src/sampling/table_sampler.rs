//! [`TableSampler`]: a table with its sampling distribution and its values interleaved per cell.

use super::*;
use crate::bxdf::{BrdfSample, Bxdf};

/// A table with its sampling distribution: what a renderer holds per material.
#[derive(Clone, Debug)]
pub struct TableSampler {
    table: Arc<BrdfTable>,
    dist: SamplingDistribution,
    rgb: Interleaved,
}

/// The table's values interleaved per cell, so that a lookup reads one cache line, not three
/// (a random lookup in a MERL table misses the caches; the table's planar layout stays the
/// editor's). 12 bytes per cell: 17.5 MB on the MERL grid.
#[derive(Clone)]
struct Interleaved(Arc<[[f32; 3]]>);

impl std::fmt::Debug for Interleaved {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Interleaved({} cells)", self.0.len())
    }
}

impl Bxdf for TableSampler {
    /// Sample an incident direction for `wo_local` from `u ∈ [0,1)²` (see
    /// [`SamplingDistribution::sample_direction`]), with the table's value there.
    #[inline]
    fn sample(&self, wo_local: DVec3, u: [f64; 2]) -> Option<BrdfSample> {
        self.dist
            .sample_cells(self.table.as_ref(), Some(&self.rgb.0), wo_local, u)
    }

    /// The density (1/sr) [`Bxdf::sample`] draws `wi_local` with.
    #[inline]
    fn pdf(&self, wo_local: DVec3, wi_local: DVec3) -> f64 {
        self.dist.pdf(wo_local, wi_local)
    }

    /// `f(wo, wi)` (RGB, 1/sr), exactly the table's [`Bxdf::eval`].
    #[inline]
    fn eval(&self, wo_local: DVec3, wi_local: DVec3) -> [f32; 3] {
        lookup::eval_nearest_in(self.table.as_ref(), Some(&self.rgb.0), wi_local, wo_local)
    }
}

impl TableSampler {
    /// Build the distribution of `table`.
    pub fn new(table: Arc<BrdfTable>, options: &SamplerOptions) -> TableSampler {
        let dist = SamplingDistribution::build(&table, options);
        let rgb = Interleaved(lookup::interleave(&table).into());
        TableSampler { table, dist, rgb }
    }

    /// Attach a cached distribution (checked against the table's digest and validated).
    pub fn with_distribution(
        table: Arc<BrdfTable>,
        dist: SamplingDistribution,
    ) -> Result<TableSampler, SamplingError> {
        dist.validate()?;
        let got = table.digest();
        if got != dist.table_digest {
            return Err(SamplingError::TableMismatch {
                expected: dist.table_digest,
                got,
            });
        }
        let rgb = Interleaved(lookup::interleave(&table).into());
        Ok(TableSampler { table, dist, rgb })
    }

    /// The table.
    pub fn table(&self) -> &Arc<BrdfTable> {
        &self.table
    }

    /// The distribution (serialize it to cache it).
    pub fn distribution(&self) -> &SamplingDistribution {
        &self.dist
    }

    /// Bytes held by the sampler: the distribution and the interleaved copy of the table's values
    /// (12 bytes per cell; the table itself is shared, not counted).
    pub fn memory_bytes(&self) -> usize {
        self.dist.memory_bytes() + self.rgb.0.len() * std::mem::size_of::<[f32; 3]>()
    }
}
