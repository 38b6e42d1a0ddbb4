//! [`SourceSampler`]: importance sampling of any [`CellSource`] (an edited material evaluated
//! from its basis, say) with the same distribution a table of its values would get, reading the
//! source's cells only where samples land: no table and no interleaved copy are held.

use super::{SamplerOptions, SamplingDistribution, lookup};
use crate::bxdf::{BrdfSample, Bxdf};
use crate::table::CellSource;
use glam::DVec3;

/// A [`CellSource`] with its sampling distribution. Draws the same directions with the same
/// densities and values as a [`super::TableSampler`] of the table holding the source's values
/// (the distribution is built by [`SamplingDistribution::build_from`]), at the source's cost per
/// value.
#[derive(Clone, Debug)]
pub struct SourceSampler<S> {
    source: S,
    dist: SamplingDistribution,
}

impl<S: CellSource> Bxdf for SourceSampler<S> {
    /// Sample an incident direction for `wo_local` from `u ∈ [0,1)²`, with the source's value
    /// there (see [`super::TableSampler::sample`]).
    #[inline]
    fn sample(&self, wo_local: DVec3, u: [f64; 2]) -> Option<BrdfSample> {
        self.dist.sample_cells(&self.source, None, wo_local, u)
    }

    /// The density (1/sr) [`Bxdf::sample`] draws `wi_local` with.
    #[inline]
    fn pdf(&self, wo_local: DVec3, wi_local: DVec3) -> f64 {
        self.dist.pdf(wo_local, wi_local)
    }

    /// `f(wo, wi)` (RGB, 1/sr) with nearest-cell lookup ([`CellSource::eval_nearest`]).
    #[inline]
    fn eval(&self, wo_local: DVec3, wi_local: DVec3) -> [f32; 3] {
        lookup::eval_nearest_in(&self.source, None, wi_local, wo_local)
    }
}

impl<S: CellSource> SourceSampler<S> {
    /// Build the distribution of `source`.
    pub fn new(source: S, options: &SamplerOptions) -> SourceSampler<S> {
        let dist = SamplingDistribution::build_from(&source, options);
        SourceSampler { source, dist }
    }

    /// The source.
    pub fn source(&self) -> &S {
        &self.source
    }

    /// The distribution (serialise it to cache it; its digest is the source's
    /// [`CellSource::digest`](crate::table::CellSource::digest)).
    pub fn distribution(&self) -> &SamplingDistribution {
        &self.dist
    }
}
