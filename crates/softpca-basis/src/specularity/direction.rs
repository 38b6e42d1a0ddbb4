//! The most significant direction of a basis and the specularity threshold: plain data, recorded in a
//! basis' metadata (so this file imports no basis file). Re-exported from [`crate::specularity`].

use brdf_core::merl::Grid;
use brdf_core::merl::{Cell, CellAngles};
use serde::{Deserialize, Serialize};

/// Diffuse below, specular at or above (paper §4.1).
pub const SPECULARITY_THRESHOLD: f64 = 0.4;

/// The most significant direction of a basis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MostSignificantDirection {
    /// Grid of the basis it was computed on.
    pub grid: Grid,
    /// Flat cell index.
    pub flat: usize,
    /// The cell.
    pub cell: Cell,
    /// Lower-corner angles of the cell (radians).
    pub angles: CellAngles,
    /// Norm of the scaled-PC row there.
    pub row_norm: f64,
    /// Number of PCs the norm was taken over.
    pub pcs: usize,
}

impl MostSignificantDirection {
    /// (θh, θd, φd) in degrees.
    pub fn angles_deg(&self) -> [f64; 3] {
        [
            self.angles.theta_h_rad.to_degrees(),
            self.angles.theta_d_rad.to_degrees(),
            self.angles.phi_d_rad.to_degrees(),
        ]
    }
}

impl std::fmt::Display for MostSignificantDirection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [h, d, p] = self.angles_deg();
        write!(
            f,
            "cell (θh {}, θd {}, φd {}) = flat {} on {}; θh {h:.3}°, θd {d:.3}°, φd {p:.3}°",
            self.cell.theta_h_idx, self.cell.theta_d_idx, self.cell.phi_d_idx, self.flat, self.grid
        )
    }
}
