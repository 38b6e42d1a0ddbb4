#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::chi2::{Chi2Options, chi2_test, polar_quadrature};
use super::rng::SplitMix64;
use super::*;
use crate::bxdf::Bxdf;
use crate::coords::dir_from_spherical;
use crate::nbrdf::NbrdfSet;
use crate::{table::TabulateOptions, table::tabulate};

fn nets() -> Option<NbrdfSet> {
    let d = crate::skip::data_or_skip()?;
    Some(NbrdfSet::load(d.join(crate::data::NBRDF_JSON)).unwrap())
}

fn table(set: &NbrdfSet, name: &str, grid: Grid) -> Arc<BrdfTable> {
    let net = set.get(name).unwrap();
    Arc::new(tabulate(
        net,
        grid,
        TabulateOptions {
            horizon_tolerance: 0.01,
        },
    ))
}

fn wo_at(theta_o_deg: f64) -> DVec3 {
    // An azimuth off the axes, so the rotation by φo is exercised.
    dir_from_spherical(theta_o_deg.to_radians(), 0.7)
}

/// A glossy analytic table: normalised Phong-like lobe in θh on a diffuse base, RGB tinted, with
/// an invalid band of cells (θd bin 3) to exercise the mask.
fn analytic_table(grid: Grid) -> BrdfTable {
    let mut cells = Vec::with_capacity(grid.cell_count());
    for flat in 0..grid.cell_count() {
        let c = grid.cell(flat);
        let a = grid.cell_angles(c);
        let lobe = 40.0 * a.theta_h_rad.cos().powi(200) as f32;
        let v = if c.theta_d_idx == 3 {
            [-1.0; 3]
        } else {
            [0.05 + lobe, 0.03 + 0.8 * lobe, 0.02 + 0.6 * lobe]
        };
        cells.push(v);
    }
    BrdfTable::from_rgb_cells(grid, &cells)
}

#[test]
fn sample_pdf_agree_and_lambert_albedo() {
    let rho = 0.6f32;
    let t = Arc::new(BrdfTable::constant(
        Grid::COARSE,
        [rho / std::f32::consts::PI; 3],
        None,
    ));
    let s = TableSampler::new(t, &SamplerOptions::default());
    let mut rng = SplitMix64::new(3);
    for theta in [0.0, 30.0, 60.0, 80.0] {
        let wo = wo_at(theta);
        let n = 100_000;
        let (mut sum, mut sum2) = (0.0, 0.0);
        for _ in 0..n {
            let Some(x) = s.sample(wo, rng.next_2d()) else {
                continue;
            };
            let p = s.pdf(wo, x.wi_local);
            assert!((p - x.pdf).abs() <= 1e-9 * p, "{p} vs {}", x.pdf);
            let w = x.weight()[0];
            sum += w;
            sum2 += w * w;
        }
        let mean = sum / n as f64;
        let se = ((sum2 / n as f64 - mean * mean).max(0.0) / n as f64).sqrt();
        assert!(
            (mean - rho as f64).abs() < 4.0 * se + 1e-3,
            "θo {theta}: {mean} ± {se}"
        );
    }
    // Below the horizon and degenerate inputs.
    assert!(s.sample(DVec3::new(0.0, 0.3, -0.9), [0.5, 0.5]).is_none());
    assert_eq!(s.pdf(DVec3::Z, DVec3::new(0.0, 0.3, -0.9)), 0.0);
    assert_eq!(s.pdf(DVec3::ZERO, DVec3::Z), 0.0);
    assert!(s.sample(DVec3::Z, [f64::NAN, 2.0]).is_some());
}

#[test]
fn analytic_table_passes_chi2_and_pdf_integrates_to_one() {
    let t = analytic_table(Grid::COARSE);
    let d = SamplingDistribution::build(&t, &SamplerOptions::default());
    for theta in [0.0, 45.0, 80.0] {
        let wo = wo_at(theta);
        let opts = Chi2Options {
            samples: 300_000,
            focus: Some(DVec3::new(-wo.x, -wo.y, wo.z)),
            ..Default::default()
        };
        let r = chi2_test(
            &|u| d.sample_direction(wo, u).map(|x| x.0),
            &|wi| d.pdf(wo, wi),
            &opts,
        );
        assert!(r.p_value > 0.01 / 3.0, "θo {theta}: {r:?}");
        assert!((r.pdf_integral - 1.0).abs() < 0.01, "θo {theta}: {r:?}");
    }
}

#[test]
fn all_invalid_table_falls_back_to_cosine() {
    let t = Arc::new(BrdfTable::invalid(Grid::COARSE));
    let s = TableSampler::new(t, &SamplerOptions::default());
    let wo = wo_at(40.0);
    let x = s.sample(wo, [0.3, 0.6]).unwrap();
    assert!((x.pdf - x.wi_local.z / PI).abs() < 1e-12);
    assert_eq!(x.value_rgb, [0.0; 3]);
}

