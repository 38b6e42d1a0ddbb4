//! Adapters from the training sources to tables (brdf-core's MERL reader and reference nets).

use crate::train::{TrainError, TrainProgress};
use brdf_core::sources::{ReferenceSources, SourceKind};
use brdf_core::{BrdfTable, Grid, TabulateOptions};
use std::path::Path;

/// Read one MERL `.binary` file.
pub(crate) fn read_merl_table(path: &Path) -> Result<BrdfTable, TrainError> {
    brdf_core::read_merl(path).map_err(|e| TrainError::Input(e.to_string()))
}

/// Tabulate the reference nets of a data folder on `grid`.
pub(crate) fn tabulate_reference_nets(
    data_dir: &Path,
    grid: Grid,
    horizon_tolerance: f64,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<Vec<(String, BrdfTable)>, TrainError> {
    let refs = ReferenceSources::load(data_dir).map_err(|e| TrainError::Input(e.to_string()))?;
    let names: Vec<String> = refs.names().iter().map(|s| s.to_string()).collect();
    let total = names.len();
    let options = TabulateOptions { horizon_tolerance };
    let mut out = Vec::with_capacity(total);
    for (i, name) in names.into_iter().enumerate() {
        let t = refs
            .tabulate_with(SourceKind::Nbrdf, &name, grid, options)
            .map_err(|e| TrainError::Input(e.to_string()))?;
        progress(TrainProgress::Loaded {
            done: i + 1,
            total,
            name: name.clone(),
        });
        out.push((name, t));
    }
    Ok(out)
}
