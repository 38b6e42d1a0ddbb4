//! Parameters of a basis and their check.

use super::error::BasisError;
use super::kind::{BasisKind, DEFAULT_COMPONENTS, DEFAULT_ETA, NUM_COORDS};
use super::meta::{GramPrecision, MedianRule};
use crate::mapping::CellAngleRule;
use serde::{Deserialize, Serialize};

/// Parameters of a basis (see [`BasisParams::check`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasisParams {
    /// Full or soft.
    pub kind: BasisKind,
    /// Components kept (K ≥ 5).
    pub components: usize,
    /// Tikhonov η of the projection.
    pub eta: f64,
    /// Median definition.
    pub median: MedianRule,
    /// Angles the cosine map is evaluated at.
    pub cos_angles: CellAngleRule,
    /// Gram matrix arithmetic.
    pub gram: GramPrecision,
}

impl Default for BasisParams {
    fn default() -> Self {
        BasisParams {
            kind: BasisKind::Full,
            components: DEFAULT_COMPONENTS,
            eta: DEFAULT_ETA,
            median: MedianRule::default(),
            cos_angles: CellAngleRule::default(),
            gram: GramPrecision::default(),
        }
    }
}

/// Parameters that passed [`BasisParams::check`].
#[derive(Clone, Debug, PartialEq)]
pub struct CheckedBasisParams(pub(super) BasisParams);

impl BasisParams {
    /// Default parameters for a basis of the given kind.
    pub fn new(kind: BasisKind) -> Self {
        BasisParams {
            kind,
            ..Default::default()
        }
    }

    /// Set K.
    pub fn components(mut self, k: usize) -> Self {
        self.components = k;
        self
    }

    /// Validate.
    pub fn check(self) -> Result<CheckedBasisParams, BasisError> {
        if self.components < NUM_COORDS {
            return Err(BasisError::TooFewComponents(self.components));
        }
        if !self.eta.is_finite() || self.eta < 0.0 {
            return Err(BasisError::BadEta(self.eta));
        }
        Ok(CheckedBasisParams(self))
    }
}

impl CheckedBasisParams {
    /// The parameters.
    pub fn params(&self) -> &BasisParams {
        &self.0
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::testutil::{as_refs, synthetic_set};
    use brdf_core::Grid;

    #[test]
    fn params_are_checked() {
        assert_eq!(
            BasisParams::new(BasisKind::Full).components(4).check(),
            Err(BasisError::TooFewComponents(4))
        );
        let p = BasisParams {
            eta: -1.0,
            ..BasisParams::default()
        };
        assert_eq!(p.check(), Err(BasisError::BadEta(-1.0)));
        let set = synthetic_set(3, Grid::COARSE, 1);
        let r = BasisParams::default()
            .components(10)
            .check()
            .unwrap()
            .fit(&as_refs(&set));
        assert!(
            matches!(r, Err(BasisError::TooFewMaterials { .. })),
            "{r:?}"
        );
    }
}
