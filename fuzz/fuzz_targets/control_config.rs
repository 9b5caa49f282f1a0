//! Arbitrary bytes as a stepping configuration's TOML ->
//! `rmp_control::config::StepConfig::from_toml`; if it validates, a step
//! planner built from it and the TOML written back and read again (the same
//! configuration). The same bytes as the torque balance settings' TOML ->
//! `TorqueBalanceSettings::from_toml`, written back and read again (the same
//! text: NaN settings are not equal to themselves). Any `Err` is fine; a
//! panic, abort, hang or huge allocation is a bug.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rmp_control::config::StepConfig;
use rmp_control::planner::StepPlanner;
use rmp_control::TorqueBalanceSettings;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(settings) = TorqueBalanceSettings::from_toml(text) {
        let written = settings.to_toml().expect("read settings write");
        let again = TorqueBalanceSettings::from_toml(&written).expect("written settings read");
        assert_eq!(again.to_toml().as_deref(), Ok(written.as_str()));
    }
    let Ok(config) = StepConfig::from_toml(text) else {
        return;
    };
    StepPlanner::new(&config).expect("a validated configuration builds a planner");
    let written = config.to_toml().expect("a validated configuration writes");
    assert_eq!(StepConfig::from_toml(&written).as_ref(), Ok(&config));
});
