//! The ROS 2 messages the reduction reads (and the demo log writes), in their CDR wire format.
//!
//! ROS 2 (rosbag2 with the `cdr` message encoding) stores each message as a
//! 4-byte encapsulation header (`00 01 00 00` for little-endian plain CDR,
//! `00 00 00 00` for big-endian) followed by the CDR body, whose alignment is
//! counted from the end of that header.
//!
//! Decoding goes through the `cdr-encoding` crate (the CDR layer of RustDDS),
//! which works on a borrowed slice: every string and sequence length is checked
//! against the bytes that remain before anything is borrowed, and sequences
//! carry no size hint, so a corrupt length of 4 G elements fails with
//! "unexpected end of input" after at most `remaining / element_size` elements
//! instead of allocating gigabytes. Strings are copied
//! out only after their length has been checked (cdr-encoding hands strings to
//! serde with `visit_str`, so they cannot be borrowed).

use crate::error::{ReduceError, Result};
use byteorder::{BigEndian, LittleEndian};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::ser::{SerializeTuple, Serializer};
use serde::{Deserialize, Serialize};

/// ROS 2 type names (the MCAP schema names written by rosbag2).
pub mod type_names {
    /// `sensor_msgs/msg/JointState`
    pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";
    /// `tf2_msgs/msg/TFMessage`
    pub const TF_MESSAGE: &str = "tf2_msgs/msg/TFMessage";
    /// `geometry_msgs/msg/PoseStamped`
    pub const POSE_STAMPED: &str = "geometry_msgs/msg/PoseStamped";
    /// `nav_msgs/msg/Odometry`
    pub const ODOMETRY: &str = "nav_msgs/msg/Odometry";
    /// `std_msgs/msg/String`
    pub const STRING: &str = "std_msgs/msg/String";
}

/// Normalises a ROS type name: `sensor_msgs/JointState` (ROS 1 style, as some
/// writers emit it) becomes `sensor_msgs/msg/JointState`.
pub fn normalize_type_name(name: &str) -> String {
    let parts: Vec<&str> = name.split('/').collect();
    if parts.len() == 2 {
        format!("{}/msg/{}", parts[0], parts[1])
    } else {
        name.to_string()
    }
}

/// Whether the type name `name` is `canonical` once normalized (as
/// [`normalize_type_name`] does), without allocating.
pub fn is_type_name(name: &str, canonical: &str) -> bool {
    match name.split_once('/') {
        Some((package, ty)) if !ty.contains('/') => {
            canonical
                .strip_prefix(package)
                .and_then(|rest| rest.strip_prefix("/msg/"))
                == Some(ty)
        }
        _ => name == canonical,
    }
}

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds (signed, as in ROS 2).
    pub sec: i32,
    /// Nanoseconds within the second, `0..1e9`.
    pub nanosec: u32,
}

impl Time {
    /// From nanoseconds since the epoch (saturating at the i32 range of ROS 2).
    pub fn from_nanos(ns: u64) -> Self {
        let sec = (ns / 1_000_000_000).min(i32::MAX as u64) as i32;
        Time {
            sec,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Nanoseconds, or `None` for a zero stamp (unset) or an invalid one
    /// (negative seconds, `nanosec >= 1e9`).
    pub fn to_nanos(self) -> Option<u64> {
        if self.sec < 0 || self.nanosec >= 1_000_000_000 || (self.sec == 0 && self.nanosec == 0) {
            return None;
        }
        Some(self.sec as u64 * 1_000_000_000 + u64::from(self.nanosec))
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Stamp.
    pub stamp: Time,
    /// Frame id.
    pub frame_id: String,
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad or m).
    pub position: Vec<f64>,
    /// Velocities; empty when not measured.
    pub velocity: Vec<f64>,
    /// Efforts; empty when not measured.
    pub effort: Vec<f64>,
}

/// `geometry_msgs/msg/Vector3` (and `Point`, same layout).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    /// x
    pub x: f64,
    /// y
    pub y: f64,
    /// z
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x
    pub x: f64,
    /// y
    pub y: f64,
    /// z
    pub z: f64,
    /// w
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Header; `frame_id` is the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// parent_from_child.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// Transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (`geometry_msgs/Point`).
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Header; `frame_id` is the world frame.
    pub header: Header,
    /// world_from_base.
    pub pose: Pose,
}

/// A fixed `float64[36]` covariance (serde derives stop at 32 elements).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance36(pub [f64; 36]);

impl Default for Covariance36 {
    fn default() -> Self {
        Covariance36([0.0; 36])
    }
}

impl Serialize for Covariance36 {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for Covariance36 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Covariance36;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 float64")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> std::result::Result<Covariance36, A::Error> {
                let mut out = [0.0; 36];
                for (i, slot) in out.iter_mut().enumerate() {
                    *slot = seq.next_element()?.ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                Ok(Covariance36(out))
            }
        }
        d.deserialize_tuple(36, V)
    }
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// Pose.
    pub pose: Pose,
    /// Row-major 6x6 covariance.
    pub covariance: Covariance36,
}

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity.
    pub linear: Vector3,
    /// Angular velocity.
    pub angular: Vector3,
}

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// Twist.
    pub twist: Twist,
    /// Row-major 6x6 covariance.
    pub covariance: Covariance36,
}

