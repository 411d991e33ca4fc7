//! The `caldera` command line: parses arguments (clap) and hands each subcommand to `cli/`.
//! Exit codes: 0 success, 1 user error (bad input, failed check), 2 bad command line.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("caldera: {e:#}");
            ExitCode::from(1)
        }
    }
}
