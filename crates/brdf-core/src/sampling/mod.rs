//! Importance sampling of a tabulated isotropic BRDF, for renderers: draw an incident direction
//! `wi` for a given outgoing `wo` with a density close to `luminance(f(wo, wi))·cos θi`, and
//! evaluate that density exactly.
//!
//! # The scheme, and why
//!
//! The distribution is tabulated in **half-vector space relative to `wo`**:
//! `h = normalize(wi + wo)` with polar angle θh from the normal and azimuth φh measured from
//! `wo`'s azimuth. Per outgoing-elevation bin (θo, uniform bins over [0°, 90°)), a 2-D
//! piecewise-constant distribution over (θh, φh) cells is stored as a marginal CDF over θh and
//! conditional CDFs over φh, in fixed point (the interior breakpoints only: u32 for the
//! marginal, u16 for the conditionals, so one θo bin's conditionals are 5.6 KB on the MERL grid
//! and a row is one cache line). A CDF is searched for the count of breakpoints at or below
//! `⌊u·2^b⌋` (a branch-free binary search), so the probability of interval `i` is exactly
//! `(b[i] − b[i−1])/2^b`, the value `pdf` uses.
//!
//! **Finding a direction's cell without trigonometry** (`pdf`, and the cell of a sample): a bin
//! is *defined* by exact comparisons with its edges — θo by `cos θo` against `cos(kπ/2n)`, θh by
//! `q = 1 − cos θh = ρ²/(|s|(|s| + s_z))` of the unnormalised `s = wi + wo` against
//! `1 − cos_edges`, φh by cross products of the unnormalised relative `(x, y)` with the edges'
//! `(sin, cos)` — and a guide table (over `1 − cos θo`, over the exponent and top mantissa bits
//! of `q`, over the "diamond" pseudo-angle `y/(|x| + y)`) gives a bin at or just below it, from
//! which at most a step or two of comparisons remain. `sample` and `pdf` use the same functions,
//! so `pdf` is the density `sample` draws from whatever the rounding. The guide tables are
//! derived data, rebuilt when a distribution is deserialised.
//!
//! - **θh bins are the table's own θh bins** (MERL's square-root spacing, `θh = (i/n)²·90°`): the
//!   first bins of the MERL grid are 0.011°, 0.044°, … wide, which resolves the specular peak of a
//!   mirror-like metal (chrome) exactly where the measurement itself does, without a warping
//!   heuristic. An incident-direction (θi, φi) grid would have to be re-centred on the mirror
//!   direction and still could not follow a lobe much narrower than its cells.
//! - **Why per-θo bins are enough**: in half-vector space the specular peak sits at θh = 0 for
//!   every `wo`, so the shape of the distribution changes slowly with θo (Fresnel, shadowing,
//!   the horizon); the bin of `wo` is used as is, never interpolated, so [`TableSampler::pdf`](crate::bxdf::Bxdf::pdf) is
//!   the exact density [`TableSampler::sample`](crate::bxdf::Bxdf::sample) draws from.
//! - **Isotropy**: φh is measured from `wo`'s azimuth, and the distribution is symmetric under
//!   φh → −φh, so only φh ∈ [0, π] is stored and the sign is drawn from the remapped sample.
//! - **Inside a cell** h is uniform in solid angle (uniform in cos θh and φh), so the density of
//!   h is the cell's probability over its solid angle and stays bounded at θh = 0. The density of
//!   `wi = 2(wo·h)h − wo` follows with the reflection Jacobian `dωh/dωi = 1/(4 wo·h)`.
//! - **Cell weights** are `∫cell Y(f)·cos θi·4(wo·h) dωh`, averaged over the θo bin (its edges
//!   and centre, trapezoid weights) so that every `wo` of the bin finds mass in the cells valid
//!   for it, estimated with `supersample²` stratified points per cell on the table's
//!   nearest-cell lookup (`Y` = Rec. 709 luminance). Invalid cells evaluate to 0, so they get no
//!   samples.
//! - **Defensive mixture**: a fraction ([`SamplerOptions::defensive_fraction`], 5 % by default)
//!   of the samples are cosine-weighted, so the density is positive wherever `f·cos θi` may be
//!   (a cell whose sub-samples all missed a feature, a `wo` away from its bin's centre) and the
//!   estimator's weight `f·cos θi/pdf` is bounded by `π·f/ε`.
//!
//! A sample whose reflected direction falls below the horizon (or behind h) for the actual `wo`
//! is rejected (`None`): only cells next to the horizon, whose weight goes to 0 with cos θi, can
//! do that, so the lost mass is tiny; `pdf` integrates to 1 minus that mass over the hemisphere.
//!
//! Building reads the table only through [`BrdfTable::eval`](crate::bxdf::Bxdf::eval); the distribution
//! ([`SamplingDistribution`], serde-serializable) holds no table values, only the table's
//! digest, so a renderer can cache it beside the table and re-attach it with
//! [`TableSampler::with_distribution`]. [`TableSampler`] keeps a copy of the table's values
//! interleaved per cell (12 bytes a cell, 17.5 MB on the MERL grid): a sample's value is then
//! one cache line away instead of three (the table's planar channels), which is most of the
//! cost of a sample when the table does not fit the caches.
//!
//! ```
//! use brdf_core::bxdf::Bxdf;
//! use brdf_core::sampling::{SamplerOptions, TableSampler, rng::SplitMix64};
//! use brdf_core::{table::BrdfTable, merl::Grid};
//! use glam::DVec3;
//! use std::sync::Arc;
//! // A Lambertian table of albedo 0.5 (any MERL table read with `read_merl` works the same).
//! let table = Arc::new(BrdfTable::constant(Grid::COARSE, [0.5 / std::f32::consts::PI; 3], Some(0.0)));
//! let sampler = TableSampler::new(table, &SamplerOptions::default());
//! let wo = DVec3::new(0.5, 0.0, 0.866);
//! let mut rng = SplitMix64::new(1);
//! let n = 20_000;
//! let mut albedo = 0.0;
//! for _ in 0..n {
//!     if let Some(s) = sampler.sample(wo, rng.next_2d()) {
//!         albedo += s.weight()[0] / n as f64; // f·cos θi / pdf
//!         assert!((s.pdf - sampler.pdf(wo, s.wi_local)).abs() <= 1e-9 * s.pdf);
//!     }
//! }
//! assert!((albedo - 0.5).abs() < 0.01, "{albedo}");
//! ```

