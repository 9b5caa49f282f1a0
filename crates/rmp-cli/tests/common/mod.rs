//! Helpers of the end-to-end tests: running the binary, writing rosbag2-style
//! logs, reading outputs back with the `mcap` crate, and an independent
//! reference for the values (straight from `rmp-core`).
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use rmp_core::algorithm::{center_of_mass, centroidal_momentum_matrix};
use rmp_core::spatial::log_se3;
use rmp_core::{Model, Se3, Workspace};
use rmp_reduce::input::ros_msgs::{self, schemas, type_names};

pub const G: f64 = rmp_reduce::record::GRAVITY;

pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_rmp-cli")
}

pub fn demo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/demo.mcap")
}

pub fn run(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().expect("run rmp-cli")
}

pub fn run_path(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(bin()).args(args).output().expect("run rmp-cli")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every message of an MCAP file: (topic, schema name, log time, data).
pub fn read_all(path: &Path) -> Vec<(String, String, u64, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let schema = m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
            (m.channel.topic.clone(), schema, m.log_time, m.data.into_owned())
        })
        .collect()
}

/// The messages readable before the damage of a cut log (linear scan).
pub fn read_prefix(path: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    let mut out = Vec::new();
    let Ok(stream) = mcap::MessageStream::new(&bytes) else {
        return out;
    };
    for m in stream {
        match m {
            Ok(m) => out.push((m.channel.topic.clone(), m.log_time, m.data.into_owned())),
            Err(_) => break,
        }
    }
    out
}

pub fn metadata(path: &Path) -> BTreeMap<String, String> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let idx = summary
        .metadata_indexes
        .iter()
        .find(|i| i.name == "rmp")
        .expect("rmp metadata");
    mcap::read::metadata(&bytes, idx).unwrap().metadata
}

/// The `/rmp/state` messages of an output, by log time, as JSON values: JSON
/// messages parsed, protobuf ones decoded by `prost-reflect` through the
/// schema in the file and laid out as the JSON message is (NaN as `null`,
/// the timestamp as `sec` / `nsec`).
pub fn states(path: &Path) -> Vec<(u64, serde_json::Value)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/rmp/state")
        .map(|m| {
            let value = match m.channel.message_encoding.as_str() {
                "json" => serde_json::from_slice(&m.data).unwrap(),
                "protobuf" => {
                    let schema = m.channel.schema.as_ref().expect("a schema");
                    assert_eq!(schema.encoding, "protobuf");
                    let pool = prost_reflect::DescriptorPool::decode(&*schema.data).unwrap();
                    let desc = pool.get_message_by_name(&schema.name).unwrap();
                    let msg = prost_reflect::DynamicMessage::decode(desc, &*m.data).unwrap();
                    protobuf_as_json(&prost_reflect::Value::Message(msg))
                }
                other => panic!("/rmp/state encoded as {other}"),
            };
            (m.log_time, value)
        })
        .collect()
}

fn protobuf_as_json(v: &prost_reflect::Value) -> serde_json::Value {
    use prost_reflect::{ReflectMessage, Value as P};
    use serde_json::Value as J;
    match v {
        P::F64(x) => serde_json::Number::from_f64(*x).map_or(J::Null, J::Number),
        P::Bool(b) => J::Bool(*b),
        P::I64(x) => J::from(*x),
        P::I32(x) => J::from(*x),
        P::List(items) => J::Array(items.iter().map(protobuf_as_json).collect()),
        P::Message(m) => {
            let timestamp = m.descriptor().full_name() == "google.protobuf.Timestamp";
            m.descriptor()
                .fields()
                .map(|f| {
                    let name = match (timestamp, f.name()) {
                        (true, "seconds") => "sec",
                        (true, "nanos") => "nsec",
                        (_, name) => name,
                    };
                    (name.to_string(), protobuf_as_json(&m.get_field(&f)))
                })
                .collect::<serde_json::Map<_, _>>()
                .into()
        }
        other => panic!("no such value in rmp.State: {other:?}"),
    }
}

pub fn v3(v: &serde_json::Value) -> Vector3<f64> {
    Vector3::new(
        v["x"].as_f64().unwrap(),
        v["y"].as_f64().unwrap(),
        v["z"].as_f64().unwrap(),
    )
}

