//! The figure sections: Fig. 1–2 (reconstructions), 3 (PC slices), 4–6 (the most significant
//! direction), 7 (coordinates of the 406 rated BRDFs), 8 (chrome, strength of reflections) and
//! 10–12 (the paper's edits). Each returns its section and the numbers it shows.

use super::figures::{self, HeatPanel, ScatterPanel, Series, SlicePlot};
use super::html::{Figure, Section, Table};
use super::{Ctx, fmt, num};
use anyhow::{Context, Result};
use serde_json::{Value, json};
use softpca::Attribute;
use softpca::BasisKind;
use softpca::{EditOptions, EditOutcome, EditSession};
use softpca_basis::specularity::MostSignificantDirection;
use softpca_edit::polytope::Vec5;
use softpca_edit::sweep::quantile;

const BASES: [BasisKind; 2] = [BasisKind::Full, BasisKind::Soft];

/// The most significant direction of the full basis.
pub fn msd(ctx: &Ctx) -> Result<MostSignificantDirection> {
    ctx.ready
        .edit
        .basis(BasisKind::Full)
        .meta()
        .most_significant
        .context("the model file has no most significant direction")
}

/// Fig. 1 and 2: white-fabric and red-specular-plastic, original and both reconstructions.
pub fn reconstructions(ctx: &mut Ctx) -> Result<(Section, Value)> {
    let mut rows = Vec::new();
    let mut numbers = serde_json::Map::new();
    let mut table_rows = Vec::new();
    for (fig, name) in [(1, "white-fabric"), (2, "red-specular-plastic")] {
        let t = ctx.table(name)?;
        let mut row = vec![Figure::new(
            ctx.render_png(&t, &format!("fig{fig}-{name}-original.png"))?,
            format!("{name}: original (neural MERL)"),
            ctx.render.size as u32,
        )];
        let mut errs = serde_json::Map::new();
        let mut cells = vec![name.to_string()];
        for kind in [BasisKind::Soft, BasisKind::Full] {
            let b = ctx.ready.edit.basis(kind);
            let c = b.project(&t)?;
            let r = b.reconstruct(&c);
            let e = b.log_rms_error(&t, &r)?;
            row.push(Figure::new(
                ctx.render_png(&r, &format!("fig{fig}-{name}-{kind}.png"))?,
                format!("{kind} reconstruction (5 PCs): error {}", fmt(e, 3)),
                ctx.render.size as u32,
            ));
            errs.insert(kind.to_string(), num(e));
            cells.push(fmt(e, 4));
        }
        let ratio = errs
            .get("soft")
            .and_then(Value::as_f64)
            .zip(errs.get("full").and_then(Value::as_f64))
            .map_or(f64::NAN, |(s, f)| s / f);
        cells.push(fmt(ratio, 2));
        table_rows.push(cells);
        numbers.insert(
            name.into(),
            json!({"reconstruction_error": errs, "soft_over_full": num(ratio)}),
        );
        rows.push(row);
    }
    let section = Section {
        id: "fig1-2".into(),
        title: "Fig. 1–2: a diffuse and a specular material in both bases".into(),
        paper: "Fig. 1: white-fabric reconstructed from its soft PCA coefficients loses the \
                artifacts of Serrano's (full) basis; Fig. 2: red-specular-plastic from its soft \
                coefficients shows artifacts — the soft basis cannot depict specular materials."
            .into(),
        ours: "Same three columns (original, soft, full) under one light; the number is the \
               cosine-weighted RMS of the log-mapped difference over valid cells (0.1 ≈ 10 % \
               typical deviation)."
            .into(),
        differ: "The paper's right column is Serrano's published reconstruction; ours is our own \
                 full basis trained on the same 100 materials (as neural BRDFs, not the raw \
                 measurements), so the full-basis artifacts on white-fabric are milder than in \
                 the paper's Fig. 1."
            .into(),
        figure_rows: rows,
        tables: vec![Table {
            caption: "Reconstruction error (cos-weighted log RMS, 5 PCs)".into(),
            header: vec![
                "material".into(),
                "soft".into(),
                "full".into(),
                "soft / full".into(),
            ],
            rows: table_rows,
        }],
    };
    Ok((section, Value::Object(numbers)))
}

