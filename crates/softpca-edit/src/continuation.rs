//! One edit as a continuation in the value asked: the constrained optimum is followed from the
//! run's start to the target through targets [`crate::options::EditOptions::step`] apart, each step an
//! augmented Lagrangian on that step's level set (the other attributes, the pins and the body
//! colour held) warm-started from the last step's end. Neighbouring values asked therefore land
//! on neighbouring materials, a monotone drag switches basis where the path crosses the
//! frontier (paper §5, with hysteresis) and at most once, and asking for more never ends nearer
//! the start than asking for less: a path that cannot go further stops, and every later step
//! ends there.
//!
//! The steps of a single-attribute run lie on a fixed grid from the run's start value, so the
//! material depends only on the value asked (eight steps and one jump end at the same material,
//! bit for bit), and the latest paths are cached: a slider drag costs one step a frame.

use super::error::EditError;
use super::leg::{BodyLinear, Leg};
use super::outcome::{
    EditOutcome, EditRun, EditState, ReachLimit, SwitchEvent, SwitchReason, TargetReach,
};
use super::path_cache::{PathKey, PathState};
use super::polytope::{Polytope, Vec5};
use super::reach::HoldEnd;
use super::session::EditSession;
use super::solver::{Control, NoMonitor, StopReason};
use super::switching::{CarriedOffset, Hysteresis};
use softpca_basis::basis::{BasisKind, Coefficients};
use softpca_perceptual::attributes::{ATTRIBUTE_COUNT, Attribute};
use std::time::Instant;

/// A point within this of a facet (pcL/100) lies on the hull's boundary.
const ON_FACET: f64 = 1e-4;
/// Bisection steps that find where a step would stop keeping the look.
const LOOK_BISECTIONS: usize = 6;
/// The body term's weight in a run whose target means a change of body, as a fraction of the
/// weight where the run keeps it.
const BODY_CHANGE_WEIGHT: f64 = 0.3;
/// A material reading at least this *metallic* is of the metals' class.
const METAL: f64 = 0.5;

/// What every step of a run holds besides its targets.
struct RunHold {
    /// The values the other attributes are held at.
    reference: [f64; ATTRIBUTE_COUNT],
    /// Their weights (0 for the targets).
    weights: [f64; ATTRIBUTE_COUNT],
    /// `ln Y` of the start's body colour, when the run holds it.
    body: Option<f64>,
    /// The body term's weight: the options' where the run keeps the body, a light one where a
    /// target means a change of body (it changes no more than the value asked needs).
    body_weight: f64,
    /// How far `ln Y` of the body may fall and rise before the run stops (the options'
    /// [`crate::options::EditOptions::body_band`] both ways where the run keeps the body; where a target
    /// means a change of body, only the way opposite to what it means: metallic and tint up may
    /// darken the body, not lighten it, and down the reverse).
    body_band: (f64, f64),
    /// Whether `ln Y` is held to first order about each step's start ([`BodyLinear`]).
    body_light: bool,
    /// How far each attribute may move down and up from its held value before the run stops
    /// (pins and set attributes both ways; the class away from the start's class).
    bands: [Option<(f64, f64)>; ATTRIBUTE_COUNT],
    /// The attribute whose band is the class's (*metallic*, unless pinned, set or a target).
    class: Option<usize>,
}

/// For a single target between two levels of the grid from its start (see [`step_levels`]),
/// the grid level beyond it (or the end of the range it lies past); `None` for a target on the
/// grid or several targets.
fn next_grid_level(
    starts: &[f64],
    tg: &[(usize, f64)],
    on_grid: usize,
    step: f64,
) -> Option<Vec<f64>> {
    let ([s0], [(_, t)]) = (starts, tg) else {
        return None;
    };
    let step = step.max(1e-3);
    let dir = (t - s0).signum();
    // Past an end of the slider's range, the end itself (what a request of it takes last).
    let b = (s0 + dir * (on_grid + 1) as f64 * step).clamp(0.0, 1.0);
    ((b - t).abs() > 1e-9).then(|| vec![b])
}

