//! Arbitrary bytes as an MCAP log -> `rmp_reduce::reduce_log` with the
//! shipped humanoid URDF (`--urdf`), MCAP output into a temporary directory.
//! Any `Err` is fine (not MCAP, no joint states, ...); a panic, abort, hang or
//! huge allocation is a bug, and so is an output left behind by a failed run.
//! Replayed in the normal suite by crates/rmp-cli/tests/hostile_inputs.rs from
//! tests/fuzz-regressions/reduce/.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common/reduce_file.rs"]
mod reduce_file;

fuzz_target!(|data: &[u8]| reduce_file::reduce_file("in.mcap", data));