/// `nav_msgs/msg/Odometry`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Header; `frame_id` is the world (odom) frame.
    pub header: Header,
    /// The base frame.
    pub child_frame_id: String,
    /// world_from_base.
    pub pose: PoseWithCovariance,
    /// Twist in the child frame.
    pub twist: TwistWithCovariance,
}

/// The part of `nav_msgs/msg/Odometry` that `reduce` needs: the twist is
/// re-derived from the poses, so it is not decoded.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct OdometryPose {
    /// Header.
    pub header: Header,
    /// The base frame.
    pub child_frame_id: String,
    /// Pose (the covariance that follows is not read).
    pub pose: Pose,
}

/// `std_msgs/msg/String`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RosString {
    /// The text.
    pub data: String,
}

/// Decodes one CDR-encoded ROS 2 message (with its encapsulation header).
///
/// Errors name the problem (short buffer, unsupported encapsulation, a length
/// running past the end of the message).
pub fn decode<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T> {
    if bytes.len() < 4 {
        return Err(ReduceError::MalformedLog(format!(
            "CDR message of {} bytes is shorter than its 4-byte encapsulation header",
            bytes.len()
        )));
    }
    let (head, body) = bytes.split_at(4);
    let value = match (head[0], head[1]) {
        (0x00, 0x01) => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        (0x00, 0x00) => cdr_encoding::from_bytes::<T, BigEndian>(body),
        (a, b) => {
            return Err(ReduceError::MalformedLog(format!(
                "unsupported CDR encapsulation {a:02x} {b:02x} (only plain CDR, as ROS 2 writes it, is supported)"
            )))
        }
    };
    let (value, _consumed) = value.map_err(|e| ReduceError::MalformedLog(format!("corrupt CDR: {e}")))?;
    Ok(value)
}

/// A `sensor_msgs/msg/JointState` read in place from its CDR bytes, for the
/// hot path of the reduction: nothing is copied or allocated. [`Self::parse`]
/// checks every length against the bytes (as [`decode`] does); names are
/// UTF-8-checked when read ([`Self::names`]).
#[derive(Debug, Clone, Copy)]
pub struct JointStateView<'a> {
    /// The header stamp.
    pub stamp: Time,
    /// The CDR bytes of the `name` sequence, its count first: equal bytes,
    /// equal names (compare these to skip re-reading an unchanged name list).
    pub names_raw: &'a [u8],
    body: &'a [u8],
    big_endian: bool,
    names_at: usize,
    name_count: usize,
    /// `(offset, count)` of the doubles of `position`, `velocity`, `effort` in `body`.
    arrays: [(usize, usize); 3],
}

/// Reads CDR primitives from `body` (aligned relative to its start), checking bounds.
struct CdrCursor<'a> {
    body: &'a [u8],
    at: usize,
    big_endian: bool,
}

impl<'a> CdrCursor<'a> {
    /// A cursor at the start of the body of `bytes`, a whole message with its
    /// encapsulation header (plain CDR, either byte order).
    fn new(bytes: &'a [u8]) -> Result<Self> {
        if bytes.len() < 4 {
            return Err(ReduceError::MalformedLog(format!(
                "CDR message of {} bytes is shorter than its 4-byte encapsulation header",
                bytes.len()
            )));
        }
        let big_endian = match (bytes[0], bytes[1]) {
            (0x00, 0x01) => false,
            (0x00, 0x00) => true,
            (a, b) => {
                return Err(ReduceError::MalformedLog(format!(
                    "unsupported CDR encapsulation {a:02x} {b:02x} (only plain CDR, as ROS 2 writes it, is supported)"
                )))
            }
        };
        Ok(Self {
            body: &bytes[4..],
            at: 0,
            big_endian,
        })
    }

