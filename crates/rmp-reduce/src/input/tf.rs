//! The base pose `T0` (world from base) from a log: `/tf` (+ `/tf_static`),
//! `geometry_msgs/msg/PoseStamped` or `nav_msgs/msg/Odometry`, turned into the
//! knots of a [`PoseTrack`].
//!
//! For `/tf`, every `parent → child` transform seen is kept (latest value);
//! the chain from the base frame up to the world frame is composed whenever a
//! dynamic transform on it changes, at that transform's stamp. The world frame
//! is `--world-frame`, or else the root of the tf tree above the base frame
//! (normally `world` or `odom`) as first resolved. A chain made only of
//! `/tf_static` transforms gives a constant pose.

use std::collections::HashMap;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rmp_core::Se3;

use crate::error::{ReduceError, Result};
use crate::input::mcap::MsgRef;
use crate::input::ros_msgs::{self, normalize_type_name, type_names};
use crate::interp::PoseTrack;

/// The default tf topics.
pub const TF_TOPIC: &str = "/tf";
/// Static transforms.
pub const TF_STATIC_TOPIC: &str = "/tf_static";
const MAX_CHAIN: usize = 256;

/// Converts a ROS pose to an [`Se3`], or `None` if it has non-finite values or
/// a (near-)zero quaternion. The quaternion is normalized.
pub fn pose_to_se3(p: &ros_msgs::Vector3, q: &ros_msgs::Quaternion) -> Option<Se3> {
    let v = [p.x, p.y, p.z, q.x, q.y, q.z, q.w];
    if v.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let quat = Quaternion::new(q.w, q.x, q.y, q.z);
    let norm = quat.norm();
    if norm.is_nan() || norm <= 1e-6 {
        return None;
    }
    Some(Se3::from_quaternion(
        &UnitQuaternion::from_quaternion(quat),
        Vector3::new(p.x, p.y, p.z),
    ))
}

/// The time of a stamped message: the header stamp, or the log time if unset.
pub fn stamp_or_log_time(stamp: ros_msgs::Time, log_time: u64) -> i64 {
    let ns = stamp.to_nanos().unwrap_or(log_time);
    i64::try_from(ns).unwrap_or(i64::MAX)
}

#[derive(Debug, Clone)]
struct Edge {
    /// The parent frame's id in [`TfTree`].
    parent: usize,
    parent_from_child: Se3,
    is_static: bool,
}

/// Every `parent -> child` transform seen (latest value), frames named by
/// ids so that a message that only updates known edges allocates nothing.
#[derive(Debug, Clone, Default)]
struct TfTree {
    ids: HashMap<String, usize>,
    names: Vec<String>,
    /// By child frame id: the edge to its parent, once seen.
    edges: Vec<Option<Edge>>,
}

impl TfTree {
    /// The id of frame `name`, given one on first sight.
    fn intern(&mut self, name: &str) -> usize {
        if let Some(&id) = self.ids.get(name) {
            return id;
        }
        let id = self.names.len();
        self.ids.insert(name.to_string(), id);
        self.names.push(name.to_string());
        self.edges.push(None);
        id
    }

    fn edge(&self, child: usize) -> Option<&Edge> {
        self.edges.get(child).and_then(Option::as_ref)
    }

    fn has_edges(&self) -> bool {
        self.edges.iter().any(Option::is_some)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Tf,
    PoseStamped,
    Odometry,
}

/// Counters of the base-pose stream.
#[derive(Debug, Clone, Default)]
pub struct BaseStats {
    /// Messages that failed to decode.
    pub corrupt: u64,
    /// Poses with NaN/inf or a zero quaternion.
    pub invalid: u64,
    /// Knots added to the track.
    pub knots: u64,
    /// The first decoding error, for the report.
    pub first_error: Option<String>,
}

/// Turns base-pose messages into a [`PoseTrack`].
#[derive(Debug)]
pub struct BaseSource {
    topic: String,
    /// Frames that locate the base: (name, base_from_frame). The URDF root
    /// link first, then the links welded to it by fixed joints.
    candidates: Vec<(String, Se3)>,
    locked: Option<usize>,
    base_frame: String,
    world_frame: Option<String>,
    mode: Option<Mode>,
    tree: TfTree,
    /// The child frames (ids) on the resolved chain.
    chain_children: Vec<usize>,
    /// The children (ids) a message updated, with their stamps (reused).
    updated: Vec<(usize, i64)>,
    /// The children a chain walk passes (reused).
    walked: Vec<usize>,
    /// The interpolated track.
    pub track: PoseTrack,
    /// Counters.
    pub stats: BaseStats,
    /// Warnings to show the user (drained by the caller).
    pub warnings: Vec<String>,
    warned_frames: bool,
}

impl BaseSource {
    /// A source reading `topic` (`/tf` or a PoseStamped/Odometry/TFMessage
    /// topic) for the pose of `base_frame` in `world_frame` (or the tf root).
    pub fn new(topic: &str, base_frame: &str, world_frame: Option<&str>) -> Self {
        Self::with_candidates(topic, vec![(base_frame.to_string(), Se3::identity())], world_frame)
    }