/// The levels of a continuation from `starts` to the targets `tg`, and how many of them lie on
/// the fixed grid from the start (a single target: `start ± k·step`; those can be cached).
pub(crate) fn step_levels(
    starts: &[f64],
    tg: &[(usize, f64)],
    step: f64,
) -> (Vec<Vec<f64>>, usize) {
    let step = step.max(1e-3);
    if let ([s0], [(_, t)]) = (starts, tg) {
        let delta = t - s0;
        let n = ((delta.abs() - 1e-9) / step).floor().max(0.0) as usize;
        let dir = delta.signum();
        let mut levels: Vec<Vec<f64>> = (1..=n).map(|k| vec![s0 + dir * k as f64 * step]).collect();
        levels.push(vec![*t]);
        return (levels, n);
    }
    let largest = starts
        .iter()
        .zip(tg)
        .map(|(s, (_, t))| (t - s).abs())
        .fold(0.0f64, f64::max);
    let n = ((largest / step).ceil() as usize).max(1);
    let levels = (1..=n)
        .map(|k| {
            let f = k as f64 / n as f64;
            starts
                .iter()
                .zip(tg)
                .map(|(s, (_, t))| s + f * (t - s))
                .collect()
        })
        .collect();
    (levels, 0)
}

impl EditSession {
    /// The outcome of an edit from any state, not recorded (a slider drag asks for it from the
    /// state at the start of the drag on every frame, then [`EditSession::apply`]s the last one).
    pub fn outcome_from(
        &self,
        from: &EditState,
        targets: &[(Attribute, f64)],
    ) -> Result<EditOutcome, EditError> {
        let t0 = Instant::now();
        let tg = validated_targets(targets)?;
        let before = from.attributes.0;
        let run = run_of(from, targets);
        let start: &EditState = &run.start;
        let hold = self.run_hold(start, &tg);
        let starts: Vec<f64> = tg.iter().map(|&(a, _)| start.attributes[a]).collect();
        let end = if starts.iter().zip(&tg).all(|(s, (_, t))| s == t) {
            // Asking for the start value again returns the run's start.
            self.path_start(start, &starts)
        } else {
            self.follow(start, &tg, &starts, &hold)?
        };
        Ok(self.outcome(targets, &tg, before, run, &hold, end, t0))
    }

    /// The path from `start` to the targets, through the cached part of a drag's path: the grid
    /// levels short of the target, the step to the next grid level when the target lies between
    /// two ([`EditSession::between_grid_levels`]), then the target's own step.
    fn follow(
        &self,
        start: &EditState,
        tg: &[(usize, f64)],
        starts: &[f64],
        hold: &RunHold,
    ) -> Result<PathState, EditError> {
        let (levels, on_grid) = step_levels(starts, tg, self.ctx.options.step);
        let beyond = next_grid_level(starts, tg, on_grid, self.ctx.options.step);
        let key = (on_grid > 0 || beyond.is_some()).then(|| PathKey {
            start,
            attribute: tg[0].0,
            upward: tg[0].1 > starts[0],
            options: &self.ctx.options,
        });
        let cacheable = on_grid + usize::from(beyond.is_some());
        let mut grid_states = key
            .as_ref()
            .map(|k| self.paths.lookup(k, cacheable))
            .unwrap_or_default();
        let cached = grid_states.len().min(on_grid);
        let mut st = match grid_states[..cached].last() {
            Some(s) => s.clone(),
            None => self.path_start(start, starts),
        };
        let last = levels.len() - 1;
        for k in cached..last {
            st = self.advance(start, starts, tg, &levels, k, &st, hold)?;
            if k < on_grid {
                grid_states.push(st.clone());
            }
        }
        // The step from the last grid level to the next one, as a longer request takes it.
        let next = match (&beyond, grid_states.get(on_grid)) {
            (None, _) => None,
            (Some(_), Some(f)) => Some(f.clone()),
            (Some(b), None) => {
                let mut to_next = levels.clone();
                to_next[on_grid] = b.clone();
                let f = self.advance(start, starts, tg, &to_next, on_grid, &st, hold)?;
                grid_states.truncate(on_grid);
                grid_states.push(f.clone());
                Some(f)
            }
        };
        let end = match next {
            Some(next) => self.between_grid_levels(start, starts, tg, &levels, st, next, hold)?,
            None => self.advance(start, starts, tg, &levels, last, &st, hold)?,
        };
        if let Some(k) = &key
            && grid_states.len() > cached
        {
            self.paths.store(k, &grid_states);
        }
        Ok(end)
    }

