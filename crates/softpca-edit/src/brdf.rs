//! [`EditedBrdf`]: the material of an edit state as a BRDF a renderer evaluates and samples. Each
//! value is read from the basis at the cell a lookup lands in ([`EditSession::value_at`]), so no
//! table is built: the session's models and the original's residual are all it reads.

use crate::outcome::{EditState, StateEvaluation};
use crate::session::EditSession;
use brdf_core::bxdf::Bxdf;
use brdf_core::glam::DVec3;
use brdf_core::merl::CellAngles;
use brdf_core::sampling::{SamplerOptions, SourceSampler};
use brdf_core::table::CellSource;
use brdf_core::{merl::Grid, table::Interpolation, table::IsotropicBrdf};

/// One state of an [`EditSession`] as a BRDF: nearest-cell (the default, what the table of the
/// state holds at each cell, bit for bit) or trilinear lookups, importance sampling through
/// [`EditedBrdf::sampler`]. Borrows the session.
#[derive(Clone, Copy)]
pub struct EditedBrdf<'a> {
    session: &'a EditSession,
    evaluation: StateEvaluation,
    interpolation: Interpolation,
}

impl std::fmt::Debug for EditedBrdf<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EditedBrdf")
            .field("grid", &self.grid())
            .field("evaluation", &self.evaluation)
            .field("interpolation", &self.interpolation)
            .finish()
    }
}

/// The edited material as a renderer's BRDF (sampled by the cosine-weighted hemisphere; its
/// [`EditedBrdf::sampler`] samples it by importance).
impl Bxdf for EditedBrdf<'_> {
    /// `f(wo, wi)` (RGB, 1/sr) of a local-frame direction pair with this BRDF's interpolation;
    /// 0 below either horizon, for degenerate pairs and where the material is invalid.
    fn eval(&self, wo_local: DVec3, wi_local: DVec3) -> [f32; 3] {
        match brdf_core::coords::lookup_angles(wi_local, wo_local) {
            Some(angles) => self.eval_angles(angles),
            None => [0.0; 3],
        }
    }
}

impl<'a> EditedBrdf<'a> {
    /// The same material read with `interpolation`.
    pub fn with_interpolation(mut self, interpolation: Interpolation) -> Self {
        self.interpolation = interpolation;
        self
    }

    /// How the values are computed (basis, coefficients, residual weight, energy scale).
    pub fn evaluation(&self) -> &StateEvaluation {
        &self.evaluation
    }

    /// An importance sampler of this material (the distribution a table of its values would get;
    /// samples read the basis where they land).
    pub fn sampler(self, options: &SamplerOptions) -> SourceSampler<EditedBrdf<'a>> {
        SourceSampler::new(self, options)
    }
}

impl CellSource for EditedBrdf<'_> {
    fn grid(&self) -> Grid {
        self.session.original().grid()
    }

    #[inline]
    fn cell_value(&self, flat: usize) -> Option<[f32; 3]> {
        self.session.value_at(&self.evaluation, flat)
    }
}

impl IsotropicBrdf for EditedBrdf<'_> {
    fn eval_angles(&self, angles: CellAngles) -> [f32; 3] {
        match self.interpolation {
            Interpolation::Nearest => self.nearest_at(angles),
            Interpolation::Trilinear => self.trilinear_at(angles),
        }
    }
}

impl EditSession {
    /// The current state as a BRDF (nearest-cell lookups; see [`EditedBrdf`]).
    pub fn brdf(&self) -> EditedBrdf<'_> {
        self.brdf_of(self.current())
    }

    /// A state of this session as a BRDF.
    pub fn brdf_of(&self, state: &EditState) -> EditedBrdf<'_> {
        EditedBrdf {
            session: self,
            evaluation: self.evaluation_of(state),
            interpolation: Interpolation::Nearest,
        }
    }
}