#[test]
fn serde_round_trip_and_digest_check() {
    let t = Arc::new(analytic_table(Grid::new(16, 16, 32).unwrap()));
    let s = TableSampler::new(t.clone(), &SamplerOptions::default());
    let json = serde_json::to_string(s.distribution()).unwrap();
    let back: SamplingDistribution = serde_json::from_str(&json).unwrap();
    assert_eq!(&back, s.distribution());
    let s2 = TableSampler::with_distribution(t.clone(), back.clone()).unwrap();
    let wo = wo_at(20.0);
    for k in 0..100 {
        let u = [k as f64 / 100.0, (k * 37 % 100) as f64 / 100.0];
        assert_eq!(s.sample(wo, u), s2.sample(wo, u));
    }
    let mut other = (*t).clone();
    other.set_cell(5, Some([1.0, 2.0, 3.0]));
    assert!(matches!(
        TableSampler::with_distribution(Arc::new(other), back.clone()),
        Err(SamplingError::TableMismatch { .. })
    ));
    let mut broken = back;
    broken.marginal.pop();
    assert!(matches!(broken.validate(), Err(SamplingError::Invalid(_))));
}

#[test]
fn eval_is_the_tables_and_reciprocal() {
    let t = Arc::new(analytic_table(Grid::COARSE));
    let s = TableSampler::new(t.clone(), &SamplerOptions::default());
    let mut rng = SplitMix64::new(9);
    let mut checked = 0;
    for _ in 0..2000 {
        let wi = dir_from_spherical(rng.next_f64() * 1.5, rng.next_f64() * std::f64::consts::TAU);
        let wo = dir_from_spherical(rng.next_f64() * 1.5, rng.next_f64() * std::f64::consts::TAU);
        assert_eq!(s.eval(wo, wi), t.eval(wo, wi));
        // Reciprocity up to the nearest-cell boundary (φd ↔ φd ± π folds into the same bin
        // except within rounding of a bin edge).
        let look = t.lookup(wi, wo).unwrap();
        let x = t.grid().continuous_coords(look.angles);
        let near_edge = x.iter().any(|v| (v - v.round()).abs() < 1e-6);
        if !near_edge {
            assert_eq!(s.eval(wo, wi), s.eval(wi, wo));
            checked += 1;
        }
    }
    assert!(checked > 1900);
}

/// Mean and variance of the directional-albedo estimator (luminance) with `n` samples.
fn albedo_stats(
    n: usize,
    seed: u64,
    draw: &dyn Fn([f64; 2]) -> Option<[f64; 3]>,
) -> ([f64; 3], f64) {
    let mut rng = SplitMix64::new(seed);
    let mut sum = [0.0f64; 3];
    let (mut sy, mut sy2) = (0.0, 0.0);
    for _ in 0..n {
        let w = draw(rng.next_2d()).unwrap_or([0.0; 3]);
        for c in 0..3 {
            sum[c] += w[c];
        }
        let y = luminance([w[0] as f32, w[1] as f32, w[2] as f32]);
        sy += y;
        sy2 += y * y;
    }
    let nf = n as f64;
    let mean_y = sy / nf;
    (sum.map(|s| s / nf), sy2 / nf - mean_y * mean_y)
}

/// The reference materials: χ² for θo = 0°, 30°, 60°, 80° (Bonferroni over the 16 cases), the
/// pdf's integral, the sampled albedo against the table's quadrature albedo, and the variance
/// against cosine sampling (printed; chrome ≥ 10× lower, never worse).
#[test]
fn reference_materials_chi2_albedo_and_variance() {
    let Some(set) = nets() else { return };
    let materials = [
        "beige-fabric",
        "chrome",
        "blue-acrylic",
        "gold-metallic-paint",
    ];
    let thetas = [0.0, 30.0, 60.0, 80.0];
    let alpha = 0.01 / (materials.len() * thetas.len()) as f64;
    for name in materials {
        let t = table(&set, name, Grid::COARSE);
        let s = TableSampler::new(t.clone(), &SamplerOptions::default());
        for theta in thetas {
            let wo = wo_at(theta);
            let opts = Chi2Options {
                focus: Some(DVec3::new(-wo.x, -wo.y, wo.z)),
                ..Default::default()
            };
            let r = chi2_test(
                &|u| s.sample(wo, u).map(|x| x.wi_local),
                &|wi| s.pdf(wo, wi),
                &opts,
            );
            eprintln!(
                "{name} θo {theta}: χ² {:.1} dof {} p {:.3} ∫pdf {:.5} rejected {}",
                r.statistic, r.dof, r.p_value, r.pdf_integral, r.rejected
            );
            assert!(r.p_value > alpha, "{name} θo {theta}: {r:?}");
            assert!(
                (r.pdf_integral - 1.0).abs() < 0.01,
                "{name} θo {theta}: {r:?}"
            );

            let n = 1_000_000;
            let (ours, var_ours) = albedo_stats(n, 11, &|u| s.sample(wo, u).map(|x| x.weight()));
            let (_, var_cos) = albedo_stats(n, 11, &|u| {
                let (wi, p) = sample_cosine(u);
                let f = t.eval(wo, wi);
                Some(f.map(|v| v as f64 * wi.z / p))
            });
            // Independent reference: the table's f·cos θi integrated on a polar grid about the
            // mirror direction (BrdfTable::directional_albedo's cosine-stratified grid misses
            // chrome's lobe), per channel.
            let mirror = DVec3::new(-wo.x, -wo.y, wo.z);
            let quad: [f64; 3] = std::array::from_fn(|c| {
                polar_quadrature(
                    &|wi| {
                        if wi.z <= 0.0 {
                            0.0
                        } else {
                            t.eval(wo, wi)[c] as f64 * wi.z
                        }
                    },
                    mirror,
                    2000,
                    1024,
                )
            });
            let cos_quad = t.directional_albedo(wo, 1024);
            eprintln!(
                "  albedo sampled {:.5?} polar quadrature {:.5?} (cosine-stratified {:.5?}); variance (luminance, 1 sample) sampler {:.3e} cosine {:.3e} ratio {:.1}",
                ours,
                quad,
                cos_quad,
                var_ours,
                var_cos,
                var_cos / var_ours
            );
            let yq = luminance(quad.map(|v| v as f32));
            let ys = luminance(ours.map(|v| v as f32));
            assert!(
                (ys - yq).abs() <= 0.01 * yq,
                "{name} θo {theta}: {ys} vs {yq}"
            );
            assert!(var_ours <= var_cos * 1.05, "{name} θo {theta}");
            if name == "chrome" {
                assert!(var_cos >= 10.0 * var_ours, "{name} θo {theta}");
            }
        }
    }
}

