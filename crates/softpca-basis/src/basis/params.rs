//! Parameters of a basis, in linfa's style: [`BasisParams`] (a builder) → [`BasisParams::check`] (linfa's `ParamGuard`) →
//! [`BasisValidParams`] (checked, read-only) → `fit` (in `fit.rs`) → [`super::Basis`].

use super::error::BasisError;
use super::kind::{BasisKind, DEFAULT_COMPONENTS, DEFAULT_ETA, NUM_COORDS};
use super::meta::{GramPrecision, MedianRule};
use crate::mapping::CellAngleRule;
#[cfg(feature = "train")]
pub use linfa::ParamGuard;
use serde::{Deserialize, Serialize};

/// Parameters of a basis that passed [`BasisParams::check`]: what a basis is fitted with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasisValidParams {
    pub(super) kind: BasisKind,
    pub(super) components: usize,
    pub(super) eta: f64,
    pub(super) median: MedianRule,
    pub(super) cos_angles: CellAngleRule,
    pub(super) gram: GramPrecision,
}

impl BasisValidParams {
    /// Full or soft.
    pub fn kind(&self) -> BasisKind {
        self.kind
    }

    /// Components kept (K ≥ 5).
    pub fn components(&self) -> usize {
        self.components
    }

    /// Tikhonov η of the projection.
    pub fn eta(&self) -> f64 {
        self.eta
    }

    /// Median definition.
    pub fn median(&self) -> MedianRule {
        self.median
    }

    /// Angles the cosine map is evaluated at.
    pub fn cos_angles(&self) -> CellAngleRule {
        self.cos_angles
    }

    /// Gram matrix arithmetic.
    pub fn gram(&self) -> GramPrecision {
        self.gram
    }
}

/// Parameters of a basis, set one by one from [`BasisParams::new`] (or [`Default`]: a full basis of
/// [`DEFAULT_COMPONENTS`] components, η = [`DEFAULT_ETA`]) and checked by [`BasisParams::check`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasisParams(BasisValidParams);

impl Default for BasisParams {
    fn default() -> Self {
        BasisParams(BasisValidParams {
            kind: BasisKind::Full,
            components: DEFAULT_COMPONENTS,
            eta: DEFAULT_ETA,
            median: MedianRule::default(),
            cos_angles: CellAngleRule::default(),
            gram: GramPrecision::default(),
        })
    }
}

impl BasisParams {
    /// Default parameters for a basis of the given kind.
    pub fn new(kind: BasisKind) -> Self {
        let mut p = BasisParams::default();
        p.0.kind = kind;
        p
    }

    /// Set K, the components kept (≥ 5).
    pub fn components(mut self, k: usize) -> Self {
        self.0.components = k;
        self
    }

    /// Set the Tikhonov η of the projection (finite, ≥ 0).
    pub fn eta(mut self, eta: f64) -> Self {
        self.0.eta = eta;
        self
    }

    /// Set the median definition.
    pub fn median(mut self, rule: MedianRule) -> Self {
        self.0.median = rule;
        self
    }

    /// Set the angles the cosine map is evaluated at.
    pub fn cos_angles(mut self, rule: CellAngleRule) -> Self {
        self.0.cos_angles = rule;
        self
    }

    /// Set the Gram matrix arithmetic.
    pub fn gram(mut self, gram: GramPrecision) -> Self {
        self.0.gram = gram;
        self
    }

    /// Checks the values (at least [`NUM_COORDS`] components, η finite and ≥ 0): linfa's
    /// `ParamGuard::check_ref`, callable without the trait (and without the `train` feature).
    pub fn check_ref(&self) -> Result<&BasisValidParams, BasisError> {
        let p = &self.0;
        if p.components < NUM_COORDS {
            return Err(BasisError::TooFewComponents(p.components));
        }
        if !p.eta.is_finite() || p.eta < 0.0 {
            return Err(BasisError::BadEta(p.eta));
        }
        Ok(p)
    }

    /// [`BasisParams::check_ref`], consuming: the valid parameters to fit with.
    pub fn check(self) -> Result<BasisValidParams, BasisError> {
        self.check_ref()?;
        Ok(self.0)
    }
}

/// linfa's parameter guard (feature `train`), the same checks as the inherent methods.
#[cfg(feature = "train")]
impl ParamGuard for BasisParams {
    type Checked = BasisValidParams;
    type Error = BasisError;

    fn check_ref(&self) -> Result<&BasisValidParams, BasisError> {
        BasisParams::check_ref(self)
    }

    fn check(self) -> Result<BasisValidParams, BasisError> {
        BasisParams::check(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{as_refs, synthetic_set};
    use brdf_core::merl::Grid;

    #[test]
    fn params_are_checked() {
        assert_eq!(
            BasisParams::new(BasisKind::Full).components(4).check(),
            Err(BasisError::TooFewComponents(4))
        );
        let p = BasisParams::default().eta(-1.0);
        assert_eq!(p.check_ref(), Err(BasisError::BadEta(-1.0)));
        assert_eq!(p.check(), Err(BasisError::BadEta(-1.0)));
        let ok = BasisParams::new(BasisKind::Soft).components(7).eta(3.0);
        let checked = ok.check_ref().unwrap();
        assert_eq!(
            (checked.kind(), checked.components(), checked.eta()),
            (BasisKind::Soft, 7, 3.0)
        );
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
