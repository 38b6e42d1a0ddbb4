//! Writer → reader round trips, invariants of the written tables, and malformed files.

use super::tensor::{self, FieldOut};
use super::*;
use crate::bxdf::Bxdf;
use crate::merl::{CellAngles, Grid};
use crate::table::{BrdfTable, IsotropicBrdf, TabulateOptions, tabulate};
use glam::DVec3;

/// A smooth glossy test material: Lambert + a normalised Blinn-Phong lobe in θh.
struct Glossy;

impl IsotropicBrdf for Glossy {
    fn eval_angles(&self, a: CellAngles) -> [f32; 3] {
        let lobe = (a.theta_h_rad.cos().powf(40.0) * 41.0 / (8.0 * std::f64::consts::PI)) as f32;
        [0.12 + 0.3 * lobe, 0.05 + 0.3 * lobe, 0.02 + 0.3 * lobe]
    }
}

fn glossy_table() -> BrdfTable {
    let g = Grid::new(45, 45, 90).expect("grid");
    tabulate(&Glossy, g, TabulateOptions::default())
}

fn small() -> RglOptions {
    RglOptions {
        theta_i_count: 12,
        vndf_res: 32,
        sample_res: 24,
        colour: RglColour::Rgb,
        // The smooth reading, so the comparisons below measure the format, not the cell steps.
        interpolation: crate::table::Interpolation::Trilinear,
        ..RglOptions::default()
    }
}

fn dirs(n: usize, max_theta: f64, seed: u64) -> Vec<DVec3> {
    let mut rng = crate::sampling::rng::SplitMix64::new(seed);
    (0..n)
        .map(|_| {
            let [a, b] = rng.next_2d();
            let z = 1.0 - a * (1.0 - max_theta.cos());
            let r = (1.0 - z * z).max(0.0).sqrt();
            let p = std::f64::consts::TAU * b;
            DVec3::new(r * p.cos(), r * p.sin(), z)
        })
        .collect()
}

fn lum(v: [f32; 3]) -> f64 {
    spectrum::luminance(v) as f64
}

#[test]
fn bytes_round_trip_exactly() {
    for colour in [RglColour::Rgb, RglColour::Spectral] {
        let b = export_rgl(&glossy_table(), &RglOptions { colour, ..small() }, "glossy");
        let back = read_rgl_bytes(&b.to_bytes()).expect("read back");
        assert_eq!(back, b);
        assert_eq!(back.colour(), colour);
        assert!(back.jacobian() && back.description() == "glossy");
    }
}

#[test]
fn written_tables_are_non_negative_and_finite() {
    let b = export_rgl(
        &glossy_table(),
        &RglOptions {
            colour: RglColour::Spectral,
            ..small()
        },
        "g",
    );
    let ColourTable::Spectral { values, .. } = &b.colour else {
        panic!("spectral");
    };
    for v in values
        .iter()
        .chain(&b.vndf)
        .chain(&b.luminance)
        .chain(&b.ndf.values)
    {
        assert!(v.is_finite() && *v >= 0.0, "{v}");
    }
    // σ(0) = ∫ D cos θ dω = 1 by the NDF's normalisation.
    assert!(
        (b.sigma.values[0] - 1.0).abs() < 1e-3,
        "{}",
        b.sigma.values[0]
    );
}

#[test]
fn evaluator_reproduces_the_source_and_keeps_reciprocity() {
    let t = glossy_table();
    let b = export_rgl(&t, &small(), "glossy");
    let eval = b.evaluator();
    let (wis, wos) = (dirs(2000, 1.3, 1), dirs(2000, 1.3, 2));
    let mut rel = Vec::new();
    let mut recip = Vec::new();
    for (&wi, &wo) in wis.iter().zip(&wos) {
        let want = lum(t.eval_with(wo, wi, crate::table::Interpolation::Trilinear));
        let got = lum(eval.eval(wi, wo));
        rel.push((got - want).abs() / want);
        let swapped = lum(eval.eval(wo, wi));
        recip.push((got - swapped).abs() / want);
    }
    rel.sort_by(f64::total_cmp);
    recip.sort_by(f64::total_cmp);
    let median = rel[rel.len() / 2];
    let p95 = rel[rel.len() * 95 / 100];
    assert!(median < 0.01 && p95 < 0.05, "median {median}, p95 {p95}");
    let r95 = recip[recip.len() * 95 / 100];
    assert!(r95 < 0.05, "reciprocity p95 {r95}");
}

#[test]
fn lambertian_round_trips_to_its_albedo() {
    let rho = 0.6f32;
    let t = BrdfTable::constant(Grid::COARSE, [rho / std::f32::consts::PI; 3], Some(0.0));
    let b = read_rgl_bytes(&export_rgl(&t, &small(), "white").to_bytes()).expect("read");
    let back = b.to_table(Grid::COARSE);
    for theta in [0.0f64, 0.5, 1.0] {
        let wo = DVec3::new(theta.sin(), 0.0, theta.cos());
        let a = back.directional_albedo(wo, 128)[1];
        assert!((a - rho as f64).abs() < 0.02, "θ {theta}: albedo {a}");
    }
    // Cells below the horizon stay invalid.
    assert_eq!(back.valid_count(), t.valid_count());
}

