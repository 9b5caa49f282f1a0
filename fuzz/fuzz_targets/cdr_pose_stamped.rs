//! Bytes -> `rmp_reduce::input::ros_msgs::decode::<PoseStamped>` (CDR with its encapsulation
//! header, as rosbag2 stores it) and the in-place `StampedPoseView` the reduction
//! reads. An error is fine; a panic, or an allocation beyond libFuzzer's
//! -malloc_limit_mb (a length field trusted), is a bug.
//! A message that decodes must re-encode and decode to the same value.
//! Replayed in the normal suite by crates/rmp-cli/tests/hostile_inputs.rs.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rmp_reduce::input::ros_msgs;

fuzz_target!(|data: &[u8]| {
    // the in-place view the reduction reads parses exactly what decode of
    // `PoseStamped` reads, to the same values (NaN != NaN: compare the bits)
    let view = ros_msgs::StampedPoseView::parse_pose_stamped(data);
    let decoded = ros_msgs::decode::<ros_msgs::PoseStamped>(data);
    assert_eq!(view.is_ok(), decoded.is_ok(), "the view and decode disagree on whether the message reads");
    if let (Ok(v), Ok(m)) = (view, decoded) {
        assert_eq!((v.stamp, v.frame_id), (m.header.stamp, &*m.header.frame_id));
        assert_eq!(v.child_frame_id, "");
        let bits = |p: &ros_msgs::Pose| {
            let (t, q) = (p.position, p.orientation);
            [t.x, t.y, t.z, q.x, q.y, q.z, q.w].map(f64::to_bits)
        };
        assert_eq!(bits(&v.pose), bits(&m.pose));
    }
    if let Ok(msg) = ros_msgs::decode::<ros_msgs::PoseStamped>(data) {
        let bytes = ros_msgs::encode(&msg).expect("a decoded message re-encodes");
        let back = ros_msgs::decode::<ros_msgs::PoseStamped>(&bytes)
            .expect("a re-encoded message decodes");
        // NaN != NaN: compare the encodings, not the values
        assert_eq!(
            ros_msgs::encode(&back).expect("re-encode"),
            bytes,
            "CDR round trip changed the message"
        );
    }
});