mod build;
pub mod chi2;
mod fastmath;
mod lookup;
mod source;
mod table_sampler;
pub use source::SourceSampler;
pub use table_sampler::TableSampler;
pub mod rng;

use crate::bxdf::{BrdfSample, sample_cosine};
use crate::merl::Grid;
use crate::table::{BrdfTable, CellSource};
use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_1_PI, FRAC_PI_2, PI};
use std::sync::Arc;

/// Version of the serialized [`SamplingDistribution`] layout.
pub const DISTRIBUTION_VERSION: u32 = 3;

/// Largest θo the weights are evaluated at (just above the horizon; radians).
const THETA_O_MAX: f64 = FRAC_PI_2 - 1e-3;

/// A valid cell's weight is at least this fraction of its θh ring's mean `Y·cos θi` density.
const WEIGHT_FLOOR: f64 = 0.1;

/// The largest f64 below 1 (samples are clamped into [0, 1)).
const ONE_MINUS: f64 = 1.0 - f64::EPSILON / 2.0;

/// Rec. 709 luminance weights of the table's RGB channels.
pub const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Parameters of [`SamplingDistribution::build`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SamplerOptions {
    /// Bins of the outgoing elevation θo over [0°, 90°) (uniform in θo).
    pub theta_o_bins: usize,
    /// θh bins (square-root spacing like MERL); `None` uses the table grid's θh resolution.
    pub theta_h_bins: Option<usize>,
    /// φh bins over [0, π] (mirrored to [−π, 0]).
    pub phi_h_bins: usize,
    /// Stratified evaluation points per cell and axis when building the weights.
    pub supersample: usize,
    /// Fraction of cosine-weighted samples in the mixture, in (0, 1] (the minimum when
    /// `adapt_defensive`).
    pub defensive_fraction: f64,
    /// Choose each θo bin's fraction (≥ `defensive_fraction`) to minimise the estimated
    /// variance of `f·cos θi / pdf`.
    pub adapt_defensive: bool,
}

impl Default for SamplerOptions {
    fn default() -> Self {
        SamplerOptions {
            theta_o_bins: 32,
            theta_h_bins: None,
            phi_h_bins: 32,
            supersample: 2,
            defensive_fraction: 0.05,
            adapt_defensive: true,
        }
    }
}

/// Why a distribution cannot be attached to a table.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SamplingError {
    /// The distribution was built from a different table.
    #[error(
        "sampling distribution was built for another table (digest {expected:016x}, table has {got:016x})"
    )]
    TableMismatch {
        /// Digest stored in the distribution.
        expected: u64,
        /// Digest of the given table.
        got: u64,
    },
    /// The serialized layout is from another version or its arrays are inconsistent.
    #[error("invalid sampling distribution: {0}")]
    Invalid(String),
}

/// Where a tabulated sample's half vector lies, in `wo`'s azimuthal frame (`wo = (so, 0, co)`,
/// `h = (st·cp, st·sp, ct)`): enough to find its table cell without the reference rotations.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HalfGeometry {
    /// The sampler's θh bin of h.
    pub theta_h_bin: usize,
    pub cos_theta_h: f64,
    pub sin_theta_h: f64,
    /// Of h's azimuth relative to wo's.
    pub cos_phi: f64,
    pub sin_phi: f64,
    pub sin_theta_o: f64,
    pub cos_theta_o: f64,
    /// `wo·h = wi·h = cos θd`.
    pub wo_dot_h: f64,
}

