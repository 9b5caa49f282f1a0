//! The full torque-level balance loop at 1 kHz on a simulated robot.
//!
//! `cargo run --release -p rmp-control --example balance_1khz [-- SECONDS [URDF]]`
//!
//! The robot (the shipped humanoid; the G1 when given the path of
//! example-robot-data's `g1_29dof_rev_1_0.urdf`: Rust has no way to find
//! that Python package's files itself) stands on both feet and is pushed
//! sideways at the torso for 0.1 s after 1 s. Every 1 ms of simulated time
//! the [`TorqueBalanceController`] ticks on the simulated state and its
//! torques drive rmp-core's own dynamics: with `M` ([`mass_matrix`]), `h`
//! ([`bias_forces`], gravity included) and the soles' body Jacobians `J_c`,
//!
//! ```text
//! [ M    -J_c^T ] [nu_dot]   [ S^T tau + f_push - h              ]
//! [ J_c   0     ] [lambda] = [ -dJ_c/dt nu - K J_c nu             ]
//! ```
//!
//! (the feet held, `K = 1/dt` damping any drift of their velocity), then
//! semi-implicit Euler over the tick: `nu += dt nu_dot`, then `q += dt qd`,
//! `T0 = T0 exp(dt v0)`. The simulated contact wrenches `lambda` are checked
//! to be ones a unilateral foot could give (normal force positive, inside
//! the friction pyramid, the CoP inside the sole), so holding the feet is
//! no help the controller did not earn.
//!
//! It prints the mean, 99th percentile and worst wall time of a controller
//! tick and whether any tick took longer than its 1 ms budget. (The loop
//! runs as fast as it can, not paced to the wall clock: the simulation's own
//! time is not the controller's.)

use std::time::Instant;

use nalgebra::{DMatrix, DVector, Vector3};
use rmp_control::config::{FootConfig, StepConfig, StepParams};
use rmp_control::{TorqueBalanceController, TorqueBalanceSettings, TorqueState};
use rmp_core::algorithm::{bias_forces, frame_acceleration_from_dynamics, frame_jacobian_from_kinematics, mass_matrix};
use rmp_core::spatial::exp_se3;
use rmp_core::{BaseKind, Model, RobotState, Se3, Twist, Workspace};

/// The control period and the simulation step (s).
const DT: f64 = 0.001;

/// The sideways push at the torso (N), for 0.1 s: the QP does not know of
/// it, so the feet's wrenches depart from the planned ones while it lasts.
const PUSH: f64 = 20.0;

/// What a run gives.
#[derive(Debug)]
struct Report {
    /// Controller tick wall times (s), one per tick.
    tick_times: Vec<f64>,
    /// Largest `|tau_j| / effort_j` over the run (joints with a limit).
    worst_effort_ratio: f64,
    /// Least normal force of a held sole (N).
    least_normal_force: f64,
    /// Largest tangential force over normal force of a sole.
    worst_friction_ratio: f64,
    /// Largest CoP "scale" in the sole polygon: `max_e (n_e . p) / d_e`
    /// over its edges `n_e . x <= d_e` (at most 1 inside the polygon, 1 on
    /// its boundary).
    worst_cop_ratio: f64,
    /// Largest CoM drift from its start in the plane (m).
    worst_com_drift: f64,
    /// Whether every torque, acceleration and state stayed finite.
    finite: bool,
}

/// The simulated robot and the controller.
struct Simulation {
    model: Model,
    ws: Workspace,
    controller: TorqueBalanceController,
    soles: [usize; 2],
    torso: usize,
    /// The sole polygon's edges `n . x <= d` in the foot frame.
    sole_edges: Vec<(nalgebra::Vector2<f64>, f64)>,
    friction: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    base: Se3,
    v0: Twist,
}

impl Simulation {
    /// The robot of `urdf` (the shipped humanoid for `None`) standing at the
    /// zero pose (clamped into the joint limits).
    fn new(urdf: Option<&str>) -> Result<Self, Box<dyn std::error::Error>> {
        let (model, sole_frames, torso, sole) = match urdf {
            None => (
                Model::humanoid(),
                ["left_sole", "right_sole"],
                "torso",
                vec![[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]],
            ),
            Some(path) => (
                Model::from_urdf_file(path, BaseKind::Floating)?,
                ["left_ankle_roll_link", "right_ankle_roll_link"],
                "torso_link",
                // The G1's collision spheres' centres about its ankle frame.
                vec![[0.12, 0.03], [-0.05, 0.025], [-0.05, -0.025], [0.12, -0.03]],
            ),
        };
        let q: Vec<f64> = model.joints().iter().map(|j| 0.0f64.clamp(j.lower, j.upper)).collect();
        let base = Se3::identity();
        let foot = |frame: &str| FootConfig {
            frame: frame.into(),
            sole: sole.clone(),
        };
        let config = StepConfig::from_model(
            &model,
            &q,
            &base,
            foot(sole_frames[0]),
            foot(sole_frames[1]),
            StepParams::default(),
        )?;
        let settings = TorqueBalanceSettings {
            dt: DT,
            stepping: false,
            ..TorqueBalanceSettings::default()
        };
        let friction = settings.friction;
        let controller = TorqueBalanceController::new(&model, &config, settings)?;
        let sole_edges = polygon_edges(&sole);
        Ok(Self {
            soles: [model.frame_id(sole_frames[0])?, model.frame_id(sole_frames[1])?],
            torso: model.frame_id(torso)?,
            ws: Workspace::new(&model),
            qd: vec![0.0; model.nq()],
            q,
            base,
            v0: Twist::zeros(),
            controller,
            sole_edges,
            friction,
            model,
        })
    }

