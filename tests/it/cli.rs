//! `softpca edit` and `softpca demo` end to end, on the coarse grid's cached models:
//! - `edit` writes a MERL file that the independent reader of `brdf.rs` (`parse_merl_bytes`: the
//!   file layout and scale factors written from the format, not brdf-core's reader) reads back;
//!   projected onto the basis the edit ended in, the table's attribute is the one requested (within
//!   0.02) and the one the command reported, its valid cells are the input's, and a relative
//!   request (`NAME=+D`) means the start value plus D;
//! - `demo` writes `summary.json` and a before/after PNG pair for each of the paper's cases
//!   (Fig. 10–12: beige fabric glossy ↑, blue fabric metallic ↑, chrome metallic ↓, violet rubber
//!   sharpness ↑, delrin bright ↓), each moving its attribute toward its target.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::brdf::{merl_scale, parse_merl_bytes};
use crate::common::{edit_models, softpca_bin, test_cache_dir};
use brdf_core::{merl::Grid, table::BrdfTable};
use serde_json::Value;
use softpca::Attribute;
use softpca::BasisKind;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    let out = Command::new(softpca_bin())
        .args(args)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "softpca {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The table in `path`, read by the independent reader (raw doubles × the MERL scale factors,
/// negative = invalid), as a brdf-core table for projection.
fn read_independently(path: &Path) -> BrdfTable {
    let (dims, raw) = parse_merl_bytes(&std::fs::read(path).unwrap());
    let n = dims[0] * dims[1] * dims[2];
    let grid = Grid::new(dims[0], dims[1], dims[2]).unwrap();
    let values: Vec<f32> = (0..3 * n)
        .map(|i| {
            let v = raw[i];
            if v < 0.0 {
                -1.0
            } else {
                (v * merl_scale(i / n)) as f32
            }
        })
        .collect();
    BrdfTable::from_channel_major(grid, values).unwrap()
}

/// `attr` of `table` as the models of `basis` read it: project, then the basis' network.
fn reprojected(table: &BrdfTable, basis: BasisKind, attr: Attribute) -> f64 {
    let m = edit_models(Grid::COARSE).expect("models");
    let c = m.edit.basis(basis).project(table).unwrap();
    let x = c.pcl().map(|l| l / 100.0);
    m.edit.predict(basis, &x)[attr.index()]
}

fn basis_of(v: &Value) -> BasisKind {
    match v.as_str().unwrap().to_ascii_lowercase().as_str() {
        "full" => BasisKind::Full,
        "soft" => BasisKind::Soft,
        other => panic!("basis {other}"),
    }
}

/// `softpca tabulate` of the reference material `name` on the coarse grid, into `dir`.
fn tabulated_coarse(dir: &Path, name: &str) -> PathBuf {
    let path = dir.join(format!("{name}.binary"));
    run(&[
        "tabulate",
        "--material",
        name,
        "--grid",
        "coarse",
        "-o",
        path.to_str().unwrap(),
    ]);
    path
}

#[test]
fn edit_writes_a_file_that_reads_back_at_the_requested_attribute() {
    // The coarse models in the tests' cache (trained once per cache); the CLI loads the same entry.
    if edit_models(Grid::COARSE).is_none() {
        return;
    }
    let cache = test_cache_dir();
    let dir = tempfile::tempdir().unwrap();
    let input = tabulated_coarse(dir.path(), "violet-rubber");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let before = read_independently(&input);
    // Absolute and relative requests, one attribute each; neither leaves the full basis.
    for (request, attr) in [
        ("refsharp=+0.1", Attribute::ReflectionSharpness),
        ("glossy=0.5", Attribute::Glossy),
    ] {
        let output = dir.path().join("edited.binary");
        let o = run(&[
            "edit",
            &s(&input),
            "--set",
            request,
            "-o",
            &s(&output),
            "--json",
            "--cache-dir",
            &s(&cache),
        ]);
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        let outcome = &v["outcome"];
        let start = outcome["before"][attr.index()].as_f64().unwrap();
        let reported = outcome["after"][attr.index()].as_f64().unwrap();
        let requested = outcome["targets"][0][1].as_f64().unwrap();
        if let Some(d) = request.split("=+").nth(1) {
            let d: f64 = d.parse().unwrap();
            assert!(
                (requested - (start + d)).abs() < 1e-9,
                "{request}: {requested} vs {start} + {d}"
            );
        }
        assert!(
            outcome["switches"].as_array().unwrap().is_empty(),
            "{request}: switched (the displayed value would carry an offset)"
        );
        let basis = basis_of(&outcome["state"]["basis"]);
        let edited = read_independently(&output);
        assert_eq!(edited.grid(), Grid::COARSE);
        for f in 0..Grid::COARSE.cell_count() {
            assert_eq!(
                edited.cell_rgb(f).is_some(),
                before.cell_rgb(f).is_some(),
                "{request}: validity of cell {f} changed"
            );
        }
        let got = reprojected(&edited, basis, attr);
        let was = reprojected(&before, basis, attr);
        eprintln!(
            "edit {request}: {} {start:.3} → reported {reported:.3}, file re-projected {got:.3} \
             (input re-projected {was:.3}), asked {requested:.3}",
            attr.key()
        );
        assert!(
            (was - start).abs() < 0.01,
            "{request}: input reads {was:.3}, the command started at {start:.3}"
        );
        assert!(
            (got - requested).abs() <= 0.02,
            "{request}: the file reads {got:.3}, asked {requested:.3}"
        );
        assert!(
            (got - reported).abs() <= 0.01,
            "{request}: the file reads {got:.3}, the command reported {reported:.3}"
        );
    }
}

