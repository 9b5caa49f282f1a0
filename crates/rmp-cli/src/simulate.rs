//! `rmp-cli simulate`: writes the demo log ([`rmp_reduce::demo`]).

use anyhow::Result;
use rmp_reduce::demo::{write_demo, SimOptions};

use crate::cli::SimulateArgs;
use crate::exit::Status;

/// Runs `simulate`.
pub fn run(args: &SimulateArgs) -> Result<Status> {
    let opts = SimOptions {
        duration: args.duration,
        joint_rate: args.joint_rate,
        tf_rate: args.tf_rate,
        start_time: args.start_time,
    };
    let (n_js, n_tf) = write_demo(&args.output, &opts)?;
    let size = std::fs::metadata(&args.output).map(|m| m.len()).unwrap_or(0);
    eprintln!(
        "rmp-cli: wrote {} ({n_js} joint states at {} Hz, {n_tf} /tf at {} Hz, /robot_description; {size} bytes)",
        args.output.display(),
        opts.joint_rate,
        opts.tf_rate
    );
    Ok(Status::Ok)
}
