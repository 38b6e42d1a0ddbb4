//! Unit tests of the frontier (training needs the `train` feature).
use super::*;
use linfa::prelude::*;
use ndarray::{Array1, Array2};
use rand::{Rng, SeedableRng};

/// A ball of "diffuse" points inside a shell of "specular" ones, 10 % diffuse.
fn data(n: usize, seed: u64) -> (Vec<[f64; 5]>, Vec<f64>) {
    let mut rng = rand_xoshiro::Xoshiro256Plus::seed_from_u64(seed);
    let x: Vec<[f64; 5]> = (0..n)
        .map(|_| std::array::from_fn(|_| rng.gen_range(-1.0..1.0)))
        .collect();
    let spec = x
        .iter()
        .map(|p| {
            let r2: f64 = p.iter().map(|v| v * v).sum();
            if r2 < 0.45 { 0.1 } else { 1.0 + r2 }
        })
        .collect();
    (x, spec)
}

#[test]
fn learns_an_imbalanced_frontier() {
    let (x, s) = data(400, 1);
    let diffuse = s.iter().filter(|v| **v < 0.4).count();
    assert!(diffuse > 10 && diffuse < 100, "{diffuse}");
    let p = FrontierParams::default().kernel_eps(0.5).c(10.0);
    let cv = cross_validate(&x, &s, p.check_ref().unwrap(), 10, 3).unwrap();
    assert!(cv.accuracy > 0.9, "{cv:?}");
    assert!(cv.balanced_accuracy > 0.85, "{cv:?}");
    let f = Frontier::fit(&x, &s, &p).unwrap();
    assert!(!f.is_specular(&[0.0; 5]));
    assert!(f.is_specular(&[0.9, 0.9, 0.0, 0.0, 0.0]));
    assert_eq!(f.verdict(&[0.0; 5]), Verdict::Diffuse);
}

#[test]
fn serde_round_trip_keeps_decisions() {
    let (x, s) = data(200, 2);
    let f = Frontier::fit(&x, &s, &FrontierParams::default()).unwrap();
    let json = serde_json::to_string(&f).unwrap();
    let back: Frontier = serde_json::from_str(&json).unwrap();
    assert_eq!(back, f);
    let (xt, _) = data(50, 9);
    for p in &xt {
        assert_eq!(back.decision(p), f.decision(p));
    }
}

#[test]
fn one_class_and_bad_params_are_errors() {
    let (x, _) = data(20, 3);
    let all_spec = vec![1.0; 20];
    assert!(matches!(
        Frontier::fit(&x, &all_spec, &FrontierParams::default()),
        Err(FrontierError::OneClass {
            specular: 20,
            points: 20
        })
    ));
    let bad = FrontierParams::default().kernel_eps(0.0);
    assert!(matches!(
        Frontier::fit(&x, &[0.0; 20], &bad),
        Err(FrontierError::KernelEps(0.0))
    ));
    let e = Frontier::fit(&x[..3], &[0.0; 4], &FrontierParams::default()).unwrap_err();
    assert!(matches!(
        e,
        FrontierError::LengthMismatch {
            points: 3,
            specularities: 4
        }
    ));
    assert_eq!(
        e.to_string(),
        "frontier input: 3 points but 4 specularities"
    );
    let mut nan = x.clone();
    nan[2][1] = f64::NAN;
    assert!(matches!(
        Frontier::fit(&nan, &[0.0; 20], &FrontierParams::default()),
        Err(FrontierError::NonFinite)
    ));
    let p = FrontierParams::default().check().unwrap();
    assert!(matches!(
        cross_validate(&x, &[0.0; 20], &p, 21, 0),
        Err(FrontierError::Folds { folds: 21, .. })
    ));
    assert!(matches!(
        select(
            &x,
            &[0.0; 20],
            &FrontierParams::default(),
            &[],
            &[1.0],
            2,
            0
        ),
        Err(FrontierError::EmptyGrid)
    ));
}

#[test]
fn params_are_checked_then_fitted_linfa_style() {
    let e = FrontierParams::default().c(-1.0).check().unwrap_err();
    assert_eq!(e.to_string(), "frontier parameter: C must be > 0, got -1");
    assert!(matches!(
        FrontierParams::default().threshold(f64::NAN).check_ref(),
        Err(FrontierError::Threshold(t)) if t.is_nan()
    ));
    let p = FrontierParams::default().kernel_eps(0.5).balanced(false);
    let v = p.check_ref().unwrap();
    assert_eq!((v.kernel_eps, v.c, v.balanced), (0.5, 10.0, false));
    assert_eq!(p.values(), v);
    // Serialised as the plain fields (the model files' format).
    assert_eq!(
        serde_json::to_string(&p).unwrap(),
        r#"{"kernel_eps":0.5,"c":10.0,"balanced":false,"threshold":0.4}"#
    );
    // The trait path and the slice path train the same SVM.
    let (x, s) = data(150, 4);
    let ds = DatasetBase::new(
        Array2::from_shape_fn((x.len(), 5), |(i, k)| x[i][k]),
        Array1::from(s.clone()),
    );
    let a = v.fit(&ds).unwrap();
    let b = Frontier::fit(&x, &s, &p).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.params(), &p);
    let wide = DatasetBase::new(Array2::zeros((4, 3)), Array1::zeros(4));
    assert!(matches!(v.fit(&wide), Err(FrontierError::Linfa(_))));
}

/// Our evaluation of the stored SVM is linfa-svm's, bit for bit, and the serialised form is
/// linfa-svm's (an `SvmModel` written out reads back as linfa's `Svm`).
#[test]
fn the_stored_svm_decides_exactly_as_linfa_svm() {
    let (x, spec) = data(300, 11);
    let y: Vec<bool> = spec.iter().map(|s| *s >= 0.4).collect();
    let records = Array2::from_shape_fn((x.len(), 5), |(i, k)| x[i][k]);
    let svm = linfa_svm::Svm::<f64, bool>::params()
        .gaussian_kernel(0.1)
        .pos_neg_weights(10.0, 40.0)
        .fit(&DatasetBase::new(records, Array1::from(y)))
        .unwrap();
    let ours = SvmModel::from_linfa(&svm).unwrap();
    assert_eq!(ours.support_vectors(), svm.nsupport());
    assert!(ours.support_vectors() > 5);
    let (probe, _) = data(2_000, 12);
    for p in &probe {
        let theirs = svm.weighted_sum(&ndarray::ArrayView1::from(&p[..])) - svm.rho;
        assert_eq!(ours.decision(p).to_bits(), theirs.to_bits(), "{p:?}");
    }
    let json = serde_json::to_value(&ours).unwrap();
    let back: linfa_svm::Svm<f64, bool> = serde_json::from_value(json).unwrap();
    assert_eq!(back, svm);
}
