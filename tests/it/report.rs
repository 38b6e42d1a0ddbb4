//! `softpca report` end to end on the coarse grid's cached models: the page is well-formed HTML
//! (html5ever via `scraper` reports no parse error), every image it references exists, decodes
//! and is not blank (luminance standard deviation above a floor), every number in `report.json`
//! is a finite number (no `null`, no "n/a"), every number in the page's tables is one of
//! report.json's (to the digits shown), the page fetches nothing (no scripts, no remote URLs),
//! and the Fig. 1–2 reconstruction errors are the library's own for the same tables.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common::{data_dir, edit_models, reference_table, softpca_bin, test_cache_dir};
use brdf_core::merl::Grid;
use scraper::{Html, Selector};
use serde_json::Value;
use softpca::BasisKind;
use std::path::Path;
use std::process::Command;

/// Every number in a JSON value; panics on null or a non-number where a number is expected.
fn numbers(v: &Value, at: &str, out: &mut Vec<f64>) {
    match v {
        Value::Null => panic!("report.json has null at {at}"),
        Value::Number(n) => {
            let x = n.as_f64().unwrap();
            assert!(x.is_finite(), "report.json: non-finite {x} at {at}");
            out.push(x);
        }
        Value::String(s) => assert!(s != "n/a", "report.json: n/a at {at}"),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| numbers(x, &format!("{at}[{i}]"), out)),
        Value::Object(o) => o
            .iter()
            .for_each(|(k, x)| numbers(x, &format!("{at}.{k}"), out)),
        Value::Bool(_) => {}
    }
}

/// Standard deviation of the 8-bit luminance of an image.
fn luminance_sd(path: &Path) -> f64 {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{} does not decode: {e}", path.display()))
        .to_rgb8();
    let n = (img.width() * img.height()) as f64;
    assert!(n > 0.0, "{} is empty", path.display());
    let lum: Vec<f64> = img
        .pixels()
        .map(|p| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64)
        .collect();
    let m = lum.iter().sum::<f64>() / n;
    (lum.iter().map(|l| (l - m).powi(2)).sum::<f64>() / n).sqrt()
}

/// A table cell as a number and its decimals, when it is one (units " ms", " µs", " s", " %").
fn cell_number(text: &str) -> Option<(f64, usize, bool)> {
    let t = text.trim();
    let (t, percent) = match t.strip_suffix(" %") {
        Some(p) => (p, true),
        None => (t, false),
    };
    let t = [" ms", " µs", " s"]
        .iter()
        .find_map(|u| t.strip_suffix(u))
        .unwrap_or(t);
    let v: f64 = t.parse().ok()?;
    let decimals = t.split_once('.').map_or(0, |(_, d)| d.len());
    Some((v, decimals, percent))
}

#[test]
fn report_on_the_coarse_grid_is_a_complete_offline_page() {
    let Some(_) = data_dir() else { return };
    // Train (once, into the tests' cache) or load the coarse models before the CLI uses them.
    let ready = edit_models(Grid::COARSE).expect("coarse models");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rep");
    let cache = test_cache_dir();
    let o = Command::new(softpca_bin())
        .args(["report", "--grid", "coarse", "--size", "64"])
        .args(["--sweep-materials", "3", "--out"])
        .arg(&out)
        .arg("--cache-dir")
        .arg(&cache)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "softpca report: {}",
        String::from_utf8_lossy(&o.stderr)
    );

    // Well-formed HTML, nothing fetched from elsewhere.
    let text = std::fs::read_to_string(out.join("index.html")).unwrap();
    let doc = Html::parse_document(&text);
    assert!(
        doc.errors.is_empty(),
        "index.html has HTML parse errors: {:?}",
        doc.errors
    );
    let sel = |s: &str| Selector::parse(s).unwrap();
    assert_eq!(
        doc.select(&sel("script")).count(),
        0,
        "the page has a script"
    );
    for (tag, attr) in [("img", "src"), ("link", "href"), ("a", "href")] {
        for e in doc.select(&sel(tag)) {
            if let Some(u) = e.value().attr(attr) {
                assert!(
                    !u.contains("://") && !u.starts_with("//"),
                    "{tag} {attr}={u} fetches from elsewhere"
                );
            }
        }
    }
    let sections = doc.select(&sel("section")).count();
    assert!(sections >= 12, "only {sections} sections");

    // Every referenced image exists, decodes and is not blank.
    let imgs: Vec<String> = doc
        .select(&sel("img"))
        .map(|e| e.value().attr("src").unwrap().to_string())
        .collect();
    assert!(imgs.len() >= 30, "only {} images", imgs.len());
    for src in &imgs {
        let p = out.join(src);
        assert!(p.is_file(), "{src} is referenced but missing");
        let sd = luminance_sd(&p);
        assert!(sd > 3.0, "{src} looks blank (luminance sd {sd:.2})");
    }

    // report.json: only finite numbers; every number of the page's tables is one of them.
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let mut all = Vec::new();
    numbers(&json, "", &mut all);
    assert!(all.len() > 300, "only {} numbers", all.len());
    let mut checked = 0;
    for td in doc.select(&sel("td")) {
        let t: String = td.text().collect();
        let Some((v, d, percent)) = cell_number(&t) else {
            continue;
        };
        let half = 0.5 * 10f64.powi(-(d as i32)) + 1e-9;
        let scale = if percent { 100.0 } else { 1.0 };
        assert!(
            all.iter().any(|x| (x * scale - v).abs() <= half * 1.0001),
            "table cell {t:?} is not in report.json"
        );
        checked += 1;
    }
    assert!(checked > 100, "only {checked} numeric cells");

    // Fig. 1–2: the errors shown are the library's for the same tables.
    for name in ["white-fabric", "red-specular-plastic"] {
        let t = reference_table(name, Grid::COARSE);
        for kind in [BasisKind::Full, BasisKind::Soft] {
            let b = ready.edit.basis(kind);
            let e = b
                .log_rms_error(&t, &b.reconstruct(&b.project(&t).unwrap()))
                .unwrap();
            let shown = json["fig1-2"][name]["reconstruction_error"][kind.to_string()]
                .as_f64()
                .unwrap();
            assert!(
                (e - shown).abs() <= 1e-9 * e.max(1.0),
                "{name} {kind}: report {shown}, library {e}"
            );
        }
    }
    // Fig. 5–6: the counts split the 100 specularities at the threshold.
    let spec = json["fig4-6"]["specularities"].as_array().unwrap();
    let thr = json["fig4-6"]["threshold"].as_f64().unwrap();
    let diffuse = spec
        .iter()
        .filter(|s| s["specularity"].as_f64().unwrap() < thr)
        .count();
    assert_eq!(spec.len(), 100);
    assert_eq!(
        json["fig4-6"]["diffuse_count"].as_u64(),
        Some(diffuse as u64)
    );
}
