//! The demo log (`rmp-cli simulate`): a synthetic rosbag2-style MCAP log of the shipped
//! humanoid doing a sumo-style motion (chapter Fig. 4): legs wide, a squat
//! that bobs, the pelvis shifting from side to side with a little lean and
//! twist, the waist turning, arms held out and swinging.
//!
//! The pelvis motion and the upper-body joints are analytic (sums of sines);
//! the legs follow from an inverse-kinematics solve per sample (damped
//! Gauss-Newton on the soles' body Jacobians from `rmp-core`) that keeps both
//! soles flat at fixed spots on the floor `z = 0`, so the CoP is meaningful.
//!
//! Topics (rosbag2 conventions: profile `ros2`, schema encoding `ros2msg`,
//! message encoding `cdr`, zstd chunks, a summary with chunk indexes):
//! - `/joint_states` (`sensor_msgs/msg/JointState`) at `--joint-rate`, names in
//!   a fixed shuffled order, positions only (velocities are left to `reduce`);
//! - `/tf` (`tf2_msgs/msg/TFMessage`): `world -> pelvis` at `--tf-rate`, with
//!   a phase offset, so that `reduce` must interpolate;
//! - `/robot_description` (`std_msgs/msg/String`): the URDF, once at the start.
//!
//! The demo log in `crates/rmp-cli/data/demo.mcap` was made with
//! `rmp-cli simulate -o crates/rmp-cli/data/demo.mcap` (the defaults).

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::io::BufWriter;
use std::path::Path;

use nalgebra::{DMatrix, DVector, Vector3};
use rmp_core::algorithm::{forward_kinematics, frame_jacobian, frame_pose};
use rmp_core::spatial::{exp_so3, log_se3};
use rmp_core::{Model, Se3, Workspace};

use crate::error::{ReduceError, Result};
use crate::input::ros_msgs::{self, schemas, type_names};
use crate::output::AtomicFile;

const LEG_JOINTS: [&str; 6] = ["hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll"];
/// Half the distance between the soles (m).
pub const STANCE_HALF_WIDTH: f64 = 0.16;

/// The demo motion failed (a bug in the motion or the shipped model).
fn motion_error(e: impl std::fmt::Display) -> ReduceError {
    ReduceError::Output(format!("the demo motion: {e}"))
}

/// The sumo motion of the shipped humanoid, as functions of time (s).
pub struct SumoMotion {
    model: Model,
    ws: Workspace,
    q: Vec<f64>,
    index: BTreeMap<String, usize>,
    legs: [[usize; 6]; 2],
    soles: [usize; 2],
    sole_targets: [Se3; 2],
}

