//! The plane geometry of the slice views: the hull's section by a slice plane (half-planes, row
//! intervals, the clipped polygon, the view extent), its shadow (2-D convex hull), and the
//! attribute networks evaluated on a grid of the plane. Pure functions, no drawing; the real
//! backend uses them too.

use softpca_basis::basis::NUM_COORDS;
use softpca_edit::polytope::Polytope;
use softpca_edit::polytope::Vec5;

/// The 2-D convex hull of `points`, counter-clockwise, without collinear points (Andrew's
/// monotone chain). Fewer than three distinct points come back as they are (deduplicated).
pub fn convex_hull_2d(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points
        .iter()
        .copied()
        .filter(|q| q[0].is_finite() && q[1].is_finite())
        .collect();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// The view framing a shadow and the current point, with a 10 % margin; `None` when the shadow
/// is degenerate.
pub fn shadow_extent(
    shadow: &[[f64; 2]],
    through: &Vec5,
    axes: [usize; 2],
) -> Option<((f64, f64), (f64, f64))> {
    if shadow.len() < 3 {
        return None;
    }
    let (px, py) = (through[axes[0]], through[axes[1]]);
    let (mut x0, mut x1, mut y0, mut y1) = (px, px, py, py);
    for v in shadow {
        x0 = x0.min(v[0]);
        x1 = x1.max(v[0]);
        y0 = y0.min(v[1]);
        y1 = y1.max(v[1]);
    }
    let (w, h) = (x1 - x0, y1 - y0);
    if !(w > 1e-6 && h > 1e-6 && w.is_finite() && h.is_finite()) {
        return None;
    }
    let (mx, my) = (0.1 * w, 0.1 * h);
    Some(((x0 - mx, x1 + mx), (y0 - my, y1 + my)))
}

/// The 2-D half-planes `a·x + b·y ≤ c` that the half-spaces of `hull` cut in the plane through
/// `through` spanned by `axes` (x along `axes[0]`, y along `axes[1]`).
pub fn section_halfplanes(hull: &Polytope, through: &Vec5, axes: [usize; 2]) -> Vec<[f64; 3]> {
    hull.normals()
        .iter()
        .zip(hull.offsets())
        .map(|(n, &o)| {
            let rest: f64 = (0..NUM_COORDS)
                .filter(|&d| d != axes[0] && d != axes[1])
                .map(|d| n[d] * through[d])
                .sum();
            [n[axes[0]], n[axes[1]], o - rest]
        })
        .collect()
}

/// The view of a slice: the bounding box of the hull's section (cut from a ±`SECTION_REACH`
/// square around the point) together with the point itself, plus a 20 % margin, so the whole
/// section and the current point are always in view — also when the point lies outside the hull
/// (a navigated point, or a material outside the rated training points). `None` when the section
/// is empty or degenerate.
pub fn section_extent(
    lines: &[[f64; 3]],
    through: &Vec5,
    axes: [usize; 2],
) -> Option<((f64, f64), (f64, f64))> {
    let (px, py) = (through[axes[0]], through[axes[1]]);
    let poly = section_polygon(
        lines,
        (px - SECTION_REACH, px + SECTION_REACH),
        (py - SECTION_REACH, py + SECTION_REACH),
    );
    if poly.len() < 3 {
        return None;
    }
    let (mut x0, mut x1, mut y0, mut y1) = (px, px, py, py);
    for v in &poly {
        x0 = x0.min(v[0]);
        x1 = x1.max(v[0]);
        y0 = y0.min(v[1]);
        y1 = y1.max(v[1]);
    }
    let (w, h) = (x1 - x0, y1 - y0);
    if !(w > 1e-6 && h > 1e-6) {
        return None;
    }
    let (mx, my) = (0.2 * w, 0.2 * h);
    Some(((x0 - mx, x1 + mx), (y0 - my, y1 + my)))
}

/// A normalised Gaussian RBF network (softpca's attribute networks) evaluated on the grid
/// `xs × ys` of the plane through `through` spanned by `axes`, row-major (row = `ys[i]`).
///
/// The Gaussian factorises over the plane: `exp(−β‖x−c‖²) = exp(−βR)·exp(−β(X−ca)²)·exp(−β(Y−cb)²)`
/// with `R` the squared distance over the other three axes, so a grid costs
/// `centres × (cols + rows)` exponentials instead of `centres × cols × rows` (the slice views
/// evaluate 4,096 points per view per frame while a slider is dragged). The common factor is
/// shifted by the largest `−βR` so nothing overflows; a point where every activation underflows
/// falls back to the network's own evaluation. `None` for a network of another input size.
pub fn rbf_plane_grid(
    net: &softpca_perceptual::rbf::RbfNetwork,
    through: &Vec5,
    axes: [usize; 2],
    xs: &[f64],
    ys: &[f64],
) -> Option<Vec<f64>> {
    if net.input_dim() != NUM_COORDS || net.output_dim() < 1 {
        return None;
    }
    let n = net.n_centres();
    let betas = net.betas();
    let theta = net.theta(0);
    let log_a: Vec<f64> = betas
        .iter()
        .enumerate()
        .map(|(k, &b)| {
            let c = net.centre(k);
            let r: f64 = (0..NUM_COORDS)
                .filter(|&d| d != axes[0] && d != axes[1])
                .map(|d| (through[d] - c[d]) * (through[d] - c[d]))
                .sum();
            -b * r
        })
        .collect();
    let shift = log_a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let gx: Vec<f64> = (0..n)
        .flat_map(|k| {
            let (b, ca) = (betas[k], net.centre(k)[axes[0]]);
            xs.iter().map(move |&x| (-b * (x - ca) * (x - ca)).exp())
        })
        .collect();
    let mut out = Vec::with_capacity(xs.len() * ys.len());
    let mut num = vec![0.0f64; xs.len()];
    let mut den = vec![0.0f64; xs.len()];
    for &y in ys {
        num.iter_mut().for_each(|v| *v = 0.0);
        den.iter_mut().for_each(|v| *v = 0.0);
        for k in 0..n {
            let cb = net.centre(k)[axes[1]];
            let w = (log_a[k] - shift - betas[k] * (y - cb) * (y - cb)).exp();
            if w == 0.0 {
                continue;
            }
            let t = theta[k + 1];
            let g = &gx[k * xs.len()..(k + 1) * xs.len()];
            for ((nm, dn), &gk) in num.iter_mut().zip(den.iter_mut()).zip(g) {
                let a = w * gk;
                *nm += t * a;
                *dn += a;
            }
        }
        for (i, &x) in xs.iter().enumerate() {
            if den[i] > 1e-250 {
                out.push(theta[0] + num[i] / den[i]);
            } else {
                let mut p = *through;
                p[axes[0]] = x;
                p[axes[1]] = y;
                out.push(net.predict_scalar(&p));
            }
        }
    }
    Some(out)
}

/// Half-width (pcL/100) of the square in which [`section_extent`] looks for the section.
pub const SECTION_REACH: f64 = 4.0;

/// The x-interval of the section at height `y` (tolerance `tol` on every constraint), or
/// `None` when the line misses it. Exact for a convex section: one pass over the half-planes.
pub fn row_interval(lines: &[[f64; 3]], y: f64, tol: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for &[a, b, c] in lines {
        let rhs = c + tol - b * y;
        if a.abs() < 1e-300 {
            if rhs < 0.0 {
                return None;
            }
        } else if a > 0.0 {
            hi = hi.min(rhs / a);
        } else {
            lo = lo.max(rhs / a);
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// The half-planes of `lines` whose boundary touches the convex polygon `poly` (within a
/// millionth of its size): the polygon is the view rectangle cut by all of `lines`, and inside
/// the view it is cut by these alone, so row intervals over them are the same. All of `lines`
/// when the polygon is degenerate.
pub fn active_lines(lines: &[[f64; 3]], poly: &[[f64; 2]]) -> Vec<[f64; 3]> {
    if poly.len() < 3 {
        return lines.to_vec();
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in poly {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let eps = 1e-6 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-12);
    lines
        .iter()
        .copied()
        .filter(|&[a, b, c]| {
            let norm = a.hypot(b);
            norm < 1e-300 || poly.iter().any(|p| (c - a * p[0] - b * p[1]) <= eps * norm)
        })
        .collect()
}

/// The section polygon clipped to the rectangle `x_range × y_range` (Sutherland–Hodgman against
/// each half-plane), counter-clockwise; empty when the plane misses the hull inside the view.
pub fn section_polygon(
    lines: &[[f64; 3]],
    x_range: (f64, f64),
    y_range: (f64, f64),
) -> Vec<[f64; 2]> {
    let mut poly = vec![
        [x_range.0, y_range.0],
        [x_range.1, y_range.0],
        [x_range.1, y_range.1],
        [x_range.0, y_range.1],
    ];
    for &[a, b, c] in lines {
        if poly.is_empty() {
            break;
        }
        let f = |p: &[f64; 2]| a * p[0] + b * p[1] - c;
        let mut out = Vec::with_capacity(poly.len() + 1);
        for i in 0..poly.len() {
            let p = poly[i];
            let q = poly[(i + 1) % poly.len()];
            let (fp, fq) = (f(&p), f(&q));
            if fp <= 0.0 {
                out.push(p);
            }
            if (fp <= 0.0) != (fq <= 0.0) {
                let t = fp / (fp - fq);
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
        poly = out;
    }
    poly
}

#[cfg(test)]
mod tests {
    use super::super::{SLICE_RES, cell_center};
    use super::*;

    /// The monotone chain gives the counter-clockwise hull: every input point on or inside
    /// every edge, only input points as vertices, interior and collinear points dropped.
    #[test]
    fn convex_hull_2d_contains_every_point() {
        let square = [
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
            [0.5, 0.0],
            [0.2, 0.7],
        ];
        let h = convex_hull_2d(&square);
        assert_eq!(h, vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        let mut seed = 17u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let pts: Vec<[f64; 2]> = (0..300).map(|_| [rnd(), 0.3 * rnd()]).collect();
        let h = convex_hull_2d(&pts);
        assert!(h.len() >= 3);
        let mut area2 = 0.0;
        for i in 0..h.len() {
            let (a, b) = (h[i], h[(i + 1) % h.len()]);
            area2 += a[0] * b[1] - a[1] * b[0];
            assert!(pts.contains(&a), "vertex {a:?} not an input point");
            for q in &pts {
                let c = (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]);
                assert!(c >= -1e-12, "{q:?} outside edge {a:?} → {b:?}");
            }
        }
        assert!(area2 > 0.0, "not counter-clockwise");
        assert_eq!(convex_hull_2d(&[[1.0, 2.0], [1.0, 2.0]]), vec![[1.0, 2.0]]);
        assert!(convex_hull_2d(&[]).is_empty());
    }

    /// A random polytope around the origin: the row intervals and the clipped polygon agree with
    /// evaluating every constraint at every cell centre (the independent reference).
    #[test]
    fn exact_section_matches_per_cell_constraints() {
        let mut seed = 0x9e3779b97f4a7c15u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut normals, mut offsets) = (Vec::new(), Vec::new());
        for _ in 0..60 {
            let n: Vec5 = std::array::from_fn(|_| rnd());
            let len = n.iter().map(|v| v * v).sum::<f64>().sqrt();
            normals.push(n.map(|v| v / len));
            offsets.push(0.5 + 0.5 * rnd().abs());
        }
        let hull = Polytope::new(&normals, &offsets).expect("finite rows");
        let through: Vec5 = [0.1, -0.05, 0.2, 0.0, -0.1];
        let axes = [1, 3];
        let (xr, yr) = ((-1.5, 1.5), (-1.2, 1.4));
        let lines = section_halfplanes(&hull, &through, axes);
        let poly = section_polygon(&lines, xr, yr);
        assert!(
            poly.len() >= 3,
            "the section through an inner point is a polygon"
        );
        let (mut inside, mut outside) = (0, 0);
        for row in 0..SLICE_RES {
            let (_, y) = cell_center(0, row, xr, yr);
            let iv = row_interval(&lines, y, 0.0);
            for col in 0..SLICE_RES {
                let (x, y) = cell_center(col, row, xr, yr);
                let mut p = through;
                p[axes[0]] = x;
                p[axes[1]] = y;
                let v = hull.max_violation(&p);
                if v.abs() < 1e-9 {
                    continue;
                }
                let by_interval = iv.is_some_and(|(lo, hi)| lo <= x && x <= hi);
                assert_eq!(by_interval, v < 0.0, "cell ({row}, {col})");
                // Vec5-in-convex-polygon on the clipped outline (counter-clockwise).
                let by_poly = (0..poly.len()).all(|i| {
                    let a = poly[i];
                    let b = poly[(i + 1) % poly.len()];
                    (b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]) >= -1e-12
                });
                assert_eq!(by_poly, v < 0.0, "polygon, cell ({row}, {col})");
                if v < 0.0 { inside += 1 } else { outside += 1 }
            }
        }
        assert!(
            inside > 100 && outside > 100,
            "both kinds of cells: {inside} / {outside}"
        );
        // The view extent holds the whole section and the point, also from a point outside.
        let (ex, ey) = section_extent(&lines, &through, axes).expect("extent");
        let full = section_polygon(&lines, (-4.0, 4.0), (-4.0, 4.0));
        for v in &full {
            assert!(ex.0 < v[0] && v[0] < ex.1 && ey.0 < v[1] && v[1] < ey.1);
        }
        let mut far = through;
        far[axes[0]] = 3.0;
        let lines_far = section_halfplanes(&hull, &far, axes);
        let (fx, _) = section_extent(&lines_far, &far, axes).expect("extent from outside");
        assert!(
            fx.0 < 3.0 && 3.0 < fx.1 && fx.0 < 0.5,
            "point and section both in view: {fx:?}"
        );
        // Every polygon vertex lies on or inside every half-plane.
        for v in &poly {
            for &[a, b, c] in &lines {
                assert!(a * v[0] + b * v[1] <= c + 1e-9);
            }
        }
    }

    /// The factorised plane evaluation equals the network's own, point by point.
    #[test]
    fn plane_grid_matches_pointwise_rbf() {
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let n = 40;
        let centres: Vec<f64> = (0..n * NUM_COORDS).map(|_| rnd()).collect();
        let betas: Vec<f64> = (0..n).map(|_| 2.0 + 3.0 * rnd().abs()).collect();
        let theta: Vec<f64> = (0..=n).map(|_| rnd()).collect();
        let net =
            softpca_perceptual::rbf::RbfNetwork::from_parts(NUM_COORDS, 1, centres, betas, theta)
                .unwrap();
        let through: Vec5 = [0.2, -0.4, 0.1, 0.3, -0.2];
        let axes = [3, 0];
        // Includes points far from every centre, where all activations underflow.
        let xs: Vec<f64> = (0..17)
            .map(|i| -1.5 + 0.2 * i as f64)
            .chain([40.0])
            .collect();
        let ys: Vec<f64> = (0..9)
            .map(|i| -1.0 + 0.25 * i as f64)
            .chain([-35.0])
            .collect();
        let g = rbf_plane_grid(&net, &through, axes, &xs, &ys).unwrap();
        for (r, &y) in ys.iter().enumerate() {
            for (c, &x) in xs.iter().enumerate() {
                let mut p = through;
                p[axes[0]] = x;
                p[axes[1]] = y;
                let want = net.predict_scalar(&p);
                let got = g[r * xs.len() + c];
                assert!(
                    (got - want).abs() <= 1e-9 * (1.0 + want.abs()),
                    "({x}, {y}): {got} vs {want}"
                );
            }
        }
    }
}
