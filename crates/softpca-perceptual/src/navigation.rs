//! Navigation between the full and the soft basis (paper §4.2): given a material's coordinates in
//! one basis, find its coordinates in the other when no original table exists (during an edit).
//!
//! Three paths, both directions:
//! - **reproject** ([`reproject`]): reconstruct the table from the source basis and project it onto
//!   the target basis. The reference path; costs one reconstruction plus one projection.
//! - **affine** ([`AffineNavigation`]): the same map in closed form. Reconstruction is
//!   `ln(x·c + ε) = offset + Σ αk Qk` and the target's log map of the same table is that plus
//!   `ln((median + ε)/(median' + ε))`; the Tikhonov projection is linear; so reconstruct-and-reproject
//!   is exactly `α' = A·α + t` per colour channel (5 × 5 A, shared by the channels) wherever the
//!   reconstruction is not clamped at zero. A and t are measured once through the public
//!   reconstruct/project API (6 probes) and stored; navigating is then 30 multiply-adds per channel.
//! - **rbf** ([`RbfNavigation`]): the paper's 5 → 5 RBF regression on pcL/100 (the paper: 100
//!   neurons, σ = 100 for soft → full), trained on the rated BRDFs' coordinate pairs. It carries no
//!   colour: the landing point gets a* = b* = 0 (grey) on every PC.
//!
//! Which is better is judged at table level ([`table_level_error`]): the log-space RMS between the
//! table before navigation (source reconstruction) and after (target reconstruction). The training
//! report (`crate::train`) measures all three on the MERL materials near the frontier;
//! [`NavigationMethod::default`] is the affine path (see the report for the numbers).
//!
//! The landing point may lie outside the target basis' convex hull; [`Landing`] says what to do:
//! keep it and relax the hull constraints to contain it (default: the navigated material is the
//! projection of a valid table, so it is already as plausible as the table it came from), or move
//! it to the closest hull point (changes the material).

mod exact;

pub use exact::LinearNav;

use crate::hull::ConvexHull;
use crate::rbf::RbfNetwork;
use brdf_core::table::BrdfTable;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::{Basis, BasisError, BasisKind, Coefficients, NUM_COORDS, PerBasis};

/// Which navigation path to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NavigationMethod {
    /// Closed-form reconstruct-and-reproject (default).
    #[default]
    Affine,
    /// Reconstruct the table and project it (reference, slow).
    Reproject,
    /// The paper's RBF regression.
    Rbf,
}

impl std::fmt::Display for NavigationMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NavigationMethod::Affine => "affine",
            NavigationMethod::Reproject => "reproject",
            NavigationMethod::Rbf => "rbf",
        })
    }
}

/// A name that is no [`NavigationMethod`] (its `FromStr`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown navigation method `{name}` (affine, reproject, rbf)")]
pub struct ParseNavigationMethodError {
    /// The name, lower-cased.
    pub name: String,
}

impl std::str::FromStr for NavigationMethod {
    type Err = ParseNavigationMethodError;
    fn from_str(s: &str) -> Result<Self, ParseNavigationMethodError> {
        match s.to_ascii_lowercase().as_str() {
            "affine" | "linear" => Ok(NavigationMethod::Affine),
            "reproject" | "reprojection" | "table" => Ok(NavigationMethod::Reproject),
            "rbf" => Ok(NavigationMethod::Rbf),
            o => Err(ParseNavigationMethodError {
                name: o.to_string(),
            }),
        }
    }
}

/// What to do when the navigated point lies outside the target basis' hull.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Landing {
    /// Keep the point; the editor relaxes the hull constraints to contain it (default).
    #[default]
    RelaxConstraints,
    /// Move pcL to the closest point of the hull (a*, b* kept).
    ProjectIntoHull,
}

