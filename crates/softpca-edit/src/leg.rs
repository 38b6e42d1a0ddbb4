//! One leg of an edit: the objective in one basis (the reach phase's targets, the hold phase's
//! augmented Lagrangian), the specularity and the residual weight along it, and navigation of a
//! point to the other basis.

// Small fixed-size numeric kernels read best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::body::BodyLightness;
use super::context::EditContext;
use super::polytope::Vec5;
use super::solver::Objective;
use super::switching::CarriedOffset;
use softpca_basis::basis::{BasisKind, Coefficients, NUM_COORDS};
use softpca_basis::lab;
use softpca_basis::mapping::LOG_EPS;
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;

pub(super) const Y_ROW: [f64; 3] = lab::RGB_TO_XYZ[1];

pub(super) fn y_sum() -> f64 {
    Y_ROW[0] + Y_ROW[1] + Y_ROW[2]
}

/// Everything evaluated at one point of a leg.
pub(super) struct LegPoint {
    pub(super) alpha: [[f64; 3]; NUM_COORDS],
    /// ∂α_k,ch/∂x_k (same for all channels).
    pub(super) g: [f64; NUM_COORDS],
    pub(super) w: f64,
    pub(super) dw: Vec5,
    pub(super) spec: f64,
    pub(super) dspec: Vec5,
}

/// One leg of an edit: the optimisation in one basis.
pub(super) struct Leg<'a> {
    pub(super) s: &'a EditContext,
    pub(super) basis: BasisKind,
    pub(super) base: [[f64; 3]; NUM_COORDS],
    pub(super) base_y: [f64; NUM_COORDS],
    pub(super) targets: &'a [(usize, f64)],
    pub(super) hold: Option<&'a [f64; ATTRIBUTE_COUNT]>,
    /// The hold's weight of each attribute (0 for the targets): `hold_others`, or the pin
    /// weight for a pinned or set attribute.
    pub(super) weights: [f64; ATTRIBUTE_COUNT],
    /// `ln Y` of the body colour the hold keeps (`None`: the body is not held).
    pub(super) body: Option<f64>,
    /// The body term's weight `w_b`.
    pub(super) body_weight: f64,
    /// A light hold of the body ([`BodyLinear`]): `ln Y` taken to first order about the leg's
    /// start instead of evaluated at every point.
    pub(super) body_linear: Option<BodyLinear>,
    pub(super) is_target: [bool; ATTRIBUTE_COUNT],
    pub(super) x0: Vec5,
    /// Where the hold phase's pull draws (the tie-breaker among equally held points): the
    /// original material's point in this basis, so that the result does not depend on the path
    /// (the reach phase's conditioning pull draws toward `x0`).
    pub(super) pull_to: Vec5,
    pub(super) carry: CarriedOffset,
    pub(super) goal: Goal,
}

/// `ln Y` of the body colour to first order about a point `at`: `log_y + grad·(x − at)`. A
/// light hold of the body (an edit whose target means a change of body) needs only its trend
/// along a step, and its cost is then that of a dot product.
#[derive(Clone, Copy, Debug)]
pub(super) struct BodyLinear {
    pub(super) at: Vec5,
    pub(super) log_y: f64,
    pub(super) grad: Vec5,
}

/// What a leg minimises: first the targets alone (reach), then, on the targets' level set, the
/// drift of the other attributes and the distance from the start (hold).
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Goal {
    /// `Σ_targets (v_a − t_a)² + λ_r‖x − x₀‖²` with a tiny `λ_r` (conditioning only): the
    /// target is never traded against anything.
    Reach,
    /// The augmented Lagrangian of `min Σ_others w_a·(v_a − h_a)² + w_b·(ln Y_body − ln Y_ref)²
    /// + λ‖x − x_o‖²` (`x_o` the original's point, [`Leg::pull_to`]; the body term when the leg
    /// holds the body) subject to
    /// `v_a = t_a` for every target: `… + Σ_targets (μ_a·c_a + ρ/2·c_a²)`, `c_a = v_a − t_a`.
    Hold {
        /// Multiplier estimates μ, one per target (the order of `targets`).
        multipliers: Vec<f64>,
        /// Penalty weight ρ.
        rho: f64,
    },
}

/// Weight of the pull toward the start during the reach phase: small enough never to hold the
/// target back measurably (the pull's share of the gradient is ~1e-5 of the target's), large
/// enough to make the flat directions of the objective well-posed.
pub(super) const REACH_PULL: f64 = 1e-5;