/// The tabulated sampling density of one table (no table values; see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "StoredDistribution")]
pub struct SamplingDistribution {
    version: u32,
    grid: Grid,
    table_digest: u64,
    options: SamplerOptions,
    n_o: usize,
    n_th: usize,
    n_ph: usize,
    /// cos of the θh bin edges, `n_th + 1` values, decreasing from 1.
    cos_edges: Vec<f64>,
    /// (sin, cos) of the φh bin edges `j·π/n_ph`, `n_ph + 1` pairs.
    phi_edges: Vec<(f64, f64)>,
    /// Per θo bin: marginal CDF over θh as `n_th − 1` interior breakpoints in units of 2⁻³²
    /// (non-decreasing; 0 and 2³² implied).
    marginal: Vec<u32>,
    /// Per θo bin and θh bin: conditional CDF over φh as `n_ph − 1` interior breakpoints in
    /// units of 2⁻¹⁶.
    conditional: Vec<u16>,
    /// Per θo bin: whether the tabulated part has any mass (else sampling is cosine only).
    has_mass: Vec<bool>,
    /// Per θo bin: the fraction ε of cosine-weighted samples (1 without tabulated mass).
    defensive: Vec<f64>,
    /// Lookup tables derived from the above (not serialized: rebuilt on deserialising).
    #[serde(skip)]
    accel: Accel,
}

/// The serialized fields of [`SamplingDistribution`] (deserialised, then completed by
/// [`Accel::new`]).
#[derive(Deserialize)]
struct StoredDistribution {
    version: u32,
    grid: Grid,
    table_digest: u64,
    options: SamplerOptions,
    n_o: usize,
    n_th: usize,
    n_ph: usize,
    cos_edges: Vec<f64>,
    phi_edges: Vec<(f64, f64)>,
    marginal: Vec<u32>,
    conditional: Vec<u16>,
    has_mass: Vec<bool>,
    defensive: Vec<f64>,
}

impl From<StoredDistribution> for SamplingDistribution {
    fn from(d: StoredDistribution) -> Self {
        let mut dist = SamplingDistribution {
            version: d.version,
            grid: d.grid,
            table_digest: d.table_digest,
            options: d.options,
            n_o: d.n_o,
            n_th: d.n_th,
            n_ph: d.n_ph,
            cos_edges: d.cos_edges,
            phi_edges: d.phi_edges,
            marginal: d.marginal,
            conditional: d.conditional,
            has_mass: d.has_mass,
            defensive: d.defensive,
            accel: Accel::default(),
        };
        dist.accel = Accel::new(&dist);
        dist
    }
}

/// Mantissa bits of `q = 1 − cos θh` that the θh guide table resolves per octave (2^4 = 16
/// cells per octave of q).
const Q_GUIDE_BITS: u32 = 4;
/// The smallest `q` the θh guide table resolves (2^-40; smaller `q` share its first cell).
const Q_GUIDE_MIN: f64 = 9.094_947_017_729_282e-13;
/// Guide cells per θo bin (over `1 − cos θo`).
const O_GUIDE_PER_BIN: usize = 32;
/// Guide cells per φh bin (over the pseudo-angle).
const P_GUIDE_PER_BIN: usize = 4;

/// Guide tables that replace the bin searches' trigonometry (each gives a bin at or below the
/// point's, which exact comparisons with the bin edges then correct; a bin is therefore decided
/// by the edge comparisons alone, in `sample` and `pdf` alike).
#[derive(Clone, PartialEq, Default)]
struct Accel {
    /// `cos(k·π/(2 n_o))`, `n_o + 1` values: θo bin `k` is `cos_o[k+1] < cos θo ≤ cos_o[k]`.
    cos_o: Vec<f64>,
    /// The θo bin of `1 − cos θo = c/len` for guide cell `c`.
    guide_o: Vec<u16>,
    /// `1 − cos_edges[i]` (exact, as the samples are drawn between the `cos_edges`).
    q_edges: Vec<f64>,
    /// The θh bin of the smallest `q` of each guide cell (cells by the bits of `q`).
    guide_h: Vec<u16>,
    /// The φh bin at the smallest pseudo-angle of each of `P_GUIDE_PER_BIN·n_ph` cells of [0, 2].
    guide_p: Vec<u16>,
    /// `1/(4·Ω)` per θh bin, Ω the solid angle of one (θh, ±φh) cell.
    inv_4omega: Vec<f64>,
    /// The φh edges' (sin, cos), `n_ph + 1` of them, then two that no point is above.
    phi_pad: Vec<(f64, f64)>,
    /// `1/(1 − ε)` per θo bin (0 where ε = 1), to remap a tabulated sample's first number.
    inv_tab_fraction: Vec<f64>,
}

