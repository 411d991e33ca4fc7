//! The `caldera` command line: parses arguments (clap) and hands each subcommand to `cli/`.
//! Exit codes: 0 success, 1 user error (bad input, failed check), 2 bad command line.
//! Headless commands end by SIGPIPE when their reader goes away.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    // The editor keeps Rust's default (a closed socket is an error it can handle, and it must
    // never die with an unsaved stage); the headless commands behave as Unix filters.
    if !matches!(args.command, cli::Command::Edit { .. }) {
        end_quietly_on_closed_output();
    }
    match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("caldera: {}", cli::message(&e));
            ExitCode::from(1)
        }
    }
}

/// Output cut short by its reader (`caldera run --json | head`) ends the program quietly, by
/// SIGPIPE, as it does other Unix tools: Rust ignores the signal, which makes every later print
/// panic with a backtrace instead.
#[cfg(unix)]
fn end_quietly_on_closed_output() {
    // SAFETY: called first thing in main, before any other thread exists; SIG_DFL is a valid
    // disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn end_quietly_on_closed_output() {}