    /// Like [`Self::new`], trying several frames rigidly attached to the base
    /// (`(name, base_from_frame)`, in order of preference): the first that
    /// the tf tree connects to the world frame is used, and the base pose is
    /// `world_from_frame * base_from_frame^-1`.
    pub fn with_candidates(topic: &str, candidates: Vec<(String, Se3)>, world_frame: Option<&str>) -> Self {
        let base_frame = candidates.first().map(|c| c.0.clone()).unwrap_or_default();
        Self {
            topic: topic.to_string(),
            candidates,
            locked: None,
            base_frame,
            world_frame: world_frame.map(str::to_string),
            mode: None,
            tree: TfTree::default(),
            chain_children: Vec::new(),
            updated: Vec::new(),
            walked: Vec::new(),
            track: PoseTrack::new(),
            stats: BaseStats::default(),
            warnings: Vec::new(),
            warned_frames: false,
        }
    }

    /// The topics this source reads.
    pub fn topics(&self) -> Vec<String> {
        let mut t = vec![self.topic.clone()];
        if self.topic == TF_TOPIC {
            t.push(TF_STATIC_TOPIC.to_string());
        }
        t
    }

    /// The base frame in use (the first candidate until tf resolved one).
    pub fn base_frame(&self) -> &str {
        &self.base_frame
    }

    /// The world frame, once known.
    pub fn world_frame(&self) -> Option<&str> {
        self.world_frame.as_deref()
    }

    /// Why no pose came out of the messages seen, for an error message
    /// (`None` if poses did come out).
    pub fn no_pose_reason(&self) -> Option<String> {
        if self.stats.knots > 0 || self.track.is_constant() {
            return None;
        }
        let frames: Vec<&str> = self.candidates.iter().map(|c| c.0.as_str()).take(4).collect();
        let base = frames.join("' or '");
        let world = self
            .world_frame
            .as_deref()
            .map_or_else(|| "a world frame".to_string(), |w| format!("'{w}'"));
        if !self.tree.has_edges() {
            return Some(format!("no usable pose on {} (base frame '{base}')", self.topic));
        }
        let names = &self.tree.names;
        let mut seen: Vec<String> = (self.tree.edges.iter().enumerate())
            .filter_map(|(child, e)| e.as_ref().map(|e| format!("{} -> {}", names[e.parent], names[child])))
            .collect();
        seen.sort();
        let more = seen.len().saturating_sub(12);
        seen.truncate(12);
        let mut list = seen.join(", ");
        if more > 0 {
            list.push_str(&format!(" and {more} more"));
        }
        Some(format!(
            "{} never connects base frame '{base}' to {world} (transforms seen: {list}); see --base-frame and --world-frame",
            self.topic
        ))
    }

    /// The base topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    fn note_corrupt(&mut self, m: &MsgRef<'_>, e: &ReduceError) {
        self.stats.corrupt += 1;
        if self.stats.first_error.is_none() {
            self.stats.first_error = Some(format!(
                "{} message #{} at log time {}: {e}",
                m.topic, m.index, m.log_time
            ));
        }
    }

