//! The optimiser core of the editor: minimise a smooth objective over 5-D coordinates inside a
//! convex polytope `A·x ≤ b`, with argmin's L-BFGS.
//!
//! # Constraint handling: quadratic penalty + exact ratio-test back-off
//!
//! argmin has no constrained solver (no SQP like Serrano's `fmincon`), so the polytope is handled
//! by an exterior **quadratic penalty** `ρ·Σ max(0, nᵢ·x − dᵢ)²` on unit-normal facets. The
//! penalised minimiser lies outside by about `|∇f|/2ρ` at most; it is then brought exactly inside
//! by cyclic projection onto the violated facets (a move of that same tiny size; if that fails, the
//! exact ratio test along the segment from the feasible start). Why this and not a barrier or
//! projected steps:
//! - the start may lie *on* or *outside* the hull (extreme training materials are hull vertices;
//!   a navigated point lands outside the other basis' hull). A log-barrier needs a strictly
//!   interior start and pushes solutions away from the boundary, which is exactly where "lowest
//!   metallic" or "max glossy" live; the penalty works from anywhere (a start outside is handled
//!   by relaxing the violated facets to pass through it, [`Polytope::relaxed_to_contain`]);
//! - the penalised objective is C¹, so L-BFGS keeps its fast convergence; projected steps would
//!   need a QP projection onto a ~1,500-facet polytope at every step;
//! - a penalty costs one dot product per *candidate* facet: the facets within a small ball around
//!   the iterates (slack ≤ radius at its centre) are listed, and a facet further than that cannot
//!   be violated inside the ball, so most of them are never touched (exact pruning, no
//!   approximation; the list is rebuilt, one pass over the facets, when a point leaves the ball);
//! - with ρ = 10⁴ the final correction is ~10⁻⁵ in pcL/100 units, invisible in the result.
//!
//! The solver reports every accepted iterate to a [`Monitor`], which may stop the run: the session
//! uses that to detect a crossing of the specularity threshold between two iterates and to switch
//! basis there.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use argmin::core::{
    CostFunction, Executor, Gradient, IterState, KV, Problem, Solver, State, TerminationReason,
    TerminationStatus,
};
use argmin::solver::linesearch::{LineSearch, MoreThuenteLineSearch};
use argmin::solver::quasinewton::LBFGS;
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
use std::cell::{Cell, RefCell};

use softpca_basis::basis::NUM_COORDS;

use crate::polytope::{ConstraintError, Polytope, Vec5, dist, dot};
type P = SVector<f64, NUM_COORDS>;

/// Errors of the optimiser core.
#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    /// A constraint row or offset is NaN/Inf, or the rows and offsets differ in number.
    #[error("invalid constraints: {0}")]
    InvalidConstraints(#[from] ConstraintError),
    /// The start point is not finite.
    #[error("start point is not finite: {0:?}")]
    BadStart(Vec5),
    /// argmin failed in a way that left no usable iterate.
    #[error("optimiser failed: {0}")]
    Optimiser(Box<dyn std::error::Error + Send + Sync>),
}

/// A smooth objective on the editing space.
pub trait Objective {
    /// Value at `x`; writes the gradient into `grad`.
    fn eval(&self, x: &Vec5, grad: &mut Vec5) -> f64;
}

impl<F: Fn(&Vec5, &mut Vec5) -> f64> Objective for F {
    fn eval(&self, x: &Vec5, grad: &mut Vec5) -> f64 {
        self(x, grad)
    }
}

/// What the solver does after an accepted iterate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Go on.
    Continue,
    /// Stop here (the session found a basis crossing between the last two iterates).
    Stop,
    /// The current iterate is good enough: end the run as converged.
    Done,
}

/// Sees every accepted iterate (`previous` → `current`) and may stop the run.
pub trait Monitor {
    /// Called after each accepted iterate.
    fn step(&mut self, previous: &Vec5, current: &Vec5) -> Control;
}

/// A monitor that never stops.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoMonitor;

impl Monitor for NoMonitor {
    fn step(&mut self, _previous: &Vec5, _current: &Vec5) -> Control {
        Control::Continue
    }
}

