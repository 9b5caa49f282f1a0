//! MCAP output (zstd chunks) that opens in Foxglove:
//!
//! - `/rmp/state`: JSON (`jsonschema` schema `rmp.State`), one message per
//!   reduced sample at the joint-state message's log time. Plain numbers, so
//!   the Plot panel plots e.g. `/rmp/state.cop.x`.
//! - `/rmp/scene`: `foxglove.SceneUpdate` (JSON): the reaction-mass ellipsoid
//!   as a sphere primitive sized twice the semi-axes and posed on the principal
//!   axes at the CoM, CoM and CoP markers, and the CoP → CoM leg as a line, in
//!   the world frame (Figs. 1 and 4 of the chapter).
//! - A metadata record `rmp` with the tool version, the URDF's SHA-256 and
//!   the topics used ([`RunInfo`]).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use serde::Serialize;
use serde_json::{json, Value};

use crate::error::{ReduceError, Result};
use crate::output::{AtomicFile, RunInfo, Sink};
use crate::fields::{state_schema, write_state_json};
use crate::record::RmpRecord;

/// Topic of the RMP states.
pub const STATE_TOPIC: &str = "/rmp/state";
/// Topic of the 3D scene.
pub const SCENE_TOPIC: &str = "/rmp/scene";

/// `{sec, nsec}`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Stamp {
    /// Seconds.
    pub sec: u64,
    /// Nanoseconds.
    pub nsec: u32,
}

