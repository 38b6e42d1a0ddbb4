//! What a renderer author writes to use softpca (built by CI from a path dependency):
//! `renderer-consumer IN.binary OUT.binary [ATTRIBUTE=VALUE]`, with the models trained once by
//! `softpca demo` (found in the cache; the reference data folder is not needed).

use softpca::brdf_core::bxdf::Bxdf;
use softpca::brdf_core::glam::DVec3;
use softpca::brdf_core::sampling::SamplerOptions;
use softpca::brdf_core::{io::read_merl, io::write_merl, merl::Grid};
use softpca::{Attribute, EditOptions, EditSession, setup::Models};
use std::sync::Arc;

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output, rest @ ..] = args.as_slice() else {
        return Err("usage: renderer-consumer IN.binary OUT.binary [ATTRIBUTE=VALUE]".into());
    };
    let (attribute, target) = match rest.first() {
        Some(s) => {
            let (a, v) = s.split_once('=').ok_or("expected ATTRIBUTE=VALUE")?;
            (a.parse::<Attribute>()?, v.parse::<f64>()?)
        }
        None => (Attribute::Glossy, 0.8),
    };

    // The five steps.
    let table = Arc::new(read_merl(input)?);
    let models = Models::from_cache(Grid::MERL, None)?;
    let mut session = EditSession::new(models.edit.clone(), table, EditOptions::default())?;
    let outcome = session.edit(attribute, target)?;
    write_merl(output, &session.table().0)?;

    println!(
        "{attribute}: {:.3} -> {:.3} (asked {target})",
        outcome.before[attribute], outcome.after[attribute]
    );
    // A renderer evaluates and samples the edit without a table of it.
    let brdf = session.brdf();
    let wo = DVec3::new(0.3, 0.0, 0.954).normalize();
    let wi = DVec3::new(-0.3, 0.05, 0.952).normalize();
    println!("f(wo, wi) = {:?}", brdf.eval(wo, wi));
    let sampler = brdf.sampler(&SamplerOptions::default());
    if let Some(s) = sampler.sample(wo, [0.25, 0.75]) {
        println!(
            "sampled wi = {:?}, pdf = {:.3}/sr, f = {:?}",
            s.wi_local, s.pdf, s.value_rgb
        );
    }
    Ok(())
}