impl<F: FnMut(&Vec5, &Vec5) -> Control> Monitor for F {
    fn step(&mut self, previous: &Vec5, current: &Vec5) -> Control {
        self(previous, current)
    }
}

/// Options of [`minimise`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverOptions {
    /// Maximum L-BFGS iterations.
    pub max_iters: u64,
    /// Stop when the gradient norm of the penalised objective falls below this.
    pub tol_grad: f64,
    /// Stop when the objective decreases by less than this in one iteration.
    pub tol_cost: f64,
    /// Stop when an iterate moves less than this (pcL/100 units; Serrano's editor: TolX 0.01 in pcL).
    pub tol_x: f64,
    /// Penalty weight ρ of the constraints.
    pub penalty: f64,
    /// L-BFGS memory.
    pub memory: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            max_iters: 60,
            tol_grad: 1e-6,
            tol_cost: 1e-9,
            tol_x: 1e-5,
            penalty: 1e4,
            memory: 6,
        }
    }
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopReason {
    /// Gradient, cost or step below tolerance.
    Converged,
    /// Iteration limit.
    MaxIters,
    /// The monitor stopped the run.
    Monitor,
    /// The line search could not make progress (usually: at a kink or already optimal).
    LineSearch,
}

/// What [`minimise`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveReport {
    /// The result, inside the polytope (after the ratio-test back-off), or the last accepted
    /// iterate when the monitor stopped the run (see `last_step`).
    pub x: Vec5,
    /// Objective (without penalty) at `x`.
    pub value: f64,
    /// Accepted iterates, starting with the start point.
    pub path: Vec<Vec5>,
    /// L-BFGS iterations.
    pub iterations: u64,
    /// Objective evaluations (value + gradient together).
    pub evaluations: usize,
    /// Why it stopped.
    pub reason: StopReason,
    /// When the monitor stopped the run: the step (previous, current) it stopped on.
    pub last_step: Option<(Vec5, Vec5)>,
    /// How far the penalised minimiser was outside before the back-off (≤ 0: it was inside).
    pub violation_before_backoff: f64,
}

/// The penalised problem argmin sees.
struct Penalised<'a, O: Objective> {
    objective: &'a O,
    polytope: &'a Polytope,
    rho: f64,
    /// The facets that can be violated near the iterates (see [`Candidates`]); shared with the
    /// line search's first step ([`HullStep`]).
    near: &'a RefCell<Candidates>,
    cache: RefCell<Option<(Vec5, f64, Vec5)>>,
    evaluations: Cell<usize>,
}

/// The facets whose slack at `centre` is at most `radius`: a facet violated at `x` with
/// `‖x − centre‖ ≤ radius` is among them (unit normals: a slack changes by at most the distance
/// moved), so inside that ball the penalty needs only these (exact pruning). When an iterate or a
/// line-search probe leaves the ball, the list is rebuilt around it: one dot product per facet.
struct Candidates {
    centre: Vec5,
    radius: f64,
    facets: Vec<u32>,
}

/// Radius of a candidate ball (pcL/100 units). Measured on the `softpca bench` edit set (MERL
/// hulls, 1,600 facets; training materials are hull vertices, so up to ~250 facets lie within
/// 0.01 of a start): 0.1 keeps ~260 candidates per evaluation and rebuilds on one evaluation in
/// ten (0.03: ~110 candidates, but a rebuild on one in five, slower overall); the old scheme (all
/// facets within `‖x − x₀‖` of the start, sorted once per run) visited ~500 and spent ~50 µs
/// sorting.
const BALL_RADIUS: f64 = 0.1;

impl Candidates {
    fn around(polytope: &Polytope, centre: Vec5) -> Candidates {
        let mut c = Candidates {
            centre,
            radius: BALL_RADIUS,
            facets: Vec::new(),
        };
        c.rebuild(polytope, centre);
        c
    }

    fn rebuild(&mut self, polytope: &Polytope, centre: Vec5) {
        self.centre = centre;
        // Branch-free: write every index, keep it when the facet is near.
        self.facets.resize(polytope.len(), 0);
        let mut k = 0;
        for (i, (n, &d)) in polytope
            .normals()
            .iter()
            .zip(polytope.offsets())
            .enumerate()
        {
            self.facets[k] = i as u32;
            k += usize::from(d - dot(n, &centre) <= self.radius);
        }
        self.facets.truncate(k);
    }
}