    /// The step to a single target between two grid levels (the last of `levels`), from the last
    /// grid level (`at`), given the step to the next one (`next`), so that a drag's frames
    /// between grid levels agree with the frames on them:
    /// - it keeps the basis when the step to the next level does;
    /// - it ends where that step stops when the stop is short of it, so asking for more never
    ///   ends nearer the start than asking for less (a stop is bisected on the grid step, and a
    ///   partial step might find a way through the look's band that the bisection did not see);
    /// - where it stops but that step goes on, it is taken back from the next level, on that
    ///   level's way, so a frame that stops is where the drag stops.
    #[allow(clippy::too_many_arguments)]
    fn between_grid_levels(
        &self,
        start: &EditState,
        starts: &[f64],
        tg: &[(usize, f64)],
        levels: &[Vec<f64>],
        mut at: PathState,
        mut next: PathState,
        hold: &RunHold,
    ) -> Result<PathState, EditError> {
        let dir = (tg[0].1 - starts[0]).signum();
        if next.stopped.is_some() && (next.level[0] - tg[0].1) * dir <= 0.0 {
            return Ok(next);
        }
        at.basis_fixed = next.basis == at.basis && next.switches.len() == at.switches.len();
        let last = levels.len() - 1;
        let mut end = self.advance(start, starts, tg, levels, last, &at, hold)?;
        end.basis_fixed = false;
        if end.stopped.is_some() && next.stopped.is_none() {
            next.basis_fixed = true;
            let back = self.step(&next, &lv_of(tg, &levels[last]), hold)?;
            if back.stopped.is_none() {
                end = PathState {
                    basis_fixed: false,
                    ..back
                };
            }
        }
        Ok(end)
    }

    /// The path's step from `st` to `levels[k]`, and where it stops short, the same run in the
    /// other basis up to that level when that one does not stop (tried before the stop is
    /// located: it does not depend on where in the step the stop lies).
    #[allow(clippy::too_many_arguments)]
    fn advance(
        &self,
        start: &EditState,
        starts: &[f64],
        tg: &[(usize, f64)],
        levels: &[Vec<f64>],
        k: usize,
        st: &PathState,
        hold: &RunHold,
    ) -> Result<PathState, EditError> {
        if st.stopped.is_some() {
            return Ok(st.clone());
        }
        let lv = lv_of(tg, &levels[k]);
        let (next, broken) = self.step_once(st, &lv, hold)?;
        let stops = broken.is_some() || next.stopped.is_some();
        let restart = stops && !next.restarted && !next.basis_fixed;
        if restart {
            let alt = self.restart_in_other_basis(start, starts, tg, &levels[..=k], hold)?;
            if let Some(alt) = alt {
                return Ok(alt);
            }
        }
        let mut next = match broken {
            None => next,
            Some(limit) => self.stop_within(st, &lv, hold, next, limit)?,
        };
        next.restarted |= restart;
        Ok(next)
    }