impl SumoMotion {
    /// Sets up the motion for `Model::humanoid()`.
    ///
    /// # Errors
    /// The model lacks the expected joints or sole frames.
    pub fn new() -> Result<Self> {
        let model = Model::humanoid();
        let index: BTreeMap<String, usize> = model
            .joint_names()
            .enumerate()
            .map(|(i, n)| (n.to_string(), i))
            .collect();
        let leg = |side: &str| -> Result<[usize; 6]> {
            let mut out = [0; 6];
            for (k, j) in LEG_JOINTS.iter().enumerate() {
                let name = format!("{side}_{j}");
                out[k] = *index
                    .get(&name)
                    .ok_or_else(|| motion_error(format!("the humanoid has no joint {name}")))?;
            }
            Ok(out)
        };
        let legs = [leg("left")?, leg("right")?];
        let soles = [
            model.frame_id("left_sole").map_err(motion_error)?,
            model.frame_id("right_sole").map_err(motion_error)?,
        ];
        let mut ws = Workspace::new(&model);
        // where the soles are at the zero pose with the pelvis at the origin
        let zero = vec![0.0; model.nq()];
        forward_kinematics(&model, &mut ws, &zero, &Se3::identity()).map_err(motion_error)?;
        let sole0 = frame_pose(&model, &ws, soles[0]).translation;
        // soles flat on z = 0, wide apart, at the zero pose's x
        let sole_targets = [
            Se3::from_translation(Vector3::new(sole0.x, STANCE_HALF_WIDTH, 0.0)),
            Se3::from_translation(Vector3::new(sole0.x, -STANCE_HALF_WIDTH, 0.0)),
        ];
        let mut q = zero;
        for l in &legs {
            q[l[2]] = -0.4;
            q[l[3]] = 0.8;
            q[l[4]] = -0.4;
        }
        Ok(Self {
            model,
            ws,
            q,
            index,
            legs,
            soles,
            sole_targets,
        })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// World from pelvis at time `t` (analytic).
    pub fn pelvis(t: f64) -> Se3 {
        let w = 2.0 * PI * 0.5; // side-to-side shift at 0.5 Hz
        let x = 0.012 * (w * t).sin();
        let y = 0.06 * (w * t).sin();
        let z = 0.575 + 0.02 * (2.0 * w * t).cos(); // the squat bobs at 1 Hz
        let roll = 0.05 * (w * t).sin();
        let pitch = 0.08 + 0.03 * (2.0 * w * t).sin();
        let yaw = 0.04 * (0.5 * w * t).sin();
        let r = exp_so3(&Vector3::new(0.0, 0.0, yaw))
            * exp_so3(&Vector3::new(0.0, pitch, 0.0))
            * exp_so3(&Vector3::new(roll, 0.0, 0.0));
        Se3::new(r, Vector3::new(x, y, z))
    }

    fn set(&mut self, name: &str, value: f64) {
        if let Some(&i) = self.index.get(name) {
            self.q[i] = value;
        }
    }

    /// The joint positions (model order) at time `t`: analytic upper body,
    /// legs by inverse kinematics (warm-started from the previous call).
    ///
    /// # Errors
    /// The leg IK did not converge.
    pub fn joints(&mut self, t: f64) -> Result<Vec<f64>> {
        let w = 2.0 * PI * 0.5;
        let s = |f: f64, phase: f64| (f * t + phase).sin();
        self.set("waist_yaw", 0.25 * s(w, 0.3));
        self.set("waist_pitch", 0.12 + 0.08 * s(2.0 * w, 0.0));
        self.set("neck_yaw", -0.2 * s(w, 0.3));
        self.set("neck_pitch", 0.1 * s(2.0 * w, 1.0));
        for (side, sign) in [("left", 1.0), ("right", -1.0)] {
            let phase = if sign > 0.0 { 0.0 } else { PI };
            self.set(&format!("{side}_shoulder_pitch"), -0.6 + 0.45 * s(w, phase));
            self.set(&format!("{side}_shoulder_roll"), sign * (1.1 + 0.3 * s(w, phase + 0.5)));
            self.set(&format!("{side}_shoulder_yaw"), sign * 0.3 * s(2.0 * w, phase));
            self.set(&format!("{side}_elbow"), -1.1 + 0.35 * s(w, phase + 1.0));
            self.set(&format!("{side}_wrist_yaw"), 0.4 * s(2.0 * w, phase));
            self.set(&format!("{side}_wrist_pitch"), 0.2 * s(w, phase + 0.7));
        }
        let base = Self::pelvis(t);
        self.solve_legs(&base)?;
        Ok(self.q.clone())
    }

    fn solve_legs(&mut self, base: &Se3) -> Result<()> {
        for leg in 0..2 {
            let cols = self.legs[leg];
            let mut converged = false;
            for _ in 0..50 {
                forward_kinematics(&self.model, &mut self.ws, &self.q, base).map_err(motion_error)?;
                let sole = frame_pose(&self.model, &self.ws, self.soles[leg]);
                let err = log_se3(&sole.inverse().compose(&self.sole_targets[leg]));
                if err.norm() < 1e-12 {
                    converged = true;
                    break;
                }
                let jac =
                    frame_jacobian(&self.model, &mut self.ws, &self.q, base, self.soles[leg]).map_err(motion_error)?;
                let j = DMatrix::from_fn(6, 6, |r, c| jac[(r, 6 + cols[c])]);
                let e = DVector::from_iterator(6, err.iter().copied());
                let lambda2 = 1e-10;
                let lhs = j.transpose() * &j + DMatrix::identity(6, 6) * lambda2;
                let dq = lhs
                    .lu()
                    .solve(&(j.transpose() * e))
                    .ok_or_else(|| motion_error("leg IK: singular Jacobian"))?;
                for (c, &col) in cols.iter().enumerate() {
                    self.q[col] += dq[c];
                }
            }
            if !converged {
                return Err(motion_error(format!(
                    "leg IK did not converge for the {} leg",
                    if leg == 0 { "left" } else { "right" }
                )));
            }
        }
        for (j, &v) in self.model.joints().iter().zip(&self.q) {
            if v < j.lower - 1e-9 || v > j.upper + 1e-9 {
                return Err(motion_error(format!(
                    "joint {} = {v:.4} leaves its limits [{}, {}]",
                    j.name, j.lower, j.upper
                )));
            }
        }
        Ok(())
    }
}

/// Options of the demo log.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Duration (s).
    pub duration: f64,
    /// Joint-state rate (Hz).
    pub joint_rate: f64,
    /// /tf rate (Hz).
    pub tf_rate: f64,
    /// Time of the first joint state (ns).
    pub start_time: u64,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            duration: 4.0,
            joint_rate: 100.0,
            tf_rate: 60.0,
            start_time: 1_700_000_000_000_000_000,
        }
    }
}