impl Accel {
    fn memory_bytes(&self) -> usize {
        (self.cos_o.len()
            + self.q_edges.len()
            + self.inv_4omega.len()
            + self.inv_tab_fraction.len())
            * 8
            + self.phi_pad.len() * 16
            + (self.guide_o.len() + self.guide_h.len() + self.guide_p.len()) * 2
    }
}

impl std::fmt::Debug for Accel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "Accel({} θo, {} θh, {} φh guide cells)",
            self.guide_o.len(),
            self.guide_h.len(),
            self.guide_p.len()
        )
    }
}

/// Index of `q`'s guide cell: its exponent and top mantissa bits above those of
/// [`Q_GUIDE_MIN`], clamped into the table.
#[inline]
fn q_key(q: f64, len: usize) -> usize {
    let shift = 52 - Q_GUIDE_BITS;
    let k = (q.to_bits() >> shift) as i64 - (Q_GUIDE_MIN.to_bits() >> shift) as i64;
    (k.max(0) as usize).min(len - 1)
}

impl Accel {
    fn new(d: &SamplingDistribution) -> Accel {
        let (cos_edges, phi_edges, defensive) = (&d.cos_edges, &d.phi_edges, &d.defensive);
        let n_o = d.n_o.max(1);
        let n_th = cos_edges.len().saturating_sub(1).max(1);
        let n_ph = phi_edges.len().saturating_sub(1).max(1);
        // Padded at the end by values no bin search steps past (branch-free steps, see
        // `theta_o_bin`).
        let mut cos_o: Vec<f64> = (0..=n_o)
            .map(|k| (k as f64 / n_o as f64 * FRAC_PI_2).cos())
            .collect();
        let bin_o = |z: f64| (1..n_o).filter(|&k| z <= cos_o[k]).count();
        let len_o = O_GUIDE_PER_BIN * n_o;
        // The bin at the cell's largest cos θo, one lower for rounding in the cell index.
        let guide_o = (0..len_o)
            .map(|c| bin_o(1.0 - c as f64 / len_o as f64).saturating_sub(1) as u16)
            .collect();
        cos_o.extend([f64::NEG_INFINITY; 3]);
        let mut q_edges: Vec<f64> = cos_edges.iter().map(|c| 1.0 - c).collect();
        let bin_h = |q: f64| {
            (1..n_th)
                .filter(|&i| q_edges.get(i).is_some_and(|e| q >= *e))
                .count()
        };
        let len_h = q_key(1.0, usize::MAX) + 2;
        let shift = 52 - Q_GUIDE_BITS;
        let guide_h = (0..len_h)
            .map(|c| {
                if c == 0 {
                    return 0;
                }
                let lo = f64::from_bits(((Q_GUIDE_MIN.to_bits() >> shift) + c as u64) << shift);
                bin_h(lo) as u16
            })
            .collect();
        q_edges.extend([f64::INFINITY; 3]);
        let above = |e: (f64, f64), x: f64, y: f64| e.1 * y - e.0 * x >= 0.0;
        let len_p = P_GUIDE_PER_BIN * n_ph;
        let guide_p = (0..len_p)
            .map(|c| {
                // The point of pseudo-angle p = 2c/len on the unit diamond.
                let p = 2.0 * c as f64 / len_p as f64;
                let (x, y) = if p <= 1.0 {
                    (1.0 - p, p)
                } else {
                    (1.0 - p, 2.0 - p)
                };
                (1..n_ph)
                    .filter(|&j| phi_edges.get(j).is_some_and(|e| above(*e, x, y)))
                    .count()
                    .saturating_sub(1) as u16
            })
            .collect();
        let dphi = PI / n_ph as f64;
        let inv_4omega = cos_edges
            .windows(2)
            .map(|w| 1.0 / (4.0 * (2.0 * (w[0] - w[1]) * dphi)))
            .collect();
        // Edges (sin, cos) = (0, −∞): no point is "above" them (−∞·y − 0·x ≥ 0 is false, NaN for
        // y = 0 is too).
        let mut phi_pad = phi_edges.clone();
        phi_pad.extend([(0.0, f64::NEG_INFINITY); 3]);
        let inv_tab_fraction = defensive
            .iter()
            .map(|e| if *e < 1.0 { 1.0 / (1.0 - e) } else { 0.0 })
            .collect();
        Accel {
            cos_o,
            guide_o,
            q_edges,
            guide_h,
            guide_p,
            inv_4omega,
            phi_pad,
            inv_tab_fraction,
        }
    }
}