    /// Where a path stops short, the same run followed in the other basis from the run's start
    /// (navigated there, the displayed values kept by the carried offset) up to the same level:
    /// `None` when that path stops short too. The active basis' path up to the stop may have
    /// drifted where the other basis cannot recover the look (a diffuse fabric made glossy in
    /// the soft basis darkens once navigated to the full one), while the other basis' own path
    /// keeps it.
    fn restart_in_other_basis(
        &self,
        start: &EditState,
        starts: &[f64],
        tg: &[(usize, f64)],
        levels: &[Vec<f64>],
        hold: &RunHold,
    ) -> Result<Option<PathState>, EditError> {
        let mut alt = self.path_start(start, starts);
        let leg = self.leg(alt.basis, &alt.coefficients, alt.carry, &[], None);
        // Navigated without a carried offset: its fade along the other basis' path fights the
        // hold there. The displayed values jump once, here, where the active basis stopped.
        let after = self.navigate(start);
        let (mut ev, _) = self.switch_at(&leg, &leg.x0, SwitchReason::Restart, 0);
        ev.x_to = after.x();
        ev.specularity_after = after.specularity;
        ev.max_jump = (0..ATTRIBUTE_COUNT)
            .map(|a| (after.attributes[a] - ev.attributes_before[a]).abs())
            .fold(0.0, f64::max);
        ev.attributes_after = after.attributes.0;
        if self.state_breaks_look(&after, &[], hold).is_some() {
            return Ok(None);
        }
        alt.switch(ev, after);
        alt.stall_tried = true;
        alt.restarted = true;
        for level in levels {
            let lv = lv_of(tg, level);
            let (next, broken) = self.step_once(&alt, &lv, hold)?;
            if broken.is_some() || next.stopped.is_some() {
                return Ok(None);
            }
            alt = next;
        }
        Ok(Some(alt))
    }

    /// What the run holds: the others at the start's held values (the set ones and the pins
    /// firmly), and the body colour unless a target means a change of body.
    fn run_hold(&self, start: &EditState, tg: &[(usize, f64)]) -> RunHold {
        let o = &self.ctx.options;
        let mut weights = [o.hold_others; ATTRIBUTE_COUNT];
        let mut bands = [None; ATTRIBUTE_COUNT];
        let mut class = None;
        let keeps_look = !tg.iter().any(|&(a, _)| Attribute::ALL[a].changes_body());
        let m = Attribute::Metallic.index();
        let highlight = tg
            .iter()
            .any(|&(a, _)| Attribute::ALL[a].shapes_highlight());
        if o.hold_class && keeps_look && highlight {
            // A material reading non-metallic may not become a metal, nor a metal stop being one.
            bands[m] = Some(if start.hold_values()[m] < METAL {
                (f64::INFINITY, o.class_band)
            } else {
                (o.class_band, f64::INFINITY)
            });
            weights[m] = weights[m].max(o.class_weight);
            class = Some(m);
        }
        for a in o.pins.iter().chain(start.set_attributes.iter().copied()) {
            weights[a.index()] = o.pin_weight;
            bands[a.index()] = Some((o.pin_band, o.pin_band));
            class = class.filter(|&c| c != a.index());
        }
        for &(a, _) in tg {
            weights[a] = 0.0;
            bands[a] = None;
            class = class.filter(|&c| c != a);
        }
        // *Bright* names the body's lightness itself: nothing holds it.
        let bright = tg
            .iter()
            .any(|&(a, _)| Attribute::ALL[a] == Attribute::Bright);
        let body = (o.hold_body && !bright)
            .then(|| self.body_log_y(start))
            .flatten();
        RunHold {
            reference: start.hold_values(),
            weights,
            body,
            body_weight: if keeps_look {
                o.body_weight
            } else {
                o.body_weight * BODY_CHANGE_WEIGHT
            },
            body_band: self.body_band_of(start, tg, keeps_look),
            body_light: !keeps_look,
            bands,
            class,
        }
    }

    /// How far `ln Y` of the body may fall and rise in a run to `tg` from `start`
    /// ([`RunHold::body_band`]).
    fn body_band_of(&self, start: &EditState, tg: &[(usize, f64)], keeps_look: bool) -> (f64, f64) {
        let band = self.ctx.options.body_band.max(1.0).ln();
        if keeps_look {
            return (band, band);
        }
        let changes = tg.iter().find(|&&(a, _)| Attribute::ALL[a].changes_body());
        match changes {
            Some(&(a, t)) if t > start.attributes[a] => (f64::INFINITY, band),
            Some(_) => (band, f64::INFINITY),
            None => (band, band),
        }
    }