/// Why navigation failed.
#[derive(Debug, thiserror::Error)]
pub enum NavigationError {
    /// A basis operation failed.
    #[error(transparent)]
    Basis(#[from] BasisError),
    /// The two bases are tabulated on different grids.
    #[error("navigation: bases on different grids ({from} vs {to})")]
    GridMismatch {
        /// The source basis' grid.
        from: brdf_core::merl::Grid,
        /// The target basis' grid.
        to: brdf_core::merl::Grid,
    },
    /// The probe step of [`AffineMap::measure`] is not a positive finite number.
    #[error("navigation: probe step {0}")]
    ProbeStep(f64),
    /// The RBF path was asked for but no networks are loaded.
    #[error("navigation: no RBF navigation networks in this model set")]
    NoRbf,
}

/// Reconstruct-and-reproject: the table of `c` in `from`, projected onto `to`.
pub fn reproject(from: &Basis, to: &Basis, c: &Coefficients) -> Result<Coefficients, BasisError> {
    to.project(&from.reconstruct(c))
}

/// The log-space RMS between the table of `c_from` in `from` and the table of `c_to` in `to`
/// ([`Basis::log_rms_error`] on the target basis' cells).
pub fn table_level_error(
    from: &Basis,
    c_from: &Coefficients,
    to: &Basis,
    c_to: &Coefficients,
) -> Result<f64, BasisError> {
    let before: BrdfTable = from.reconstruct(c_from);
    let after: BrdfTable = to.reconstruct(c_to);
    to.log_rms_error(&before, &after)
}

/// The closed form of reconstruct-and-reproject in one direction: `α' = A·α + t` per channel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AffineMap {
    /// Source basis.
    pub from: BasisKind,
    /// Target basis.
    pub to: BasisKind,
    /// `A[k][j]`: target PC k per unit of source PC j.
    pub a: [[f64; NUM_COORDS]; NUM_COORDS],
    /// `t[k][ch]`: target coefficients of the source's zero point (its mean material), per channel.
    pub t: [[f64; 3]; NUM_COORDS],
    /// Probe step used to measure A (0 for a map computed in closed form, e.g. the editor's
    /// [`LinearNav`]).
    pub probe: f64,
}

impl AffineMap {
    /// Measures A and t through `to.project(from.reconstruct(·))`: t at α = 0, column j of A from
    /// α = probe·e_j (all channels at once). `probe` should be small against the training
    /// coordinates' spread but far above float noise (e.g. 0.1 × the first PC's RMS coordinate).
    pub fn measure(
        from: &Basis,
        to: &Basis,
        from_kind: BasisKind,
        to_kind: BasisKind,
        probe: f64,
    ) -> Result<AffineMap, NavigationError> {
        if from.grid() != to.grid() {
            return Err(NavigationError::GridMismatch {
                from: from.grid(),
                to: to.grid(),
            });
        }
        if !(probe.is_finite() && probe > 0.0) {
            return Err(NavigationError::ProbeStep(probe));
        }
        let zero = Coefficients::from_rgb([[0.0; 3]; NUM_COORDS]);
        let t = *reproject(from, to, &zero)?.rgb();
        let mut a = [[0.0; NUM_COORDS]; NUM_COORDS];
        for j in 0..NUM_COORDS {
            let mut rgb = [[0.0; 3]; NUM_COORDS];
            rgb[j] = [probe; 3];
            let r = *reproject(from, to, &Coefficients::from_rgb(rgb))?.rgb();
            for k in 0..NUM_COORDS {
                // Mean over channels (identical up to float noise when the map is affine).
                a[k][j] = (0..3).map(|ch| (r[k][ch] - t[k][ch]) / probe).sum::<f64>() / 3.0;
            }
        }
        Ok(AffineMap {
            from: from_kind,
            to: to_kind,
            a,
            t,
            probe,
        })
    }

    /// Navigates coefficients (all three channels).
    pub fn apply(&self, c: &Coefficients) -> Coefficients {
        Coefficients::from_rgb(self.apply_rgb(c.rgb()))
    }

    /// Navigates RGB coefficient triples (`A·α + t` per channel, no L*a*b* conversion).
    #[allow(clippy::needless_range_loop)] // a 5 × 5 matrix product
    pub fn apply_rgb(&self, src: &[[f64; 3]; NUM_COORDS]) -> [[f64; 3]; NUM_COORDS] {
        let mut out = self.t;
        for k in 0..NUM_COORDS {
            for j in 0..NUM_COORDS {
                for ch in 0..3 {
                    out[k][ch] += self.a[k][j] * src[j][ch];
                }
            }
        }
        out
    }
}

/// Both affine maps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AffineNavigation {
    /// Full → soft.
    pub full_to_soft: AffineMap,
    /// Soft → full.
    pub soft_to_full: AffineMap,
}

impl AffineNavigation {
    /// Measures both maps (see [`AffineMap::measure`]).
    pub fn measure(full: &Basis, soft: &Basis, probe: f64) -> Result<Self, NavigationError> {
        Ok(AffineNavigation {
            full_to_soft: AffineMap::measure(full, soft, BasisKind::Full, BasisKind::Soft, probe)?,
            soft_to_full: AffineMap::measure(soft, full, BasisKind::Soft, BasisKind::Full, probe)?,
        })
    }
    /// The map leaving `from`.
    pub fn from(&self, from: BasisKind) -> &AffineMap {
        match from {
            BasisKind::Full => &self.full_to_soft,
            BasisKind::Soft => &self.soft_to_full,
        }
    }
}