impl<'a, O: Objective> Penalised<'a, O> {
    fn new(
        objective: &'a O,
        polytope: &'a Polytope,
        near: &'a RefCell<Candidates>,
        rho: f64,
    ) -> Self {
        Penalised {
            objective,
            polytope,
            rho,
            near,
            cache: RefCell::new(None),
            evaluations: Cell::new(0),
        }
    }

    /// Penalty value, gradient added into `grad`.
    fn penalty(&self, x: &Vec5, grad: &mut Vec5) -> f64 {
        let mut near = self.near.borrow_mut();
        // (A NaN distance also rebuilds; the caller turns a non-finite value into +∞.)
        if dist(x, &near.centre).partial_cmp(&near.radius) != Some(std::cmp::Ordering::Less) {
            near.rebuild(self.polytope, *x);
        }
        let mut value = 0.0;
        for &fi in &near.facets {
            let fi = fi as usize;
            let n = &self.polytope.normals()[fi];
            let v = dot(n, x) - self.polytope.offsets()[fi];
            if v > 0.0 {
                value += self.rho * v * v;
                let s = 2.0 * self.rho * v;
                for i in 0..NUM_COORDS {
                    grad[i] += s * n[i];
                }
            }
        }
        value
    }

    fn eval(&self, x: &Vec5) -> (f64, Vec5) {
        if let Some((cx, v, g)) = &*self.cache.borrow()
            && cx == x
        {
            return (*v, *g);
        }
        let mut g = [0.0; NUM_COORDS];
        let mut v = self.objective.eval(x, &mut g);
        v += self.penalty(x, &mut g);
        self.evaluations.set(self.evaluations.get() + 1);
        if !v.is_finite() || !g.iter().all(|c| c.is_finite()) {
            // Let the line search back off instead of propagating NaN.
            v = f64::INFINITY;
            g = [0.0; NUM_COORDS];
        }
        *self.cache.borrow_mut() = Some((*x, v, g));
        (v, g)
    }
}

fn to_arr(p: &P) -> Vec5 {
    [p[0], p[1], p[2], p[3], p[4]]
}

impl<O: Objective> CostFunction for Penalised<'_, O> {
    type Param = P;
    type Output = f64;
    fn cost(&self, p: &P) -> Result<f64, argmin::core::Error> {
        Ok(self.eval(&to_arr(p)).0)
    }
}

impl<O: Objective> Gradient for Penalised<'_, O> {
    type Param = P;
    type Gradient = P;
    fn gradient(&self, p: &P) -> Result<P, argmin::core::Error> {
        Ok(P::from(self.eval(&to_arr(p)).1))
    }
}

/// The line search: argmin's More–Thuente, started from a step that knows the hull.
///
/// Measured on the bench's edits, the penalty's stiffness (curvature 2ρ = 2·10⁴ against ~1 of the
/// objective) was where the evaluations went: a step that crosses a facet overshoots into the
/// penalty by orders of magnitude, and More–Thuente's interpolation then shrinks it by about a
/// factor 2 per evaluation (31 evaluations for the first iteration of an edit starting on a hull
/// vertex; 5–12 per iteration while sliding along a facet). The first trial step is therefore the
/// minimiser over `(0, 1]` of the *model* `φ(α) = α·∇f·d + ρ·Σ max(0, vᵢ + α·rᵢ)²` (the objective
/// linearised, the penalty exact over the penalty's candidate facets: `vᵢ` the violation of facet
/// `i` at `x`, `rᵢ = nᵢ·d`), a root of the monotone piecewise-linear `φ'` (safeguarded Newton);
/// without a facet in reach it is 1, as before. More–Thuente then runs unchanged from there (same
/// Wolfe conditions on the true objective), so only the number of trials changes.
#[derive(Clone)]
struct HullStep<'a> {
    inner: MoreThuenteLineSearch<P, P, f64>,
    polytope: &'a Polytope,
    near: &'a RefCell<Candidates>,
    rho: f64,
    dir: Option<P>,
}

