//! The perceptual stage on the real data: Serrano's networks and reference values, our
//! attribute networks in both bases, the SVM frontiers, the convex hulls, navigation between the
//! bases, the model-file round trip and `softpca attributes`.
//!
//! Uses the full-grid model set of `pca.rs` (trained once by `train_cached`, which also trains
//! the perceptual models, and kept under `target/softpca-test-cache`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use softpca::Attribute;
use softpca::BasisKind;
use softpca::models::ModelSet;
use softpca_basis::serrano_data::SerranoPaths;
use softpca_basis::{basis::Coefficients, basis::PerBasis};
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;
use softpca_perceptual::hull::ConvexHull;
use softpca_perceptual::models::PerceptualModels;
use softpca_perceptual::networks::AttributeNetworks;
use softpca_perceptual::serrano;
use softpca_perceptual::{
    navigation, navigation::Landing, navigation::NavigationMethod, navigation::Navigator,
};
use softpca_perceptual::{rbf, rbf::ParamGuard, rbf::RbfParams};
use std::process::Command;

use crate::common::data_dir;

use crate::common::MerlModels as Loaded;

fn models() -> Option<&'static Loaded> {
    crate::common::merl_models()
}

fn perceptual(l: &Loaded) -> &PerceptualModels {
    l.set
        .perceptual
        .as_ref()
        .expect("train_cached attaches the perceptual models")
}

fn rmse_14(nets: &AttributeNetworks, xs: &[[f64; 5]], ys: &[[f64; ATTRIBUTE_COUNT]]) -> f64 {
    let mut total = 0.0;
    for a in Attribute::ALL {
        let se: f64 = xs
            .iter()
            .zip(ys)
            .map(|(x, y)| (nets.predict_one(a, x) - y[a.index()]).powi(2))
            .sum();
        total += (se / xs.len() as f64).sqrt();
    }
    total / ATTRIBUTE_COUNT as f64
}

#[test]
fn serrano_networks_reproduce_their_reference_values() {
    let Some(data) = data_dir() else { return };
    let p = SerranoPaths::new(&data);
    let nets = AttributeNetworks::serrano(&p.rbf_models()).unwrap();
    let cases = serrano::load_rbf_reference(&p.rbf_reference()).unwrap();
    let mut worst = 0.0f64;
    for c in &cases {
        let z = nets.predict(&c.x);
        for (zk, ok) in z.iter().zip(&c.outputs) {
            worst = worst.max((zk - ok).abs());
        }
    }
    eprintln!("worst deviation from rbf_reference_values.json: {worst:e}");
    assert!(worst <= 1e-9, "{worst:e}");
}

#[test]
fn serrano_networks_give_the_same_error_on_our_coordinates() {
    let Some(l) = models() else { return };
    let data = data_dir().unwrap();
    let p = SerranoPaths::new(&data);
    let nets = AttributeNetworks::serrano(&p.rbf_models()).unwrap();
    let training = serrano::load_training_matrix(&p.training_matrix()).unwrap();
    let per = perceptual(l);
    let mut ours = Vec::new();
    let mut theirs = Vec::new();
    let mut ys = Vec::new();
    for row in &training {
        let r = per
            .rated
            .iter()
            .find(|r| r.id == row.id)
            .expect("every training row is rated");
        ours.push(r.x(BasisKind::Full));
        theirs.push(row.x);
        ys.push(row.attributes);
    }
    assert_eq!(ours.len(), 346);
    let e_ours = rmse_14(&nets, &ours, &ys);
    let e_theirs = rmse_14(&nets, &theirs, &ys);
    eprintln!("Serrano's nets: {e_theirs:.4} on their coordinates, {e_ours:.4} on ours");
    assert!((e_theirs - 0.1298).abs() < 5e-4, "{e_theirs}");
    assert!((e_ours - e_theirs).abs() < 0.003, "{e_ours} vs {e_theirs}");
}

