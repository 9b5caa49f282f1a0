//! The body shared by the fuzz targets that reduce a whole log file: the bytes
//! written as a log named `file_name` in a temporary directory, reduced by
//! `rmp_reduce::reduce_log` with the shipped humanoid URDF into an MCAP file
//! beside it. Any `Err` is fine; a panic, abort, hang or huge allocation is a
//! bug, and so is an output left behind by a failed run.

use std::sync::OnceLock;

use rmp_reduce::output::mcap::McapSink;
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

/// Reduces `data` as the log `file_name` (its extension picks nothing: the
/// reducer tells MCAP from SQLite by the bytes).
pub fn reduce_file(file_name: &str, data: &[u8]) {
    let env = env();
    let log = env.dir.path().join(file_name);
    let out = env.dir.path().join("out.rmp.mcap");
    std::fs::write(&log, data).expect("write log");
    let _ = std::fs::remove_file(&out);
    let mut opts = ReduceOptions::new(&log);
    opts.model = Some(env.urdf.clone());
    let result = reduce_log(&opts, || McapSink::create(&out), &mut |_, _| {}, &mut |_| {});
    if result.is_err() {
        assert!(!out.exists(), "a failed reduce left {}", out.display());
    }
}