impl HullStep<'_> {
    /// The model step at `x` with gradient `g` (of the penalised objective) along `d`.
    fn model_step(&self, x: &Vec5, g: &Vec5, d: &Vec5) -> f64 {
        let len = dot(d, d).sqrt();
        if !(len > 0.0 && len.is_finite()) {
            return 1.0;
        }
        // The facets the model sees: the penalty's candidates around `x` (a first guess only —
        // More–Thuente checks it on the true objective — so facets beyond the ball may be missed).
        let Ok(mut near) = self.near.try_borrow_mut() else {
            return 1.0;
        };
        if dist(x, &near.centre).partial_cmp(&near.radius) != Some(std::cmp::Ordering::Less) {
            near.rebuild(self.polytope, *x);
        }
        let mut terms: [(f64, f64); 32] = [(0.0, 0.0); 32];
        let mut m = 0usize;
        // ∇f·d = g·d minus the current penalty's share (the model has the penalty exactly).
        let mut gfd = dot(g, d);
        for &i in &near.facets {
            let n = &self.polytope.normals()[i as usize];
            let v = dot(n, x) - self.polytope.offsets()[i as usize];
            let r = dot(n, d);
            if v > 0.0 {
                gfd -= 2.0 * self.rho * v * r;
            }
            if v > 0.0 || v + r > 0.0 {
                if m == terms.len() {
                    // Many facets in reach (a large step): leave the first trial at 1.
                    return 1.0;
                }
                terms[m] = (v, r);
                m += 1;
            }
        }
        let terms = &terms[..m];
        // φ'(α) and φ''(α) of the model.
        let dphi = |a: f64| {
            let (mut s, mut c) = (gfd, 0.0);
            for &(v, r) in terms {
                let t = v + a * r;
                if t > 0.0 {
                    s += 2.0 * self.rho * r * t;
                    c += 2.0 * self.rho * r * r;
                }
            }
            (s, c)
        };
        if dphi(1.0).0.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return 1.0;
        }
        // φ' is increasing and piecewise linear, < 0 at 0 (a descent direction), > 0 at 1:
        // Newton steps inside the bracket (exact on each linear piece), bisection as a fallback.
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        let mut a = 1.0;
        for _ in 0..30 {
            let (s, c) = dphi(a);
            if s > 0.0 {
                hi = a;
            } else {
                lo = a;
            }
            if s == 0.0 || hi - lo <= 1e-12 * hi {
                break;
            }
            let newton = a - s / c;
            a = if c > 0.0 && newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
        }
        // The minimiser or a hair past it, never 0.
        hi.max(f64::EPSILON.sqrt())
    }
}

impl LineSearch<P, f64> for HullStep<'_> {
    fn search_direction(&mut self, direction: P) {
        self.dir = Some(direction);
        self.inner.search_direction(direction);
    }

    fn initial_step_length(&mut self, step_length: f64) -> Result<(), argmin::core::Error> {
        self.inner.initial_step_length(step_length)
    }
}

impl<Q> Solver<Q, St> for HullStep<'_>
where
    MoreThuenteLineSearch<P, P, f64>: Solver<Q, St>,
{
    fn name(&self) -> &str {
        "More-Thuente from the hull model's step"
    }

    fn init(
        &mut self,
        problem: &mut Problem<Q>,
        state: St,
    ) -> Result<(St, Option<KV>), argmin::core::Error> {
        if let (Some(x), Some(g), Some(d)) = (state.get_param(), state.get_gradient(), &self.dir) {
            let a = self.model_step(&to_arr(x), &to_arr(g), &to_arr(d));
            self.inner.initial_step_length(a)?;
        }
        self.inner.init(problem, state)
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<Q>,
        state: St,
    ) -> Result<(St, Option<KV>), argmin::core::Error> {
        self.inner.next_iter(problem, state)
    }

    fn terminate(&mut self, state: &St) -> TerminationStatus {
        <MoreThuenteLineSearch<P, P, f64> as Solver<Q, St>>::terminate(&mut self.inner, state)
    }
}

/// Wraps a solver: reports each accepted iterate to a [`Monitor`] and adds a step-size test.
struct Monitored<'m, S, M: Monitor> {
    inner: S,
    monitor: &'m mut M,
    path: Vec<Vec5>,
    tol_x: f64,
    last_step: Option<(Vec5, Vec5)>,
    small_step: bool,
    iterations: u64,
}

