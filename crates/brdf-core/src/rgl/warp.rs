//! The piecewise-bilinear 2-D distribution of the RGL format's tables, conditioned on up to three
//! parameters, with the semantics of Mitsuba 3's `MarginalContinuous2D` (pbrt-v4's
//! `PiecewiseLinear2D`): values sit on a regular `nx × ny` grid of nodes spanning `[0, 1]²`
//! (x contiguous), one slice per combination of parameter nodes (the first parameter slowest);
//! between parameter nodes slices are blended linearly, outside them the end slice is used.
//!
//! `sample` inverts the marginal CDF over rows and then the conditional CDF over columns of the
//! bilinear interpolant; `invert` is its exact inverse; `eval` is the interpolated value (the
//! density when the slice was normalised). The writer uses the same code to place its nodes, so a
//! renderer reading the file recovers exactly the values written at them.

/// At most this many parameter axes (the colour table has φi, θi and wavelength).
const MAX_PARAMS: usize = 3;

/// A conditional 2-D piecewise-bilinear distribution (see the module documentation).
#[derive(Clone, Debug)]
pub(crate) struct Warp2D {
    nx: usize,
    ny: usize,
    params: Vec<Vec<f32>>,
    strides: Vec<usize>,
    data: Vec<f32>,
    marginal_cdf: Vec<f32>,
    conditional_cdf: Vec<f32>,
}

/// Slice offset and per-axis (w0, w1) blend weights for one parameter value.
struct Blend {
    slice_offset: usize,
    weights: [[f32; 2]; MAX_PARAMS],
}

impl Warp2D {
    /// Build from `data` (`slices × ny × nx` values; `slices` the product of the parameter
    /// node counts). `normalize` scales each slice to unit integral; `build_cdf` (implies
    /// `normalize`) prepares `sample` and `invert`. Callers check the sizes.
    pub(crate) fn new(
        data: &[f32],
        nx: usize,
        ny: usize,
        params: Vec<Vec<f32>>,
        normalize: bool,
        build_cdf: bool,
    ) -> Warp2D {
        debug_assert!(nx >= 2 && ny >= 2 && params.len() <= MAX_PARAMS);
        let mut strides = vec![0; params.len()];
        let mut slices = 1usize;
        for i in (0..params.len()).rev() {
            strides[i] = if params[i].len() > 1 { slices } else { 0 };
            slices *= params[i].len().max(1);
        }
        let n = nx * ny;
        debug_assert_eq!(data.len(), slices * n);
        let mut out = vec![0.0f32; slices * n];
        let (mut marginal_cdf, mut conditional_cdf) = (Vec::new(), Vec::new());
        if build_cdf {
            marginal_cdf = vec![0.0f32; slices * ny];
            conditional_cdf = vec![0.0f32; slices * n];
            for s in 0..slices {
                let d = &data[s * n..(s + 1) * n];
                let cc = &mut conditional_cdf[s * n..(s + 1) * n];
                for y in 0..ny {
                    let mut sum = 0.0f64;
                    let i = y * nx;
                    cc[i] = 0.0;
                    for x in 0..nx - 1 {
                        sum += 0.5 * (d[i + x] as f64 + d[i + x + 1] as f64);
                        cc[i + x + 1] = sum as f32;
                    }
                }
                let mc = &mut marginal_cdf[s * ny..(s + 1) * ny];
                mc[0] = 0.0;
                let mut sum = 0.0f64;
                for y in 0..ny - 1 {
                    sum += 0.5 * (cc[(y + 1) * nx - 1] as f64 + cc[(y + 2) * nx - 1] as f64);
                    mc[y + 1] = sum as f32;
                }
                let norm = 1.0f32 / mc[ny - 1];
                cc.iter_mut().for_each(|v| *v *= norm);
                mc.iter_mut().for_each(|v| *v *= norm);
                for (o, v) in out[s * n..(s + 1) * n].iter_mut().zip(d) {
                    *o = v * norm;
                }
            }
        } else {
            let inv_cells = 1.0f32 / ((nx - 1) * (ny - 1)) as f32;
            for s in 0..slices {
                let d = &data[s * n..(s + 1) * n];
                let mut norm = inv_cells;
                if normalize {
                    let mut sum = 0.0f64;
                    for y in 0..ny - 1 {
                        for x in 0..nx - 1 {
                            let i = y * nx + x;
                            sum += (0.25 * (d[i] + d[i + 1] + d[i + nx] + d[i + nx + 1])) as f64;
                        }
                    }
                    norm = (1.0 / sum) as f32;
                }
                for (o, v) in out[s * n..(s + 1) * n].iter_mut().zip(d) {
                    *o = v * norm;
                }
            }
        }
        Warp2D {
            nx,
            ny,
            params,
            strides,
            data: out,
            marginal_cdf,
            conditional_cdf,
        }
    }

