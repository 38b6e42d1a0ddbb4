//! One step's solve and the basis switches of an edit: the hold phase (an augmented Lagrangian
//! that keeps the other attributes, the pins and the body colour on the targets' level set), the
//! bisected specularity crossing and the navigation to the other basis with the offset that keeps
//! the displayed attributes continuous (paper §5).

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::error::EditError;
use super::leg::{Goal, Leg};
use super::outcome::{EditState, PathPoint, SwitchEvent, SwitchReason};
use super::polytope::{Polytope, Vec5};
use super::session::EditSession;
use super::solver::{SolverOptions, StopReason, minimise};
use super::switching::{CarriedOffset, Hysteresis, bisect};
use softpca_basis::basis::BasisKind;
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;

/// Stopping tolerances of the hold phase's runs (objective decrease per iteration, gradient).
const HOLD_TOL_COST: f64 = 1e-6;
const HOLD_TOL_GRAD: f64 = 1e-4;

/// How a hold phase ended.
pub(super) struct HoldEnd {
    /// The point reached.
    pub(super) x: Vec5,
    /// The last run's stop reason.
    pub(super) stop: Option<StopReason>,
    pub(super) iterations: u64,
    pub(super) evaluations: usize,
    /// The step on which the monitor found a specularity crossing (then `x` is its end).
    pub(super) crossed: Option<(Vec5, Vec5)>,
    /// The multiplier estimates at the end (a warm start for the next step's hold phase).
    pub(super) multipliers: Vec<f64>,
}

impl EditSession {
    /// The point where the specularity crosses the effective threshold between `prev` and `cur`
    /// of `leg` (bisected on the segment).
    pub(super) fn crossing_point(leg: &Leg<'_>, eff: &Hysteresis, prev: &Vec5, cur: &Vec5) -> Vec5 {
        let level = eff.threshold(leg.basis);
        let lerp = |t: f64| -> Vec5 { std::array::from_fn(|i| prev[i] + t * (cur[i] - prev[i])) };
        let t = bisect(|t| leg.point(&lerp(t)).spec, level, 1e-9, 60);
        lerp(t)
    }

    /// Record an accepted iterate of `leg` (both spaces, specularity, SVM verdict).
    pub(super) fn record(
        &self,
        leg: &Leg<'_>,
        x: &Vec5,
        path: &mut Vec<PathPoint>,
        svm_disagreements: &mut usize,
    ) {
        let p = leg.point(x);
        let (y, _, _) = leg.other(&p);
        let svm = self.ctx.models.data[leg.basis]
            .frontier
            .as_ref()
            .map(|f| f(x));
        if let Some(v) = svm
            && v != (p.spec >= self.ctx.options.hysteresis.up)
        {
            *svm_disagreements += 1;
        }
        path.push(PathPoint {
            basis: leg.basis,
            x: *x,
            x_other: y,
            specularity: p.spec,
            svm_specular: svm,
        });
    }