type St = IterState<P, P, (), (), (), f64>;

impl<O, S, M> Solver<O, St> for Monitored<'_, S, M>
where
    S: Solver<O, St>,
    M: Monitor,
{
    fn name(&self) -> &str {
        "monitored L-BFGS"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: St,
    ) -> Result<(St, Option<KV>), argmin::core::Error> {
        self.inner.init(problem, state)
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        state: St,
    ) -> Result<(St, Option<KV>), argmin::core::Error> {
        let prev = state.get_param().map(to_arr);
        let prev_cost = state.get_cost();
        let (state, kv) = self.inner.next_iter(problem, state)?;
        if let (Some(prev), Some(cur)) = (prev, state.get_param().map(to_arr)) {
            self.path.push(cur);
            // A tiny step only ends the run when it also gained (almost) nothing: L-BFGS's first
            // steps can be short while the gradient is still informative.
            let gain = (prev_cost - state.get_cost()).abs();
            self.iterations += 1;
            if self.iterations >= 3
                && dist(&prev, &cur) < self.tol_x
                && gain < 1e-3 * self.tol_x * (1.0 + prev_cost.abs())
            {
                self.small_step = true;
            }
            match self.monitor.step(&prev, &cur) {
                Control::Continue => {}
                Control::Stop => {
                    self.last_step = Some((prev, cur));
                    return Ok((
                        state.terminate_with(TerminationReason::SolverExit("monitor".into())),
                        kv,
                    ));
                }
                Control::Done => {
                    return Ok((state.terminate_with(TerminationReason::SolverConverged), kv));
                }
            }
        }
        Ok((state, kv))
    }

    fn terminate(&mut self, state: &St) -> TerminationStatus {
        if self.small_step {
            return TerminationStatus::Terminated(TerminationReason::SolverConverged);
        }
        self.inner.terminate(state)
    }
}

