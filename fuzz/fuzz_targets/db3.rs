//! Arbitrary bytes as a rosbag2 `.db3` file (SQLite storage) ->
//! `rmp_reduce::reduce::reduce_log` with the shipped humanoid URDF, MCAP
//! output into a temporary directory. Any `Err` is fine (not SQLite, not a
//! bag, no joint states, ...); a panic, abort, hang or huge allocation is a
//! bug, and so is an output left behind by a failed run. Seeded with a
//! rosbags-written `.db3` of the demo log (fuzz/seeds/db3).
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use rmp_reduce::mcap_out::McapSink;
use rmp_reduce::{reduce_log, ReduceOptions};

struct Env {
    dir: tempfile::TempDir,
    urdf: std::path::PathBuf,
}

fn env() -> &'static Env {
    static ENV: OnceLock<Env> = OnceLock::new();
    ENV.get_or_init(|| {
        let dir = tempfile::tempdir().expect("temp dir");
        let urdf = dir.path().join("humanoid.urdf");
        std::fs::write(&urdf, rmp_core::model::HUMANOID_URDF).expect("write URDF");
        Env { dir, urdf }
    })
}

fuzz_target!(|data: &[u8]| {
    let env = env();
    let log = env.dir.path().join("in.db3");
    let out = env.dir.path().join("out.rmp.mcap");
    std::fs::write(&log, data).expect("write log");
    let _ = std::fs::remove_file(&out);
    let mut opts = ReduceOptions::new(&log);
    opts.model = Some(env.urdf.clone());
    let result = reduce_log(&opts, || McapSink::create(&out), &mut |_, _| {}, &mut |_| {});
    if result.is_err() {
        assert!(!out.exists(), "a failed reduce left {}", out.display());
    }
});
