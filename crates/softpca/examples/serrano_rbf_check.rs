//! Trains attribute networks on Serrano et al.'s own coordinates and compares with their networks
//! (validation of the RBF trainer and model selection). Needs the reference data.
#![allow(clippy::unwrap_used)]
use ndarray::Array2;
use softpca::Attribute;
use softpca_basis::serrano_data::SerranoPaths;
use softpca_perceptual::attributes::ATTRIBUTE_COUNT;
use softpca_perceptual::serrano;
use softpca_perceptual::{rbf, rbf::ParamGuard, rbf::RbfParams, rbf::SelectionGrid};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let p = SerranoPaths::new(&brdf_core::data::data_dir()?);
    let rows = serrano::load_training_matrix(&p.training_matrix())?;
    let nets = serrano::load_rbf_models(&p.rbf_models())?;
    let n = rows.len();
    let x = Array2::from_shape_fn((n, 5), |(i, k)| rows[i].x[k]);
    let y = Array2::from_shape_fn((n, ATTRIBUTE_COUNT), |(i, k)| rows[i].attributes[k]);
    // Serrano's networks in-sample.
    let mut se = [0.0; ATTRIBUTE_COUNT];
    for r in &rows {
        for a in Attribute::ALL {
            let d = nets[a.index()].predict_scalar(&r.x) - r.attributes[a.index()];
            se[a.index()] += d * d;
        }
    }
    let rm: Vec<f64> = se.iter().map(|s| (s / n as f64).sqrt()).collect();
    println!(
        "serrano nets in-sample mean RMSE {:.4}  per attr {:?}",
        rm.iter().sum::<f64>() / 14.0,
        rm.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>()
    );
    let recipe = RbfParams::new(10, 10.0).ridge(0.0).check()?;
    let cv = rbf::k_fold(&recipe, x.view(), y.view(), 10, 1)?;
    println!(
        "serrano recipe (10 c, σ10, ridge 0) 10-fold mean RMSE {:.4} split {:.4}",
        cv.mean_rmse, cv.mean_split_rmse
    );
    let t = std::time::Instant::now();
    let sel = rbf::select(&SelectionGrid::default(), x.view(), y.view())?;
    println!(
        "grid of {} in {:.1}s",
        sel.points.len(),
        t.elapsed().as_secs_f64()
    );
    let mut pts: Vec<_> = sel.points.iter().collect();
    pts.sort_by(|a, b| a.scores.mean_rmse.total_cmp(&b.scores.mean_rmse));
    for g in pts.iter().take(12) {
        println!(
            "  c {:3} σ {:5} ridge {:e}: pooled {:.4} split {:.4}",
            g.n_centres, g.sigma, g.ridge, g.scores.mean_rmse, g.scores.mean_split_rmse
        );
    }
    let b = sel.best();
    let params = RbfParams::new(b.n_centres, b.sigma)
        .ridge(b.ridge)
        .seed(5)
        .check()?;
    let cv = rbf::k_fold(&params, x.view(), y.view(), 10, 1)?;
    println!(
        "best 10-fold mean RMSE {:.4} split {:.4}",
        cv.mean_rmse, cv.mean_split_rmse
    );
    for a in Attribute::ALL {
        println!(
            "  {:10} holdout rmse {:.3} r {:.2} | 10-fold rmse {:.3} r {:.2}",
            a.key(),
            b.scores.rmse[a.index()],
            b.scores.correlation[a.index()],
            cv.rmse[a.index()],
            cv.correlation[a.index()]
        );
    }
    // Per-attribute choice: best grid point per attribute on the hold-out, then 10-fold.
    let mut tot = 0.0;
    for a in Attribute::ALL {
        let g = sel
            .points
            .iter()
            .min_by(|p, q| p.scores.rmse[a.index()].total_cmp(&q.scores.rmse[a.index()]))
            .unwrap();
        let pa = RbfParams::new(g.n_centres, g.sigma)
            .ridge(g.ridge)
            .seed(5)
            .check()?;
        let ya = y.column(a.index()).to_owned().insert_axis(ndarray::Axis(1));
        let cva = rbf::k_fold(&pa, x.view(), ya.view(), 10, 1)?;
        tot += cva.rmse[0];
        println!(
            "  {:10} per-attr best c {} σ {} ridge {:e}: holdout {:.3} 10-fold {:.3}",
            a.key(),
            g.n_centres,
            g.sigma,
            g.ridge,
            g.scores.rmse[a.index()],
            cva.rmse[0]
        );
    }
    println!("per-attribute 10-fold mean {:.4}", tot / 14.0);
    for seed in [11u64, 12, 13] {
        let grid = SelectionGrid {
            seed,
            ..SelectionGrid::default()
        };
        let sel = rbf::select(&grid, x.view(), y.view())?;
        let b = sel.best();
        println!(
            "seed {seed}: best c {} σ {} ridge {:e} pooled {:.4} split {:.4}",
            b.n_centres, b.sigma, b.ridge, b.scores.mean_rmse, b.scores.mean_split_rmse
        );
    }
    Ok(())
}