    /// Feeds one message of [`Self::topics`].
    ///
    /// # Errors
    /// The base topic has a type that is not a pose (fatal).
    pub fn on_message(&mut self, m: &MsgRef<'_>) -> Result<()> {
        let is_static = m.topic == TF_STATIC_TOPIC && self.topic == TF_TOPIC;
        let mode = if is_static {
            Mode::Tf
        } else {
            match self.mode {
                Some(mode) => mode,
                None => {
                    let ty = normalize_type_name(m.schema_name);
                    let mode = match ty.as_str() {
                        type_names::TF_MESSAGE => Mode::Tf,
                        type_names::POSE_STAMPED => Mode::PoseStamped,
                        type_names::ODOMETRY => Mode::Odometry,
                        other => {
                            return Err(ReduceError::MalformedLog(format!(
                                "base topic {} has type '{other}', expected {}, {} or {}",
                                self.topic,
                                type_names::TF_MESSAGE,
                                type_names::POSE_STAMPED,
                                type_names::ODOMETRY
                            )))
                        }
                    };
                    if m.message_encoding != "cdr" {
                        return Err(ReduceError::MalformedLog(format!(
                            "base topic {} has message encoding '{}', expected 'cdr'",
                            self.topic, m.message_encoding
                        )));
                    }
                    self.mode = Some(mode);
                    mode
                }
            }
        };
        if is_static && m.message_encoding != "cdr" {
            return Ok(());
        }
        match mode {
            Mode::Tf => match ros_msgs::TfMessageView::parse(m.data) {
                Ok(msg) => self.on_tf(msg.transforms(), is_static, m.log_time),
                Err(e) => self.note_corrupt(m, &e),
            },
            Mode::PoseStamped => match ros_msgs::StampedPoseView::parse_pose_stamped(m.data) {
                Ok(msg) => {
                    let t = stamp_or_log_time(msg.stamp, m.log_time);
                    self.check_frames(msg.frame_id, None);
                    let offset = self.candidates.first().map_or_else(Se3::identity, |c| c.1);
                    let pose =
                        pose_to_se3(&msg.pose.position, &msg.pose.orientation).map(|p| p.compose(&offset.inverse()));
                    self.push_pose(t, pose);
                }
                Err(e) => self.note_corrupt(m, &e),
            },
            Mode::Odometry => match ros_msgs::StampedPoseView::parse_odometry(m.data) {
                Ok(msg) => {
                    let t = stamp_or_log_time(msg.stamp, m.log_time);
                    let found = self.candidates.iter().position(|c| c.0 == msg.child_frame_id);
                    if let Some(k) = found.filter(|&k| self.base_frame != self.candidates[k].0) {
                        self.base_frame = self.candidates[k].0.clone();
                    }
                    self.check_frames(msg.frame_id, Some(msg.child_frame_id));
                    let offset = self
                        .candidates
                        .get(found.unwrap_or(0))
                        .map_or_else(Se3::identity, |c| c.1);
                    let pose =
                        pose_to_se3(&msg.pose.position, &msg.pose.orientation).map(|p| p.compose(&offset.inverse()));
                    self.push_pose(t, pose);
                }
                Err(e) => self.note_corrupt(m, &e),
            },
        }
        Ok(())
    }

    fn check_frames(&mut self, frame: &str, child: Option<&str>) {
        if self.world_frame.is_none() && !frame.is_empty() {
            self.world_frame = Some(frame.to_string());
        }
        if self.warned_frames {
            return;
        }
        let world_mismatch = self
            .world_frame
            .as_deref()
            .is_some_and(|w| !frame.is_empty() && w != frame);
        let child_mismatch = child.is_some_and(|c| !c.is_empty() && !self.candidates.iter().any(|k| k.0 == c));
        if world_mismatch || child_mismatch {
            self.warned_frames = true;
            self.warnings.push(format!(
                "{}: pose of '{}' in '{}', but the base frame is '{}' and the world frame '{}'; using the poses as given",
                self.topic,
                child.unwrap_or("?"),
                frame,
                self.base_frame,
                self.world_frame.as_deref().unwrap_or("?")
            ));
        }
    }

    fn push_pose(&mut self, t: i64, pose: Option<Se3>) {
        match pose {
            Some(p) => {
                if self.track.push(t, &p) {
                    self.stats.knots += 1;
                }
            }
            None => self.stats.invalid += 1,
        }
    }

