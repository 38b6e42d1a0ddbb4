//! Where the time of writing a MERL-grid table goes: interleaved runs of the write variants, medians.
//!
//! `cargo run --release -p brdf-core --example merl_write_cost [-- ROUNDS [DIR]]`
//!
//! - `plain_write_ms`: `std::fs::write` of bytes encoded beforehand (what numpy's `tofile` does);
//! - `encode_alloc_ms`: the former `encode_merl` alone (a fresh zeroed file-sized buffer, filled);
//! - `buffered_atomic_ms`: the former `write_merl` (encode into a fresh buffer, temp file, rename;
//!   the code of commit c48b829);
//! - `streamed_atomic_ms`: encode block by block into the temp file, rename, no fsync;
//! - `write_merl_ms`: today's `write_merl` (streamed, fsync of the file and the directory).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use brdf_core::{io, merl::Grid, table::BrdfTable};
use std::io::Write;
use std::path::Path;
use std::time::Instant;

fn ms<T>(f: impl FnOnce() -> T) -> (f64, T) {
    let t = Instant::now();
    let r = f();
    (t.elapsed().as_secs_f64() * 1e3, r)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn tmp_in(dir: &Path) -> tempfile::NamedTempFile {
    tempfile::Builder::new()
        .prefix(".softpca-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .unwrap()
}

/// The `encode_merl` of commit c48b829 (one zeroed file-sized buffer, filled in parallel).
fn old_encode(table: &BrdfTable) -> Vec<u8> {
    use rayon::prelude::*;
    const CHUNK: usize = 1 << 14;
    let grid = table.grid();
    let n = grid.cell_count();
    let mut bytes = vec![0u8; 12 + 24 * n];
    let (header, data) = bytes.split_at_mut(12);
    for (i, d) in [grid.theta_h_res, grid.theta_d_res, grid.phi_d_res]
        .iter()
        .enumerate()
    {
        header[4 * i..4 * i + 4].copy_from_slice(&(*d as i32).to_le_bytes());
    }
    for (ch, (out_ch, in_ch)) in data
        .chunks_mut(8 * n)
        .zip(table.values().chunks(n))
        .enumerate()
    {
        let scale = brdf_core::merl::CHANNEL_SCALE[ch];
        out_ch
            .par_chunks_mut(8 * CHUNK)
            .zip(in_ch.par_chunks(CHUNK))
            .for_each(|(out, inp)| {
                for (o, v) in out.chunks_exact_mut(8).zip(inp) {
                    let raw = if *v < 0.0 {
                        -1.0f64
                    } else {
                        f64::from(*v) / scale
                    };
                    o.copy_from_slice(&raw.to_le_bytes());
                }
            });
    }
    bytes
}

fn main() {
    let mut args = std::env::args().skip(1);
    let rounds: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(15);
    let dir = match args.next() {
        Some(d) => tempfile::tempdir_in(d).unwrap(),
        None => tempfile::tempdir().unwrap(),
    };
    // A horizon-masked table with varied values on the MERL grid (the writer's cost does not
    // depend on the values).
    let mut table = BrdfTable::constant(Grid::MERL, [0.1, 0.2, 0.3], Some(0.0));
    for flat in (0..Grid::MERL.cell_count()).step_by(7) {
        if table.is_valid(flat) {
            let v = (flat % 1000) as f32 * 1e-3;
            table.set_cell(flat, Some([v, 0.5 * v, 2.0 * v]));
        }
    }
    let pre = io::encode_merl(&table);
    let target = dir.path().join("t.binary");
    let names = [
        "plain_write_ms",
        "encode_alloc_ms",
        "buffered_atomic_ms",
        "streamed_atomic_ms",
        "write_merl_ms",
    ];
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for round in 0..rounds + 1 {
        let t = [
            ms(|| std::fs::write(&target, &pre).unwrap()).0,
            ms(|| drop(std::hint::black_box(old_encode(&table)))).0,
            ms(|| {
                let bytes = old_encode(&table);
                let mut tmp = tmp_in(dir.path());
                tmp.write_all(&bytes).unwrap();
                tmp.persist(&target).unwrap();
            })
            .0,
            ms(|| {
                let mut tmp = tmp_in(dir.path());
                io::encode_merl_into(&table, tmp.as_file_mut()).unwrap();
                tmp.persist(&target).unwrap();
            })
            .0,
            ms(|| io::write_merl(&target, &table).unwrap()).0,
        ];
        if round > 0 {
            // Round 0 warms the page cache and the allocator.
            for (v, t) in times.iter_mut().zip(t) {
                v.push(t);
            }
        }
    }
    assert_eq!(std::fs::read(&target).unwrap(), pre);
    let fields: Vec<String> = names
        .iter()
        .zip(times)
        .map(|(n, v)| format!("\"{n}\": {:.2}", median(v)))
        .collect();
    println!("{{\"rounds\": {rounds}, {}}}", fields.join(", "));
}
