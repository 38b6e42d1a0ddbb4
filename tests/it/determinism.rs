//! Same input, same output: an edit — its outcome and every byte of its table — is a
//! deterministic function of the table, the models and the options, whatever the number of
//! threads and however rayon schedules the work; so is training.
//!
//! In one process the same edit runs 21 times in rayon pools of 1, 2 and 4 threads; in separate
//! processes this binary runs its own ignored `determinism::child_edit_digest` under
//! `RAYON_NUM_THREADS` = 1, 2 and 4. Training on the coarse grid runs in pools of 1 and 3 threads
//! and compares every array of the two model sets.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::{data_dir, edit_models, reference_table};
use brdf_core::{merl::Grid, table::BrdfTable};
use softpca::Attribute;
use softpca::EditSession;
use softpca::setup::Models;
use std::sync::Arc;

const GRID: Grid = Grid::COARSE;
const CHILD_ENV: &str = "SOFTPCA_DETERMINISM_CHILD";

fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= *b as u64;
        *h = h.wrapping_mul(0x0100_0000_01b3);
    }
}

/// Digest of two edits on fresh sessions (beige fabric glossy 0.7, a switching edit; chrome
/// metallic 0.2): the outcomes (timings zeroed) and every byte of the edited tables.
fn edit_digest(m: &Models, tables: &[Arc<BrdfTable>; 2]) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for (t, (a, v)) in tables
        .iter()
        .zip([(Attribute::Glossy, 0.7), (Attribute::Metallic, 0.2)])
    {
        let mut s = EditSession::new(m.edit.clone(), t.clone(), Default::default()).unwrap();
        let mut out = s.edit(a, v).unwrap();
        out.elapsed_ms = 0.0;
        fnv(&mut h, serde_json::to_string(&out).unwrap().as_bytes());
        let (edited, fix) = s.table();
        for v in edited.values() {
            fnv(&mut h, &v.to_bits().to_le_bytes());
        }
        fnv(&mut h, &fix.scale.to_bits().to_le_bytes());
    }
    h
}

fn edit_tables() -> [Arc<BrdfTable>; 2] {
    [table("beige-fabric"), table("chrome")]
}

#[test]
fn the_same_edit_gives_the_same_bytes_at_every_thread_count() {
    let Some(m) = models() else { return };
    let tables = edit_tables();
    let mut digests = Vec::new();
    for threads in [1, 2, 4] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        for _ in 0..7 {
            digests.push((threads, pool.install(|| edit_digest(m, &tables))));
        }
    }
    let first = digests[0].1;
    for (threads, d) in &digests {
        assert_eq!(
            *d, first,
            "{threads} threads: digest {d:016x} vs {first:016x}"
        );
    }
}

/// Run by [`edits_agree_across_processes_and_thread_counts`] in a child process: prints the
/// digest. Ignored in normal runs (it asserts nothing by itself).
#[test]
#[ignore = "child process of edits_agree_across_processes_and_thread_counts"]
fn child_edit_digest() {
    if std::env::var_os(CHILD_ENV).is_none() {
        return;
    }
    let m = models().expect("models in the child");
    println!("DIGEST {:016x}", edit_digest(m, &edit_tables()));
}

#[test]
fn edits_agree_across_processes_and_thread_counts() {
    if models().is_none() {
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let mut seen = Vec::new();
    for threads in ["1", "2", "4"] {
        let out = std::process::Command::new(&exe)
            .args([
                "--exact",
                "determinism::child_edit_digest",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD_ENV, "1")
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "child failed: {stdout}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let digest = stdout
            .lines()
            .find_map(|l| l.split("DIGEST ").nth(1))
            .and_then(|d| d.split_whitespace().next())
            .unwrap_or_else(|| panic!("no digest in the child's output: {stdout}"))
            .to_string();
        seen.push((threads, digest));
    }
    for (threads, d) in &seen {
        assert_eq!(d, &seen[0].1, "RAYON_NUM_THREADS={threads}");
    }
    // And the processes agree with this one.
    let here = format!("{:016x}", edit_digest(models().unwrap(), &edit_tables()));
    assert_eq!(here, seen[0].1);
}

/// Every numeric array of a trained model set (bases, networks, SVMs, hulls), through the model
/// file's own encoding with the training report's timings left out.
fn model_digest(set: &softpca::models::ModelSet) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for basis in [&set.full, &set.soft] {
        for k in 0..basis.components() {
            for v in basis.pc(k) {
                fnv(&mut h, &v.to_bits().to_le_bytes());
            }
        }
        for e in &basis.meta().eigenvalues {
            fnv(&mut h, &e.to_bits().to_le_bytes());
        }
        for r in 0..basis.row_count() {
            let (c, mean, median) = basis.row_mapping(r);
            for v in [c, mean, median] {
                fnv(&mut h, &v.to_bits().to_le_bytes());
            }
        }
    }
    let p = set.perceptual.as_ref().expect("perceptual models");
    let mut v = serde_json::to_value(p).unwrap();
    scrub_timings(&mut v);
    fnv(&mut h, v.to_string().as_bytes());
    h
}

/// Remove every wall-time field (`…seconds`, `…_ms`, `…_us`) from a JSON tree.
fn scrub_timings(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            m.retain(|k, _| !(k.ends_with("seconds") || k.ends_with("_ms") || k.ends_with("_us")));
            m.values_mut().for_each(scrub_timings);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(scrub_timings),
        _ => {}
    }
}

#[test]
fn training_gives_the_same_models_at_every_thread_count() {
    let Some(data) = data_dir() else { return };
    let source = softpca::setup::editor_source(&data, GRID);
    let params = softpca::setup::editor_train_params(&data);
    let mut digests = Vec::new();
    for threads in [1, 3] {
        let dir = tempfile::tempdir().unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (set, _, hit) = pool.install(|| {
            softpca::train::train_cached(&source, &params, Some(dir.path()), &mut |_| {}).unwrap()
        });
        assert!(!hit, "a fresh cache folder cannot hit");
        digests.push((threads, model_digest(&set)));
    }
    assert_eq!(digests[0].1, digests[1].1, "{digests:?}");
}

fn models() -> Option<&'static Models> {
    edit_models(GRID)
}

fn table(name: &str) -> Arc<BrdfTable> {
    reference_table(name, GRID)
}
