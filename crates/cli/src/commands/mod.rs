//! One module per subcommand; each exposes `Args` (clap) and `run(args) -> anyhow::Result<()>`.

pub mod attributes;
pub mod bench;
pub mod common;
pub mod demo;
pub mod edit;
pub mod export;
pub mod import;
pub mod info;
pub mod inspect;
pub mod lookup;
pub mod materials;
pub mod render;
pub mod report;
pub mod tabulate;
pub mod train;
