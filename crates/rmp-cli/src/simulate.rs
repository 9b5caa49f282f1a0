//! `rmp-cli simulate`: the demo log.

use anyhow::{bail, Result};

use crate::cli::SimulateArgs;
use crate::exit::Status;

/// Runs `simulate`.
pub fn run(_args: &SimulateArgs) -> Result<Status> {
    bail!("simulate: not written yet")
}
