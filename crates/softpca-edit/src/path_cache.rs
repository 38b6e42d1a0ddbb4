//! The continuation paths of the latest single-attribute runs ([`PathCache`]): where a path
//! stands after each step of the fixed grid from a run's start ([`PathState`]), so a slider drag
//! costs the step from the last grid point a frame.

use super::options::EditOptions;
use super::outcome::{EditState, PathPoint, ReachLimit, SwitchEvent};
use super::solver::StopReason;
use super::switching::CarriedOffset;
use softpca_basis::basis::{BasisKind, Coefficients};
use std::sync::Mutex;

/// How many paths the cache keeps (the latest drags).
const CACHED_PATHS: usize = 8;

/// Where a path stands after a step (everything the outcome reports, accumulated).
#[derive(Clone, Debug)]
pub(crate) struct PathState {
    pub(crate) basis: BasisKind,
    pub(crate) coefficients: Coefficients,
    pub(crate) carry: CarriedOffset,
    /// The level the last step reached (the targets' values, in the order of the request).
    pub(crate) level: Vec<f64>,
    /// Why the path can go no further: every later step ends here.
    pub(crate) stopped: Option<ReachLimit>,
    /// How the last step's solve ended.
    pub(crate) stop: StopReason,
    pub(crate) path: Vec<PathPoint>,
    pub(crate) switches: Vec<SwitchEvent>,
    pub(crate) basis_path: Vec<BasisKind>,
    pub(crate) tried: Vec<BasisKind>,
    pub(crate) stall_tried: bool,
    /// Whether the path has tried the other basis from the run's start
    /// ([`EditSession::restart_in_other_basis`]).
    pub(crate) restarted: bool,
    /// The step from here keeps the basis: no switch of any kind.
    pub(crate) basis_fixed: bool,
    /// The hold phase's multipliers at the last step (the next step's warm start).
    pub(crate) multipliers: Vec<f64>,
    pub(crate) iterations: u64,
    pub(crate) evaluations: usize,
    pub(crate) svm_disagreements: usize,
}

impl PathState {
    /// Take a basis switch: the path continues from `after`.
    pub(crate) fn switch(&mut self, ev: SwitchEvent, after: EditState) {
        self.switches.push(ev);
        self.basis = after.basis;
        self.coefficients = after.coefficients;
        self.carry = after.carry;
        self.basis_path.push(after.basis);
        self.multipliers.clear();
        if !self.tried.contains(&after.basis) {
            self.tried.push(after.basis);
        }
    }
}

/// The continuation paths of the latest single-attribute runs.
#[derive(Debug, Default)]
pub(crate) struct PathCache {
    entries: Mutex<Vec<CachedPath>>,
}

#[derive(Debug)]
struct CachedPath {
    start: EditState,
    attribute: usize,
    upward: bool,
    options: EditOptions,
    /// The path at the grid's levels 1, 2, … from the start.
    steps: Vec<PathState>,
}

impl PathCache {
    pub(crate) fn lookup(&self, key: &PathKey<'_>, upto: usize) -> Vec<PathState> {
        let Ok(entries) = self.entries.lock() else {
            return Vec::new();
        };
        entries
            .iter()
            .find(|e| key.matches(e))
            .map(|e| e.steps[..e.steps.len().min(upto)].to_vec())
            .unwrap_or_default()
    }

    pub(crate) fn store(&self, key: &PathKey<'_>, steps: &[PathState]) {
        let Ok(mut entries) = self.entries.lock() else {
            return;
        };
        if let Some(i) = entries.iter().position(|e| key.matches(e)) {
            let e = entries.remove(i);
            if e.steps.len() > steps.len() {
                entries.push(e);
                return;
            }
        }
        if entries.len() >= CACHED_PATHS {
            entries.remove(0);
        }
        entries.push(CachedPath {
            start: key.start.clone(),
            attribute: key.attribute,
            upward: key.upward,
            options: *key.options,
            steps: steps.to_vec(),
        });
    }

    /// Forget every path (the options changed).
    pub(crate) fn clear(&self) {
        if let Ok(mut e) = self.entries.lock() {
            e.clear();
        }
    }
}

pub(crate) struct PathKey<'a> {
    pub(crate) start: &'a EditState,
    pub(crate) attribute: usize,
    pub(crate) upward: bool,
    pub(crate) options: &'a EditOptions,
}

impl PathKey<'_> {
    fn matches(&self, e: &CachedPath) -> bool {
        e.attribute == self.attribute
            && e.upward == self.upward
            && e.options == *self.options
            && e.start == *self.start
    }
}