/// A fixed pseudo-random permutation of `0..n` (the published name order).
pub fn shuffled_order(n: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..n).collect();
    let mut state: u64 = 0x2545_F491_4F6C_DD1D;
    for i in (1..n).rev() {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let j = (state % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    order
}

/// Writes the demo log to `path` (atomically). Returns (joint states, tf messages).
///
/// # Errors
/// I/O, or the motion leaving the joint limits.
pub fn write_demo(path: &Path, opts: &SimOptions) -> Result<(u64, u64)> {
    if !(opts.duration > 0.0 && opts.joint_rate > 0.0 && opts.tf_rate > 0.0) {
        return Err(ReduceError::InvalidOptions(
            "duration and rates must be positive".into(),
        ));
    }
    let mut motion = SumoMotion::new()?;
    let names: Vec<String> = motion.model().joint_names().map(str::to_string).collect();
    let urdf = rmp_core::model::HUMANOID_URDF;
    let order = shuffled_order(names.len());

    let mut out = AtomicFile::create(path)?;
    let file = out.take_file()?;
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(Some(mcap::Compression::Zstd))
        .library(format!("rmp-cli/{} simulate", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))?;
    let qos = BTreeMap::from([("offered_qos_profiles".to_string(), String::new())]);
    let js_schema = w.add_schema(type_names::JOINT_STATE, "ros2msg", schemas::joint_state().as_bytes())?;
    let tf_schema = w.add_schema(type_names::TF_MESSAGE, "ros2msg", schemas::tf_message().as_bytes())?;
    let str_schema = w.add_schema(type_names::STRING, "ros2msg", schemas::string().as_bytes())?;
    let js_ch = w.add_channel(js_schema, "/joint_states", "cdr", &qos)?;
    let tf_ch = w.add_channel(tf_schema, "/tf", "cdr", &qos)?;
    let desc_ch = w.add_channel(str_schema, "/robot_description", "cdr", &qos)?;

    let t0 = opts.start_time;
    let ns = |t: f64| -> u64 { (t0 as i128 + (t * 1e9).round() as i128).max(0) as u64 };
    let header = |channel_id: u16, sequence: u32, log_time: u64| mcap::records::MessageHeader {
        channel_id,
        sequence,
        log_time,
        publish_time: log_time,
    };
    let desc = ros_msgs::encode(&ros_msgs::RosString { data: urdf.to_string() })?;
    w.write_to_known_channel(&header(desc_ch, 0, ns(-0.05)), &desc)?;

    let n_js = (opts.duration * opts.joint_rate).round() as u64;
    let tf_dt = 1.0 / opts.tf_rate;
    // /tf starts a little before the first joint state, with a phase offset
    let tf_start = -tf_dt + 0.0037;
    let n_tf = ((opts.duration - tf_start) / tf_dt).ceil() as u64 + 1;
    let (mut i, mut k) = (0u64, 0u64);
    while i < n_js || k < n_tf {
        let tj = i as f64 / opts.joint_rate;
        let tt = tf_start + k as f64 * tf_dt;
        if i < n_js && (k >= n_tf || tj <= tt) {
            let q = motion.joints(tj)?;
            let stamp = ros_msgs::Time::from_nanos(ns(tj));
            let msg = ros_msgs::JointState {
                header: ros_msgs::Header {
                    stamp,
                    frame_id: String::new(),
                },
                name: order.iter().map(|&j| names[j].clone()).collect(),
                position: order.iter().map(|&j| q[j]).collect(),
                velocity: Vec::new(),
                effort: Vec::new(),
            };
            w.write_to_known_channel(&header(js_ch, i as u32, ns(tj)), &ros_msgs::encode(&msg)?)?;
            i += 1;
        } else {
            let pose = SumoMotion::pelvis(tt);
            let uq = nalgebra::UnitQuaternion::from_matrix(&pose.rotation);
            let p = pose.translation;
            let msg = ros_msgs::TfMessage {
                transforms: vec![ros_msgs::TransformStamped {
                    header: ros_msgs::Header {
                        stamp: ros_msgs::Time::from_nanos(ns(tt)),
                        frame_id: "world".into(),
                    },
                    child_frame_id: "pelvis".into(),
                    transform: ros_msgs::Transform {
                        translation: ros_msgs::Vector3 { x: p.x, y: p.y, z: p.z },
                        rotation: ros_msgs::Quaternion {
                            x: uq.i,
                            y: uq.j,
                            z: uq.k,
                            w: uq.w,
                        },
                    },
                }],
            };
            w.write_to_known_channel(&header(tf_ch, k as u32, ns(tt)), &ros_msgs::encode(&msg)?)?;
            k += 1;
        }
    }
    w.finish()?;
    let file = w
        .into_inner()
        .into_inner()
        .map_err(|e| ReduceError::io_at("write", path, e.into_error()))?;
    out.commit(file)?;
    Ok((n_js, n_tf))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The soles stay where they were put, flat, through the motion.
    #[test]
    fn feet_stay_planted() {
        let mut m = SumoMotion::new().unwrap();
        let model = Model::humanoid();
        let mut ws = Workspace::new(&model);
        for i in 0..40 {
            let t = i as f64 * 0.1;
            let q = m.joints(t).unwrap();
            forward_kinematics(&model, &mut ws, &q, &SumoMotion::pelvis(t)).unwrap();
            for (frame, y) in [("left_sole", STANCE_HALF_WIDTH), ("right_sole", -STANCE_HALF_WIDTH)] {
                let p = frame_pose(&model, &ws, model.frame_id(frame).unwrap());
                assert!(p.translation.z.abs() < 1e-9, "{frame} z {}", p.translation.z);
                assert!((p.translation.y - y).abs() < 1e-9);
                assert!((p.rotation - nalgebra::Matrix3::identity()).norm() < 1e-9);
            }
        }
    }

    #[test]
    fn shuffle_is_a_permutation() {
        let mut o = shuffled_order(28);
        assert_ne!(o, (0..28).collect::<Vec<_>>());
        o.sort_unstable();
        assert_eq!(o, (0..28).collect::<Vec<_>>());
    }
}