impl Leg<'_> {
    pub(super) fn point(&self, x: &Vec5) -> LegPoint {
        let ys = y_sum();
        let mut alpha = self.base;
        let mut g = [0.0; NUM_COORDS];
        for k in 0..NUM_COORDS {
            let l = 100.0 * x[k];
            let dy = (lab::y_from_l_star(l) - self.base_y[k]) / ys;
            for ch in 0..3 {
                alpha[k][ch] += dy;
            }
            g[k] = 100.0 * lab::dy_dl_star(l) / ys;
        }
        let a = &self.s.anchors[self.basis];
        let d = &self.s.models.data[self.basis];
        let o = a.origin.rgb();
        let sigma2 = self.s.options.residual_fade.max(1e-12).powi(2);
        let mut d2 = 0.0;
        let mut dd2 = [0.0; NUM_COORDS];
        for k in 0..NUM_COORDS {
            let mut sdiff = 0.0;
            for ch in 0..3 {
                let e = alpha[k][ch] - o[k][ch];
                d2 += d.s2n[k] * e * e / 3.0;
                sdiff += e;
            }
            dd2[k] = d.s2n[k] * 2.0 / 3.0 * sdiff * g[k];
        }
        let w = (-d2 / sigma2).exp();
        let dw = dd2.map(|v| -w * v / sigma2);
        let mut spec = 0.0;
        let mut dspec = [0.0; NUM_COORDS];
        for ch in 0..3 {
            let mut m = d.msd_off + w * a.res_msd[ch];
            for k in 0..NUM_COORDS {
                m += d.msd_q[k] * alpha[k][ch];
            }
            let e = m.min(80.0).exp();
            let v = (e - LOG_EPS) * d.msd_inv_c;
            if v > 0.0 {
                spec += v / 3.0;
                for k in 0..NUM_COORDS {
                    dspec[k] += e * d.msd_inv_c / 3.0 * (d.msd_q[k] * g[k] + a.res_msd[ch] * dw[k]);
                }
            }
        }
        LegPoint {
            alpha,
            g,
            w,
            dw,
            spec,
            dspec,
        }
    }

    /// pcL/100 in the other basis and its Jacobian `∂y/∂x`.
    pub(super) fn other(
        &self,
        p: &LegPoint,
    ) -> (
        Vec5,
        [[f64; NUM_COORDS]; NUM_COORDS],
        [[f64; 3]; NUM_COORDS],
    ) {
        let nav = &self.s.nav[self.basis];
        let ab = nav.apply(&p.alpha, p.w);
        let mut y = [0.0; NUM_COORDS];
        let mut jac = [[0.0; NUM_COORDS]; NUM_COORDS];
        let ys = y_sum();
        for k in 0..NUM_COORDS {
            let yb = Y_ROW[0] * ab[k][0] + Y_ROW[1] * ab[k][1] + Y_ROW[2] * ab[k][2];
            y[k] = lab::l_star_from_y(yb) / 100.0;
            let s = lab::dl_star_dy(yb) / 100.0;
            let rho_y =
                Y_ROW[0] * nav.rho[k][0] + Y_ROW[1] * nav.rho[k][1] + Y_ROW[2] * nav.rho[k][2];
            for j in 0..NUM_COORDS {
                jac[k][j] = s * (nav.map.a[k][j] * p.g[j] * ys + rho_y * p.dw[j]);
            }
        }
        (y, jac, ab)
    }

    /// Displayed attributes for the attributes in `want` (0 for the others): the active basis'
    /// networks plus the offset carried across the last switch (faded with specularity).
    pub(super) fn displayed(
        &self,
        x: &Vec5,
        p: &LegPoint,
        want: &[bool; ATTRIBUTE_COUNT],
    ) -> [f64; ATTRIBUTE_COUNT] {
        let (fw, _) = self
            .carry
            .fade(self.basis, p.spec, self.s.options.offset_fade_factor);
        let mut out = self.s.models.data[self.basis].nets.values(x, want);
        for a in 0..ATTRIBUTE_COUNT {
            if want[a] {
                out[a] += fw * self.carry.offset[a];
            }
        }
        out
    }

    /// `ln Y` of the body colour at `p` and its gradient (`None`: the leg does not hold the body,
    /// or the original has no body cell).
    pub(super) fn body_lightness(&self, p: &LegPoint) -> Option<BodyLightness> {
        let rows = &self.s.anchors[self.basis].body;
        (self.body.is_some() && !rows.is_empty())
            .then(|| rows.log_lightness(&p.alpha, &p.g, p.w, &p.dw))
    }

    /// The body term `w_b·(ln Y − ln Y_ref)²` at `x` (`p`) and its gradient (zero when not
    /// held; `ln Y` to first order about the leg's start for a light hold).
    fn body_term(&self, x: &Vec5, p: &LegPoint) -> (f64, Vec5) {
        if let (Some(reference), Some(l)) = (self.body, &self.body_linear) {
            let wb = self.body_weight;
            let e = l.log_y - reference
                + (0..NUM_COORDS)
                    .map(|k| l.grad[k] * (x[k] - l.at[k]))
                    .sum::<f64>();
            return (wb * e * e, l.grad.map(|g| 2.0 * wb * e * g));
        }
        match (self.body, self.body_lightness(p)) {
            (Some(reference), Some(b)) => {
                let wb = self.body_weight;
                let e = b.log_y - reference;
                (wb * e * e, b.grad.map(|g| 2.0 * wb * e * g))
            }
            _ => (0.0, [0.0; NUM_COORDS]),
        }
    }

    pub(super) fn want(&self) -> [bool; ATTRIBUTE_COUNT] {
        if self.hold.is_some() && self.goal != Goal::Reach {
            [true; ATTRIBUTE_COUNT]
        } else {
            self.is_target
        }
    }

    /// The same leg minimising `goal` toward the levels `targets` (same start, basis, carry).
    pub(super) fn with_goal<'b>(&'b self, goal: Goal, targets: &'b [(usize, f64)]) -> Leg<'b> {
        Leg {
            s: self.s,
            basis: self.basis,
            base: self.base,
            base_y: self.base_y,
            targets,
            hold: self.hold,
            weights: self.weights,
            body: self.body,
            body_weight: self.body_weight,
            body_linear: self.body_linear,
            is_target: self.is_target,
            x0: self.x0,
            pull_to: self.pull_to,
            carry: self.carry,
            goal,
        }
    }

    pub(super) fn coefficients(&self, x: &Vec5) -> Coefficients {
        Coefficients::from_rgb(self.point(x).alpha)
    }
}

