//! Step 2 of the module docs: Quickhull's facet graph on the joggled points.

use super::error::AttemptError;
use super::geometry::{Dim, LANES, dot, hyperplane};
use super::tolerances::{MAX_DIM, PENCIL_TOL, VISIBLE_EPS};

/// The joggled hull's facets as vertex tuples (sorted, `d` each).
pub(super) struct RawFacets {
    pub(super) verts: Vec<u32>,
}

pub(super) const NONE: u32 = u32::MAX;

/// SplitMix64's output function: a well-mixed 64-bit hash of `i`.
pub(super) fn splitmix(i: u64) -> u64 {
    let mut x = i.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Flag on a hash-table slot whose ridge has found its second facet.
pub(super) const PAIRED: u32 = 1 << 31;

/// Quickhull on the joggled points `z` from the given initial simplex. Errors (a message) when the
/// facet structure comes out inconsistent.
pub(super) fn quickhull<Dm: Dim>(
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
pub(super) struct Qh<'a, Dm: Dim> {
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

    /// Add the furthest outside point of each facet that has any, until none has: its visible
    /// facets and their horizon, the cone from the point over the horizon, the cone's facets
    /// linked to each other, the visible facets' outside points reassigned to the cone.
    fn run(&mut self) -> Result<(), AttemptError> {
        // Facets with outside points, with their `seq` (a slot reused since is another facet).
        let mut pending: Vec<(usize, u32)> = (0..self.alive.len())
            .filter(|&f| !self.outside[f].is_empty())
            .map(|f| (f, self.seq[f]))
            .collect();
        let mut cone = ConeScratch::default();
        while let Some((start, seq)) = pending.pop() {
            if !self.alive[start] || self.seq[start] != seq || self.outside[start].is_empty() {
                continue;
            }
            let p = self.furthest[start].0;
            self.visible_from(start, p, &mut cone);
            self.build_cone(p, &mut cone)?;
            self.link_cone(p, &mut cone)?;
            self.reassign_outside(p, &mut cone);
            for &f in &cone.new_facets {
                if !self.outside[f].is_empty() {
                    pending.push((f, self.seq[f]));
                }
            }
            // The visible facets' slots are free for the next cone (in reverse, so that the
            // first visible slot is reused first).
            self.free
                .extend(cone.visible.iter().rev().map(|&v| v as u32));
        }
        Ok(())
    }

    /// The facets `p` sees (breadth-first from `start`) and their horizon ridges (a visible
    /// facet and the slot of its neighbour that `p` does not see).
    fn visible_from(&mut self, start: usize, p: u32, cone: &mut ConeScratch) {
        let d = self.dm.get();
        self.epoch += 1;
        let epoch = self.epoch;
        let (visible, horizon) = (&mut cone.visible, &mut cone.horizon);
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
    }

    /// The cone from `p` over the horizon: one new facet per horizon ridge, linked to the facet
    /// across the ridge.
    fn build_cone(&mut self, p: u32, cone: &mut ConeScratch) -> Result<(), AttemptError> {
        let d = self.dm.get();
        cone.new_facets.clear();
        cone.apex_slot.clear();
        for &(v, k) in &cone.horizon {
            // The ridge (v's vertices but the k-th) with p inserted in order, without branches
            // on the data (they would be mispredicted): p goes after the `at` ridge vertices
            // below it.
            let fv = &self.verts[v * d..(v + 1) * d];
            let at = (0..d)
                .map(|i| usize::from((i != k) & (fv[i] < p)))
                .sum::<usize>();
            let ridge = |i: usize| fv[i + usize::from(i >= k)];
            let vs = &mut cone.vs_buf[..d];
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
            cone.new_facets.push(f);
            cone.apex_slot.push(at);
        }
        Ok(())
    }

    /// Link the new facets to each other across the ridges through `p`. A ridge's key is its
    /// vertices other than `p`; its hash is the sum of the vertices' hashes (the facet's sum
    /// minus the two left out), equal keys are then compared vertex by vertex.
    fn link_cone(&mut self, p: u32, cone: &mut ConeScratch) -> Result<(), AttemptError> {
        let d = self.dm.get();
        let ridges = cone.new_facets.len() * (d - 1);
        if !ridges.is_multiple_of(2) {
            return Err(AttemptError::OddConeRidges);
        }
        let (entries, hashes, table) = (&mut cone.entries, &mut cone.hashes, &mut cone.table);
        entries.clear();
        hashes.clear();
        let cap = (2 * ridges).next_power_of_two().max(4);
        let shift = 64 - cap.trailing_zeros();
        table.clear();
        table.resize(cap, NONE);
        let mix_p = self.mix[p as usize];
        let mut paired = 0;
        for (&f, &at) in cone.new_facets.iter().zip(&cone.apex_slot) {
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
        Ok(())
    }

    /// The visible facets die; their outside points (but `p`) go to the cone's facets.
    fn reassign_outside(&mut self, p: u32, cone: &mut ConeScratch) {
        cone.orphans.clear();
        for &v in &cone.visible {
            self.alive[v] = false;
            cone.orphans.append(&mut self.outside[v]);
        }
        self.gather(&cone.new_facets, &mut cone.cone_n, &mut cone.cone_b);
        for &q in &cone.orphans {
            if q != p {
                self.assign(
                    q,
                    &cone.new_facets,
                    &cone.cone_n,
                    &cone.cone_b,
                    &mut cone.dist,
                );
            }
        }
    }
}

/// The buffers one cone of [`Qh::run`] works in, kept across cones.
#[derive(Default)]
struct ConeScratch {
    visible: Vec<usize>,
    horizon: Vec<(usize, usize)>,
    new_facets: Vec<usize>,
    apex_slot: Vec<usize>,
    vs_buf: [u32; MAX_DIM],
    hashes: Vec<u64>,
    entries: Vec<(u32, u32)>,
    table: Vec<u32>,
    orphans: Vec<u32>,
    cone_n: Vec<f64>,
    cone_b: Vec<f64>,
    dist: Vec<f64>,
}