#[test]
fn our_attribute_networks_generalise_in_both_bases() {
    let Some(l) = models() else { return };
    let per = perceptual(l);
    for (kind, bound) in [(BasisKind::Full, 0.135), (BasisKind::Soft, 0.140)] {
        let rows: Vec<_> = per.rated.iter().filter(|r| r.ratings.is_some()).collect();
        let x = ndarray::Array2::from_shape_fn((rows.len(), 5), |(i, k)| rows[i].x(kind)[k]);
        let y = ndarray::Array2::from_shape_fn((rows.len(), ATTRIBUTE_COUNT), |(i, a)| {
            rows[i].ratings.unwrap()[a]
        });
        let rep = per
            .report
            .attributes
            .iter()
            .find(|a| a.basis == kind)
            .unwrap();
        // An independent 5-fold estimate with the chosen hyperparameters and another seed.
        let p = RbfParams::new(rep.n_centres, rep.sigma)
            .ridge(rep.ridge)
            .seed(99)
            .check()
            .unwrap();
        let cv = rbf::k_fold(&p, x.view(), y.view(), 5, 77).unwrap();
        eprintln!(
            "{kind}: {} centres σ {}: stored 10-fold {:.4}, fresh 5-fold {:.4}",
            rep.n_centres, rep.sigma, rep.kfold.mean_rmse, cv.mean_rmse
        );
        assert!(cv.mean_rmse < bound, "{kind}: {}", cv.mean_rmse);
        // Better than predicting every attribute's mean.
        let mean_rmse: f64 = (0..ATTRIBUTE_COUNT)
            .map(|a| {
                let col = y.column(a);
                let m = col.mean().unwrap();
                (col.iter().map(|v| (v - m).powi(2)).sum::<f64>() / col.len() as f64).sqrt()
            })
            .sum::<f64>()
            / ATTRIBUTE_COUNT as f64;
        assert!(
            cv.mean_rmse < 0.8 * mean_rmse,
            "{} vs constant {}",
            cv.mean_rmse,
            mean_rmse
        );
        // The stored networks predict glossy well in-sample (r ≥ 0.85 in the report's figures).
        let nets = per.networks(kind);
        let g: Vec<f64> = rows
            .iter()
            .map(|r| nets.predict_one(Attribute::Glossy, &r.x(kind)))
            .collect();
        let t: Vec<f64> = rows
            .iter()
            .map(|r| r.ratings.unwrap()[Attribute::Glossy.index()])
            .collect();
        assert!(softpca_basis::serrano_coords::pearson(&g, &t) > 0.85);
    }
}

#[test]
fn frontiers_separate_diffuse_from_specular() {
    let Some(l) = models() else { return };
    let per = perceptual(l);
    for kind in [BasisKind::Full, BasisKind::Soft] {
        let f = &per.frontier[kind];
        let (mut ok, mut n) = (0, 0);
        for r in per.rated.iter().filter(|r| r.from_table) {
            n += 1;
            ok += usize::from(f.is_specular(&r.x(kind)) == (r.specularity >= 0.4));
        }
        eprintln!("{kind} frontier agrees with the table specularity on {ok}/{n} MERL materials");
        assert!(ok as f64 >= 0.9 * n as f64);
        let rep = per
            .report
            .frontiers
            .iter()
            .find(|r| r.basis == kind)
            .unwrap();
        assert!(rep.kfold.balanced_accuracy > 0.85, "{:?}", rep.kfold);
    }
}

#[test]
fn hulls_contain_every_training_point_and_exclude_a_far_one() {
    let Some(l) = models() else { return };
    let per = perceptual(l);
    for kind in [BasisKind::Full, BasisKind::Soft] {
        let h = &per.hull[kind];
        let mut n = 0;
        for r in per.rated.iter().filter(|r| r.ratings.is_some()) {
            assert!(
                h.contains(&r.x(kind), ConvexHull::TOLERANCE),
                "{} outside",
                r.name
            );
            n += 1;
        }
        assert_eq!(n, 346);
        let far = [5.0, 5.0, 5.0, 5.0, 5.0];
        assert!(!h.contains(&far, ConvexHull::TOLERANCE));
        let p = h.project(&far);
        assert!(h.contains(&p.point, ConvexHull::TOLERANCE) && p.distance > 1.0);
        eprintln!("{kind} hull: {} facets", h.facet_count());
    }
}

