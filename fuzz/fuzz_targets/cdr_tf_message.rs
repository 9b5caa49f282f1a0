//! Bytes -> `rmp_reduce::input::ros_msgs::decode::<TfMessage>` (CDR with its encapsulation
//! header, as rosbag2 stores it). An error is fine; a panic, or an allocation
//! beyond libFuzzer's -malloc_limit_mb (a length field trusted), is a bug.
//! A message that decodes must re-encode and decode to the same value.
//! Replayed in the normal suite by crates/rmp-cli/tests/hostile_inputs.rs.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rmp_reduce::input::ros_msgs;

fuzz_target!(|data: &[u8]| {
    if let Ok(msg) = ros_msgs::decode::<ros_msgs::TfMessage>(data) {
        let bytes = ros_msgs::encode(&msg).expect("a decoded message re-encodes");
        let back =
            ros_msgs::decode::<ros_msgs::TfMessage>(&bytes).expect("a re-encoded message decodes");
        // NaN != NaN: compare the encodings, not the values
        assert_eq!(
            ros_msgs::encode(&back).expect("re-encode"),
            bytes,
            "CDR round trip changed the message"
        );
    }
});