/// `sample`'s value is `BrdfTable::eval` of its direction bit for bit (the sampler finds the cell
/// from the half vector it drew, `TableSampler::eval` by the cheaper frame), on the MERL grid
/// and a coarse one, for a sharp lobe and a broad one, at many outgoing directions.
#[test]
fn sampled_value_is_the_tables_eval_bit_for_bit() {
    let tables = [
        Arc::new(analytic_table(Grid::MERL)),
        Arc::new(analytic_table(Grid::COARSE)),
    ];
    for t in tables {
        let s = TableSampler::new(t.clone(), &SamplerOptions::default());
        let mut rng = SplitMix64::new(21);
        let mut n = 0;
        for _ in 0..400_000 {
            let wo = dir_from_spherical(rng.next_f64() * 1.55, rng.next_f64() * 6.3);
            if let Some(x) = s.sample(wo, rng.next_2d()) {
                assert_eq!(x.value_rgb, t.eval(wo, x.wi_local), "{wo} {:?}", x.wi_local);
                n += 1;
            }
            let wi = dir_from_spherical(rng.next_f64() * 1.55, rng.next_f64() * 6.3);
            assert_eq!(s.eval(wo, wi), t.eval(wo, wi), "{wi} {wo}");
        }
        assert!(n > 390_000, "{n}");
    }
}

/// A cell source that computes the analytic table's values on demand (no table behind it).
struct Computed(BrdfTable);

impl CellSource for Computed {
    fn grid(&self) -> Grid {
        self.0.grid()
    }
    fn cell_value(&self, flat: usize) -> Option<[f32; 3]> {
        // Read cell by cell through the trait, as an edited material is.
        self.0.cell_rgb(flat)
    }
}

/// `build_from` of a cell source equals `build` of the table with its values, bit for bit
/// (distribution, digest), and a `SourceSampler` draws what a `TableSampler` draws.
#[test]
fn a_cell_source_samples_exactly_like_the_table_of_its_values() {
    let t = analytic_table(Grid::COARSE);
    let opts = SamplerOptions::default();
    let from_table = SamplingDistribution::build(&t, &opts);
    let source = Computed(t.clone());
    let from_source = SamplingDistribution::build_from(&source, &opts);
    assert_eq!(source.digest(), t.digest());
    assert_eq!(
        serde_json::to_string(&from_source).unwrap(),
        serde_json::to_string(&from_table).unwrap()
    );
    let ts = TableSampler::new(Arc::new(t), &opts);
    let ss = SourceSampler::new(source, &opts);
    let mut rng = SplitMix64::new(7);
    let mut drawn = 0;
    for i in 0..20_000 {
        let wo = wo_at((i % 89) as f64);
        let u = [rng.next_f64(), rng.next_f64()];
        let (a, b) = (ts.sample(wo, u), ss.sample(wo, u));
        assert_eq!(a, b, "wo {wo:?} u {u:?}");
        if let Some(s) = a {
            drawn += 1;
            assert_eq!(ts.pdf(wo, s.wi_local), ss.pdf(wo, s.wi_local));
            assert_eq!(ts.eval(wo, s.wi_local), ss.eval(wo, s.wi_local));
        }
    }
    assert!(drawn > 15_000, "{drawn}");
}