/// `v` itself when its squared length is within 1e-12 of 1 (a renderer's unit vectors, the
/// sampler's own `wi`), else `v` normalised; `None` for zero or non-finite lengths.
#[inline]
fn unitize(v: DVec3) -> Option<DVec3> {
    let l2 = v.length_squared();
    if (l2 - 1.0).abs() <= 1e-12 {
        return Some(v);
    }
    let usable = l2 > 0.0 && l2.is_finite(); // false for NaN too
    if !usable {
        return None;
    }
    Some(v / l2.sqrt())
}

/// (sin, cos) of `j·π/n` for `j = 0..=n`.
fn phi_edges(n: usize) -> Vec<(f64, f64)> {
    (0..=n)
        .map(|j| (j as f64 * PI / n as f64).sin_cos())
        .collect()
}

/// Fixed-point CDFs: interior breakpoints of type `T` in units of `2^-BITS`.
trait Breakpoint: Copy + Into<u32> {
    const SCALE: f64;
    fn from_scaled(x: f64) -> Self;
}

impl Breakpoint for u32 {
    const SCALE: f64 = 4_294_967_296.0;
    #[inline]
    fn from_scaled(x: f64) -> Self {
        x.round().clamp(0.0, u32::MAX as f64) as u32
    }
}

impl Breakpoint for u16 {
    const SCALE: f64 = 65_536.0;
    #[inline]
    fn from_scaled(x: f64) -> Self {
        x.round().clamp(0.0, u16::MAX as f64) as u16
    }
}

/// The interval `i` of `u ∈ [0, 1)` (`b[i−1] ≤ ⌊u·2^b⌋ < b[i]`, with `b[−1] = 0` and
/// `b[n−1] = 2^b`), the position of `u` inside it in [0, 1), and its probability.
#[inline]
fn pick<T: Breakpoint>(b: &[T], u: f64) -> (usize, f64, f64) {
    let x = u * T::SCALE;
    let xq = x as u32; // u < 1, so x < 2^b ≤ 2^32
    // The count of breakpoints ≤ xq, by the standard library's branch-free binary search
    // (measured as fast as a SIMD count over the whole CDF).
    let i = b.partition_point(|&c| c.into() <= xq);
    let (lo, hi) = interval(b, i);
    let r = ((x - lo) / (hi - lo)).clamp(0.0, ONE_MINUS);
    (i, r, (hi - lo) / T::SCALE)
}

/// Bounds of interval `i` (scaled).
#[inline]
fn interval<T: Breakpoint>(b: &[T], i: usize) -> (f64, f64) {
    let n = b.len();
    if n == 0 {
        return (0.0, T::SCALE);
    }
    // Both loads always (clamped indices) and integer selects: no branch on the drawn interval.
    let lo_v = b[i.saturating_sub(1).min(n - 1)].into() as u64;
    let hi_v = b[i.min(n - 1)].into() as u64;
    let lo = if i == 0 { 0 } else { lo_v };
    let hi = if i >= n { T::SCALE as u64 } else { hi_v };
    (lo as f64, hi as f64)
}

/// Probability of interval `i`.
#[inline]
fn interval_probability<T: Breakpoint>(b: &[T], i: usize) -> f64 {
    let (lo, hi) = interval(b, i);
    (hi - lo) / T::SCALE
}

/// Interior breakpoints of the CDF of non-negative weights (`w.len() − 1` values); `None` when
/// the total is 0.
fn breakpoints_of<T: Breakpoint>(w: &[f64]) -> Option<Vec<T>> {
    let total: f64 = w.iter().sum();
    if total.is_nan() || total <= 0.0 || !total.is_finite() {
        return None;
    }
    let mut acc = 0.0f64;
    let mut out = Vec::with_capacity(w.len().saturating_sub(1));
    for v in &w[..w.len().saturating_sub(1)] {
        acc += v;
        out.push(T::from_scaled(acc / total * T::SCALE));
    }
    Some(out)
}

fn uniform_breakpoints<T: Breakpoint>(n: usize) -> Vec<T> {
    (1..n)
        .map(|i| T::from_scaled(i as f64 / n as f64 * T::SCALE))
        .collect()
}

#[inline]
fn luminance(f: [f32; 3]) -> f64 {
    LUMINANCE[0] * f[0] as f64 + LUMINANCE[1] * f[1] as f64 + LUMINANCE[2] * f[2] as f64
}

