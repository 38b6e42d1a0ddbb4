//! The drag sweep: does a slider move the material smoothly?
//!
//! For every material × attribute a slider is dragged from the material's value up to
//! [`DragParams::to`] and down to [`DragParams::from`] in steps of [`DragParams::step`], each
//! frame a preview from the start state (as the editor does). A step *jumps* when another
//! attribute moves by more than [`DragParams::attribute_jump`] or the body lightness by more than
//! [`DragParams::body_jump`] (relative); every change of the end's basis along one direction is a
//! switch.

use super::{error::EditError, models::EditModels, options::EditOptions, session::EditSession};
use crate::sweep::quantile;
use brdf_core::table::BrdfTable;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use softpca_perceptual::attributes::{ATTRIBUTE_COUNT, Attribute};
use std::sync::Arc;

/// What to drag.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DragParams {
    /// Attributes dragged (default: all 14).
    pub attributes: Vec<Attribute>,
    /// Lowest value a drag goes to.
    pub from: f64,
    /// Highest value a drag goes to.
    pub to: f64,
    /// The slider's step between frames.
    pub step: f64,
    /// A step jumps when another attribute moves more than this…
    pub attribute_jump: f64,
    /// …or the body lightness changes by more than this fraction.
    pub body_jump: f64,
    /// Session options.
    pub options: EditOptions,
}

impl Default for DragParams {
    fn default() -> Self {
        DragParams {
            attributes: Attribute::ALL.to_vec(),
            from: 0.1,
            to: 0.9,
            step: 0.025,
            attribute_jump: 0.1,
            body_jump: 0.25,
            options: EditOptions::default(),
        }
    }
}

/// One material's drags of one attribute (up and down from its value).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DragCase {
    /// Material name.
    pub material: String,
    /// Dragged attribute.
    pub attribute: Attribute,
    /// Steps taken (both directions).
    pub steps: usize,
    /// Steps that jump.
    pub jumps: usize,
    /// Of those, steps where another attribute jumps.
    pub attribute_jumps: usize,
    /// Largest move of another attribute in one step.
    pub largest_other_step: f64,
    /// Largest relative change of the body lightness in one step.
    pub largest_body_step: f64,
    /// Basis changes along the upward drag.
    pub switches_up: usize,
    /// Basis changes along the downward drag.
    pub switches_down: usize,
    /// Median preview time of a frame, ms.
    pub median_frame_ms: f64,
}

/// Figures over the drags.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DragSummary {
    /// Drags (material × attribute, both directions counted as one).
    pub drags: usize,
    /// Steps over all drags.
    pub steps: usize,
    /// Fraction of the steps that do not jump.
    pub frac_smooth_steps: f64,
    /// Drags with at least one jump.
    pub drags_with_jump: usize,
    /// Fraction of the steps in which no other attribute jumps (the body aside).
    pub frac_steps_without_attribute_jump: f64,
    /// Most basis changes of one monotone drag.
    pub max_switches_one_way: usize,
    /// Median over drags of the median frame time, ms.
    pub median_frame_ms: f64,
}

/// The frames' targets from `v0` toward `end` in steps of `step` (excluding `v0`).
fn frames(v0: f64, end: f64, step: f64) -> Vec<f64> {
    let n = ((end - v0).abs() / step + 1e-9).floor() as usize;
    (1..=n)
        .map(|k| v0 + (end - v0).signum() * k as f64 * step)
        .collect()
}

