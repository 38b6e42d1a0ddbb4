//! The library as a renderer author uses it: the curated root, models found without the data
//! folder (`Models::from_cache`, `Models::from_file`), a model file's header read on its own.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::{edit_models, reference_table, test_cache_dir};
use brdf_core::Grid;
use softpca::models::{ModelError, ModelSet};
use softpca::{Attribute, EditOptions, EditSession, Models, SetupError};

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
