//! MCAP output (zstd chunks) that opens in Foxglove:
//!
//! - `/rmp/state`: `rmp.State` in protobuf ([`protobuf`](super::protobuf),
//!   its `FileDescriptorSet` as the schema) or, with
//!   [`StateEncoding::Json`], JSON (`jsonschema` schema `rmp.State`); one
//!   message per reduced sample at the joint-state message's log time, the
//!   same structure and names in both, so the Plot panel plots e.g.
//!   `/rmp/state.cop.x`.
//! - `/rmp/scene`: `foxglove.SceneUpdate` in protobuf, with the official
//!   schema and types of the `foxglove` crate: the reaction-mass ellipsoid
//!   as a sphere primitive sized twice the semi-axes and posed on the principal
//!   axes at the CoM, CoM and CoP markers, and the CoP → CoM leg as a line, in
//!   the world frame (Figs. 1 and 4 of the chapter).
//! - A metadata record `rmp` with the tool version, the URDF's SHA-256 and
//!   the topics used ([`RunInfo`]).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use foxglove::messages::{
    Color, Duration, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp,
    Vector3,
};
use foxglove::Encode;

use crate::error::{ReduceError, Result};
use crate::fields::{state_schema, write_state_json};
use crate::output::protobuf::{state_descriptor_set, write_state_protobuf, STATE_MESSAGE};
use crate::output::{AtomicFile, RunInfo, Sink};
use crate::record::RmpRecord;

/// Topic of the RMP states.
pub const STATE_TOPIC: &str = "/rmp/state";
/// Topic of the 3D scene.
pub const SCENE_TOPIC: &str = "/rmp/scene";

fn vector3(v: &nalgebra::Vector3<f64>) -> Vector3 {
    Vector3 { x: v.x, y: v.y, z: v.z }
}

fn point3(v: &nalgebra::Vector3<f64>) -> Point3 {
    Point3 { x: v.x, y: v.y, z: v.z }
}

/// A pose at `p` with axes `q`.
fn pose(p: &nalgebra::Vector3<f64>, q: &nalgebra::UnitQuaternion<f64>) -> Option<Pose> {
    let q = q.as_ref();
    Some(Pose {
        position: Some(vector3(p)),
        orientation: Some(Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }),
    })
}

/// The sample time as a Foxglove timestamp (saturating past the year 2106).
fn timestamp(ns: u64) -> Timestamp {
    match u32::try_from(ns / 1_000_000_000) {
        Ok(sec) => Timestamp::new(sec, (ns % 1_000_000_000) as u32),
        Err(_) => Timestamp::MAX,
    }
}

const MARKER_DIAMETER: f64 = 0.04;
const ELLIPSOID_COLOR: Color = Color {
    r: 0.2,
    g: 0.75,
    b: 0.3,
    a: 0.45,
};
const COM_COLOR: Color = Color {
    r: 0.95,
    g: 0.85,
    b: 0.1,
    a: 1.0,
};
const COP_COLOR: Color = Color {
    r: 0.9,
    g: 0.15,
    b: 0.1,
    a: 1.0,
};
/// The force plates' CoP: white, beside the red kinematic one.
const MEASURED_COP_COLOR: Color = Color {
    r: 0.95,
    g: 0.95,
    b: 0.95,
    a: 1.0,
};
const LEG_COLOR: Color = Color {
    r: 0.15,
    g: 0.3,
    b: 0.9,
    a: 1.0,
};

/// The scene of one sample: the ellipsoid (a sphere primitive sized twice the
/// semi-axes, posed on the principal axes at the CoM), CoM and CoP markers,
/// the force plates' CoP (when measured) and the leg CoP → CoM as a line,
/// in `frame`. Updates `scene` in place, so
/// that its vectors and strings keep their capacity from sample to sample.
fn update_scene(scene: &mut SceneUpdate, r: &RmpRecord, frame: &str) {
    let identity = nalgebra::UnitQuaternion::identity();
    let marker = |p, color| SpherePrimitive {
        pose: pose(p, &identity),
        size: Some(Vector3 {
            x: MARKER_DIAMETER,
            y: MARKER_DIAMETER,
            z: MARKER_DIAMETER,
        }),
        color: Some(color),
    };
    if scene.entities.is_empty() {
        scene.entities.push(SceneEntity {
            id: "rmp".into(),
            lifetime: Some(Duration::new(0, 0)),
            ..Default::default()
        });
    }
    let entity = &mut scene.entities[0];
    entity.timestamp = Some(timestamp(r.stamp));
    if entity.frame_id != frame {
        entity.frame_id.clear();
        entity.frame_id.push_str(frame);
    }
    entity.spheres.clear();
    entity.spheres.extend([
        SpherePrimitive {
            pose: pose(&r.com, &r.orientation),
            size: Some(vector3(&(2.0 * r.semi_axes))),
            color: Some(ELLIPSOID_COLOR),
        },
        marker(&r.com, COM_COLOR),
        marker(&r.cop, COP_COLOR),
    ]);
    if r.measured_cop.iter().all(|x| x.is_finite()) {
        entity.spheres.push(marker(&r.measured_cop, MEASURED_COP_COLOR));
    }
    if entity.lines.is_empty() {
        entity.lines.push(LinePrimitive {
            r#type: foxglove::messages::line_primitive::Type::LineStrip as i32,
            pose: pose(&nalgebra::Vector3::zeros(), &identity),
            thickness: 0.01,
            color: Some(LEG_COLOR),
            ..Default::default()
        });
    }
    let leg = &mut entity.lines[0];
    leg.points.clear();
    leg.points.extend([point3(&r.cop), point3(&r.com)]);
}

