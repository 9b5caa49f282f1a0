//! `rmp-cli`: Reaction Mass Pendulum reduction from the command line.
//!
//! Subcommands: `inspect` (a model and its RMP at the zero pose), `reduce`
//! (a ROS 2 MCAP log to an RMP trajectory), `plot` (a picture of one),
//! `simulate` (the demo log).
//! Errors are printed once, here, on one line; exit codes are listed in
//! `cli::EXIT_CODES` and in `--help`. The work is done by `rmp-core` and
//! `rmp-reduce`; this crate parses arguments, shows progress and prints.

mod cli;
mod exit;
mod inspect;
mod plot;
mod reduce;
mod simulate;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // clap prints usage errors itself and exits with 2 (0 for --help/--version).
    let cli = cli::Cli::parse();
    let result = match &cli.command {
        cli::Command::Inspect(args) => inspect::run(args),
        cli::Command::Reduce(args) => reduce::run(args),
        cli::Command::Plot(args) => plot::run(args),
        cli::Command::Simulate(args) => simulate::run(args),
    };
    match result {
        Ok(status) => ExitCode::from(status.code()),
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(exit::ERROR)
        }
    }
}
