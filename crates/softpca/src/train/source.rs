//! Where training tables come from: a [`TrainingSource`] (a folder of MERL files or the reference
//! nets tabulated on a grid), its fingerprint for the cache key, and loading its tables.

use super::params::{NoTables, TrainError, TrainProgress, TrainingSource};
use crate::models::cache::checksum;
use brdf_core::sources::{ReferenceSources, SourceKind};
use brdf_core::{merl::Grid, table::BrdfTable, table::TabulateOptions};
use std::path::{Path, PathBuf};

/// Read one MERL `.binary` file.
fn read_merl_table(path: &Path) -> Result<BrdfTable, TrainError> {
    Ok(brdf_core::io::read_merl(path)?)
}

/// Tabulate the reference nets of a data folder on `grid`.
fn tabulate_reference_nets(
    data_dir: &Path,
    grid: Grid,
    horizon_tolerance: f64,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<Vec<(String, BrdfTable)>, TrainError> {
    let refs = ReferenceSources::load(data_dir)?;
    let names: Vec<String> = refs.names().iter().map(|s| s.to_string()).collect();
    let total = names.len();
    let options = TabulateOptions { horizon_tolerance };
    let mut out = Vec::with_capacity(total);
    for (i, name) in names.into_iter().enumerate() {
        let t = refs.tabulate_with(SourceKind::Nbrdf, &name, grid, options)?;
        progress(TrainProgress::Loaded {
            done: i + 1,
            total,
            name: name.clone(),
        });
        out.push((name, t));
    }
    Ok(out)
}

/// A stable text describing the source's contents (for the cache key): the weights file's checksum,
/// or the names, sizes and modification times of the MERL files.
pub fn source_fingerprint(source: &TrainingSource) -> Result<String, TrainError> {
    match source {
        TrainingSource::ReferenceNets {
            data_dir,
            grid,
            horizon_tolerance,
        } => {
            let path = data_dir.join(brdf_core::data::NBRDF_JSON);
            let bytes = std::fs::read(&path).map_err(|source| TrainError::Io {
                path: path.clone(),
                source,
            })?;
            Ok(format!(
                "nets:{:016x}:{}:{}:{horizon_tolerance}",
                checksum(&bytes),
                bytes.len(),
                grid
            ))
        }
        TrainingSource::MerlDir(dir) => {
            let mut parts = Vec::new();
            for p in merl_files(dir)? {
                let md = std::fs::metadata(&p).map_err(|source| TrainError::Io {
                    path: p.clone(),
                    source,
                })?;
                let mtime = md
                    .modified()
                    .ok()
                    .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                    .map(|d| d.as_nanos())
                    .unwrap_or(0);
                parts.push(format!(
                    "{}:{}:{mtime}",
                    p.file_name()
                        .map(|s| s.to_string_lossy())
                        .unwrap_or_default(),
                    md.len()
                ));
            }
            Ok(format!("merl:{}", parts.join(",")))
        }
    }
}

/// The `*.binary` files of a directory, sorted.
pub fn merl_files(dir: &Path) -> Result<Vec<PathBuf>, TrainError> {
    let rd = std::fs::read_dir(dir).map_err(|source| TrainError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "binary"))
        .collect();
    v.sort();
    if v.is_empty() {
        return Err(TrainError::NoTables(NoTables::NoMerlFiles {
            dir: dir.to_path_buf(),
        }));
    }
    Ok(v)
}

/// Load (or tabulate) the training tables of a source.
pub fn load_training_tables(
    source: &TrainingSource,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<Vec<(String, BrdfTable)>, TrainError> {
    match source {
        TrainingSource::MerlDir(dir) => {
            let files = merl_files(dir)?;
            let total = files.len();
            let mut out = Vec::with_capacity(total);
            for (i, p) in files.iter().enumerate() {
                let t = read_merl_table(p)?;
                let name = p
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default();
                progress(TrainProgress::Loaded {
                    done: i + 1,
                    total,
                    name: name.clone(),
                });
                out.push((name, t));
            }
            Ok(out)
        }
        TrainingSource::ReferenceNets {
            data_dir,
            grid,
            horizon_tolerance,
        } => tabulate_reference_nets(data_dir, *grid, *horizon_tolerance, progress),
    }
}

/// Human-readable description of a source.
pub fn describe(source: &TrainingSource) -> String {
    match source {
        TrainingSource::MerlDir(d) => format!("MERL files in {}", d.display()),
        TrainingSource::ReferenceNets {
            data_dir,
            grid,
            horizon_tolerance,
        } => format!(
            "reference nets in {} tabulated on {grid} (horizon tolerance {horizon_tolerance})",
            data_dir.display()
        ),
    }
}