/// Fig. 3: the first five PCs of both bases at φd = 90° over (θh, θd).
pub fn pc_slices(ctx: &mut Ctx) -> Result<(Section, Value)> {
    let grid = ctx.grid;
    let phi = grid.phi_d_index(std::f64::consts::FRAC_PI_2);
    let mut panels = Vec::new();
    let mut numbers = serde_json::Map::new();
    for kind in BASES {
        let b = ctx.ready.edit.basis(kind);
        let mut slices =
            vec![vec![vec![None; grid.theta_d_res]; grid.theta_h_res]; 5.min(b.components())];
        for (row, flat) in b.row_cells().enumerate() {
            let cell = grid.cell(flat);
            if cell.phi_d_idx != phi {
                continue;
            }
            for (k, s) in slices.iter_mut().enumerate() {
                s[cell.theta_h_idx][cell.theta_d_idx] = Some(b.pc(k)[row] as f64);
            }
        }
        let mut per_pc = Vec::new();
        for (k, s) in slices.into_iter().enumerate() {
            let max = s
                .iter()
                .flatten()
                .flatten()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            per_pc.push(json!({"pc": k + 1, "max_abs": num(max)}));
            panels.push(HeatPanel {
                title: format!("{kind} PC{}", k + 1),
                values: s,
            });
        }
        numbers.insert(kind.to_string(), json!(per_pc));
    }
    let file = "fig3-pc-slices.png";
    figures::heat_panels(
        &ctx.path(file),
        &panels,
        5,
        (0.0, 90.0, "θd (°)"),
        (0.0, 90.0, "θh cell (√-spaced, 0–90)"),
    )?;
    numbers.insert("phi_d_index".into(), json!(phi));
    let section = Section {
        id: "fig3".into(),
        title: "Fig. 3: the first five principal components at φd = 90°".into(),
        paper: "The first row (Serrano's full basis) and the second (soft basis) differ widely; \
                the full basis' first PC is dominated by the specular peak, which the soft \
                basis' is not."
            .into(),
        ours: "Scaled PCs (U·diag(s)) over the stored cells of the φd = 90° slice, each panel \
               scaled to its own largest |value| (blue negative, red positive, grey: not \
               stored); θh on MERL's √-spaced cells, the specular peak at the bottom edge."
            .into(),
        differ: "Signs follow our alignment with Serrano's pcL, not the paper's colour scale; \
                 the axes are cells, as MERL stores them."
            .into(),
        figure_rows: vec![vec![Figure::new(
            file,
            "Top: full basis PC1–PC5; bottom: soft basis PC1–PC5 (φd = 90°).",
            1150,
        )]],
        tables: vec![],
    };
    Ok((section, Value::Object(numbers)))
}

