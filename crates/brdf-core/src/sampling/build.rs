//! Building a [`SamplingDistribution`] from a table or any [`CellSource`]: per θo bin the
//! half-vector cells' luminance-weighted mass (supersampled where a cell is partly zero), the
//! fixed-point CDFs and guide tables, and each bin's defensive fraction.

use super::*;

impl SamplingDistribution {
    /// Build the distribution of `table` (in parallel over θo bins). Zero or degenerate option
    /// values are raised to 1 (the defensive fraction is clamped into [1e-4, 1]).
    pub fn build(table: &BrdfTable, options: &SamplerOptions) -> SamplingDistribution {
        Self::build_from(table, options)
    }

    /// Build the distribution of any [`CellSource`] (an edit evaluated from its basis, say): the
    /// same distribution, bit for bit, as [`SamplingDistribution::build`] of the table with the
    /// source's cell values, and its digest is that table's [`CellSource::digest`].
    pub fn build_from<S: CellSource + ?Sized>(
        table: &S,
        options: &SamplerOptions,
    ) -> SamplingDistribution {
        let grid = table.grid();
        let mut opts = *options;
        opts.defensive_fraction = if options.defensive_fraction.is_finite() {
            options.defensive_fraction.clamp(1e-4, 1.0)
        } else {
            SamplerOptions::default().defensive_fraction
        };
        let bins = HalfVectorBins::new(grid, options);
        let per_bin: Vec<BinCdfs> = (0..bins.n_o)
            .into_par_iter()
            .map(|k| bins.cdfs(&bins.weights(table, k)))
            .collect();
        let (n_o, n_th, n_ph) = (bins.n_o, bins.n_th, bins.n_ph);
        let mut marginal = Vec::with_capacity(n_o * (n_th - 1));
        let mut conditional = Vec::with_capacity(n_o * n_th * (n_ph - 1));
        let mut has_mass = Vec::with_capacity(n_o);
        for bin in per_bin {
            marginal.extend(bin.marginal);
            conditional.extend(bin.conditional);
            has_mass.push(bin.has_mass);
        }
        let defensive: Vec<f64> = has_mass
            .iter()
            .map(|h| if *h { opts.defensive_fraction } else { 1.0 })
            .collect();
        let mut dist = SamplingDistribution {
            version: DISTRIBUTION_VERSION,
            grid,
            table_digest: table.digest(),
            options: opts,
            n_o,
            n_th,
            n_ph,
            cos_edges: bins.cos_edges,
            phi_edges: phi_edges(n_ph),
            marginal,
            conditional,
            has_mass,
            defensive,
            accel: Accel::default(),
        };
        dist.accel = Accel::new(&dist);
        if opts.adapt_defensive {
            dist.choose_defensive(table);
            dist.accel = Accel::new(&dist);
        }
        dist
    }

    /// Pick each θo bin's defensive fraction: the candidate (≥ the option's minimum) with the
    /// lowest estimated second moment `∫ (Y f cos)² / p_ε`, estimated for three `wo` inside the
    /// bin from stratified samples of both components (one-sample MIS estimate of the integral
    /// under the proposal ½·(p_tab + p_cos)).
    fn choose_defensive<S: CellSource + ?Sized>(&mut self, table: &S) {
        let eps_min = self.options.defensive_fraction;
        let candidates: Vec<f64> = [eps_min, 0.1, 0.2, 0.35, 0.5, 0.7, 1.0]
            .into_iter()
            .filter(|e| *e >= eps_min)
            .collect();
        const STRATA: usize = 24;
        let chosen: Vec<f64> = (0..self.n_o)
            .into_par_iter()
            .map(|k| {
                if !self.has_mass[k] {
                    return 1.0;
                }
                let mut second = vec![0.0f64; candidates.len()];
                for x in [0.1, 0.5, 0.9] {
                    let theta_o = ((k as f64 + x) / self.n_o as f64 * FRAC_PI_2).min(THETA_O_MAX);
                    let wo = DVec3::new(theta_o.sin(), 0.0, theta_o.cos());
                    for a in 0..STRATA {
                        for b in 0..STRATA {
                            let u = [
                                (a as f64 + 0.5) / STRATA as f64,
                                (b as f64 + 0.5) / STRATA as f64,
                            ];
                            let from_tab = self
                                .sample_tab(k, wo, u)
                                .map(|(wi, p, _)| (wi, p, wi.z / PI));
                            let (wc, pc) = sample_cosine(u);
                            let from_cos = Some((wc, self.pdf_tab(k, wo, wc), pc));
                            for (wi, pt, pc) in [from_tab, from_cos].into_iter().flatten() {
                                let g = luminance(lookup::eval_nearest(table, wi, wo)) * wi.z;
                                if g <= 0.0 {
                                    continue;
                                }
                                let q = 0.5 * (pt + pc);
                                for (s, e) in second.iter_mut().zip(&candidates) {
                                    *s += g * g / (((1.0 - e) * pt + e * pc) * q);
                                }
                            }
                        }
                    }
                }
                second
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1.total_cmp(b.1))
                    .map_or(eps_min, |(i, _)| candidates[i])
            })
            .collect();
        self.defensive = chosen;
    }
}

