//! `softpca import`: an RGL measured material (`.bsdf`) → a MERL table.

use super::common::{GridArg, refuse_overwrite_input};
use anyhow::{Context, Result};
use brdf_core::rgl::read_rgl;
use std::path::PathBuf;

/// Read an isotropic RGL measured material (a `.bsdf` file of the RGL database, or one written by
/// `softpca export`) and write it as a MERL .binary table, evaluated as Mitsuba 3 evaluates it at
/// each cell's lower-corner angles, so it can be inspected and edited like any MERL file:
///
///   softpca import acrylic_felt_green_rgb.bsdf -o felt.binary
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The .bsdf file.
    pub file: PathBuf,
    /// Output MERL .binary file (replaced atomically).
    #[arg(short, long, value_name = "OUT.binary")]
    pub output: PathBuf,
    /// The grid of the table written.
    #[arg(short, long, value_enum, default_value_t = GridArg::Merl)]
    pub grid: GridArg,
}

/// Run the command.
pub fn run(args: Args) -> Result<()> {
    refuse_overwrite_input(&args.file, &args.output)?;
    let brdf = read_rgl(&args.file)?;
    let table = brdf.to_table(args.grid.grid());
    brdf_core::io::write_merl(&args.output, &table).context("cannot write the table")?;
    eprintln!(
        "wrote {} from {} (\"{}\", {} θi nodes, {} valid cells)",
        args.output.display(),
        args.file.display(),
        brdf.description(),
        brdf.theta_i_rad().len(),
        table.valid_count()
    );
    Ok(())
}
