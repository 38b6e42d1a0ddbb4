//! The reach sweep: every reference material × 14 attributes × targets 0.15 and 0.85
//! (clipped to each attribute's 2nd–98th percentile over the materials; cases with less than 0.1
//! to go skipped), one edit each from the start, with the hold on (default) and off.
//!
//! `cargo run --release -p softpca --example reach_sweep -- [--coarse] [--json] [--cases FILE.json]
//! [--only NAME,NAME] [--no-hold-off] [--cache DIR] [--hold W] [--pull W] [--max-iters N]
//! [--paths N] [--continuity D] [--body] [--judge] [--drags] [--drags-only] [--attributes KEY,KEY] [--step S] [--free-body] [--free-class] [-v]`; `--paths 8` also reaches every target in 8 steps and
//! compares the end with the one jump; `--continuity 0.002` also reaches every
//! target moved 0.002 back toward the start and compares the two ends.
use brdf_core::sources::SourceKind;
use brdf_core::{merl::Grid, table::TabulateOptions};
use softpca::EditOptions;
use softpca::{setup::ModelRequest, setup::Models};
use softpca_edit::{drag::DragParams, drag::run_drags, drag::summarise_drags};
use softpca_edit::{sweep::SweepParams, sweep::run_sweep, sweep::summarise};
use std::sync::Arc;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let flag = |f: &str| args.iter().any(|a| a == f);
    let value = |f: &str| {
        args.iter()
            .position(|a| a == f)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let grid = if flag("--coarse") {
        Grid::COARSE
    } else {
        Grid::MERL
    };
    let data = brdf_core::data::data_dir()?;
    let ready = Models::ensure(
        &ModelRequest {
            data_dir: data.clone(),
            grid,
            cache_dir: value("--cache").map(std::path::PathBuf::from),
            allow_training: true,
        },
        &mut |m| eprintln!("  {m}"),
    )?;
    let sources = brdf_core::sources::ReferenceSources::load(&data)?;
    let only: Option<Vec<String>> =
        value("--only").map(|s| s.split(',').map(str::to_string).collect());
    let names: Vec<String> = sources
        .names()
        .iter()
        .map(|s| s.to_string())
        .filter(|n| only.as_ref().is_none_or(|o| o.contains(n)))
        .collect();
    let opts = TabulateOptions {
        horizon_tolerance: 0.01,
    };
    let t0 = std::time::Instant::now();
    let mut tables = Vec::with_capacity(names.len());
    for n in &names {
        tables.push((
            n.clone(),
            Arc::new(sources.tabulate_with(SourceKind::Nbrdf, n, grid, opts)?),
        ));
    }
    eprintln!(
        "tabulated {} materials in {:.1} s",
        tables.len(),
        t0.elapsed().as_secs_f64()
    );
    let mut report = serde_json::Map::new();
    let mut base = EditOptions::default();
    if let Some(w) = value("--hold").and_then(|v| v.parse().ok()) {
        base.hold_others = w;
    }
    if let Some(w) = value("--pull").and_then(|v| v.parse().ok()) {
        base.pull = w;
    }
    if let Some(w) = value("--max-iters").and_then(|v| v.parse().ok()) {
        base.solver.max_iters = w;
    }
    if let Some(w) = value("--body-weight").and_then(|v| v.parse().ok()) {
        base.body_weight = w;
    }
    if let Some(w) = value("--class-weight").and_then(|v| v.parse().ok()) {
        base.class_weight = w;
    }
    if let Some(w) = value("--class-band").and_then(|v| v.parse().ok()) {
        base.class_band = w;
    }
    if let Some(w) = value("--body-band").and_then(|v| v.parse().ok()) {
        base.body_band = w;
    }
    if let Some(w) = value("--step").and_then(|v| v.parse().ok()) {
        base.step = w;
    }
    base.hold_body &= !flag("--free-body");
    base.hold_class &= !flag("--free-class");
    let mut runs = vec![("hold", base)];
    if !flag("--no-hold-off") {
        runs.push((
            "hold_off",
            EditOptions {
                hold_others: 0.0,
                hold_body: false,
                hold_class: false,
                ..base
            },
        ));
    }
    let attributes: Vec<softpca::Attribute> = match value("--attributes") {
        Some(list) => list.split(',').map(str::parse).collect::<Result<_, _>>()?,
        None => softpca::Attribute::ALL.to_vec(),
    };
    // `--judge`: Serrano et al.'s published networks read every edit a second time.
    let judge = if flag("--judge") {
        let paths = softpca_basis::serrano_data::SerranoPaths::new(&data);
        Some(softpca_edit::sweep::Judge {
            networks: Arc::new(softpca_perceptual::serrano::load_rbf_models(
                &paths.rbf_models(),
            )?),
        })
    } else {
        None
    };
    let mut all_cases = serde_json::Map::new();
    for (label, options) in runs {
        let t = std::time::Instant::now();
        let params = SweepParams {
            options,
            path_steps: value("--paths").and_then(|v| v.parse().ok()).unwrap_or(0),
            continuity_delta: value("--continuity")
                .and_then(|v| v.parse().ok())
                .unwrap_or(0.0),
            measure_body: flag("--body"),
            judge: judge.clone(),
            attributes: attributes.clone(),
            ..SweepParams::default()
        };
        let cases = if flag("--drags-only") {
            Vec::new()
        } else {
            run_sweep(&ready.edit, &tables, &params)?
        };
        let sum = summarise(&cases);
        eprintln!(
            "{label}: {} edits in {:.1} s: median reach {:.3}, p10 {:.3}, ≥0.9 {:.1} %, MaxIters {:.1} %, \
             soft below half {} (full further {}), median max drift {:.3}, switched {}, ms plain {:.3} switch {:.3}",
            sum.edits,
            t.elapsed().as_secs_f64(),
            sum.median_reach,
            sum.p10_reach,
            100.0 * sum.frac_reach_90,
            100.0 * sum.frac_max_iters,
            sum.soft_below_half,
            sum.soft_below_half_full_further,
            sum.median_max_drift,
            sum.switched,
            sum.median_ms_plain,
            sum.median_ms_switch
        );
        if let (Some(f), Some(m), Some(p90)) = (
            sum.frac_path_independent,
            sum.median_steps_vs_jump_others,
            sum.p90_steps_vs_jump_others,
        ) {
            eprintln!(
                "{label}: {} steps vs one jump: {:.1} % within 0.05 (edited) and 0.1 (others); largest other difference median {m:.3}, p90 {p90:.3}",
                params.path_steps,
                100.0 * f
            );
        }
        eprintln!(
            "{label}: largest drift p90 {:.3}; collateral drift median {:.3}, p90 {:.3}",
            sum.p90_max_drift, sum.median_collateral_drift, sum.p90_collateral_drift
        );
        if let (Some(m), Some(p10)) = (sum.median_judge_reach, sum.p10_judge_reach) {
            eprintln!(
                "{label}: Serrano's networks read the edits: reach median {m:.3}, p10 {p10:.3}"
            );
        }
        if let Some(h) = &sum.highlight {
            eprintln!(
                "{label}: {} highlight edits of soft-start materials: body kept (0.67–1.5×) {:.1} %, chroma < 0.02 {:.1} %, \
                 metallic < +0.3 {:.1} %; medians body {:.3}×, chroma {:.4}, metallic {:+.3}, reach {:.3}; \
                 {} short, {} of them to keep the look",
                h.edits,
                100.0 * h.frac_body_kept,
                100.0 * h.frac_chroma_kept,
                100.0 * h.frac_metallic_below_03,
                h.median_body_ratio,
                h.median_chroma_shift,
                h.median_metallic_change,
                h.median_reach,
                h.short,
                h.short_for_look
            );
        }
        if flag("--drags") {
            let t = std::time::Instant::now();
            let drags = run_drags(
                &ready.edit,
                &tables,
                &DragParams {
                    options,
                    attributes: attributes.clone(),
                    ..DragParams::default()
                },
            )?;
            let d = summarise_drags(&drags);
            eprintln!(
                "{label}: {} drags, {} steps in {:.1} s: {:.2} % smooth ({:.2} % without an attribute jump), {} drags with a jump, at most {} switches one way, frame median {:.3} ms",
                d.drags,
                d.steps,
                t.elapsed().as_secs_f64(),
                100.0 * d.frac_smooth_steps,
                100.0 * d.frac_steps_without_attribute_jump,
                d.drags_with_jump,
                d.max_switches_one_way,
                d.median_frame_ms
            );
            if flag("-v") {
                for &attr in &attributes {
                    let of: Vec<_> = drags.iter().filter(|c| c.attribute == attr).collect();
                    let steps: usize = of.iter().map(|c| c.steps).sum();
                    let jumps: usize = of.iter().map(|c| c.jumps).sum();
                    let attr_jumps: usize = of.iter().map(|c| c.attribute_jumps).sum();
                    eprintln!(
                        "  drags of {:10} {:5} steps: {:5.2} % jump ({:5.2} % another attribute)",
                        attr.key(),
                        steps,
                        100.0 * jumps as f64 / steps.max(1) as f64,
                        100.0 * attr_jumps as f64 / steps.max(1) as f64
                    );
                }
                let mut worst: Vec<_> = drags.iter().filter(|c| c.jumps > 0).collect();
                worst.sort_by_key(|c| std::cmp::Reverse(c.jumps));
                for c in worst.iter().take(20) {
                    eprintln!(
                        "  drag {:24} {:10} {} jumps of {}, other {:.3}, body {:.3}, switches {}/{}",
                        c.material,
                        c.attribute.key(),
                        c.jumps,
                        c.steps,
                        c.largest_other_step,
                        c.largest_body_step,
                        c.switches_up,
                        c.switches_down
                    );
                }
            }
            report.insert(format!("{label}_drags"), serde_json::to_value(&d)?);
        }
        if let (Some(f), Some(p90)) = (sum.frac_continuous, sum.p90_nearby_others) {
            eprintln!(
                "{label}: target vs target − {}: {:.1} % within 0.05 (edited, beyond the delta) and 0.1 (others); largest other difference p90 {p90:.3}",
                params.continuity_delta,
                100.0 * f
            );
        }
        if flag("-v") {
            let mut worst: Vec<_> = cases.iter().collect();
            worst.sort_by(|a, b| a.reach.total_cmp(&b.reach));
            for c in worst.iter().take(25) {
                eprintln!(
                    "  {:24} {:10} {:.3} → {:.3} (asked {:.3}) reach {:.2} {:?} {:?} {:?} full {:?}",
                    c.material,
                    c.attribute.key(),
                    c.before,
                    c.after,
                    c.target,
                    c.reach,
                    c.basis_path,
                    c.stop,
                    c.limit,
                    c.full_reach
                );
            }
        }
        report.insert(label.into(), serde_json::to_value(&sum)?);
        all_cases.insert(label.into(), serde_json::to_value(&cases)?);
    }
    if let Some(path) = value("--cases") {
        std::fs::write(&path, serde_json::to_string_pretty(&all_cases)?)?;
    }
    if flag("--json") {
        println!("{}", serde_json::Value::Object(report));
    }
    Ok(())
}
