//! Profiles the `softpca bench` edit set (±0.1 of glossy, metallic, bright, rough on ten materials,
//! and the large glossy/metallic moves that switch basis) and prints, per edit, the iterations,
//! objective evaluations, stop reason and the best wall time of `REPS` runs (default 5), then the
//! medians the bench reports.
//!
//! `cargo run --release -p softpca --example edit_profile -- [--cache DIR] [-v]`
use brdf_core::sources::SourceKind;
use brdf_core::{merl::Grid, table::TabulateOptions};
use softpca::Attribute;
use softpca::StopReason;
use softpca::{EditOptions, EditSession};
use softpca::{setup::ModelRequest, setup::Models};
use std::sync::Arc;

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let verbose = args.iter().any(|a| a == "-v");
    let cache = args
        .iter()
        .position(|a| a == "--cache")
        .and_then(|i| args.get(i + 1))
        .map(std::path::PathBuf::from);
    let reps: usize = std::env::var("REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5)
        .max(1);
    let data = brdf_core::data::data_dir()?;
    let ready = Models::ensure(
        &ModelRequest {
            data_dir: data.clone(),
            grid: Grid::MERL,
            cache_dir: cache,
            allow_training: false,
        },
        &mut |m| eprintln!("  {m}"),
    )?;
    let sources = brdf_core::sources::ReferenceSources::load(&data)?;
    let opts = TabulateOptions {
        horizon_tolerance: 0.01,
    };
    let materials = softpca::setup::BENCH_MATERIALS;
    let attrs = softpca::setup::BENCH_ATTRIBUTES;
    let (mut plain, mut switching) = (Vec::new(), Vec::new());
    let (mut iters, mut evals, mut gaps) = (Vec::new(), Vec::new(), Vec::new());
    let mut at_limit = 0;
    for name in materials {
        let t = Arc::new(sources.tabulate_with(SourceKind::Nbrdf, name, Grid::MERL, opts)?);
        let s = EditSession::new(ready.edit.clone(), t, EditOptions::default())?;
        let start = s.current().clone();
        let mut jobs: Vec<(Attribute, f64, bool)> = Vec::new();
        for a in attrs {
            for d in [0.1, -0.1] {
                jobs.push((a, (start.attributes[a.index()] + d).clamp(0.0, 1.0), true));
            }
        }
        for a in [Attribute::Glossy, Attribute::Metallic] {
            for target in [1.0, 0.0] {
                jobs.push((a, target, false));
            }
        }
        for (a, target, small) in jobs {
            let o = s.outcome_from(&start, &[(a, target)])?;
            let mut ms = o.elapsed_ms;
            for _ in 1..reps {
                ms = ms.min(s.outcome_from(&start, &[(a, target)])?.elapsed_ms);
            }
            let switched = !o.switches.is_empty();
            if small && !switched {
                plain.push(ms);
                iters.push(o.iterations as f64);
                evals.push(o.evaluations as f64);
                gaps.push((o.after[a.index()] - target).abs());
                at_limit += usize::from(o.stop == StopReason::MaxIters);
            } else if !small && switched {
                switching.push(ms);
            } else if !small {
                continue;
            }
            if verbose {
                println!(
                    "{name:20} {:9} {:?} {:.3} -> {:.3} (target {target:.3}) it {:3} ev {:3} {:?} bases {:?} {ms:.3} ms",
                    a.key(),
                    start.basis,
                    o.before[a.index()],
                    o.after[a.index()],
                    o.iterations,
                    o.evaluations,
                    o.stop,
                    o.basis_path,
                );
            }
        }
    }
    println!(
        "{} plain edits: median {:.3} ms, iterations median {} (max {}), evaluations median {}, {at_limit} at the iteration limit, |after - target| median {:.3}; {} switching edits: median {:.3} ms",
        plain.len(),
        median(plain),
        median(iters.clone()),
        iters.iter().copied().fold(0.0, f64::max),
        median(evals),
        median(gaps),
        switching.len(),
        median(switching)
    );
    Ok(())
}