/// Joint states of a log, keyed by log time, in model order.
pub fn joint_states(path: &Path, model: &Model) -> BTreeMap<u64, Vec<f64>> {
    let names: Vec<String> = model.joint_names().map(str::to_string).collect();
    read_all(path)
        .into_iter()
        .filter(|(t, ..)| t == "/joint_states")
        .filter_map(|(_, _, lt, d)| {
            let js: ros_msgs::JointState = ros_msgs::decode(&d).ok()?;
            let q: Option<Vec<f64>> = names
                .iter()
                .map(|n| {
                    js.name
                        .iter()
                        .position(|m| m == n)
                        .and_then(|k| js.position.get(k).copied())
                })
                .collect();
            Some((lt, q?))
        })
        .collect()
}

/// A rosbag2-style log writer for tests.
pub struct LogWriter {
    w: mcap::Writer<BufWriter<std::fs::File>>,
    channels: BTreeMap<String, u16>,
    seq: u32,
}

impl LogWriter {
    pub fn create(path: &Path, chunked: bool) -> Self {
        Self::create_with(path, chunked, Some(mcap::Compression::Zstd))
    }

    pub fn create_with(path: &Path, chunked: bool, compression: Option<mcap::Compression>) -> Self {
        let f = BufWriter::new(std::fs::File::create(path).unwrap());
        let w = mcap::WriteOptions::new()
            .profile("ros2")
            .use_chunks(chunked)
            .chunk_size(Some(16 * 1024))
            .compression(compression)
            .create(f)
            .unwrap();
        Self {
            w,
            channels: BTreeMap::new(),
            seq: 0,
        }
    }

    fn channel(&mut self, topic: &str, ty: &str) -> u16 {
        if let Some(&c) = self.channels.get(topic) {
            return c;
        }
        let text = match ty {
            type_names::JOINT_STATE => schemas::joint_state(),
            type_names::TF_MESSAGE => schemas::tf_message(),
            type_names::POSE_STAMPED => schemas::pose_stamped(),
            type_names::ODOMETRY => schemas::odometry(),
            _ => schemas::string(),
        };
        let s = self.w.add_schema(ty, "ros2msg", text.as_bytes()).unwrap();
        let c = self.w.add_channel(s, topic, "cdr", &BTreeMap::new()).unwrap();
        self.channels.insert(topic.to_string(), c);
        c
    }

    pub fn raw(&mut self, topic: &str, ty: &str, log_time: u64, data: &[u8]) {
        let channel_id = self.channel(topic, ty);
        self.seq += 1;
        let h = mcap::records::MessageHeader {
            channel_id,
            sequence: self.seq,
            log_time,
            publish_time: log_time,
        };
        self.w.write_to_known_channel(&h, data).unwrap();
    }

    pub fn joint_state(&mut self, log_time: u64, names: &[String], q: &[f64], qd: Option<&[f64]>) {
        let msg = ros_msgs::JointState {
            header: ros_msgs::Header {
                stamp: ros_msgs::Time::from_nanos(log_time),
                frame_id: String::new(),
            },
            name: names.to_vec(),
            position: q.to_vec(),
            velocity: qd.map(<[f64]>::to_vec).unwrap_or_default(),
            effort: Vec::new(),
        };
        self.raw(
            "/joint_states",
            type_names::JOINT_STATE,
            log_time,
            &ros_msgs::encode(&msg).unwrap(),
        );
    }

    pub fn tf(&mut self, log_time: u64, parent: &str, child: &str, pose: &Se3) {
        let (p, q) = ros_pose(pose);
        let msg = ros_msgs::TfMessage {
            transforms: vec![ros_msgs::TransformStamped {
                header: ros_msgs::Header {
                    stamp: ros_msgs::Time::from_nanos(log_time),
                    frame_id: parent.into(),
                },
                child_frame_id: child.into(),
                transform: ros_msgs::Transform {
                    translation: p,
                    rotation: q,
                },
            }],
        };
        self.raw(
            "/tf",
            type_names::TF_MESSAGE,
            log_time,
            &ros_msgs::encode(&msg).unwrap(),
        );
    }

