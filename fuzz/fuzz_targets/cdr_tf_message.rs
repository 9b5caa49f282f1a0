//! Bytes -> `rmp_reduce::input::ros_msgs::decode::<TfMessage>` (CDR with its encapsulation
//! header, as rosbag2 stores it) and the in-place `TfMessageView` the reduction reads.
//! An error is fine; a panic, or an allocation beyond libFuzzer's -malloc_limit_mb (a
//! length field trusted), is a bug. A message that decodes must re-encode and decode to
//! the same value, and the view must parse exactly the messages that decode, with the
//! same transforms.
//! Replayed in the normal suite by crates/rmp-cli/tests/hostile_inputs.rs.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rmp_reduce::input::ros_msgs;

fuzz_target!(|data: &[u8]| {
    let view = ros_msgs::TfMessageView::parse(data);
    let decoded = ros_msgs::decode::<ros_msgs::TfMessage>(data);
    assert_eq!(view.is_ok(), decoded.is_ok(), "the view and decode disagree on whether the message reads");
    if let (Ok(msg), Ok(view)) = (decoded, view) {
        assert_eq!(view.transforms().count(), msg.transforms.len());
        for (v, t) in view.transforms().zip(&msg.transforms) {
            assert_eq!((v.stamp, v.frame_id, v.child_frame_id), (t.header.stamp, &*t.header.frame_id, &*t.child_frame_id));
            // NaN != NaN: compare the bits
            let bits = |t: &ros_msgs::Transform| {
                let (p, q) = (t.translation, t.rotation);
                [p.x, p.y, p.z, q.x, q.y, q.z, q.w].map(f64::to_bits)
            };
            assert_eq!(bits(&v.transform), bits(&t.transform));
        }
        let bytes = ros_msgs::encode(&msg).expect("a decoded message re-encodes");
        let back =
            ros_msgs::decode::<ros_msgs::TfMessage>(&bytes).expect("a re-encoded message decodes");
        assert_eq!(
            ros_msgs::encode(&back).expect("re-encode"),
            bytes,
            "CDR round trip changed the message"
        );
    }
});
