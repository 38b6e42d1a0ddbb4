//! The reach sweep: does a slider land where it is dragged?
//!
//! For every material × attribute × target (default 0.15 and 0.85) one edit is run from the
//! material's start state, as one slider drag from its start is. A target beyond the 2nd–98th
//! percentile of that attribute over the sweep's materials is clipped to that percentile (real
//! materials have it, so the space can reach it); cases with less than `min_change` to go are
//! skipped. The reach of an edit is `(after − before) / (target − before)`.
//!
//! `cargo run --release -p softpca --example reach_sweep` runs it over the 100 MERL materials and
//! prints the summary (`--json` for one JSON object; `--paths 8` also compares 8 steps with one
//! jump).

use super::body::{body_change, body_colour};
use super::solver::StopReason;
use super::{
    error::EditError, models::EditModels, options::EditOptions, outcome::ReachLimit,
    session::EditSession,
};
use brdf_core::table::BrdfTable;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use softpca_basis::basis::BasisKind;
use softpca_perceptual::attributes::{ATTRIBUTE_COUNT, Attribute};
use softpca_perceptual::rbf::RbfNetwork;
use std::sync::Arc;

/// What to sweep.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SweepParams {
    /// Attributes edited (default: all 14).
    pub attributes: Vec<Attribute>,
    /// Requested targets before clipping (default 0.15 and 0.85).
    pub targets: Vec<f64>,
    /// Percentiles the targets are clipped to, over the sweep's materials' start values.
    pub clip_percentiles: (f64, f64),
    /// Cases with less than this to go are skipped.
    pub min_change: f64,
    /// Session options of every edit.
    pub options: EditOptions,
    /// For edits that end in the soft basis below half way: also run the same edit from the
    /// start navigated to the full basis, to tell whether the full basis reaches further.
    pub compare_full: bool,
    /// Also reach every target in this many equal steps (each step an edit from the previous
    /// step's state, as a user dragging in short moves does) and compare the end with the one
    /// jump. 0: skip (the sweep then runs one edit per case).
    #[serde(default)]
    pub path_steps: usize,
    /// Also reach every target moved this much back toward the start (a slider released a hair
    /// short) and compare the two ends: how continuous the material is in the value asked.
    /// 0: skip.
    #[serde(default)]
    pub continuity_delta: f64,
    /// Also measure each edit's body colour from its table ([`crate::body`]): lightness ratio
    /// and rg-chromaticity shift against the original's.
    #[serde(default)]
    pub measure_body: bool,
    /// A second judge of each edit: attribute networks trained independently (Serrano et al.'s
    /// published ones), read on the edited table's coordinates in the full basis (aligned with
    /// Serrano's space: its pcL/100).
    #[serde(skip)]
    pub judge: Option<Judge>,
}

/// Independent attribute networks that read a table ([`SweepParams::judge`]).
#[derive(Clone, Debug)]
pub struct Judge {
    /// The 14 networks, [`Attribute::ALL`] order, on pcL/100 of the full basis.
    pub networks: Arc<[RbfNetwork; ATTRIBUTE_COUNT]>,
}

impl Judge {
    /// The 14 readings of `table` (its projection onto the full basis of `models`).
    pub fn read(&self, models: &EditModels, table: &BrdfTable) -> Option<[f64; ATTRIBUTE_COUNT]> {
        let c = models.basis(BasisKind::Full).project(table).ok()?;
        let x = c.pcl().map(|l| l / 100.0);
        Some(std::array::from_fn(|a| self.networks[a].predict_scalar(&x)))
    }
}

impl Default for SweepParams {
    fn default() -> Self {
        SweepParams {
            attributes: Attribute::ALL.to_vec(),
            targets: vec![0.15, 0.85],
            clip_percentiles: (0.02, 0.98),
            min_change: 0.1,
            options: EditOptions::default(),
            compare_full: true,
            path_steps: 0,
            continuity_delta: 0.0,
            measure_body: false,
            judge: None,
        }
    }
}