    pub fn pose_stamped(&mut self, topic: &str, log_time: u64, frame: &str, pose: &Se3) {
        let (p, q) = ros_pose(pose);
        let msg = ros_msgs::PoseStamped {
            header: ros_msgs::Header {
                stamp: ros_msgs::Time::from_nanos(log_time),
                frame_id: frame.into(),
            },
            pose: ros_msgs::Pose {
                position: p,
                orientation: q,
            },
        };
        self.raw(
            topic,
            type_names::POSE_STAMPED,
            log_time,
            &ros_msgs::encode(&msg).unwrap(),
        );
    }

    pub fn odometry(&mut self, topic: &str, log_time: u64, frame: &str, child: &str, pose: &Se3) {
        let (p, q) = ros_pose(pose);
        let msg = ros_msgs::Odometry {
            header: ros_msgs::Header {
                stamp: ros_msgs::Time::from_nanos(log_time),
                frame_id: frame.into(),
            },
            child_frame_id: child.into(),
            pose: ros_msgs::PoseWithCovariance {
                pose: ros_msgs::Pose {
                    position: p,
                    orientation: q,
                },
                ..Default::default()
            },
            twist: Default::default(),
        };
        self.raw(topic, type_names::ODOMETRY, log_time, &ros_msgs::encode(&msg).unwrap());
    }

    pub fn robot_description(&mut self, log_time: u64, urdf: &str) {
        let msg = ros_msgs::RosString { data: urdf.to_string() };
        self.raw(
            "/robot_description",
            type_names::STRING,
            log_time,
            &ros_msgs::encode(&msg).unwrap(),
        );
    }

    pub fn finish(mut self) {
        self.w.finish().unwrap();
    }
}

fn ros_pose(pose: &Se3) -> (ros_msgs::Vector3, ros_msgs::Quaternion) {
    let q = UnitQuaternion::from_matrix(&pose.rotation);
    let p = pose.translation;
    (
        ros_msgs::Vector3 { x: p.x, y: p.y, z: p.z },
        ros_msgs::Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        },
    )
}

pub fn quat(x: f64, y: f64, z: f64, w: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

/// The CoP of a motion given as functions of time, computed independently
/// of `rmp-cli`: centroidal momentum `h_G = A_G(q, T) [v0; q̇]` from
/// `rmp-core`, with `v0`, `q̇` by tiny central differences of the motion, and
/// `k̇_G`, `r̈_G` by central differences with step `h`; then chapter 8.1.
pub fn reference_cop(
    model: &Model,
    q_of: &mut dyn FnMut(f64) -> Vec<f64>,
    base_of: &dyn Fn(f64) -> Se3,
    t: f64,
    h: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let mut ws = Workspace::new(model);
    let mut momentum = |t: f64| -> (Vector3<f64>, Vector3<f64>) {
        let d = 1e-5;
        let (qm, q0, qp) = (q_of(t - d), q_of(t), q_of(t + d));
        let (bm, b0, bp) = (base_of(t - d), base_of(t), base_of(t + d));
        let v0 = (log_se3(&b0.inverse().compose(&bp)) - log_se3(&b0.inverse().compose(&bm))) / (2.0 * d);
        let n = model.nq();
        let mut nu = nalgebra::DVector::zeros(6 + n);
        for k in 0..6 {
            nu[k] = v0[k];
        }
        for j in 0..n {
            nu[6 + j] = (qp[j] - qm[j]) / (2.0 * d);
        }
        let a = centroidal_momentum_matrix(model, &mut ws, &q0, &b0).unwrap().clone();
        let hg = a * nu;
        let com = center_of_mass(model, &mut ws, &q0, &b0).unwrap();
        (Vector3::new(hg[0], hg[1], hg[2]), com)
    };
    let (km, cm) = momentum(t - h);
    let (_k0, c0) = momentum(t);
    let (kp, cp) = momentum(t + h);
    let k_dot = (kp - km) / (2.0 * h);
    let acc = (cp - 2.0 * c0 + cm) / (h * h);
    let m = model.total_mass();
    let f = m * (acc + Vector3::new(0.0, 0.0, G));
    let n = Vector3::z();
    let cop = n.cross(&(k_dot + c0.cross(&f))) / n.dot(&f);
    (cop, c0)
}
