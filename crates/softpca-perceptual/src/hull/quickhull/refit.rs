//! Steps 3–5 of the module docs: the joggled facets refitted on the unperturbed points, slivers
//! dropped, coplanar facets merged, vertices found.

use super::error::AttemptError;
use super::geometry::{Dim, LANES, dot, hyperplane, orthogonalise};
use super::graph::RawFacets;
use super::tolerances::{FACET_TOL, MIN_WIDTH, NORMAL_MERGE, SLIVER_WIDTH, VERTEX_RANK_TOL};

pub(super) type Refit = (Vec<f64>, Vec<f64>, Vec<usize>);

/// Step 3–5 of the module docs on the unperturbed normalised points `y`.
pub(super) fn refit<Dm: Dim>(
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