impl Objective for Leg<'_> {
    /// The leg's [`Goal`] over the displayed values `v_a = z_a(x) + fade(spec(x))·offset_a`; its
    /// gradient is `Σ_a c_a ∇v_a + 2λ(x − x₀)` with `c_a = ∂f/∂v_a` (`2(v_a − t_a)` when
    /// reaching; `μ_a + ρ·c_a` for a target and `2w_h(v_a − h_a)` for the others when holding),
    /// which the networks sum in one pass.
    fn eval(&self, x: &Vec5, grad: &mut Vec5) -> f64 {
        let p = self.point(x);
        let want = self.want();
        let (fw, dfw) = self
            .carry
            .fade(self.basis, p.spec, self.s.options.offset_fade_factor);
        let off = &self.carry.offset;
        let wts = &self.weights;
        let mut f = 0.0;
        // Σ_a c_a·offset_a: the carried offset's share of the gradient, along ∇spec.
        let mut c_off = 0.0;
        let (_, g) = self.s.models.data[self.basis]
            .nets
            .eval_weighted(x, &want, |z| {
                let mut c = [0.0; ATTRIBUTE_COUNT];
                let hold = match &self.goal {
                    Goal::Reach => {
                        for &(a, t) in self.targets {
                            let e = z[a] + fw * off[a] - t;
                            f += e * e;
                            c[a] = 2.0 * e;
                        }
                        None
                    }
                    Goal::Hold { multipliers, rho } => {
                        for (&(a, t), &mu) in self.targets.iter().zip(multipliers) {
                            let e = z[a] + fw * off[a] - t;
                            f += mu * e + 0.5 * rho * e * e;
                            c[a] = mu + rho * e;
                        }
                        self.hold
                    }
                };
                if let Some(h) = hold {
                    for a in 0..ATTRIBUTE_COUNT {
                        if self.is_target[a] {
                            continue;
                        }
                        let e = z[a] + fw * off[a] - h[a];
                        f += wts[a] * e * e;
                        c[a] = 2.0 * wts[a] * e;
                    }
                }
                for a in 0..ATTRIBUTE_COUNT {
                    c_off += c[a] * off[a];
                }
                c
            });
        *grad = g;
        if c_off != 0.0 && dfw != 0.0 {
            for j in 0..NUM_COORDS {
                grad[j] += c_off * dfw * p.dspec[j];
            }
        }
        let (lam, to) = match self.goal {
            Goal::Reach => (REACH_PULL, &self.x0),
            Goal::Hold { .. } => {
                let (fb, gb) = self.body_term(x, &p);
                f += fb;
                for j in 0..NUM_COORDS {
                    grad[j] += gb[j];
                }
                (self.s.options.pull, &self.pull_to)
            }
        };
        for j in 0..NUM_COORDS {
            let e = x[j] - to[j];
            f += lam * e * e;
            grad[j] += 2.0 * lam * e;
        }
        f
    }
}
