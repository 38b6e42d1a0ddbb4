//! Quickhull in general dimension (Barber, Dobkin & Huhdanpaa 1996, *The Quickhull algorithm for
//! convex hulls*), in f64, on joggled input, with every facet then refit to the unperturbed points
//! and checked against them.
//!
//! # Tolerance strategy
//! All tolerances are relative to the input's scale `s`, the largest `|x_k − m_k|` over points
//! and coordinates, where `m` is the centre of the bounding box; the algorithm works on
//! `y = (x − m)/s ∈ [−1, 1]^d`.
//!
//! 1. **Rank.** The initial simplex is chosen greedily (each next vertex is the point farthest
//!    from the affine span of those chosen). If that distance drops below [`RANK_TOL`] the points
//!    are lower-dimensional within tolerance: [`HullError::Degenerate`] says which dimension they
//!    span.
//! 2. **Joggle** (Qhull's `QJ`). Each coordinate is moved by a uniform random amount in
//!    `±JOGGLE[attempt]` (deterministic seeds). Duplicates, points on facets and other exact
//!    degeneracies become general position at a scale (≥ 5e-12) far above the round-off of the
//!    orientation tests (~1e-15), so Quickhull needs no facet merging: a point is above a facet
//!    when its distance exceeds [`VISIBLE_EPS`]. A new facet's hyperplane is taken from the pencil
//!    of the two facets at its horizon ridge (O(d)) when it passes through all its vertices to
//!    [`PENCIL_TOL`], else computed by elimination.
//! 3. **Refit.** Each facet of the joggled hull gets the hyperplane through its *unperturbed*
//!    vertices (Gaussian elimination with complete pivoting; its smallest pivot is the facet's
//!    *width*). A facet whose vertices are affinely dependent within [`MIN_WIDTH`] (e.g. a sliver
//!    between two copies of a point, or three points on one edge) is dropped: its constraint is
//!    implied by the facets around it. Every other facet is checked against the input points:
//!    it is kept when no point lies more than [`FACET_TOL`] outside. With the first joggle
//!    (`2√d·JOGGLE[0] ≤ FACET_TOL/4`, so d ≤ 6) only the joggled hull's vertices are checked, with
//!    `FACET_TOL/2`: every other point is inside the joggled hull, so in the unperturbed
//!    coordinates it is within `2√d·JOGGLE[0]` (plus round-off) of the hull of those vertices, and
//!    satisfies `FACET_TOL`. Otherwise all points are checked. A violated facet whose vertices are
//!    well spread (width ≥ [`SLIVER_WIDTH`]) means the joggled hull was wrong (round-off beat the
//!    joggle): the build is retried with the next, larger joggle. A violated thin facet is a tilted
//!    sliver and is dropped.
//! 4. **Merge.** Facets whose hyperplanes agree (normals within [`NORMAL_MERGE`], offsets within
//!    [`FACET_TOL`]) are one facet: a square face of a cube comes out once, not as two triangles.
//!    On points in general position nothing merges and the facets are the simplicial facets of the
//!    hull (as Qhull's triangulated output).
//! 5. **Vertices.** A point is a vertex when the facets it lies on (within [`FACET_TOL`]) have
//!    normals of full rank; of points that coincide within `FACET_TOL` the first is kept.
//!
//! So every input point satisfies every facet within `FACET_TOL · s`, and every facet passes
//! through `d` affinely independent input points.

use super::HullError;
use rand::{Rng, SeedableRng};

/// Below this distance (relative to the scale) from the span of the chosen simplex vertices the
/// points count as lower-dimensional.
pub const RANK_TOL: f64 = 1e-9;
/// How far (relative to the scale) an input point may lie outside a facet.
pub const FACET_TOL: f64 = 1e-10;
/// Joggle amplitude per attempt (relative to the scale).
pub const JOGGLE: [f64; 3] = [5e-12, 1e-10, 1e-9];

/// Why one joggled attempt failed: round-off broke the facet graph or the refit (the next, larger
/// joggle usually succeeds; [`HullError::Numerical`] carries the last one).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AttemptError {
    /// A facet of the initial simplex holds a vertex that is not in the simplex (internal).
    #[error("initial simplex")]
    InitialSimplex,
    /// A new facet's vertices are affinely dependent after joggling.
    #[error("degenerate joggled facet {0:?}")]
    DegenerateFacet(Vec<u32>),
    /// A horizon neighbour does not link back to the visible facet.
    #[error("horizon facet does not point back")]
    HorizonFacet,
    /// The cone of new facets has an odd number of ridges.
    #[error("odd number of cone ridges")]
    OddConeRidges,
    /// A cone ridge was found in more than two new facets.
    #[error("cone ridge shared by more than two facets")]
    RidgeSharedByMore,
    /// A cone ridge has no partner.
    #[error("cone ridge not shared by exactly two facets")]
    RidgeUnpaired,
    /// A point lies outside a facet wider than a sliver after the refit.
    #[error("a point lies {violation:e} (relative) outside a facet of width {width:e}")]
    PointOutside {
        /// Relative violation.
        violation: f64,
        /// Relative width of the facet.
        width: f64,
    },
    /// The refit kept no more facets than the dimension.
    #[error("only {0} facets survived the refit")]
    TooFewFacets(usize),
}
/// Distance above a facet (joggled, relative) from which a point sees it.
pub const VISIBLE_EPS: f64 = 1e-15;
/// Facets whose unperturbed vertices are affinely dependent within this width are dropped.
pub const MIN_WIDTH: f64 = 1e-9;
/// A violated facet thinner than this is a sliver (dropped); a wider one fails the attempt.
pub const SLIVER_WIDTH: f64 = 1e-5;
/// Largest difference of unit-normal components for two facets to be one.
pub const NORMAL_MERGE: f64 = 1e-8;
/// Largest dimension supported.
pub const MAX_DIM: usize = 32;
/// Largest residual (relative) at a new facet's vertices of its hyperplane from the pencil of its
/// parents before it is recomputed by elimination.
pub const PENCIL_TOL: f64 = 1e-14;
/// Smallest residual of a facet normal against the span of the others at a point for the point
/// to be a vertex.
const VERTEX_RANK_TOL: f64 = 1e-9;

