//! Fixtures shared by the modules of the integration binary: the data folder (missing data is a
//! failure unless `SOFTPCA_ALLOW_SKIP=1`, then a skip printed past libtest's capture) and the one full-grid model set every MERL-grid
//! test uses, trained once per test binary run with the editor's own parameters and cached under
//! `target/softpca-test-cache` (later runs load it in well under a second).

#![allow(clippy::expect_used, clippy::unwrap_used)]

use brdf_core::sources::SourceKind;
use brdf_core::{merl::Grid, table::BrdfTable, table::TabulateOptions};
use softpca::models::ModelSet;
use softpca::train::train_cached;
use softpca::{setup::ModelRequest, setup::Models};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};

/// The `softpca` binary next to this test executable's parent (target/<profile>/softpca).
pub fn softpca_bin() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap();
    let bin = dir.join(format!("softpca{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.is_file(),
        "{} not found: `cargo test --workspace --release` builds it (or cargo build --release -p \
         softpca-cli first when running -p softpca-tests alone)",
        bin.display()
    );
    bin
}

/// The reference data folder. Missing data fails the test unless `SOFTPCA_ALLOW_SKIP=1`, and
/// then the skip is printed past libtest's capture (`brdf_core::skip`).
pub fn data_dir() -> Option<PathBuf> {
    brdf_core::skip::data_or_skip()
}

/// The tests' model cache (inside target/, outside git).
pub fn test_cache_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/softpca-test-cache")
}

/// A trained model set and the file it was cached in.
pub struct MerlModels {
    /// The set (bases, perceptual models, report).
    pub set: ModelSet,
    /// Its cache file.
    pub path: PathBuf,
}

/// The models trained on the 100 reference nets on the full MERL grid, with the editor's training
/// parameters (so `softpca::setup::ensure_models` finds the same cache entry).
pub fn merl_models() -> Option<&'static MerlModels> {
    static M: OnceLock<Option<MerlModels>> = OnceLock::new();
    M.get_or_init(|| {
        let data = data_dir()?;
        let source = softpca::setup::editor_source(&data, Grid::MERL);
        let params = softpca::setup::editor_train_params(&data);
        let cache = test_cache_dir();
        let (set, path, hit) =
            train_cached(&source, &params, Some(&cache), &mut |_| {}).expect("training");
        eprintln!(
            "models: {} ({})",
            path.display(),
            if hit { "cached" } else { "trained" }
        );
        Some(MerlModels { set, path })
    })
    .as_ref()
}

/// The editor's models on `grid` (the coarse grid or MERL's), opened for editing: trained once
/// per run of the binary into the tests' cache and shared by every module.
pub fn edit_models(grid: Grid) -> Option<&'static Models> {
    static COARSE: OnceLock<Option<Models>> = OnceLock::new();
    static MERL: OnceLock<Option<Models>> = OnceLock::new();
    let cell = if grid == Grid::MERL { &MERL } else { &COARSE };
    cell.get_or_init(|| {
        if grid == Grid::MERL {
            // The shared MERL-grid model set (trained once per run of the binary).
            merl_models()?;
        }
        let req = ModelRequest {
            data_dir: data_dir()?,
            grid,
            cache_dir: Some(test_cache_dir()),
            allow_training: true,
        };
        Some(Models::ensure(&req, &mut |m| eprintln!("models: {m}")).expect("models"))
    })
    .as_ref()
}

/// Tabulated tables by (material, cell count).
type TableCache = Mutex<HashMap<(String, usize), Arc<BrdfTable>>>;

/// A reference material tabulated from its neural BRDF on `grid` (once per run of the binary).
pub fn reference_table(name: &str, grid: Grid) -> Arc<BrdfTable> {
    static T: OnceLock<TableCache> = OnceLock::new();
    let key = (name.to_string(), grid.cell_count());
    let map = T.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(t) = map
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .get(&key)
    {
        return t.clone();
    }
    let src =
        brdf_core::sources::ReferenceSources::load(&data_dir().expect("data")).expect("sources");
    let t = Arc::new(
        src.tabulate_with(
            SourceKind::Nbrdf,
            name,
            grid,
            TabulateOptions {
                horizon_tolerance: 0.01,
            },
        )
        .expect("tabulate"),
    );
    map.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .insert(key, t.clone());
    t
}

/// The property tests' configuration: `cases` cases from a fixed seed, so that CI and every
/// machine draw the same cases (`PROPTEST_RNG_SEED` and `PROPTEST_CASES` draw others, to search
/// wider), no persisted failures and a short shrink budget (a shrink step re-runs edits).
pub fn proptest_config(cases: u32) -> proptest::test_runner::Config {
    use proptest::test_runner::{Config, RngSeed};
    let env = Config::default();
    Config {
        cases: if std::env::var_os("PROPTEST_CASES").is_some() {
            env.cases
        } else {
            cases
        },
        rng_seed: match env.rng_seed {
            RngSeed::Random => RngSeed::Fixed(0x5eed_50f7_bca0),
            fixed => fixed,
        },
        failure_persistence: None,
        max_shrink_iters: 64,
        ..env
    }
}
