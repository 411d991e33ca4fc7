//! The subcommands, one file each. They orchestrate library calls and print; no simulation or
//! field logic lives here.

mod bench;
mod field;
mod raster;
mod run;
pub mod stage;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(
    name = "caldera",
    version,
    about = "Stage editor and SPU-style particle-fluid simulator",
    propagate_version = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Open the stage editor (no argument: the default stage).
    Edit { stage: Option<PathBuf> },
    /// Run the simulation headless.
    Run(run::RunArgs),
    /// Compute the signed distance field of a wall bitmap.
    Field(field::FieldArgs),
    /// Rasterise SVG templates or stage scripts to wall bitmaps.
    Raster(raster::RasterArgs),
    /// Load and validate stage scripts; print file:line:col errors.
    Check {
        #[arg(required = true)]
        stages: Vec<PathBuf>,
    },
    /// Rewrite stage scripts in canonical generated form.
    Fmt {
        #[arg(required = true)]
        stages: Vec<PathBuf>,
        /// Only check: exit 1 when a file is not canonical.
        #[arg(long)]
        check: bool,
    },
    /// Benchmarks that print tables (and JSON with --json).
    Bench(bench::BenchArgs),
}

fn not_built(what: &str) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`caldera {what}` is not built yet (see the open issues); nothing was done")
}

pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Field(a) => field::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Edit { .. } => not_built("edit"),
        Command::Run(a) => run::run(a),
        Command::Raster(a) => raster::run(a),
        Command::Check { stages } => stage::check(&stages),
        Command::Fmt { stages, check } => stage::fmt(&stages, check),
    }
}
