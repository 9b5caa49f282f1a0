//! Arbitrary bytes as an rmp output (MCAP with protobuf or JSON `/rmp/state`,
//! CSV, Parquet) -> `rmp_reduce::input::reduced::read_columns`, the reader of
//! `rmp-cli plot`, for a few columns. Any `Err` is fine (not an rmp output, a
//! schema that is no descriptor set, a message that does not decode, ...); a
//! panic, abort, hang or huge allocation is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(dir) = tempfile::tempdir() else {
        return;
    };
    let path = dir.path().join("out.rmp");
    if std::fs::write(&path, data).is_err() {
        return;
    }
    let columns = ["com_x", "semi_axis_z", "coord_r1", "flight"];
    if let Ok(read) = rmp_reduce::input::reduced::read_columns(&path, &columns) {
        assert!(read.columns.iter().all(|c| c.len() == read.stamps.len()));
    }
});