    fn blend(&self, param: &[f32]) -> Blend {
        let mut b = Blend {
            slice_offset: 0,
            weights: [[1.0, 0.0]; MAX_PARAMS],
        };
        for (dim, values) in self.params.iter().enumerate() {
            if values.len() <= 1 {
                continue;
            }
            let p = param.get(dim).copied().unwrap_or(0.0);
            let idx = find_interval(values.len(), |i| values[i] < p);
            let (p0, p1) = (values[idx], values[idx + 1]);
            let w1 = ((p - p0) / (p1 - p0)).clamp(0.0, 1.0);
            let w1 = if w1.is_nan() { 0.0 } else { w1 };
            b.weights[dim] = [1.0 - w1, w1];
            b.slice_offset += self.strides[dim] * idx;
        }
        b
    }

    /// `array[i0]` blended over the neighbouring parameter slices (`size` values per slice).
    fn lookup(&self, array: &[f32], i0: usize, size: usize, b: &Blend) -> f32 {
        let dims = self.params.len();
        let mut acc = 0.0f32;
        for corner in 0..(1usize << dims) {
            let mut index = i0;
            let mut w = 1.0f32;
            for d in 0..dims {
                let bit = (corner >> d) & 1;
                w *= b.weights[d][bit];
                index += bit * self.strides[d] * size;
            }
            if w != 0.0 {
                acc += w * array[index];
            }
        }
        acc
    }

    fn patch(&self, pos: [f32; 2]) -> ([usize; 2], [f32; 2]) {
        let px = pos[0].clamp(0.0, 1.0) * (self.nx - 1) as f32;
        let py = pos[1].clamp(0.0, 1.0) * (self.ny - 1) as f32;
        let ox = (px as usize).min(self.nx - 2);
        let oy = (py as usize).min(self.ny - 2);
        ([ox, oy], [px - ox as f32, py - oy as f32])
    }

    fn inv_patch_area(&self) -> f32 {
        ((self.nx - 1) * (self.ny - 1)) as f32
    }

    /// The interpolated value at `pos ∈ [0, 1]²` (a density if the slices were normalised).
    pub(crate) fn eval(&self, pos: [f32; 2], param: &[f32]) -> f32 {
        let b = self.blend(param);
        let ([ox, oy], [wx, wy]) = self.patch(pos);
        let size = self.nx * self.ny;
        let i = ox + oy * self.nx + b.slice_offset * size;
        let v00 = self.lookup(&self.data, i, size, &b);
        let v10 = self.lookup(&self.data, i + 1, size, &b);
        let v01 = self.lookup(&self.data, i + self.nx, size, &b);
        let v11 = self.lookup(&self.data, i + self.nx + 1, size, &b);
        ((1.0 - wy) * ((1.0 - wx) * v00 + wx * v10) + wy * ((1.0 - wx) * v01 + wx * v11))
            * self.inv_patch_area()
    }

