//! A test double of [`EditBackend`]: **not the softpca method**. Attributes are logistic functions of
//! fixed linear forms of the point, an edit solves for the target along that attribute's gradient
//! inside the box [−1, 1]⁵ (its "hull"), the table is the original scaled by `exp(p₀ − p₀,start)`
//! (so it stays a valid, non-negative table and visibly changes brightness), navigation between the
//! bases is the identity, and the specularity is `σ(3·p₁)` with the real hysteresis rule.
//! The UI tests use it to check wiring (slider → edit → table → preview, undo/redo, picking), and
//! the app offers it only behind `--demo-backend`, labelled as a fake.

use super::{BackendFactory, EditBackend, EditOutcome, Holds, SwitchEvent};
use brdf_core::table::BrdfTable;
use softpca::Attribute;
use softpca::BasisKind;
use softpca_basis::basis::NUM_COORDS;
use softpca_edit::polytope::Vec5;
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;
use std::sync::Arc;

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

fn logit(y: f64) -> f64 {
    let y = y.clamp(1e-6, 1.0 - 1e-6);
    (y / (1.0 - y)).ln()
}

/// Weights of attribute `a`: a fixed, distinct direction per attribute.
fn weights(a: usize) -> [f64; NUM_COORDS] {
    let mut w = [0.0; NUM_COORDS];
    for (k, wk) in w.iter_mut().enumerate() {
        let s = ((a * 7 + k * 3) % 11) as f64 / 11.0 - 0.45;
        *wk = 2.0 * s + if k == a % NUM_COORDS { 1.5 } else { 0.0 };
    }
    w
}

fn predict_at(a: usize, p: &Vec5) -> f64 {
    let w = weights(a);
    sigmoid(w.iter().zip(p).map(|(w, x)| w * x).sum::<f64>())
}

#[derive(Clone, Debug)]
struct Step {
    point: Vec5,
    basis: BasisKind,
    path: Vec<(BasisKind, Vec5)>,
    switches: Vec<SwitchEvent>,
}

/// The fake backend (see the module docs).
pub struct FakeBackend {
    original: Arc<BrdfTable>,
    start: Vec5,
    current: Step,
    table: Arc<BrdfTable>,
    undo: Vec<Step>,
    redo: Vec<Step>,
    thresholds: (f64, f64),
    /// Number of tables reconstructed (tests check that edits reach the table).
    pub reconstructions: usize,
}

impl FakeBackend {
    /// A session on `table`, starting at the origin.
    pub fn new(table: Arc<BrdfTable>) -> FakeBackend {
        let start = [0.0; NUM_COORDS];
        let basis = if sigmoid(3.0 * start[1]) >= 0.4 {
            BasisKind::Full
        } else {
            BasisKind::Soft
        };
        FakeBackend {
            original: table.clone(),
            start,
            current: Step {
                point: start,
                basis,
                path: vec![(basis, start)],
                switches: Vec::new(),
            },
            table,
            undo: Vec::new(),
            redo: Vec::new(),
            thresholds: (0.4, 0.35),
            reconstructions: 0,
        }
    }

    fn reconstruct(&mut self) {
        let scale = (self.current.point[0] - self.start[0]).exp() as f32;
        let values: Vec<f32> = self
            .original
            .values()
            .iter()
            .map(|&v| if v < 0.0 { v } else { v * scale })
            .collect();
        if let Ok(t) = BrdfTable::from_channel_major(self.original.grid(), values) {
            self.table = Arc::new(t);
            self.reconstructions += 1;
        }
    }

    fn spec(p: &Vec5) -> f64 {
        sigmoid(3.0 * p[1])
    }

    fn move_to(&mut self, target_point: Vec5) {
        let mut step = self.current.clone();
        let from = step.point;
        // Walk in 8 steps, applying the hysteresis rule at each.
        for i in 1..=8 {
            let t = i as f64 / 8.0;
            let mut p = [0.0; NUM_COORDS];
            for k in 0..NUM_COORDS {
                p[k] = from[k] + (target_point[k] - from[k]) * t;
            }
            let s = Self::spec(&p);
            let (up, down) = self.thresholds;
            let next = match step.basis {
                BasisKind::Soft if s > up => BasisKind::Full,
                BasisKind::Full if s < down => BasisKind::Soft,
                b => b,
            };
            if next != step.basis {
                step.switches.push(SwitchEvent {
                    from: step.basis,
                    to: next,
                    at_from: p,
                    at_to: p,
                    specularity: s,
                });
                step.basis = next;
            }
            step.path.push((step.basis, p));
            step.point = p;
        }
        self.undo.push(std::mem::replace(&mut self.current, step));
        self.redo.clear();
        self.reconstruct();
    }
}

impl EditBackend for FakeBackend {
    fn name(&self) -> &str {
        "FAKE test backend (not the softpca method)"
    }

    fn attributes(&self) -> [f64; ATTRIBUTE_COUNT] {
        std::array::from_fn(|a| predict_at(a, &self.current.point))
    }

