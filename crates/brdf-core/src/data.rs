//! Where the reference data lives: `SOFTPCA_DATA` if set, else `../shared/data` relative to the
//! workspace root (found from the current directory upwards, then from this crate's build location).

use std::path::{Path, PathBuf};

/// Environment variable that points at the reference data folder.
pub const DATA_ENV: &str = "SOFTPCA_DATA";

/// Relative path of the neural-BRDF weights inside the data folder.
pub const NBRDF_JSON: &str = "merl-nbrdf/merl_nbrdf.json";
/// Relative path of the neural-BRDF reference values.
pub const NBRDF_REFERENCE_JSON: &str = "merl-nbrdf/reference_values.json";
/// Relative path of the SGD/ABC analytic fits.
pub const ANALYTIC_FITS_JSON: &str = "analytic-fits/djbrdf_merl_sgd_abc_fits.json";

/// Why the data folder could not be found.
#[derive(Debug, thiserror::Error)]
pub enum DataDirError {
    /// `SOFTPCA_DATA` is set but is not a directory.
    #[error("{DATA_ENV}={path} is not a directory")]
    EnvNotADirectory {
        /// The value of the variable.
        path: PathBuf,
    },
    /// Nothing was found.
    #[error(
        "reference data not found: set {DATA_ENV} to the data folder (the one holding merl-nbrdf/), \
         or place it at ../shared/data next to the repository (searched: {searched})"
    )]
    NotFound {
        /// The places looked at.
        searched: String,
    },
}

/// The reference data folder: `$SOFTPCA_DATA`, else the first `<ancestor>/../shared/data` (or
/// `<ancestor>/shared/data`) above the current directory or this crate's source directory that
/// holds `merl-nbrdf/`.
pub fn data_dir() -> Result<PathBuf, DataDirError> {
    if let Some(v) = std::env::var_os(DATA_ENV) {
        let p = PathBuf::from(v);
        if p.is_dir() {
            return Ok(p);
        }
        return Err(DataDirError::EnvNotADirectory { path: p });
    }
    let mut searched = Vec::new();
    let mut starts: Vec<PathBuf> = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        starts.push(cwd);
    }
    starts.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")));
    for start in starts {
        for anc in start.ancestors() {
            for cand in [anc.join("../shared/data"), anc.join("shared/data")] {
                if is_data_dir(&cand) {
                    return Ok(cand.canonicalize().unwrap_or(cand));
                }
                searched.push(cand.display().to_string());
            }
        }
    }
    searched.dedup();
    Err(DataDirError::NotFound {
        searched: searched.into_iter().take(6).collect::<Vec<_>>().join(", "),
    })
}

/// Whether `p` looks like the reference data folder.
pub fn is_data_dir(p: &Path) -> bool {
    p.join("merl-nbrdf").is_dir()
}