/// Fig. 4–6: values at the most significant direction.
pub fn significant_direction(ctx: &mut Ctx) -> Result<(Section, Value)> {
    let d = msd(ctx)?;
    let grid = ctx.grid;
    let mut series = Vec::new();
    let mut at_msd = serde_json::Map::new();
    let colors = [
        [(200, 40, 40), (40, 150, 40), (40, 70, 200)],
        [(250, 140, 120), (130, 210, 130), (130, 160, 250)],
    ];
    for (m, name) in ["steel", "light-brown-fabric"].iter().enumerate() {
        let t = ctx.table(name)?;
        for (c, ch) in ["R", "G", "B"].iter().enumerate() {
            let mut pts = Vec::new();
            for h in 0..grid.theta_h_res {
                let cell = brdf_core::merl::Cell {
                    theta_h_idx: h,
                    ..d.cell
                };
                if let Some(rgb) = t.cell_rgb(grid.flat_index(cell)) {
                    let deg = grid.cell_angles(cell).theta_h_rad.to_degrees();
                    pts.push((deg, rgb[c] as f64));
                }
            }
            let (r, g, b) = colors[m][c];
            series.push(Series {
                label: format!("{name} {ch}"),
                color: plotters::style::RGBColor(r, g, b),
                points: pts,
                line: true,
            });
        }
        let rgb = t.cell_rgb(d.flat).unwrap_or([f32::NAN; 3]);
        at_msd.insert(
            name.to_string(),
            json!(rgb.iter().map(|v| num(*v as f64)).collect::<Vec<_>>()),
        );
    }
    let [dh, dd, dp] = d.angles_deg();
    let fig4 = "fig4-steel-vs-fabric.png";
    figures::log_plot(
        &ctx.path(fig4),
        (620, 380),
        &format!("along θh at θd {dd:.0}°, φd {dp:.0}° (through the most significant cell)"),
        "θh (°)",
        "BRDF value (1/sr)",
        &series,
        &[(dh, "most significant cell")],
        &[],
        plotters::chart::SeriesLabelPosition::UpperRight,
    )?;
    let report = &ctx.ready.report;
    let thr = report.specularity_threshold;
    let spec = &report.specularities;
    let (mut diffuse, mut specular) = (Vec::new(), Vec::new());
    for (i, (_, s)) in spec.iter().enumerate() {
        if *s >= thr {
            specular.push((i as f64, *s));
        } else {
            diffuse.push((i as f64, *s));
        }
    }
    let fig56 = "fig5-6-specularity-sorted.png";
    let n_diffuse = diffuse.len();
    let n_specular = specular.len();
    figures::log_plot(
        &ctx.path(fig56),
        (620, 380),
        "the 100 materials at the most significant direction, sorted",
        "material (sorted by specularity)",
        "specularity: mean RGB (1/sr)",
        &[
            Series {
                label: format!("diffuse ({n_diffuse})"),
                color: figures::DIFFUSE,
                points: diffuse,
                line: false,
            },
            Series {
                label: format!("specular ({n_specular})"),
                color: figures::SPECULAR,
                points: specular,
                line: false,
            },
        ],
        &[],
        &[(thr, "threshold 0.4")],
        plotters::chart::SeriesLabelPosition::UpperLeft,
    )?;
    let numbers = json!({
        "direction": {
            "flat": d.flat,
            "theta_h_idx": d.cell.theta_h_idx, "theta_d_idx": d.cell.theta_d_idx, "phi_d_idx": d.cell.phi_d_idx,
            "theta_h_deg": num(dh), "theta_d_deg": num(dd), "phi_d_deg": num(dp),
            "row_norm": num(d.row_norm),
        },
        "rgb_at_direction": at_msd,
        "threshold": num(thr),
        "diffuse_count": n_diffuse,
        "specular_count": n_specular,
        "specularities": spec.iter().map(|(n, s)| json!({"material": n, "specularity": num(*s)})).collect::<Vec<_>>(),
    });
    let lo = spec.first().map_or(f64::NAN, |s| s.1);
    let hi = spec.last().map_or(f64::NAN, |s| s.1);
    let section = Section {
        id: "fig4-6".into(),
        title: "Fig. 4–6: the most significant direction and the specularity measure".into(),
        paper: "Fig. 4: on Nielsen's five most significant directions steel rises at the \
                specular peak while light-brown-fabric dips; Fig. 5–6: over the 100 MERL \
                materials the values split into two behaviours, diffuse below 0.4 and \
                specular above, some by orders of magnitude; the specularity is the mean RGB \
                at the single most significant direction."
            .into(),
        ours: format!(
            "Our most significant direction is the stored cell with the largest row norm of the \
             full basis' first five scaled PCs: {d}. {n_diffuse} materials fall below 0.4 and \
             {n_specular} above (range {} – {} 1/sr).",
            fmt(lo, 3),
            fmt(hi, 1)
        ),
        differ: "We do not have Nielsen's five published directions; we derive one direction \
                 from our own basis (the paper's measure uses one). Fig. 4 therefore shows both \
                 materials along θh through that cell instead of at five directions, and Fig. 5 \
                 (five directions × 100 materials) is folded into Fig. 6."
            .into(),
        figure_rows: vec![vec![
            Figure::new(
                fig4,
                "Fig. 4: steel (dark) vs light-brown-fabric (light), R/G/B.",
                560,
            ),
            Figure::new(
                fig56,
                "Fig. 5–6: the 100 materials, log axis, 0.4 threshold.",
                560,
            ),
        ]],
        tables: vec![Table {
            caption: "RGB at the most significant direction (1/sr)".into(),
            header: vec!["material".into(), "R".into(), "G".into(), "B".into()],
            rows: ["steel", "light-brown-fabric"]
                .iter()
                .map(|n| {
                    let mut r = vec![n.to_string()];
                    if let Some(Value::Array(v)) = at_msd.get(*n) {
                        r.extend(
                            v.iter()
                                .map(|x| x.as_f64().map_or("n/a".into(), |x| fmt(x, 3))),
                        );
                    }
                    r
                })
                .collect(),
        }],
    };
    Ok((section, numbers))
}