    /// The body lightness of a state as the edit measures it (the luminance summed over an even
    /// spread of the original's body cells, [`crate::body`]): comparable between states of one
    /// session, in either basis. `None`: the original has no valid body cell.
    pub fn body_lightness(&self, state: &EditState) -> Option<f64> {
        self.body_log_y(state)
            .map(|l| l.exp() - crate::body::BODY_LIGHTNESS_FLOOR)
    }

    /// `ln Y` of a state's body colour from its basis' body rows (`None`: no body cell).
    fn body_log_y(&self, state: &EditState) -> Option<f64> {
        let leg = self.leg(state.basis, &state.coefficients, state.carry, &[], None);
        let rows = &self.ctx.anchors[state.basis].body;
        let p = leg.point(&leg.x0);
        (!rows.is_empty()).then(|| rows.log_lightness(&p.alpha, &p.g, p.w, &p.dw).log_y)
    }

    /// The path before its first step: the run's start, recorded.
    fn path_start(&self, start: &EditState, starts: &[f64]) -> PathState {
        let mut st = PathState {
            basis: start.basis,
            coefficients: start.coefficients,
            carry: start.carry,
            level: starts.to_vec(),
            stopped: None,
            stop: StopReason::Converged,
            path: Vec::new(),
            switches: Vec::new(),
            basis_path: vec![start.basis],
            tried: vec![start.basis],
            stall_tried: false,
            restarted: false,
            basis_fixed: false,
            multipliers: Vec::new(),
            iterations: 0,
            evaluations: 0,
            svm_disagreements: 0,
        };
        let leg = self.leg(st.basis, &st.coefficients, st.carry, &[], None);
        self.record(&leg, &leg.x0, &mut st.path, &mut st.svm_disagreements);
        st
    }