impl SamplingDistribution {
    /// Check the layout after deserialising (array lengths, monotone CDFs ending at 1).
    pub fn validate(&self) -> Result<(), SamplingError> {
        let bad = |m: &str| Err(SamplingError::Invalid(m.to_string()));
        if self.version != DISTRIBUTION_VERSION {
            return bad("unsupported version");
        }
        if self.n_o == 0 || self.n_th == 0 || self.n_ph == 0 {
            return bad("zero bins");
        }
        let lens_ok = self.cos_edges.len() == self.n_th + 1
            && self.phi_edges.len() == self.n_ph + 1
            && Some(self.marginal.len()) == self.n_o.checked_mul(self.n_th - 1)
            && Some(self.conditional.len())
                == self
                    .n_o
                    .checked_mul(self.n_th)
                    .and_then(|v| v.checked_mul(self.n_ph - 1))
            && self.has_mass.len() == self.n_o
            && self.defensive.len() == self.n_o;
        if !lens_ok {
            return bad("array lengths do not match the bin counts");
        }
        // The bin edges are the formulas' (a sample's cell is found from them; a few ulps of
        // another libm are allowed).
        if (0..=self.n_th).any(|i| {
            let u = i as f64 / self.n_th as f64;
            (self.cos_edges[i] - (u * u * FRAC_PI_2).cos()).abs() > 1e-14
        }) {
            return bad("θh bin edges are not the square-root spacing");
        }
        if self
            .phi_edges
            .iter()
            .zip(phi_edges(self.n_ph))
            .any(|(a, b)| (a.0 - b.0).abs() > 1e-14 || (a.1 - b.1).abs() > 1e-14)
        {
            return bad("φh bin edges are not uniform");
        }
        let monotone_u32 = |c: &[u32]| c.windows(2).all(|w| w[0] <= w[1]);
        let monotone_u16 = |c: &[u16]| c.windows(2).all(|w| w[0] <= w[1]);
        if (self.n_th > 1 && !self.marginal.chunks(self.n_th - 1).all(monotone_u32))
            || (self.n_ph > 1 && !self.conditional.chunks(self.n_ph - 1).all(monotone_u16))
        {
            return bad("a CDF is not monotone");
        }
        if !self
            .defensive
            .iter()
            .zip(&self.has_mass)
            .all(|(d, h)| *d > 0.0 && *d <= 1.0 && (*h || *d == 1.0))
        {
            return bad("defensive fraction outside (0, 1]");
        }
        Ok(())
    }

    /// The grid of the table it was built from.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The digest of the table it was built from ([`CellSource::digest`]).
    pub fn digest(&self) -> u64 {
        self.table_digest
    }

    /// The options it was built with (after clamping).
    pub fn options(&self) -> &SamplerOptions {
        &self.options
    }