/// The facets of a hull in the caller's coordinates.
#[derive(Debug)]
pub struct Facets {
    /// `m × d` unit outward normals, row-major.
    pub normals: Vec<f64>,
    /// `m` offsets: inside is `normal · x ≤ offset`.
    pub offsets: Vec<f64>,
    /// Indices of the input points that are vertices, ascending.
    pub vertices: Vec<usize>,
    /// Joggle attempts used (1 when the first succeeded).
    pub attempts: usize,
}

/// The hull of `n` points of dimension `d` stored row-major in `x` (finite, `n > d ≥ 2`; the
/// caller checks that).
pub fn hull(x: &[f64], n: usize, d: usize) -> Result<Facets, HullError> {
    debug_assert_eq!(x.len(), n * d);
    let (centre, scale) = frame(x, n, d);
    if scale == 0.0 || !scale.is_finite() {
        return Err(HullError::Degenerate {
            dim: d,
            affine_dim: 0,
        });
    }
    let y: Vec<f64> = x
        .chunks_exact(d)
        .flat_map(|p| p.iter().zip(&centre).map(|(v, c)| (v - c) / scale))
        .collect();
    let simplex = initial_simplex(&y, n, d)?;
    // The dimensions met in practice get code with `d` a constant (loops unrolled, no bounds
    // checks); the arithmetic is the same for every `d`.
    match d {
        2 => attempts(Fixed::<2>, &y, n, &simplex, &centre, scale),
        3 => attempts(Fixed::<3>, &y, n, &simplex, &centre, scale),
        4 => attempts(Fixed::<4>, &y, n, &simplex, &centre, scale),
        5 => attempts(Fixed::<5>, &y, n, &simplex, &centre, scale),
        6 => attempts(Fixed::<6>, &y, n, &simplex, &centre, scale),
        _ => attempts(Dynamic(d), &y, n, &simplex, &centre, scale),
    }
}

/// The dimension `d`: a constant ([`Fixed`]) or a run-time value ([`Dynamic`]).
trait Dim: Copy {
    fn get(self) -> usize;
}

#[derive(Clone, Copy)]
struct Fixed<const D: usize>;

impl<const D: usize> Dim for Fixed<D> {
    #[inline(always)]
    fn get(self) -> usize {
        D
    }
}

#[derive(Clone, Copy)]
struct Dynamic(usize);

impl Dim for Dynamic {
    #[inline(always)]
    fn get(self) -> usize {
        self.0
    }
}

/// Steps 2–5 of the module docs, joggle after joggle, on the normalised points `y`.
fn attempts<Dm: Dim>(
    dm: Dm,
    y: &[f64],
    n: usize,
    simplex: &[usize],
    centre: &[f64],
    scale: f64,
) -> Result<Facets, HullError> {
    let d = dm.get();
    let attempt = |attempt: usize| -> Result<Facets, AttemptError> {
        let amp = JOGGLE[attempt];
        let z = joggle(y, amp, 0x5eed_0000 + attempt as u64);
        let raw = quickhull(&z, n, dm, simplex)?;
        let (normals, offsets, vertices) = refit(y, n, dm, simplex, &raw, amp)?;
        // Back to the caller's frame: n·(x − m)/s ≤ b  ⇔  n·x ≤ s·b + n·m.
        let offsets = offsets
            .iter()
            .zip(normals.chunks_exact(d))
            .map(|(b, nr)| scale * b + dot(nr, centre))
            .collect();
        Ok(Facets {
            normals,
            offsets,
            vertices,
            attempts: attempt + 1,
        })
    };
    let mut last = match attempt(0) {
        Ok(f) => return Ok(f),
        Err(e) => e,
    };
    for i in 1..JOGGLE.len() {
        match attempt(i) {
            Ok(f) => return Ok(f),
            Err(e) => last = e,
        }
    }
    Err(HullError::Numerical {
        joggles: JOGGLE.len(),
        max_joggle: JOGGLE[JOGGLE.len() - 1],
        last,
    })
}

/// `Σ a_k·b_k` in index order (the same floating-point operations at every length; lengths 4–6
/// are unrolled, the hull's dimensions in practice).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    #[inline(always)]
    fn fixed<const N: usize>(a: &[f64], b: &[f64]) -> Option<f64> {
        let a: &[f64; N] = a.try_into().ok()?;
        let b: &[f64; N] = b.try_into().ok()?;
        Some(a.iter().zip(b).map(|(u, v)| u * v).sum())
    }
    let fast = match a.len() {
        5 => fixed::<5>(a, b),
        4 => fixed::<4>(a, b),
        6 => fixed::<6>(a, b),
        _ => None,
    };
    fast.unwrap_or_else(|| a.iter().zip(b).map(|(u, v)| u * v).sum())
}