/// An MCAP writer error while doing `what`.
fn mcap_err(what: &'static str) -> impl Fn(mcap::McapError) -> ReduceError {
    move |e| ReduceError::Output(format!("{what}: {e}"))
}

/// The message encoding of `/rmp/state`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StateEncoding {
    /// Protobuf `rmp.State`: a third of the JSON's bytes and no number
    /// formatting, which makes the reduction a quarter faster.
    #[default]
    Protobuf,
    /// JSON, for tools that read JSON messages only.
    Json,
}

/// How the MCAP output is written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McapOptions {
    /// The message encoding of `/rmp/state`.
    pub state_encoding: StateEncoding,
    /// Scenes per second of log time (`/rmp/scene` at most this often; Foxglove
    /// draws its 3D panel at display rate). `0`: no scene.
    pub scene_rate: f64,
    /// zstd level of the chunks.
    pub zstd_level: u32,
    /// Uncompressed chunk size (bytes).
    pub chunk_size: u64,
}

impl Default for McapOptions {
    /// Protobuf states, 60 scenes per second; zstd level 1 and 1 MiB chunks, chosen by
    /// measurement (BENCHMARKS.md, "reduce output").
    fn default() -> Self {
        Self {
            state_encoding: StateEncoding::Protobuf,
            scene_rate: 60.0,
            zstd_level: 1,
            chunk_size: 1 << 20,
        }
    }
}

/// Writes `/rmp/state` and `/rmp/scene` to an MCAP file, atomically.
pub struct McapSink {
    writer: mcap::Writer<BufWriter<File>>,
    out: AtomicFile,
    state: u16,
    encode_state: fn(&RmpRecord, &mut Vec<u8>),
    /// The scene channel, `None` when the scene is off.
    scene: Option<u16>,
    /// Minimum log time between scenes (ns).
    scene_period: u64,
    next_scene: u64,
    sequence: u32,
    scenes: u32,
    buf: Vec<u8>,
    scene_msg: SceneUpdate,
}

impl McapSink {
    /// Starts writing `dest` (as a temporary file until [`Sink::finish`]) with
    /// the default [`McapOptions`].
    ///
    /// # Errors
    /// The file cannot be created.
    pub fn create(dest: &Path) -> Result<Self> {
        Self::create_with(dest, &McapOptions::default())
    }

    /// Starts writing `dest` with `options`.
    ///
    /// # Errors
    /// The file cannot be created; a scene rate that is negative or not finite.
    pub fn create_with(dest: &Path, options: &McapOptions) -> Result<Self> {
        if !(options.scene_rate.is_finite() && options.scene_rate >= 0.0) {
            return Err(ReduceError::InvalidOptions(format!(
                "the scene rate must be a finite number of Hz >= 0, got {}",
                options.scene_rate
            )));
        }
        let mut out = AtomicFile::create(dest)?;
        let file = out.take_file()?;
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.zstd_level)
            .chunk_size(Some(options.chunk_size))
            // zstd in the calling thread (the writer thread of a ThreadedSink):
            // its own worker threads were no faster (BENCHMARKS.md)
            .compression_threads(0)
            .library(format!("rmp/{}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_err("cannot start the MCAP output"))?;
        let (schema_encoding, schema, message_encoding, encode_state): (_, _, _, fn(&RmpRecord, &mut Vec<u8>)) =
            match options.state_encoding {
                StateEncoding::Protobuf => ("protobuf", state_descriptor_set(), "protobuf", write_state_protobuf),
                StateEncoding::Json => (
                    "jsonschema",
                    state_schema().to_string().into_bytes(),
                    "json",
                    write_state_json,
                ),
            };
        let state_schema = writer
            .add_schema(STATE_MESSAGE, schema_encoding, &schema)
            .map_err(mcap_err("writing the state schema"))?;
        let state = writer
            .add_channel(state_schema, STATE_TOPIC, message_encoding, &BTreeMap::new())
            .map_err(mcap_err("writing the state channel"))?;
        let scene = if options.scene_rate > 0.0 {
            let official = SceneUpdate::get_schema()
                .ok_or_else(|| ReduceError::Output("the foxglove crate has no SceneUpdate schema".into()))?;
            let scene_schema = writer
                .add_schema(&official.name, &official.encoding, &official.data)
                .map_err(mcap_err("writing the scene schema"))?;
            let channel = writer
                .add_channel(
                    scene_schema,
                    SCENE_TOPIC,
                    &SceneUpdate::get_message_encoding(),
                    &BTreeMap::new(),
                )
                .map_err(mcap_err("writing the scene channel"))?;
            Some(channel)
        } else {
            None
        };
        Ok(Self {
            writer,
            out,
            state,
            encode_state,
            scene,
            // at least 1 ns, so that a huge rate means every sample
            scene_period: if options.scene_rate > 0.0 {
                (1e9 / options.scene_rate).max(1.0) as u64
            } else {
                0
            },
            next_scene: 0,
            sequence: 0,
            scenes: 0,
            buf: Vec::with_capacity(4096),
            scene_msg: SceneUpdate::default(),
        })
    }
}

impl Sink for McapSink {
    type Output = ();