    /// `seconds` of simulated time, a sideways push of `push` N at the torso
    /// for 0.1 s from `push_at` s.
    fn run(&mut self, seconds: f64, push: f64, push_at: f64) -> Result<Report, Box<dyn std::error::Error>> {
        let ticks = (seconds / DT).round() as usize;
        let mut report = Report {
            tick_times: Vec::with_capacity(ticks),
            worst_effort_ratio: 0.0,
            least_normal_force: f64::INFINITY,
            worst_friction_ratio: 0.0,
            worst_cop_ratio: 0.0,
            worst_com_drift: 0.0,
            finite: true,
        };
        let nq = self.model.nq();
        let nv = 6 + nq;
        let gravity = Vector3::new(0.0, 0.0, -9.81);
        let mut com0 = None;
        for k in 0..ticks {
            let time = k as f64 * DT;
            let state = TorqueState {
                q: &self.q,
                base: &self.base,
                qdot: &self.qd,
                v0: &self.v0,
            };
            let start = Instant::now();
            let solution = self.controller.tick(time, &state)?;
            report.tick_times.push(start.elapsed().as_secs_f64());
            let tau = solution.tau.clone();
            report.finite &= tau.iter().all(|t| t.is_finite());
            for (t, joint) in tau.iter().zip(self.model.joints()) {
                if joint.effort.is_finite() {
                    report.worst_effort_ratio = report.worst_effort_ratio.max(t.abs() / joint.effort);
                }
            }
            let com = self.controller.hierarchy().last_output().com;
            let com0 = *com0.get_or_insert(com);
            report.worst_com_drift = report.worst_com_drift.max((com - com0).xy().norm());

            // The robot's dynamics with both feet held.
            let mass = mass_matrix(&self.model, &mut self.ws, &self.q, &self.base)?.clone();
            let robot = RobotState {
                q: &self.q,
                base: self.base,
                qdot: &self.qd,
                v0: self.v0,
            };
            let h = bias_forces(&self.model, &mut self.ws, &robot, &gravity)?.clone();
            let nu = DVector::from_iterator(nv, self.v0.iter().chain(&self.qd).copied());
            let mut kkt = DMatrix::zeros(nv + 12, nv + 12);
            let mut rhs = DVector::zeros(nv + 12);
            kkt.view_mut((0, 0), (nv, nv)).copy_from(&mass);
            rhs.rows_mut(0, nv).copy_from(&(-&h));
            rhs.rows_mut(6, nq).axpy(1.0, &tau, 1.0);
            if (push_at..push_at + 0.1).contains(&time) {
                // A world force at the torso frame's origin, as a wrench in
                // the frame's axes: its generalized force is J_torso^T w.
                let rotation = rmp_core::algorithm::frame_pose(&self.model, &self.ws, self.torso).rotation;
                let force = rotation.transpose() * Vector3::new(0.0, push, 0.0);
                let jac = frame_jacobian_from_kinematics(&self.model, &mut self.ws, self.torso)?;
                let wrench = Twist::new(0.0, 0.0, 0.0, force.x, force.y, force.z);
                rhs.rows_mut(0, nv).gemv_tr(1.0, jac, &wrench, 1.0);
            }
            for (c, &frame) in self.soles.iter().enumerate() {
                let bias = frame_acceleration_from_dynamics(&self.model, &self.ws, frame, &gravity)?;
                let jac = frame_jacobian_from_kinematics(&self.model, &mut self.ws, frame)?;
                let rows = nv + 6 * c;
                kkt.view_mut((rows, 0), (6, nv)).copy_from(jac);
                kkt.view_mut((0, rows), (nv, 6)).copy_from(&(-jac.transpose()));
                let velocity = jac * &nu;
                rhs.rows_mut(rows, 6).copy_from(&(-bias - velocity / DT));
            }
            let solution = kkt.lu().solve(&rhs).ok_or("the held-feet dynamics are singular")?;
            let nu_dot = solution.rows(0, nv);
            for c in 0..2 {
                let w = solution.fixed_rows::<6>(nv + 6 * c);
                let fz = w[5];
                report.least_normal_force = report.least_normal_force.min(fz);
                if fz > 0.0 {
                    report.worst_friction_ratio = report.worst_friction_ratio.max(w[3].hypot(w[4]) / fz);
                    let cop = nalgebra::Vector2::new(-w[1] / fz, w[0] / fz);
                    let ratio = self
                        .sole_edges
                        .iter()
                        .map(|(n, d)| n.dot(&cop) / d)
                        .fold(f64::NEG_INFINITY, f64::max);
                    report.worst_cop_ratio = report.worst_cop_ratio.max(ratio);
                }
            }
            report.finite &= nu_dot.iter().all(|a| a.is_finite());
            // Semi-implicit Euler.
            let nu = nu + nu_dot * DT;
            self.v0 = Twist::from_iterator(nu.rows(0, 6).iter().copied());
            for (j, qd) in self.qd.iter_mut().enumerate() {
                *qd = nu[6 + j];
            }
            for (q, qd) in self.q.iter_mut().zip(&self.qd) {
                *q += DT * qd;
            }
            self.base = self.base.compose(&exp_se3(&(self.v0 * DT)));
            report.finite &= self.q.iter().all(|q| q.is_finite()) && self.base.is_finite();
        }
        Ok(report)
    }
}