    fn short(&self, what: &str) -> ReduceError {
        ReduceError::MalformedLog(format!(
            "corrupt CDR: {what} at byte {} runs past the end of the message",
            self.at
        ))
    }

    fn take(&mut self, align: usize, len: usize, what: &str) -> Result<&'a [u8]> {
        let start = self.at.div_ceil(align) * align;
        let end = start
            .checked_add(len)
            .filter(|&e| e <= self.body.len())
            .ok_or_else(|| self.short(what))?;
        self.at = end;
        Ok(&self.body[start..end])
    }

    fn u32(&mut self, what: &str) -> Result<u32> {
        let b: [u8; 4] = self.take(4, 4, what)?.try_into().map_err(|_| self.short(what))?;
        Ok(if self.big_endian {
            u32::from_be_bytes(b)
        } else {
            u32::from_le_bytes(b)
        })
    }

    /// A string's bytes, without its last byte, the NUL terminator (whatever
    /// that byte is, as cdr-encoding reads it).
    fn string(&mut self, what: &str) -> Result<&'a [u8]> {
        let len = self.u32(what)? as usize;
        let bytes = self.take(1, len, what)?;
        Ok(bytes.split_last().map_or(bytes, |(_, text)| text))
    }

    fn f64(&mut self, what: &str) -> Result<f64> {
        let b: [u8; 8] = self.take(8, 8, what)?.try_into().map_err(|_| self.short(what))?;
        Ok(if self.big_endian {
            f64::from_be_bytes(b)
        } else {
            f64::from_le_bytes(b)
        })
    }

    /// A string as UTF-8 text (decode refuses what is not).
    fn text(&mut self, what: &str) -> Result<&'a str> {
        let bytes = self.string(what)?;
        std::str::from_utf8(bytes)
            .map_err(|e| ReduceError::MalformedLog(format!("corrupt CDR: {what} is not UTF-8 ({e})")))
    }

    /// A `builtin_interfaces/Time`.
    fn time(&mut self, what: &str) -> Result<Time> {
        let sec = self.u32(what)? as i32;
        let nanosec = self.u32(what)?;
        Ok(Time { sec, nanosec })
    }

    /// A `geometry_msgs/Vector3` (or `Point`).
    fn vector3(&mut self, what: &str) -> Result<Vector3> {
        Ok(Vector3 {
            x: self.f64(what)?,
            y: self.f64(what)?,
            z: self.f64(what)?,
        })
    }

    /// A `geometry_msgs/Quaternion`.
    fn quaternion(&mut self, what: &str) -> Result<Quaternion> {
        Ok(Quaternion {
            x: self.f64(what)?,
            y: self.f64(what)?,
            z: self.f64(what)?,
            w: self.f64(what)?,
        })
    }

    /// A `geometry_msgs/TransformStamped`.
    fn transform_stamped(&mut self) -> Result<TransformView<'a>> {
        let stamp = self.time("a transform's stamp")?;
        let frame_id = self.text("a transform's frame id")?;
        let child_frame_id = self.text("a transform's child frame id")?;
        let translation = self.vector3("a translation")?;
        let rotation = self.quaternion("a rotation")?;
        Ok(TransformView {
            stamp,
            frame_id,
            child_frame_id,
            transform: Transform { translation, rotation },
        })
    }

    /// A `float64[]`: its offset and count.
    fn f64s(&mut self, what: &str) -> Result<(usize, usize)> {
        let count = self.u32(what)? as usize;
        if count == 0 {
            // no elements, no alignment padding
            return Ok((self.at, 0));
        }
        let len = count.checked_mul(8).ok_or_else(|| self.short(what))?;
        let start = self.at.div_ceil(8) * 8;
        self.take(8, len, what)?;
        Ok((start, count))
    }
}

impl<'a> JointStateView<'a> {
    /// Reads the message's layout (plain CDR, either byte order).
    ///
    /// # Errors
    /// [`ReduceError::MalformedLog`] for a short buffer, an unsupported
    /// encapsulation, or a length running past the end of the message.
    pub fn parse(bytes: &'a [u8]) -> Result<Self> {
        let mut c = CdrCursor::new(bytes)?;
        let big_endian = c.big_endian;
        let sec = c.u32("the stamp")? as i32;
        let nanosec = c.u32("the stamp")?;
        c.string("the frame id")?;
        let names_at = c.at.div_ceil(4) * 4;
        let name_count = c.u32("the name count")? as usize;
        for _ in 0..name_count {
            c.string("a name")?;
        }
        let names_raw = &c.body[names_at..c.at];
        let arrays = [c.f64s("position")?, c.f64s("velocity")?, c.f64s("effort")?];
        Ok(Self {
            stamp: Time { sec, nanosec },
            names_raw,
            body: c.body,
            big_endian,
            names_at,
            name_count,
            arrays,
        })
    }