/// An edit that stops to keep the look names the option of this command that releases it: the
/// pin the user set, or the class the edit keeps by default.
#[test]
fn edit_that_stops_to_keep_the_look_names_the_option_that_goes_on() {
    if edit_models(Grid::COARSE).is_none() {
        return;
    }
    let cache = test_cache_dir();
    let dir = tempfile::tempdir().unwrap();
    let input = tabulated_coarse(dir.path(), "beige-fabric");
    let output = dir.path().join("edited.binary");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (input, output, cache) = (s(&input), s(&output), s(&cache));
    let edit = |extra: &[&str], json: bool| {
        let mut args = vec![
            "edit",
            &input,
            "--set",
            "glossy=0.95",
            "-o",
            &output,
            "--cache-dir",
            &cache,
        ];
        args.extend_from_slice(extra);
        if json {
            args.push("--json");
        }
        run(&args).stdout
    };
    for (extra, pinned) in [(&["--pin", "metallic"][..], true), (&[][..], false)] {
        let v: Value = serde_json::from_slice(&edit(extra, true)).unwrap();
        let limit = &v["outcome"]["reach"][0]["limit"];
        let text = String::from_utf8(edit(extra, false)).unwrap();
        let expected = if *limit == serde_json::json!({ "Pinned": "metallic" }) {
            Some("leave metallic out of --pin")
        } else if *limit == serde_json::json!("Class") {
            Some("--free-class")
        } else if *limit == serde_json::json!("BodyColour") {
            Some("--free-body")
        } else {
            None
        };
        eprintln!("edit glossy=0.95 {extra:?}: {limit}");
        if pinned {
            assert!(
                expected.is_some(),
                "pinned metallic did not stop it: {limit}"
            );
        }
        if let Some(flag) = expected {
            assert!(
                text.contains(&format!("to go on: {flag}")),
                "{extra:?}: {text}"
            );
        } else {
            assert!(!text.contains("to go on:"), "{extra:?}: {text}");
        }
    }
}