/// One edit of the sweep.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SweepCase {
    /// Material name.
    pub material: String,
    /// Edited attribute.
    pub attribute: Attribute,
    /// The target asked for, before clipping.
    pub asked: f64,
    /// The target after clipping to the percentiles.
    pub target: f64,
    /// Displayed value before.
    pub before: f64,
    /// Displayed value after.
    pub after: f64,
    /// `(after − before) / (target − before)`.
    pub reach: f64,
    /// Largest change of the other 13 attributes.
    pub max_drift_others: f64,
    /// Bases visited.
    pub basis_path: Vec<BasisKind>,
    /// How the last optimiser run stopped.
    pub stop: StopReason,
    /// Why the edit stopped short (`None`: reached).
    pub limit: Option<ReachLimit>,
    /// Optimisation time, ms.
    pub elapsed_ms: f64,
    /// For an edit ending in soft below half way (with `compare_full`): the reach of the same
    /// edit from the start navigated to the full basis.
    pub full_reach: Option<f64>,
    /// With [`SweepParams::path_steps`]: how the end of the stepped path differs from the jump's,
    /// on the edited attribute and the largest over the other 13.
    #[serde(default)]
    pub steps_vs_jump: Option<StepsVsJump>,
    /// With [`SweepParams::continuity_delta`]: how the end for the target moved back by the delta
    /// differs from the end for the target (edited attribute: beyond the delta itself).
    #[serde(default)]
    pub nearby: Option<StepsVsJump>,
    /// The basis the material starts in.
    #[serde(default)]
    pub start_basis: Option<BasisKind>,
    /// Largest change among the attributes the sweep's materials do not tie to the edited one
    /// (|Pearson| < [`COLLATERAL_CORRELATION`] over their start values).
    #[serde(default)]
    pub collateral_drift: f64,
    /// Change of *metallic* (after − before).
    #[serde(default)]
    pub metallic_change: f64,
    /// With [`SweepParams::measure_body`]: body lightness after / before.
    #[serde(default)]
    pub body_ratio: Option<f64>,
    /// With [`SweepParams::measure_body`]: rg-chromaticity distance of the body colours.
    #[serde(default)]
    pub chroma_shift: Option<f64>,
    /// With [`SweepParams::judge`]: the judge's change of the edited attribute over the change
    /// asked (`(judge_after − judge_before) / (target − before)`).
    #[serde(default)]
    pub judge_reach: Option<f64>,
}

/// Attributes whose start values correlate less than this (|Pearson|) with the edited one are
/// *collateral*: real materials do not tie them to it, so an edit should not move them.
pub const COLLATERAL_CORRELATION: f64 = 0.6;

/// The highlight attributes: edits that add or sharpen a highlight, which should keep the body.
pub const HIGHLIGHT_ATTRIBUTES: [Attribute; 3] = [
    Attribute::Glossy,
    Attribute::ReflectionStrength,
    Attribute::ReflectionSharpness,
];

/// Pearson correlation of every pair of attributes over `starts`.
pub fn correlations(
    starts: &[[f64; ATTRIBUTE_COUNT]],
) -> [[f64; ATTRIBUTE_COUNT]; ATTRIBUTE_COUNT] {
    let n = starts.len().max(1) as f64;
    let mean: [f64; ATTRIBUTE_COUNT] =
        std::array::from_fn(|a| starts.iter().map(|s| s[a]).sum::<f64>() / n);
    let cov = |a: usize, b: usize| {
        starts
            .iter()
            .map(|s| (s[a] - mean[a]) * (s[b] - mean[b]))
            .sum::<f64>()
            / n
    };
    std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            let d = (cov(a, a) * cov(b, b)).sqrt();
            if d > 0.0 { cov(a, b) / d } else { 0.0 }
        })
    })
}

/// How the end of `n` steps to a target differs from one jump to it.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct StepsVsJump {
    /// |steps − jump| of the edited attribute.
    pub edited: f64,
    /// Largest |steps − jump| over the other 13 attributes.
    pub others: f64,
}