/// Fig. 7: the first three coordinates of the 406 rated BRDFs in both bases.
pub fn coordinates(ctx: &mut Ctx) -> Result<(Section, Value)> {
    let rated = &ctx.ready.perceptual.rated;
    let mut panels = Vec::new();
    let mut numbers = serde_json::Map::new();
    for kind in BASES {
        let pcl: Vec<[f64; 5]> = rated.iter().map(|r| r.x(kind).map(|v| v * 100.0)).collect();
        for (a, b) in [(0usize, 1usize), (0, 2)] {
            // The view: 1st–99th percentile of each axis, padded (the soft basis puts the
            // specular materials thousands of units out).
            let range = |i: usize| {
                let v: Vec<f64> = pcl.iter().map(|p| p[i]).collect();
                let (lo, hi) = (quantile(&v, 0.01), quantile(&v, 0.99));
                let pad = (hi - lo).abs().max(1e-6) * 0.15;
                (lo - pad, hi + pad)
            };
            let (rx, ry) = (range(a), range(b));
            let inside = |x: f64, r: (f64, f64)| x >= r.0 && x <= r.1;
            let points: Vec<(f64, f64, f64)> = pcl
                .iter()
                .zip(rated)
                .filter(|(p, _)| inside(p[a], rx) && inside(p[b], ry))
                .map(|(p, r)| (p[a], p[b], r.specularity.clamp(0.0, 1.0)))
                .collect();
            let outside = pcl.len() - points.len();
            numbers.insert(
                format!("{kind}_pc{}_pc{}", a + 1, b + 1),
                json!({"shown": points.len(), "outside_view": outside,
                       "x_range": [num(rx.0), num(rx.1)], "y_range": [num(ry.0), num(ry.1)]}),
            );
            panels.push(ScatterPanel {
                title: format!("{kind}: PC{} × PC{} ({outside} outside view)", a + 1, b + 1),
                x_desc: format!("pcL{}", a + 1),
                y_desc: format!("pcL{}", b + 1),
                points,
            });
        }
    }
    let diffuse_spread = |kind: BasisKind| {
        let d: Vec<[f64; 5]> = rated
            .iter()
            .filter(|r| r.specularity < 0.4)
            .map(|r| r.x(kind).map(|v| v * 100.0))
            .collect();
        let sd = |i: usize| {
            let m = d.iter().map(|p| p[i]).sum::<f64>() / d.len().max(1) as f64;
            (d.iter().map(|p| (p[i] - m).powi(2)).sum::<f64>() / d.len().max(1) as f64).sqrt()
        };
        [sd(0), sd(1), sd(2)]
    };
    let (sf, ss) = (
        diffuse_spread(BasisKind::Full),
        diffuse_spread(BasisKind::Soft),
    );
    let all_full: Vec<f64> = rated
        .iter()
        .map(|r| r.x(BasisKind::Full)[0] * 100.0)
        .collect();
    let all_soft: Vec<f64> = rated
        .iter()
        .map(|r| r.x(BasisKind::Soft)[0] * 100.0)
        .collect();
    let span = |v: &[f64]| quantile(v, 0.98) - quantile(v, 0.02);
    let rel = |sd: f64, v: &[f64]| sd / span(v);
    let (rf, rs) = (rel(sf[0], &all_full), rel(ss[0], &all_soft));
    numbers.insert("rated".into(), json!(rated.len()));
    numbers.insert(
        "diffuse_pcl_sd".into(),
        json!({"full": sf.map(num), "soft": ss.map(num)}),
    );
    numbers.insert(
        "diffuse_pc1_sd_over_span".into(),
        json!({"full": num(rf), "soft": num(rs)}),
    );
    let file = "fig7-coordinates.png";
    figures::scatter_panels(&ctx.path(file), &panels, 2, "specularity (clamped at 1)")?;
    let n_synth = rated.iter().filter(|r| !r.from_table).count();
    let section = Section {
        id: "fig7".into(),
        title: "Fig. 7: the 406 rated BRDFs in the first three coordinates".into(),
        paper: "The diffuse materials (specularity below 0.4) are bound together in a small area \
                of the full PCA space and occupy a much larger zone of the soft space."
            .into(),
        ours: format!(
            "{} rated BRDFs ({} MERL, {n_synth} synthesised), coloured by specularity clamped at \
             1. The diffuse ones' PC1 spread (standard deviation over the 2–98 % span of all \
             points) is {} in the full basis and {} in the soft basis.",
            rated.len(),
            rated.len() - n_synth,
            fmt(rf, 3),
            fmt(rs, 3)
        ),
        differ: "Two 2-D projections per basis instead of a 3-D view; the view is cut at the \
                 1st–99th percentile of each axis, since the soft basis throws the most \
                 specular materials thousands of pcL units out (counted in each title). The \
                 synthesised BRDFs are Serrano's, placed by his published coordinates mapped \
                 into ours."
            .into(),
        figure_rows: vec![vec![Figure::new(
            file,
            "Top: full basis; bottom: soft basis. Colour: specularity, clamped at 1.",
            760,
        )]],
        tables: vec![],
    };
    Ok((section, Value::Object(numbers)))
}

