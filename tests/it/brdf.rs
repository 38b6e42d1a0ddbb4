//! brdf-core and the CLI commands `materials`, `tabulate`, `info`, `lookup`, `render`, end to end,
//! checked against independent re-implementations (file layout, reference-reader index math,
//! an f64 forward pass of the neural nets written from the data README).

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use brdf_core::bxdf::Bxdf;
use brdf_core::glam::DVec3;
use brdf_core::{merl::Grid, table::BrdfTable};
use serde_json::Value;
use std::f64::consts::{FRAC_PI_2, PI};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

// ---------------------------------------------------------------------------------------------
// Helpers

fn softpca(args: &[&str]) -> Output {
    Command::new(softpca_bin()).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

use crate::common::{data_dir, softpca_bin};

fn lcg(s: &mut u64) -> f64 {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*s >> 11) as f64 / (1u64 << 53) as f64
}

/// Parse a MERL file's bytes independently of brdf-core: (dims, raw stored doubles).
pub(crate) fn parse_merl_bytes(bytes: &[u8]) -> ([usize; 3], Vec<f64>) {
    let d = |i: usize| i32::from_le_bytes(bytes[4 * i..4 * i + 4].try_into().unwrap()) as usize;
    let dims = [d(0), d(1), d(2)];
    let n = dims[0] * dims[1] * dims[2];
    assert_eq!(bytes.len(), 12 + 24 * n);
    let vals = bytes[12..]
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect();
    (dims, vals)
}

const SCALE: [f64; 3] = [1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0];

/// MERL's scale factor of channel `c` (stored double × scale = BRDF value in 1/sr).
pub(crate) fn merl_scale(c: usize) -> f64 {
    SCALE[c]
}

/// An f64 forward pass of one NBRDF net, straight from the JSON and the README formula.
struct RefNet {
    w: [Vec<Vec<f64>>; 3],
    b: [Vec<f64>; 3],
}

impl RefNet {
    fn load(dir: &Path, name: &str) -> RefNet {
        let text = std::fs::read_to_string(dir.join("merl-nbrdf/merl_nbrdf.json")).unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        let m = &v["materials"][name];
        let mat = |k: &str| -> Vec<Vec<f64>> {
            m[k].as_array()
                .unwrap()
                .iter()
                .map(|r| {
                    r.as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_f64().unwrap())
                        .collect()
                })
                .collect()
        };
        let vec = |k: &str| -> Vec<f64> {
            m[k].as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        RefNet {
            w: [mat("W1"), mat("W2"), mat("W3")],
            b: [vec("b1"), vec("b2"), vec("b3")],
        }
    }

    fn eval(&self, th: f64, td: f64, pd: f64) -> [f64; 3] {
        let mut a = vec![
            th.sin(),
            0.0,
            th.cos(),
            td.sin() * pd.cos(),
            td.sin() * pd.sin(),
            td.cos(),
        ];
        for layer in 0..3 {
            let w = &self.w[layer];
            let b = &self.b[layer];
            let mut out = b.clone();
            for (i, ai) in a.iter().enumerate() {
                for (j, o) in out.iter_mut().enumerate() {
                    *o += ai * w[i][j];
                }
            }
            if layer < 2 {
                out.iter_mut().for_each(|x| *x = x.max(0.0));
            }
            a = out;
        }
        [0, 1, 2].map(|c| (a[c].exp() - 1.0).max(0.0))
    }
}

/// Canonical directions of lower-corner cell angles, by explicit rotation matrices.
fn canonical_z(th: f64, td: f64, pd: f64) -> (f64, f64) {
    let d = [td.sin() * pd.cos(), td.sin() * pd.sin(), td.cos()];
    // wi = R_y(θh)·d
    let wi = [
        th.cos() * d[0] + th.sin() * d[2],
        d[1],
        -th.sin() * d[0] + th.cos() * d[2],
    ];
    let h = [th.sin(), 0.0, th.cos()];
    let dot = wi[0] * h[0] + wi[1] * h[1] + wi[2] * h[2];
    let wo_z = 2.0 * dot * h[2] - wi[2];
    (wi[2], wo_z)
}