impl StepsVsJump {
    /// How `end` differs from `reference` when attribute `a` was edited: on `a` beyond
    /// `asked_apart` (how far apart the two ends were asked to be), and the largest over the
    /// others.
    fn between(
        a: usize,
        end: &[f64; ATTRIBUTE_COUNT],
        reference: &[f64; ATTRIBUTE_COUNT],
        asked_apart: f64,
    ) -> StepsVsJump {
        let d = |b: usize| (end[b] - reference[b]).abs();
        StepsVsJump {
            edited: (d(a) - asked_apart).max(0.0),
            others: (0..ATTRIBUTE_COUNT)
                .filter(|&b| b != a)
                .map(d)
                .fold(0.0, f64::max),
        }
    }

    /// Within 0.05 on the edited attribute and 0.1 on each of the others.
    fn agrees(&self) -> bool {
        self.edited <= 0.05 && self.others <= 0.1
    }
}

/// Figures over a sweep.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SweepSummary {
    /// Edits run.
    pub edits: usize,
    /// Median reach.
    pub median_reach: f64,
    /// 10th percentile of reach.
    pub p10_reach: f64,
    /// Fraction of edits with reach ≥ 0.9.
    pub frac_reach_90: f64,
    /// Fraction of edits whose last optimiser run hit the iteration limit.
    pub frac_max_iters: f64,
    /// Edits that end in the soft basis below half way.
    pub soft_below_half: usize,
    /// Of those, how many the full basis reaches further (by more than 0.05 of reach).
    pub soft_below_half_full_further: usize,
    /// Median of the largest drift of the other attributes.
    pub median_max_drift: f64,
    /// Edits that switched basis.
    pub switched: usize,
    /// Median optimisation time of edits without a switch, ms.
    pub median_ms_plain: f64,
    /// Median optimisation time of edits with a switch, ms.
    pub median_ms_switch: f64,
    /// With [`SweepParams::path_steps`]: fraction of the cases whose stepped end is within 0.05
    /// of the jump's on the edited attribute and within 0.1 on each of the others.
    #[serde(default)]
    pub frac_path_independent: Option<f64>,
    /// Median of [`StepsVsJump::others`].
    #[serde(default)]
    pub median_steps_vs_jump_others: Option<f64>,
    /// 90th percentile of [`StepsVsJump::others`].
    #[serde(default)]
    pub p90_steps_vs_jump_others: Option<f64>,
    /// With [`SweepParams::continuity_delta`]: fraction of the cases whose end for the nearby
    /// target is within 0.05 (beyond the delta) on the edited attribute and within 0.1 on each
    /// of the others.
    #[serde(default)]
    pub frac_continuous: Option<f64>,
    /// 90th percentile of the nearby comparison's largest other difference.
    #[serde(default)]
    pub p90_nearby_others: Option<f64>,
    /// 90th percentile of the largest drift of the other attributes.
    #[serde(default)]
    pub p90_max_drift: f64,
    /// Median and 90th percentile of the collateral drift ([`SweepCase::collateral_drift`]).
    #[serde(default)]
    pub median_collateral_drift: f64,
    /// See `median_collateral_drift`.
    #[serde(default)]
    pub p90_collateral_drift: f64,
    /// Highlight edits ([`HIGHLIGHT_ATTRIBUTES`] upward) of materials starting in the soft basis,
    /// with the body measured.
    #[serde(default)]
    pub highlight: Option<HighlightSummary>,
    /// With a judge: median and 10th percentile of [`SweepCase::judge_reach`].
    #[serde(default)]
    pub median_judge_reach: Option<f64>,
    /// See `median_judge_reach`.
    #[serde(default)]
    pub p10_judge_reach: Option<f64>,
}

