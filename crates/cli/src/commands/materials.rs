//! `softpca materials`: the reference material names.

use anyhow::{Context, Result};
use std::io::Write;

/// List the 100 MERL material names of the reference data, one per line (sorted).
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print a JSON array instead.
    #[arg(long)]
    pub json: bool,
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    let refs = super::common::load_sources()?;
    let names = refs.names();
    if args.json {
        return super::common::print_json(&serde_json::json!(names));
    }
    let mut out = std::io::stdout().lock();
    for n in names {
        writeln!(out, "{n}").context("cannot write to stdout")?;
    }
    Ok(())
}
