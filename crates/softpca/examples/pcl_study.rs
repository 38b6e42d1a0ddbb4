//! Study of the pipeline's agreement with Serrano's pcL on the reference nets (MERL grid).
//!
//! `cargo run --release -p softpca --example pcl_study -- [--tol 0.01] [--centre-cos]
//!  [--centre-tab] [--median midpoint|lower|upper] [--gram f32|f64] [--grid merl|coarse]`

use brdf_core::merl::CellAngles;
use brdf_core::sources::ReferenceSources;
use brdf_core::{BrdfTable, Grid, IsotropicBrdf, TabulateOptions, tabulate};
use softpca::basis::{GramPrecision, MedianRule};
use softpca::mapping::{CellAngleRule, cell_angles};
use softpca::train::{TrainParams, train_bases};

/// A net evaluated at cell centres instead of lower corners.
struct Centred<'a>(&'a brdf_core::nbrdf::Nbrdf);
impl IsotropicBrdf for Centred<'_> {
    fn eval_angles(&self, a: CellAngles) -> [f32; 3] {
        self.0.eval_angles(a)
    }
    fn eval_cells(&self, grid: Grid, cells: std::ops::Range<usize>, out: &mut [[f32; 3]]) {
        let angles: Vec<CellAngles> = cells.map(|f| cell_angles(grid, f, CellAngleRule::Centre)).collect();
        self.0.eval_batch(&angles, out);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |k: &str| args.iter().position(|a| a == k).and_then(|i| args.get(i + 1)).cloned();
    let has = |k: &str| args.iter().any(|a| a == k);
    let tol: f64 = get("--tol").and_then(|v| v.parse().ok()).unwrap_or(0.01);
    let grid = if get("--grid").as_deref() == Some("coarse") { Grid::COARSE } else { Grid::MERL };
    let mut params = TrainParams {
        serrano_projections: Some(
            brdf_core::data::data_dir().unwrap().join("serrano2016/serrano2016_projections_Lab_L.csv"),
        ),
        ..Default::default()
    };
    if has("--centre-cos") {
        params.cos_angles = CellAngleRule::Centre;
    }
    params.median = match get("--median").as_deref() {
        Some("lower") => MedianRule::Lower,
        Some("upper") => MedianRule::Upper,
        _ => MedianRule::Midpoint,
    };
    params.gram = match get("--gram").as_deref() {
        Some("f64") => GramPrecision::F64,
        _ => GramPrecision::F32Blocks,
    };
    if let Some(k) = get("--k").and_then(|v| v.parse().ok()) {
        params.components = k;
    }
    params.evaluate = !has("--no-eval");
    let t0 = std::time::Instant::now();
    let refs = ReferenceSources::load_default().unwrap();
    let names: Vec<String> = refs.names().iter().map(|s| s.to_string()).collect();
    let tables: Vec<(String, BrdfTable)> = names
        .iter()
        .map(|n| {
            let net = refs.nbrdf().get(n).unwrap();
            let opts = TabulateOptions { horizon_tolerance: tol };
            let t = if has("--centre-tab") { tabulate(&Centred(net), grid, opts) } else { tabulate(net, grid, opts) };
            (n.clone(), t)
        })
        .collect();
    eprintln!("tabulated {} tables in {:.2} s", tables.len(), t0.elapsed().as_secs_f64());
    let t1 = std::time::Instant::now();
    let mut last = String::new();
    let set = train_bases(&tables, &params, &mut |p| {
        let tag = match &p {
            softpca::train::TrainProgress::Fitting { kind, stage } => format!("{kind} {:?}", std::mem::discriminant(stage)),
            other => format!("{:?}", std::mem::discriminant(other)),
        };
        if tag != last {
            eprintln!("{:>8.3} s  {p:?}", t1.elapsed().as_secs_f64());
            last = tag;
        }
    })
    .unwrap();
    println!("{}", set.report.to_text());
    if let Some(out) = get("--save") {
        set.save(std::path::Path::new(&out)).unwrap();
    }
}
