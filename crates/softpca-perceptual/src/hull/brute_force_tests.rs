//! The Quickhull against brute-force enumeration of supporting hyperplanes on small random point
//! sets in 2–6 dimensions, including degenerate ones (duplicates, points on facets, near-coplanar
//! points), and lower-dimensional sets (a typed error).
//!
//! The reference is independent of the implementation: for every d-subset of the points, the
//! hyperplane through it comes from cofactor determinants (Gaussian elimination), and it is a
//! facet when every point lies on one side within a tolerance.

use super::{ConvexHull, HullError};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256Plus;

/// Determinant of a k×k row-major matrix (Gaussian elimination, partial pivoting).
fn det(mut a: Vec<f64>, k: usize) -> f64 {
    let mut det = 1.0;
    for c in 0..k {
        let piv = (c..k)
            .max_by(|&i, &j| a[i * k + c].abs().total_cmp(&a[j * k + c].abs()))
            .unwrap();
        if a[piv * k + c] == 0.0 {
            return 0.0;
        }
        if piv != c {
            for j in 0..k {
                a.swap(c * k + j, piv * k + j);
            }
            det = -det;
        }
        det *= a[c * k + c];
        for i in c + 1..k {
            let f = a[i * k + c] / a[c * k + c];
            for j in c..k {
                a[i * k + j] -= f * a[c * k + j];
            }
        }
    }
    det
}

/// A facet hyperplane `n·x ≤ b` with unit `n`.
#[derive(Clone, Debug)]
struct Plane {
    n: Vec<f64>,
    b: f64,
}

/// All supporting hyperplanes through d affinely independent points (generalised cross product
/// of the edge vectors; subsets whose normal is shorter than `rel_vol` times the scale^(d−1)
/// count as dependent), deduplicated.
fn brute_force_facets(pts: &[Vec<f64>], tol: f64) -> Vec<Plane> {
    let n = pts.len();
    let d = pts[0].len();
    let scale = pts
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(1e-300);
    let mut out: Vec<Plane> = Vec::new();
    let mut idx: Vec<usize> = (0..d).collect();
    loop {
        // Edge matrix (d−1)×d.
        let p0 = &pts[idx[0]];
        let edges: Vec<Vec<f64>> = idx[1..]
            .iter()
            .map(|&i| pts[i].iter().zip(p0).map(|(a, b)| a - b).collect())
            .collect();
        let mut normal = vec![0.0; d];
        for (j, nj) in normal.iter_mut().enumerate() {
            let mut m = Vec::with_capacity((d - 1) * (d - 1));
            for e in &edges {
                for (c, v) in e.iter().enumerate() {
                    if c != j {
                        m.push(*v);
                    }
                }
            }
            let sign = if j % 2 == 0 { 1.0 } else { -1.0 };
            *nj = sign * det(m, d - 1);
        }
        let len = normal.iter().map(|v| v * v).sum::<f64>().sqrt();
        if len > 1e-7 * scale.powi(d as i32 - 1) {
            normal.iter_mut().for_each(|v| *v /= len);
            let b: f64 = normal.iter().zip(p0).map(|(a, c)| a * c).sum();
            let s: Vec<f64> = pts
                .iter()
                .map(|p| normal.iter().zip(p).map(|(a, c)| a * c).sum::<f64>() - b)
                .collect();
            let hi = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lo = s.iter().copied().fold(f64::INFINITY, f64::min);
            let cand = if hi <= tol * scale {
                Some(Plane { n: normal, b })
            } else if lo >= -tol * scale {
                Some(Plane {
                    n: normal.iter().map(|v| -v).collect(),
                    b: -b,
                })
            } else {
                None
            };
            if let Some(c) = cand
                && !out.iter().any(|o| same_plane(o, &c, 1e-6))
            {
                out.push(c);
            }
        }
        // Next combination.
        let mut i = d;
        loop {
            if i == 0 {
                return out;
            }
            i -= 1;
            if idx[i] < n - d + i {
                break;
            }
        }
        idx[i] += 1;
        for j in i + 1..d {
            idx[j] = idx[j - 1] + 1;
        }
        if idx[d - 1] >= n {
            return out;
        }
    }
}