/// How highlight edits of diffuse materials keep their look.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HighlightSummary {
    /// Edits counted.
    pub edits: usize,
    /// Fraction whose body lightness stays within 0.67–1.5× the original's.
    pub frac_body_kept: f64,
    /// Fraction whose body rg-chromaticity moves less than 0.02.
    pub frac_chroma_kept: f64,
    /// Fraction whose *metallic* rises less than 0.3.
    pub frac_metallic_below_03: f64,
    /// Median body lightness ratio.
    pub median_body_ratio: f64,
    /// Median rg-chromaticity shift.
    pub median_chroma_shift: f64,
    /// Median rise of *metallic*.
    pub median_metallic_change: f64,
    /// Median reach.
    pub median_reach: f64,
    /// Of the edits that stop short, how many say they stopped to keep the look (the body
    /// colour, the class or a pin).
    pub short: usize,
    /// See `short`.
    pub short_for_look: usize,
}

/// Quantile `q` in [0, 1] of `v` (linear interpolation between order statistics).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let pos = q.clamp(0.0, 1.0) * (s.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    s[lo] + (pos - lo as f64) * (s[hi] - s[lo])
}

/// Per attribute, the `(lo, hi)` quantiles of the start values.
pub fn clip_ranges(
    starts: &[[f64; ATTRIBUTE_COUNT]],
    (lo, hi): (f64, f64),
) -> [(f64, f64); ATTRIBUTE_COUNT] {
    std::array::from_fn(|a| {
        let v: Vec<f64> = starts.iter().map(|s| s[a]).collect();
        (quantile(&v, lo), quantile(&v, hi))
    })
}

/// Run the sweep over named tables. Each material's edits run in order on one thread; materials
/// run in parallel, and the cases come back in material order (each edit is deterministic).
pub fn run_sweep(
    models: &Arc<EditModels>,
    tables: &[(String, Arc<BrdfTable>)],
    params: &SweepParams,
) -> Result<Vec<SweepCase>, EditError> {
    let starts: Vec<[f64; ATTRIBUTE_COUNT]> = tables
        .par_iter()
        .map(|(_, t)| {
            EditSession::new(models.clone(), t.clone(), params.options).map(|s| s.attributes().0)
        })
        .collect::<Result<_, _>>()?;
    let ranges = clip_ranges(&starts, params.clip_percentiles);
    let corr = correlations(&starts);
    let per_material: Vec<Result<Vec<SweepCase>, EditError>> = tables
        .par_iter()
        .map(|(name, t)| {
            let s = EditSession::new(models.clone(), t.clone(), params.options)?;
            let start = s.current().clone();
            let body_before = params.measure_body.then(|| body_colour(t)).flatten();
            let judge_before = params.judge.as_ref().and_then(|j| j.read(models, t));
            let mut cases = Vec::new();
            for &attribute in &params.attributes {
                let a = attribute.index();
                let (lo, hi) = ranges[a];
                for &asked in &params.targets {
                    let target = asked.clamp(lo, hi);
                    let before = start.attributes[a];
                    if (target - before).abs() < params.min_change {
                        continue;
                    }
                    let o = s.outcome_from(&start, &[(attribute, target)])?;
                    let after = o.after[a];
                    let reach = (after - before) / (target - before);
                    let full_reach =
                        if params.compare_full && o.state.basis == BasisKind::Soft && reach < 0.5 {
                            let nav = match start.basis {
                                BasisKind::Full => start.clone(),
                                BasisKind::Soft => s.navigate(&start),
                            };
                            let f = s.outcome_from(&nav, &[(attribute, target)])?;
                            Some((f.after[a] - before) / (target - before))
                        } else {
                            None
                        };
                    let steps_vs_jump = if params.path_steps > 0 {
                        let n = params.path_steps;
                        let mut state = start.clone();
                        for i in 1..=n {
                            // The last step asks for the target itself, as a slider released on
                            // it does (`before + (target − before)` need not round to `target`).
                            let t_i = if i == n {
                                target
                            } else {
                                (before + (target - before) * i as f64 / n as f64).clamp(0.0, 1.0)
                            };
                            state = s.outcome_from(&state, &[(attribute, t_i)])?.state;
                        }
                        Some(StepsVsJump::between(a, &state.attributes, &o.after, 0.0))
                    } else {
                        None
                    };
                    let nearby = if params.continuity_delta > 0.0 {
                        let d = params.continuity_delta * (target - before).signum();
                        let t_near = (target - d).clamp(0.0, 1.0);
                        let near = s.outcome_from(&start, &[(attribute, t_near)])?;
                        let asked_apart = (target - t_near).abs();
                        Some(StepsVsJump::between(a, &near.after, &o.after, asked_apart))
                    } else {
                        None
                    };
                    let edited = (body_before.is_some() || judge_before.is_some())
                        .then(|| s.table_of(&o.state).0);
                    let (body_ratio, chroma_shift) = match (body_before, &edited) {
                        (Some(b0), Some(e)) => {
                            body_colour(e).map(|b1| body_change(&b0, &b1)).unzip()
                        }
                        _ => (None, None),
                    };
                    let judge_reach = match (&params.judge, judge_before, &edited) {
                        (Some(j), Some(j0), Some(e)) => j
                            .read(models, e)
                            .map(|j1| (j1[a] - j0[a]) / (target - before)),
                        _ => None,
                    };
                    let collateral_drift = (0..ATTRIBUTE_COUNT)
                        .filter(|&b| b != a && corr[a][b].abs() < COLLATERAL_CORRELATION)
                        .map(|b| (o.after[Attribute::ALL[b]] - start.attributes[b]).abs())
                        .fold(0.0, f64::max);
                    let m = Attribute::Metallic;
                    cases.push(SweepCase {
                        material: name.clone(),
                        attribute,
                        asked,
                        target,
                        before,
                        after,
                        reach,
                        max_drift_others: o.max_drift_others,
                        basis_path: o.basis_path.clone(),
                        stop: o.stop,
                        limit: o.reach.first().and_then(|r| r.limit),
                        elapsed_ms: o.elapsed_ms,
                        full_reach,
                        steps_vs_jump,
                        nearby,
                        start_basis: Some(start.basis),
                        collateral_drift,
                        metallic_change: o.after[m] - start.attributes[m.index()],
                        body_ratio,
                        chroma_shift,
                        judge_reach,
                    });
                }
            }
            Ok(cases)
        })
        .collect();
    let mut out = Vec::new();
    for r in per_material {
        out.extend(r?);
    }
    Ok(out)
}