    fn write(&mut self, record: &RmpRecord, frame: &str) -> Result<()> {
        let header = |channel_id, sequence| mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time: record.log_time,
            publish_time: record.log_time,
        };
        self.buf.clear();
        (self.encode_state)(record, &mut self.buf);
        self.writer
            .write_to_known_channel(&header(self.state, self.sequence), &self.buf)
            .map_err(|e| ReduceError::Output(format!("writing /rmp/state: {e}")))?;
        self.sequence = self.sequence.wrapping_add(1);
        let Some(scene) = self.scene else {
            return Ok(());
        };
        // the first sample, then the first one at least a scene period after the last scene
        if record.log_time < self.next_scene {
            return Ok(());
        }
        self.next_scene = record.log_time.saturating_add(self.scene_period);
        self.buf.clear();
        update_scene(&mut self.scene_msg, record, frame);
        self.scene_msg
            .encode(&mut self.buf)
            .map_err(|e| ReduceError::Output(format!("encoding /rmp/scene: {e}")))?;
        self.writer
            .write_to_known_channel(&header(scene, self.scenes), &self.buf)
            .map_err(|e| ReduceError::Output(format!("writing /rmp/scene: {e}")))?;
        self.scenes = self.scenes.wrapping_add(1);
        Ok(())
    }

    fn finish(self, info: &RunInfo) -> Result<()> {
        let McapSink { mut writer, out, .. } = self;
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "rmp".into(),
                metadata: info.to_map(),
            })
            .map_err(mcap_err("writing the metadata"))?;
        writer.finish().map_err(mcap_err("finishing the MCAP output"))?;
        let file = writer
            .into_inner()
            .into_inner()
            .map_err(|e| ReduceError::io("flushing the MCAP output", e.into_error()))?;
        out.commit(file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message;

    fn record() -> RmpRecord {
        RmpRecord {
            log_time: 5,
            stamp: 1_500_000_000,
            mass: 10.0,
            com: nalgebra::Vector3::new(0.0, 0.0, 0.5),
            measured_force: nalgebra::Vector3::repeat(f64::NAN),
            measured_cop: nalgebra::Vector3::repeat(f64::NAN),
            cop: nalgebra::Vector3::new(0.01, 0.0, 0.0),
            inertia: nalgebra::Matrix3::identity(),
            semi_axes: nalgebra::Vector3::new(0.5, 0.3, 0.2),
            axes: nalgebra::Matrix3::identity(),
            orientation: nalgebra::UnitQuaternion::identity(),
            moment_gap: 0.2,
            leg_length: 0.5,
            theta: 1.5,
            phi: 0.0,
            tilt: nalgebra::Vector2::new(0.02, 0.0),
            coordinates: [0.0; 11],
            angular_momentum: nalgebra::Vector3::zeros(),
            angular_velocity: nalgebra::Vector3::zeros(),
            flight: false,
        }
    }

    /// The scene decodes (prost, from the bytes) to the primitives of the sample.
    #[test]
    fn scene_decodes_to_the_sample() {
        let mut scene = SceneUpdate::default();
        let mut bytes = Vec::new();
        for frame in ["odom", "world"] {
            update_scene(&mut scene, &record(), frame);
            bytes.clear();
            Encode::encode(&scene, &mut bytes).unwrap();
        }
        let back = SceneUpdate::decode(bytes.as_slice()).unwrap();
        assert_eq!(back.entities.len(), 1);
        let e = &back.entities[0];
        assert_eq!(e.frame_id, "world");
        assert_eq!(e.timestamp, Some(Timestamp::new(1, 500_000_000)));
        assert_eq!(e.spheres.len(), 3);
        assert_eq!(e.spheres[0].size, Some(Vector3 { x: 1.0, y: 0.6, z: 0.4 }));
        assert_eq!(
            e.spheres[0].pose.and_then(|p| p.position),
            Some(Vector3 { x: 0.0, y: 0.0, z: 0.5 })
        );
        assert_eq!(e.lines.len(), 1);
        assert_eq!(
            e.lines[0].points,
            vec![
                Point3 {
                    x: 0.01,
                    y: 0.0,
                    z: 0.0
                },
                Point3 { x: 0.0, y: 0.0, z: 0.5 }
            ]
        );
    }

    #[test]
    fn timestamps_saturate() {
        assert_eq!(timestamp(u64::MAX), Timestamp::MAX);
    }
}
