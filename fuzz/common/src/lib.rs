//! Fixtures shared by the fuzz targets (`fuzz/fuzz_targets/`) and the seed generator
//! (`make-seeds`): the reference data, the session fixture's editing models (trained once and cached like
//! the integration tests'), a tiny model set for seeds, and the checksum fix-up that lets the
//! fuzzer get past a model file's checksum.

use brdf_core::sources::SourceKind;
use brdf_core::{merl::Grid, table::BrdfTable, table::TabulateOptions};
use softpca::models::ModelSet;
use softpca::{EditOptions, EditSession};
use softpca::{setup::ModelRequest, setup::Models};
use softpca_edit::session::SavedSession;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

/// The material every session fixture edits.
pub const SESSION_MATERIAL: &str = "blue-acrylic";

/// Grid of the session fixture's models and table: 10×10×20 (2,000 cells). Opening a session
/// (`EditSession::new`: the closed-form navigation, the anchors) costs time in proportion to the
/// cells; on the coarse grid (54,000 cells) it took about 200 ms per call in the instrumented fuzz
/// build, so an input that resumes three times neared libFuzzer's 1 s timeout and the target ran
/// 42 inputs/s. On this grid it is under 1 ms (uninstrumented), and the session JSON being fuzzed
/// does not depend on the grid. Training these models once takes about 100 s.
pub const SESSION_GRID: Grid = Grid {
    theta_h_res: 10,
    theta_d_res: 10,
    phi_d_res: 20,
};

/// The reference data folder, if present (`SOFTPCA_DATA`, else `../shared/data`).
pub fn data_dir() -> Option<PathBuf> {
    if std::env::var_os("SOFTPCA_DATA").is_none() {
        // The fuzz binaries run from the repository root or from fuzz/.
        for rel in ["../shared/data", "../../shared/data"] {
            let p = PathBuf::from(rel);
            if p.is_dir() {
                return std::fs::canonicalize(p).ok();
            }
        }
    }
    brdf_core::data::data_dir().ok()
}

/// Cache of trained models: `$SOFTPCA_FUZZ_CACHE`, else the integration tests' cache
/// (`target/softpca-test-cache` at the repository root).
pub fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SOFTPCA_FUZZ_CACHE") {
        return PathBuf::from(d);
    }
    // This file is built from fuzz/common and included by tests/examples: find the repository.
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = here
        .ancestors()
        .find(|d| d.join("fuzz").is_dir() && d.join("crates").is_dir())
        .unwrap_or(here);
    root.join("target/softpca-test-cache")
}

/// A reference material tabulated on `grid` (the data README's horizon tolerance).
pub fn tabulate(data: &Path, name: &str, grid: Grid) -> Result<BrdfTable, String> {
    let src = brdf_core::sources::ReferenceSources::load(data).map_err(|e| e.to_string())?;
    src.tabulate_with(
        SourceKind::Nbrdf,
        name,
        grid,
        TabulateOptions {
            horizon_tolerance: 0.01,
        },
    )
    .map_err(|e| e.to_string())
}

/// The models and table a resumed session needs (on [`SESSION_GRID`]), and the digests a real
/// save records.
pub struct ResumeFixture {
    /// Editing models on [`SESSION_GRID`].
    pub models: Arc<softpca_edit::models::EditModels>,
    /// [`SESSION_MATERIAL`] on [`SESSION_GRID`].
    pub table: Arc<BrdfTable>,
    /// A real saved session on them (two edits, one undone).
    pub saved: SavedSession,
}

/// The session fixture's models on [`SESSION_GRID`] (trained on first use, then loaded from
/// [`cache_dir`]).
pub fn session_models() -> Option<&'static Models> {
    static M: OnceLock<Option<Models>> = OnceLock::new();
    M.get_or_init(|| {
        let data = data_dir()?;
        let req = ModelRequest {
            data_dir: data,
            grid: SESSION_GRID,
            cache_dir: Some(cache_dir()),
            allow_training: true,
        };
        match Models::ensure(&req, &mut |_| {}) {
            Ok(m) => Some(m),
            Err(e) => {
                eprintln!("no session models: {e}");
                None
            }
        }
    })
    .as_ref()
}

/// The resume fixture, or `None` (with a message) when the reference data is missing.
pub fn resume_fixture() -> Option<&'static ResumeFixture> {
    static F: OnceLock<Option<ResumeFixture>> = OnceLock::new();
    F.get_or_init(|| {
        let models = session_models()?;
        let data = data_dir()?;
        let table = Arc::new(tabulate(&data, SESSION_MATERIAL, SESSION_GRID).ok()?);
        let mut s =
            EditSession::new(models.edit.clone(), table.clone(), EditOptions::default()).ok()?;
        let g = s.attributes()[softpca::Attribute::Glossy.index()];
        s.edit(softpca::Attribute::Glossy, (g + 0.1).min(1.0))
            .ok()?;
        s.edit(softpca::Attribute::Metallic, 0.3).ok()?;
        s.undo();
        Some(ResumeFixture {
            models: models.edit.clone(),
            table,
            saved: s.save(),
        })
    })
    .as_ref()
    .or_else(|| {
        eprintln!("session_resume: reference data or models unavailable, nothing to fuzz");
        None
    })
}

/// Rewrite the trailing checksum of a model file so that the loader checks what lies before it.
pub fn fix_model_checksum(bytes: &mut [u8]) {
    if bytes.len() >= 8 {
        let n = bytes.len() - 8;
        let h = softpca::models::checksum(&bytes[..n]);
        bytes[n..].copy_from_slice(&h.to_le_bytes());
    }
}

/// Materials of the tiny seed model set (diffuse and specular ones).
pub const TINY_SET_MATERIALS: [&str; 12] = [
    "beige-fabric",
    "blue-fabric",
    "white-fabric",
    "pink-fabric",
    "green-latex",
    "violet-rubber",
    "blue-acrylic",
    "red-plastic",
    "delrin",
    "chrome",
    "gold-metallic-paint",
    "white-diffuse-bball",
];

/// A model set trained on a few real materials tabulated on a tiny grid (a seed under 64 KiB).
pub fn tiny_model_set(data: &Path, grid: Grid) -> Result<ModelSet, String> {
    let mut tables = Vec::new();
    for name in TINY_SET_MATERIALS {
        tables.push((name.to_string(), tabulate(data, name, grid)?));
    }
    let params = softpca::train::TrainParams {
        components: 6,
        ..softpca::train::TrainParams::default()
    };
    softpca::train::train_bases(&tables, &params, &mut |_| {}).map_err(|e| e.to_string())
}
