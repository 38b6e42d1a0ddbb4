//! Steps 3–5 of the module docs: the joggled facets refitted on the unperturbed points, slivers
//! dropped, coplanar facets merged, vertices found.

// The per-facet arrays are read side by side by index.
#![allow(clippy::needless_range_loop)]

use super::error::AttemptError;
use super::geometry::{Dim, LANES, dot, hyperplane, orthogonalise};
use super::graph::RawFacets;
use super::tolerances::{FACET_TOL, MIN_WIDTH, NORMAL_MERGE, SLIVER_WIDTH, VERTEX_RANK_TOL};

pub(super) type Refit = (Vec<f64>, Vec<f64>, Vec<usize>);

/// Step 3–5 of the module docs on the unperturbed normalised points `y`: the joggled facets'
/// hyperplanes refitted, checked against the points (slivers dropped, a wide facet with a point
/// outside fails the attempt), coplanar ones merged, the vertices found.
pub(super) fn refit<Dm: Dim>(
    y: &[f64],
    n: usize,
    dm: Dm,
    simplex: &[usize],
    raw: &RawFacets,
    joggle: f64,
) -> Result<Refit, AttemptError> {
    let d = dm.get();
    let cand = candidates(y, dm, simplex, raw);
    let (check, tol) = points_to_check(raw, n, d, joggle);
    let (worst, near) = slacks(y, d, &check, &cand);
    let kept = keep_facets(&cand, &worst, &near, tol, d)?;
    let (out_n, out_b, group_of) = merge_coplanar(&kept, d);
    let vertices = vertices(y, n, d, &kept, &out_n, &group_of);
    Ok((out_n, out_b, vertices))
}

/// Candidate facets: the hyperplanes of the joggled facets' vertices on the unperturbed
/// points, oriented outward (away from the simplex's centroid), degenerate ones dropped.
struct Candidates {
    /// `m × d` normals.
    normals: Vec<f64>,
    offsets: Vec<f64>,
    /// Each hyperplane's width (how well its vertices span it).
    widths: Vec<f64>,
}

fn candidates<Dm: Dim>(y: &[f64], dm: Dm, simplex: &[usize], raw: &RawFacets) -> Candidates {
    let d = dm.get();
    let mut interior = vec![0.0; d];
    for &s in simplex {
        for k in 0..d {
            interior[k] += y[s * d + k] / simplex.len() as f64;
        }
    }
    let mut q = Vec::with_capacity(d * d);
    let mut cand = Candidates {
        normals: Vec::new(),
        offsets: Vec::new(),
        widths: Vec::new(),
    };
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
        cand.normals.extend_from_slice(&nrm);
        cand.offsets.push(b);
        cand.widths.push(width);
    }
    cand
}

/// The points to check: all of them, or (when the joggle is small enough for the bound in the
/// module docs) only the joggled hull's vertices, with half the tolerance.
fn points_to_check(raw: &RawFacets, n: usize, d: usize, joggle: f64) -> (Vec<usize>, f64) {
    if 2.0 * (d as f64).sqrt() * joggle <= 0.25 * FACET_TOL {
        let mut is_vertex = vec![false; n];
        raw.verts.iter().for_each(|&v| is_vertex[v as usize] = true);
        ((0..n).filter(|&i| is_vertex[i]).collect(), 0.5 * FACET_TOL)
    } else {
        ((0..n).collect(), FACET_TOL)
    }
}

/// Per candidate, the largest slack of the checked points, and every (candidate, point) pair
/// with the point on the facet (slack ≥ −FACET_TOL), in candidate order.
fn slacks(y: &[f64], d: usize, check: &[usize], cand: &Candidates) -> (Vec<f64>, Vec<(u32, u32)>) {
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
    let mc = cand.offsets.len();
    let mut worst = vec![f64::NEG_INFINITY; mc];
    let mut near: Vec<(u32, u32)> = Vec::new();
    let mut slack = vec![0.0; cols.len() / d];
    let mut hits = vec![0u32; nc];
    for f in 0..mc {
        let b = cand.offsets[f];
        let nf = &cand.normals[f * d..(f + 1) * d];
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
        for (&s, &i) in slack.iter().zip(check) {
            hits[on] = i as u32;
            on += usize::from(s >= -FACET_TOL);
        }
        near.extend(hits[..on].iter().map(|&i| (f as u32, i)));
    }
    (worst, near)
}

