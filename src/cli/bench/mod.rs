//! `caldera bench (field | fluid | render | raster | script) [--json] [--quick]`: benchmarks that
//! print a table (or one JSON object with `rows`, units in the key names). Timing lives in
//! `timing.rs`; each target in its own file.

mod field;
mod fluid;
mod plot;
mod raster;
mod render;
mod script;
mod timing;

use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// What to measure.
    #[arg(value_enum)]
    pub target: Target,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Fewer repetitions (a smoke run; numbers are noisier).
    #[arg(long)]
    pub quick: bool,
    /// `bench field`: also draw time against error as an SVG scatter plot.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum Target {
    Field,
    Fluid,
    Render,
    Raster,
    Script,
}

pub fn run(a: BenchArgs) -> anyhow::Result<ExitCode> {
    match a.target {
        Target::Field => field::run(&a),
        Target::Fluid => fluid::run(&a),
        Target::Raster => raster::run(&a),
        Target::Script => script::run(&a),
        Target::Render => render::run(&a),
    }
}