/// The figures of a sweep.
pub fn summarise(cases: &[SweepCase]) -> SweepSummary {
    let reach: Vec<f64> = cases.iter().map(|c| c.reach).collect();
    let drift: Vec<f64> = cases.iter().map(|c| c.max_drift_others).collect();
    let n = cases.len().max(1) as f64;
    let soft_below: Vec<&SweepCase> = cases
        .iter()
        .filter(|c| c.basis_path.last() == Some(&BasisKind::Soft) && c.reach < 0.5)
        .collect();
    let plain: Vec<f64> = cases
        .iter()
        .filter(|c| c.basis_path.len() == 1)
        .map(|c| c.elapsed_ms)
        .collect();
    let switch: Vec<f64> = cases
        .iter()
        .filter(|c| c.basis_path.len() > 1)
        .map(|c| c.elapsed_ms)
        .collect();
    let paths: Vec<StepsVsJump> = cases.iter().filter_map(|c| c.steps_vs_jump).collect();
    let near: Vec<StepsVsJump> = cases.iter().filter_map(|c| c.nearby).collect();
    let near_others: Vec<f64> = near.iter().map(|p| p.others).collect();
    let others: Vec<f64> = paths.iter().map(|p| p.others).collect();
    let collateral: Vec<f64> = cases.iter().map(|c| c.collateral_drift).collect();
    let judged: Vec<f64> = cases.iter().filter_map(|c| c.judge_reach).collect();
    SweepSummary {
        edits: cases.len(),
        median_reach: quantile(&reach, 0.5),
        p10_reach: quantile(&reach, 0.1),
        frac_reach_90: reach.iter().filter(|&&r| r >= 0.9).count() as f64 / n,
        frac_max_iters: cases
            .iter()
            .filter(|c| c.stop == StopReason::MaxIters)
            .count() as f64
            / n,
        soft_below_half: soft_below.len(),
        soft_below_half_full_further: soft_below
            .iter()
            .filter(|c| c.full_reach.is_some_and(|f| f > c.reach + 0.05))
            .count(),
        median_max_drift: quantile(&drift, 0.5),
        switched: switch.len(),
        median_ms_plain: quantile(&plain, 0.5),
        median_ms_switch: quantile(&switch, 0.5),
        frac_path_independent: frac_agreeing(&paths),
        median_steps_vs_jump_others: (!paths.is_empty()).then(|| quantile(&others, 0.5)),
        p90_steps_vs_jump_others: (!paths.is_empty()).then(|| quantile(&others, 0.9)),
        frac_continuous: frac_agreeing(&near),
        p90_nearby_others: (!near.is_empty()).then(|| quantile(&near_others, 0.9)),
        p90_max_drift: quantile(&drift, 0.9),
        median_collateral_drift: quantile(&collateral, 0.5),
        p90_collateral_drift: quantile(&collateral, 0.9),
        highlight: highlight_summary(cases),
        median_judge_reach: (!judged.is_empty()).then(|| quantile(&judged, 0.5)),
        p10_judge_reach: (!judged.is_empty()).then(|| quantile(&judged, 0.1)),
    }
}