/// An edit run in `steps` slider steps from the start value to `target`; the outcomes.
fn run_steps(
    s: &mut EditSession,
    a: Attribute,
    target: f64,
    steps: usize,
) -> Result<Vec<EditOutcome>> {
    let v0 = s.attributes()[a.index()];
    let mut out = Vec::new();
    for i in 1..=steps {
        let t = v0 + (target - v0) * i as f64 / steps as f64;
        out.push(s.edit(a, t)?);
    }
    Ok(out)
}

/// The two PCs the path moves most along in `kind` (ties: the first).
fn busiest_axes(path: &[(BasisKind, Vec5)], kind: BasisKind) -> (usize, usize) {
    let pts: Vec<&Vec5> = path.iter().filter(|p| p.0 == kind).map(|p| &p.1).collect();
    let mut span: Vec<(usize, f64)> = (0..5)
        .map(|i| {
            let (lo, hi) = pts
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p[i]), h.max(p[i])));
            (i, if pts.is_empty() { 0.0 } else { hi - lo })
        })
        .collect();
    span.sort_by(|x, y| y.1.total_cmp(&x.1).then(x.0.cmp(&y.0)));
    let (a, b) = (span[0].0, span[1].0);
    (a.min(b), a.max(b))
}

/// Draw the slice of attribute `a` over PCs `axes` of `kind` through `centre`, with the part of
/// `path` in that basis and the marks; returns the numbers.
#[allow(clippy::too_many_arguments)]
fn slice(
    ctx: &Ctx,
    file: &str,
    title: &str,
    kind: BasisKind,
    a: Attribute,
    centre: Vec5,
    axes: (usize, usize),
    path: &[(BasisKind, Vec5)],
    marks: &[(Vec5, String)],
) -> Result<Value> {
    let (i, j) = axes;
    let rated = &ctx.ready.perceptual.rated;
    let range = |k: usize| {
        let mut v: Vec<f64> = rated.iter().map(|r| r.x(kind)[k]).collect();
        let (mut lo, mut hi) = (quantile(&v, 0.02), quantile(&v, 0.98));
        v.clear();
        for p in path.iter().filter(|p| p.0 == kind) {
            lo = lo.min(p.1[k]);
            hi = hi.max(p.1[k]);
        }
        lo = lo.min(centre[k]);
        hi = hi.max(centre[k]);
        let pad = (hi - lo).abs().max(1e-6) * 0.12;
        (lo - pad, hi + pad)
    };
    let (rx, ry) = (range(i), range(j));
    let (nx, ny) = (96usize, 80usize);
    let hull = ctx.ready.edit.hull(kind);
    let mut inside_n = 0usize;
    let mut lo_v = f64::MAX;
    let mut hi_v = f64::MIN;
    let field: Vec<Vec<(f64, bool)>> = (0..ny)
        .map(|r| {
            (0..nx)
                .map(|c| {
                    let mut x = centre;
                    x[i] = rx.0 + (c as f64 + 0.5) / nx as f64 * (rx.1 - rx.0);
                    x[j] = ry.0 + (r as f64 + 0.5) / ny as f64 * (ry.1 - ry.0);
                    let v = ctx.ready.edit.predict(kind, &x)[a.index()];
                    let inside = hull.contains(&x, 1e-9);
                    (v, inside)
                })
                .collect()
        })
        .collect();
    for (v, inside) in field.iter().flatten() {
        inside_n += *inside as usize;
        lo_v = lo_v.min(*v);
        hi_v = hi_v.max(*v);
    }
    let p2 = |x: &Vec5| (x[i] * 100.0, x[j] * 100.0);
    let scaled = SlicePlot {
        title: title.to_string(),
        x_desc: format!("{kind} pcL{}", i + 1),
        y_desc: format!("{kind} pcL{}", j + 1),
        x_range: (rx.0 * 100.0, rx.1 * 100.0),
        y_range: (ry.0 * 100.0, ry.1 * 100.0),
        field: field
            .iter()
            .map(|row| row.iter().map(|(v, b)| (v.clamp(0.0, 1.0), *b)).collect())
            .collect(),
        path: path
            .iter()
            .filter(|p| p.0 == kind)
            .map(|p| p2(&p.1))
            .collect(),
        dots: rated.iter().map(|r| p2(&r.x(kind))).collect(),
        marks: marks
            .iter()
            .map(|(x, l)| {
                let (a, b) = p2(x);
                (a, b, l.clone())
            })
            .collect(),
        bar: a.label().to_string(),
    };
    figures::slice_plot(&ctx.path(file), &scaled)?;
    Ok(json!({
        "basis": kind.to_string(), "axes_pc": [i + 1, j + 1],
        "centre_pcl": centre.map(|v| num(v * 100.0)),
        "attribute_min": num(lo_v), "attribute_max": num(hi_v),
        "inside_hull_fraction": num(inside_n as f64 / (nx * ny) as f64),
        "path_pcl": scaled.path.iter().map(|(a, b)| [num(*a), num(*b)]).collect::<Vec<_>>(),
        "x_range_pcl": [num(scaled.x_range.0), num(scaled.x_range.1)],
        "y_range_pcl": [num(scaled.y_range.0), num(scaled.y_range.1)],
    }))
}