impl Stamp {
    /// From nanoseconds.
    pub fn from_nanos(ns: u64) -> Self {
        Stamp {
            sec: ns / 1_000_000_000,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

impl From<&nalgebra::Vector3<f64>> for Xyz {
    fn from(v: &nalgebra::Vector3<f64>) -> Self {
        Xyz {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

#[derive(Debug, Clone, Copy, Serialize)]
struct Xyzw {
    x: f64,
    y: f64,
    z: f64,
    w: f64,
}

impl From<&nalgebra::UnitQuaternion<f64>> for Xyzw {
    fn from(q: &nalgebra::UnitQuaternion<f64>) -> Self {
        Xyzw {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }
    }
}

// ---- foxglove.SceneUpdate ----

fn number(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

fn vector3(description: &str, unit: &str) -> Value {
    json!({"type": "object", "description": description, "properties": {
        "x": number(unit), "y": number(unit), "z": number(unit)}, "required": ["x", "y", "z"]})
}

fn quaternion(description: &str) -> Value {
    json!({"type": "object", "description": description, "properties": {
        "x": number("x"), "y": number("y"), "z": number("z"), "w": number("w")}, "required": ["x", "y", "z", "w"]})
}

fn time(description: &str) -> Value {
    json!({"type": "object", "title": "time", "description": description, "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}, "required": ["sec", "nsec"]})
}

#[derive(Debug, Clone, Copy, Serialize)]
struct Color {
    r: f64,
    g: f64,
    b: f64,
    a: f64,
}

#[derive(Debug, Clone, Copy, Serialize)]
struct PoseMsg {
    position: Xyz,
    orientation: Xyzw,
}

#[derive(Debug, Clone, Copy, Serialize)]
struct Sphere {
    pose: PoseMsg,
    size: Xyz,
    color: Color,
}

#[derive(Debug, Clone, Serialize)]
struct Line {
    #[serde(rename = "type")]
    kind: u8,
    pose: PoseMsg,
    thickness: f64,
    scale_invariant: bool,
    points: [Xyz; 2],
    color: Color,
    colors: [Color; 0],
    indices: [u32; 0],
}

#[derive(Debug, Clone, Serialize)]
struct Entity<'a> {
    timestamp: Stamp,
    frame_id: &'a str,
    id: &'static str,
    lifetime: Stamp,
    frame_locked: bool,
    metadata: [(); 0],
    arrows: [(); 0],
    cubes: [(); 0],
    spheres: [Sphere; 3],
    cylinders: [(); 0],
    lines: [Line; 1],
    triangles: [(); 0],
    texts: [(); 0],
    models: [(); 0],
}

#[derive(Debug, Clone, Serialize)]
struct SceneUpdate<'a> {
    deletions: [(); 0],
    entities: [Entity<'a>; 1],
}

fn scene<'a>(r: &RmpRecord, frame: &'a str) -> SceneUpdate<'a> {
    let identity = Xyzw {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };
    let at = |p: &nalgebra::Vector3<f64>| PoseMsg {
        position: p.into(),
        orientation: identity,
    };
    let ellipsoid = Sphere {
        pose: PoseMsg {
            position: (&r.com).into(),
            orientation: (&r.orientation).into(),
        },
        size: (&(2.0 * r.semi_axes)).into(),
        color: Color {
            r: 0.2,
            g: 0.75,
            b: 0.3,
            a: 0.45,
        },
    };
    let com = Sphere {
        pose: at(&r.com),
        size: Xyz {
            x: 0.04,
            y: 0.04,
            z: 0.04,
        },
        color: Color {
            r: 0.95,
            g: 0.85,
            b: 0.1,
            a: 1.0,
        },
    };
    let cop = Sphere {
        pose: at(&r.cop),
        size: Xyz {
            x: 0.04,
            y: 0.04,
            z: 0.04,
        },
        color: Color {
            r: 0.9,
            g: 0.15,
            b: 0.1,
            a: 1.0,
        },
    };
    let leg = Line {
        kind: 0, // LINE_STRIP
        pose: at(&nalgebra::Vector3::zeros()),
        thickness: 0.01,
        scale_invariant: false,
        points: [(&r.cop).into(), (&r.com).into()],
        color: Color {
            r: 0.15,
            g: 0.3,
            b: 0.9,
            a: 1.0,
        },
        colors: [],
        indices: [],
    };
    SceneUpdate {
        deletions: [],
        entities: [Entity {
            timestamp: Stamp::from_nanos(r.stamp),
            frame_id: frame,
            id: "rmp",
            lifetime: Stamp { sec: 0, nsec: 0 },
            frame_locked: false,
            metadata: [],
            arrows: [],
            cubes: [],
            spheres: [ellipsoid, com, cop],
            cylinders: [],
            lines: [leg],
            triangles: [],
            texts: [],
            models: [],
        }],
    }
}

fn color_schema() -> Value {
    json!({"title": "foxglove.Color", "type": "object", "properties": {
        "r": number("Red value between 0 and 1"), "g": number("Green value between 0 and 1"),
        "b": number("Blue value between 0 and 1"), "a": number("Alpha value between 0 and 1")},
        "required": ["r", "g", "b", "a"]})
}

fn pose_schema() -> Value {
    json!({"title": "foxglove.Pose", "type": "object", "properties": {
        "position": vector3("Point denoting position in 3D space", "m"),
        "orientation": quaternion("Quaternion denoting orientation in 3D space")},
        "required": ["position", "orientation"]})
}

fn array_of(items: Value, description: &str) -> Value {
    json!({"type": "array", "items": items, "description": description})
}

/// The JSON schema of `foxglove.SceneUpdate`, restricted to the primitives
/// `rmp-cli` writes (spheres and lines; the other primitive arrays are empty).
pub fn scene_schema() -> Value {
    let sphere = json!({"title": "foxglove.SpherePrimitive", "type": "object", "properties": {
        "pose": pose_schema(), "size": vector3("Size (diameter) of the sphere along each axis", "m"),
        "color": color_schema()}, "required": ["pose", "size", "color"]});
    let point = json!({"title": "foxglove.Point3", "type": "object", "properties": {
        "x": number("x"), "y": number("y"), "z": number("z")}, "required": ["x", "y", "z"]});
    let line = json!({"title": "foxglove.LinePrimitive", "type": "object", "properties": {
        "type": {"title": "foxglove.LineType", "oneOf": [
            {"title": "LINE_STRIP", "const": 0}, {"title": "LINE_LOOP", "const": 1}, {"title": "LINE_LIST", "const": 2}]},
        "pose": pose_schema(),
        "thickness": number("Line thickness"),
        "scale_invariant": {"type": "boolean"},
        "points": array_of(point, "Points along the line"),
        "color": color_schema(),
        "colors": array_of(color_schema(), "Per-point colors"),
        "indices": array_of(json!({"type": "integer", "minimum": 0}), "Indices into points")},
        "required": ["type", "pose", "thickness", "scale_invariant", "points", "color", "colors", "indices"]});
    let anything = json!({"type": "object"});
    let kv = json!({"title": "foxglove.KeyValuePair", "type": "object", "properties": {
        "key": {"type": "string"}, "value": {"type": "string"}}, "required": ["key", "value"]});
    let duration = json!({"type": "object", "title": "duration", "properties": {
        "sec": {"type": "integer"}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}});
    let entity = json!({"title": "foxglove.SceneEntity", "type": "object", "properties": {
        "timestamp": time("Timestamp of the entity"),
        "frame_id": {"type": "string"},
        "id": {"type": "string"},
        "lifetime": duration,
        "frame_locked": {"type": "boolean"},
        "metadata": array_of(kv, "Metadata"),
        "arrows": array_of(anything.clone(), "Arrow primitives"),
        "cubes": array_of(anything.clone(), "Cube primitives"),
        "spheres": array_of(sphere, "Sphere primitives"),
        "cylinders": array_of(anything.clone(), "Cylinder primitives"),
        "lines": array_of(line, "Line primitives"),
        "triangles": array_of(anything.clone(), "Triangle list primitives"),
        "texts": array_of(anything.clone(), "Text primitives"),
        "models": array_of(anything, "Model primitives")},
        "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows", "cubes",
                     "spheres", "cylinders", "lines", "triangles", "texts", "models"]});
    let deletion = json!({"title": "foxglove.SceneEntityDeletion", "type": "object", "properties": {
        "timestamp": time("Timestamp of the deletion"),
        "type": {"oneOf": [{"title": "MATCHING_ID", "const": 0}, {"title": "ALL", "const": 1}]},
        "id": {"type": "string"}}, "required": ["timestamp", "type", "id"]});
    json!({
        "title": "foxglove.SceneUpdate",
        "description": "An update to the entities displayed in a 3D scene",
        "type": "object",
        "properties": {
            "deletions": array_of(deletion, "Scene entities to delete"),
            "entities": array_of(entity, "Scene entities to add or replace"),
        },
        "required": ["deletions", "entities"]
    })
}

/// Writes `/rmp/state` and `/rmp/scene` to an MCAP file, atomically.
pub struct McapSink {
    writer: mcap::Writer<BufWriter<File>>,
    out: AtomicFile,
    state: u16,
    scene: u16,
    sequence: u32,
    buf: Vec<u8>,
}

impl McapSink {
    /// Starts writing `dest` (as a temporary file until [`Sink::finish`]).
    ///
    /// # Errors
    /// The file cannot be created.
    pub fn create(dest: &Path) -> Result<Self> {
        let mut out = AtomicFile::create(dest)?;
        let file = out.take_file()?;
        let mcap_err = |what: &str| {
            let what = what.to_string();
            move |e: mcap::McapError| ReduceError::Output(format!("{what}: {e}"))
        };
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // zstd level 1: the JSON states compress ~10x anyway, at ~2x the speed of level 3
            .compression_level(1)
            .library(format!("rmp-cli/{}", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(mcap_err("cannot start the MCAP output"))?;
        let state_schema = writer.add_schema(
            "rmp.State",
            "jsonschema",
            state_schema().to_string().as_bytes(),
        ).map_err(mcap_err("writing the state schema"))?;
        let scene_schema = writer.add_schema(
            "foxglove.SceneUpdate",
            "jsonschema",
            scene_schema().to_string().as_bytes(),
        ).map_err(mcap_err("writing the scene schema"))?;
        let state = writer.add_channel(state_schema, STATE_TOPIC, "json", &BTreeMap::new())
            .map_err(mcap_err("writing the state channel"))?;
        let scene = writer.add_channel(scene_schema, SCENE_TOPIC, "json", &BTreeMap::new())
            .map_err(mcap_err("writing the scene channel"))?;
        Ok(Self {
            writer,
            out,
            state,
            scene,
            sequence: 0,
            buf: Vec::with_capacity(4096),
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
        write_state_json(record, &mut self.buf);
        self.writer
            .write_to_known_channel(&header(self.state, self.sequence), &self.buf)
            .map_err(|e| ReduceError::Output(format!("writing /rmp/state: {e}")))?;
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, &scene(record, frame))
            .map_err(|e| ReduceError::Output(format!("encoding JSON: {e}")))?;
        self.writer
            .write_to_known_channel(&header(self.scene, self.sequence), &self.buf)
            .map_err(|e| ReduceError::Output(format!("writing /rmp/scene: {e}")))?;
        self.sequence = self.sequence.wrapping_add(1);
        Ok(())
    }

    fn finish(self, info: &RunInfo) -> Result<()> {
        let McapSink {
            mut writer, out, ..
        } = self;
        let mcap_err = |what: &'static str| move |e: mcap::McapError| ReduceError::Output(format!("{what}: {e}"));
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

    /// Serialized messages carry every field the schemas require.
    #[test]
    fn messages_match_their_schemas() {
        let rec = RmpRecord {
            log_time: 5,
            stamp: 1_500_000_000,
            mass: 10.0,
            com: nalgebra::Vector3::new(0.0, 0.0, 0.5),
            cop: nalgebra::Vector3::new(0.01, 0.0, 0.0),
            inertia: nalgebra::Matrix3::identity(),
            semi_axes: nalgebra::Vector3::new(0.5, 0.3, 0.2),
            axes: nalgebra::Matrix3::identity(),
            orientation: nalgebra::UnitQuaternion::identity(),
            leg_length: 0.5,
            theta: 1.5,
            phi: 0.0,
            coordinates: [0.0; 11],
            angular_momentum: nalgebra::Vector3::zeros(),
        };
        let mut bytes = Vec::new();
        write_state_json(&rec, &mut bytes);
        let state: Value = serde_json::from_slice(&bytes).unwrap();
        for key in state_schema()["required"].as_array().unwrap() {
            assert!(state.get(key.as_str().unwrap()).is_some(), "{key}");
        }
        assert_eq!(state["timestamp"]["sec"], 1);
        assert_eq!(state["timestamp"]["nsec"], 500_000_000);
        let sc: Value = serde_json::to_value(scene(&rec, "world")).unwrap();
        let entity_schema = &scene_schema()["properties"]["entities"]["items"];
        for key in entity_schema["required"].as_array().unwrap() {
            assert!(
                sc["entities"][0].get(key.as_str().unwrap()).is_some(),
                "{key}"
            );
        }
        assert_eq!(sc["entities"][0]["spheres"][0]["size"]["x"], 1.0);
        assert_eq!(sc["entities"][0]["lines"][0]["type"], 0);
        assert_eq!(sc["entities"][0]["frame_id"], "world");
    }
}
