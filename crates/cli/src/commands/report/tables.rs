//! The tables: pcL correlation with Serrano's coordinates, RBF RMSE, SVM accuracy, reconstruction
//! errors (per diffuse material and vs K), edit reach over a sweep, and timings beside the
//! paper's statements. Numbers come from the training reports stored in the model set, the
//! sweep (`softpca_edit::sweep`) and timings measured here.

use super::figures::{self, Series};
use super::html::{Figure, Section, Table};
use super::{Ctx, fmt, num};
use anyhow::{Context, Result};
use serde_json::{Value, json};
use softpca::Attribute;
use softpca::BasisKind;
use softpca::{EditOptions, EditSession};
use softpca_edit::{
    sweep::SweepCase, sweep::SweepParams, sweep::quantile, sweep::run_sweep, sweep::summarise,
};
use std::path::PathBuf;
use std::time::Instant;

/// Where the edit-reach numbers come from.
pub struct SweepChoice {
    /// Materials to run the sweep on here (0: none).
    pub materials: usize,
    /// A saved sweep (reach_sweep's `--cases` JSON) to use instead.
    pub cases_file: Option<PathBuf>,
}

fn strings<const N: usize>(v: [&str; N]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// Every table section.
pub fn all(ctx: &mut Ctx, sweep: &SweepChoice, t_all: Instant) -> Result<Vec<(Section, Value)>> {
    let mut out = vec![
        pcl_correlation(ctx),
        rbf_rmse(ctx),
        svm(ctx),
        reconstruction(ctx)?,
    ];
    out.push(reach(ctx, sweep)?);
    out.push(timings(ctx, t_all)?);
    Ok(out)
}

fn pcl_correlation(ctx: &Ctx) -> (Section, Value) {
    let ag = ctx.ready.report.serrano.as_ref();
    let mut rows = Vec::new();
    let mut nums = Vec::new();
    if let Some(ag) = ag {
        for k in 0..5 {
            rows.push(vec![
                format!("PC{}", k + 1),
                fmt(ag.pcl_correlation[k], 4),
                fmt(ag.y_correlation[k], 4),
                fmt(ag.y_slope[k], 3),
                fmt(ag.pcl_rms_diff[k], 2),
            ]);
            nums.push(json!({
                "pc": k + 1, "pcl_correlation": num(ag.pcl_correlation[k]),
                "y_correlation": num(ag.y_correlation[k]), "y_slope": num(ag.y_slope[k]),
                "pcl_rms_diff": num(ag.pcl_rms_diff[k]),
            }));
        }
    }
    let materials = ag.map_or(0, |a| a.materials);
    let min_corr = ag.map_or(f64::NAN, |a| {
        a.pcl_correlation
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    });
    let section = Section {
        id: "table-pcl".into(),
        title: "Table: our full basis against Serrano's published coordinates".into(),
        paper: "The full basis is Serrano et al.'s: the attribute networks and Fig. 7 use his \
                coordinates of the 100 MERL materials."
            .into(),
        ours: format!(
            "We retrain the full basis on the 100 materials and align its signs with Serrano's \
             pcL; per-PC Pearson correlation over {materials} materials (lowest {}).",
            fmt(min_corr, 3)
        ),
        differ: "Our tables are the neural BRDFs of Sztrajman et al. tabulated on the MERL grid, \
                 not the raw measurements, and the median/mask rules are ours, so the higher PCs \
                 drift from Serrano's; PC5 is rotated within the PC4–PC5 plane when that aligns \
                 it better."
            .into(),
        figure_rows: vec![],
        tables: vec![Table {
            caption: "Agreement per PC (after sign alignment)".into(),
            header: strings([
                "PC",
                "pcL correlation",
                "Y correlation",
                "Y slope",
                "pcL RMS diff",
            ]),
            rows,
        }],
    };
    (
        section,
        json!({"materials": materials, "per_pc": nums, "min_pcl_correlation": num(min_corr)}),
    )
}

fn rbf_rmse(ctx: &Ctx) -> (Section, Value) {
    let rep = &ctx.ready.perceptual.report;
    let by = |k: BasisKind| rep.attributes.iter().find(|r| r.basis == k);
    let (full, soft) = (by(BasisKind::Full), by(BasisKind::Soft));
    let get =
        |v: Option<&Vec<f64>>, i: usize| v.and_then(|v| v.get(i).copied()).unwrap_or(f64::NAN);
    let mut rows = Vec::new();
    let mut nums = Vec::new();
    for a in Attribute::ALL {
        let i = a.index();
        let vals = [
            get(full.map(|r| &r.kfold.rmse), i),
            get(full.map(|r| &r.holdout.rmse), i),
            get(soft.map(|r| &r.kfold.rmse), i),
            get(soft.map(|r| &r.holdout.rmse), i),
            get(full.map(|r| &r.serrano_recipe_kfold.rmse), i),
            get(Some(&rep.serrano_nets_on_our_coords_per_attribute), i),
        ];
        let mut r = vec![a.label().to_string()];
        r.extend(vals.iter().map(|v| fmt(*v, 4)));
        rows.push(r);
        nums.push(json!({
            "attribute": a.key(), "full_kfold": num(vals[0]), "full_holdout": num(vals[1]),
            "soft_kfold": num(vals[2]), "soft_holdout": num(vals[3]),
            "serrano_recipe_kfold": num(vals[4]), "serrano_nets_in_sample": num(vals[5]),
        }));
    }
    let mean = |r: Option<&softpca_perceptual::train::AttributeReport>| {
        [
            r.map_or(f64::NAN, |r| r.kfold.mean_rmse),
            r.map_or(f64::NAN, |r| r.holdout.mean_rmse),
        ]
    };
    let (mf, ms) = (mean(full), mean(soft));
    let mut m = vec!["mean".to_string()];
    m.extend(
        [
            mf[0],
            mf[1],
            ms[0],
            ms[1],
            full.map_or(f64::NAN, |r| r.serrano_recipe_kfold.mean_rmse),
            rep.serrano_nets_on_our_coords,
        ]
        .iter()
        .map(|v| fmt(*v, 4)),
    );
    rows.push(m);
    let chosen = |r: Option<&softpca_perceptual::train::AttributeReport>| {
        r.map_or("n/a".to_string(), |r| {
            format!(
                "{} centres, σ {}, ridge {:e}",
                r.n_centres,
                fmt(r.sigma, 2),
                r.ridge
            )
        })
    };
    let section = Section {
        id: "table-rbf".into(),
        title: "Table: attribute networks (RBF), RMSE per attribute".into(),
        paper: "Networks chosen by 10 repetitions of a random 95/5 hold-out over the 406 rated \
                BRDFs: 25 neurons, σ = 10 (Serrano et al. used other parameters); no error \
                figures are given."
            .into(),
        ours: format!(
            "Chosen by the same kind of search: full basis {}, soft basis {}. Columns: 10-fold \
             and repeated 95/5 hold-out RMSE in each basis, Serrano's recipe (10 centres, σ = \
             10) 10-fold in our full coordinates, and Serrano's released networks in-sample on \
             our coordinates.",
            chosen(full),
            chosen(soft)
        ),
        differ: "The paper publishes no RMSE to compare with; Serrano's networks are evaluated \
                 on our coordinates (mapped from his by an affine fit), which costs them some \
                 accuracy."
            .into(),
        figure_rows: vec![],
        tables: vec![Table {
            caption: "RMSE of the attribute (0–1 scale)".into(),
            header: strings([
                "attribute",
                "full 10-fold",
                "full 95/5",
                "soft 10-fold",
                "soft 95/5",
                "Serrano recipe 10-fold",
                "Serrano nets in-sample",
            ]),
            rows,
        }],
    };
    (
        section,
        json!({"per_attribute": nums,
               "mean": {"full_kfold": num(mf[0]), "full_holdout": num(mf[1]),
                        "soft_kfold": num(ms[0]), "soft_holdout": num(ms[1]),
                        "serrano_recipe_kfold": num(full.map_or(f64::NAN, |r| r.serrano_recipe_kfold.mean_rmse)),
                        "serrano_nets_in_sample": num(rep.serrano_nets_on_our_coords)}}),
    )
}

fn svm(ctx: &Ctx) -> (Section, Value) {
    let rep = &ctx.ready.perceptual.report;
    let mut rows = Vec::new();
    let mut nums = Vec::new();
    for f in &rep.frontiers {
        let k = &f.kfold;
        rows.push(vec![
            f.basis.to_string(),
            fmt(k.accuracy, 4),
            fmt(k.balanced_accuracy, 4),
            fmt(k.specular_recall, 4),
            fmt(k.diffuse_recall, 4),
            f.support_vectors.to_string(),
            format!(
                "ε {}, C {}",
                fmt(f.params.kernel_eps, 3),
                fmt(f.params.c, 2)
            ),
            fmt(f.edited_disagreement, 4),
        ]);
        nums.push(json!({
            "basis": f.basis.to_string(), "accuracy": num(k.accuracy),
            "balanced_accuracy": num(k.balanced_accuracy), "specular_recall": num(k.specular_recall),
            "diffuse_recall": num(k.diffuse_recall), "support_vectors": f.support_vectors,
            "kernel_eps": num(f.params.kernel_eps), "c": num(f.params.c),
            "edited_disagreement": num(f.edited_disagreement),
        }));
    }
    let section = Section {
        id: "table-svm".into(),
        title: "Table: SVM frontiers".into(),
        paper: "Two SVMs, one per basis, trained on the specularity of the available BRDFs, \
                tell whether a point lies where its basis represents materials correctly; no \
                accuracy is reported."
            .into(),
        ours: "Stratified 10-fold accuracy and balanced accuracy (mean of the two recalls) of \
               the Gaussian-kernel SVMs on the rated BRDFs labelled by specularity ≥ 0.4, and how \
               often the SVM and the exact specularity disagree on random edit-like points."
            .into(),
        differ: "Our edits switch on the exact specularity (5 multiply-adds per channel at the \
                 most significant cell), not on the SVM; the SVM verdict is recorded beside \
                 each iterate."
            .into(),
        figure_rows: vec![],
        tables: vec![Table {
            caption: "SVM frontier per basis".into(),
            header: strings([
                "basis",
                "accuracy",
                "balanced accuracy",
                "specular recall",
                "diffuse recall",
                "support vectors",
                "parameters",
                "disagreement with exact (edit-like points)",
            ]),
            rows,
        }],
    };
    (section, json!({"per_basis": nums}))
}

fn reconstruction(ctx: &Ctx) -> Result<(Section, Value)> {
    let rep = &ctx.ready.report;
    let members: std::collections::HashSet<&str> =
        rep.soft_members.iter().map(String::as_str).collect();
    let mut diffuse: Vec<_> = rep
        .errors
        .iter()
        .filter(|e| members.contains(e.name.as_str()))
        .collect();
    diffuse.sort_by(|a, b| (a.soft / a.full).total_cmp(&(b.soft / b.full)));
    let better = diffuse.iter().filter(|e| e.soft < e.full).count();
    let ratios: Vec<f64> = diffuse.iter().map(|e| e.soft / e.full).collect();
    let median_ratio = quantile(&ratios, 0.5);
    let rows: Vec<Vec<String>> = diffuse
        .iter()
        .map(|e| {
            vec![
                e.name.clone(),
                fmt(e.specularity, 3),
                fmt(e.soft, 4),
                fmt(e.full, 4),
                fmt(e.soft / e.full, 3),
            ]
        })
        .collect();
    let per_material: Vec<Value> = diffuse
        .iter()
        .map(|e| {
            json!({"material": e.name, "specularity": num(e.specularity), "soft": num(e.soft),
                   "full": num(e.full), "soft_over_full": num(e.soft / e.full)})
        })
        .collect();
    let mut series = Vec::new();
    let mut k_rows = Vec::new();
    let mut k_nums = serde_json::Map::new();
    for (kind, summary, color) in [
        (BasisKind::Full, &rep.full, figures::SPECULAR),
        (BasisKind::Soft, &rep.soft, figures::DIFFUSE),
    ] {
        series.push(Series {
            label: format!(
                "{kind} basis, mean over its {} materials",
                summary.materials
            ),
            color,
            points: summary
                .error_vs_k
                .iter()
                .map(|e| (e.k as f64, e.mean))
                .collect(),
            line: true,
        });
        for e in &summary.error_vs_k {
            k_rows.push(vec![
                kind.to_string(),
                e.k.to_string(),
                fmt(e.mean, 4),
                fmt(e.max, 4),
            ]);
        }
        k_nums.insert(
            kind.to_string(),
            json!(
                summary
                    .error_vs_k
                    .iter()
                    .map(|e| json!({"k": e.k, "mean": num(e.mean), "max": num(e.max)}))
                    .collect::<Vec<_>>()
            ),
        );
    }
    let file = "table-error-vs-k.png";
    let have_k = series.iter().any(|s| !s.points.is_empty());
    if have_k {
        figures::line_plot(
            &ctx.path(file),
            "reconstruction error vs number of components",
            "components K",
            "cos-weighted log RMS",
            &series,
        )
        .context("error vs K plot")?;
    }
    let section = Section {
        id: "table-reconstruction".into(),
        title: "Tables: soft vs full reconstruction of the diffuse materials; error vs K".into(),
        paper: "The soft basis, trained on the less specular materials only, represents the \
                diffuse materials correctly where the full basis shows artifacts (Fig. 1); \
                five components are enough (Serrano et al.)."
            .into(),
        ours: format!(
            "The soft basis reconstructs {better} of its {} diffuse training materials better \
             than the full basis (median soft/full error ratio {}).",
            diffuse.len(),
            fmt(median_ratio, 3)
        ),
        differ: "The soft basis' members are chosen by our specularity below 0.4, not by eye as \
                 in the paper; errors are in-sample (each material is in the bases it is \
                 reconstructed from)."
            .into(),
        figure_rows: if have_k {
            vec![vec![Figure::new(file, "mean error vs K, per basis", 560)]]
        } else {
            vec![]
        },
        tables: vec![
            Table {
                caption: "Diffuse materials (soft-basis members), soft/full error ratio ascending"
                    .into(),
                header: strings(["material", "specularity", "soft", "full", "soft / full"]),
                rows,
            },
            Table {
                caption: "Error vs number of components K (over each basis' own materials)".into(),
                header: strings(["basis", "K", "mean", "max"]),
                rows: k_rows,
            },
        ],
    };
    Ok((
        section,
        json!({"diffuse": per_material, "soft_better": better, "median_soft_over_full": num(median_ratio),
               "error_vs_k": k_nums}),
    ))
}

/// The sweep's cases: from a saved file, or run here on `n` materials spread over the
/// specularity range.
fn sweep_cases(ctx: &mut Ctx, choice: &SweepChoice) -> Result<(Vec<SweepCase>, String)> {
    if let Some(path) = &choice.cases_file {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let v: Value = serde_json::from_str(&text)
            .with_context(|| format!("{} is not JSON", path.display()))?;
        let cases = v.get("hold").cloned().unwrap_or(v);
        let cases: Vec<SweepCase> = serde_json::from_value(cases).with_context(|| {
            format!(
                "{} is not a reach_sweep --cases file (a list of cases, or {{\"hold\": [...]}})",
                path.display()
            )
        })?;
        return Ok((cases, format!("the saved sweep {}", path.display())));
    }
    let spec = ctx.ready.report.specularities.clone();
    let n = choice.materials.min(spec.len());
    if n == 0 {
        return Ok((Vec::new(), "no sweep (--sweep-materials 0)".into()));
    }
    let names: Vec<String> = (0..n)
        .map(|i| {
            let j = if n == 1 {
                0
            } else {
                i * (spec.len() - 1) / (n - 1)
            };
            spec[j].0.clone()
        })
        .collect();
    let mut tables = Vec::with_capacity(names.len());
    for name in &names {
        tables.push((name.clone(), ctx.table(name)?));
    }
    let cases = run_sweep(&ctx.ready.edit, &tables, &SweepParams::default())?;
    let how = if n == spec.len() {
        format!("the full sweep, run here on the {} grid", ctx.grid)
    } else {
        format!(
            "a subset run here on the {} grid: {n} of the {} materials, evenly spaced in \
             specularity order ({})",
            ctx.grid,
            spec.len(),
            names.join(", ")
        )
    };
    Ok((cases, how))
}

fn reach(ctx: &mut Ctx, choice: &SweepChoice) -> Result<(Section, Value)> {
    let t = Instant::now();
    let (cases, how) = sweep_cases(ctx, choice)?;
    let secs = t.elapsed().as_secs_f64();
    let s = summarise(&cases);
    let mut figure_rows = Vec::new();
    let file = "table-reach-histogram.png";
    if !cases.is_empty() {
        let reach: Vec<f64> = cases.iter().map(|c| c.reach.clamp(-0.2, 1.2)).collect();
        figures::histogram(
            &ctx.path(file),
            "reach of each edit: (after − before) / (target − before)",
            "reach",
            &reach,
            (-0.2, 1.2),
            28,
        )?;
        figure_rows.push(vec![Figure::new(file, "reach over the sweep's edits", 560)]);
    }
    let short: usize = cases.iter().filter(|c| c.limit.is_some()).count();
    let rows = vec![
        vec!["edits".into(), s.edits.to_string()],
        vec!["median reach".into(), fmt(s.median_reach, 4)],
        vec!["10th percentile of reach".into(), fmt(s.p10_reach, 4)],
        vec![
            "edits reaching ≥ 90 %".into(),
            format!("{} %", fmt(100.0 * s.frac_reach_90, 1)),
        ],
        vec![
            "edits stopped short (with a stated reason)".into(),
            short.to_string(),
        ],
        vec![
            "iteration-limit stops".into(),
            format!("{} %", fmt(100.0 * s.frac_max_iters, 1)),
        ],
        vec![
            "median largest drift of the other 13".into(),
            fmt(s.median_max_drift, 4),
        ],
        vec!["edits that switched basis".into(), s.switched.to_string()],
        vec!["median ms, no switch".into(), fmt(s.median_ms_plain, 2)],
        vec![
            "median ms, with a switch".into(),
            fmt(s.median_ms_switch, 2),
        ],
        vec!["seconds for this sweep".into(), fmt(secs, 1)],
    ];
    let section = Section {
        id: "table-reach".into(),
        title: "Table: edit reach over the sweep".into(),
        paper: "The paper shows single edits (Fig. 10–12) and does not measure how far a slider \
                gets; its gradient descent trades the target against the other attributes."
            .into(),
        ours: format!(
            "Every material × 14 attributes × targets 0.15 / 0.85 (clipped to each attribute's \
             2nd–98th percentile, cases with less than 0.1 to go skipped), one edit each from \
             the start (softpca_edit::sweep). Source: {how}."
        ),
        differ: "Within the report's 60 s budget the sweep runs on a subset by default \
                 (--sweep-materials 100 runs all, minutes on the MERL grid; --sweep-cases \
                 reuses a saved run); the README's figures are the full sweep's."
            .into(),
        figure_rows,
        tables: vec![Table {
            caption: "Sweep summary".into(),
            header: strings(["", "value"]),
            rows,
        }],
    };
    Ok((
        section,
        json!({
            "source": how, "edits": s.edits, "median_reach": num(s.median_reach), "p10_reach": num(s.p10_reach),
            "frac_reach_90": num(s.frac_reach_90), "frac_max_iters": num(s.frac_max_iters),
            "stopped_short": short, "median_max_drift": num(s.median_max_drift), "switched": s.switched,
            "median_ms_plain": num(s.median_ms_plain), "median_ms_switch": num(s.median_ms_switch),
            "seconds": num(secs),
        }),
    ))
}

fn median_of<T>(n: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut v = Vec::with_capacity(n);
    for _ in 0..n {
        let t = Instant::now();
        std::hint::black_box(f());
        v.push(t.elapsed().as_secs_f64());
    }
    quantile(&v, 0.5)
}

fn timings(ctx: &mut Ctx, t_all: Instant) -> Result<(Section, Value)> {
    let table = ctx.table("blue-acrylic")?;
    let full = ctx.ready.edit.basis(BasisKind::Full);
    let soft = ctx.ready.edit.basis(BasisKind::Soft);
    let c = full.project(&table)?;
    let reconstruct_ms = 1e3 * median_of(5, || full.reconstruct(&c));
    let project_ms = 1e3 * median_of(5, || full.project(&table));
    let reproject_ms = 1e3 * median_of(3, || soft.project(&full.reconstruct(&c)));
    let s = EditSession::new(
        ctx.ready.edit.clone(),
        table.clone(),
        EditOptions::default(),
    )?;
    let state = s.current().clone();
    let navigate_us = 1e6 * median_of(21, || s.navigate(&state));
    let x = c.pcl().map(|l| l / 100.0);
    let nets_us =
        1e6 * median_of(21, || {
            let mut acc = 0.0;
            for _ in 0..100 {
                acc += ctx
                    .ready
                    .edit
                    .predict(BasisKind::Full, std::hint::black_box(&x))[0];
            }
            acc
        }) / 100.0;
    let mut ts = EditSession::new(ctx.ready.edit.clone(), table, EditOptions::default())?;
    let v0 = ts.attributes()[Attribute::Glossy.index()];
    let mut edit_ms = Vec::new();
    for d in [-0.1, -0.2, 0.1, -0.15, -0.05] {
        let o = ts.edit(Attribute::Glossy, (v0 + d).clamp(0.0, 1.0))?;
        edit_ms.push(o.elapsed_ms);
    }
    let edit_ms = quantile(&edit_ms, 0.5);
    let nav = &ctx.ready.perceptual.report.navigation;
    let rbf_nav_us = nav
        .paths
        .iter()
        .filter(|p| p.path.starts_with("rbf"))
        .map(|p| p.time_us)
        .fold(f64::NAN, |a, b| if a.is_nan() { b } else { a.min(b) });
    let total_s = t_all.elapsed().as_secs_f64();
    let rows = vec![
        vec![
            "reconstruct one table from 5 coefficients".into(),
            format!("{} ms", fmt(reconstruct_ms, 1)),
            "".into(),
        ],
        vec![
            "project one table onto a basis".into(),
            format!("{} ms", fmt(project_ms, 1)),
            "".into(),
        ],
        vec![
            "navigation by reconstruction (reconstruct in full, project onto soft)".into(),
            format!("{} ms", fmt(reproject_ms, 1)),
            "around 3 s (Matlab, \"depending on the machine\")".into(),
        ],
        vec![
            "navigation of an edit state (closed form, EditSession::navigate)".into(),
            format!("{} µs", fmt(navigate_us, 1)),
            "".into(),
        ],
        vec![
            "navigation by RBF network (training report)".into(),
            format!("{} µs", fmt(rbf_nav_us, 1)),
            "some ms (Matlab)".into(),
        ],
        vec![
            "the 14 attribute networks at one point".into(),
            format!("{} µs", fmt(nets_us, 2)),
            "".into(),
        ],
        vec![
            "one glossy edit (median of 5, blue-acrylic)".into(),
            format!("{} ms", fmt(edit_ms, 2)),
            "interactive (fmincon, sqp)".into(),
        ],
        vec![
            "this report so far".into(),
            format!("{} s", fmt(total_s, 1)),
            "".into(),
        ],
    ];
    let mut step_rows: Vec<Vec<String>> = ctx
        .steps
        .iter()
        .map(|(k, v)| vec![k.clone(), format!("{} s", fmt(*v, 2))])
        .collect();
    step_rows.push(vec![
        "(tables: the sweep is timed in its own table)".into(),
        "".into(),
    ]);
    let section = Section {
        id: "table-timings".into(),
        title: "Table: timings beside the paper's statements".into(),
        paper: "Navigation by reconstruction takes around 3 s, by RBF network some ms \
                (Matlab, depending on the machine), which is why the plugin navigates by RBF."
            .into(),
        ours: format!(
            "Medians measured now in this process on the {} grid (same steps as `softpca bench \
             --json`: reconstruct_ms, project_ms, rbf_eval_us, edit_ms).",
            ctx.grid
        ),
        differ: "Reconstruction is no bottleneck for us (Rust, parallel, fast exp), so edits \
                 navigate by closed-form reconstruct-and-reproject, which keeps the residual and \
                 is exact where the RBF networks approximate."
            .into(),
        figure_rows: vec![],
        tables: vec![
            Table {
                caption: "Timings".into(),
                header: strings(["step", "ours", "paper"]),
                rows,
            },
            Table {
                caption: "Where this report's time went".into(),
                header: strings(["report step", "seconds"]),
                rows: step_rows,
            },
        ],
    };
    Ok((
        section,
        json!({
            "reconstruct_ms": num(reconstruct_ms), "project_ms": num(project_ms),
            "navigate_by_reconstruction_ms": num(reproject_ms), "navigate_state_us": num(navigate_us),
            "rbf_navigation_us": num(rbf_nav_us), "rbf_eval_us": num(nets_us), "edit_ms": num(edit_ms),
            "report_seconds_so_far": num(total_s),
        }),
    ))
}