    /// Phase 2 of an edit: from `x` on the targets' level set, minimise the hold and the pull
    /// subject to `v_a = level_a` by an augmented Lagrangian (multipliers from `warm`, updated after each
    /// L-BFGS run, the penalty raised tenfold when a run does not shrink the constraint error
    /// fourfold). `monitor` sees every accepted iterate and may stop the phase at a specularity
    /// crossing ([`HoldEnd::crossed`]).
    pub(super) fn hold_phase<M: super::solver::Monitor>(
        &self,
        leg: &Leg<'_>,
        hull: &Polytope,
        x: Vec5,
        level: &[(usize, f64)],
        warm: &[f64],
        monitor: &mut M,
    ) -> Result<HoldEnd, EditError> {
        let o = &self.ctx.options;
        // The hold trades attribute drifts of ~0.01–0.1 against each other: a decrease of the
        // objective below HOLD_TOL_COST per iteration changes no attribute visibly.
        let solver = SolverOptions {
            tol_cost: o.solver.tol_cost.max(HOLD_TOL_COST),
            tol_grad: o.solver.tol_grad.max(HOLD_TOL_GRAD),
            ..o.solver
        };
        let mut multipliers = if warm.len() == level.len() {
            warm.to_vec()
        } else {
            vec![0.0; level.len()]
        };
        let mut rho = o.hold_penalty.max(1e-6);
        let mut x = x;
        let mut stop = None;
        let (mut iterations, mut evaluations) = (0u64, 0usize);
        let violation = |leg: &Leg<'_>, x: &Vec5| -> Vec<f64> {
            let v = leg.displayed(x, &leg.point(x), &leg.is_target);
            level.iter().map(|&(a, t)| v[a] - t).collect()
        };
        let mut c = violation(leg, &x);
        let norm = |c: &[f64]| c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for _ in 0..o.hold_rounds.max(1) {
            let run = leg.with_goal(
                Goal::Hold {
                    multipliers: multipliers.clone(),
                    rho,
                },
                level,
            );
            let rep = minimise(&run, hull, x, &solver, monitor)?;
            iterations += rep.iterations;
            evaluations += rep.evaluations;
            if let (Some(step), StopReason::Monitor) = (rep.last_step, rep.reason) {
                return Ok(HoldEnd {
                    x: step.1,
                    stop: Some(rep.reason),
                    iterations,
                    evaluations,
                    crossed: Some(step),
                    multipliers,
                });
            }
            stop = Some(rep.reason);
            let before = norm(&c);
            x = rep.x;
            c = violation(leg, &x);
            for (m, ci) in multipliers.iter_mut().zip(&c) {
                *m += rho * ci;
            }
            let after = norm(&c);
            if after <= o.hold_tolerance {
                break;
            }
            if after > 0.25 * before {
                rho *= 10.0;
            }
        }
        Ok(HoldEnd {
            x,
            stop,
            iterations,
            evaluations,
            crossed: None,
            multipliers,
        })
    }

    /// Navigate the point `xc` of `leg` to the other basis and build the switch event and the
    /// state there, with the offset that keeps the displayed attributes continuous.
    pub(super) fn switch_at(
        &self,
        leg: &Leg<'_>,
        xc: &Vec5,
        reason: SwitchReason,
        path_index: usize,
    ) -> (SwitchEvent, EditState) {
        let basis = leg.basis;
        let p = leg.point(xc);
        let before_sw = leg.displayed(xc, &p, &[true; ATTRIBUTE_COUNT]);
        let (y, _, ab) = leg.other(&p);
        let to = basis.other();
        // Raw prediction in the new basis, then the offset that makes the displayed value
        // continuous, anchored at the new basis' own specularity.
        let raw = self.state_at(to, ab, CarriedOffset::default(), "");
        let mut offset = [0.0; ATTRIBUTE_COUNT];
        for a in 0..ATTRIBUTE_COUNT {
            offset[a] = before_sw[a] - raw.attributes[a];
        }
        let anchor = raw.specularity.max(1e-12);
        let h = &self.ctx.options.hysteresis;
        let return_level = match (reason, to) {
            (SwitchReason::Threshold, _) => None,
            (SwitchReason::Stall | SwitchReason::Restart, BasisKind::Full) => {
                Some(anchor * h.down / h.up)
            }
            (SwitchReason::Stall | SwitchReason::Restart, BasisKind::Soft) => {
                Some(anchor * h.up / h.down)
            }
        };
        let new_carry = CarriedOffset {
            offset,
            anchor,
            return_level,
        };
        let after_state = self.state_at(to, ab, new_carry, "");
        let after_sw = after_state.attributes.0;
        let max_jump = before_sw
            .iter()
            .zip(&after_sw)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let ev = SwitchEvent {
            reason,
            from: basis,
            to,
            specularity: p.spec,
            specularity_after: after_state.specularity,
            x_from: *xc,
            x_to: y,
            attributes_before: before_sw,
            attributes_after: after_sw,
            max_jump,
            svm_from: self.ctx.models.data[basis].frontier.as_ref().map(|f| f(xc)),
            svm_to: self.ctx.models.data[to].frontier.as_ref().map(|f| f(&y)),
            path_index,
        };
        (ev, after_state)
    }

    /// RMS distance of the displayed targets from their values at `x` of `leg`.
    pub(super) fn target_gap(leg: &Leg<'_>, x: &Vec5, tg: &[(usize, f64)]) -> f64 {
        if tg.is_empty() {
            return 0.0;
        }
        let p = leg.point(x);
        let v = leg.displayed(x, &p, &leg.is_target);
        let ss: f64 = tg.iter().map(|&(a, t)| (v[a] - t).powi(2)).sum();
        (ss / tg.len() as f64).sqrt()
    }
}
