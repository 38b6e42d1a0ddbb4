//! Study of the pipeline's agreement with Serrano's pcL on the reference nets (MERL grid): what
//! limits PC5. Tables are tabulated once per tabulation setting; every variant of the fit reuses them.
//!
//! `cargo run --release -p softpca --example pcl_study -- [--tol 0.01] [--centre-tab] [--grid coarse]
//!  [--variants base,f64,lower,upper,centre-cos,pos-mask,...] [--eval] [--save FILE]`

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use brdf_core::merl::CellAngles;
use brdf_core::sources::ReferenceSources;
use brdf_core::{
    merl::Grid, table::BrdfTable, table::IsotropicBrdf, table::TabulateOptions, table::tabulate,
};
use softpca::{train::TrainParams, train::train_bases};
use softpca_basis::{basis::GramPrecision, basis::MedianRule};
use softpca_basis::{mapping::CellAngleRule, mapping::cell_angles, mapping::cosine_map};

/// A net evaluated at cell centres instead of lower corners.
struct Centred<'a>(&'a brdf_core::nbrdf::Nbrdf);
impl IsotropicBrdf for Centred<'_> {
    fn eval_angles(&self, a: CellAngles) -> [f32; 3] {
        self.0.eval_angles(a)
    }
    fn eval_cells(&self, grid: Grid, cells: std::ops::Range<usize>, out: &mut [[f32; 3]]) {
        let angles: Vec<CellAngles> = cells
            .map(|f| cell_angles(grid, f, CellAngleRule::Centre))
            .collect();
        self.0.eval_batch(&angles, out);
    }
}

fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let f: Vec<&str> = s
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let t = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (t(11) + t(12)) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let has = |k: &str| args.iter().any(|a| a == k);
    let tol: f64 = get("--tol").and_then(|v| v.parse().ok()).unwrap_or(0.01);
    let grid = if get("--grid").as_deref() == Some("coarse") {
        Grid::COARSE
    } else {
        Grid::MERL
    };
    let variants = get("--variants").unwrap_or_else(|| "base".into());
    let t0 = std::time::Instant::now();
    let refs = ReferenceSources::load_default().unwrap();
    let names: Vec<String> = refs.names().iter().map(|s| s.to_string()).collect();
    let tables: Vec<(String, BrdfTable)> = names
        .iter()
        .map(|n| {
            let net = refs.nbrdf().get(n).unwrap();
            let opts = TabulateOptions {
                horizon_tolerance: tol,
            };
            let t = if has("--centre-tab") {
                tabulate(&Centred(net), grid, opts)
            } else {
                tabulate(net, grid, opts)
            };
            (n.clone(), t)
        })
        .collect();
    eprintln!(
        "tabulated {} tables in {:.2} s (tol {tol}, centre-tab {})",
        tables.len(),
        t0.elapsed().as_secs_f64(),
        has("--centre-tab")
    );
    for v in variants.split(',') {
        let mut params = TrainParams {
            serrano_projections: Some(
                brdf_core::data::data_dir()
                    .unwrap()
                    .join("serrano2016/serrano2016_projections_Lab_L.csv"),
            ),
            evaluate: has("--eval"),
            ..Default::default()
        };
        let mut tabs = tables.clone();
        for opt in v.split('+') {
            apply_variant(opt, grid, &mut params, &mut tabs);
        }
        let t1 = std::time::Instant::now();
        let c0 = cpu_seconds();
        let mut last = String::new();
        let set = train_bases(&tabs, &params, &mut |p| {
            let tag = match &p {
                softpca::train::TrainProgress::Fitting { kind, stage } => {
                    format!("{kind} {:?}", std::mem::discriminant(stage))
                }
                other => format!("{:?}", std::mem::discriminant(other)),
            };
            if tag != last && has("--trace") {
                eprintln!("{:>8.3} s  {p:?}", t1.elapsed().as_secs_f64());
                last = tag;
            }
        })
        .unwrap();
        let a = set.report.serrano.clone().unwrap();
        let f = |x: &[f64; 5]| {
            x.iter()
                .map(|v| format!("{v:.4}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        println!(
            "variant {v:<24} pcL corr {} (unrotated {}) | Y corr {} | Y slope {} | fit {:.2} s wall, {:.2} s cpu",
            f(&a.pcl_correlation),
            a.pcl_correlation_unrotated
                .map(|u| f(&u))
                .unwrap_or_default(),
            f(&a.y_correlation),
            f(&a.y_slope),
            set.report.fit_seconds,
            cpu_seconds() - c0
        );
        if has("--outliers") {
            print_outliers(&set, &params, &names);
        }
        if has("--rot") {
            print_rotation(&set, &params, &names, &tabs);
        }
        if has("--eval") {
            println!("{}", set.report.to_text());
        }
        if let Some(out) = get("--save") {
            set.save(std::path::Path::new(&out)).unwrap();
        }
    }
}

/// Apply one `+`-separated part of a variant to the training parameters or the tables.
fn apply_variant(
    opt: &str,
    grid: Grid,
    params: &mut TrainParams,
    tabs: &mut [(String, BrdfTable)],
) {
    match opt {
        "base" => {}
        "f64" => params.gram = GramPrecision::F64,
        "lower" => params.median = MedianRule::Lower,
        "upper" => params.median = MedianRule::Upper,
        "centre-cos" => params.cos_angles = CellAngleRule::Centre,
        r if r.starts_with("span") => params.pc5_alignment_span = r[4..].parse().unwrap(),
        // Cells where any material is exactly 0 are left out (a `> 0` mask).
        "pos-mask" => {
            let n = grid.cell_count();
            let bad: Vec<bool> = (0..n)
                .map(|f| {
                    tabs.iter()
                        .any(|(_, t)| t.cell_rgb(f).is_some_and(|c| c.iter().any(|x| *x <= 0.0)))
                })
                .collect();
            eprintln!(
                "  pos-mask removes {} cells",
                bad.iter().filter(|b| **b).count()
            );
            mask_cells(tabs, &bad);
        }
        // Cells where the cosine map is clipped at 0.01 (grazing) are left out.
        g if g.starts_with("graze") => {
            let lim: f64 = g.trim_start_matches("graze").parse().unwrap_or(0.01);
            let n = grid.cell_count();
            let bad: Vec<bool> = (0..n)
                .map(|f| cosine_map(grid, f, CellAngleRule::LowerCorner) <= lim)
                .collect();
            eprintln!(
                "  graze{lim} removes {} cells",
                bad.iter().filter(|b| **b).count()
            );
            mask_cells(tabs, &bad);
        }
        other => panic!("unknown variant {other}"),
    }
}

/// Mark the cells `bad` invalid in every table.
fn mask_cells(tabs: &mut [(String, BrdfTable)], bad: &[bool]) {
    for (_, t) in tabs.iter_mut() {
        for (f, b) in bad.iter().enumerate() {
            if *b {
                t.set_cell(f, None);
            }
        }
    }
}

/// Largest PC4/PC5 deviations after a least-squares line through Serrano vs ours (Y space).
fn print_outliers(set: &softpca::models::ModelSet, params: &TrainParams, names: &[String]) {
    let reference = softpca_basis::serrano_coords::SerranoReference::load(
        params.serrano_projections.as_ref().unwrap(),
        names,
    )
    .unwrap();
    for k in [3usize, 4] {
        let pairs: Vec<(String, f64, f64)> = set
            .report
            .coords_full
            .iter()
            .filter_map(|(n, c)| {
                reference
                    .pcl(n)
                    .map(|p| (n.clone(), c.y()[k], softpca_basis::lab::y_from_l_star(p[k])))
            })
            .collect();
        let mut dev: Vec<(String, f64, f64, f64)> = pairs
            .iter()
            .map(|(n, a, b)| (n.clone(), *a, *b, b - a))
            .collect();
        dev.sort_by(|x, y| y.3.abs().total_cmp(&x.3.abs()));
        println!("  PC{} largest |Y_serrano − Y_ours|:", k + 1);
        for d in dev.iter().take(8) {
            println!(
                "    {:<26} ours {:>8.4} serrano {:>8.4} diff {:>8.4}",
                d.0, d.1, d.2, d.3
            );
        }
    }
}

/// Does Serrano's PC5 live in the span of our PC5..PC10 (near-degenerate eigenvalues)?
fn print_rotation(
    set: &softpca::models::ModelSet,
    params: &TrainParams,
    names: &[String],
    tabs: &[(String, BrdfTable)],
) {
    let reference = softpca_basis::serrano_coords::SerranoReference::load(
        params.serrano_projections.as_ref().unwrap(),
        names,
    )
    .unwrap();
    let ev = set.full.meta().eigenvalues.clone();
    println!("  eigenvalues 4..8: {:?}", &ev[3..8]);
    let mut ys: Vec<(Vec<f64>, [f64; 5])> = Vec::new();
    for (n, t) in tabs {
        if let Some(p) = reference.pcl(n) {
            let c = set.full.project_k(t, 10).unwrap();
            let y: Vec<f64> = c
                .iter()
                .map(|rgb| softpca_basis::lab::y_of_rgb(*rgb))
                .collect();
            ys.push((y, p.map(softpca_basis::lab::y_from_l_star)));
        }
    }
    for target in [3usize, 4] {
        for upto in [target + 1, target + 2, target + 3, 10] {
            // Least squares of Serrano's Y_target on our Y_0..Y_{upto-1}.
            let n = ys.len();
            let a = nalgebra::DMatrix::from_fn(n, upto, |i, j| ys[i].0[j]);
            let b = nalgebra::DVector::from_fn(n, |i, _| ys[i].1[target]);
            let sol = a.clone().svd(true, true).solve(&b, 1e-12).unwrap();
            let fit = &a * &sol;
            let fv: Vec<f64> = fit.iter().cloned().collect();
            let bv: Vec<f64> = b.iter().cloned().collect();
            println!(
                "  Serrano Y{} ~ our Y1..Y{upto}: corr {:.4}  coeffs {:?}",
                target + 1,
                softpca_basis::serrano_coords::pearson(&fv, &bv),
                sol.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>()
            );
        }
    }
}