    /// The number of names.
    pub fn name_count(&self) -> usize {
        self.name_count
    }

    /// The names, in order.
    ///
    /// # Errors
    /// A name that is not UTF-8.
    pub fn names(&self) -> impl Iterator<Item = Result<&'a str>> + '_ {
        let mut c = CdrCursor {
            body: self.body,
            at: self.names_at,
            big_endian: self.big_endian,
        };
        // the count was checked by parse; the strings too
        let _ = c.u32("the name count");
        (0..self.name_count).map(move |_| {
            let bytes = c.string("a name")?;
            std::str::from_utf8(bytes)
                .map_err(|e| ReduceError::MalformedLog(format!("corrupt CDR: a name is not UTF-8 ({e})")))
        })
    }

    /// The number of positions (0: none), velocities, efforts.
    pub fn lens(&self) -> [usize; 3] {
        self.arrays.map(|(_, n)| n)
    }

    fn f64_at(&self, array: usize, k: usize) -> f64 {
        let (at, n) = self.arrays[array];
        if k >= n {
            return f64::NAN;
        }
        // out of range (a caller bug): NaN, which the reduction skips, not a panic
        let Some(b) = self
            .body
            .get(at + 8 * k..at + 8 * k + 8)
            .and_then(|b| <[u8; 8]>::try_from(b).ok())
        else {
            return f64::NAN;
        };
        if self.big_endian {
            f64::from_be_bytes(b)
        } else {
            f64::from_le_bytes(b)
        }
    }

    /// `position[k]` (`k < lens()[0]`).
    pub fn position(&self, k: usize) -> f64 {
        self.f64_at(0, k)
    }

    /// `velocity[k]` (`k < lens()[1]`).
    pub fn velocity(&self, k: usize) -> f64 {
        self.f64_at(1, k)
    }
}

/// One `geometry_msgs/msg/TransformStamped` of a [`TfMessageView`], its
/// frame ids borrowed from the message's bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransformView<'a> {
    /// The header stamp.
    pub stamp: Time,
    /// The parent frame (the header's `frame_id`).
    pub frame_id: &'a str,
    /// The child frame.
    pub child_frame_id: &'a str,
    /// parent_from_child.
    pub transform: Transform,
}

/// A `tf2_msgs/msg/TFMessage` read in place from its CDR bytes: nothing is
/// copied or allocated. [`Self::parse`] reads the whole message as [`decode`]
/// does (every length checked against the bytes that remain, frame ids
/// UTF-8-checked) and fails where it fails, so a message is used whole or
/// not at all.
#[derive(Debug, Clone, Copy)]
pub struct TfMessageView<'a> {
    body: &'a [u8],
    big_endian: bool,
    /// Where the first transform starts in `body`.
    first_at: usize,
    count: usize,
}

impl<'a> TfMessageView<'a> {
    /// Reads and checks the message (plain CDR, either byte order).
    ///
    /// # Errors
    /// [`ReduceError::MalformedLog`] for a short buffer, an unsupported
    /// encapsulation, a length running past the end of the message, or a
    /// frame id that is not UTF-8.
    pub fn parse(bytes: &'a [u8]) -> Result<Self> {
        let mut c = CdrCursor::new(bytes)?;
        let count = c.u32("the transform count")? as usize;
        let first_at = c.at;
        for _ in 0..count {
            c.transform_stamped()?;
        }
        Ok(Self {
            body: c.body,
            big_endian: c.big_endian,
            first_at,
            count,
        })
    }

    /// The number of transforms.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Whether the message has no transform.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The transforms, in order.
    pub fn transforms(&self) -> impl Iterator<Item = TransformView<'a>> {
        let mut c = CdrCursor {
            body: self.body,
            at: self.first_at,
            big_endian: self.big_endian,
        };
        // parse read every transform: none fails here
        (0..self.count).map_while(move |_| c.transform_stamped().ok())
    }
}