    fn original_attributes(&self) -> [f64; ATTRIBUTE_COUNT] {
        std::array::from_fn(|a| predict_at(a, &self.start))
    }

    fn edit(
        &mut self,
        attribute: Attribute,
        target: f64,
        holds: &Holds,
    ) -> Result<EditOutcome, String> {
        // The fake holds only the others' weight (locks, body and class are softpca's).
        let hold_others = holds.others;
        if !(0.0..=1.0).contains(&target) {
            return Err(format!("target {target} outside [0, 1]"));
        }
        let a = attribute.index();
        let w = weights(a);
        let p = self.current.point;
        let z = w.iter().zip(&p).map(|(w, x)| w * x).sum::<f64>();
        let ww = w.iter().map(|w| w * w).sum::<f64>();
        // Holding others shortens the step (a crude stand-in for the real trade-off).
        let t = (logit(target) - z) / ww / (1.0 + hold_others.max(0.0));
        let mut q = [0.0; NUM_COORDS];
        for k in 0..NUM_COORDS {
            q[k] = (p[k] + t * w[k]).clamp(-1.0, 1.0);
        }
        let before = self.current.basis;
        let clamped = (0..NUM_COORDS).any(|k| (p[k] + t * w[k]).abs() > 1.0);
        self.move_to(q);
        let attributes = self.attributes();
        let stop_reason = Some(
            if clamped {
                "it reached the edge of the fake's box of materials"
            } else if hold_others > 0.0 {
                "holding the other attributes shortened the step"
            } else {
                "the fake's step ended there"
            }
            .to_string(),
        );
        Ok(EditOutcome {
            attributes,
            basis: self.current.basis,
            switched: before != self.current.basis,
            requested: target,
            reached: attributes[a],
            stop_reason,
        })
    }

    fn undo(&mut self) -> bool {
        match self.undo.pop() {
            Some(prev) => {
                self.redo.push(std::mem::replace(&mut self.current, prev));
                self.reconstruct();
                true
            }
            None => false,
        }
    }

    fn redo(&mut self) -> bool {
        match self.redo.pop() {
            Some(next) => {
                self.undo.push(std::mem::replace(&mut self.current, next));
                self.reconstruct();
                true
            }
            None => false,
        }
    }

    fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    fn table(&self) -> Arc<BrdfTable> {
        self.table.clone()
    }

    fn active_basis(&self) -> BasisKind {
        self.current.basis
    }

    fn specularity(&self) -> f64 {
        Self::spec(&self.current.point)
    }

    fn thresholds(&self) -> (f64, f64) {
        self.thresholds
    }

    fn point(&self, _basis: BasisKind) -> Vec5 {
        self.current.point
    }

    fn predict(&self, _basis: BasisKind, attribute: Attribute, point: &Vec5) -> f64 {
        predict_at(attribute.index(), point)
    }

    fn in_hull(&self, _basis: BasisKind, point: &Vec5) -> bool {
        point.iter().map(|x| x * x).sum::<f64>() <= 1.0
    }

    fn axis_range(&self, _basis: BasisKind, _axis: usize) -> (f64, f64) {
        (-1.2, 1.2)
    }

    fn path(&self, _basis: BasisKind) -> Vec<Vec5> {
        self.current.path.iter().map(|(_, p)| *p).collect()
    }

    fn switch_events(&self) -> Vec<SwitchEvent> {
        self.current.switches.clone()
    }

    fn jump_to(&mut self, _basis: BasisKind, point: Vec5) -> Result<(), String> {
        if point.iter().any(|x| !x.is_finite()) {
            return Err("picked point is not finite".into());
        }
        let mut q = point;
        for x in &mut q {
            *x = x.clamp(-1.0, 1.0);
        }
        self.move_to(q);
        Ok(())
    }
}

/// Factory of [`FakeBackend`]s.
#[derive(Clone, Copy, Debug, Default)]
pub struct FakeFactory;

impl BackendFactory for FakeFactory {
    fn name(&self) -> &str {
        "FAKE test backend (not the softpca method)"
    }

    fn open(&self, table: Arc<BrdfTable>) -> Result<Box<dyn EditBackend>, String> {
        Ok(Box::new(FakeBackend::new(table)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brdf_core::merl::Grid;

    #[test]
    fn fake_edit_reaches_target_and_undoes() {
        let t = Arc::new(BrdfTable::constant(
            Grid::new(4, 4, 8).expect("grid"),
            [0.1; 3],
            Some(0.0),
        ));
        let mut b = FakeBackend::new(t);
        let g0 = b.attributes()[Attribute::Glossy.index()];
        let out = b
            .edit(Attribute::Glossy, 0.8, &Holds::others(0.0))
            .expect("edit");
        assert!(
            (out.attributes[Attribute::Glossy.index()] - 0.8).abs() < 0.05,
            "{out:?}"
        );
        assert!(b.undo());
        assert!((b.attributes()[Attribute::Glossy.index()] - g0).abs() < 1e-12);
        assert!(b.redo());
        assert!(!b.redo());
        assert!(b.edit(Attribute::Glossy, 1.5, &Holds::others(0.0)).is_err());
    }
}