/// Minimise `objective` inside `polytope` from `start` with L-BFGS (argmin), reporting accepted
/// iterates to `monitor`. See the module docs for the constraint handling. `start` should be
/// inside `polytope` (use [`Polytope::relaxed_to_contain`] otherwise); the result is then inside
/// too, unless the monitor stopped the run (then `x` is the last accepted iterate, unclipped).
pub fn minimise<O: Objective, M: Monitor>(
    objective: &O,
    polytope: &Polytope,
    start: Vec5,
    options: &SolverOptions,
    monitor: &mut M,
) -> Result<SolveReport, SolverError> {
    if !start.iter().all(|v| v.is_finite()) {
        return Err(SolverError::BadStart(start));
    }
    let near = RefCell::new(Candidates::around(polytope, start));
    let problem = Penalised::new(objective, polytope, &near, options.penalty);
    let linesearch = HullStep {
        inner: MoreThuenteLineSearch::new(),
        polytope,
        near: &near,
        rho: options.penalty,
        dir: None,
    };
    let lbfgs = LBFGS::new(linesearch, options.memory.max(1))
        .with_tolerance_grad(options.tol_grad)
        .and_then(|s| s.with_tolerance_cost(options.tol_cost))
        .map_err(|e| SolverError::Optimiser(e.into()))?;
    let solver = Monitored {
        inner: lbfgs,
        monitor,
        path: vec![start],
        tol_x: options.tol_x,
        last_step: None,
        small_step: false,
        iterations: 0,
    };
    let result = Executor::new(problem, solver)
        .configure(|s| s.param(P::from(start)).max_iters(options.max_iters))
        .run()
        .map_err(|e| SolverError::Optimiser(e.into()))?;
    let state = result.state();
    let iterations = state.get_iter();
    let reason_raw = state.get_termination_reason().cloned();
    let last = state
        .get_param()
        .or_else(|| state.get_best_param())
        .map(to_arr);
    let evaluations = result
        .problem
        .problem
        .as_ref()
        .map_or(0, |p| p.evaluations.get());
    let solver = result.solver;
    let path = solver.path;
    let last_step = solver.last_step;
    let reason = match (&reason_raw, last_step.is_some()) {
        (_, true) => StopReason::Monitor,
        (Some(TerminationReason::MaxItersReached), _) => StopReason::MaxIters,
        (Some(TerminationReason::SolverExit(_)), _) => StopReason::LineSearch,
        _ => StopReason::Converged,
    };
    let candidate = match (last_step, last) {
        (Some((_, cur)), _) => cur,
        (None, Some(x)) if x.iter().all(|v| v.is_finite()) => x,
        // The line search failed before any accepted step: the best point is the last on the path.
        _ => path.last().copied().unwrap_or(start),
    };
    let violation_before_backoff = polytope.max_violation(&candidate);
    let x = if last_step.is_some() || violation_before_backoff <= 0.0 {
        candidate
    } else {
        // The penalty leaves the minimiser outside by ~|∇f|/2ρ (often sliding along a facet the
        // start lies on): project back onto the violated facets; fall back to the segment clip.
        polytope
            .pull_inside(&candidate, 0.0, 50)
            .unwrap_or_else(|| polytope.clip_segment(&start, &candidate))
    };
    let mut g = [0.0; NUM_COORDS];
    let value = objective.eval(&x, &mut g);
    Ok(SolveReport {
        x,
        value,
        path,
        iterations,
        evaluations,
        reason,
        last_step,
        violation_before_backoff,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(h: f64) -> Polytope {
        let mut a = Vec::new();
        let mut b = Vec::new();
        for i in 0..NUM_COORDS {
            let mut r = [0.0; NUM_COORDS];
            r[i] = 1.0;
            a.push(r);
            b.push(h);
            r[i] = -1.0;
            a.push(r);
            b.push(h);
        }
        Polytope::new(&a, &b).unwrap()
    }

    fn quadratic(centre: Vec5) -> impl Fn(&Vec5, &mut Vec5) -> f64 {
        move |x, g| {
            let mut v = 0.0;
            for i in 0..NUM_COORDS {
                let d = x[i] - centre[i];
                v += d * d * (1.0 + i as f64);
                g[i] = 2.0 * d * (1.0 + i as f64);
            }
            v
        }
    }

    #[test]
    fn unconstrained_quadratic_reaches_its_minimum() {
        let c = [0.3, -0.2, 0.1, 0.05, -0.4];
        let r = minimise(
            &quadratic(c),
            &cube(10.0),
            [0.0; NUM_COORDS],
            &SolverOptions::default(),
            &mut NoMonitor,
        )
        .unwrap();
        for i in 0..NUM_COORDS {
            assert!((r.x[i] - c[i]).abs() < 1e-5, "{:?}", r.x);
        }
        assert_eq!(r.reason, StopReason::Converged);
    }

    #[test]
    fn constrained_minimum_lies_on_the_boundary_and_inside() {
        // Minimum of the quadratic at 2 on axis 0, box of half-width 1: solution x0 = 1.
        let c = [2.0, 0.5, -3.0, 0.0, 0.2];
        let p = cube(1.0);
        let r = minimise(
            &quadratic(c),
            &p,
            [0.0; NUM_COORDS],
            &SolverOptions::default(),
            &mut NoMonitor,
        )
        .unwrap();
        assert!(p.contains(&r.x, 1e-12), "{:?}", r.x);
        let want = [1.0, 0.5, -1.0, 0.0, 0.2];
        for i in 0..NUM_COORDS {
            assert!((r.x[i] - want[i]).abs() < 1e-3, "{:?}", r.x);
        }
    }

    #[test]
    fn rotated_polytope_and_nonconvex_objective() {
        // Half-space x0 + x1 ≤ 1 (row not normalised) and a Rosenbrock-like valley.
        let p = Polytope::new(&[[2.0, 2.0, 0.0, 0.0, 0.0]], &[2.0]).unwrap();
        let f = |x: &Vec5, g: &mut Vec5| {
            let a = 1.0 - x[0];
            let b = x[1] - x[0] * x[0];
            g.fill(0.0);
            g[0] = -2.0 * a - 40.0 * b * x[0];
            g[1] = 20.0 * b;
            let mut v = a * a + 10.0 * b * b;
            for i in 2..NUM_COORDS {
                v += x[i] * x[i];
                g[i] = 2.0 * x[i];
            }
            v
        };
        let r = minimise(
            &f,
            &p,
            [-0.5, 0.5, 0.3, 0.0, 0.1],
            &SolverOptions::default(),
            &mut NoMonitor,
        )
        .unwrap();
        assert!(p.contains(&r.x, 1e-12));
        // The unconstrained minimum (1, 1) is cut off: the optimum is on x0 + x1 = 1.
        assert!((r.x[0] + r.x[1] - 1.0).abs() < 1e-3, "{:?}", r.x);
        assert!(r.value < f(&[-0.5, 0.5, 0.3, 0.0, 0.1], &mut [0.0; NUM_COORDS]));
    }

    #[test]
    fn monitor_stops_and_reports_the_step() {
        let c = [1.0, 0.0, 0.0, 0.0, 0.0];
        let mut seen = 0;
        let mut m = |prev: &Vec5, cur: &Vec5| {
            seen += 1;
            if prev[0] < 0.5 && cur[0] >= 0.5 {
                Control::Stop
            } else {
                Control::Continue
            }
        };
        let r = minimise(
            &quadratic(c),
            &cube(10.0),
            [0.0; NUM_COORDS],
            &SolverOptions::default(),
            &mut m,
        )
        .unwrap();
        assert_eq!(r.reason, StopReason::Monitor);
        let (prev, cur) = r.last_step.unwrap();
        assert!(prev[0] < 0.5 && cur[0] >= 0.5);
        assert!(seen >= 1);
        assert_eq!(r.path.first(), Some(&[0.0; NUM_COORDS]));
    }

    /// `containing` is the polytope itself for a point inside (facets on it included) and the
    /// relaxation for a point outside.
    #[test]
    fn containing_borrows_inside_and_relaxes_outside() {
        let p = cube(1.0);
        for x in [[0.2, -0.3, 0.0, 0.5, 0.9], [1.0, 0.0, 0.0, 0.0, -1.0]] {
            let c = p.containing(&x);
            assert!(matches!(c, std::borrow::Cow::Borrowed(_)), "{x:?}");
            assert_eq!(*c, p.relaxed_to_contain(&x));
        }
        let out = [1.5, 0.0, -2.0, 0.0, 0.0];
        let c = p.containing(&out);
        assert!(matches!(c, std::borrow::Cow::Owned(_)));
        assert_eq!(*c, p.relaxed_to_contain(&out));
        assert!(c.contains(&out, 1e-12) && *c != p);
    }

    #[test]
    fn relaxation_contains_an_outside_start_and_edits_move_inwards_only() {
        let p = cube(1.0);
        let start = [1.5, 0.0, 0.0, 0.0, 0.0];
        assert!(!p.contains(&start, 0.0));
        let q = p.relaxed_to_contain(&start);
        assert!(q.contains(&start, 1e-12));
        // The objective pulls further out along axis 0: the relaxed facet holds it at 1.5.
        let r = minimise(
            &quadratic([3.0, 0.0, 0.0, 0.0, 0.0]),
            &q,
            start,
            &SolverOptions::default(),
            &mut NoMonitor,
        )
        .unwrap();
        assert!(r.x[0] <= 1.5 + 1e-12 && r.x[0] > 1.49, "{:?}", r.x);
        // Pulling inwards is free.
        let r = minimise(
            &quadratic([0.2, 0.0, 0.0, 0.0, 0.0]),
            &q,
            start,
            &SolverOptions::default(),
            &mut NoMonitor,
        )
        .unwrap();
        assert!((r.x[0] - 0.2).abs() < 1e-4);
    }

    #[test]
    fn sliding_along_a_facet_through_the_start_is_not_blocked() {
        // Start on the facet x0 ≤ 1; the minimum lies further along the facet (and beyond it).
        let p = cube(1.0);
        let start = [1.0, 0.0, 0.0, 0.0, 0.0];
        let r = minimise(
            &quadratic([2.0, 0.8, 0.0, 0.0, 0.0]),
            &p,
            start,
            &SolverOptions::default(),
            &mut NoMonitor,
        )
        .unwrap();
        assert!(p.contains(&r.x, 0.0), "{:?}", r.x);
        assert!(
            (r.x[0] - 1.0).abs() < 1e-3 && (r.x[1] - 0.8).abs() < 1e-3,
            "{:?}",
            r.x
        );
    }

    #[test]
    fn first_line_search_step_is_the_hull_models_minimiser() {
        let p = cube(1.0);
        let x = [0.95, 0.0, 0.0, 0.0, 0.0];
        let near = RefCell::new(Candidates::around(&p, x));
        let rho = 1e4;
        let hs = HullStep {
            inner: MoreThuenteLineSearch::new(),
            polytope: &p,
            near: &near,
            rho,
            dir: None,
        };
        // ∇f = (−1, 0, …) along d = e₀: the facet x₀ ≤ 1 is crossed at α = 0.05, then the penalty
        // slope 2ρ(α − 0.05) balances the objective's slope 1.
        let a = hs.model_step(&x, &[-1.0, 0.0, 0.0, 0.0, 0.0], &[1.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((a - (0.05 + 0.5 / rho)).abs() < 1e-12, "{a}");
        // No facet in reach: the plain unit step.
        let a = hs.model_step(&x, &[0.0, -1.0, 0.0, 0.0, 0.0], &[0.0, 0.01, 0.0, 0.0, 0.0]);
        assert_eq!(a, 1.0);
        // Already outside, moving back in: the step stops where the violation is balanced.
        let y = [1.01, 0.0, 0.0, 0.0, 0.0];
        let g = [2.0 * rho * 0.01 - 1.0, 0.0, 0.0, 0.0, 0.0];
        let a = hs.model_step(&y, &g, &[-0.02, 0.0, 0.0, 0.0, 0.0]);
        let want = (0.01 - 0.5 / rho) / 0.02;
        assert!((a - want).abs() < 1e-9, "{a} vs {want}");
    }

    #[test]
    fn ratio_test_is_exact() {
        let p = cube(1.0);
        let t = p.max_step(&[0.0; NUM_COORDS], &[4.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((t - 0.25).abs() < 1e-15);
        assert_eq!(p.max_step(&[0.0; NUM_COORDS], &[0.5; NUM_COORDS]), 1.0);
        assert!(Polytope::new(&[[0.0; NUM_COORDS]], &[-1.0]).is_err());
        assert!(Polytope::new(&[[f64::NAN; NUM_COORDS]], &[1.0]).is_err());
        assert_eq!(
            Polytope::new(&[[0.0; NUM_COORDS]], &[1.0]).unwrap().len(),
            0
        );
    }

    #[test]
    fn pruned_penalty_equals_full_penalty() {
        // Many random facets: the pruned evaluation must equal the brute-force sum.
        let mut s = 7u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let a: Vec<Vec5> = (0..300)
            .map(|_| [rnd(), rnd(), rnd(), rnd(), rnd()])
            .collect();
        let b: Vec<f64> = (0..300).map(|_| 0.3 + rnd().abs()).collect();
        let p = Polytope::new(&a, &b).unwrap();
        let zero = |_: &Vec5, g: &mut Vec5| {
            g.fill(0.0);
            0.0
        };
        let near = RefCell::new(Candidates::around(&p, [0.0; NUM_COORDS]));
        let pen = Penalised::new(&zero, &p, &near, 10.0);
        let mut x = [0.0; NUM_COORDS];
        for k in 0..400 {
            // Jumps (rebuilding the candidate ball) and small moves inside it.
            let scale = if k % 4 == 0 { 1.0 } else { 0.01 };
            for v in &mut x {
                *v = if scale == 1.0 {
                    rnd()
                } else {
                    *v + scale * rnd()
                };
            }
            let mut g = [0.0; NUM_COORDS];
            let v = pen.penalty(&x, &mut g);
            let mut want = 0.0;
            let mut gw = [0.0; NUM_COORDS];
            for (n, d) in p.normals().iter().zip(p.offsets()) {
                let viol = dot(n, &x) - d;
                if viol > 0.0 {
                    want += 10.0 * viol * viol;
                    for i in 0..NUM_COORDS {
                        gw[i] += 20.0 * viol * n[i];
                    }
                }
            }
            assert!((v - want).abs() <= 1e-12 * (1.0 + want));
            for i in 0..NUM_COORDS {
                assert!((g[i] - gw[i]).abs() <= 1e-10 * (1.0 + gw[i].abs()));
            }
        }
    }
}