/// The path of a series of outcomes, start first, as (basis, pcL/100).
fn path_of(start: (BasisKind, Vec5), outcomes: &[EditOutcome]) -> Vec<(BasisKind, Vec5)> {
    let mut p = vec![start];
    for o in outcomes {
        p.extend(o.path.iter().map(|q| (q.basis, q.x)));
        p.push((o.state.basis, o.state.x()));
    }
    p
}

/// Fig. 8: chrome, strength of reflections decreased, with the slice and path.
pub fn chrome_strength(ctx: &mut Ctx) -> Result<(Section, Value)> {
    let t = ctx.table("chrome")?;
    let before = ctx.render_png(&t, "fig8-chrome-before.png")?;
    let mut s = EditSession::new(ctx.ready.edit.clone(), t.clone(), EditOptions::default())?;
    let a = Attribute::ReflectionStrength;
    let v0 = s.attributes()[a.index()];
    let target = (v0 - 0.35).max(0.0);
    let start = (s.basis(), s.current().x());
    let outcomes = run_steps(&mut s, a, target, 4)?;
    let (edited, _) = s.table();
    let after = ctx.render_png(&edited, "fig8-chrome-after.png")?;
    let path = path_of(start, &outcomes);
    let last = s.current().clone();
    let kind = start.0;
    let axes = busiest_axes(&path, kind);
    let slice_nums = slice(
        ctx,
        "fig8-chrome-slice.png",
        &format!("{} over two PCs ({kind} basis)", a.label()),
        kind,
        a,
        if last.basis == kind {
            last.x()
        } else {
            start.1
        },
        axes,
        &path,
        &[(start.1, "start".into()), (last.x(), "end".into())],
    )?;
    let v1 = last.attributes[a.index()];
    let ms: f64 = outcomes.iter().map(|o| o.elapsed_ms).sum();
    let numbers = json!({
        "value_before": num(v0), "target": num(target), "value_after": num(v1),
        "basis_before": kind.to_string(), "basis_after": last.basis.to_string(),
        "steps": outcomes.len(), "edit_ms": num(ms),
        "max_drift_others": num(outcomes.iter().map(|o| o.max_drift_others).fold(0.0, f64::max)),
        "slice": slice_nums,
    });
    let section = Section {
        id: "fig8".into(),
        title: "Fig. 8: chrome, strength of reflections decreased".into(),
        paper: "The original chrome (left), the edit (centre) and a 2-D slice of the PCA space \
                coloured by the attribute with the path the edit followed (blue line)."
            .into(),
        ours: format!(
            "strength of reflections {} → {} (target {}) in 4 slider steps, {} → {} basis, \
             {} ms optimising. The slice is the attribute network over the two PCs the path \
             moves most along, through the end point; washed-out cells lie outside the hull \
             of the rated materials.",
            fmt(v0, 3),
            fmt(v1, 3),
            fmt(target, 3),
            kind,
            last.basis,
            fmt(ms, 1)
        ),
        differ: "The paper does not say how far the attribute was lowered or which PCs the \
                 slice spans; we lower it by 0.35 and pick the two PCs of largest motion. Our \
                 edit holds the other 13 attributes near their start values, so the path is \
                 not the steepest descent of the paper's gradient method."
            .into(),
        figure_rows: vec![vec![
            Figure::new(before, "chrome: original", ctx.render.size as u32),
            Figure::new(
                after,
                format!("{} {} → {}", a.label(), fmt(v0, 2), fmt(v1, 2)),
                ctx.render.size as u32,
            ),
            Figure::new(
                "fig8-chrome-slice.png",
                "slice of the attribute with the edit path (blue)",
                440,
            ),
        ]],
        tables: vec![],
    };
    Ok((section, numbers))
}