    /// Warp a uniform point of `[0, 1]²` to the distribution; returns the point and its density.
    pub(crate) fn sample(&self, sample: [f32; 2], param: &[f32]) -> ([f32; 2], f32) {
        let b = self.blend(param);
        let (nx, ny) = (self.nx, self.ny);
        let size = nx * ny;
        let eps = f32::EPSILON * 0.5;
        let mut s = [
            sample[0].clamp(eps, 1.0 - eps),
            sample[1].clamp(eps, 1.0 - eps),
        ];
        let row_offset = b.slice_offset * ny;
        let marginal = |i: usize| self.lookup(&self.marginal_cdf, row_offset + i, ny, &b);
        let row = find_interval(ny, |i| marginal(i) < s[1]);
        s[1] -= marginal(row);
        let mut col_offset = row * nx + b.slice_offset * size;
        let r0 = self.lookup(&self.conditional_cdf, col_offset + nx - 1, size, &b);
        let r1 = self.lookup(&self.conditional_cdf, col_offset + 2 * nx - 1, size, &b);
        let is_const = (r0 - r1).abs() < 1e-4 * (r0 + r1);
        s[1] = if is_const {
            2.0 * s[1] / (r0 + r1)
        } else {
            (r0 - (r0 * r0 - 2.0 * s[1] * (r0 - r1)).max(0.0).sqrt()) / (r0 - r1)
        };
        s[0] *= (1.0 - s[1]) * r0 + s[1] * r1;
        let conditional = |i: usize| {
            let v0 = self.lookup(&self.conditional_cdf, col_offset + i, size, &b);
            let v1 = self.lookup(&self.conditional_cdf, col_offset + nx + i, size, &b);
            (1.0 - s[1]) * v0 + s[1] * v1
        };
        let col = find_interval(nx, |i| conditional(i) < s[0]);
        s[0] -= conditional(col);
        col_offset += col;
        let v00 = self.lookup(&self.data, col_offset, size, &b);
        let v10 = self.lookup(&self.data, col_offset + 1, size, &b);
        let v01 = self.lookup(&self.data, col_offset + nx, size, &b);
        let v11 = self.lookup(&self.data, col_offset + nx + 1, size, &b);
        let c0 = (1.0 - s[1]) * v00 + s[1] * v01;
        let c1 = (1.0 - s[1]) * v10 + s[1] * v11;
        let is_const = (c0 - c1).abs() < 1e-4 * (c0 + c1);
        let numerator = if is_const {
            2.0 * s[0]
        } else {
            c0 - (c0 * c0 - 2.0 * s[0] * (c0 - c1)).max(0.0).sqrt()
        };
        let divisor = if is_const { c0 + c1 } else { c0 - c1 };
        s[0] = if divisor != 0.0 {
            numerator / divisor
        } else {
            numerator
        };
        let pos = [
            (col as f32 + s[0]) / (nx - 1) as f32,
            (row as f32 + s[1]) / (ny - 1) as f32,
        ];
        let pdf = ((1.0 - s[0]) * c0 + s[0] * c1) * self.inv_patch_area();
        (pos, pdf)
    }

    /// The inverse of [`Warp2D::sample`]: the uniform point that warps to `pos`, and the density.
    pub(crate) fn invert(&self, pos: [f32; 2], param: &[f32]) -> ([f32; 2], f32) {
        let b = self.blend(param);
        let (nx, ny) = (self.nx, self.ny);
        let size = nx * ny;
        let ([px, py], [mut sx, mut sy]) = self.patch(pos);
        let mut offset = px + py * nx + b.slice_offset * size;
        let v00 = self.lookup(&self.data, offset, size, &b);
        let v10 = self.lookup(&self.data, offset + 1, size, &b);
        let v01 = self.lookup(&self.data, offset + nx, size, &b);
        let v11 = self.lookup(&self.data, offset + nx + 1, size, &b);
        let c0 = (1.0 - sy) * v00 + sy * v01;
        let c1 = (1.0 - sy) * v10 + sy * v11;
        let pdf = (1.0 - sx) * c0 + sx * c1;
        sx *= c0 + 0.5 * sx * (c1 - c0);
        let v0 = self.lookup(&self.conditional_cdf, offset, size, &b);
        let v1 = self.lookup(&self.conditional_cdf, offset + nx, size, &b);
        sx += (1.0 - sy) * v0 + sy * v1;
        offset = py * nx + b.slice_offset * size;
        let r0 = self.lookup(&self.conditional_cdf, offset + nx - 1, size, &b);
        let r1 = self.lookup(&self.conditional_cdf, offset + 2 * nx - 1, size, &b);
        sx /= (1.0 - sy) * r0 + sy * r1;
        sy *= r0 + 0.5 * sy * (r1 - r0);
        sy += self.lookup(&self.marginal_cdf, py + b.slice_offset * ny, ny, &b);
        ([sx, sy], pdf * self.inv_patch_area())
    }
}