/// The edges `n . x <= d` (`n` outward) of a convex polygon around the origin.
fn polygon_edges(polygon: &[[f64; 2]]) -> Vec<(nalgebra::Vector2<f64>, f64)> {
    let v = |i: usize| nalgebra::Vector2::new(polygon[i % polygon.len()][0], polygon[i % polygon.len()][1]);
    let turn: f64 = (0..polygon.len()).map(|i| v(i).perp(&v(i + 1))).sum::<f64>().signum();
    (0..polygon.len())
        .map(|i| {
            let d = v(i + 1) - v(i);
            let n = nalgebra::Vector2::new(d.y, -d.x) * turn;
            (n, n.dot(&v(i)))
        })
        .collect()
}

/// Mean, 99th percentile and worst of the tick times (s).
fn tick_statistics(times: &[f64]) -> (f64, f64, f64) {
    let mut sorted = times.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mean = sorted.iter().sum::<f64>() / sorted.len() as f64;
    let p99 = sorted[((sorted.len() as f64 * 0.99).ceil() as usize).min(sorted.len()) - 1];
    (mean, p99, sorted[sorted.len() - 1])
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(3.0);
    let urdf = args.next();
    let mut sim = Simulation::new(urdf.as_deref())?;
    let robot = sim.model.name().to_string();
    let report = sim.run(seconds, PUSH, 1.0)?;
    let (mean, p99, worst) = tick_statistics(&report.tick_times);
    let missed = report.tick_times.iter().filter(|&&t| t > DT).count();
    println!(
        "{robot}: {} ticks of the torque-level balance loop at 1 kHz ({seconds} s simulated, a {PUSH} N push for 0.1 s at 1 s)",
        report.tick_times.len()
    );
    println!(
        "tick time: mean {:.1} us, p99 {:.1} us, worst {:.1} us; {} over the 1 ms budget",
        mean * 1e6,
        p99 * 1e6,
        worst * 1e6,
        if missed == 0 {
            "no tick".to_string()
        } else {
            format!("{missed} ticks")
        }
    );
    println!(
        "feet: least normal force {:.1} N, friction use {:.2} of mu = {}, CoP at most at {:.2} of the way to the sole's edge; \
         torques at most {:.2} of their limits; CoM drift at most {:.1} mm; all finite: {}",
        report.least_normal_force,
        report.worst_friction_ratio / sim.friction,
        sim.friction,
        report.worst_cop_ratio,
        report.worst_effort_ratio,
        report.worst_com_drift * 1e3,
        report.finite
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Half a second on the humanoid with the push from 0.2 s: the feet's
    /// wrenches are ones unilateral soles could give, the torques are
    /// within their limits, everything is finite (timings are not asserted).
    #[test]
    fn the_humanoid_stands_through_a_push_at_1khz() {
        let mut sim = Simulation::new(None).unwrap();
        let report = sim.run(0.5, PUSH, 0.2).unwrap();
        assert_eq!(report.tick_times.len(), 500);
        assert!(report.finite, "a NaN or an infinity");
        assert!(report.least_normal_force > 0.0, "a foot pulls: {report:?}");
        assert!(report.worst_friction_ratio < sim.friction, "a foot slides: {report:?}");
        assert!(report.worst_cop_ratio < 1.0, "a foot tips: {report:?}");
        assert!(
            report.worst_effort_ratio <= 1.0 + 1e-9,
            "a torque past its limit: {report:?}"
        );
        assert!(report.worst_com_drift < 0.05, "the CoM wanders: {report:?}");
    }
}