/// Centre of the bounding box and the largest deviation from it.
fn frame(x: &[f64], n: usize, d: usize) -> (Vec<f64>, f64) {
    let mut lo = vec![f64::INFINITY; d];
    let mut hi = vec![f64::NEG_INFINITY; d];
    for p in x.chunks_exact(d).take(n) {
        for k in 0..d {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let centre: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect();
    let scale = lo
        .iter()
        .zip(&hi)
        .map(|(a, b)| 0.5 * (b - a))
        .fold(0.0, f64::max);
    (centre, scale)
}

fn joggle(y: &[f64], amp: f64, seed: u64) -> Vec<f64> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    y.iter()
        .map(|v| v + amp * rng.gen_range(-1.0..1.0))
        .collect()
}

/// `r` minus its projection onto the orthonormal rows of `q` (row-major, `r.len()` columns),
/// twice, for orthogonality to working precision.
fn orthogonalise(r: &mut [f64], q: &[f64]) {
    let d = r.len();
    for _ in 0..2 {
        for qi in q.chunks_exact(d) {
            let c = dot(r, qi);
            for (a, b) in r.iter_mut().zip(qi) {
                *a -= c * b;
            }
        }
    }
}

/// Appends `r` (orthogonalised against the rows of `q`) to `q` as a unit row; returns its length
/// before normalising (0: `r` lies in the span, nothing appended).
fn push_orthonormal(q: &mut Vec<f64>, r: &mut [f64]) -> f64 {
    orthogonalise(r, q);
    let len = dot(r, r).sqrt();
    if len > 0.0 && len.is_finite() {
        q.extend(r.iter().map(|v| v / len));
        len
    } else {
        0.0
    }
}

/// d + 1 affinely independent points, each the farthest from the span of those before it.
fn initial_simplex(y: &[f64], n: usize, d: usize) -> Result<Vec<usize>, HullError> {
    let pt = |i: usize| &y[i * d..(i + 1) * d];
    let norm2 = |p: &[f64]| dot(p, p);
    let first = (0..n)
        .max_by(|&a, &b| norm2(pt(a)).total_cmp(&norm2(pt(b))))
        .unwrap_or(0);
    let mut chosen = vec![first];
    let mut q: Vec<f64> = Vec::with_capacity(d * d);
    let mut r = vec![0.0; d];
    for k in 1..=d {
        let mut best = (0usize, -1.0f64);
        for i in 0..n {
            for (rk, (a, b)) in r.iter_mut().zip(pt(i).iter().zip(pt(first))) {
                *rk = a - b;
            }
            orthogonalise(&mut r, &q);
            let len = norm2(&r).sqrt();
            if len > best.1 {
                best = (i, len);
            }
        }
        if best.1 < RANK_TOL {
            return Err(HullError::Degenerate {
                dim: d,
                affine_dim: k - 1,
            });
        }
        for (rk, (a, b)) in r.iter_mut().zip(pt(best.0).iter().zip(pt(first))) {
            *rk = a - b;
        }
        push_orthonormal(&mut q, &mut r);
        chosen.push(best.0);
    }
    Ok(chosen)
}

/// The hyperplane through the `d` points `verts` of `pts` (`d ≤ MAX_DIM`), by Gaussian
/// elimination with complete pivoting on the edge vectors `v_k − v_0`: writes the unit normal
/// (either orientation) and returns the offset (mean of `normal · v`) and the width, the smallest
/// pivot (≈ the smallest height of the simplex; 0 if degenerate).
fn hyperplane<Dm: Dim>(
    pts: &[f64],
    dm: Dm,
    verts: &[u32],
    normal: &mut [f64],
    m: &mut Vec<f64>,
) -> (f64, f64) {
    let d = dm.get();
    let pt = |i: u32| &pts[i as usize * d..(i as usize + 1) * d];
    let rows = d - 1;
    m.clear();
    let p0 = pt(verts[0]);
    for &v in &verts[1..] {
        m.extend(pt(v).iter().zip(p0).map(|(a, b)| a - b));
    }
    let mut col: [usize; MAX_DIM] = std::array::from_fn(|i| i);
    let mut width = f64::INFINITY;
    for k in 0..rows {
        let (mut pr, mut pc, mut best) = (k, k, 0.0f64);
        for r in k..rows {
            for c in k..d {
                let v = m[r * d + col[c]].abs();
                if v > best {
                    (pr, pc, best) = (r, c, v);
                }
            }
        }
        if best == 0.0 {
            return (0.0, 0.0);
        }
        width = width.min(best);
        if pr != k {
            for c in 0..d {
                m.swap(k * d + c, pr * d + c);
            }
        }
        col.swap(k, pc);
        let piv = m[k * d + col[k]];
        for r in k + 1..rows {
            let f = m[r * d + col[k]] / piv;
            if f != 0.0 {
                for c in k..d {
                    m[r * d + col[c]] -= f * m[k * d + col[c]];
                }
            }
        }
    }
    // Free variable: the last column; back-substitute the pivots.
    normal.iter_mut().for_each(|a| *a = 0.0);
    normal[col[rows]] = 1.0;
    for k in (0..rows).rev() {
        let s: f64 = (k + 1..d).map(|c| m[k * d + col[c]] * normal[col[c]]).sum();
        normal[col[k]] = -s / m[k * d + col[k]];
    }
    let len = dot(normal, normal).sqrt();
    if len == 0.0 || !len.is_finite() {
        return (0.0, 0.0);
    }
    normal.iter_mut().for_each(|a| *a /= len);
    let offset = verts.iter().map(|&v| dot(normal, pt(v))).sum::<f64>() / verts.len() as f64;
    (offset, width)
}

/// The joggled hull's facets as vertex tuples (sorted, `d` each).
struct RawFacets {
    verts: Vec<u32>,
}

const NONE: u32 = u32::MAX;
/// Facets per block in [`Qh::assign`].
const LANES: usize = 4;

/// SplitMix64's output function: a well-mixed 64-bit hash of `i`.
fn splitmix(i: u64) -> u64 {
    let mut x = i.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Flag on a hash-table slot whose ridge has found its second facet.
const PAIRED: u32 = 1 << 31;

/// Quickhull on the joggled points `z` from the given initial simplex. Errors (a message) when the
/// facet structure comes out inconsistent.
fn quickhull<Dm: Dim>(
    z: &[f64],
    n: usize,
    dm: Dm,
    simplex: &[usize],
) -> Result<RawFacets, AttemptError> {
    let d = dm.get();
    let mut qh = Qh::new(z, n, dm, simplex)?;
    qh.run()?;
    // In the order the facets were created (slots are reused, so not in slot order).
    let mut order: Vec<(u32, u32)> = (0..qh.alive.len())
        .filter(|&f| qh.alive[f])
        .map(|f| (qh.seq[f], f as u32))
        .collect();
    order.sort_unstable();
    let mut verts = Vec::with_capacity(order.len() * d);
    for &(_, f) in &order {
        let f = f as usize;
        verts.extend_from_slice(&qh.verts[f * d..(f + 1) * d]);
    }
    Ok(RawFacets { verts })
}

/// The Quickhull state: facets in struct-of-arrays form; facet `f`'s neighbour `neigh[f·d + k]`
/// shares the ridge without vertex `verts[f·d + k]`. The slots of deleted facets are reused
/// (Quickhull creates several times as many facets as it keeps: about 30 per point against 4 on
/// the 5-D training sets), so that the arrays stay small; `seq` numbers the facets in the order
/// they were created.
struct Qh<'a, Dm: Dim> {
    z: &'a [f64],
    dm: Dm,
    interior: Vec<f64>,
    verts: Vec<u32>,
    neigh: Vec<u32>,
    normal: Vec<f64>,
    offset: Vec<f64>,
    alive: Vec<bool>,
    seq: Vec<u32>,
    created: u32,
    /// Slots of deleted facets, free for new ones.
    free: Vec<u32>,
    outside: Vec<Vec<u32>>,
    furthest: Vec<(u32, f64)>,
    visible_mark: Vec<u32>,
    horizon_mark: Vec<u32>,
    /// The current apex's distance above the facet (set where the visible search computed it).
    apex_dist: Vec<f64>,
    /// A 64-bit hash of each point index (for the cone's ridge keys).
    mix: Vec<u64>,
    epoch: u32,
    q: Vec<f64>,
    scratch: Vec<f64>,
}

impl<'a, Dm: Dim> Qh<'a, Dm> {
    fn new(z: &'a [f64], n: usize, dm: Dm, simplex: &[usize]) -> Result<Self, AttemptError> {
        let d = dm.get();
        let mut interior = vec![0.0; d];
        for &s in simplex {
            for k in 0..d {
                interior[k] += z[s * d + k] / simplex.len() as f64;
            }
        }
        // The hull's facets (about 4 per point on the 5-D training sets) and a cone's worth.
        let cap = 8 * n;
        let mut qh = Qh {
            z,
            dm,
            interior,
            verts: Vec::with_capacity(cap * d),
            neigh: Vec::with_capacity(cap * d),
            normal: Vec::with_capacity(cap * d),
            offset: Vec::with_capacity(cap),
            alive: Vec::with_capacity(cap),
            seq: Vec::with_capacity(cap),
            created: 0,
            free: Vec::new(),
            outside: Vec::with_capacity(cap),
            furthest: Vec::with_capacity(cap),
            visible_mark: Vec::with_capacity(cap),
            horizon_mark: Vec::with_capacity(cap),
            apex_dist: Vec::with_capacity(cap),
            mix: (0..n as u64).map(splitmix).collect(),
            epoch: 0,
            q: Vec::with_capacity(d * d),
            scratch: vec![0.0; d],
        };
        // Facet i omits simplex vertex i; its neighbour across the ridge without vertex j is facet j.
        let mut ids = Vec::with_capacity(d + 1);
        for i in 0..=d {
            let mut vs: Vec<u32> = (0..=d)
                .filter(|&j| j != i)
                .map(|j| simplex[j] as u32)
                .collect();
            vs.sort_unstable();
            ids.push(qh.add_facet(&vs, None)?);
        }
        for i in 0..=d {
            for k in 0..d {
                let v = qh.verts[ids[i] * d + k] as usize;
                let j = simplex
                    .iter()
                    .position(|&s| s == v)
                    .ok_or(AttemptError::InitialSimplex)?;
                qh.neigh[ids[i] * d + k] = ids[j] as u32;
            }
        }
        let mut in_simplex = vec![false; n];
        for &s in simplex {
            in_simplex[s] = true;
        }
        let (mut normals_t, mut offsets, mut dist) = (Vec::new(), Vec::new(), Vec::new());
        qh.gather(&ids, &mut normals_t, &mut offsets);
        for (p, _) in in_simplex.iter().enumerate().filter(|(_, s)| !**s) {
            qh.assign(p as u32, &ids, &normals_t, &offsets, &mut dist);
        }
        Ok(qh)
    }

    fn dist(&self, f: usize, p: u32) -> f64 {
        let d = self.dm.get();
        dot(
            &self.normal[f * d..(f + 1) * d],
            &self.z[p as usize * d..(p as usize + 1) * d],
        ) - self.offset[f]
    }

    /// Appends a facet with the sorted vertices `vs`, normal oriented away from the interior point.
    fn add_facet(
        &mut self,
        vs: &[u32],
        pencil: Option<(usize, usize, u32)>,
    ) -> Result<usize, AttemptError> {
        let d = self.dm.get();
        let mut nrm = std::mem::take(&mut self.scratch);
        let mut b = f64::NAN;
        if let Some((v, h, p)) = pencil {
            // The facet's hyperplane contains the ridge shared by the visible facet v and the
            // horizon facet h, so it is in their pencil: s_v·(a_h, b_h) − s_h·(a_v, b_v), with
            // s = the apex's distances, vanishes at the apex and is outward (s_v > 0 ≥ s_h).
            debug_assert_eq!(self.apex_dist[v].to_bits(), self.dist(v, p).to_bits());
            debug_assert_eq!(self.apex_dist[h].to_bits(), self.dist(h, p).to_bits());
            let (sv, sh) = (self.apex_dist[v], self.apex_dist[h]);
            let (nh, nv) = (
                &self.normal[h * d..(h + 1) * d],
                &self.normal[v * d..(v + 1) * d],
            );
            for ((a, x), y) in nrm.iter_mut().zip(nh).zip(nv) {
                *a = sv * x - sh * y;
            }
            let len = dot(&nrm, &nrm).sqrt();
            if len > 1e-3 * (sv - sh) && len.is_finite() {
                nrm.iter_mut().for_each(|a| *a /= len);
                let off = (sv * self.offset[h] - sh * self.offset[v]) / len;
                // Accept it when it passes through every vertex to round-off (errors would
                // otherwise accumulate over generations); else eliminate afresh.
                let ok = vs.iter().all(|&u| {
                    (dot(&nrm, &self.z[u as usize * d..(u as usize + 1) * d]) - off).abs()
                        <= PENCIL_TOL
                });
                if ok {
                    b = off;
                }
            }
        }
        if b.is_nan() {
            let (off, width) = hyperplane(self.z, self.dm, vs, &mut nrm, &mut self.q);
            if width == 0.0 {
                self.scratch = nrm;
                return Err(AttemptError::DegenerateFacet(vs.to_vec()));
            }
            b = off;
        }
        if dot(&nrm, &self.interior) - b > 0.0 {
            nrm.iter_mut().for_each(|a| *a = -*a);
            b = -b;
        }
        let seq = self.created;
        self.created += 1;
        let id = if let Some(id) = self.free.pop() {
            // A deleted facet's slot: its outside list was emptied, its marks are of past rounds.
            let id = id as usize;
            self.verts[id * d..(id + 1) * d].copy_from_slice(vs);
            self.neigh[id * d..(id + 1) * d].fill(NONE);
            self.normal[id * d..(id + 1) * d].copy_from_slice(&nrm);
            self.offset[id] = b;
            self.alive[id] = true;
            self.seq[id] = seq;
            self.furthest[id] = (NONE, 0.0);
            id
        } else {
            self.verts.extend_from_slice(vs);
            self.neigh.extend(std::iter::repeat_n(NONE, d));
            self.normal.extend_from_slice(&nrm);
            self.offset.push(b);
            self.alive.push(true);
            self.seq.push(seq);
            self.outside.push(Vec::new());
            self.furthest.push((NONE, 0.0));
            self.visible_mark.push(0);
            self.horizon_mark.push(0);
            self.apex_dist.push(0.0);
            self.alive.len() - 1
        };
        self.scratch = nrm;
        Ok(id)
    }

    /// Puts `p` in the outside set of the candidate facet it is farthest above (if any; of equal
    /// distances the first). `normals_t` (blocks of [`LANES`] candidates, each `d` rows of their
    /// k-th normal components) and `offsets` are the candidates' hyperplanes, padded with
    /// never-chosen ones (see [`Qh::gather`]); `dist` is scratch.
    fn assign(
        &mut self,
        p: u32,
        candidates: &[usize],
        normals_t: &[f64],
        offsets: &[f64],
        dist: &mut Vec<f64>,
    ) {
        let d = self.dm.get();
        let m = offsets.len();
        let zp = &self.z[p as usize * d..(p as usize + 1) * d];
        // dist_j = ((n_j0·z0 + n_j1·z1) + …) − b_j (the operations of `dot`), LANES facets at a
        // time in registers; the largest without a branch per facet.
        dist.clear();
        dist.resize(m, 0.0);
        let mut top = [f64::NEG_INFINITY; LANES];
        for ((out, b), block) in dist
            .chunks_exact_mut(LANES)
            .zip(offsets.chunks_exact(LANES))
            .zip(normals_t.chunks_exact(d * LANES))
        {
            let mut acc = [0.0; LANES];
            for l in 0..LANES {
                acc[l] = block[l] * zp[0];
            }
            for (k, &zk) in zp.iter().enumerate().skip(1) {
                let row = &block[k * LANES..(k + 1) * LANES];
                for l in 0..LANES {
                    acc[l] += row[l] * zk;
                }
            }
            for l in 0..LANES {
                let v = acc[l] - b[l];
                out[l] = v;
                top[l] = top[l].max(v);
            }
        }
        let max = top.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
        if max > VISIBLE_EPS {
            let Some(j) = dist.iter().position(|&v| v == max) else {
                return;
            };
            let f = candidates[j];
            self.outside[f].push(p);
            if self.furthest[f].0 == NONE || max > self.furthest[f].1 {
                self.furthest[f] = (p, max);
            }
        }
    }

    /// The candidates' normals coordinate-major and their offsets, for [`Qh::assign`].
    /// Padded to a multiple of [`LANES`] with zero normals and infinite offsets (distance −∞).
    fn gather(&self, candidates: &[usize], normals_t: &mut Vec<f64>, offsets: &mut Vec<f64>) {
        let d = self.dm.get();
        normals_t.clear();
        offsets.clear();
        for block in candidates.chunks(LANES) {
            for k in 0..d {
                normals_t.extend(block.iter().map(|&f| self.normal[f * d + k]));
                normals_t.extend(std::iter::repeat_n(0.0, LANES - block.len()));
            }
            offsets.extend(block.iter().map(|&f| self.offset[f]));
            offsets.extend(std::iter::repeat_n(f64::INFINITY, LANES - block.len()));
        }
    }

    fn run(&mut self) -> Result<(), AttemptError> {
        let d = self.dm.get();
        // Facets with outside points, with their `seq` (a slot reused since is another facet).
        let mut pending: Vec<(usize, u32)> = (0..self.alive.len())
            .filter(|&f| !self.outside[f].is_empty())
            .map(|f| (f, self.seq[f]))
            .collect();
        let mut visible = Vec::new();
        let mut horizon: Vec<(usize, usize)> = Vec::new();
        let mut new_facets = Vec::new();
        let mut hashes: Vec<u64> = Vec::new();
        let mut entries: Vec<(u32, u32)> = Vec::new();
        let mut table: Vec<u32> = Vec::new();
        let mut vs_buf = [0u32; MAX_DIM];
        let mut apex_slot: Vec<usize> = Vec::new();
        let mut orphans: Vec<u32> = Vec::new();
        let (mut cone_n, mut cone_b, mut dist) = (Vec::new(), Vec::new(), Vec::new());
        while let Some((start, seq)) = pending.pop() {
            if !self.alive[start] || self.seq[start] != seq || self.outside[start].is_empty() {
                continue;
            }
            let p = self.furthest[start].0;
            self.epoch += 1;
            let epoch = self.epoch;
            // Visible set (breadth-first from `start`) and its horizon ridges.
            visible.clear();
            horizon.clear();
            visible.push(start);
            self.visible_mark[start] = epoch;
            self.apex_dist[start] = self.dist(start, p);
            let mut i = 0;
            while i < visible.len() {
                let v = visible[i];
                i += 1;
                for k in 0..d {
                    let nb = self.neigh[v * d + k] as usize;
                    if self.visible_mark[nb] == epoch {
                        continue;
                    }
                    let seen = self.horizon_mark[nb] == epoch;
                    if !seen && {
                        let dist = self.dist(nb, p);
                        self.apex_dist[nb] = dist;
                        dist > VISIBLE_EPS
                    } {
                        self.visible_mark[nb] = epoch;
                        visible.push(nb);
                    } else {
                        self.horizon_mark[nb] = epoch;
                        horizon.push((v, k));
                    }
                }
            }
            // The cone from p over the horizon.
            new_facets.clear();
            apex_slot.clear();
            for &(v, k) in &horizon {
                // The ridge (v's vertices but the k-th) with p inserted in order, without branches
                // on the data (they would be mispredicted): p goes after the `at` ridge vertices
                // below it.
                let fv = &self.verts[v * d..(v + 1) * d];
                let at = (0..d)
                    .map(|i| usize::from((i != k) & (fv[i] < p)))
                    .sum::<usize>();
                let ridge = |i: usize| fv[i + usize::from(i >= k)];
                let vs = &mut vs_buf[..d];
                for (i, slot) in vs.iter_mut().enumerate() {
                    let below = ridge(i.min(d - 2));
                    let above = ridge(i.saturating_sub(1));
                    *slot = if i < at {
                        below
                    } else if i == at {
                        p
                    } else {
                        above
                    };
                }
                let nb = self.neigh[v * d + k] as usize;
                let f = self.add_facet(vs, Some((v, nb, p)))?;
                self.neigh[f * d + at] = nb as u32;
                // The slot of nb pointing back to v (exactly one).
                let back = (0..d).rev().fold(d, |b, s| {
                    if self.neigh[nb * d + s] as usize == v {
                        s
                    } else {
                        b
                    }
                });
                if back == d {
                    return Err(AttemptError::HorizonFacet);
                }
                self.neigh[nb * d + back] = f as u32;
                new_facets.push(f);
                apex_slot.push(at);
            }
            // Link the new facets to each other across the ridges through p. A ridge's key is its
            // vertices other than p; its hash is the sum of the vertices' hashes (the facet's sum
            // minus the two left out), equal keys are then compared vertex by vertex.
            let ridges = new_facets.len() * (d - 1);
            if !ridges.is_multiple_of(2) {
                return Err(AttemptError::OddConeRidges);
            }
            entries.clear();
            hashes.clear();
            let cap = (2 * ridges).next_power_of_two().max(4);
            let shift = 64 - cap.trailing_zeros();
            table.clear();
            table.resize(cap, NONE);
            let mix_p = self.mix[p as usize];
            let mut paired = 0;
            for (&f, &at) in new_facets.iter().zip(&apex_slot) {
                let fv = &self.verts[f * d..(f + 1) * d];
                let sum = fv
                    .iter()
                    .fold(0u64, |h, &u| h.wrapping_add(self.mix[u as usize]));
                for i in 0..d - 1 {
                    // The slots other than the apex's.
                    let k = i + usize::from(i >= at);
                    let h = sum
                        .wrapping_sub(self.mix[fv[k] as usize])
                        .wrapping_sub(mix_p);
                    let e = entries.len() as u32;
                    entries.push((f as u32, k as u32));
                    hashes.push(h);
                    let mut slot = (h >> shift) as usize;
                    loop {
                        let t = table[slot];
                        if t == NONE {
                            table[slot] = e;
                            break;
                        }
                        let other = t & !PAIRED;
                        let (fo, ko) = entries[other as usize];
                        let (fo, ko) = (fo as usize, ko as usize);
                        // Both facets hold p: the ridges are equal when the facets' sorted vertices
                        // without the left-out one are.
                        let same = hashes[other as usize] == h && {
                            let ov = &self.verts[fo * d..(fo + 1) * d];
                            (0..d - 1).fold(0u32, |acc, i| {
                                acc | (fv[i + usize::from(i >= k)] ^ ov[i + usize::from(i >= ko)])
                            }) == 0
                        };
                        if same {
                            if t & PAIRED != 0 {
                                return Err(AttemptError::RidgeSharedByMore);
                            }
                            table[slot] = t | PAIRED;
                            self.neigh[fo * d + ko] = f as u32;
                            self.neigh[f * d + k] = fo as u32;
                            paired += 2;
                            break;
                        }
                        slot = (slot + 1) & (cap - 1);
                    }
                }
            }
            if paired != entries.len() {
                return Err(AttemptError::RidgeUnpaired);
            }
            // Reassign the outside points of the visible facets.
            orphans.clear();
            for &v in &visible {
                self.alive[v] = false;
                orphans.append(&mut self.outside[v]);
            }
            self.gather(&new_facets, &mut cone_n, &mut cone_b);
            for &q in &orphans {
                if q != p {
                    self.assign(q, &new_facets, &cone_n, &cone_b, &mut dist);
                }
            }
            for &f in &new_facets {
                if !self.outside[f].is_empty() {
                    pending.push((f, self.seq[f]));
                }
            }
            // The visible facets' slots are free for the next cone (in reverse, so that the
            // first visible slot is reused first).
            self.free.extend(visible.iter().rev().map(|&v| v as u32));
        }
        Ok(())
    }
}

type Refit = (Vec<f64>, Vec<f64>, Vec<usize>);

/// Step 3–5 of the module docs on the unperturbed normalised points `y`.
fn refit<Dm: Dim>(
    y: &[f64],
    n: usize,
    dm: Dm,
    simplex: &[usize],
    raw: &RawFacets,
    joggle: f64,
) -> Result<Refit, AttemptError> {
    let d = dm.get();
    let mut interior = vec![0.0; d];
    for &s in simplex {
        for k in 0..d {
            interior[k] += y[s * d + k] / simplex.len() as f64;
        }
    }
    // Hyperplanes of the unperturbed vertices, oriented outward; degenerate ones dropped.
    let mut q = Vec::with_capacity(d * d);
    let mut cand_n: Vec<f64> = Vec::new();
    let mut cand_b: Vec<f64> = Vec::new();
    let mut cand_w: Vec<f64> = Vec::new();
    let mut nrm = vec![0.0; d];
    for vs in raw.verts.chunks_exact(d) {
        let (mut b, width) = hyperplane(y, dm, vs, &mut nrm, &mut q);
        if width < MIN_WIDTH {
            continue;
        }
        if dot(&nrm, &interior) - b > 0.0 {
            nrm.iter_mut().for_each(|a| *a = -*a);
            b = -b;
        }
        cand_n.extend_from_slice(&nrm);
        cand_b.push(b);
        cand_w.push(width);
    }
    // The points to check: all of them, or (when the joggle is small enough for the bound in the
    // module docs) only the joggled hull's vertices, with half the tolerance.
    let (check, tol): (Vec<usize>, f64) = if 2.0 * (d as f64).sqrt() * joggle <= 0.25 * FACET_TOL {
        let mut is_vertex = vec![false; n];
        raw.verts.iter().for_each(|&v| is_vertex[v as usize] = true);
        ((0..n).filter(|&i| is_vertex[i]).collect(), 0.5 * FACET_TOL)
    } else {
        ((0..n).collect(), FACET_TOL)
    };
    // The points in blocks of LANES, each block `d` rows of LANES coordinates (padding NaN: its
    // slack is never the largest nor near).
    let nc = check.len();
    let mut cols = vec![f64::NAN; nc.div_ceil(LANES) * d * LANES];
    for (c, &i) in check.iter().enumerate() {
        let (block, lane) = (c / LANES, c % LANES);
        for k in 0..d {
            cols[(block * d + k) * LANES + lane] = y[i * d + k];
        }
    }
    let mc = cand_b.len();
    let mut worst = vec![f64::NEG_INFINITY; mc];
    let mut near: Vec<(u32, u32)> = Vec::new();
    let mut slack = vec![0.0; cols.len() / d];
    let mut hits = vec![0u32; nc];
    for f in 0..mc {
        let b = cand_b[f];
        let nf = &cand_n[f * d..(f + 1) * d];
        // slack = ((−b + n_0·x_0) + n_1·x_1) + …, LANES points at a time in registers, and the
        // largest.
        let mut top = [f64::NEG_INFINITY; LANES];
        for (out, block) in slack
            .chunks_exact_mut(LANES)
            .zip(cols.chunks_exact(d * LANES))
        {
            let mut s = [-b; LANES];
            for (k, &c) in nf.iter().enumerate() {
                let row = &block[k * LANES..(k + 1) * LANES];
                for l in 0..LANES {
                    s[l] += c * row[l];
                }
            }
            for l in 0..LANES {
                top[l] = top[l].max(s[l]);
                out[l] = s[l];
            }
        }
        worst[f] = top.iter().fold(f64::NEG_INFINITY, |a, &v| a.max(v));
        // The points on the facet: written unconditionally and counted (a branch would be
        // mispredicted at each of them).
        let mut on = 0;
        for (&s, &i) in slack.iter().zip(&check) {
            hits[on] = i as u32;
            on += usize::from(s >= -FACET_TOL);
        }
        near.extend(hits[..on].iter().map(|&i| (f as u32, i)));
    }
    let mut normals: Vec<f64> = Vec::new();
    let mut offsets: Vec<f64> = Vec::new();
    let mut widths: Vec<f64> = Vec::new();
    let mut support: Vec<u32> = Vec::new();
    let mut support_end: Vec<usize> = Vec::new();
    let mut cursor = 0;
    for f in 0..mc {
        let start = cursor;
        while cursor < near.len() && near[cursor].0 as usize == f {
            cursor += 1;
        }
        if worst[f] > tol {
            if cand_w[f] >= SLIVER_WIDTH {
                return Err(AttemptError::PointOutside {
                    violation: worst[f],
                    width: cand_w[f],
                });
            }
            continue;
        }
        normals.extend_from_slice(&cand_n[f * d..(f + 1) * d]);
        offsets.push(cand_b[f]);
        widths.push(cand_w[f]);
        support.extend(near[start..cursor].iter().map(|&(_, i)| i));
        support_end.push(support.len());
    }
    let m = offsets.len();
    if m <= d {
        return Err(AttemptError::TooFewFacets(m));
    }
    // Merge facets with the same hyperplane (union-find over a sweep sorted by the first normal
    // component).
    let mut parent: Vec<usize> = (0..m).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut by_n0: Vec<usize> = (0..m).collect();
    by_n0.sort_unstable_by(|&a, &b| normals[a * d].total_cmp(&normals[b * d]));
    for (ii, &a) in by_n0.iter().enumerate() {
        for &b in &by_n0[ii + 1..] {
            if normals[b * d] - normals[a * d] > NORMAL_MERGE {
                break;
            }
            let same = (0..d)
                .all(|k| (normals[a * d + k] - normals[b * d + k]).abs() <= NORMAL_MERGE)
                && (offsets[a] - offsets[b]).abs() <= FACET_TOL;
            if same {
                let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
                if ra != rb {
                    parent[ra.max(rb)] = ra.min(rb);
                }
            }
        }
    }
    // One facet per group: the widest member's hyperplane; groups in order of their first member.
    let mut best: Vec<usize> = (0..m).collect();
    for f in 0..m {
        let r = root(&mut parent, f);
        if widths[f] > widths[best[r]] {
            best[r] = f;
        }
    }
    let mut out_n = Vec::new();
    let mut out_b = Vec::new();
    let mut group_of = vec![usize::MAX; m];
    for f in 0..m {
        let r = root(&mut parent, f);
        if group_of[r] == usize::MAX {
            group_of[r] = out_b.len();
            let w = best[r];
            out_n.extend_from_slice(&normals[w * d..(w + 1) * d]);
            out_b.push(offsets[w]);
        }
    }
    // Vertices: points whose facets (unique hyperplanes) have normals of full rank.
    let mut facets_at: Vec<Vec<usize>> = vec![Vec::new(); n];
    for f in 0..m {
        let g = group_of[root(&mut parent, f)];
        let from = if f == 0 { 0 } else { support_end[f - 1] };
        for &i in &support[from..support_end[f]] {
            let list = &mut facets_at[i as usize];
            if !list.contains(&g) {
                list.push(g);
            }
        }
    }
    let mut vertices: Vec<usize> = Vec::new();
    for (i, gs) in facets_at.iter().enumerate() {
        if gs.len() < d {
            continue;
        }
        q.clear();
        for &g in gs {
            nrm.copy_from_slice(&out_n[g * d..(g + 1) * d]);
            orthogonalise(&mut nrm, &q);
            let len = dot(&nrm, &nrm).sqrt();
            if len > VERTEX_RANK_TOL {
                q.extend(nrm.iter().map(|v| v / len));
                if q.len() == d * d {
                    break;
                }
            }
        }
        if q.len() < d * d {
            continue;
        }
        // Of coincident points the first (joggling may have made a later copy the vertex).
        let p = &y[i * d..(i + 1) * d];
        let first = (0..n)
            .find(|&j| {
                y[j * d..(j + 1) * d]
                    .iter()
                    .zip(p)
                    .all(|(a, b)| (a - b).abs() <= FACET_TOL)
            })
            .unwrap_or(i);
        vertices.push(first);
    }
    vertices.sort_unstable();
    vertices.dedup();
    Ok((out_n, out_b, vertices))
}
