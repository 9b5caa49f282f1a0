//! Arbitrary bytes as a rosbag2 bag directory's `metadata.yaml` ->
//! `rmp_reduce::input::log::LogInput::open` and `topics`. Any `Err` is fine (not
//! YAML, not rosbag2's, compressed, a listed file missing or outside the
//! directory); a panic, abort, hang or huge allocation (an alias bomb) is a
//! bug. Seeded with rosbags' metadata of the demo bag (fuzz/seeds/bag_metadata).
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use rmp_reduce::input::log::LogInput;

fn bag() -> &'static tempfile::TempDir {
    static BAG: OnceLock<tempfile::TempDir> = OnceLock::new();
    BAG.get_or_init(|| tempfile::tempdir().expect("temp dir"))
}

fuzz_target!(|data: &[u8]| {
    let dir = bag().path();
    std::fs::write(dir.join("metadata.yaml"), data).expect("write metadata");
    if let Ok(input) = LogInput::open(dir) {
        let _ = input.topics();
    }
});
