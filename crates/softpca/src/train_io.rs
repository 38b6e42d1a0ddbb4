//! Adapters from the training sources to tables (brdf-core's MERL reader and reference nets).

use crate::train::{TrainError, TrainProgress};
use brdf_core::{BrdfTable, Grid};
use std::path::Path;

/// Read one MERL `.binary` file.
pub(crate) fn read_merl_table(path: &Path) -> Result<BrdfTable, TrainError> {
    Err(TrainError::Input(format!(
        "{}: reading MERL files is not available in this build yet",
        path.display()
    )))
}

/// Tabulate the reference nets of a data folder on `grid`.
pub(crate) fn tabulate_reference_nets(
    data_dir: &Path,
    grid: Grid,
    horizon_tolerance: f64,
    progress: &mut dyn FnMut(TrainProgress),
) -> Result<Vec<(String, BrdfTable)>, TrainError> {
    let _ = (grid, horizon_tolerance, progress);
    Err(TrainError::Input(format!(
        "{}: tabulating the reference nets is not available in this build yet",
        data_dir.display()
    )))
}