    /// The leg of a run's step to `level` from the state `at` (where the path stands).
    fn step_leg<'a>(
        &'a self,
        at: (BasisKind, &Coefficients, CarriedOffset),
        level: &'a [(usize, f64)],
        hold: &'a RunHold,
    ) -> Leg<'a> {
        let held = hold.weights.iter().any(|w| *w > 0.0);
        let (basis, coefficients, carry) = at;
        let mut leg = self.leg(
            basis,
            coefficients,
            carry,
            level,
            held.then_some(&hold.reference),
        );
        leg.weights = hold.weights;
        leg.body = hold.body;
        leg.body_weight = hold.body_weight;
        if hold.body_light {
            leg.body_linear = leg.body_lightness(&leg.point(&leg.x0)).map(|b| BodyLinear {
                at: leg.x0,
                log_y: b.log_y,
                grad: b.grad,
            });
        }
        leg
    }

    /// One step of the path to `level` ([`EditSession::step_once`]), stopping short where it
    /// would not keep the look ([`EditSession::stop_within`]).
    fn step(
        &self,
        prev: &PathState,
        level: &[(usize, f64)],
        hold: &RunHold,
    ) -> Result<PathState, EditError> {
        if prev.stopped.is_some() {
            return Ok(prev.clone());
        }
        match self.step_once(prev, level, hold)? {
            (st, None) => Ok(st),
            (st, Some(limit)) => self.stop_within(prev, level, hold, st, limit),
        }
    }

    /// The step from `prev` to `level` ended at `st` not keeping the look (`limit`): the path
    /// stops at the farthest level in between whose step keeps it (bisected, the same step taken
    /// to a nearer level), so that a request of that level lands where the stop does.
    fn stop_within(
        &self,
        prev: &PathState,
        level: &[(usize, f64)],
        hold: &RunHold,
        st: PathState,
        mut limit: ReachLimit,
    ) -> Result<PathState, EditError> {
        let at = |s: f64| -> Vec<(usize, f64)> {
            level
                .iter()
                .zip(&prev.level)
                .map(|(&(a, t), f)| (a, f + s * (t - f)))
                .collect()
        };
        let (mut iterations, mut evaluations) = (st.iterations, st.evaluations);
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut best = None;
        for _ in 0..LOOK_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            let (tried, broken) = self.step_once(prev, &at(mid), hold)?;
            iterations += tried.iterations - prev.iterations;
            evaluations += tried.evaluations - prev.evaluations;
            match broken {
                Some(l) => {
                    hi = mid;
                    limit = l;
                }
                None => {
                    lo = mid;
                    best = Some(tried);
                }
            }
        }
        let mut end = best.unwrap_or_else(|| prev.clone());
        end.stopped = Some(limit);
        end.iterations = iterations;
        end.evaluations = evaluations;
        Ok(end)
    }

    /// One step of the path to `level`: the hold phase from where the path stands, switching
    /// basis at a specularity crossing (paper §5) or where the active basis cannot reach the
    /// level and the other can (the reach switch); a path that cannot reach the level stops.
    /// With what the step's end, or the switch it would need, does not keep of the look
    /// ([`EditSession::look_broken`]).
    fn step_once(
        &self,
        prev: &PathState,
        level: &[(usize, f64)],
        hold: &RunHold,
    ) -> Result<(PathState, Option<ReachLimit>), EditError> {
        let mut st = prev.clone();
        let o = &self.ctx.options;
        for _ in 0..=o.max_switches + 1 {
            let leg = self.step_leg((st.basis, &st.coefficients, st.carry), level, hold);
            let hull = self.ctx.models.data[st.basis].hull.containing(&leg.x0);
            let can_switch = !st.basis_fixed && st.switches.len() < o.max_switches;
            let eff = st.carry.effective(&o.hysteresis, st.basis);
            let basis = st.basis;
            let mut monitor = |p: &_, c: &_| {
                let crossed = can_switch
                    && eff
                        .crossing(basis, leg.point(p).spec, leg.point(c).spec)
                        .is_some();
                if crossed {
                    Control::Stop
                } else {
                    Control::Continue
                }
            };
            let end = self.hold_phase(&leg, &hull, leg.x0, level, &st.multipliers, &mut monitor)?;
            st.iterations += end.iterations;
            st.evaluations += end.evaluations;
            let (x, broken) = match end.crossed {
                Some((p, c)) => {
                    match self.at_crossing(&mut st, &leg, &eff, (&p, &c), level, hold) {
                        None => continue,
                        Some(limit) => (leg.x0, Some(limit)),
                    }
                }
                None => match self.at_step_end(&mut st, &leg, &hull, &end, level, hold) {
                    None => continue,
                    Some(x) => (x, self.look_broken(&leg, hold, &x)),
                },
            };
            st.stop = end.stop.unwrap_or(StopReason::Converged);
            st.multipliers = end.multipliers;
            st.coefficients = leg.coefficients(&x);
            st.level = level.iter().map(|&(_, v)| v).collect();
            self.record(&leg, &x, &mut st.path, &mut st.svm_disagreements);
            return Ok((st, broken));
        }
        Ok((st, None))
    }

    /// The hold phase of `leg` crossed the frontier between the iterates `pc`: switch basis at
    /// the crossing (`None`: the path goes on in the other basis) when the material there, in
    /// both bases, keeps the look; otherwise what it breaks.
    fn at_crossing(
        &self,
        st: &mut PathState,
        leg: &Leg<'_>,
        eff: &Hysteresis,
        pc: (&Vec5, &Vec5),
        level: &[(usize, f64)],
        hold: &RunHold,
    ) -> Option<ReachLimit> {
        let xc = Self::crossing_point(leg, eff, pc.0, pc.1);
        let (ev, after) = self.switch_at(leg, &xc, SwitchReason::Threshold, st.path.len());
        let broken = self
            .look_broken(leg, hold, &xc)
            .or_else(|| self.state_breaks_look(&after, level, hold));
        if broken.is_none() {
            self.record(leg, &xc, &mut st.path, &mut st.svm_disagreements);
            st.switch(ev, after);
        }
        broken
    }

    /// The hold phase of `leg` ended at `end` without crossing the frontier: where it falls
    /// short of the level, the reach switch (`None`: the path goes on in the other basis) or a
    /// stop saying why, never behind where the step started. `Some(x)`: the step ends at `x`.
    fn at_step_end(
        &self,
        st: &mut PathState,
        leg: &Leg<'_>,
        hull: &Polytope,
        end: &HoldEnd,
        level: &[(usize, f64)],
        hold: &RunHold,
    ) -> Option<Vec5> {
        let o = &self.ctx.options;
        let gap = Self::target_gap(leg, &end.x, level);
        if gap <= o.reach_tolerance {
            return Some(end.x);
        }
        if !st.basis_fixed && st.switches.len() < o.max_switches && !st.stall_tried {
            st.stall_tried = true;
            if !st.tried.contains(&st.basis.other()) {
                st.tried.push(st.basis.other());
            }
            if let Some((ev, after)) =
                self.stall_switch(leg, &end.x, gap, level, hold, st.path.len())
            {
                self.record(leg, &end.x, &mut st.path, &mut st.svm_disagreements);
                st.switch(ev, after);
                return None;
            }
        }
        st.stopped = Some(if end.stop == Some(StopReason::MaxIters) {
            ReachLimit::Iterations
        } else if hull.max_violation(&end.x) > -ON_FACET {
            ReachLimit::HullBoundary
        } else {
            ReachLimit::NetworkRange
        });
        Some(if gap > Self::target_gap(leg, &leg.x0, level) {
            leg.x0
        } else {
            end.x
        })
    }

    /// What the run keeps that the state `after` (where a switch would land) does not, at the
    /// start of its step to `level` ([`EditSession::look_broken`]).
    fn state_breaks_look(
        &self,
        after: &EditState,
        level: &[(usize, f64)],
        hold: &RunHold,
    ) -> Option<ReachLimit> {
        let leg = self.step_leg((after.basis, &after.coefficients, after.carry), level, hold);
        self.look_broken(&leg, hold, &leg.x0)
    }

    /// What the run keeps that `x` of `leg` does not: the body colour outside its band, or a
    /// banded attribute (a pin, a set attribute, the class) beyond its band. `None`: all kept.
    fn look_broken(&self, leg: &Leg<'_>, hold: &RunHold, x: &Vec5) -> Option<ReachLimit> {
        let p = leg.point(x);
        if let (Some(reference), Some(b)) = (hold.body, leg.body_lightness(&p))
            && (reference - b.log_y > hold.body_band.0 || b.log_y - reference > hold.body_band.1)
        {
            return Some(ReachLimit::BodyColour);
        }
        if hold.bands.iter().all(Option::is_none) {
            return None;
        }
        let v = leg.displayed(x, &p, &[true; ATTRIBUTE_COUNT]);
        (0..ATTRIBUTE_COUNT)
            .find(|&a| {
                hold.bands[a].is_some_and(|(down, up)| {
                    let d = v[a] - hold.reference[a];
                    d > up || -d > down
                })
            })
            .map(|a| {
                if hold.class == Some(a) {
                    ReachLimit::Class
                } else {
                    ReachLimit::Pinned(Attribute::ALL[a])
                }
            })
    }

    /// The reach switch (see [`SwitchReason::Stall`]): the step of `leg` ended at `x`, `gap`
    /// short of its level. Navigate that point to the other basis and take the same step there;
    /// switch when it reaches the level, or ends at least `stall_gain` closer.
    fn stall_switch(
        &self,
        leg: &Leg<'_>,
        x: &Vec5,
        gap: f64,
        level: &[(usize, f64)],
        hold: &RunHold,
        path_index: usize,
    ) -> Option<(SwitchEvent, EditState)> {
        let o = &self.ctx.options;
        if o.stall_gap <= 0.0 {
            return None;
        }
        let (ev, after) = self.switch_at(leg, x, SwitchReason::Stall, path_index);
        if self.state_breaks_look(&after, level, hold).is_some() {
            return None;
        }
        let trial = self.step_leg((after.basis, &after.coefficients, after.carry), level, hold);
        let hull = self.ctx.models.data[after.basis].hull.containing(&trial.x0);
        let end = self
            .hold_phase(&trial, &hull, trial.x0, level, &[], &mut NoMonitor)
            .ok()?;
        let gap_other = Self::target_gap(&trial, &end.x, level);
        (gap_other <= o.reach_tolerance || gap_other + o.stall_gain <= gap).then_some((ev, after))
    }

    /// The outcome of a run's path: the state it ends at, with its held values, run and set
    /// attributes, and how far each target got.
    #[allow(clippy::too_many_arguments)]
    fn outcome(
        &self,
        targets: &[(Attribute, f64)],
        tg: &[(usize, f64)],
        before: [f64; ATTRIBUTE_COUNT],
        run: EditRun,
        hold: &RunHold,
        end: PathState,
        t0: Instant,
    ) -> EditOutcome {
        let tol = self.ctx.options.reach_tolerance;
        let label = targets
            .iter()
            .map(|(a, v)| format!("{}={v:.3}", a.key()))
            .collect::<Vec<_>>()
            .join(",");
        let mut state = self.state_at(end.basis, *end.coefficients.rgb(), end.carry, &label);
        let after = state.attributes;
        let mut held = hold.reference;
        for &(a, t) in tg {
            held[a] = if (after[a] - t).abs() <= tol {
                t
            } else {
                after[a]
            };
        }
        let mut set = run.start.set_attributes.clone();
        for &(a, _) in targets {
            if !set.contains(&a) {
                set.push(a);
            }
        }
        set.sort();
        state.hold_reference = Some(held);
        state.set_attributes = set;
        state.run = Some(run);
        let others = (0..ATTRIBUTE_COUNT).filter(|a| !tg.iter().any(|(i, _)| i == a));
        let drifts: Vec<f64> = others.map(|a| (after[a] - before[a]).abs()).collect();
        let reach = tg
            .iter()
            .map(|&(a, t)| {
                let reached = after[a];
                let limit = ((reached - t).abs() > tol)
                    .then(|| end.stopped.unwrap_or(ReachLimit::NetworkRange));
                TargetReach {
                    attribute: Attribute::ALL[a],
                    requested: t,
                    reached,
                    limit,
                    bases_tried: end.tried.clone(),
                }
            })
            .collect();
        EditOutcome {
            targets: targets.to_vec(),
            reach,
            before: before.into(),
            after,
            max_drift_others: drifts.iter().copied().fold(0.0, f64::max),
            mean_drift_others: if drifts.is_empty() {
                0.0
            } else {
                drifts.iter().sum::<f64>() / drifts.len() as f64
            },
            basis_path: end.basis_path,
            path: end.path,
            switches: end.switches,
            iterations: end.iterations,
            evaluations: end.evaluations,
            stop: end.stop,
            svm_disagreements: end.svm_disagreements,
            elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
            state,
        }
    }
}

/// The level `values` of the targets `tg` as (index, value).
fn lv_of(tg: &[(usize, f64)], values: &[f64]) -> Vec<(usize, f64)> {
    tg.iter().zip(values).map(|(&(a, _), &v)| (a, v)).collect()
}

/// The targets as (index, value), each in [0, 1] and named once.
fn validated_targets(targets: &[(Attribute, f64)]) -> Result<Vec<(usize, f64)>, EditError> {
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
    Ok(tg)
}

/// The run an edit of `targets` from `from` belongs to: the run ending at `from` when it edits
/// the same attributes (solved from that run's start, so the result depends only on the values
/// asked), else a new run starting at `from`.
fn run_of(from: &EditState, targets: &[(Attribute, f64)]) -> EditRun {
    let mut edited: Vec<Attribute> = targets.iter().map(|(a, _)| *a).collect();
    edited.sort();
    match &from.run {
        Some(r) if r.edited == edited => r.clone(),
        _ => EditRun {
            edited,
            start: Box::new(EditState {
                run: None,
                ..from.clone()
            }),
        },
    }
}