/// The PNG's width and height from its IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{} is a PNG", path.display());
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes(b[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn demo_writes_the_papers_cases_with_renders() {
    if edit_models(Grid::COARSE).is_none() {
        return;
    }
    let cache = test_cache_dir();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = run(&[
        "demo",
        "--out",
        out.to_str().unwrap(),
        "--grid",
        "coarse",
        "--steps",
        "3",
        "--size",
        "32",
        "--cache-dir",
        cache.to_str().unwrap(),
    ]);
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(printed.trim_end().ends_with("summary.json"), "{printed}");
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["grid"], "30×30×60");
    assert_eq!(v["trained_now"], false, "the cached models were used");
    let cases = v["cases"].as_array().unwrap();
    let want = [
        ("beige-fabric", Attribute::Glossy, "Fig. 11"),
        ("blue-fabric", Attribute::Metallic, "Fig. 12"),
        ("chrome", Attribute::Metallic, "Fig. 10"),
        ("violet-rubber", Attribute::ReflectionSharpness, "Fig. 12"),
        ("delrin", Attribute::Bright, "Fig. 12"),
    ];
    assert_eq!(cases.len(), want.len());
    for (c, (material, attr, fig)) in cases.iter().zip(want) {
        assert_eq!(c["material"], material);
        let a: Attribute = serde_json::from_value(c["attribute"].clone()).unwrap();
        assert_eq!(a, attr, "{material}");
        assert!(c["paper"].as_str().unwrap().starts_with(fig), "{material}");
        let (v0, v1, t) = (
            c["value_before"].as_f64().unwrap(),
            c["value_after"].as_f64().unwrap(),
            c["target"].as_f64().unwrap(),
        );
        assert!(
            (v1 - t).abs() < (v0 - t).abs() - 0.05,
            "{material}: {v0:.3} → {v1:.3}, target {t:.3}"
        );
        assert_eq!(c["steps"].as_array().unwrap().len(), 3, "{material}");
        let before = Path::new(c["before_png"].as_str().unwrap()).to_path_buf();
        let after = Path::new(c["after_png"].as_str().unwrap()).to_path_buf();
        assert!(before.starts_with(&out) && after.starts_with(&out));
        assert_eq!(png_size(&before), (32, 32));
        assert_eq!(png_size(&after), (32, 32));
        assert_ne!(
            std::fs::read(&before).unwrap(),
            std::fs::read(&after).unwrap(),
            "{material}: the edit shows in the render"
        );
        eprintln!(
            "demo {material} {}: {v0:.3} → {v1:.3} (target {t:.3}), {} → {}",
            attr.key(),
            c["start"]["basis"],
            c["final_basis"]
        );
    }
}

#[test]
fn export_rgl_then_import_and_lookup_pairs_agree() {
    // A coarse reference table → RGL (RGB) → the evaluator through `lookup --pairs` and back to a
    // MERL table through `import`: both read the file as Mitsuba 3 does, so they agree, and both
    // stay close to the table (the format is lossy only between its nodes).
    let dir = tempfile::tempdir().unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let table = dir.path().join("beige.binary");
    let bsdf = dir.path().join("beige.bsdf");
    let back = dir.path().join("back.binary");
    let scene = dir.path().join("scene.xml");
    run(&[
        "tabulate",
        "--material",
        "beige-fabric",
        "--grid",
        "coarse",
        "-o",
        &s(&table),
    ]);
    run(&[
        "export",
        &s(&table),
        "--rgl",
        "--colour",
        "rgb",
        "--sample-res",
        "24",
        "-o",
        &s(&bsdf),
        "--mitsuba-scene",
        &s(&scene),
    ]);
    let xml = std::fs::read_to_string(&scene).unwrap();
    assert!(
        xml.contains("type=\"measured\"") && xml.contains("beige.bsdf"),
        "{xml}"
    );
    run(&["import", &s(&bsdf), "--grid", "coarse", "-o", &s(&back)]);
    let original = read_independently(&table);
    let imported = read_independently(&back);
    assert_eq!(original.valid_count(), imported.valid_count());
    // Direction pairs at the cells' own angles (θ < 70°): import and --pairs give the same values.
    let g = original.grid();
    let mut pairs = String::new();
    let mut cells = Vec::new();
    for flat in (0..g.cell_count()).step_by(97) {
        let (wi, wo) = brdf_core::coords::dirs_from_angles(g.cell_angles(g.cell(flat)));
        if wi.z > 0.35 && wo.z > 0.35 {
            pairs += &format!("{} {} {} {} {} {}\n", wi.x, wi.y, wi.z, wo.x, wo.y, wo.z);
            cells.push(flat);
        }
    }
    let pairs_file = dir.path().join("pairs.txt");
    std::fs::write(&pairs_file, pairs).unwrap();
    let out = run(&["lookup", &s(&bsdf), "--pairs", &s(&pairs_file)]);
    let text = String::from_utf8(out.stdout).unwrap();
    let mut rel = Vec::new();
    for (line, &flat) in text.lines().zip(&cells) {
        let v: Vec<f32> = line
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        let im = imported.cell_rgb(flat).unwrap();
        let or = original.cell_rgb(flat).unwrap();
        for c in 0..3 {
            assert!(
                (v[c] - im[c]).abs() <= 1e-5 * im[c].max(1e-3),
                "{v:?} vs {im:?}"
            );
        }
        rel.push(((im[1] - or[1]) / or[1]).abs());
    }
    assert_eq!(text.lines().count(), cells.len());
    rel.sort_by(f32::total_cmp);
    let median = rel[rel.len() / 2];
    assert!(median < 0.03, "median relative error {median}");
}

#[test]
fn import_of_a_malformed_file_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.bsdf");
    std::fs::write(&bad, b"tensor_file\0\x01\x00\x05\x00\x00\x00").unwrap();
    let out = Command::new(softpca_bin())
        .args(["import", bad.to_str().unwrap(), "-o"])
        .arg(dir.path().join("x.binary"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("broken.bsdf") && err.contains("field table truncated"),
        "{err}"
    );
    assert!(!dir.path().join("x.binary").exists());
}
