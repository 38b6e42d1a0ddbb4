//! The convex polytope `{x : nᵢ·x ≤ dᵢ}` the editor's solver stays inside (a convex hull as
//! linear constraints with unit normals): containment, the largest feasible step, pulling a point
//! inside, clipping a segment.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use serde::{Deserialize, Serialize};
use softpca_basis::basis::NUM_COORDS;

/// A point of the editing space (pcL/100 of one basis).
pub type Vec5 = [f64; NUM_COORDS];

/// Why rows and offsets do not make a polytope.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConstraintError {
    /// Rows and offsets differ in number.
    #[error("{rows} rows but {offsets} offsets")]
    CountMismatch {
        /// Rows given.
        rows: usize,
        /// Offsets given.
        offsets: usize,
    },
    /// A row or its offset is NaN or infinite.
    #[error("row {row} is not finite")]
    NotFinite {
        /// The row.
        row: usize,
    },
    /// An all-zero row with a negative offset: `0·x ≤ d < 0` holds nowhere.
    #[error("row {row} is 0·x ≤ {offset} (empty set)")]
    EmptyRow {
        /// The row.
        row: usize,
        /// Its offset.
        offset: f64,
    },
}

#[inline]
pub(crate) fn dot(a: &Vec5, b: &Vec5) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4]
}

#[inline]
pub(crate) fn dist(a: &Vec5, b: &Vec5) -> f64 {
    let mut s = 0.0;
    for i in 0..NUM_COORDS {
        let d = a[i] - b[i];
        s += d * d;
    }
    s.sqrt()
}

/// A convex polytope `{x : nᵢ·x ≤ dᵢ}` with unit normals (a convex hull as linear constraints).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Polytope {
    normals: Vec<Vec5>,
    offsets: Vec<f64>,
}

impl Polytope {
    /// The whole space (no constraints).
    pub fn unbounded() -> Polytope {
        Polytope {
            normals: Vec::new(),
            offsets: Vec::new(),
        }
    }

    /// From rows `a` and offsets `b` of `A·x ≤ b`. Rows are normalised to unit length (so slacks
    /// are Euclidean distances); all-zero rows are dropped when `b ≥ 0` (always satisfied) and are
    /// an error otherwise.
    pub fn new(a: &[Vec5], b: &[f64]) -> Result<Polytope, ConstraintError> {
        if a.len() != b.len() {
            return Err(ConstraintError::CountMismatch {
                rows: a.len(),
                offsets: b.len(),
            });
        }
        let mut normals = Vec::with_capacity(a.len());
        let mut offsets = Vec::with_capacity(a.len());
        for (i, (row, &off)) in a.iter().zip(b).enumerate() {
            if !row.iter().all(|v| v.is_finite()) || !off.is_finite() {
                return Err(ConstraintError::NotFinite { row: i });
            }
            let n = dot(row, row).sqrt();
            if n < 1e-300 {
                if off < 0.0 {
                    return Err(ConstraintError::EmptyRow {
                        row: i,
                        offset: off,
                    });
                }
                continue;
            }
            let mut u = *row;
            for v in &mut u {
                *v /= n;
            }
            normals.push(u);
            offsets.push(off / n);
        }
        Ok(Polytope { normals, offsets })
    }

    /// Number of facets.
    pub fn len(&self) -> usize {
        self.normals.len()
    }

    /// Whether there are no constraints.
    pub fn is_empty(&self) -> bool {
        self.normals.is_empty()
    }

    /// Unit normals of the facets.
    pub fn normals(&self) -> &[Vec5] {
        &self.normals
    }

    /// Offsets of the facets (distance of each facet plane from the origin along its normal).
    pub fn offsets(&self) -> &[f64] {
        &self.offsets
    }

    /// Largest violation `max(nᵢ·x − dᵢ)` (≤ 0 inside; the distance to the nearest facet, negated).
    pub fn max_violation(&self, x: &Vec5) -> f64 {
        self.normals
            .iter()
            .zip(&self.offsets)
            .map(|(n, d)| dot(n, x) - d)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Whether `x` satisfies every constraint within `tol`.
    pub fn contains(&self, x: &Vec5, tol: f64) -> bool {
        self.normals
            .iter()
            .zip(&self.offsets)
            .all(|(n, d)| dot(n, x) - d <= tol)
    }

    /// The polytope with every facet that `x` violates moved out just far enough to contain `x`:
    /// `dᵢ' = max(dᵢ, nᵢ·x)`. An edit that starts outside the hull may then move only inwards
    /// (never further out than its start) on each facet it violates.
    pub fn relaxed_to_contain(&self, x: &Vec5) -> Polytope {
        let offsets = self
            .normals
            .iter()
            .zip(&self.offsets)
            .map(|(n, &d)| d.max(dot(n, x)))
            .collect();
        Polytope {
            normals: self.normals.clone(),
            offsets,
        }
    }

    /// This polytope where it contains `x`, else [`Polytope::relaxed_to_contain`] (no copy in
    /// the common case of a point inside).
    pub(crate) fn containing(&self, x: &Vec5) -> std::borrow::Cow<'_, Polytope> {
        if self.contains(x, 0.0) {
            std::borrow::Cow::Borrowed(self)
        } else {
            std::borrow::Cow::Owned(self.relaxed_to_contain(x))
        }
    }

    /// Ratio test: the largest `t ∈ [0, 1]` with `from + t·(to − from)` inside (`from` is assumed
    /// inside; if it is not, 0 is returned for any step that increases a violated constraint).
    pub fn max_step(&self, from: &Vec5, to: &Vec5) -> f64 {
        let mut dir = [0.0; NUM_COORDS];
        for i in 0..NUM_COORDS {
            dir[i] = to[i] - from[i];
        }
        let mut t = 1.0f64;
        for (n, &d) in self.normals.iter().zip(&self.offsets) {
            let rate = dot(n, &dir);
            if rate <= 0.0 {
                continue;
            }
            let slack = d - dot(n, from);
            let ti = (slack / rate).max(0.0);
            if ti < t {
                t = ti;
            }
        }
        t
    }

    /// Bring a point that lies slightly outside back in by cyclic projection onto the violated
    /// half-spaces (each move is along one facet normal by its violation, so a point that is
    /// outside by `δ` moves about `δ`). Returns `None` if it is still outside by more than `tol`
    /// after `max_sweeps` sweeps.
    pub fn pull_inside(&self, x: &Vec5, tol: f64, max_sweeps: usize) -> Option<Vec5> {
        let mut y = *x;
        for _ in 0..max_sweeps {
            let mut worst = f64::NEG_INFINITY;
            for (n, &d) in self.normals.iter().zip(&self.offsets) {
                let v = dot(n, &y) - d;
                if v > 0.0 {
                    // A hair beyond the plane, so that round-off leaves it inside.
                    let step = v * (1.0 + 1e-9) + 1e-15;
                    for i in 0..NUM_COORDS {
                        y[i] -= step * n[i];
                    }
                }
                worst = worst.max(v);
            }
            if worst <= tol {
                return Some(y);
            }
        }
        (self.max_violation(&y) <= tol).then_some(y)
    }

    /// The point `from + t·(to − from)` for the [`Polytope::max_step`] `t`.
    pub fn clip_segment(&self, from: &Vec5, to: &Vec5) -> Vec5 {
        let t = self.max_step(from, to);
        let mut out = [0.0; NUM_COORDS];
        for i in 0..NUM_COORDS {
            out[i] = from[i] + t * (to[i] - from[i]);
        }
        out
    }
}
