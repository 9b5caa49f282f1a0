//! Arbitrary bytes as a rosbag2 `.db3` file (SQLite storage) ->
//! `rmp_reduce::reduce_log` with the shipped humanoid URDF, MCAP
//! output into a temporary directory. Any `Err` is fine (not SQLite, not a
//! bag, no joint states, ...); a panic, abort, hang or huge allocation is a
//! bug, and so is an output left behind by a failed run. Seeded with a
//! rosbags-written `.db3` of the demo log (fuzz/seeds/db3).
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common/reduce_file.rs"]
mod reduce_file;

fuzz_target!(|data: &[u8]| reduce_file::reduce_file("in.db3", data));