/// Check a tabulated file against the f64 net at `samples` random cells (plus cell 0).
fn check_against_net(bytes: &[u8], net: &RefNet, samples: usize, seed: u64) {
    let (dims, raw) = parse_merl_bytes(bytes);
    let n = dims[0] * dims[1] * dims[2];
    let mut s = seed;
    let mut checked_valid = 0;
    let mut checked_invalid = 0;
    for k in 0..samples {
        let flat = if k == 0 {
            0
        } else {
            (lcg(&mut s) * n as f64) as usize % n
        };
        let (i, j, p) = (
            flat / (dims[1] * dims[2]),
            (flat / dims[2]) % dims[1],
            flat % dims[2],
        );
        let th = (i as f64 / dims[0] as f64).powi(2) * FRAC_PI_2;
        let td = j as f64 / dims[1] as f64 * FRAC_PI_2;
        let pd = p as f64 / dims[2] as f64 * PI;
        let (zi, zo) = canonical_z(th, td, pd);
        if zi.abs() < 1e-9 || zo.abs() < 1e-9 {
            continue; // exactly on the horizon: either answer is right
        }
        let stored = [raw[flat], raw[n + flat], raw[2 * n + flat]];
        if zi < 0.0 || zo < 0.0 {
            assert_eq!(
                stored, [-1.0; 3],
                "cell {flat} below the horizon must be -1"
            );
            checked_invalid += 1;
            continue;
        }
        let want = net.eval(th, td, pd);
        for c in 0..3 {
            let got = stored[c] * SCALE[c];
            let tol = 2e-5 * (want[c] + 1.0);
            assert!(
                (got - want[c]).abs() <= tol,
                "cell {flat} ({i},{j},{p}) channel {c}: file {got} vs f64 net {}",
                want[c]
            );
        }
        checked_valid += 1;
    }
    assert!(checked_valid > samples / 2, "{checked_valid}");
    assert!(
        checked_invalid > 0,
        "some sampled cells should be below the horizon"
    );
}

// ---------------------------------------------------------------------------------------------
// CLI end to end

