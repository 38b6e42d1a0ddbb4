//! Which basis ([`BasisKind`]), one value per basis ([`PerBasis`]) and the constants of the method.

use crate::mapping::LOG_EPS;
use serde::{Deserialize, Serialize};

/// Number of coordinates a material is described by (Serrano et al.: the first 5 PCs).
pub const NUM_COORDS: usize = 5;
/// Tikhonov regularisation of the projection.
pub const DEFAULT_ETA: f64 = 40.0;
/// Components kept by default (≥ 5, enough to show how the error falls with K).
pub const DEFAULT_COMPONENTS: usize = 10;
/// ε of the log mapping, in `f32`.
pub(super) const EPS32: f32 = LOG_EPS as f32;

/// Which of the two bases of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BasisKind {
    /// Trained on all materials (Serrano et al.'s basis).
    Full,
    /// Trained on the diffuse materials only (Malpica et al.'s soft basis).
    Soft,
}

impl BasisKind {
    /// Both bases, full first (the order of [`PerBasis`] and of the slice views, as Figure 9).
    pub const BOTH: [BasisKind; 2] = [BasisKind::Full, BasisKind::Soft];

    /// The other basis.
    pub fn other(self) -> BasisKind {
        match self {
            BasisKind::Full => BasisKind::Soft,
            BasisKind::Soft => BasisKind::Full,
        }
    }

    /// Short label for people ("full PCA", "soft PCA").
    pub fn label(self) -> &'static str {
        match self {
            BasisKind::Full => "full PCA",
            BasisKind::Soft => "soft PCA",
        }
    }
}

/// One value per basis, indexed by [`BasisKind`]: what the code of both bases holds side by side
/// (bases, networks, hulls, frontiers, residuals), instead of `[T; 2]` arrays or `_full` / `_soft`
/// field pairs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct PerBasis<T> {
    /// The value of the full basis.
    pub full: T,
    /// The value of the soft basis.
    pub soft: T,
}

impl<T> PerBasis<T> {
    /// From the two values.
    pub fn new(full: T, soft: T) -> Self {
        PerBasis { full, soft }
    }

    /// One value per basis, made by `f`.
    pub fn from_fn(mut f: impl FnMut(BasisKind) -> T) -> Self {
        PerBasis {
            full: f(BasisKind::Full),
            soft: f(BasisKind::Soft),
        }
    }

    /// The value of `kind`.
    pub fn get(&self, kind: BasisKind) -> &T {
        match kind {
            BasisKind::Full => &self.full,
            BasisKind::Soft => &self.soft,
        }
    }

    /// The value of `kind`, mutably.
    pub fn get_mut(&mut self, kind: BasisKind) -> &mut T {
        match kind {
            BasisKind::Full => &mut self.full,
            BasisKind::Soft => &mut self.soft,
        }
    }

    /// Both values by reference.
    pub fn as_ref(&self) -> PerBasis<&T> {
        PerBasis {
            full: &self.full,
            soft: &self.soft,
        }
    }

    /// Both values mapped by `f`, which is told the basis.
    pub fn map<U>(self, mut f: impl FnMut(BasisKind, T) -> U) -> PerBasis<U> {
        PerBasis {
            full: f(BasisKind::Full, self.full),
            soft: f(BasisKind::Soft, self.soft),
        }
    }

    /// `(kind, value)` for both bases, full first.
    pub fn iter(&self) -> impl Iterator<Item = (BasisKind, &T)> {
        [(BasisKind::Full, &self.full), (BasisKind::Soft, &self.soft)].into_iter()
    }
}

impl<T> std::ops::Index<BasisKind> for PerBasis<T> {
    type Output = T;
    fn index(&self, kind: BasisKind) -> &T {
        self.get(kind)
    }
}

impl<T> std::ops::IndexMut<BasisKind> for PerBasis<T> {
    fn index_mut(&mut self, kind: BasisKind) -> &mut T {
        self.get_mut(kind)
    }
}

impl std::fmt::Display for BasisKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BasisKind::Full => "full",
            BasisKind::Soft => "soft",
        })
    }
}

/// A basis name that is neither `full` nor `soft` (case-insensitive), from [`BasisKind`]'s
/// `FromStr`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown basis '{input}' (expected full or soft)")]
pub struct ParseBasisKindError {
    /// The name given, lowercased.
    pub input: String,
}

impl std::str::FromStr for BasisKind {
    type Err = ParseBasisKindError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "full" => Ok(BasisKind::Full),
            "soft" => Ok(BasisKind::Soft),
            other => Err(ParseBasisKindError {
                input: other.to_string(),
            }),
        }
    }
}