/// [`HighlightSummary`] of the highlight edits upward of soft-start materials with the body
/// measured (`None`: none).
fn highlight_summary(cases: &[SweepCase]) -> Option<HighlightSummary> {
    let hl: Vec<&SweepCase> = cases
        .iter()
        .filter(|c| {
            HIGHLIGHT_ATTRIBUTES.contains(&c.attribute)
                && c.target > c.before
                && c.start_basis == Some(BasisKind::Soft)
                && c.body_ratio.is_some()
        })
        .collect();
    if hl.is_empty() {
        return None;
    }
    let n = hl.len() as f64;
    let frac = |f: &dyn Fn(&SweepCase) -> bool| hl.iter().filter(|c| f(c)).count() as f64 / n;
    let ratio: Vec<f64> = hl.iter().filter_map(|c| c.body_ratio).collect();
    let chroma: Vec<f64> = hl.iter().filter_map(|c| c.chroma_shift).collect();
    let metallic: Vec<f64> = hl.iter().map(|c| c.metallic_change).collect();
    let reach: Vec<f64> = hl.iter().map(|c| c.reach).collect();
    let short: Vec<&&SweepCase> = hl.iter().filter(|c| c.limit.is_some()).collect();
    Some(HighlightSummary {
        edits: hl.len(),
        frac_body_kept: frac(&|c| c.body_ratio.is_some_and(|r| (0.67..=1.5).contains(&r))),
        frac_chroma_kept: frac(&|c| c.chroma_shift.is_some_and(|d| d < 0.02)),
        frac_metallic_below_03: frac(&|c| c.metallic_change < 0.3),
        median_body_ratio: quantile(&ratio, 0.5),
        median_chroma_shift: quantile(&chroma, 0.5),
        median_metallic_change: quantile(&metallic, 0.5),
        median_reach: quantile(&reach, 0.5),
        short: short.len(),
        short_for_look: short
            .iter()
            .filter(|c| c.limit.is_some_and(|l| l.keeps_look()))
            .count(),
    })
}

/// Fraction of the comparisons that agree ([`StepsVsJump::agrees`]); `None` when there are none.
fn frac_agreeing(cmp: &[StepsVsJump]) -> Option<f64> {
    (!cmp.is_empty()).then(|| cmp.iter().filter(|c| c.agrees()).count() as f64 / cmp.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate_order_statistics() {
        let v = [5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 5.0);
        assert_eq!(quantile(&v, 0.5), 3.0);
        assert!((quantile(&v, 0.1) - 1.4).abs() < 1e-12);
        assert!(quantile(&[], 0.5).is_nan());
    }
}
