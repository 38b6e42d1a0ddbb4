//! `softpca` — tabulate, inspect, render (and, with later subcommands, train and edit) measured
//! BRDFs in MERL format.
//!
//! `main` only parses arguments, sets up logging and dispatches: each subcommand lives in
//! `commands/<name>.rs` and exposes `Args` (clap) and `run(args) -> anyhow::Result<()>`.
//! Adding a subcommand: one `pub mod` line in `commands/mod.rs`, one variant in [`Command`], one
//! arm in [`dispatch`].

mod commands;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Soft-PCA appearance editing of measured BRDFs (MERL format).
#[derive(Parser, Debug)]
#[command(
    name = "softpca",
    version,
    about,
    long_about = "softpca works on tabulated isotropic BRDFs in MERL .binary format (90×90×180 \
                  Rusinkiewicz grid, values in 1/sr after MERL's colour scales).\n\n\
                  Reference data (the 100 MERL materials as neural BRDFs and analytic fits) is \
                  read from $SOFTPCA_DATA, else ../shared/data next to the repository.\n\n\
                  Logs: -v (info), -vv (debug), or RUST_LOG=softpca=debug."
)]
struct Cli {
    /// More log output on stderr (-v info, -vv debug, -vvv trace); RUST_LOG overrides.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
enum Command {
    /// List the 100 reference material names.
    Materials(commands::materials::Args),
    /// Tabulate reference materials into MERL .binary files.
    Tabulate(commands::tabulate::Args),
    /// Show a MERL file's dims, valid cells, channel statistics and albedo.
    Info(commands::info::Args),
    /// Look up the BRDF value of one direction pair, as the reference MERL reader does.
    Lookup(commands::lookup::Args),
    /// Render a sphere lit by directional lights (or path traced under an HDR environment) to PNG
    /// (and EXR).
    Render(commands::render::Args),
    /// Evaluate the 14 attribute networks at a point (pcL) of a basis.
    Attributes(commands::attributes::Args),
    /// Train the full and soft PCA bases (cached; reused when the inputs are unchanged).
    Train(commands::train::Args),
    /// Specularity, pcL in both bases and reconstruction errors of a MERL file.
    Inspect(commands::inspect::Args),
    /// Export a MERL table as an RGL measured material (.bsdf) for Mitsuba 3 and pbrt-v4.
    Export(commands::export::Args),
    /// Import an RGL measured material (.bsdf) as a MERL table.
    Import(commands::import::Args),
    /// Edit a material's perceptual attributes (e.g. --set glossy=0.8) and write the new table.
    Edit(commands::edit::Args),
    /// Run the paper's editing examples: trains the models on first use, writes renders + JSON.
    Demo(commands::demo::Args),
    /// Time the pipeline's steps (medians; --json for one object).
    Bench(commands::bench::Args),
    /// Write the paper's figures and tables from our models as an offline HTML page (+ PNG, JSON).
    Report(commands::report::Args),
}

fn dispatch(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Materials(a) => commands::materials::run(a),
        Command::Tabulate(a) => commands::tabulate::run(a),
        Command::Info(a) => commands::info::run(a),
        Command::Lookup(a) => commands::lookup::run(a),
        Command::Render(a) => commands::render::run(a),
        Command::Attributes(a) => commands::attributes::run(a),
        Command::Train(a) => commands::train::run(a),
        Command::Inspect(a) => commands::inspect::run(a),
        Command::Edit(a) => commands::edit::run(a),
        Command::Export(a) => commands::export::run(a),
        Command::Import(a) => commands::import::run(a),
        Command::Demo(a) => commands::demo::run(a),
        Command::Bench(a) => commands::bench::run(a),
        Command::Report(a) => commands::report::run(a),
    }
}

fn init_logging(verbose: u8) {
    use tracing_subscriber::EnvFilter;
    let default = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .try_init();
}

/// Whether an error is a closed stdout (e.g. `softpca materials | head -1`): not a failure.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    init_logging(cli.verbose);
    std::panic::set_hook(Box::new(|info| {
        eprintln!("error: internal error (a bug in softpca, please report it): {info}");
    }));
    let result = std::panic::catch_unwind(|| dispatch(cli.command));
    match result {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            let mut msg = format!("error: {e}");
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !msg.contains(&c) {
                    msg.push_str(": ");
                    msg.push_str(&c);
                }
            }
            eprintln!("{msg}");
            ExitCode::from(1)
        }
        Err(_) => ExitCode::from(1),
    }
}