#[test]
fn materials_lists_100_names() {
    if data_dir().is_none() {
        return;
    }
    let o = softpca(&["materials"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let names: Vec<&str> = text.lines().collect();
    assert_eq!(names.len(), 100);
    assert!(names.contains(&"blue-acrylic") && names.contains(&"yellow-plastic"));
    let mut sorted = names.clone();
    sorted.sort();
    assert_eq!(names, sorted);
}

#[test]
fn tabulate_blue_acrylic_coarse_matches_independent_net() {
    let Some(data) = data_dir() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ba-coarse.binary");
    let o = softpca(&[
        "tabulate",
        "--material",
        "blue-acrylic",
        "--grid",
        "coarse",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(bytes.len(), 12 + 24 * 30 * 30 * 60);
    assert_eq!(&bytes[..12], &[30, 0, 0, 0, 30, 0, 0, 0, 60, 0, 0, 0]);
    let net = RefNet::load(&data, "blue-acrylic");
    check_against_net(&bytes, &net, 600, 1);
}

#[test]
fn tabulate_blue_acrylic_full_grid_is_a_merl_file_matching_the_net() {
    let Some(data) = data_dir() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("blue-acrylic.binary");
    let o = softpca(&[
        "tabulate",
        "--material",
        "blue-acrylic",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(bytes.len(), 34_992_012);
    assert_eq!(&bytes[..12], &[90, 0, 0, 0, 90, 0, 0, 0, 180, 0, 0, 0]);
    let net = RefNet::load(&data, "blue-acrylic");
    check_against_net(&bytes, &net, 400, 2);

    // info on it: dims, valid cells, albedo of a dark blue material.
    let o = softpca(&["info", out.to_str().unwrap(), "--json", "--strata", "64"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["dims"], serde_json::json!([90, 90, 180]));
    let (_, raw) = parse_merl_bytes(&bytes);
    let valid = raw[..1_458_000].iter().filter(|x| **x >= 0.0).count();
    assert_eq!(v["valid_cells"].as_u64().unwrap() as usize, valid);
    let albedo: Vec<f64> = v["albedo_normal_incidence"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        albedo[2] > albedo[0] && albedo[2] > albedo[1],
        "blue: {albedo:?}"
    );
    assert!(albedo.iter().all(|a| *a > 0.0 && *a < 1.0), "{albedo:?}");
    let max_r = raw[..1_458_000].iter().cloned().fold(f64::MIN, f64::max) * SCALE[0];
    let got = v["channels"]["red"]["max"].as_f64().unwrap();
    assert!((got - max_r).abs() <= 1e-5 * max_r, "{got} vs {max_r}");

    // lookup: the specular direction at 30°.
    let o = softpca(&[
        "lookup",
        out.to_str().unwrap(),
        "--wi",
        "0.5,0,0.8660254",
        "--wo",
        "-0.5,0,0.8660254",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["cell"]["theta_h_idx"], 0);
    assert_eq!(v["cell"]["theta_d_idx"], 30);
    let flat = v["cell"]["flat_index"].as_u64().unwrap() as usize;
    let want = raw[1_458_000 + flat] * SCALE[1];
    let got = v["rgb"][1].as_f64().unwrap();
    assert!((got - want).abs() <= 1e-6 * want, "{got} vs {want}");

    // render: a PNG and an EXR; refuses to overwrite its input.
    let png = dir.path().join("ba.png");
    let exr = dir.path().join("ba.exr");
    let o = softpca(&[
        "render",
        out.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--exr",
        exr.to_str().unwrap(),
        "--size",
        "64",
        "--light",
        "30,45",
        "--fill",
        "60,200,0.3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let png_bytes = std::fs::read(&png).unwrap();
    assert_eq!(&png_bytes[1..4], b"PNG");
    let exr_bytes = std::fs::read(&exr).unwrap();
    assert_eq!(&exr_bytes[..4], &[0x76, 0x2f, 0x31, 0x01], "EXR magic");
    let o = softpca(&["render", out.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(
        std::fs::read(&out).unwrap().len(),
        34_992_012,
        "input untouched"
    );
}

#[test]
fn tabulate_all_analytic_coarse_and_unknown_material() {
    if data_dir().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("all");
    let o = softpca(&[
        "tabulate",
        "--all",
        "--source",
        "sgd",
        "--grid",
        "coarse",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let files: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
    assert_eq!(files.len(), 100);
    let t = brdf_core::io::read_merl(out.join("white-fabric.binary")).unwrap();
    assert_eq!(t.grid(), Grid::COARSE);
    let o = softpca(&["tabulate", "--material", "blue-acrylc", "-o", "x.binary"]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.starts_with("error:") && e.contains("blue-acrylic"), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
}

/// Every bad input gives exit code 1 and one clear `error:` line naming the file, never a panic.
#[test]
fn bad_input_matrix_exits_1_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let write = |name: &str, dims: [i32; 3], vals: &[f64]| -> PathBuf {
        let mut b = Vec::new();
        dims.iter()
            .for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
        vals.iter()
            .for_each(|x| b.extend_from_slice(&x.to_le_bytes()));
        let p = d.join(name);
        std::fs::write(&p, b).unwrap();
        p
    };
    let empty = d.join("empty.binary");
    std::fs::write(&empty, b"").unwrap();
    let mut nan = vec![0.5f64; 24];
    nan[7] = f64::NAN;
    let cases: Vec<(PathBuf, &str)> = vec![
        (empty, "empty"),
        (
            write("trunc.binary", [90, 90, 180], &[0.1; 1000]),
            "truncated",
        ),
        (write("dims.binary", [90, -90, 180], &[]), "dims"),
        (
            write("huge.binary", [100_000, 100_000, 100_000], &[0.0; 4]),
            "cells",
        ),
        (write("long.binary", [2, 2, 2], &[0.0; 30]), "size mismatch"),
        (write("nan.binary", [2, 2, 2], &nan), "not finite"),
        (d.to_path_buf(), "directory"),
        (d.join("missing.binary"), "No such file"),
    ];
    let png = d.join("o.png");
    for (path, what) in &cases {
        let p = path.to_str().unwrap();
        for args in [
            vec!["info", p],
            vec!["lookup", p, "--wi", "0,0,1", "--wo", "0.1,0,1"],
            vec!["render", p, "-o", png.to_str().unwrap(), "--size", "16"],
        ] {
            let o = softpca(&args);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
            assert!(e.starts_with("error: "), "{args:?}: {e}");
            assert_eq!(e.trim_end().lines().count(), 1, "{args:?}: {e}");
            assert!(e.contains(p), "names the file: {e}");
            assert!(
                e.to_lowercase().contains(&what.to_lowercase()),
                "{what}: {e}"
            );
            assert!(
                !e.contains("panicked") && !e.contains("internal error"),
                "{e}"
            );
        }
    }
    assert!(!png.exists(), "nothing written on bad input");
    // Usage errors exit 2; bad values for otherwise valid commands exit 1 or 2, never 101.
    for args in [
        vec!["info"],
        vec!["nonsense"],
        vec!["lookup", "x.binary", "--wi", "1,2", "--wo", "0,0,1"],
        vec!["lookup", "x.binary", "--wi", "nan,0,1", "--wo", "0,0,1"],
        vec!["render", "x.binary", "-o", "y.png", "--size", "0"],
        vec!["render", "x.binary", "-o", "y.png", "--light", "400,0"],
        vec!["tabulate", "-o", "x.binary"],
        vec!["tabulate", "--material", "a", "--all", "-o", "x.binary"],
    ] {
        let o = softpca(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
    }
    let ok = write("ok.binary", [2, 2, 2], &[0.5; 24]);
    let o = softpca(&[
        "lookup",
        ok.to_str().unwrap(),
        "--wi",
        "0,0,0",
        "--wo",
        "0,0,1",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let o = softpca(&[
        "lookup",
        ok.to_str().unwrap(),
        "--wi",
        "0,0,1",
        "--wo",
        "0,0,-1",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).starts_with("error: "));
}

// ---------------------------------------------------------------------------------------------
// Library: lookup against the reference reader's formulas, reciprocity

/// The reference reader (BRDFRead.cpp), re-implemented with explicit rotation matrices:
/// returns continuous bin coordinates (θh, θd, φd) before flooring and clamping.
fn reference_coords(wi: [f64; 3], wo: [f64; 3], dims: [usize; 3]) -> [f64; 3] {
    let norm = |v: [f64; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / l, v[1] / l, v[2] / l]
    };
    let (wi, wo) = (norm(wi), norm(wo));
    let h = norm([wi[0] + wo[0], wi[1] + wo[1], wi[2] + wo[2]]);
    let theta_h = h[2].clamp(-1.0, 1.0).acos();
    let phi_h = h[1].atan2(h[0]);
    // Rotate wi by −φh about z, then by −θh about y.
    let (s, c) = (-phi_h).sin_cos();
    let t = [c * wi[0] - s * wi[1], s * wi[0] + c * wi[1], wi[2]];
    let (s, c) = (-theta_h).sin_cos();
    let d = [c * t[0] + s * t[2], t[1], -s * t[0] + c * t[2]];
    let theta_d = d[2].clamp(-1.0, 1.0).acos();
    let mut phi_d = d[1].atan2(d[0]);
    if phi_d < 0.0 {
        phi_d += PI;
    }
    let th = if theta_h <= 0.0 {
        0.0
    } else {
        (theta_h / FRAC_PI_2 * dims[0] as f64 * dims[0] as f64).sqrt()
    };
    [
        th,
        theta_d / FRAC_PI_2 * dims[1] as f64,
        phi_d / PI * dims[2] as f64,
    ]
}

fn clamp_bin(x: f64, n: usize) -> usize {
    (x.max(0.0) as usize).min(n - 1)
}

fn near_boundary(x: f64, n: usize) -> bool {
    let f = x - x.floor();
    (x > 0.0 && x < n as f64) && !(1e-7..=1.0 - 1e-7).contains(&f)
}

fn random_dir(s: &mut u64) -> [f64; 3] {
    let t = lcg(s) * FRAC_PI_2;
    let p = lcg(s) * 2.0 * PI;
    [t.sin() * p.cos(), t.sin() * p.sin(), t.cos()]
}

#[test]
fn lookup_matches_reference_reader_at_random_pairs() {
    // A table whose every cell holds a distinct value, written and read back through the file.
    let dims = [90usize, 90, 180];
    let g = Grid::MERL;
    let n = g.cell_count();
    let values: Vec<f32> = (0..3 * n)
        .map(|i| (i % 1_000_003) as f32 * 1e-3 + 0.5)
        .collect();
    let table = BrdfTable::from_channel_major(g, values).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("distinct.binary");
    brdf_core::io::write_merl(&path, &table).unwrap();
    let (fdims, raw) = parse_merl_bytes(&std::fs::read(&path).unwrap());
    assert_eq!(fdims, dims);
    let t = brdf_core::io::read_merl(&path).unwrap();
    let mut s = 99u64;
    let (mut checked, mut ties) = (0, 0);
    for _ in 0..20_000 {
        let (wi, wo) = (random_dir(&mut s), random_dir(&mut s));
        let x = reference_coords(wi, wo, dims);
        if (0..3).any(|a| near_boundary(x[a], dims[a])) {
            ties += 1;
            continue;
        }
        let cell = [0, 1, 2].map(|a| clamp_bin(x[a], dims[a]));
        let flat = cell[2] + cell[1] * 180 + cell[0] * 180 * 90;
        let want = [0, 1, 2].map(|c| raw[c * n + flat] * SCALE[c]);
        let l = t
            .lookup(DVec3::from_array(wi), DVec3::from_array(wo))
            .unwrap();
        assert_eq!(l.flat_index, flat, "{wi:?} {wo:?}");
        let got = l.rgb.unwrap();
        for c in 0..3 {
            assert!(
                (got[c] as f64 - want[c]).abs() <= 1e-6 * want[c],
                "{got:?} {want:?}"
            );
        }
        let e = t.eval(DVec3::from_array(wo), DVec3::from_array(wi));
        assert_eq!(e, got);
        checked += 1;
    }
    assert!(checked >= 10_000 && ties < 100, "{checked} {ties}");
}

#[test]
fn lookup_is_reciprocal() {
    let g = Grid::MERL;
    let mut s = 7u64;
    let (mut same, mut ties) = (0, 0);
    for _ in 0..20_000 {
        let (wi, wo) = (random_dir(&mut s), random_dir(&mut s));
        let x = reference_coords(wi, wo, [90, 90, 180]);
        let t = BrdfTable::invalid(g);
        let a = t
            .lookup(DVec3::from_array(wi), DVec3::from_array(wo))
            .unwrap();
        let b = t
            .lookup(DVec3::from_array(wo), DVec3::from_array(wi))
            .unwrap();
        if a.cell == b.cell {
            same += 1;
        } else {
            // Only exact-boundary ties may differ: φd lands on 0/π, or a bin edge.
            let phi_edge = x[2] < 1e-6 || x[2] > 180.0 - 1e-6 || near_boundary(x[2], 180);
            assert!(phi_edge, "{wi:?} {wo:?}: {:?} vs {:?}", a.cell, b.cell);
            assert_eq!(a.cell.theta_h_idx, b.cell.theta_h_idx);
            assert_eq!(a.cell.theta_d_idx, b.cell.theta_d_idx);
            ties += 1;
        }
    }
    assert!(same > 19_900, "{same} same, {ties} ties");
}