    fn on_tf<'a>(
        &mut self,
        transforms: impl Iterator<Item = ros_msgs::TransformView<'a>>,
        is_static: bool,
        log_time: u64,
    ) {
        self.updated.clear();
        for tr in transforms {
            let Some(pose) = pose_to_se3(&tr.transform.translation, &tr.transform.rotation) else {
                self.stats.invalid += 1;
                continue;
            };
            if tr.child_frame_id.is_empty() || tr.child_frame_id == tr.frame_id {
                self.stats.invalid += 1;
                continue;
            }
            let stamp = stamp_or_log_time(tr.stamp, log_time);
            let parent = self.tree.intern(tr.frame_id);
            let child = self.tree.intern(tr.child_frame_id);
            self.tree.edges[child] = Some(Edge {
                parent,
                parent_from_child: pose,
                is_static,
            });
            self.updated.push((child, stamp));
        }
        if self.updated.is_empty() {
            return;
        }
        // Was the chain touched? (Always try while it is unresolved.)
        let resolved_before = !self.chain_children.is_empty();
        if resolved_before && !self.updated.iter().any(|(c, _)| self.chain_children.contains(c)) {
            return;
        }
        let Some((pose, root, all_static)) = self.resolve() else {
            return;
        };
        if self.world_frame.is_none() {
            self.world_frame = Some(self.tree.names[root].clone());
        }
        std::mem::swap(&mut self.chain_children, &mut self.walked);
        if all_static {
            if !self.track.is_constant() && self.stats.knots == 0 {
                self.track.set_constant(pose);
                self.stats.knots += 1;
            }
            return;
        }
        if self.track.is_constant() {
            return; // a chain first seen static stays so
        }
        let t = (self.updated.iter())
            .filter(|(c, _)| self.chain_children.contains(c) && self.tree.edge(*c).is_some_and(|e| !e.is_static))
            .map(|(_, s)| *s)
            .max();
        if let Some(t) = t {
            self.push_pose(t, Some(pose));
        }
    }

    /// world_from_base through the stored edges: (pose, root frame id, all
    /// static), the children on the chain left in `walked`. Tries the locked
    /// candidate, or each candidate in turn and locks the first that resolves.
    fn resolve(&mut self) -> Option<(Se3, usize, bool)> {
        let order = match self.locked {
            Some(k) => k..k + 1,
            None => 0..self.candidates.len(),
        };
        for k in order {
            let (frame, base_from_frame) = &self.candidates[k];
            let chain = Chain {
                tree: &self.tree,
                candidates: &self.candidates,
                world_frame: self.world_frame.as_deref(),
            };
            if let Some((world_from_frame, root, all_static)) = chain.walk(frame, &mut self.walked) {
                let pose = world_from_frame.compose(&base_from_frame.inverse());
                if self.locked.is_none() {
                    self.locked = Some(k);
                    self.base_frame = frame.clone();
                }
                return Some((pose, root, all_static));
            }
        }
        None
    }
}

/// What a walk up the tf tree reads.
struct Chain<'s> {
    tree: &'s TfTree,
    candidates: &'s [(String, Se3)],
    world_frame: Option<&'s str>,
}

