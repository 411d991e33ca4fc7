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
    /// Open the stage editor (no argument: levels/default.rhai).
    Edit {
        stage: Option<PathBuf>,
        /// Start with the simulation running.
        #[arg(long)]
        run: bool,
    },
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

/// An error and its causes on one line, as `{:#}` prints them, but each cause only if the text so
/// far does not already say it: the library's errors name their cause in their own message
/// ("FILE: cannot read: CAUSE"), which the chain would repeat.
pub fn message(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
    }
    text
}

/// `n` and the noun, plural unless `n` is 1 ("1 emitter", "3 emitters"), for the summary lines.
fn counted(n: usize, noun: &str) -> String {
    if n == 1 { format!("1 {noun}") } else { format!("{n} {noun}s") }
}

/// The stage `caldera edit` opens without an argument: the README's default stage.
fn default_stage() -> PathBuf {
    let here = PathBuf::from("levels/default.rhai");
    if here.is_file() { here } else { std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("levels/default.rhai") }
}

fn edit(stage: Option<PathBuf>, run: bool) -> anyhow::Result<ExitCode> {
    let stage = stage.unwrap_or_else(default_stage);
    if !stage.is_file() {
        anyhow::bail!("{}: no such stage script", stage.display());
    }
    caldera::editor::run(Some(stage), run).map_err(anyhow::Error::msg)?;
    Ok(ExitCode::SUCCESS)
}

pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Field(a) => field::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Edit { stage, run } => edit(stage, run),
        Command::Run(a) => run::run(a),
        Command::Raster(a) => raster::run(a),
        Command::Check { stages } => stage::check(&stages),
        Command::Fmt { stages, check } => stage::fmt(&stages, check),
    }
}