#[test]
fn spectral_and_rgb_files_evaluate_alike() {
    let t = glossy_table();
    let rgb = export_rgl(&t, &small(), "g").evaluator();
    let spec = export_rgl(
        &t,
        &RglOptions {
            colour: RglColour::Spectral,
            ..small()
        },
        "g",
    )
    .evaluator();
    for (&wi, &wo) in dirs(200, 1.3, 3).iter().zip(&dirs(200, 1.3, 4)) {
        let (a, b) = (rgb.eval(wi, wo), spec.eval(wi, wo));
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 1e-4 * a[c].max(1e-3),
                "{a:?} vs {b:?}"
            );
        }
    }
}

/// A field as (name, dtype code, shape, bytes).
type RawField = (String, u8, Vec<u64>, Vec<u8>);

/// A valid small file's fields, to be broken one at a time.
fn fields_of(b: &RglBrdf) -> Vec<RawField> {
    let bytes = b.to_bytes();
    tensor::parse(&bytes)
        .expect("parse")
        .into_iter()
        .map(|f| (f.name, f.dtype, f.shape, f.data.to_vec()))
        .collect()
}

fn rebuild(fields: &[RawField]) -> Vec<u8> {
    let out: Vec<FieldOut<'_>> = fields
        .iter()
        .map(|(n, d, s, v)| FieldOut {
            name: n,
            dtype: *d,
            shape: s.clone(),
            data: v.clone(),
        })
        .collect();
    tensor::encode(&out)
}

fn set_f32(data: &mut [u8], index: usize, v: f32) {
    data[4 * index..4 * index + 4].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn malformed_fields_are_named() {
    let b = export_rgl(&glossy_table(), &small(), "g");
    let good = fields_of(&b);
    assert!(read_rgl_bytes(&rebuild(&good)).is_ok());
    let broken = |edit: &dyn Fn(&mut Vec<RawField>)| {
        let mut f = good.clone();
        edit(&mut f);
        match read_rgl_bytes(&rebuild(&f)) {
            Err(e) => e,
            Ok(_) => panic!("a malformed file was accepted"),
        }
    };
    let idx = |name: &str| good.iter().position(|f| f.0 == name).expect("field");
    let e = broken(&|f| {
        f.remove(idx("sigma"));
    });
    assert_eq!(e, RglFormatError::MissingField { field: "sigma" });
    let e = broken(&|f| f[idx("vndf")].1 = 11);
    assert!(
        matches!(
            e,
            RglFormatError::WrongDtype {
                field: "vndf",
                code: 11,
                ..
            }
        ),
        "{e}"
    );
    let e = broken(&|f| {
        let l = &mut f[idx("luminance")];
        let n = l.2[3];
        l.2 = vec![l.2[0], l.2[1], n / 2, n * 2];
    });
    assert!(
        matches!(
            e,
            RglFormatError::WrongShape {
                field: "luminance",
                ..
            }
        ),
        "{e}"
    );
    let e = broken(&|f| set_f32(&mut f[idx("vndf")].3, 7, f32::NAN));
    assert!(
        matches!(
            e,
            RglFormatError::BadValue {
                field: "vndf",
                index: 7,
                ..
            }
        ),
        "{e}"
    );
    let e = broken(&|f| set_f32(&mut f[idx("ndf")].3, 3, -1.0));
    assert!(
        matches!(
            e,
            RglFormatError::BadValue {
                field: "ndf",
                why: "negative",
                ..
            }
        ),
        "{e}"
    );
    let e = broken(&|f| set_f32(&mut f[idx("theta_i")].3, 2, 0.0));
    assert!(
        matches!(
            e,
            RglFormatError::BadNodes {
                field: "theta_i",
                ..
            }
        ),
        "{e}"
    );
    let e = broken(&|f| {
        let p = &mut f[idx("phi_i")];
        p.2 = vec![3];
        p.3 = [0.0f32, 1.0, 2.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
    });
    assert_eq!(e, RglFormatError::Anisotropic { n_phi: 3 });
    let e = broken(&|f| {
        let v = &mut f[idx("vndf")];
        let plane = (v.2[2] * v.2[3]) as usize;
        v.3[4 * plane..8 * plane].iter_mut().for_each(|b| *b = 0);
    });
    assert_eq!(
        e,
        RglFormatError::EmptySlice {
            field: "vndf",
            slice: 1
        }
    );
    let e = broken(&|f| {
        let j = &mut f[idx("jacobian")];
        j.2 = vec![2];
        j.3 = vec![1, 1];
    });
    assert!(
        matches!(
            e,
            RglFormatError::WrongShape {
                field: "jacobian",
                ..
            }
        ),
        "{e}"
    );
    let e = broken(&|f| {
        let i = idx("rgb");
        f[i].0 = "spectra".into();
    });
    assert_eq!(
        e,
        RglFormatError::MissingField {
            field: "wavelengths"
        }
    );
}

#[test]
fn read_rgl_names_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("bad.bsdf");
    std::fs::write(&p, b"tensor_file\0\x01\x00\x00\x00\x00\x00").expect("write");
    let e = read_rgl(&p).expect_err("no fields");
    let msg = e.to_string();
    assert!(
        msg.contains("bad.bsdf") && msg.contains("missing field"),
        "{msg}"
    );
    let p2 = dir.path().join("ok.bsdf");
    let b = export_rgl(&glossy_table(), &small(), "g");
    write_rgl(&p2, &b).expect("write");
    assert_eq!(read_rgl(&p2).expect("read"), b);
}