/// One θo bin's fixed-point CDFs: the marginal over θh rows, the conditional over φh per row,
/// and whether the bin has any mass (else both are uniform).
struct BinCdfs {
    marginal: Vec<u32>,
    conditional: Vec<u16>,
    has_mass: bool,
}

/// The cells a distribution is tabulated on (θo bins × half-vector θh rows × φh columns) and the
/// trigonometry shared by every cell: the rows' `cos θh` edges, and `(sin, cos)` of the
/// sub-sample points' and the columns' φh.
struct HalfVectorBins {
    n_o: usize,
    n_th: usize,
    n_ph: usize,
    /// Sub-samples per cell side (a cell uses 1, 2 or 4 times as many).
    supersample: usize,
    cos_edges: Vec<f64>,
    dphi: f64,
    /// For each point count `m` a cell may use, `(sin, cos)` of `(j + (t + ½)/m)·Δφ`.
    point_trig: Vec<(usize, Vec<(f64, f64)>)>,
    edge_trig: Vec<(f64, f64)>,
}

impl HalfVectorBins {
    fn new(grid: Grid, options: &SamplerOptions) -> HalfVectorBins {
        let n_o = options.theta_o_bins.max(1);
        let n_th = options.theta_h_bins.unwrap_or(grid.theta_h_res).max(1);
        let n_ph = options.phi_h_bins.max(1);
        let ss = options.supersample.max(1);
        let cos_edges: Vec<f64> = (0..=n_th)
            .map(|i| {
                let u = i as f64 / n_th as f64;
                (u * u * FRAC_PI_2).cos()
            })
            .collect();
        let dphi = PI / n_ph as f64;
        let point_trig: Vec<(usize, Vec<(f64, f64)>)> = [ss, 2 * ss, 4 * ss]
            .into_iter()
            .map(|m| {
                let v = (0..n_ph)
                    .flat_map(|j| {
                        (0..m).map(move |t| {
                            ((j as f64 + (t as f64 + 0.5) / m as f64) * dphi).sin_cos()
                        })
                    })
                    .collect();
                (m, v)
            })
            .collect();
        let edge_trig: Vec<(f64, f64)> = (0..=n_ph).map(|j| (j as f64 * dphi).sin_cos()).collect();
        HalfVectorBins {
            n_o,
            n_th,
            n_ph,
            supersample: ss,
            cos_edges,
            dphi,
            point_trig,
            edge_trig,
        }
    }

    /// The bin's two edges and centre (trapezoid weights ¼, ½, ¼), so that every `wo` of the bin
    /// finds mass in the cells valid for it (the horizon in h-space moves with θo).
    fn outgoing(&self, k: usize) -> Vec<(DVec3, f64)> {
        [(0.0, 0.25), (0.5, 0.5), (1.0, 0.25)]
            .iter()
            .map(|&(x, w)| {
                let theta_o = ((k as f64 + x) / self.n_o as f64 * FRAC_PI_2).min(THETA_O_MAX);
                let (so, co) = theta_o.sin_cos();
                (DVec3::new(so, 0.0, co), w)
            })
            .collect()
    }

    /// Bin `k`'s weight per half-vector cell (row-major θh × φh): `∫ Y·cos θi` over the cell,
    /// refined where the horizon or a zero cell crosses it, with the floor below.
    fn weights<S: CellSource + ?Sized>(&self, table: &S, k: usize) -> Vec<f64> {
        let (n_th, n_ph, ss) = (self.n_th, self.n_ph, self.supersample);
        let wos = self.outgoing(k);
        let mut weights = vec![0.0f64; n_th * n_ph];
        let mut cos_mass = vec![0.0f64; n_th * n_ph];
        for i in 0..n_th {
            for j in 0..n_ph {
                let e = if self.horizon_crosses(&wos, i, j) {
                    self.cell_mass(table, &wos, i, j, 4 * ss)
                } else {
                    let e = self.cell_mass(table, &wos, i, j, ss);
                    if e.2 {
                        // On the edge of invalid or zero cells: refine.
                        self.cell_mass(table, &wos, i, j, 2 * ss)
                    } else {
                        e
                    }
                };
                weights[i * n_ph + j] = e.0;
                cos_mass[i * n_ph + j] = e.1;
            }
        }
        // Floor: a geometrically valid cell gets at least FLOOR × its θh ring's mean Y·cos
        // density, so a feature the points missed next to the horizon or an invalid cell is not
        // left to the defensive samples alone.
        for (wr, cr) in weights.chunks_mut(n_ph).zip(cos_mass.chunks(n_ph)) {
            let (sw, sc): (f64, f64) = (wr.iter().sum(), cr.iter().sum());
            if sw > 0.0 && sc > 0.0 {
                let density = sw / sc;
                for (w, c) in wr.iter_mut().zip(cr) {
                    *w = w.max(WEIGHT_FLOOR * density * c);
                }
            }
        }
        weights
    }