/// A `geometry_msgs/msg/PoseStamped`, or the start of a
/// `nav_msgs/msg/Odometry` up to its pose (as [`OdometryPose`] decodes it),
/// read in place from its CDR bytes: nothing is copied or allocated. It
/// parses exactly when [`decode`] of [`PoseStamped`] (or [`OdometryPose`])
/// succeeds, and reads the same values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampedPoseView<'a> {
    /// The header stamp.
    pub stamp: Time,
    /// The header's frame id (the world frame).
    pub frame_id: &'a str,
    /// Odometry's child frame id (the base frame); empty for a PoseStamped.
    pub child_frame_id: &'a str,
    /// world_from_base.
    pub pose: Pose,
}

impl<'a> StampedPoseView<'a> {
    /// Reads a `PoseStamped`.
    ///
    /// # Errors
    /// As [`TfMessageView::parse`].
    pub fn parse_pose_stamped(bytes: &'a [u8]) -> Result<Self> {
        Self::parse(bytes, false)
    }

    /// Reads an `Odometry` up to its pose (the covariance and twist that
    /// follow are not read).
    ///
    /// # Errors
    /// As [`TfMessageView::parse`].
    pub fn parse_odometry(bytes: &'a [u8]) -> Result<Self> {
        Self::parse(bytes, true)
    }

    fn parse(bytes: &'a [u8], odometry: bool) -> Result<Self> {
        let mut c = CdrCursor::new(bytes)?;
        let stamp = c.time("the stamp")?;
        let frame_id = c.text("the frame id")?;
        let child_frame_id = if odometry { c.text("the child frame id")? } else { "" };
        let position = c.vector3("the position")?;
        let orientation = c.quaternion("the orientation")?;
        Ok(Self {
            stamp,
            frame_id,
            child_frame_id,
            pose: Pose { position, orientation },
        })
    }
}

/// Encodes a message as little-endian plain CDR with its encapsulation header.
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>> {
    let mut out = vec![0x00, 0x01, 0x00, 0x00];
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, value)
        .map_err(|e| ReduceError::Output(format!("CDR encoding: {e}")))?;
    Ok(out)
}

/// The `ros2msg` schema texts for the messages `simulate` writes, in the
/// concatenated form rosbag2 stores (dependencies after `====` separators).
pub mod schemas {
    const HEADER: &str = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n";
    const TIME: &str = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
    const SEP: &str = "================================================================================\n";

    /// `sensor_msgs/msg/JointState`.
    pub fn joint_state() -> String {
        format!(
            "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n{SEP}{HEADER}{SEP}{TIME}"
        )
    }

    /// `tf2_msgs/msg/TFMessage`.
    pub fn tf_message() -> String {
        format!(
            "geometry_msgs/TransformStamped[] transforms\n{SEP}MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\nTransform transform\n{SEP}{HEADER}{SEP}{TIME}{SEP}MSG: geometry_msgs/Transform\nVector3 translation\nQuaternion rotation\n{SEP}MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n{SEP}MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
        )
    }

    /// `geometry_msgs/msg/PoseStamped`.
    pub fn pose_stamped() -> String {
        format!(
            "std_msgs/Header header\nPose pose\n{SEP}{HEADER}{SEP}{TIME}{SEP}MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n{SEP}MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n{SEP}MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
        )
    }

    /// `nav_msgs/msg/Odometry`.
    pub fn odometry() -> String {
        format!(
            "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n{SEP}{HEADER}{SEP}{TIME}{SEP}MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance\n{SEP}MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n{SEP}MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n{SEP}MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n{SEP}MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n{SEP}MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular\n{SEP}MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
        )
    }