/// Drag one attribute of `s` from its start: the case.
fn drag(
    s: &EditSession,
    name: &str,
    attribute: Attribute,
    p: &DragParams,
) -> Result<DragCase, EditError> {
    let start = s.current().clone();
    let a = attribute.index();
    let v0 = start.attributes[a];
    let floor = crate::body::BODY_LIGHTNESS_FLOOR;
    let body0 = s.body_lightness(&start).map(|y| y + floor);
    let mut case = DragCase {
        material: name.to_string(),
        attribute,
        steps: 0,
        jumps: 0,
        attribute_jumps: 0,
        largest_other_step: 0.0,
        largest_body_step: 0.0,
        switches_up: 0,
        switches_down: 0,
        median_frame_ms: 0.0,
    };
    let mut times = Vec::new();
    for (end, up) in [(p.to, true), (p.from, false)] {
        let (mut prev_attrs, mut prev_body, mut prev_basis) =
            (start.attributes, body0, start.basis);
        let mut switches = 0;
        for t in frames(v0, end, p.step) {
            let o = s.outcome_from(&start, &[(attribute, t.clamp(0.0, 1.0))])?;
            times.push(o.elapsed_ms);
            let attrs = o.state.attributes;
            let other = (0..ATTRIBUTE_COUNT)
                .filter(|&b| b != a)
                .map(|b| (attrs[b] - prev_attrs[b]).abs())
                .fold(0.0, f64::max);
            let body = s.body_lightness(&o.state).map(|y| y + floor);
            let body_step = match (prev_body, body) {
                (Some(b0), Some(b1)) if b0 > 0.0 => (b1 / b0 - 1.0).abs(),
                _ => 0.0,
            };
            case.steps += 1;
            case.largest_other_step = case.largest_other_step.max(other);
            case.largest_body_step = case.largest_body_step.max(body_step);
            if other > p.attribute_jump || body_step > p.body_jump {
                case.jumps += 1;
            }
            if other > p.attribute_jump {
                case.attribute_jumps += 1;
            }
            if o.state.basis != prev_basis {
                switches += 1;
            }
            (prev_attrs, prev_body, prev_basis) = (attrs, body, o.state.basis);
        }
        if up {
            case.switches_up = switches;
        } else {
            case.switches_down = switches;
        }
    }
    case.median_frame_ms = quantile(&times, 0.5);
    Ok(case)
}

/// Run the drags over named tables (materials in parallel, cases in material order).
pub fn run_drags(
    models: &Arc<EditModels>,
    tables: &[(String, Arc<BrdfTable>)],
    params: &DragParams,
) -> Result<Vec<DragCase>, EditError> {
    let per: Vec<Result<Vec<DragCase>, EditError>> = tables
        .par_iter()
        .map(|(name, t)| {
            let s = EditSession::new(models.clone(), t.clone(), params.options)?;
            params
                .attributes
                .iter()
                .map(|&a| drag(&s, name, a, params))
                .collect()
        })
        .collect();
    let mut out = Vec::new();
    for r in per {
        out.extend(r?);
    }
    Ok(out)
}

/// The figures of the drags.
pub fn summarise_drags(cases: &[DragCase]) -> DragSummary {
    let steps: usize = cases.iter().map(|c| c.steps).sum();
    let jumps: usize = cases.iter().map(|c| c.jumps).sum();
    let frame: Vec<f64> = cases.iter().map(|c| c.median_frame_ms).collect();
    DragSummary {
        drags: cases.len(),
        steps,
        frac_smooth_steps: 1.0 - jumps as f64 / steps.max(1) as f64,
        drags_with_jump: cases.iter().filter(|c| c.jumps > 0).count(),
        frac_steps_without_attribute_jump: 1.0
            - cases.iter().map(|c| c.attribute_jumps).sum::<usize>() as f64 / steps.max(1) as f64,
        max_switches_one_way: cases
            .iter()
            .map(|c| c.switches_up.max(c.switches_down))
            .max()
            .unwrap_or(0),
        median_frame_ms: quantile(&frame, 0.5),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_step_away_from_the_start_and_stop_at_the_end() {
        let f = frames(0.3, 0.9, 0.25);
        assert_eq!(f.len(), 2);
        assert!((f[0] - 0.55).abs() < 1e-12 && (f[1] - 0.8).abs() < 1e-12);
        let d = frames(0.3, 0.1, 0.05);
        assert_eq!(d.len(), 4);
        assert!((d[3] - 0.1).abs() < 1e-9);
        assert!(frames(0.5, 0.5, 0.1).is_empty());
    }
}
