//! The bases on the real data: pcL against Serrano et al.'s published coordinates, soft vs
//! full reconstruction errors, the specularity measure on the 100 MERL materials, and the model
//! file on a full-size set.
//!
//! The full-grid (90×90×180) set is trained once through `train_cached` and kept under
//! `target/softpca-test-cache`, so later runs load it in well under a second.

#![allow(clippy::expect_used, clippy::unwrap_used)]

use softpca::BasisKind;
use softpca::models::ModelSet;
use softpca_basis::basis::NUM_COORDS;
use softpca_basis::{serrano_coords::SerranoReference, serrano_coords::agreement};
use softpca_basis::{
    specularity::SPECULARITY_THRESHOLD, specularity::specularity_from_coefficients,
};

use crate::common::data_dir;

fn projections(data: &std::path::Path) -> std::path::PathBuf {
    data.join("serrano2016/serrano2016_projections_Lab_L.csv")
}

fn merl_models() -> Option<&'static ModelSet> {
    crate::common::merl_models().map(|m| &m.set)
}

#[test]
fn pcl_agrees_with_serrano_on_every_pc() {
    let Some(set) = merl_models() else { return };
    let data = data_dir().expect("data");
    let names: Vec<String> = set
        .report
        .coords_full
        .iter()
        .map(|(n, _)| n.clone())
        .collect();
    let reference = SerranoReference::load(&projections(&data), &names).expect("projections");
    assert_eq!(
        reference.materials.len(),
        94,
        "Serrano names 94 MERL materials"
    );
    // Recompute from the stored coordinates (independently of the stored report).
    let a = agreement(&set.report.coords_full, &reference, None);
    eprintln!("pcL correlation per PC: {:?}", a.pcl_correlation);
    eprintln!("Y correlation per PC:   {:?}", a.y_correlation);
    // PCs 1–4 are held to ≥ 0.99; PC5 to a lower bound, after the PC5 subspace alignment: a few
    // materials' reference nets differ from the measurements Serrano used (see the report).
    for k in 0..NUM_COORDS {
        let bound = if k + 1 == NUM_COORDS { 0.985 } else { 0.99 };
        assert!(
            a.pcl_correlation[k] >= bound,
            "PC{} pcL correlation {:.4} < {bound} ({:?})",
            k + 1,
            a.pcl_correlation[k],
            a.pcl_correlation
        );
        // Same scale as Serrano's: the least-squares slope in Y space is close to 1.
        assert!(
            (a.y_slope[k] - 1.0).abs() < 0.05,
            "PC{} slope {}",
            k + 1,
            a.y_slope[k]
        );
    }
    // The recorded alignment is what the basis did.
    assert!(matches!(
        set.full.meta().sign_reference,
        softpca_basis::basis::SignReference::SerranoPcl { materials: 94, .. }
    ));
}

#[test]
fn soft_basis_represents_diffuse_materials_better_and_full_the_specular_ones() {
    let Some(set) = merl_models() else { return };
    let errors = &set.report.errors;
    assert_eq!(errors.len(), 100);
    let diffuse: Vec<_> = errors
        .iter()
        .filter(|e| e.specularity < SPECULARITY_THRESHOLD)
        .collect();
    let clearly_specular: Vec<_> = errors.iter().filter(|e| e.specularity >= 2.0).collect();
    assert!(diffuse.len() >= 10, "{} diffuse materials", diffuse.len());
    for e in &diffuse {
        assert!(
            e.soft < e.full,
            "{}: soft {} vs full {}",
            e.name,
            e.soft,
            e.full
        );
    }
    let mut ratios: Vec<f64> = diffuse.iter().map(|e| e.soft / e.full).collect();
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    assert!(
        median <= 0.5,
        "median soft/full error on diffuse materials {median}"
    );
    for e in &clearly_specular {
        assert!(
            e.full < e.soft,
            "{}: full {} vs soft {}",
            e.name,
            e.full,
            e.soft
        );
    }
}

#[test]
fn specularity_separates_matte_from_glossy_materials() {
    let Some(set) = merl_models() else { return };
    let spec = |n: &str| {
        set.report
            .specularities
            .iter()
            .find(|(m, _)| m == n)
            .map(|(_, s)| *s)
            .unwrap_or_else(|| panic!("{n} missing"))
    };
    // The paper's claim (§4.1): fabrics and other matte materials below 0.4 ...
    for n in [
        "white-fabric",
        "blue-fabric",
        "beige-fabric",
        "black-fabric",
        "pink-felt",
        "polyurethane-foam",
    ] {
        assert!(spec(n) < 0.4, "{n}: {}", spec(n));
    }
    // ... plastics, paints and metals above.
    for n in [
        "red-specular-plastic",
        "green-plastic",
        "white-paint",
        "chrome",
        "steel",
        "alum-bronze",
        "gold-metallic-paint",
    ] {
        assert!(spec(n) > 0.4, "{n}: {}", spec(n));
    }
    let members = &set.report.soft_members;
    assert!(members.iter().any(|m| m == "white-fabric"));
    assert!(!members.iter().any(|m| m == "red-specular-plastic"));
    assert_eq!(set.soft.materials(), members.as_slice());
    // Sorted ascending, 100 entries.
    assert_eq!(set.report.specularities.len(), 100);
    assert!(
        set.report
            .specularities
            .windows(2)
            .all(|w| w[0].1 <= w[1].1)
    );
    // The cheap, exact specularity from coordinates agrees with the one of the reconstructed table.
    let msd = set.full.meta().most_significant.expect("direction");
    for (name, c) in set.report.coords_full.iter().take(10) {
        let exact = specularity_from_coefficients(&set.full, c).expect("spec");
        let table = set.full.reconstruct(c);
        let via = softpca_basis::specularity::specularity(&table, &msd).expect("spec");
        assert!(
            (exact - via).abs() <= 1e-4 * (1.0 + via),
            "{name}: {exact} vs {via}"
        );
    }
}

#[test]
fn full_size_model_file_round_trip_and_reconstruction_validity() {
    let Some(set) = merl_models() else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("m.spca");
    set.save(&path).expect("save");
    let back = ModelSet::load(&path).expect("load");
    assert_eq!(back.full.meta(), set.full.meta());
    assert_eq!(back.report, set.report);
    let (name, c) = &set.report.coords_full[0];
    for kind in [BasisKind::Full, BasisKind::Soft] {
        let t = back.basis(kind).reconstruct(c);
        assert_eq!(t, set.basis(kind).reconstruct(c), "{name} {kind}");
        let mask = set.basis(kind).valid_mask();
        for (i, v) in t.values().iter().enumerate() {
            let cell = i % t.cell_count();
            assert!(v.is_finite());
            assert!(
                if mask[cell] { *v >= 0.0 } else { *v == -1.0 },
                "cell {cell}: {v}"
            );
        }
    }
    // Truncating the big file gives a typed error.
    let bytes = std::fs::read(&path).expect("read");
    std::fs::write(&path, &bytes[..bytes.len() / 3]).expect("write");
    assert!(matches!(
        ModelSet::load(&path),
        Err(softpca::models::ModelError::Truncated { .. })
    ));
}