fn same_plane(a: &Plane, b: &Plane, tol: f64) -> bool {
    (a.b - b.b).abs() <= tol && a.n.iter().zip(&b.n).all(|(u, v)| (u - v).abs() <= tol)
}

fn planes_of(h: &ConvexHull) -> Vec<Plane> {
    let (a, b) = h.constraints();
    a.chunks_exact(h.dim())
        .zip(b)
        .map(|(n, &b)| Plane { n: n.to_vec(), b })
        .collect()
}

fn violation(planes: &[Plane], x: &[f64]) -> f64 {
    planes
        .iter()
        .map(|p| p.n.iter().zip(x).map(|(a, c)| a * c).sum::<f64>() - p.b)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Vertices by the reference: points on ≥ d reference facets whose normals have rank d (Gram–
/// Schmidt, residual above 1e-9), first of coincident points.
fn brute_force_vertices(pts: &[Vec<f64>], planes: &[Plane], tol: f64) -> Vec<usize> {
    let d = pts[0].len();
    let mut out: Vec<usize> = Vec::new();
    for (i, p) in pts.iter().enumerate() {
        let mut basis: Vec<Vec<f64>> = Vec::new();
        for pl in planes {
            if (pl.n.iter().zip(p).map(|(a, c)| a * c).sum::<f64>() - pl.b).abs() > tol {
                continue;
            }
            let mut r = pl.n.clone();
            for _ in 0..2 {
                for q in &basis {
                    let c: f64 = r.iter().zip(q).map(|(a, b)| a * b).sum();
                    r.iter_mut().zip(q).for_each(|(a, b)| *a -= c * b);
                }
            }
            let len = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if len > 1e-9 {
                basis.push(r.iter().map(|v| v / len).collect());
            }
        }
        if basis.len() == d
            && !out
                .iter()
                .any(|&j| pts[j].iter().zip(p).all(|(a, b)| (a - b).abs() <= tol))
        {
            out.push(i);
        }
    }
    out
}

fn cloud(rng: &mut Xoshiro256Plus, n: usize, d: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|_| (0..d).map(|_| rng.gen_range(-1.0..1.0)).collect())
        .collect()
}

/// Our hull agrees with the brute force: same facets (one-to-one within 1e-6), same vertices, every
/// point inside within 1e-9, unit normals, and the same verdict on random probes away from the
/// boundary.
fn check_against_brute_force(pts: &[Vec<f64>], what: &str, rng: &mut Xoshiro256Plus) {
    let d = pts[0].len();
    let h = ConvexHull::build(pts).unwrap_or_else(|e| panic!("{what}: {e}"));
    let ours = planes_of(&h);
    let reference = brute_force_facets(pts, 1e-9);
    for p in &ours {
        let len = p.n.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((len - 1.0).abs() < 1e-12, "{what}: normal length {len}");
        assert!(
            reference.iter().any(|r| same_plane(r, p, 1e-6)),
            "{what}: facet {p:?} is not a supporting hyperplane through {d} points"
        );
    }
    for r in &reference {
        assert!(
            ours.iter().any(|p| same_plane(r, p, 1e-6)),
            "{what}: missing facet {r:?} ({} ours, {} reference)",
            ours.len(),
            reference.len()
        );
    }
    assert_eq!(ours.len(), reference.len(), "{what}: duplicate facets");
    for p in pts {
        assert!(h.max_violation(p) <= 1e-9, "{what}: {}", h.max_violation(p));
    }
    let mut vref = brute_force_vertices(pts, &reference, 1e-9);
    vref.sort_unstable();
    assert_eq!(h.vertices(), &vref[..], "{what}: vertices");
    for _ in 0..200 {
        let x: Vec<f64> = (0..d).map(|_| rng.gen_range(-1.6..1.6)).collect();
        let v = violation(&reference, &x);
        if v.abs() > 1e-6 {
            assert_eq!(h.contains(&x, 1e-9), v < 0.0, "{what}: probe {x:?}");
        }
    }
}

#[test]
fn hull_matches_brute_force_on_random_sets() {
    let mut rng = Xoshiro256Plus::seed_from_u64(11);
    for d in 2..=6 {
        let trials = if d == 6 { 4 } else { 12 };
        for t in 0..trials {
            let n = rng.gen_range(12..=25);
            let pts = cloud(&mut rng, n, d);
            check_against_brute_force(&pts, &format!("cloud d={d} n={n} #{t}"), &mut rng);
        }
    }
}

#[test]
fn hull_matches_brute_force_with_duplicates() {
    let mut rng = Xoshiro256Plus::seed_from_u64(12);
    for d in 2..=6 {
        for t in 0..4 {
            let n = rng.gen_range(d + 4..=18);
            let mut pts = cloud(&mut rng, n, d);
            for _ in 0..rng.gen_range(1..=7) {
                let i = rng.gen_range(0..pts.len());
                pts.push(pts[i].clone());
            }
            check_against_brute_force(&pts, &format!("duplicates d={d} #{t}"), &mut rng);
        }
    }
}

#[test]
fn hull_matches_brute_force_with_points_on_facets() {
    let mut rng = Xoshiro256Plus::seed_from_u64(13);
    // Cubes: corners plus points exactly on faces, edges and at face centres (coordinates 0 or 1
    // are exact), up to 25 points.
    for d in 2..=4 {
        let mut pts: Vec<Vec<f64>> = (0..1usize << d)
            .map(|i| (0..d).map(|k| ((i >> k) & 1) as f64).collect())
            .collect();
        while pts.len() < 25 {
            let mut p: Vec<f64> = (0..d).map(|_| rng.gen_range(0.0..1.0)).collect();
            for _ in 0..rng.gen_range(1..=d) {
                p[rng.gen_range(0..d)] = f64::from(rng.gen_range(0..2u8));
            }
            pts.push(p);
        }
        check_against_brute_force(&pts, &format!("cube d={d}"), &mut rng);
    }
    // Random clouds plus convex combinations of the supporting points of random facets (on the
    // facet to round-off), including midpoints of edges.
    for d in 2..=6 {
        for t in 0..4 {
            let n = rng.gen_range(d + 3..=14);
            let mut pts = cloud(&mut rng, n, d);
            let facets = brute_force_facets(&pts, 1e-9);
            while pts.len() < n + 8 {
                let f = &facets[rng.gen_range(0..facets.len())];
                let on: Vec<Vec<f64>> = pts[..n]
                    .iter()
                    .filter(|p| {
                        (f.n.iter().zip(*p).map(|(a, c)| a * c).sum::<f64>() - f.b).abs() < 1e-9
                    })
                    .cloned()
                    .collect();
                let k = rng.gen_range(2..=on.len());
                let w: Vec<f64> = (0..k).map(|_| rng.gen_range(0.1..1.0)).collect();
                let sw: f64 = w.iter().sum();
                let p: Vec<f64> = (0..d)
                    .map(|c| (0..k).map(|j| w[j] / sw * on[j][c]).sum())
                    .collect();
                pts.push(p);
            }
            check_against_brute_force(&pts, &format!("on facets d={d} #{t}"), &mut rng);
        }
    }
}

#[test]
fn near_coplanar_points_count_as_on_the_facet() {
    // A simplex's facet with points 1e-13 above it: within tolerance they are on it, so the facet
    // stays and every point satisfies it within 1e-9.
    let mut rng = Xoshiro256Plus::seed_from_u64(14);
    for d in 2..=6 {
        let mut pts: Vec<Vec<f64>> = vec![vec![0.0; d]];
        for k in 0..d {
            let mut e = vec![0.0; d];
            e[k] = 1.0;
            pts.push(e);
        }
        // Facet x_0 = 0 (outward normal −e_0): points slightly outside it, inside the others.
        for _ in 0..10 {
            let mut p: Vec<f64> = (0..d).map(|_| rng.gen_range(0.0..1.0 / d as f64)).collect();
            p[0] = -1e-13 * rng.gen_range(0.0..1.0);
            pts.push(p);
        }
        let h = ConvexHull::build(&pts).unwrap();
        assert_eq!(h.facet_count(), d + 1, "d={d}");
        for p in &pts {
            assert!(h.max_violation(p) <= 1e-9);
        }
        assert_eq!(h.vertices(), &(0..=d).collect::<Vec<_>>()[..]);
    }
}

#[test]
fn lower_dimensional_sets_are_a_typed_error() {
    let mut rng = Xoshiro256Plus::seed_from_u64(15);
    for d in 2..=6 {
        for k in 0..d {
            // Points on a random k-dimensional affine subspace of R^d.
            let origin: Vec<f64> = (0..d).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let dirs = cloud(&mut rng, k, d);
            let pts: Vec<Vec<f64>> = (0..20)
                .map(|_| {
                    let c: Vec<f64> = (0..k).map(|_| rng.gen_range(-1.0..1.0)).collect();
                    (0..d)
                        .map(|j| origin[j] + (0..k).map(|i| c[i] * dirs[i][j]).sum::<f64>())
                        .collect()
                })
                .collect();
            match ConvexHull::build(&pts) {
                Err(HullError::Degenerate { dim, affine_dim }) => {
                    assert_eq!((dim, affine_dim), (d, k), "d={d} k={k}")
                }
                other => panic!("d={d} k={k}: {other:?}"),
            }
        }
    }
    // The message says what is wrong.
    let flat: Vec<Vec<f64>> = (0..10).map(|i| vec![i as f64, 1.0, 2.0]).collect();
    let e = ConvexHull::build(&flat).unwrap_err().to_string();
    assert!(
        e.contains("1-dimensional affine subspace of 3-D space"),
        "{e}"
    );
}

/// FNV-1a over the bits of every normal component and offset, the vertex indices and the facet
/// count: equal hashes mean the same facets in the same order, bit for bit.
fn facet_hash(h: &ConvexHull) -> u64 {
    let mut x = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |v: u64| x = (x ^ v).wrapping_mul(0x0000_0100_0000_01b3);
    let (a, b) = h.constraints();
    a.iter().chain(b).for_each(|v| eat(v.to_bits()));
    h.vertices().iter().for_each(|&v| eat(v as u64));
    eat(b.len() as u64);
    x
}

/// Quickhull (the d-specialised code, ridge keys hashed as sums, blocked distance kernels) gives
/// the facets recorded below bit for bit — the model files
/// store them (format version 2), so they must not change without a version bump. The hashes
/// are of sets larger than the brute-force
/// ones (so Quickhull's cone, linking and reassignment run many times), in 2–8 D (7 and 8 take
/// the run-time-dimension path), with duplicates and with points on facets (merged facets).
#[test]
fn facets_match_the_recorded_hashes_bit_for_bit() {
    let mut rng = Xoshiro256Plus::seed_from_u64(20_261_218);
    let mut sets: Vec<(String, Vec<Vec<f64>>)> = Vec::new();
    for (d, n) in [
        (2, 300),
        (3, 300),
        (4, 250),
        (5, 200),
        (6, 120),
        (7, 45),
        (8, 30),
    ] {
        sets.push((format!("cloud d={d} n={n}"), cloud(&mut rng, n, d)));
    }
    let mut dup = cloud(&mut rng, 150, 5);
    dup.extend(dup[..40].to_vec());
    sets.push(("5-D with 40 duplicates".into(), dup));
    let lattice: Vec<Vec<f64>> = (0..125)
        .map(|i| vec![(i % 5) as f64, (i / 5 % 5) as f64, (i / 25) as f64])
        .collect();
    sets.push(("3-D 5×5×5 lattice".into(), lattice));
    let expected: [u64; 9] = [
        0xe2f8_a209_7f86_dbb1,
        0x7c53_41ca_bfb8_3572,
        0x3ced_2b33_04a7_abb4,
        0x215c_bffe_0fcb_6cb6,
        0x763f_2562_add7_f034,
        0x2fb6_2c64_52ff_0b89,
        0x1625_ee88_dc9e_ca1e,
        0xd0ff_46bf_ef8d_dc1e,
        0xab37_fc37_4cf6_3b29,
    ];
    let got: Vec<u64> = sets
        .iter()
        .map(|(what, pts)| {
            facet_hash(&ConvexHull::build(pts).unwrap_or_else(|e| panic!("{what}: {e}")))
        })
        .collect();
    let listing: Vec<String> = got.iter().map(|h| format!("{h:#018x}")).collect();
    assert_eq!(
        got,
        expected,
        "facet hashes changed: [{}]",
        listing.join(", ")
    );
}
