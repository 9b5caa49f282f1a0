//! `rmp-cli`: Reaction Mass Pendulum reduction from the command line.
//!
//! Subcommands: `inspect` (a model and its RMP at the zero pose), `reduce`
//! (a ROS 2 MCAP log to an RMP trajectory), `simulate` (the demo log).
//! Errors are printed once, here, on one line; exit codes are listed in
//! [`cli::EXIT_CODES`].

mod cli;
mod diff;
mod exit;
mod inspect;
mod interp;
mod mcap_in;
mod ros_msgs;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // clap prints usage errors itself and exits with 2 (0 for --help/--version).
    let cli = cli::Cli::parse();
    let result = match &cli.command {
        cli::Command::Inspect(args) => inspect::run(args),
        cli::Command::Reduce(_args) => anyhow::Result::Err(anyhow::anyhow!("reduce: not yet")),
        cli::Command::Simulate(_args) => anyhow::Result::Err(anyhow::anyhow!("simulate: not yet")),
    };
    match result {
        Ok(status) => ExitCode::from(status.code()),
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(exit::ERROR)
        }
    }
}
