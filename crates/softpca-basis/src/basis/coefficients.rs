//! The 5 × 3 coordinates of a material in a basis, with their L*a*b* form.

use super::kind::NUM_COORDS;
use crate::lab;
use serde::{Deserialize, Serialize};

/// The 5 × 3 coordinates of a material in a basis (PC × RGB), with the CIE L*a*b* form of each
/// PC's RGB triple (pcL = the five L* values, what the attribute networks see).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coefficients {
    rgb: [[f64; 3]; NUM_COORDS],
    lab: [[f64; 3]; NUM_COORDS],
}

impl Coefficients {
    /// From RGB coefficient triples (one per PC).
    pub fn from_rgb(rgb: [[f64; 3]; NUM_COORDS]) -> Self {
        let lab = rgb.map(lab::rgb_to_lab);
        Coefficients { rgb, lab }
    }

    /// From (L*, a*, b*) triples (one per PC).
    pub fn from_lab(lab: [[f64; 3]; NUM_COORDS]) -> Self {
        Coefficients {
            rgb: lab.map(lab::lab_to_rgb),
            lab,
        }
    }

    /// From pcL and each PC's (a*, b*).
    pub fn from_pcl_ab(pcl: [f64; NUM_COORDS], ab: [[f64; 2]; NUM_COORDS]) -> Self {
        let mut lab = [[0.0; 3]; NUM_COORDS];
        for k in 0..NUM_COORDS {
            lab[k] = [pcl[k], ab[k][0], ab[k][1]];
        }
        Self::from_lab(lab)
    }

    /// From pcL alone with neutral colour (a* = b* = 0, i.e. equal R, G, B).
    pub fn from_pcl_grey(pcl: [f64; NUM_COORDS]) -> Self {
        Self::from_pcl_ab(pcl, [[0.0; 2]; NUM_COORDS])
    }

    /// The same a*, b* with new L* values (Serrano's editor rule).
    pub fn with_pcl(&self, pcl: [f64; NUM_COORDS]) -> Self {
        Self::from_pcl_ab(pcl, self.ab())
    }

    /// RGB coefficients, `[pc][channel]`.
    pub fn rgb(&self) -> &[[f64; 3]; NUM_COORDS] {
        &self.rgb
    }

    /// (L*, a*, b*) per PC.
    pub fn lab(&self) -> &[[f64; 3]; NUM_COORDS] {
        &self.lab
    }

    /// pcL: the five L* values.
    pub fn pcl(&self) -> [f64; NUM_COORDS] {
        self.lab.map(|l| l[0])
    }

    /// (a*, b*) per PC.
    pub fn ab(&self) -> [[f64; 2]; NUM_COORDS] {
        self.lab.map(|l| [l[1], l[2]])
    }

    /// Luminance Y of each PC's RGB triple.
    pub fn y(&self) -> [f64; NUM_COORDS] {
        self.rgb.map(lab::y_of_rgb)
    }

    /// The RGB coefficients in `f32`, as the reconstruction uses them (`[pc][channel]`).
    pub fn rgb_f32(&self) -> [[f32; 3]; NUM_COORDS] {
        self.rgb.map(|c| c.map(|v| v as f32))
    }
}