    /// `std_msgs/msg/String`.
    pub fn string() -> String {
        "string data\n".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The in-place view reads what serde's decode reads, on well-formed
    /// messages (empty arrays, odd name lengths, both byte orders) and on
    /// thousands of damaged ones: whenever decode succeeds, the view parses
    /// and gives the same stamp, names and numbers.
    #[test]
    fn joint_state_view_agrees_with_decode() {
        let shapes: [(&[&str], usize, usize); 4] = [
            (&["a", "hip_pitch", "knee"], 3, 3),
            (&["x"], 1, 0),
            (&[], 0, 0),
            (&["left_joint_0", "r"], 2, 2),
        ];
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        let mut compared = 0;
        for (names, np, nv) in shapes {
            let js = JointState {
                header: Header {
                    stamp: Time { sec: 12, nanosec: 345 },
                    frame_id: "base".into(),
                },
                name: names.iter().map(|n| n.to_string()).collect(),
                position: (0..np).map(|k| k as f64 * 0.25 - 1.0).collect(),
                velocity: (0..nv).map(|k| -(k as f64)).collect(),
                effort: vec![],
            };
            let good = encode(&js).unwrap();
            let mut big = vec![0x00, 0x00, 0x00, 0x00];
            cdr_encoding::to_writer::<_, BigEndian, _>(&mut big, &js).unwrap();
            for bytes in [good.clone(), big] {
                let v = JointStateView::parse(&bytes).unwrap();
                let got: Vec<&str> = v.names().map(|n| n.unwrap()).collect();
                assert_eq!(got, names);
                assert_eq!(v.lens(), [np, nv, 0]);
                assert_eq!((0..np).map(|k| v.position(k)).collect::<Vec<_>>(), js.position);
                assert_eq!((0..nv).map(|k| v.velocity(k)).collect::<Vec<_>>(), js.velocity);
                assert_eq!(v.stamp, js.header.stamp);
            }
            for _ in 0..2000 {
                let mut b = good.clone();
                match next() % 3 {
                    0 => b.truncate((next() as usize) % (b.len() + 1)),
                    _ => {
                        let at = (next() as usize) % b.len();
                        b[at] = next() as u8;
                    }
                }
                let (Ok(d), view) = (decode::<JointState>(&b), JointStateView::parse(&b)) else {
                    continue;
                };
                let v = view.expect("the view parses whatever decode reads");
                let got: Vec<&str> = v.names().map(|n| n.unwrap()).collect();
                assert_eq!(got, d.name.iter().map(String::as_str).collect::<Vec<_>>());
                assert_eq!(v.lens(), [d.position.len(), d.velocity.len(), d.effort.len()]);
                let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
                assert!((0..d.position.len()).all(|k| same(v.position(k), d.position[k])));
                assert!((0..d.velocity.len()).all(|k| same(v.velocity(k), d.velocity[k])));
                assert_eq!(v.stamp, d.header.stamp);
                compared += 1;
            }
        }
        assert!(compared > 1000, "{compared} damaged messages that still decode");
    }

    /// The in-place `TFMessage` view reads what serde's decode reads: on
    /// well-formed messages (no transform, empty and odd-length frame ids,
    /// both byte orders) the same transforms; on thousands of damaged ones
    /// (truncated, a byte changed, a non-UTF-8 frame id) it parses exactly
    /// when decode succeeds, and then gives the same values, bit for bit.
    #[test]
    fn tf_message_view_agrees_with_decode() {
        let transform = |parent: &str, child: &str, k: f64| TransformStamped {
            header: Header {
                stamp: Time {
                    sec: 7 + k as i32,
                    nanosec: 123_456,
                },
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            transform: Transform {
                translation: Vector3 {
                    x: 0.5 * k,
                    y: -1.25,
                    z: 0.75 + k,
                },
                rotation: Quaternion {
                    x: 0.1,
                    y: -0.2 * k,
                    z: 0.3,
                    w: 0.9,
                },
            },
        };
        let messages = [
            TfMessage { transforms: vec![] },
            TfMessage {
                transforms: vec![transform("world", "pelvis", 1.0)],
            },
            TfMessage {
                transforms: vec![
                    transform("odom", "base_link", 0.0),
                    transform("", "a", 2.0),
                    transform("base_link", "left_hip_pitch_link", 3.0),
                ],
            },
        ];
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        let same = |v: &TfMessageView<'_>, d: &TfMessage| {
            let bits = |t: &Transform| {
                let (p, q) = (t.translation, t.rotation);
                [p.x, p.y, p.z, q.x, q.y, q.z, q.w].map(f64::to_bits)
            };
            v.len() == d.transforms.len()
                && v.transforms().count() == d.transforms.len()
                && v.transforms().zip(&d.transforms).all(|(a, b)| {
                    a.stamp == b.header.stamp
                        && a.frame_id == b.header.frame_id
                        && a.child_frame_id == b.child_frame_id
                        && bits(&a.transform) == bits(&b.transform)
                })
        };
        let (mut decoded, mut refused) = (0, 0);
        for msg in &messages {
            let good = encode(msg).unwrap();
            let mut big = vec![0x00, 0x00, 0x00, 0x00];
            cdr_encoding::to_writer::<_, BigEndian, _>(&mut big, msg).unwrap();
            for bytes in [&good, &big] {
                let v = TfMessageView::parse(bytes).unwrap();
                assert!(same(&v, msg));
            }
            for _ in 0..3000 {
                let mut b = if next() % 2 == 0 { good.clone() } else { big.clone() };
                match next() % 4 {
                    0 => b.truncate((next() as usize) % (b.len() + 1)),
                    1 => {
                        // a frame id byte made invalid UTF-8, or any byte
                        let at = (next() as usize) % b.len();
                        b[at] = 0xff;
                    }
                    _ => {
                        let at = (next() as usize) % b.len();
                        b[at] = next() as u8;
                    }
                }
                match (decode::<TfMessage>(&b), TfMessageView::parse(&b)) {
                    (Ok(d), Ok(v)) => {
                        assert!(same(&v, &d), "{b:?}");
                        decoded += 1;
                    }
                    (Err(_), Err(_)) => refused += 1,
                    (d, v) => panic!("decode {:?} but view {:?} on {b:?}", d.map(|_| ()), v.map(|_| ())),
                }
            }
        }
        assert!(decoded > 1000 && refused > 1000, "{decoded} decoded, {refused} refused");
    }

    /// The in-place pose views read what serde's decode reads, PoseStamped
    /// and Odometry alike: on thousands of damaged messages they parse
    /// exactly when decode succeeds, with the same values, bit for bit.
    #[test]
    fn stamped_pose_views_agree_with_decode() {
        let header = Header {
            stamp: Time { sec: 3, nanosec: 99 },
            frame_id: "odom".into(),
        };
        let pose = Pose {
            position: Vector3 {
                x: 1.0,
                y: -2.0,
                z: 0.5,
            },
            orientation: Quaternion {
                x: 0.1,
                y: 0.2,
                z: -0.3,
                w: 0.9,
            },
        };
        let stamped = PoseStamped {
            header: header.clone(),
            pose,
        };
        let odometry = Odometry {
            header,
            child_frame_id: "base_link".into(),
            pose: PoseWithCovariance {
                pose,
                covariance: Covariance36([0.25; 36]),
            },
            twist: TwistWithCovariance::default(),
        };
        let bits = |p: &Pose| {
            let (a, q) = (p.position, p.orientation);
            [a.x, a.y, a.z, q.x, q.y, q.z, q.w].map(f64::to_bits)
        };
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        let (mut decoded, mut refused) = (0, 0);
        for (good, odom) in [(encode(&stamped).unwrap(), false), (encode(&odometry).unwrap(), true)] {
            for _ in 0..3000 {
                let mut b = good.clone();
                let at = (next() as usize) % b.len();
                match next() % 3 {
                    0 => b.truncate(at),
                    1 => b[at] = 0xff,
                    _ => b[at] = next() as u8,
                }
                let (d, v) = if odom {
                    let d = decode::<OdometryPose>(&b).map(|m| (m.header, m.child_frame_id, m.pose));
                    (d, StampedPoseView::parse_odometry(&b))
                } else {
                    let d = decode::<PoseStamped>(&b).map(|m| (m.header, String::new(), m.pose));
                    (d, StampedPoseView::parse_pose_stamped(&b))
                };
                match (d, v) {
                    (Ok((h, child, p)), Ok(v)) => {
                        assert_eq!(
                            (v.stamp, v.frame_id, v.child_frame_id),
                            (h.stamp, &*h.frame_id, &*child)
                        );
                        assert_eq!(bits(&v.pose), bits(&p));
                        decoded += 1;
                    }
                    (Err(_), Err(_)) => refused += 1,
                    (d, v) => panic!("decode {:?} but view {:?} on {b:?}", d.map(|_| ()), v.map(|_| ())),
                }
            }
        }
        assert!(decoded > 1000 && refused > 1000, "{decoded} decoded, {refused} refused");
    }

    /// Bytes of a JointState laid out by hand from the CDR rules (not by the
    /// encoder under test): header stamp 1.5 s, frame "a", names ["j1"],
    /// position [2.0], no velocity/effort.
    fn hand_made_joint_state() -> Vec<u8> {
        let mut b = vec![0x00, 0x01, 0x00, 0x00];
        b.extend(1i32.to_le_bytes()); // sec            @0
        b.extend(500_000_000u32.to_le_bytes()); // nanosec @4
        b.extend(2u32.to_le_bytes()); // frame_id len   @8
        b.extend(b"a\0"); //                            @12..14
        b.extend([0, 0]); // pad to 16
        b.extend(1u32.to_le_bytes()); // name count     @16
        b.extend(3u32.to_le_bytes()); // "j1" len       @20
        b.extend(b"j1\0"); //                           @24..27
        b.extend([0]); // pad to 28
        b.extend(1u32.to_le_bytes()); // position count @28
        b.extend(2.0f64.to_le_bytes()); // aligned 8    @32
        b.extend(0u32.to_le_bytes()); // velocity count @40
        b.extend(0u32.to_le_bytes()); // effort count   @44
        b
    }

    #[test]
    fn decodes_hand_made_joint_state() {
        let bytes = hand_made_joint_state();
        let js: JointState = decode(&bytes).unwrap();
        assert_eq!(
            js.header.stamp,
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(js.header.frame_id, "a");
        assert_eq!(js.name, vec!["j1"]);
        assert_eq!(js.position, vec![2.0]);
        assert!(js.velocity.is_empty());
        // and the encoder reproduces the hand-made bytes exactly
        assert_eq!(encode(&js).unwrap(), bytes);
    }

    #[test]
    fn huge_lengths_fail_without_allocating() {
        // name count = 0xFFFF_FFFF with a few bytes left
        let mut bytes = hand_made_joint_state();
        bytes[4 + 16..4 + 20].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode::<JointState>(&bytes).is_err());
        // string length = 0xFFFF_FFF0
        let mut bytes = hand_made_joint_state();
        bytes[4 + 20..4 + 24].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
        assert!(decode::<JointState>(&bytes).is_err());
        // position count huge
        let mut bytes = hand_made_joint_state();
        bytes[4 + 28..4 + 32].copy_from_slice(&0x7FFF_FFFFu32.to_le_bytes());
        assert!(decode::<JointState>(&bytes).is_err());
        // truncated anywhere: an error, never a panic
        let full = hand_made_joint_state();
        for n in 0..full.len() {
            assert!(decode::<JointState>(&full[..n]).is_err(), "prefix {n}");
        }
    }

    #[test]
    fn big_endian_and_bad_encapsulation() {
        let js = JointState {
            name: vec!["x".into()],
            position: vec![1.25],
            ..Default::default()
        };
        let mut be = vec![0x00, 0x00, 0x00, 0x00];
        cdr_encoding::to_writer::<_, BigEndian, _>(&mut be, &js).unwrap();
        let back: JointState = decode(&be).unwrap();
        assert_eq!(back.position, vec![1.25]);
        be[1] = 0x07; // XCDR2
        assert!(decode::<JointState>(&be).is_err());
    }

    #[test]
    fn tf_pose_odometry_round_trip() {
        let tf = TfMessage {
            transforms: vec![TransformStamped {
                header: Header {
                    stamp: Time { sec: 3, nanosec: 7 },
                    frame_id: "world".into(),
                },
                child_frame_id: "pelvis".into(),
                transform: Transform {
                    translation: Vector3 { x: 1.0, y: 2.0, z: 3.0 },
                    rotation: Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: 0.6,
                        w: 0.8,
                    },
                },
            }],
        };
        let b = encode(&tf).unwrap();
        assert_eq!(decode::<TfMessage>(&b).unwrap(), tf);

        let odom = Odometry {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: "odom".into(),
            },
            child_frame_id: "base".into(),
            pose: PoseWithCovariance {
                pose: Pose {
                    position: Vector3 { x: 4.0, y: 5.0, z: 6.0 },
                    orientation: Quaternion::default(),
                },
                covariance: Covariance36([0.5; 36]),
            },
            twist: TwistWithCovariance::default(),
        };
        let b = encode(&odom).unwrap();
        let prefix: OdometryPose = decode(&b).unwrap();
        assert_eq!(prefix.pose, odom.pose.pose);
        assert_eq!(prefix.child_frame_id, "base");
        assert_eq!(decode::<Odometry>(&b).unwrap(), odom);
    }

    #[test]
    fn time_conversions() {
        assert_eq!(Time::from_nanos(1_500_000_001).to_nanos(), Some(1_500_000_001));
        assert_eq!(Time::default().to_nanos(), None);
        assert_eq!(Time { sec: -1, nanosec: 0 }.to_nanos(), None);
        assert_eq!(
            Time {
                sec: 1,
                nanosec: 1_000_000_000
            }
            .to_nanos(),
            None
        );
        assert_eq!(normalize_type_name("sensor_msgs/JointState"), type_names::JOINT_STATE);
        assert_eq!(normalize_type_name(type_names::JOINT_STATE), type_names::JOINT_STATE);
        for name in [
            "sensor_msgs/JointState",
            "sensor_msgs/msg/JointState",
            "sensor_msgs/srv/JointState",
            "sensor_msgs/JointStates",
            "sensor/JointState",
            "JointState",
            "sensor_msgs/msg/JointState/x",
            "",
        ] {
            let want = normalize_type_name(name) == type_names::JOINT_STATE;
            assert_eq!(is_type_name(name, type_names::JOINT_STATE), want, "{name}");
        }
    }
}
