//! One edit (paper §5, issue 10: reach first, hold second): the reach phase minimises the
//! targets' error alone, leg by leg, switching basis where the specularity crosses the active
//! threshold or where the other basis, entered through navigation, reaches further, and searching
//! the segments toward rated materials when local descent stalls; the hold phase then keeps the
//! other attributes and the start on the targets' level set (augmented Lagrangian).

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::error::EditError;
use super::leg::{Goal, Leg};
use super::outcome::{
    EditOutcome, EditRun, EditState, PathPoint, ReachLimit, SwitchEvent, SwitchReason, TargetReach,
};
use super::session::EditSession;
use super::solver::{Control, Polytope, SolveReport, SolverOptions, StopReason, Vec5, minimise};
use super::switching::{CarriedOffset, Hysteresis, bisect};
use softpca_basis::basis::BasisKind;
use softpca_basis::basis::NUM_COORDS;
use softpca_perceptual::attributes::{ATTRIBUTE_COUNT, Attribute};
use std::time::Instant;

/// The reach phase ends once every target is within this fraction of the reach tolerance.
const REACHED_FRACTION: f64 = 0.2;
/// Stopping tolerances of the hold phase's runs (objective decrease per iteration, gradient).
const HOLD_TOL_COST: f64 = 1e-7;
const HOLD_TOL_GRAD: f64 = 1e-5;
/// A point within this of a facet (pcL/100) lies on the hull's boundary.
const ON_FACET: f64 = 1e-4;
/// How many of the nearest rated materials that read closer to the targets the segment search
/// tries ([`EditSession::segment_reach`]).
const SEGMENT_CANDIDATES: usize = 8;
/// Samples along each segment before the bisection.
const SEGMENT_SAMPLES: usize = 24;
/// A rated material is a candidate only if it reads at least this much closer (RMS).
const SEGMENT_MIN_GAIN: f64 = 1e-3;
/// How many rated materials on each side of the targets' level set the hold phase's global
/// search pairs ([`EditSession::level_set_start`]).
const LEVEL_CANDIDATES: usize = 3;
/// Samples along each of its segments, and bisection steps of a crossing.
const LEVEL_SAMPLES: usize = 8;
const LEVEL_BISECTIONS: usize = 14;

/// How a hold phase ended.
struct HoldEnd {
    /// The point reached.
    x: Vec5,
    /// The last run's stop reason.
    stop: Option<StopReason>,
    iterations: u64,
    evaluations: usize,
    /// The step on which the monitor found a specularity crossing (then `x` is its end).
    crossed: Option<(Vec5, Vec5)>,
}