#[test]
fn navigation_of_a_diffuse_material_lands_near_its_own_projection() {
    let Some(l) = models() else { return };
    let per = perceptual(l);
    let set = &l.set;
    let nav = Navigator {
        bases: PerBasis::new(&set.full, &set.soft),
        models: &per.navigation,
        hulls: PerBasis::new(Some(&per.hull.full), Some(&per.hull.soft)),
    };
    for name in ["white-fabric", "beige-fabric", "blue-fabric"] {
        let r = per.rated.iter().find(|r| r.name == name).unwrap();
        assert!(r.specularity < 0.4, "{name} is diffuse");
        for method in [NavigationMethod::Affine, NavigationMethod::Reproject] {
            // full → soft: compared with the soft projection of the original table.
            let n = nav
                .navigate(BasisKind::Full, &r.full, method, Landing::RelaxConstraints)
                .unwrap();
            let d: f64 = n
                .coefficients
                .pcl()
                .iter()
                .zip(r.soft.pcl())
                .map(|(a, b)| ((a - b) / 100.0).powi(2))
                .sum::<f64>()
                .sqrt();
            let e = navigation::table_level_error(&set.soft, &r.soft, &set.soft, &n.coefficients)
                .unwrap();
            eprintln!("{name} full→soft ({method}): pcL/100 distance {d:.3}, table log RMS {e:.3}");
            assert!(e < 0.25, "{name} {method}: {e}");
            // The way back lands near where it started (reprojecting a soft reconstruction).
            let back = nav
                .navigate(
                    BasisKind::Soft,
                    &n.coefficients,
                    method,
                    Landing::RelaxConstraints,
                )
                .unwrap();
            let e2 =
                navigation::table_level_error(&set.full, &r.full, &set.full, &back.coefficients)
                    .unwrap();
            assert!(e2 < 0.3, "{name} round trip {method}: {e2}");
        }
        // The closed form equals the table path.
        let a = nav
            .navigate(
                BasisKind::Full,
                &r.full,
                NavigationMethod::Affine,
                Landing::RelaxConstraints,
            )
            .unwrap();
        let b = navigation::reproject(&set.full, &set.soft, &r.full).unwrap();
        for k in 0..5 {
            for ch in 0..3 {
                let (x, y) = (a.coefficients.rgb()[k][ch], b.rgb()[k][ch]);
                assert!(
                    (x - y).abs() < 1e-3 * (1.0 + y.abs()),
                    "{name} PC{k} ch{ch}: {x} vs {y}"
                );
            }
        }
    }
}

#[test]
fn perceptual_models_survive_the_model_file() {
    let Some(l) = models() else { return };
    let per = perceptual(l);
    let back = ModelSet::load(&l.path).unwrap();
    let bp = back.perceptual.as_ref().unwrap();
    bp.validate().unwrap();
    // Compared through JSON, where a NaN figure of the report (`null`) equals itself.
    assert_eq!(
        serde_json::to_value(bp).unwrap(),
        serde_json::to_value(per).unwrap()
    );
    assert_eq!(bp.attributes, per.attributes);
    assert_eq!(bp.hull.full, per.hull.full);
    assert_eq!(bp.frontier.soft, per.frontier.soft);
    let x = [0.2, -0.3, 0.1, 0.05, -0.1];
    for kind in [BasisKind::Full, BasisKind::Soft] {
        assert_eq!(
            bp.networks(kind).predict(&x),
            per.networks(kind).predict(&x)
        );
        assert_eq!(
            bp.frontier[kind].decision(&x),
            per.frontier[kind].decision(&x)
        );
    }
    let c = Coefficients::from_pcl_grey([30.0, -20.0, 10.0, 5.0, 3.0]);
    assert_eq!(
        bp.navigation.affine.full_to_soft.apply(&c),
        per.navigation.affine.full_to_soft.apply(&c)
    );
}

#[test]
fn attributes_command_evaluates_the_networks() {
    let Some(l) = models() else { return };
    let exe = std::env::current_exe().unwrap();
    let bin = exe.parent().unwrap().parent().unwrap().join("softpca");
    assert!(bin.is_file(), "build the CLI first: {}", bin.display());
    let pcl = "32.97,-21.90,23.12,37.19,30.76";
    let out = Command::new(&bin)
        .args([
            "attributes",
            "--pcl",
            pcl,
            "--basis",
            "soft",
            "--json",
            "--models",
        ])
        .arg(&l.path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let per = perceptual(l);
    let x = [0.3297, -0.2190, 0.2312, 0.3719, 0.3076];
    let expect = per.networks(BasisKind::Soft).predict(&x);
    for a in Attribute::ALL {
        let got = v["attributes"][a.key()].as_f64().unwrap();
        assert!((got - expect[a.index()]).abs() < 1e-12, "{a}");
    }
    assert!(v["svm_verdict"].is_string());
    // Bad input: one clear error line, non-zero exit.
    let bad = Command::new(&bin)
        .args(["attributes", "--pcl", "1,2,3", "--models"])
        .arg(&l.path)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("five"));
}
