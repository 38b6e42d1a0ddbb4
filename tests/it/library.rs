//! The library as a renderer author uses it: the curated root, models found without the data
//! folder (`Models::from_cache`, `Models::from_file`), a model file's header read on its own.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::{edit_models, reference_table, test_cache_dir};
use brdf_core::bxdf::Bxdf;
use brdf_core::merl::Grid;
use softpca::{Attribute, EditOptions, EditSession, setup::Models, setup::SetupError};
use softpca::{models::ModelError, models::ModelSet};

/// The same edit on two `Models` gives the same material, bit for bit.
fn same_edit(a: &Models, b: &Models) {
    let table = reference_table("beige-fabric", Grid::COARSE);
    let mut sa = EditSession::new(a.edit.clone(), table.clone(), EditOptions::default()).unwrap();
    let mut sb = EditSession::new(b.edit.clone(), table, EditOptions::default()).unwrap();
    let oa = sa.edit(Attribute::Glossy, 0.6).unwrap();
    let ob = sb.edit(Attribute::Glossy, 0.6).unwrap();
    assert_eq!(oa.after, ob.after);
    assert_eq!(oa.state.coefficients, ob.state.coefficients);
    assert!(
        (oa.after[Attribute::Glossy] - 0.6).abs() < 0.05,
        "glossy {}",
        oa.after[Attribute::Glossy]
    );
}

#[test]
fn models_load_from_the_cache_and_from_a_file_without_the_data_folder() {
    let Some(ensured) = edit_models(Grid::COARSE) else {
        return;
    };
    // `ensure` stored where the set came from; `from_cache` finds it by that alone.
    let origin = ensured.report.origin.clone().expect("origin stored");
    assert_eq!(origin.grid, Grid::COARSE);
    assert_eq!(origin.training_revision, softpca::train::TRAINING_REVISION);
    let cached = Models::from_cache(Grid::COARSE, Some(&test_cache_dir())).unwrap();
    assert_eq!(cached.path, ensured.path);
    assert!(!cached.trained);
    same_edit(ensured, &cached);
    let file = Models::from_file(&ensured.path).unwrap();
    same_edit(ensured, &file);
    // The header alone says the same as the whole file.
    let summary = ModelSet::summary(&ensured.path).unwrap();
    assert_eq!(summary.grid, Grid::COARSE);
    assert!(summary.has_perceptual);
    assert_eq!(&summary.report, file.report.as_ref());
}

#[test]
fn from_cache_skips_sets_of_other_origins_and_names_the_folder_it_searched() {
    let Some(ensured) = edit_models(Grid::COARSE) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // Empty folder.
    match Models::from_cache(Grid::COARSE, Some(dir.path())) {
        Err(SetupError::Missing {
            grid,
            dir: searched,
        }) => {
            assert_eq!(grid, Grid::COARSE);
            assert_eq!(searched, dir.path());
        }
        other => panic!("expected Missing, got {other:?}"),
    }
    // A copy of the set without its origin (as files written before it was stored) is not
    // taken for the editor's models.
    let mut set = ModelSet::load(&ensured.path).unwrap();
    set.report.origin = None;
    set.save(&dir.path().join("old.spca")).unwrap();
    assert!(matches!(
        Models::from_cache(Grid::COARSE, Some(dir.path())),
        Err(SetupError::Missing { .. })
    ));
    // With the origin it is found; a request for another grid does not take it.
    let set = ModelSet::load(&ensured.path).unwrap();
    assert!(set.report.origin.is_some());
    set.save(&dir.path().join("new.spca")).unwrap();
    let found = Models::from_cache(Grid::COARSE, Some(dir.path())).unwrap();
    assert_eq!(found.path, dir.path().join("new.spca"));
    assert!(matches!(
        Models::from_cache(Grid::MERL, Some(dir.path())),
        Err(SetupError::Missing { .. })
    ));
    // A truncated file: the header reader says so, naming the file.
    let bytes = std::fs::read(&ensured.path).unwrap();
    let cut = dir.path().join("cut.spca");
    std::fs::write(&cut, &bytes[..bytes.len().min(4096)]).unwrap();
    match ModelSet::summary(&cut) {
        Err(ModelError::Truncated { path, .. }) => assert_eq!(path, cut),
        other => panic!("expected Truncated, got {other:?}"),
    }
    std::fs::write(
        &cut,
        b"not a model file at all, but long enough to hold a prefix",
    )
    .unwrap();
    assert!(matches!(
        ModelSet::summary(&cut),
        Err(ModelError::NotAModelFile { .. })
    ));
}

/// The edited material as a BRDF reads, cell for cell, what the table of the state holds, with
/// nearest and trilinear lookups, and its sampler draws what the table's sampler draws.
#[test]
fn the_edited_brdf_is_the_table_of_the_state_without_building_it() {
    use brdf_core::sampling::{SamplerOptions, TableSampler, rng::SplitMix64};
    use brdf_core::table::CellSource;
    use brdf_core::{table::Interpolation, table::IsotropicBrdf};
    let Some(m) = edit_models(Grid::COARSE) else {
        return;
    };
    let table = reference_table("blue-acrylic", Grid::COARSE);
    let mut s = EditSession::new(m.edit.clone(), table, EditOptions::default()).unwrap();
    // The original first (no edit in effect), then an edit that switches nothing and one that
    // makes it metallic.
    let mut states = vec![s.current().clone()];
    s.edit(Attribute::Glossy, 0.3).unwrap();
    states.push(s.current().clone());
    s.edit(Attribute::Metallic, 0.7).unwrap();
    states.push(s.current().clone());
    let g = Grid::COARSE;
    for state in &states {
        let (tab, _) = s.table_of(state);
        let f = s.brdf_of(state);
        let mut valid = 0;
        for flat in 0..g.cell_count() {
            assert_eq!(f.cell_value(flat), tab.cell_rgb(flat), "cell {flat}");
            let a = g.cell_angles(g.cell(flat));
            assert_eq!(
                f.eval_angles(a),
                tab.eval_angles_with(a, Interpolation::Nearest)
            );
            valid += usize::from(tab.cell_rgb(flat).is_some());
        }
        assert!(valid > g.cell_count() / 2, "{valid} valid cells");
        // Trilinear between cell centres (not at the corners, where it is the nearest value).
        let tri = f.with_interpolation(Interpolation::Trilinear);
        let mut rng = SplitMix64::new(3);
        for _ in 0..2_000 {
            let a = brdf_core::merl::CellAngles {
                theta_h_rad: rng.next_f64() * std::f64::consts::FRAC_PI_2,
                theta_d_rad: rng.next_f64() * std::f64::consts::FRAC_PI_2,
                phi_d_rad: rng.next_f64() * std::f64::consts::PI,
            };
            assert_eq!(
                tri.eval_angles(a),
                tab.eval_angles_with(a, Interpolation::Trilinear)
            );
        }
        // Sampling: same directions, densities and values as the table's sampler.
        let opts = SamplerOptions::default();
        let ts = TableSampler::new(std::sync::Arc::new(tab), &opts);
        let ss = f.sampler(&opts);
        for i in 0..3_000 {
            let wo = brdf_core::coords::dir_from_spherical((i % 85) as f64 * 0.0175, 0.4);
            let u = [rng.next_f64(), rng.next_f64()];
            let (a, b) = (ts.sample(wo, u), ss.sample(wo, u));
            assert_eq!(a, b);
            if let Some(x) = a {
                assert_eq!(ts.pdf(wo, x.wi_local), ss.pdf(wo, x.wi_local));
            }
        }
    }
}