impl Chain<'_> {
    /// world_from_frame for frame `from`: (pose, root frame id, all static),
    /// with the children passed in `children`.
    fn walk(&self, from: &str, children: &mut Vec<usize>) -> Option<(Se3, usize, bool)> {
        children.clear();
        let mut cur = *self.tree.ids.get(from)?;
        let mut acc = Se3::identity();
        let mut all_static = true;
        for _ in 0..MAX_CHAIN {
            let name = self.tree.names[cur].as_str();
            if self.world_frame == Some(name) {
                return (!children.is_empty()).then_some((acc, cur, all_static));
            }
            // another frame of the base body (e.g. robot_state_publisher's
            // static transform of a welded link): that frame's own chain decides
            if name != from && self.candidates.iter().any(|c| c.0 == name) {
                return None;
            }
            match self.tree.edge(cur) {
                Some(edge) => {
                    if children.contains(&cur) {
                        return None; // a cycle
                    }
                    children.push(cur);
                    acc = edge.parent_from_child.compose(&acc);
                    all_static &= edge.is_static;
                    cur = edge.parent;
                }
                None => {
                    // the root of the tree: usable only if no world frame was asked for
                    return (self.world_frame.is_none() && !children.is_empty()).then_some((acc, cur, all_static));
                }
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::ros_msgs::{Header, Time, TransformStamped};

    fn tf(parent: &str, child: &str, sec: i32, x: f64) -> TransformStamped {
        TransformStamped {
            header: Header {
                stamp: Time { sec, nanosec: 0 },
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            transform: ros_msgs::Transform {
                translation: ros_msgs::Vector3 { x, y: 0.0, z: 0.0 },
                rotation: ros_msgs::Quaternion::default(),
            },
        }
    }

    /// The transforms as a `TFMessage` view gives them.
    fn views(transforms: &[TransformStamped]) -> impl Iterator<Item = ros_msgs::TransformView<'_>> {
        transforms.iter().map(|t| ros_msgs::TransformView {
            stamp: t.header.stamp,
            frame_id: &t.header.frame_id,
            child_frame_id: &t.child_frame_id,
            transform: t.transform,
        })
    }

    #[test]
    fn composes_the_chain_to_the_root() {
        let mut src = BaseSource::new(TF_TOPIC, "pelvis", None);
        // robot-internal transforms are ignored; world->odom static, odom->pelvis dynamic
        src.on_tf(views(&[tf("world", "odom", 0, 10.0)]), true, 1);
        src.on_tf(views(&[tf("pelvis", "left_thigh", 1, 0.1)]), false, 1);
        assert_eq!(src.stats.knots, 0);
        for s in 1..6 {
            src.on_tf(views(&[tf("odom", "pelvis", s, s as f64)]), false, 1);
        }
        assert_eq!(src.world_frame(), Some("world"));
        assert_eq!(src.stats.knots, 5);
        src.track.finish();
        match src.track.query(3_000_000_000) {
            crate::interp::Query::Pose(p) => assert!((p.translation.x - 13.0).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn static_chain_is_constant_and_world_frame_is_honoured() {
        let mut src = BaseSource::new(TF_TOPIC, "base", Some("map"));
        src.on_tf(views(&[tf("world", "base", 0, 1.0)]), true, 1);
        assert!(!src.track.is_constant(), "world is not the requested map frame");
        src.on_tf(views(&[tf("map", "world", 0, 2.0)]), true, 1);
        assert!(src.track.is_constant());
        match src.track.query(123) {
            crate::interp::Query::Pose(p) => assert!((p.translation.x - 3.0).abs() < 1e-12),
            other => panic!("{other:?}"),
        }
    }

    /// tf names a link welded to the root (e.g. `base_link` under a
    /// `base_footprint` root): the base pose comes through the weld.
    #[test]
    fn welded_frame_locates_the_base() {
        let weld = Se3::from_translation(Vector3::new(0.0, 0.0, 0.1)); // base_from_frame
        let mut src = BaseSource::with_candidates(
            TF_TOPIC,
            vec![("base_footprint".into(), Se3::identity()), ("base_link".into(), weld)],
            None,
        );
        for s in 1..5 {
            src.on_tf(views(&[tf("odom", "base_link", s, 1.0)]), false, 1);
        }
        assert_eq!(src.base_frame(), "base_link");
        src.track.finish();
        match src.track.query(2_000_000_000) {
            crate::interp::Query::Pose(p) => {
                assert!(
                    (p.translation - Vector3::new(1.0, 0.0, -0.1)).norm() < 1e-9,
                    "{:?}",
                    p.translation
                )
            }
            other => panic!("{other:?}"),
        }
    }

    /// robot_state_publisher's static transform root -> welded link arrives
    /// first: it must not make the base pose the identity.
    #[test]
    fn welded_static_transform_is_not_a_base_pose() {
        let weld = Se3::from_translation(Vector3::new(0.0, 0.0, 0.1));
        let mut src = BaseSource::with_candidates(
            TF_TOPIC,
            vec![("pelvis".into(), Se3::identity()), ("imu".into(), weld)],
            None,
        );
        let mut t = tf("pelvis", "imu", 0, 0.0);
        t.transform.translation.z = 0.1;
        src.on_tf(views(&[t]), true, 1);
        assert!(!src.track.is_constant());
        assert_eq!(src.world_frame(), None);
        for s in 1..5 {
            src.on_tf(views(&[tf("odom", "pelvis", s, 2.0)]), false, 1);
        }
        assert_eq!((src.base_frame(), src.world_frame()), ("pelvis", Some("odom")));
        assert_eq!(src.stats.knots, 4);
    }

    #[test]
    fn invalid_poses_are_counted() {
        let mut src = BaseSource::new(TF_TOPIC, "base", None);
        let mut t = tf("odom", "base", 1, f64::NAN);
        src.on_tf(views(&[t.clone()]), false, 1);
        t.transform.translation.x = 0.0;
        t.transform.rotation = ros_msgs::Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        src.on_tf(views(&[t]), false, 1);
        assert_eq!(src.stats.invalid, 2);
        assert_eq!(src.stats.knots, 0);
    }
}