    /// Whether the horizon (for some `wo` of the bin) crosses cell `(i, j)`: its corners are
    /// valid for some `wo` and invalid for another.
    fn horizon_crosses(&self, wos: &[(DVec3, f64)], i: usize, j: usize) -> bool {
        let (mut valid, mut invalid) = (false, false);
        for ct in [self.cos_edges[i], self.cos_edges[i + 1]] {
            let st = (1.0 - ct * ct).max(0.0).sqrt();
            for (sp, cp) in [self.edge_trig[j], self.edge_trig[j + 1]] {
                let h = DVec3::new(st * cp, st * sp, ct);
                for &(wo, _) in wos {
                    let d = wo.dot(h);
                    if d > 0.0 && (2.0 * d * h - wo).z > 0.0 {
                        valid = true;
                    } else {
                        invalid = true;
                    }
                }
            }
        }
        valid && invalid
    }

    /// `(∫ Y·cos·4d, ∫ cos·4d, whether some points are zero and some not)` over cell `(i, j)` from
    /// `m × m` sub-sample points per `wo` of the bin.
    fn cell_mass<S: CellSource + ?Sized>(
        &self,
        table: &S,
        wos: &[(DVec3, f64)],
        i: usize,
        j: usize,
        m: usize,
    ) -> (f64, f64, bool) {
        let (c0, c1) = (self.cos_edges[i], self.cos_edges[i + 1]);
        let omega = (c0 - c1) * self.dphi;
        let trig = self
            .point_trig
            .iter()
            .find(|(mm, _)| *mm == m)
            .map(|(_, v)| &v[j * m..(j + 1) * m]);
        let (mut acc, mut cos_acc) = (0.0f64, 0.0f64);
        let (mut zero, mut nonzero) = (false, false);
        for s in 0..m {
            let ct = c0 + (c1 - c0) * (s as f64 + 0.5) / m as f64;
            let st = ((1.0 - ct) * (1.0 + ct)).max(0.0).sqrt();
            for t in 0..m {
                let (sp, cp) = match trig {
                    Some(v) => v[t],
                    None => ((j as f64 + (t as f64 + 0.5) / m as f64) * self.dphi).sin_cos(),
                };
                let h = DVec3::new(st * cp, st * sp, ct);
                for &(wo, w) in wos {
                    let d = wo.dot(h);
                    let wi = 2.0 * d * h - wo;
                    if d <= 0.0 || wi.z <= 0.0 {
                        zero = true;
                        continue;
                    }
                    // wo = (so, 0, co): the cell from h's geometry.
                    let g = HalfGeometry {
                        theta_h_bin: i,
                        cos_theta_h: ct,
                        sin_theta_h: st,
                        cos_phi: cp,
                        sin_phi: sp,
                        sin_theta_o: wo.x,
                        cos_theta_o: wo.z,
                        wo_dot_h: d,
                    };
                    let y = luminance(lookup::eval_with_geometry(
                        table,
                        None,
                        &g,
                        &self.cos_edges,
                        wi,
                        wo,
                    ));
                    if y > 0.0 {
                        nonzero = true;
                    } else {
                        zero = true;
                    }
                    acc += w * y * wi.z * 4.0 * d;
                    cos_acc += w * wi.z * 4.0 * d;
                }
            }
        }
        let k = omega / (m * m) as f64;
        (acc * k, cos_acc * k, zero && nonzero)
    }

    /// A bin's fixed-point CDFs from its cell weights.
    fn cdfs(&self, weights: &[f64]) -> BinCdfs {
        let (n_th, n_ph) = (self.n_th, self.n_ph);
        let rows: Vec<f64> = weights.chunks(n_ph).map(|r| r.iter().sum()).collect();
        let (marginal, has_mass) = match breakpoints_of::<u32>(&rows) {
            Some(c) => (c, true),
            None => (uniform_breakpoints(n_th), false),
        };
        let mut conditional = Vec::with_capacity(n_th * (n_ph - 1));
        for r in weights.chunks(n_ph) {
            conditional
                .extend(breakpoints_of::<u16>(r).unwrap_or_else(|| uniform_breakpoints(n_ph)));
        }
        BinCdfs {
            marginal,
            conditional,
            has_mass,
        }
    }
}
