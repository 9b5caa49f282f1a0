//! Bytes -> `rmp_reduce::input::ros_msgs::decode::<JointState>` and the in-place
//! `JointStateView` the reducer reads (CDR with its encapsulation header, as
//! rosbag2 stores it). An error is fine; a panic, or an allocation beyond
//! libFuzzer's -malloc_limit_mb (a length field trusted), is a bug. A message
//! that decodes must re-encode and decode to the same value, and the view must
//! read the same names and numbers from it.
//! Replayed in the normal suite by crates/rmp-cli/tests/hostile_inputs.rs.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rmp_reduce::input::ros_msgs;

fuzz_target!(|data: &[u8]| {
    let view = ros_msgs::JointStateView::parse(data);
    if let Ok(v) = &view {
        for name in v.names() {
            let _ = name;
        }
    }
    if let Ok(msg) = ros_msgs::decode::<ros_msgs::JointState>(data) {
        let v = view.expect("the view parses whatever decode reads");
        let names: Vec<&str> = v.names().map(|n| n.expect("decode read it as UTF-8")).collect();
        assert_eq!(names, msg.name.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(v.lens(), [msg.position.len(), msg.velocity.len(), msg.effort.len()]);
        assert!((0..msg.position.len()).all(|k| v.position(k).to_bits() == msg.position[k].to_bits()));
        let bytes = ros_msgs::encode(&msg).expect("a decoded message re-encodes");
        let back = ros_msgs::decode::<ros_msgs::JointState>(&bytes).expect("a re-encoded message decodes");
        // NaN != NaN: compare the encodings, not the values
        assert_eq!(ros_msgs::encode(&back).expect("re-encode"), bytes, "CDR round trip changed the message");
    }
});