impl EditSession {
    /// Compute an edit from any state without recording it (a slider drag previews from the state
    /// at the start of the drag on every frame, then [`EditSession::apply`]s the last outcome).
    pub fn preview_from(
        &self,
        from: &EditState,
        targets: &[(Attribute, f64)],
    ) -> Result<EditOutcome, EditError> {
        let t0 = Instant::now();
        let mut tg: Vec<(usize, f64)> = Vec::with_capacity(targets.len());
        for &(a, v) in targets {
            if !(0.0..=1.0).contains(&v) {
                return Err(EditError::BadTarget {
                    attribute: a,
                    value: v,
                });
            }
            if tg.iter().any(|(i, _)| *i == a.index()) {
                return Err(EditError::Duplicate(a));
            }
            tg.push((a.index(), v));
        }
        let before = from.attributes;
        // An edit of the attributes the run ending at `from` edits continues that run: it is
        // solved from the run's start, so the result depends only on the values asked (eight
        // steps and one jump to a value end at the same material, bit for bit).
        let mut run_attributes: Vec<Attribute> = targets.iter().map(|(a, _)| *a).collect();
        run_attributes.sort();
        let run = match &from.run {
            Some(r) if r.attributes == run_attributes => r.clone(),
            _ => EditRun {
                attributes: run_attributes,
                start: Box::new(EditState {
                    run: None,
                    ..from.clone()
                }),
            },
        };
        let from: &EditState = &run.start;
        // The others are held at the values the user chose (path-independent), not at `before`.
        let reference = from.hold_values();
        let hold = (self.ctx.options.hold_others > 0.0).then_some(&reference);
        let hyst = self.ctx.options.hysteresis;
        let mut basis = from.basis;
        let mut coeffs = from.coefficients;
        let mut carry = from.carry;
        let mut path: Vec<PathPoint> = Vec::new();
        let mut switches: Vec<SwitchEvent> = Vec::new();
        let mut basis_path = vec![basis];
        let mut iterations = 0u64;
        let mut evaluations = 0usize;
        let mut svm_disagreements = 0usize;
        let mut stall_tried = false;
        let mut tried = vec![basis];
        let tol = self.ctx.options.reach_tolerance;
        // Phase 1, reach: legs minimising the targets' error alone, switching basis where the
        // specularity crosses the active threshold (paper §5) or where the active basis ends
        // short and the other basis, entered through navigation, gets measurably closer.
        // A switch found anywhere in a leg is applied here, before the next leg starts.
        let mut pending: Option<(SwitchEvent, EditState)> = None;
        let (x_final, x_reach, x_leg_start, stop, reach_stop) = 'legs: loop {
            if let Some((ev, after)) = pending.take() {
                switches.push(ev);
                basis = after.basis;
                coeffs = after.coefficients;
                carry = after.carry;
                basis_path.push(basis);
            }
            let leg = self.leg(basis, &coeffs, carry, &tg, hold);
            let x_start = leg.x0;
            let hull = self.ctx.models.data[basis]
                .hull
                .relaxed_to_contain(&x_start);
            let can_switch = switches.len() < self.ctx.options.max_switches;
            let eff = carry.effective(&hyst, basis);
            let crossing = |prev: &Vec5, cur: &Vec5| {
                can_switch
                    && eff
                        .crossing(basis, leg.point(prev).spec, leg.point(cur).spec)
                        .is_some()
            };
            // The reach phase is done once the targets are reached (well inside the tolerance):
            // sliding along their level set is the hold phase's job.
            let mut monitor = |prev: &Vec5, cur: &Vec5| {
                if crossing(prev, cur) {
                    Control::Stop
                } else if Self::target_gap(&leg, cur, &tg) <= REACHED_FRACTION * tol
                    && hull.max_violation(cur) <= ON_FACET
                {
                    Control::Done
                } else {
                    Control::Continue
                }
            };
            let mut x_from = x_start;
            let mut segment_tried = false;
            let (x_end, gap, reason) = loop {
                let report: SolveReport =
                    minimise(&leg, &hull, x_from, &self.ctx.options.solver, &mut monitor)?;
                iterations += report.iterations;
                evaluations += report.evaluations;
                let upto = match report.last_step {
                    Some(_) => report.path.len().saturating_sub(1),
                    None => report.path.len(),
                };
                // The first point of a refinement run is the segment point already recorded.
                let skip = usize::from(x_from != x_start);
                for x in report.path[..upto].iter().skip(skip) {
                    self.record(&leg, x, &mut path, &mut svm_disagreements);
                }
                if let (Some((prev, cur)), StopReason::Monitor) = (report.last_step, report.reason)
                {
                    let (ev, after) = self.threshold_switch(
                        &leg,
                        &eff,
                        &prev,
                        &cur,
                        &mut path,
                        &mut svm_disagreements,
                    );
                    pending = Some((ev, after));
                    continue 'legs;
                }
                let x_end = report.x;
                if report.path.last() != Some(&x_end) {
                    self.record(&leg, &x_end, &mut path, &mut svm_disagreements);
                }
                let gap = Self::target_gap(&leg, &x_end, &tg);
                if gap > tol && !segment_tried {
                    segment_tried = true;
                    if let Some(xs) = self.segment_reach(&leg, &x_end, &tg) {
                        // The move along the segment is a step of the edit like any other.
                        if crossing(&x_end, &xs) {
                            let (ev, after) = self.threshold_switch(
                                &leg,
                                &eff,
                                &x_end,
                                &xs,
                                &mut path,
                                &mut svm_disagreements,
                            );
                            pending = Some((ev, after));
                            continue 'legs;
                        }
                        self.record(&leg, &xs, &mut path, &mut svm_disagreements);
                        x_from = xs;
                        continue;
                    }
                }
                break (x_end, gap, report.reason);
            };
            if gap > tol && can_switch && !stall_tried {
                stall_tried = true;
                tried.push(basis.other());
                if let Some((mut ev, after_state)) =
                    self.reach_switch(&leg, &x_end, gap, &tg, hold, path.len() - 1)
                {
                    ev.path_index = path.len() - 1;
                    pending = Some((ev, after_state));
                    continue 'legs;
                }
            }
            // Phase 2, hold: on the level set the reach phase found (the targets where reached,
            // else the nearest reachable values), keep the other attributes and the start. A
            // specularity crossing on the way switches basis as in the reach phase (paper §5).
            let values = leg.displayed(&x_end, &leg.point(&x_end), &leg.is_target);
            let level: Vec<(usize, f64)> = tg
                .iter()
                .map(|&(a, t)| {
                    let v = values[a];
                    (a, if (v - t).abs() <= tol { t } else { v })
                })
                .collect();
            if hold.is_none() && self.ctx.options.pull <= 0.0 {
                break (x_end, x_end, x_start, reason, reason);
            }
            let mut hold_monitor = |prev: &Vec5, cur: &Vec5| {
                if crossing(prev, cur) {
                    Control::Stop
                } else {
                    Control::Continue
                }
            };
            // The hold phase descends locally, so it finds the hold cost's local minimum on the
            // level set near where it starts; the level set may hold a much better point
            // elsewhere (a glossy plastic rather than the glossy metal the reach phase found).
            // With `global_hold_start` it starts from the best level-set point between rated
            // materials when that point is better than the reach point (and on the same side of
            // the switching threshold).
            let mut x_hold = x_end;
            if hold.is_some() && self.ctx.options.global_hold_start {
                let same_side = |c: &Vec5| !crossing(&x_end, c);
                if let Some((h_c, c)) = self.level_set_start(&leg, &x_start, &level, same_side)
                    && h_c < leg.hold_cost(&x_end)
                {
                    x_hold = c;
                }
            }
            let end = self.hold_phase(&leg, &hull, x_hold, &level, &mut hold_monitor)?;
            iterations += end.iterations;
            evaluations += end.evaluations;
            if let Some((prev, cur)) = end.crossed {
                if x_hold != x_end {
                    self.record(&leg, &x_hold, &mut path, &mut svm_disagreements);
                }
                let (ev, after) = self.threshold_switch(
                    &leg,
                    &eff,
                    &prev,
                    &cur,
                    &mut path,
                    &mut svm_disagreements,
                );
                pending = Some((ev, after));
                continue 'legs;
            }
            // Reach first: the hold may never cost the targets more than the tolerance.
            if Self::target_gap(&leg, &end.x, &tg) <= gap.max(tol) + 1e-9 {
                for x in [x_hold, end.x] {
                    if path.last().map(|p| p.x) != Some(x) {
                        self.record(&leg, &x, &mut path, &mut svm_disagreements);
                    }
                }
                break (end.x, x_end, x_start, end.stop.unwrap_or(reason), reason);
            }
            break (x_end, x_end, x_start, reason, reason);
        };
        let leg = self.leg(basis, &coeffs, carry, &tg, hold);
        coeffs = leg.coefficients(&x_final);
        let on_boundary = self.ctx.models.data[basis]
            .hull
            .relaxed_to_contain(&x_leg_start)
            .max_violation(&x_reach)
            > -ON_FACET;
        let label = targets
            .iter()
            .map(|(a, v)| format!("{}={v:.3}", a.key()))
            .collect::<Vec<_>>()
            .join(",");
        let mut state = self.state_at(basis, *coeffs.rgb(), carry, &label);
        let after = state.attributes;
        let mut held = reference;
        for &(a, t) in &tg {
            held[a] = if (after[a] - t).abs() <= tol {
                t
            } else {
                after[a]
            };
        }
        state.hold_reference = Some(held);
        state.run = Some(run);
        let (mut max_d, mut sum_d, mut n_d) = (0.0f64, 0.0, 0usize);
        for a in 0..ATTRIBUTE_COUNT {
            if tg.iter().any(|(i, _)| *i == a) {
                continue;
            }
            let d = (after[a] - before[a]).abs();
            max_d = max_d.max(d);
            sum_d += d;
            n_d += 1;
        }
        let reach = tg
            .iter()
            .map(|&(a, t)| {
                let reached = after[a];
                let limit = if (reached - t).abs() <= tol {
                    None
                } else if reach_stop == StopReason::MaxIters {
                    Some(ReachLimit::Iterations)
                } else if on_boundary {
                    Some(ReachLimit::HullBoundary)
                } else {
                    Some(ReachLimit::NetworkRange)
                };
                TargetReach {
                    attribute: Attribute::ALL[a],
                    requested: t,
                    reached,
                    limit,
                    bases_tried: tried.clone(),
                }
            })
            .collect();
        Ok(EditOutcome {
            targets: targets.to_vec(),
            reach,
            before: before.into(),
            after: after.into(),
            max_drift_others: max_d,
            mean_drift_others: if n_d > 0 { sum_d / n_d as f64 } else { 0.0 },
            basis_path,
            path,
            switches,
            iterations,
            evaluations,
            stop,
            svm_disagreements,
            elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
            state,
        })
    }

    /// The specularity crossed the effective threshold between `prev` and `cur` of `leg`:
    /// bisect the crossing on the segment, record it and switch there.
    fn threshold_switch(
        &self,
        leg: &Leg<'_>,
        eff: &Hysteresis,
        prev: &Vec5,
        cur: &Vec5,
        path: &mut Vec<PathPoint>,
        svm_disagreements: &mut usize,
    ) -> (SwitchEvent, EditState) {
        let level = eff.threshold(leg.basis);
        let lerp = |t: f64| -> Vec5 { std::array::from_fn(|i| prev[i] + t * (cur[i] - prev[i])) };
        let t = bisect(|t| leg.point(&lerp(t)).spec, level, 1e-9, 60);
        let xc = lerp(t);
        self.record(leg, &xc, path, svm_disagreements);
        self.switch_at(leg, &xc, SwitchReason::Threshold, path.len() - 1)
    }

    /// When local descent from `x_end` stalls short of the targets (a local extremum of the
    /// networks, or a hull vertex that is extreme locally but not globally), search the segments
    /// from `x_end` toward the rated materials of this basis that read closer to the targets:
    /// they lie in the hull, which is convex, so every point of such a segment does too, and by
    /// continuity a segment toward a material beyond the target crosses it. Of the
    /// [`SEGMENT_CANDIDATES`] nearest such materials, returns the segment point closest to the
    /// targets (ties: the lowest hold cost, [`Leg::hold_cost`]), refined by bisection for a
    /// single target; `None` when
    /// no rated material reads closer.
    fn segment_reach(&self, leg: &Leg<'_>, x_end: &Vec5, tg: &[(usize, f64)]) -> Option<Vec5> {
        let points = &self.ctx.models.data[leg.basis].points;
        if points.is_empty() || tg.is_empty() {
            return None;
        }
        let gap_end = Self::target_gap(leg, x_end, tg);
        let d2 = |p: &Vec5| -> f64 { (0..NUM_COORDS).map(|i| (p[i] - x_end[i]).powi(2)).sum() };
        let mut cands: Vec<(f64, &Vec5)> = points
            .iter()
            .filter(|p| Self::target_gap(leg, p, tg) < gap_end - SEGMENT_MIN_GAIN)
            .map(|p| (d2(p), p))
            .collect();
        cands.sort_by(|a, b| a.0.total_cmp(&b.0));
        let lerp = |p: &Vec5, t: f64| -> Vec5 {
            std::array::from_fn(|i| x_end[i] + t * (p[i] - x_end[i]))
        };
        let tol = self.ctx.options.reach_tolerance;
        let mut best: Option<(f64, f64, Vec5)> = None;
        for (_, p) in cands.into_iter().take(SEGMENT_CANDIDATES) {
            // March along the segment; stop at the first sample that reaches.
            let mut prev_t = 0.0;
            let mut found = None;
            let mut best_here = (gap_end, 0.0);
            for i in 1..=SEGMENT_SAMPLES {
                let t = i as f64 / SEGMENT_SAMPLES as f64;
                let g = Self::target_gap(leg, &lerp(p, t), tg);
                if g <= tol {
                    found = Some((prev_t, t));
                    break;
                }
                if g < best_here.0 {
                    best_here = (g, t);
                }
                prev_t = t;
            }
            let (gap, t) = match found {
                Some((lo, hi)) if tg.len() == 1 => {
                    // The first crossing of the single target on [lo, hi].
                    let (a, target) = tg[0];
                    let v = |t: f64| {
                        let x = lerp(p, t);
                        leg.displayed(&x, &leg.point(&x), &leg.is_target)[a] - target
                    };
                    let s0 = v(lo).signum();
                    let (mut lo, mut hi) = (lo, hi);
                    for _ in 0..50 {
                        let mid = 0.5 * (lo + hi);
                        if v(mid).signum() == s0 {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    (Self::target_gap(leg, &lerp(p, hi), tg), hi)
                }
                Some((_, hi)) => (Self::target_gap(leg, &lerp(p, hi), tg), hi),
                None => best_here,
            };
            if t == 0.0 {
                continue;
            }
            let x = lerp(p, t);
            // Among reaching points, the one the hold phase prefers (reach first, hold second).
            let dist = leg.hold_cost(&x);
            let better = match &best {
                None => true,
                Some((bg, bd, _)) => {
                    let (g, bg) = (gap.max(tol), bg.max(tol));
                    g < bg - 1e-12 || (g <= bg + 1e-12 && dist < *bd)
                }
            };
            if better {
                best = Some((gap, dist, x));
            }
        }
        best.map(|(_, _, x)| x)
    }

    /// The hold phase's global start: for a single target level `(a, t)`, the point of the
    /// level set `v_a = t` with the lowest hold cost ([`Leg::hold_cost`]) among the crossings of
    /// the segments from the [`LEVEL_CANDIDATES`] rated materials beyond the level (those of
    /// lowest hold cost) to the leg's start and to the [`LEVEL_CANDIDATES`] rated materials short
    /// of it. Every such segment lies in the (relaxed) hull, which is convex, and crosses the
    /// level by continuity; of several crossings the one nearest the material beyond is taken.
    /// The original material's own point joins the rated materials.
    /// `accept` filters the crossings (no specularity crossing on the way there). Returns the
    /// hold cost and the point; `None` for several targets or when no segment crosses.
    fn level_set_start(
        &self,
        leg: &Leg<'_>,
        x_start: &Vec5,
        level: &[(usize, f64)],
        accept: impl Fn(&Vec5) -> bool,
    ) -> Option<(f64, Vec5)> {
        let &[(a, t)] = level else {
            return None;
        };
        let d = &self.ctx.models.data[leg.basis];
        let value = |x: &Vec5| leg.displayed(x, &leg.point(x), &leg.is_target)[a] - t;
        let s0 = value(x_start);
        if s0 == 0.0 || d.points.is_empty() {
            return None;
        }
        let near_side = |v: f64| (v < 0.0) == (s0 < 0.0);
        // The rated materials, and the original material itself (index `n`): where the level
        // set passes near it, the held attributes can all return (an edit and its reverse).
        let n = d.points.len();
        let origin: Vec5 = self.ctx.anchors[leg.basis].origin.pcl().map(|l| l / 100.0);
        let origin_raw = d.nets.predict(&origin);
        let pt = |i: usize| -> &Vec5 { if i < n { &d.points[i] } else { &origin } };
        let mut far: Vec<(f64, usize)> = Vec::new();
        let mut near: Vec<(f64, usize)> = Vec::new();
        for i in 0..=n {
            let (x, raw) = if i < n {
                (&d.points[i], &d.point_values[i])
            } else {
                (&origin, &origin_raw)
            };
            let v = leg.displayed_from_raw(x, raw);
            let h = leg.hold_cost_of(x, &v);
            if near_side(v[a] - t) {
                near.push((h, i));
            } else {
                far.push((h, i));
            }
        }
        let by_cost = |u: &(f64, usize), w: &(f64, usize)| u.0.total_cmp(&w.0).then(u.1.cmp(&w.1));
        far.sort_by(by_cost);
        near.sort_by(by_cost);
        let mut best: Option<(f64, Vec5)> = None;
        for &(_, i) in far.iter().take(LEVEL_CANDIDATES) {
            let p = pt(i);
            let from = std::iter::once(x_start)
                .chain(near.iter().take(LEVEL_CANDIDATES - 1).map(|&(_, j)| pt(j)));
            for q in from {
                // x(s) = p + s·(q − p): march from the material beyond toward the near end.
                let at = |s: f64| -> Vec5 { std::array::from_fn(|k| p[k] + s * (q[k] - p[k])) };
                let mut lo = 0.0;
                let mut crossed = None;
                for n in 1..=LEVEL_SAMPLES {
                    let s = n as f64 / LEVEL_SAMPLES as f64;
                    if near_side(value(&at(s))) {
                        crossed = Some((lo, s));
                        break;
                    }
                    lo = s;
                }
                let Some((mut lo, mut hi)) = crossed else {
                    continue;
                };
                for _ in 0..LEVEL_BISECTIONS {
                    let mid = 0.5 * (lo + hi);
                    if near_side(value(&at(mid))) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                let c = at(0.5 * (lo + hi));
                if !accept(&c) {
                    continue;
                }
                let h = leg.hold_cost(&c);
                if best.as_ref().is_none_or(|(hb, _)| h < *hb) {
                    best = Some((h, c));
                }
            }
        }
        best
    }

    /// Record an accepted iterate of `leg` (both spaces, specularity, SVM verdict).
    fn record(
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
    /// subject to `v_a = level_a` by an augmented Lagrangian (multipliers updated after each
    /// L-BFGS run, the penalty raised tenfold when a run does not shrink the constraint error
    /// fourfold). `monitor` sees every accepted iterate and may stop the phase at a specularity
    /// crossing ([`HoldEnd::crossed`]).
    fn hold_phase<M: super::solver::Monitor>(
        &self,
        leg: &Leg<'_>,
        hull: &Polytope,
        x: Vec5,
        level: &[(usize, f64)],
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
        let mut multipliers = vec![0.0; level.len()];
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
        })
    }

    /// Navigate the point `xc` of `leg` to the other basis and build the switch event and the
    /// state there, with the offset that keeps the displayed attributes continuous.
    fn switch_at(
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
            (SwitchReason::Stall, BasisKind::Full) => Some(anchor * h.down / h.up),
            (SwitchReason::Stall, BasisKind::Soft) => Some(anchor * h.up / h.down),
        };
        let new_carry = CarriedOffset {
            offset,
            anchor,
            return_level,
        };
        let after_state = self.state_at(to, ab, new_carry, "");
        let after_sw = after_state.attributes;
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
    fn target_gap(leg: &Leg<'_>, x: &Vec5, tg: &[(usize, f64)]) -> f64 {
        if tg.is_empty() {
            return 0.0;
        }
        let p = leg.point(x);
        let v = leg.displayed(x, &p, &leg.is_target);
        let ss: f64 = tg.iter().map(|&(a, t)| (v[a] - t).powi(2)).sum();
        (ss / tg.len() as f64).sqrt()
    }

    /// The reach switch (see [`SwitchReason::Stall`]): the leg ended at `x_end`, `gap` (RMS over
    /// the targets) short of them. Navigate that point to the other basis and run the reach phase
    /// there; switch when it ends at least `stall_gain` closer, whatever the specularity did,
    /// unless the navigated point lies farther than `stall_hull_tol` outside that basis' hull
    /// (there its networks extrapolate).
    fn reach_switch(
        &self,
        leg: &Leg<'_>,
        x_end: &Vec5,
        gap: f64,
        tg: &[(usize, f64)],
        hold: Option<&[f64; ATTRIBUTE_COUNT]>,
        path_index: usize,
    ) -> Option<(SwitchEvent, EditState)> {
        let o = &self.ctx.options;
        if o.stall_gap <= 0.0 || tg.is_empty() || gap <= o.stall_gap {
            return None;
        }
        let (ev, after_state) = self.switch_at(leg, x_end, SwitchReason::Stall, path_index);
        let to = after_state.basis;
        if self.ctx.models.data[to].hull.max_violation(&ev.x_to) > o.stall_hull_tol {
            return None;
        }
        let trial = self.leg(to, &after_state.coefficients, after_state.carry, tg, hold);
        let hull = self.ctx.models.data[to].hull.relaxed_to_contain(&trial.x0);
        let local = |from: Vec5| {
            minimise(
                &trial,
                &hull,
                from,
                &o.solver,
                &mut super::solver::NoMonitor,
            )
            .ok()
            .map(|r| r.x)
        };
        let mut x = local(trial.x0)?;
        let mut gap_other = Self::target_gap(&trial, &x, tg);
        if gap_other > o.reach_tolerance
            && let Some(xs) = self.segment_reach(&trial, &x, tg)
        {
            x = local(xs)?;
            gap_other = gap_other.min(Self::target_gap(&trial, &x, tg));
        }
        (gap_other + o.stall_gain <= gap).then_some((ev, after_state))
    }
}
