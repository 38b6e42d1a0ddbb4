//! Timing breakdown of reconstruction (development aid).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
use brdf_core::{BrdfTable, Grid};
use std::time::Instant;
fn main() {
    let path = std::env::args().nth(1).expect("model file");
    let t0 = Instant::now();
    let set = softpca::models::ModelSet::load(std::path::Path::new(&path)).unwrap();
    println!("load {:.1} ms", t0.elapsed().as_secs_f64() * 1e3);
    let c = set.report.coords_full[60].1;
    for _ in 0..3 {
        let t = Instant::now();
        let r = set.full.reconstruct(&c);
        println!("reconstruct {:.2} ms ({} valid)", t.elapsed().as_secs_f64() * 1e3, r.valid_count());
        let t = Instant::now();
        let _p = set.full.project(&r).unwrap();
        println!("project {:.2} ms", t.elapsed().as_secs_f64() * 1e3);
    }
    let n = Grid::MERL.cell_count();
    let t = Instant::now();
    let v = vec![0.5f32; 3 * n];
    println!("alloc+fill {:.2} ms", t.elapsed().as_secs_f64() * 1e3);
    let t = Instant::now();
    let tb = BrdfTable::from_channel_major(Grid::MERL, v).unwrap();
    println!("from_channel_major {:.2} ms {}", t.elapsed().as_secs_f64() * 1e3, tb.cell_count());
}