/// The paper's RBF navigation networks (5 → 5 on pcL/100).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RbfNavigation {
    /// Full → soft.
    pub full_to_soft: RbfNetwork,
    /// Soft → full.
    pub soft_to_full: RbfNetwork,
}

impl RbfNavigation {
    /// The network leaving `from`.
    pub fn from(&self, from: BasisKind) -> &RbfNetwork {
        match from {
            BasisKind::Full => &self.full_to_soft,
            BasisKind::Soft => &self.soft_to_full,
        }
    }

    /// Navigates: pcL/100 through the network, grey colour (a* = b* = 0) on every PC.
    pub fn apply(&self, from: BasisKind, c: &Coefficients) -> Coefficients {
        let x = c.pcl().map(|v| v / 100.0);
        let mut y = [0.0; NUM_COORDS];
        self.from(from).predict_into(&x, &mut y);
        Coefficients::from_pcl_grey(y.map(|v| v * 100.0))
    }
}

/// Everything navigation needs besides the bases (stored in the model set).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NavigationModels {
    /// The closed-form maps.
    pub affine: AffineNavigation,
    /// The paper's RBF networks, when trained.
    #[serde(default)]
    pub rbf: Option<RbfNavigation>,
    /// Default method.
    #[serde(default)]
    pub default_method: NavigationMethod,
    /// Default landing policy.
    #[serde(default)]
    pub landing: Landing,
}

/// A navigated point.
#[derive(Clone, Debug, PartialEq)]
pub struct Navigated {
    /// Coordinates in the target basis.
    pub coefficients: Coefficients,
    /// The target basis.
    pub basis: BasisKind,
    /// Whether the point (before any hull projection) was inside the target hull.
    pub inside_hull: Option<bool>,
    /// Distance moved (pcL/100 units) to bring it into the hull (0 when not moved).
    pub moved_into_hull: f64,
}

/// The bases, navigation models and (optionally) the target hulls, borrowed together.
#[derive(Clone, Copy, Debug)]
pub struct Navigator<'a> {
    /// The two bases.
    pub bases: PerBasis<&'a Basis>,
    /// Navigation models.
    pub models: &'a NavigationModels,
    /// The hull of each basis' training coordinates (pcL/100), where a landing is bounded.
    pub hulls: PerBasis<Option<&'a ConvexHull>>,
}

impl Navigator<'_> {
    /// Navigates `c` from basis `from` to the other one with the models' default method and
    /// landing policy.
    pub fn navigate_default(
        &self,
        from: BasisKind,
        c: &Coefficients,
    ) -> Result<Navigated, NavigationError> {
        self.navigate(from, c, self.models.default_method, self.models.landing)
    }

    /// Navigates `c` from basis `from` to the other one.
    pub fn navigate(
        &self,
        from: BasisKind,
        c: &Coefficients,
        method: NavigationMethod,
        landing: Landing,
    ) -> Result<Navigated, NavigationError> {
        let to = from.other();
        let (src, dst, hull) = (self.bases[from], self.bases[to], self.hulls[to]);
        let mut out = match method {
            NavigationMethod::Affine => self.models.affine.from(from).apply(c),
            NavigationMethod::Reproject => reproject(src, dst, c)?,
            NavigationMethod::Rbf => self
                .models
                .rbf
                .as_ref()
                .ok_or(NavigationError::NoRbf)?
                .apply(from, c),
        };
        let mut inside = None;
        let mut moved = 0.0;
        if let Some(h) = hull {
            let x: Vec<f64> = out.pcl().iter().map(|v| v / 100.0).collect();
            let is_in = h.contains(&x, ConvexHull::TOLERANCE);
            inside = Some(is_in);
            if !is_in && landing == Landing::ProjectIntoHull {
                let p = h.project(&x);
                moved = p.distance;
                let pcl: [f64; NUM_COORDS] = std::array::from_fn(|k| p.point[k] * 100.0);
                out = out.with_pcl(pcl);
            }
        }
        Ok(Navigated {
            coefficients: out,
            basis: to,
            inside_hull: inside,
            moved_into_hull: moved,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn method_names_parse_and_unknown_ones_are_typed_errors() {
        for m in [
            NavigationMethod::Affine,
            NavigationMethod::Reproject,
            NavigationMethod::Rbf,
        ] {
            assert_eq!(m.to_string().parse::<NavigationMethod>(), Ok(m));
        }
        assert_eq!("Linear".parse(), Ok(NavigationMethod::Affine));
        assert_eq!("TABLE".parse(), Ok(NavigationMethod::Reproject));
        let e = "Bogus".parse::<NavigationMethod>().unwrap_err();
        assert_eq!(e.name, "bogus");
        assert_eq!(
            e.to_string(),
            "unknown navigation method `bogus` (affine, reproject, rbf)"
        );
    }
}
