//! Arbitrary text as an OpenSim motion table -> `MotionTable::parse`, then,
//! if it parses, its rows as the shipped humanoid's joint samples and as
//! force plates. Any `Err` is fine (no `endheader`, a ragged row, an unknown
//! coordinate, ...); a panic, abort, hang or huge allocation is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rmp_core::Model;
use rmp_reduce::input::grf::ForcePlates;
use rmp_reduce::input::motion::{joint_samples, ModelCoordinates, MotionInputs, MotionTable};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(table) = MotionTable::parse(text, "fuzz.mot") else {
        return;
    };
    let model = Model::humanoid();
    let coords = ModelCoordinates::of(&model, None);
    for speeds in [None, Some(&table)] {
        let inputs = MotionInputs {
            motion: &table,
            speeds,
            angles: None,
        };
        let _ = joint_samples(inputs, &coords, &mut |_| {});
    }
    if let Ok(plates) = ForcePlates::from_table(&table) {
        let (t0, t1) = plates.span();
        for t in [t0, 0.5 * (t0 + t1), t1] {
            if let Some(w) = plates.at(t) {
                let _ = w.center_of_pressure(&rmp_core::nalgebra::Vector3::y(), 0.0);
            }
        }
    }
});