/// The candidates every checked point satisfies within `tol`, with the points on each
/// (`support[support_end[f − 1]..support_end[f]]`).
struct Kept {
    normals: Vec<f64>,
    offsets: Vec<f64>,
    widths: Vec<f64>,
    support: Vec<u32>,
    support_end: Vec<usize>,
}

/// Keep the candidates no point lies outside of; a sliver with a point outside is dropped, a
/// wide facet with one fails the attempt. Fewer than `d + 1` facets fail it too.
fn keep_facets(
    cand: &Candidates,
    worst: &[f64],
    near: &[(u32, u32)],
    tol: f64,
    d: usize,
) -> Result<Kept, AttemptError> {
    let mut kept = Kept {
        normals: Vec::new(),
        offsets: Vec::new(),
        widths: Vec::new(),
        support: Vec::new(),
        support_end: Vec::new(),
    };
    let mut cursor = 0;
    for f in 0..cand.offsets.len() {
        let start = cursor;
        while cursor < near.len() && near[cursor].0 as usize == f {
            cursor += 1;
        }
        if worst[f] > tol {
            if cand.widths[f] >= SLIVER_WIDTH {
                return Err(AttemptError::PointOutside {
                    violation: worst[f],
                    width: cand.widths[f],
                });
            }
            continue;
        }
        kept.normals
            .extend_from_slice(&cand.normals[f * d..(f + 1) * d]);
        kept.offsets.push(cand.offsets[f]);
        kept.widths.push(cand.widths[f]);
        kept.support
            .extend(near[start..cursor].iter().map(|&(_, i)| i));
        kept.support_end.push(kept.support.len());
    }
    let m = kept.offsets.len();
    if m <= d {
        return Err(AttemptError::TooFewFacets(m));
    }
    Ok(kept)
}

fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Merge facets with the same hyperplane (union-find over a sweep sorted by the first normal
/// component); one facet per group, the widest member's hyperplane, groups in order of their
/// first member. Returns the merged normals and offsets and each kept facet's group.
fn merge_coplanar(kept: &Kept, d: usize) -> (Vec<f64>, Vec<f64>, Vec<usize>) {
    let (normals, offsets, widths) = (&kept.normals, &kept.offsets, &kept.widths);
    let m = offsets.len();
    let mut parent: Vec<usize> = (0..m).collect();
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
    let mut best: Vec<usize> = (0..m).collect();
    for f in 0..m {
        let r = root(&mut parent, f);
        if widths[f] > widths[best[r]] {
            best[r] = f;
        }
    }
    let mut out_n = Vec::new();
    let mut out_b = Vec::new();
    let mut group_of_root = vec![usize::MAX; m];
    for f in 0..m {
        let r = root(&mut parent, f);
        if group_of_root[r] == usize::MAX {
            group_of_root[r] = out_b.len();
            let w = best[r];
            out_n.extend_from_slice(&normals[w * d..(w + 1) * d]);
            out_b.push(offsets[w]);
        }
    }
    let group_of = (0..m)
        .map(|f| group_of_root[root(&mut parent, f)])
        .collect();
    (out_n, out_b, group_of)
}

/// The vertices: points whose facets (unique hyperplanes) have normals of full rank; of
/// coincident points the first (joggling may have made a later copy the vertex). Ascending.
fn vertices(
    y: &[f64],
    n: usize,
    d: usize,
    kept: &Kept,
    out_n: &[f64],
    group_of: &[usize],
) -> Vec<usize> {
    let (support, support_end) = (&kept.support, &kept.support_end);
    let mut facets_at: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (f, &g) in group_of.iter().enumerate() {
        let from = if f == 0 { 0 } else { support_end[f - 1] };
        for &i in &support[from..support_end[f]] {
            let list = &mut facets_at[i as usize];
            if !list.contains(&g) {
                list.push(g);
            }
        }
    }
    let mut q = Vec::with_capacity(d * d);
    let mut nrm = vec![0.0; d];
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
    vertices
}
