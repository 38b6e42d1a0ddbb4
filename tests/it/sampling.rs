//! `brdf_core::sampling` on an *edited* table (softpca's `EditSession`; brdf-core cannot depend
//! on softpca): the χ² test of `sample` against `pdf` at θo = 0°, 30°, 60°, 80° (Bonferroni over
//! the four), `pdf` integrating to 1 ± 1 %, and the sampled directional albedo against an
//! independent polar quadrature of the table within 1 %.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use brdf_core::bxdf::Bxdf;
use brdf_core::glam::DVec3;
use brdf_core::sampling::chi2::{Chi2Options, chi2_test, polar_quadrature};
use brdf_core::sampling::rng::SplitMix64;
use brdf_core::sampling::{LUMINANCE, SamplerOptions, TableSampler};
use brdf_core::sources::SourceKind;
use brdf_core::{merl::Grid, table::TabulateOptions};
use softpca::Attribute;
use softpca::{EditOptions, EditSession};
use softpca::{setup::ModelRequest, setup::Models};
use std::sync::Arc;

use crate::common::{data_dir, test_cache_dir};

#[test]
fn edited_table_sampler_passes_chi2_and_albedo() {
    let Some(data) = data_dir() else { return };
    let req = ModelRequest {
        data_dir: data.clone(),
        grid: Grid::COARSE,
        cache_dir: Some(test_cache_dir()),
        allow_training: true,
    };
    let models = Models::ensure(&req, &mut |m| eprintln!("models: {m}")).expect("models");
    let src = brdf_core::sources::ReferenceSources::load(&data).expect("sources");
    let original = src
        .tabulate_with(
            SourceKind::Nbrdf,
            "blue-acrylic",
            Grid::COARSE,
            TabulateOptions {
                horizon_tolerance: 0.01,
            },
        )
        .expect("tabulate");
    let mut s = EditSession::new(
        models.edit.clone(),
        Arc::new(original),
        EditOptions::default(),
    )
    .unwrap();
    let g0 = s.attributes()[Attribute::Glossy.index()];
    s.edit(Attribute::Glossy, (g0 - 0.25).clamp(0.0, 1.0))
        .expect("edit");
    let (edited, _) = s.table();
    let table = Arc::new(edited);
    let sampler = TableSampler::new(table.clone(), &SamplerOptions::default());
    let alpha = 0.01 / 4.0;
    for theta_deg in [0.0f64, 30.0, 60.0, 80.0] {
        let t = theta_deg.to_radians();
        let wo = DVec3::new(t.sin() * 0.8, t.sin() * 0.6, t.cos());
        let mirror = DVec3::new(-wo.x, -wo.y, wo.z);
        let r = chi2_test(
            &|u| sampler.sample(wo, u).map(|x| x.wi_local),
            &|wi| sampler.pdf(wo, wi),
            &Chi2Options {
                focus: Some(mirror),
                ..Default::default()
            },
        );
        eprintln!(
            "edited blue-acrylic θo {theta_deg}: χ² {:.1} dof {} p {:.3} ∫pdf {:.5}",
            r.statistic, r.dof, r.p_value, r.pdf_integral
        );
        assert!(r.p_value > alpha, "θo {theta_deg}: {r:?}");
        assert!((r.pdf_integral - 1.0).abs() < 0.01, "θo {theta_deg}: {r:?}");

        let lum = |f: [f32; 3]| -> f64 { (0..3).map(|c| LUMINANCE[c] * f[c] as f64).sum() };
        let reference = polar_quadrature(
            &|wi| {
                if wi.z <= 0.0 {
                    0.0
                } else {
                    lum(table.eval(wo, wi)) * wi.z
                }
            },
            mirror,
            2000,
            1024,
        );
        let mut rng = SplitMix64::new(3);
        let n = 1_000_000;
        let mut est = 0.0;
        for _ in 0..n {
            if let Some(x) = sampler.sample(wo, rng.next_2d()) {
                let w = x.weight();
                est += (0..3).map(|c| LUMINANCE[c] * w[c]).sum::<f64>() / n as f64;
            }
        }
        eprintln!("  albedo (luminance): sampled {est:.5}, quadrature {reference:.5}");
        assert!(
            (est - reference).abs() <= 0.01 * reference,
            "θo {theta_deg}"
        );
    }
}
