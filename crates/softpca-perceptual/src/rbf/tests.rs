//! Tests of the RBF networks, their training and selection.

use super::*;
use linfa::prelude::*;
use ndarray::Array2;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256Plus;

fn toy(n: usize) -> (Array2<f64>, Array2<f64>) {
    let mut rng = Xoshiro256Plus::seed_from_u64(7);
    use rand::Rng;
    let x: Array2<f64> = Array2::from_shape_fn((n, 3), |_| rng.gen_range(-1.0..1.0));
    let y = Array2::from_shape_fn((n, 2), |(i, o)| {
        let r = x.row(i);
        if o == 0 {
            (r[0] * 2.0).sin() + 0.5 * r[1]
        } else {
            r[2] * r[2]
        }
    });
    (x, y)
}

#[test]
fn beta_convention_matches_serrano_file() {
    assert!((beta_from_sigma(10.0) - 0.005).abs() < 1e-15);
}

#[test]
fn fit_learns_smooth_function_and_generalises() {
    let (x, y) = toy(300);
    let p = RbfParams::new(60, 0.3).ridge(1e-8).check().unwrap();
    let net = p.fit(&DatasetBase::new(x.clone(), y.clone())).unwrap();
    let s = evaluate(&net, x.view(), y.view());
    assert!(s.mean_rmse < 0.05, "{s:?}");
    let cv = k_fold(&p, x.view(), y.view(), 5, 1).unwrap();
    assert!(cv.mean_rmse < 0.08, "{cv:?}");
    assert!(cv.correlation.iter().all(|c| *c > 0.95), "{cv:?}");
}

#[test]
fn gradient_matches_finite_differences() {
    let (x, y) = toy(100);
    let net = RbfParams::new(10, 0.5)
        .check()
        .unwrap()
        .fit(&DatasetBase::new(x, y))
        .unwrap();
    let x0 = [0.1, -0.3, 0.4];
    let mut g = [0.0; 3];
    net.gradient_scalar(&x0, &mut g);
    for d in 0..3 {
        let h = 1e-6;
        let mut a = x0;
        let mut b = x0;
        a[d] += h;
        b[d] -= h;
        let fd = (net.predict_scalar(&a) - net.predict_scalar(&b)) / (2.0 * h);
        assert!(
            (fd - g[d]).abs() < 1e-5 * (1.0 + fd.abs()),
            "{d}: {fd} vs {}",
            g[d]
        );
    }
}

#[test]
fn far_points_stay_finite() {
    let net = RbfNetwork::from_parts(1, 1, vec![0.0, 1.0], vec![50.0, 50.0], vec![0.5, 1.0, 2.0])
        .unwrap();
    // exp(−50·100²) underflows for every centre; the soft-max form still gives the nearest one.
    assert!((net.predict_scalar(&[100.0]) - 2.5).abs() < 1e-12);
    assert!((net.predict_scalar(&[-100.0]) - 1.5).abs() < 1e-12);
}

#[test]
fn bad_parameters_and_shapes_are_typed_errors() {
    assert!(RbfParams::new(0, 1.0).check().is_err());
    assert!(RbfParams::new(3, -1.0).check().is_err());
    assert!(RbfParams::new(3, 1.0).ridge(f64::NAN).check().is_err());
    assert!(RbfNetwork::from_parts(2, 1, vec![0.0; 3], vec![1.0], vec![0.0, 0.0]).is_err());
    let (x, y) = toy(5);
    let p = RbfParams::new(6, 1.0).check().unwrap();
    assert!(matches!(
        p.fit(&DatasetBase::new(x, y)),
        Err(RbfError::NotEnoughSamples(_))
    ));
}

#[test]
fn selection_prefers_reasonable_width() {
    let (x, y) = toy(200);
    let grid = SelectionGrid {
        centres: vec![5, 25],
        sigmas: vec![0.02, 0.4],
        ridges: vec![1e-6],
        repetitions: 4,
        validation_fraction: 0.1,
        seed: 3,
    };
    let sel = select(&grid, x.view(), y.view()).unwrap();
    assert_eq!(sel.points.len(), 4);
    let b = sel.best();
    assert_eq!((b.n_centres, b.sigma), (25, 0.4), "{sel:?}");
}