    /// Heap and inline bytes of the distribution.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.cos_edges.len() * 8
            + self.phi_edges.len() * 16
            + self.marginal.len() * 4
            + self.conditional.len() * 2
            + self.has_mass.len()
            + self.defensive.len() * 8
            + self.accel.memory_bytes()
    }

    /// The fraction of cosine-weighted samples used for `wo_local` (its θo bin's ε).
    pub fn defensive_fraction(&self, wo_local: DVec3) -> f64 {
        let z = wo_local.normalize_or_zero().z;
        self.defensive[self.theta_o_bin(z)]
    }

    /// The θo bin `k` with `cos_o[k+1] < cos θo ≤ cos_o[k]` (uniform in θo): a guide-table
    /// guess over `1 − cos θo`, corrected against the edges.
    #[inline]
    fn theta_o_bin(&self, cos_theta_o: f64) -> usize {
        let a = &self.accel;
        let len = a.guide_o.len();
        let c = (((1.0 - cos_theta_o) * len as f64) as usize).min(len - 1);
        let mut k = a.guide_o[c] as usize;
        // Two steps without a branch (cos_o ends in −∞ padding), then any left.
        k += (cos_theta_o <= a.cos_o[k + 1]) as usize;
        k += (cos_theta_o <= a.cos_o[k + 1]) as usize;
        while k + 1 < self.n_o && cos_theta_o <= a.cos_o[k + 1] {
            k += 1;
        }
        k = k.min(self.n_o - 1);
        while k > 0 && cos_theta_o > a.cos_o[k] {
            k -= 1;
        }
        k
    }

    /// The θh bin `i` with `q_edges[i] ≤ q < q_edges[i+1]` for `q = 1 − cos θh` (the cells
    /// `sample_tab` draws from: `cos_edges[i+1] < cos θh ≤ cos_edges[i]`): a guide-table guess
    /// from the bits of `q`, corrected against the edges.
    #[inline]
    fn theta_h_bin(&self, q: f64) -> usize {
        let a = &self.accel;
        let mut i = a.guide_h[q_key(q, a.guide_h.len())] as usize;
        // Two steps without a branch (q_edges ends in +∞ padding), then any left.
        i += (q >= a.q_edges[i + 1]) as usize;
        i += (q >= a.q_edges[i + 1]) as usize;
        while i + 1 < self.n_th && q >= a.q_edges[i + 1] {
            i += 1;
        }
        i = i.min(self.n_th - 1);
        while i > 0 && q < a.q_edges[i] {
            i -= 1;
        }
        i
    }

    /// The φh bin `j` of the point `(x, y)`, `y ≥ 0` (angle in [jπ/n, (j+1)π/n)): a guide-table
    /// guess by the pseudo-angle, corrected against the edges by cross products.
    #[inline]
    fn phi_h_bin(&self, x: f64, y: f64) -> usize {
        let len = self.accel.guide_p.len();
        let c = ((fastmath::pseudo_angle(x, y) * (0.5 * len as f64)) as usize).min(len - 1);
        let mut j = self.accel.guide_p[c] as usize;
        // angle ≥ edge ⇔ cos(edge)·y − sin(edge)·x ≥ 0 in the upper half plane.
        let above = |e: (f64, f64)| e.1 * y - e.0 * x >= 0.0;
        // Two steps without a branch (phi_pad ends in edges no point is above), then any
        // left.
        j += above(self.accel.phi_pad[j + 1]) as usize;
        j += above(self.accel.phi_pad[j + 1]) as usize;
        j = j.min(self.n_ph - 1);
        while j + 1 < self.n_ph && above(self.phi_edges[j + 1]) {
            j += 1;
        }
        while j > 0 && !above(self.phi_edges[j]) {
            j -= 1;
        }
        j
    }

    /// Sample an incident direction for the unit-length or not `wo_local` from `u ∈ [0,1)²`:
    /// the direction and its density (solid angle), or `None` when `wo` is at or below the
    /// horizon or the reflected direction falls below it. Deterministic in `u`.
    #[inline]
    pub fn sample_direction(&self, wo_local: DVec3, u: [f64; 2]) -> Option<(DVec3, f64)> {
        self.sample_with_geometry(wo_local, u)
            .map(|(wi, pdf, _)| (wi, pdf))
    }

    /// A sample for `wo_local` from `u` with the value of `source` there (read from `rgb`, the
    /// source's values interleaved per cell, when given): what [`TableSampler::sample`] and
    /// [`SourceSampler::sample`] return. A tabulated sample on the grid's own θh bins knows its
    /// cell from its half vector.
    #[inline]
    pub(crate) fn sample_cells<S: CellSource + ?Sized>(
        &self,
        source: &S,
        rgb: Option<&[[f32; 3]]>,
        wo_local: DVec3,
        u: [f64; 2],
    ) -> Option<BrdfSample> {
        let (wi, pdf, geom) = self.sample_with_geometry(wo_local, u)?;
        let value_rgb = match geom {
            Some(g) => lookup::eval_with_geometry(source, rgb, &g, &self.cos_edges, wi, wo_local),
            None => lookup::eval_nearest_in(source, rgb, wi, wo_local),
        };
        Some(BrdfSample {
            wi_local: wi,
            value_rgb,
            pdf,
        })
    }

    /// [`SamplingDistribution::sample_direction`], with the half-vector geometry of a tabulated
    /// sample (`None` for a cosine-weighted one).
    #[inline]
    pub(crate) fn sample_with_geometry(
        &self,
        wo_local: DVec3,
        u: [f64; 2],
    ) -> Option<(DVec3, f64, Option<HalfGeometry>)> {
        let wo = unitize(wo_local)?;
        if wo.z <= 0.0 {
            return None;
        }
        let u0 = if u[0].is_finite() {
            u[0].clamp(0.0, ONE_MINUS)
        } else {
            0.0
        };
        let u1 = if u[1].is_finite() {
            u[1].clamp(0.0, ONE_MINUS)
        } else {
            0.0
        };
        let k = self.theta_o_bin(wo.z);
        let eps = self.defensive[k];
        if u0 < eps {
            let (wi, _) = sample_cosine([(u0 / eps).min(ONE_MINUS), u1]);
            if wi.z <= 0.0 {
                return None;
            }
            return Some((wi, self.pdf_normalized(wo, wi, k), None));
        }
        let u0 = ((u0 - eps) * self.accel.inv_tab_fraction[k]).min(ONE_MINUS);
        let (wi, p_tab, geom) = self.sample_tab(k, wo, [u0, u1])?;
        Some((wi, (1.0 - eps) * p_tab + eps * wi.z * FRAC_1_PI, Some(geom)))
    }

    /// A sample of the tabulated component of θo bin `k` for the unit `wo`, with its density
    /// and its half vector's geometry.
    #[inline]
    fn sample_tab(&self, k: usize, wo: DVec3, u: [f64; 2]) -> Option<(DVec3, f64, HalfGeometry)> {
        let (nm, nc) = (self.n_th - 1, self.n_ph - 1);
        let (i, r0, p_theta) = pick(&self.marginal[k * nm..(k + 1) * nm], u[0]);
        let row = (k * self.n_th + i) * nc;
        let (j, r1, p_phi) = pick(&self.conditional[row..row + nc], u[1]);
        // The remapped r1 picks the mirror side and the position inside the φ bin (no branch:
        // the side is a coin flip).
        let upper = (r1 >= 0.5) as u8 as f64;
        let sign = 1.0 - 2.0 * upper;
        let r1 = 2.0 * r1 - upper;
        let (e0, e1) = (self.cos_edges[i], self.cos_edges[i + 1]);
        let ct = e0 + (e1 - e0) * r0;
        let st = ((1.0 - ct) * (1.0 + ct)).max(0.0).sqrt();
        // φ = sign·(jΔ + r1·Δ) by the edge's (sin, cos) and the small angle's.
        let dphi = PI / self.n_ph as f64;
        let (sj, cj) = self.phi_edges[j];
        let (sr, cr) = if dphi <= 0.1 {
            fastmath::sin_cos_small(r1 * dphi)
        } else {
            (r1 * dphi).sin_cos()
        };
        let cp = cj * cr - sj * sr;
        let sp = sign * (sj * cr + cj * sr);
        let rho2 = wo.x * wo.x + wo.y * wo.y;
        let so = rho2.sqrt();
        let (ca, sa) = if rho2 > 0.0 {
            let inv = 1.0 / so;
            (wo.x * inv, wo.y * inv)
        } else {
            (1.0, 0.0)
        };
        // In wo's azimuthal frame h = (st·cp, st·sp, ct) and wo = (so, 0, co).
        let d = so * st * cp + wo.z * ct;
        if d <= 0.0 {
            return None;
        }
        // Rotate the relative azimuth by wo's azimuth. |2(wo·h)h − wo| = 1 for unit wo and h,
        // so wi is unit to rounding (within 1e-15) without a normalisation.
        let h = DVec3::new(st * (cp * ca - sp * sa), st * (sp * ca + cp * sa), ct);
        let wi = 2.0 * d * h - wo;
        if wi.z <= 0.0 {
            return None;
        }
        let geom = HalfGeometry {
            theta_h_bin: i,
            cos_theta_h: ct,
            sin_theta_h: st,
            cos_phi: cp,
            sin_phi: sp,
            sin_theta_o: so,
            cos_theta_o: wo.z,
            wo_dot_h: d,
        };
        Some((wi, p_theta * p_phi * self.accel.inv_4omega[i] / d, geom))
    }

    /// The density (solid angle, 1/sr) with which [`SamplingDistribution::sample_direction`]
    /// draws `wi_local` for `wo_local`; 0 below either horizon.
    pub fn pdf(&self, wo_local: DVec3, wi_local: DVec3) -> f64 {
        let (Some(wo), Some(wi)) = (unitize(wo_local), unitize(wi_local)) else {
            return 0.0;
        };
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        self.pdf_normalized(wo, wi, self.theta_o_bin(wo.z))
    }

    #[inline]
    fn pdf_normalized(&self, wo: DVec3, wi: DVec3, k: usize) -> f64 {
        let eps = self.defensive[k];
        let cos_part = wi.z * FRAC_1_PI;
        if eps >= 1.0 {
            return cos_part;
        }
        (1.0 - eps) * self.pdf_tab(k, wo, wi) + eps * cos_part
    }

    /// Density of the tabulated component of θo bin `k` (unit `wo`, `wi` above the horizon),
    /// from `s = wi + wo = |s|·h` without normalising: `wo·h = wo·s/|s|`,
    /// `1 − cos θh = ρ²/(|s|(|s| + s_z))` (no cancellation near the normal) and h's azimuth
    /// relative to wo's from the unnormalised `(s_x, s_y)` against `(wo_x, wo_y)`.
    #[inline]
    fn pdf_tab(&self, k: usize, wo: DVec3, wi: DVec3) -> f64 {
        let s = wi + wo;
        let rho2 = s.x * s.x + s.y * s.y;
        let r = (rho2 + s.z * s.z).sqrt();
        let ws = wo.dot(s);
        let above = ws > 0.0 && s.z > 0.0; // false for NaN too
        if !above {
            return 0.0;
        }
        let i = self.theta_h_bin(rho2 / (r * (r + s.z)));
        // Azimuth of h relative to wo's (the frame sample_tab uses), folded to [0, π].
        let (ax, ay) = if wo.x * wo.x + wo.y * wo.y > 0.0 {
            (wo.x, wo.y)
        } else {
            (1.0, 0.0)
        };
        let x = s.x * ax + s.y * ay;
        let y = (s.y * ax - s.x * ay).abs();
        let j = self.phi_h_bin(x, y);
        let (nm, nc) = (self.n_th - 1, self.n_ph - 1);
        let mp = interval_probability(&self.marginal[k * nm..(k + 1) * nm], i);
        let row = (k * self.n_th + i) * nc;
        let cp = interval_probability(&self.conditional[row..row + nc], j);
        // 1/(4 wo·h) = |s|/(4 wo·s).
        mp * cp * self.accel.inv_4omega[i] * r / ws
    }
}

#[cfg(test)]
mod tests;