/// The largest `i` in `[0, size − 2]` with `pred(i)` true (`pred` monotone: true then false), or 0.
fn find_interval(size: usize, pred: impl Fn(usize) -> bool) -> usize {
    // Bisection over [1, size − 1): the first index where pred fails, minus one.
    let (mut first, mut len) = (1usize, size.saturating_sub(2));
    while len > 0 {
        let half = len / 2;
        let middle = first + half;
        if pred(middle) {
            first = middle + 1;
            len -= half + 1;
        } else {
            len = half;
        }
    }
    first.saturating_sub(1).min(size.saturating_sub(2))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(nx: usize, ny: usize) -> Vec<f32> {
        (0..ny)
            .flat_map(|y| (0..nx).map(move |x| 0.2 + x as f32 * 0.3 + (y * y) as f32 * 0.1))
            .collect()
    }

    #[test]
    fn invert_undoes_sample_and_densities_agree() {
        let w = Warp2D::new(&ramp(5, 4), 5, 4, vec![], true, true);
        for i in 1..20 {
            for j in 1..20 {
                let u = [i as f32 / 20.0, j as f32 / 20.0];
                let (p, pdf) = w.sample(u, &[]);
                let (back, pdf2) = w.invert(p, &[]);
                assert!((back[0] - u[0]).abs() < 1e-4 && (back[1] - u[1]).abs() < 1e-4);
                assert!((pdf - pdf2).abs() < 1e-4 * pdf && (pdf - w.eval(p, &[])).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn normalised_density_integrates_to_one() {
        let w = Warp2D::new(&ramp(6, 3), 6, 3, vec![], true, true);
        let m = 200;
        let mut sum = 0.0f64;
        for i in 0..m {
            for j in 0..m {
                let p = [(i as f32 + 0.5) / m as f32, (j as f32 + 0.5) / m as f32];
                sum += w.eval(p, &[]) as f64;
            }
        }
        assert!((sum / (m * m) as f64 - 1.0).abs() < 1e-3, "{sum}");
    }

    #[test]
    fn parameters_blend_slices_linearly() {
        // Two slices, constant 1 and constant 3, at parameter 0 and 2: halfway gives 2.
        let mut d = vec![1.0f32; 4];
        d.extend([3.0f32; 4]);
        let w = Warp2D::new(&d, 2, 2, vec![vec![0.0, 2.0]], false, false);
        assert!((w.eval([0.3, 0.7], &[1.0]) - 2.0).abs() < 1e-6);
        assert!((w.eval([0.3, 0.7], &[5.0]) - 3.0).abs() < 1e-6);
        assert!((w.eval([0.3, 0.7], &[-1.0]) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn find_interval_brackets() {
        let v = [0.0f32, 1.0, 2.0, 3.0];
        assert_eq!(find_interval(4, |i| v[i] < 1.5), 1);
        assert_eq!(find_interval(4, |i| v[i] < -1.0), 0);
        assert_eq!(find_interval(4, |i| v[i] < 9.0), 2);
    }
}