/// Fig. 10–12: the paper's edits (the cases `softpca demo` runs).
pub fn paper_edits(ctx: &mut Ctx) -> Result<(Section, Value)> {
    let mut rows = Vec::new();
    let mut table_rows = Vec::new();
    let mut cases = Vec::new();
    // The edits shown as before/after pairs, in one wrapping row.
    let mut pairs = Vec::new();
    let mut path_differs = Vec::new();
    for case in &super::super::demo::CASES {
        let t = ctx.table(case.material)?;
        let before = ctx.render_png(&t, &format!("fig10-12-{}-before.png", case.id))?;
        let mut s = EditSession::new(ctx.ready.edit.clone(), t.clone(), EditOptions::default())?;
        let a = case.attribute;
        let v0 = s.attributes()[a.index()];
        let target = case.target_from(v0);
        let start = (s.basis(), s.current().x());
        let stepped = case.material == "beige-fabric";
        let steps = 4;
        let mut outcomes = Vec::new();
        let mut step_figs = Vec::new();
        let mut step_nums = Vec::new();
        let v_start = v0;
        for i in 1..=steps {
            let ti = v_start + (target - v_start) * i as f64 / steps as f64;
            let o = s.edit(a, ti)?;
            outcomes.push(o);
            if stepped {
                let cur = s.current().clone();
                let (tab, _) = s.table();
                let f = ctx.render_png(&tab, &format!("fig11-{}-step{i}.png", case.id))?;
                let path = path_of(start, &outcomes);
                let switch_marks: Vec<(Vec5, String)> = outcomes
                    .iter()
                    .flat_map(|o| o.switches.iter())
                    .filter(|e| e.to == cur.basis)
                    .map(|e| (e.x_to, format!("switch {} to {}", e.from, e.to)))
                    .chain([(cur.x(), format!("step {i}"))])
                    .collect();
                let axes = (0, 1);
                let sf = format!("fig11-{}-step{i}-slice.png", case.id);
                let sn = slice(
                    ctx,
                    &sf,
                    &format!("step {i}: {} ({} basis)", a.label(), cur.basis),
                    cur.basis,
                    a,
                    cur.x(),
                    axes,
                    &path,
                    &switch_marks,
                )?;
                step_figs.push((f, sf, cur.attributes[a.index()], cur.basis));
                step_nums.push(json!({
                    "step": i, "target": num(ti), "value": num(cur.attributes[a.index()]),
                    "basis": cur.basis.to_string(), "specularity": num(cur.specularity), "slice": sn,
                }));
            }
        }
        let (edited, energy) = s.table();
        let after = ctx.render_png(&edited, &format!("fig10-12-{}-after.png", case.id))?;
        let last = s.current().clone();
        let v1 = last.attributes[a.index()];
        let mut basis_path = vec![start.0];
        let mut switches = Vec::new();
        for (i, o) in outcomes.iter().enumerate() {
            for e in &o.switches {
                basis_path.push(e.to);
                switches.push(json!({
                    "step": i + 1, "reason": e.reason, "from": e.from.to_string(), "to": e.to.to_string(),
                    "specularity": num(e.specularity), "specularity_after": num(e.specularity_after),
                    "max_jump": num(e.max_jump),
                }));
            }
        }
        let path_text = basis_path
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(" → ");
        let ms: f64 = outcomes.iter().map(|o| o.elapsed_ms).sum();
        // The switch each figure names (Fig. 12 gives violet-rubber's in the caption).
        let paper_path = match case.material {
            "beige-fabric" | "blue-fabric" | "violet-rubber" => Some("soft → full"),
            "chrome" => Some("full → soft"),
            _ => None,
        };
        if let Some(paper_path) = paper_path
            && path_text != paper_path
        {
            path_differs.push(format!(
                "{} goes {path_text} here where the paper's goes {paper_path} (start \
                 specularity {}, so it starts in the {} basis)",
                case.material,
                fmt(s.start_info().specularity, 3),
                start.0
            ));
        }
        table_rows.push(vec![
            case.material.to_string(),
            a.label().to_string(),
            fmt(v0, 3),
            fmt(target, 3),
            fmt(v1, 3),
            path_text.clone(),
            fmt(s.start_info().specularity, 3),
            fmt(last.specularity, 3),
            fmt(ms, 1),
            case.paper.to_string(),
        ]);
        cases.push(json!({
            "id": case.id, "material": case.material, "attribute": a.key(),
            "value_before": num(v0), "target": num(target), "value_after": num(v1),
            "basis_path": basis_path.iter().map(ToString::to_string).collect::<Vec<_>>(),
            "switches": switches,
            "specularity_before": num(s.start_info().specularity),
            "specularity_after": num(last.specularity),
            "energy_scale": num(energy.scale),
            "edit_ms": num(ms),
            "steps": step_nums,
        }));
        let sz = ctx.render.size as u32;
        if stepped {
            let mut r = vec![Figure::new(
                before.clone(),
                format!(
                    "{}: original ({}), {} {}",
                    case.material,
                    start.0,
                    a.key(),
                    fmt(v0, 2)
                ),
                sz,
            )];
            let mut srow = Vec::new();
            for (i, (f, sf, v, b)) in step_figs.into_iter().enumerate() {
                r.push(Figure::new(
                    f,
                    format!("step {}: {} {} ({b})", i + 1, a.key(), fmt(v, 2)),
                    sz,
                ));
                srow.push(Figure::new(
                    sf,
                    format!("step {} slice ({b} basis)", i + 1),
                    360,
                ));
            }
            rows.push(r);
            rows.push(srow);
        } else {
            pairs.extend([
                Figure::new(
                    before,
                    format!("{}: original, {} {}", case.material, a.key(), fmt(v0, 2)),
                    sz,
                ),
                Figure::new(
                    after,
                    format!("{} {} → {} ({path_text})", a.key(), fmt(v0, 2), fmt(v1, 2)),
                    sz,
                ),
            ]);
        }
    }
    rows.push(pairs);
    let section = Section {
        id: "fig10-12".into(),
        title: "Fig. 10–12: the paper's edits".into(),
        paper: "Fig. 10: chrome, metallic to its lowest, switches full → soft; Fig. 11: \
                beige-fabric, glossy from lowest to highest, soft → full, the slices change \
                along the edit; Fig. 12: blue-fabric metallic up (soft → full), violet-rubber \
                sharpness of reflections up (soft → full), delrin brightness down."
            .into(),
        ours: "Each edit is four slider steps from the start value to the target (the \
               targets of `softpca demo`); beige-fabric shows the render and the glossy slice \
               over PC1 × PC2 at every step, in the basis active after it, with the switch \
               marked."
            .into(),
        differ: format!(
            "The paper reports appearance only; we add the attribute values, the bases visited \
             and the specularity. {}",
            if path_differs.is_empty() {
                "Every switch the paper names happens here too.".to_string()
            } else {
                format!("{}.", path_differs.join("; "))
            }
        ),
        figure_rows: rows,
        tables: vec![Table {
            caption: "The paper's edits: attribute before → after and the bases visited".into(),
            header: [
                "material",
                "attribute",
                "before",
                "target",
                "after",
                "bases",
                "specularity before",
                "after",
                "ms",
                "paper",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect(),
            rows: table_rows,
        }],
    };
    Ok((section, json!({"cases": cases})))
}
