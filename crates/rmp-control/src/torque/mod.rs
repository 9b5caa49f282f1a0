//! The torque-level whole-body QP: joint torques that realize weighted
//! acceleration tasks under the floating base's Newton-Euler equations, held
//! contacts, contact wrench cones and torque limits.
//!
//! # The QP
//! Variables `x = [nu_dot; f]`: the generalized acceleration in rmp's order
//! (the base body acceleration `a0`, angular-first, then the joints in
//! [`Model::joint_names`] order) and each contact's wrench in its frame's
//! axes at its origin (a flat foot's `[tau; f]`, 6 numbers; a point contact's
//! force, 3), the generalized force of which is `J_c^T f` (`J_c` the contact
//! frame's body Jacobian, its linear rows for a point contact).
//!
//! Equalities:
//! - the base's Newton-Euler rows `M_b nu_dot + h_b = J_c,b^T f` (rows 0..6 of
//!   `M nu_dot + h = [0; tau] + J_c^T f`, `h` the bias forces with gravity);
//! - an active contact holds, `J_c nu_dot + dJ_c/dt nu = -K_c J_c nu` (its
//!   body acceleration brings its body velocity to rest at the rate
//!   [`TorqueQpParams::contact_damping`]; the bias by
//!   [`frame_acceleration_from_dynamics`]); an inactive contact's wrench is 0.
//!
//! Inequalities:
//! - torque limits `|M_j nu_dot + h_j - J_c,j^T f| <= effort_j` for the joints
//!   with a finite [`Joint::effort`](rmp_core::model::Joint::effort);
//! - the contact cones ([`ContactShape`]), normal along the frame's `z`.
//!
//! Cost: `sum_t w_t |A_t nu_dot + b_t - a_t*|^2` over the tasks of
//! [`TorqueQpParams`] and [`TorqueTargets`] (and the CRB inertia rate task
//! of [`TorqueQp::set_inertia_target`], off by default), plus
//! `eps_a |nu_dot|^2 + eps_f |f|^2` (strict convexity).
//!
//! # Solver
//! Goldfarb and Idnani's dual active-set method on the dense QP: exact (the
//! KKT point of the QP up to rounding), every buffer allocated by
//! [`TorqueQp::new`], so a solve allocates nothing (after the first, which
//! sizes rmp-core's mass-matrix buffer). No solution: a
//! [`TorqueQpError`], never a NaN torque.

mod dual;

use std::fmt;

use nalgebra::{DMatrix, DMatrixViewMut, DVector, Matrix3, Vector2, Vector3, Vector6};
use rmp_core::algorithm::crb_inertia_jacobian::{crb_inertia_drift, crb_inertia_jacobian, Vector9};
use rmp_core::algorithm::{
    bias_forces, centroidal_momentum_matrix_from_kinematics, centroidal_momentum_rate,
    frame_acceleration_from_dynamics, frame_jacobian_from_kinematics, mass_matrix, InertiaFrame,
};
use rmp_core::{GeneralizedAcceleration, Model, RmpError, RobotState, Se3, Twist, Workspace};
use serde::{Deserialize, Serialize};

use dual::{DualFailure, DualSolver};

/// The shape of a contact's support, which sets its wrench cone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactShape {
    /// A point: a 3D force inside the friction pyramid of `edges` faces
    /// inscribed in the Coulomb cone (faces at `mu cos(pi/edges)`, an inner
    /// approximation). At least 3 edges.
    Point {
        /// Number of the pyramid's faces.
        edges: usize,
    },
    /// A flat rectangular sole centred on the frame's origin, `x` along
    /// `half_length` (m), `y` along `half_width` (m): the contact wrench cone
    /// of Caron, Pham and Nakamura (RSS 2015) in closed form (friction, the
    /// CoP in the rectangle, the yaw-torque bounds), for corner friction
    /// pyramids with `mu / sqrt(2)` (the pyramid inscribed in the cone).
    Rectangle {
        /// Half the sole's extent along the frame's `x` (m).
        half_length: f64,
        /// Half the sole's extent along the frame's `y` (m).
        half_width: f64,
    },
}

impl ContactShape {
    fn wrench_dim(&self) -> usize {
        match self {
            Self::Point { .. } => 3,
            Self::Rectangle { .. } => 6,
        }
    }

    fn cone_rows(&self) -> usize {
        match self {
            Self::Point { edges } => 1 + edges,
            Self::Rectangle { .. } => 17,
        }
    }
}

/// A contact of the QP: a frame whose `z` axis is the surface normal
/// (pointing into the robot) and whose origin is the contact point or the
/// sole's centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueContact {
    /// The contact frame (an index of [`Model::frames`]).
    pub frame: usize,
    /// Its support and cone.
    pub shape: ContactShape,
    /// Coulomb friction coefficient `mu` (> 0).
    pub friction: f64,
    /// Least normal force `f_z` (N, >= 0): a margin against unloading.
    pub min_normal_force: f64,
}

/// An acceleration task on a frame: `J_i nu_dot + dJ_i/dt nu` (its body
/// acceleration, angular-first, in the frame's axes) toward `acceleration`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameAccelerationTask {
    /// The frame (an index of [`Model::frames`]).
    pub frame: usize,
    /// Desired body acceleration `[alpha (rad/s^2); a (m/s^2)]`.
    pub acceleration: Twist,
    /// Weight of the angular rows, per `(rad/s^2)^2` of error.
    pub angular_weight: f64,
    /// Weight of the linear rows, per `(m/s^2)^2` of error.
    pub linear_weight: f64,
}

/// The QP's fixed parameters. Weights multiply squared residuals in SI units:
/// a weight of 1 on the CoM task costs 1 per `(m/s^2)^2`. TOML: every
/// field optional, the defaults below; `gravity` an array `[x, y, z]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TorqueQpParams {
    /// Gravity in world axes (m/s^2). Default `(0, 0, -9.81)`.
    #[serde(with = "vector3_as_array")]
    pub gravity: Vector3<f64>,
    /// CoM acceleration task weight, per `(m/s^2)^2`. Default 10: the
    /// balance task dominates.
    pub com_weight: f64,
    /// Centroidal angular momentum rate task weight, per `(N m)^2`. Default
    /// 0.1: `k_G dot` is in N m, some 10 to 100 times a CoM acceleration's
    /// magnitude for a 30 kg robot.
    pub angular_momentum_weight: f64,
    /// Posture task weight per joint, per `(rad/s^2)^2`. Default 0.01: it
    /// only settles the null space of the tasks above.
    pub posture_weight: f64,
    /// Posture stiffness (1/s^2): `qdd* = kp (q_nom - q) - kd qdot`. Default 100.
    pub posture_stiffness: f64,
    /// Posture damping (1/s). Default 20 (critical for 100).
    pub posture_damping: f64,
    /// Regularization of `nu_dot`, per `(rad/s^2)^2` or `(m/s^2)^2`.
    /// Default 1e-6: strict convexity without biasing the tasks.
    pub acceleration_regularization: f64,
    /// Regularization of the contact wrenches, per N^2 or `(N m)^2`.
    /// Default 1e-6: spreads the load between the feet when the tasks do not
    /// decide it.
    pub force_regularization: f64,
    /// Weight of the CRB inertia rate task (see [`TorqueQp::set_inertia_target`]),
    /// per `(kg m^2/s^2)^2` on each of the six strung-out entries of
    /// `d^2 I_G/dt^2`. Default 0: off (the task has not been shown to help
    /// balance; the CoM and `dk_G/dt` tasks already decide the motion).
    pub inertia_weight: f64,
    /// Stiffness `K_I` of the inertia task (1/s^2): `d^2 I_G* = K_I (I* -
    /// I_G) - D_I dI_G/dt`. Default 25: a 0.2 s time constant, slower
    /// than the posture's (`posture_stiffness` 100).
    pub inertia_stiffness: f64,
    /// Damping `D_I` of the inertia task (1/s). Default 10 (critical for 25).
    pub inertia_damping: f64,
    /// When the effort limits leave the QP no solution, solve it again
    /// without them and mark the solution
    /// ([`TorqueSolution::effort_limits_relaxed`]): some torque then exceeds
    /// its limit, which the actuators clip. Default false: such a tick is
    /// [`TorqueQpError::Infeasible`], for the caller to decide.
    pub relax_effort_limits: bool,
    /// `K_c` (1/s): a held contact's body acceleration is `-K_c` times its
    /// body velocity (`J_c nu_dot + dJ_c/dt nu = -K_c J_c nu`), so a held
    /// sole that slides, twists or lifts is brought back to rest instead of
    /// drifting on at the velocity it has (the zero-acceleration rows alone
    /// keep it). Default 20: a 50 ms time constant, 25 ticks at 500 Hz (a
    /// joint-rate noise of 0.05 rad/s on a 0.7 m leg asks at most 0.7
    /// m/s^2). In MuJoCo the G1's stance sole rose and twisted after a side
    /// step with 0 (the push-recovery table of the guide's balance chapter).
    pub contact_damping: f64,
}

/// A `Vector3` as the array `[x, y, z]` in TOML.
mod vector3_as_array {
    use nalgebra::Vector3;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(v: &Vector3<f64>, s: S) -> Result<S::Ok, S::Error> {
        [v.x, v.y, v.z].serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vector3<f64>, D::Error> {
        <[f64; 3]>::deserialize(d).map(Vector3::from)
    }
}

impl Default for TorqueQpParams {
    fn default() -> Self {
        Self {
            gravity: Vector3::new(0.0, 0.0, -9.81),
            com_weight: 10.0,
            angular_momentum_weight: 0.1,
            posture_weight: 0.01,
            posture_stiffness: 100.0,
            posture_damping: 20.0,
            acceleration_regularization: 1e-6,
            force_regularization: 1e-6,
            inertia_weight: 0.0,
            inertia_stiffness: 25.0,
            inertia_damping: 10.0,
            relax_effort_limits: false,
            contact_damping: 20.0,
        }
    }
}

/// The measured state.
#[derive(Debug, Clone, Copy)]
pub struct TorqueState<'a> {
    /// Joint positions (length `nq`).
    pub q: &'a [f64],
    /// Base pose `T0`.
    pub base: &'a Se3,
    /// Joint rates (length `nq`).
    pub qdot: &'a [f64],
    /// Base body twist `v0`, angular-first.
    pub v0: &'a Twist,
}

impl TorqueState<'_> {
    /// The same state as rmp-core's algorithms take it.
    fn robot_state(&self) -> RobotState<'_> {
        RobotState {
            q: self.q,
            base: *self.base,
            qdot: self.qdot,
            v0: *self.v0,
        }
    }
}

/// This tick's task targets.
#[derive(Debug, Clone, Copy)]
pub struct TorqueTargets<'a> {
    /// Desired CoM acceleration (m/s^2, world axes).
    pub com_acceleration: Vector3<f64>,
    /// Desired rate of the centroidal angular momentum `dk_G/dt` (N m).
    pub angular_momentum_rate: Vector3<f64>,
    /// Nominal joint positions of the posture task (length `nq`).
    pub nominal_q: &'a [f64],
    /// Frame acceleration tasks (swing foot, torso orientation).
    pub frames: &'a [FrameAccelerationTask],
}

/// Why [`TorqueQp::solve`] gave no torques.
#[derive(Debug, Clone, PartialEq)]
pub enum TorqueQpError {
    /// Bad input (names the argument) or an rmp-core error.
    Input(RmpError),
    /// The constraints admit no solution (contacts, cones and torque limits).
    Infeasible,
    /// The equalities are dependent (e.g. two contacts on the same frame).
    DependentConstraints,
    /// The active-set iteration did not converge.
    NotConverged,
}

impl fmt::Display for TorqueQpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Input(e) => write!(f, "torque QP input: {e}"),
            Self::Infeasible => write!(
                f,
                "torque QP infeasible: no accelerations and wrenches meet the contacts, cones and torque limits"
            ),
            Self::DependentConstraints => write!(f, "torque QP: the contact equalities are linearly dependent"),
            Self::NotConverged => write!(f, "torque QP: the active-set method did not converge"),
        }
    }
}

impl std::error::Error for TorqueQpError {}

impl From<RmpError> for TorqueQpError {
    fn from(e: RmpError) -> Self {
        Self::Input(e)
    }
}

/// The solution of a tick.
#[derive(Debug, Clone)]
pub struct TorqueSolution {
    /// Joint torques (length `nq`): the joint rows of `M nu_dot + h - J_c^T f`.
    pub tau: DVector<f64>,
    /// Generalized acceleration `[a0; qdd]`.
    pub nu_dot: DVector<f64>,
    /// Each contact's wrench `[tau; f]` in its frame's axes at its origin
    /// (a point contact's torque is 0; an inactive contact's wrench is 0).
    pub wrenches: Vec<Vector6<f64>>,
    /// Each contact's centre of pressure in its frame (x, y) (m); `None` for
    /// an inactive contact or zero normal force.
    pub cop: Vec<Option<Vector2<f64>>>,
    /// The effort limits were left out of this tick's QP
    /// ([`TorqueQpParams::relax_effort_limits`]): `tau` may exceed them.
    pub effort_limits_relaxed: bool,
}

/// The torque-level whole-body QP with its buffers (see the module docs).
#[derive(Clone)]
pub struct TorqueQp {
    model: Model,
    ws: Workspace,
    params: TorqueQpParams,
    contacts: Vec<TorqueContact>,
    active: Vec<bool>,
    /// Offsets of the contacts' wrenches in `x`.
    offsets: Vec<usize>,
    nv: usize,
    base_dof: usize,
    limited: Vec<(usize, f64)>,
    mass: DMatrix<f64>,
    bias: DVector<f64>,
    jacobians: Vec<DMatrix<f64>>,
    contact_bias: Vec<Vector6<f64>>,
    /// The inertia task's target `I*` (`None`: no task).
    inertia_target: Option<Matrix3<f64>>,
    /// `(dJ_I/dt) nu` of this tick (strung-out, centroidal).
    inertia_drift: Vector9,
    zeros: Vec<f64>,
    hessian: DMatrix<f64>,
    gradient: DVector<f64>,
    eq_rhs: DVector<f64>,
    in_rhs: DVector<f64>,
    /// The dual solver, holding the constraints' normals.
    solver: DualSolver,
    solution: TorqueSolution,
}

impl TorqueQp {
    /// A QP for `model` with these contacts (all active) and parameters.
    ///
    /// # Errors
    /// [`RmpError::UnknownFrame`] for a contact's frame, and
    /// [`RmpError::InvalidInput`] for a non-positive friction, a negative or
    /// non-finite minimum force, a point contact with fewer than 3 edges, a
    /// non-positive sole size, negative or non-finite parameters, or a robot
    /// with ball joints.
    pub fn new(model: &Model, contacts: &[TorqueContact], params: TorqueQpParams) -> Result<Self, TorqueQpError> {
        let bad = |m: String| Err(TorqueQpError::Input(RmpError::InvalidInput(m)));
        crate::check_one_velocity_per_coordinate(model)?;
        for (i, c) in contacts.iter().enumerate() {
            if c.frame >= model.frames().len() {
                return Err(RmpError::UnknownFrame(format!("#{} (contact {i})", c.frame)).into());
            }
            if !(c.friction.is_finite() && c.friction > 0.0) {
                return bad(format!("contact {i}: friction {} must be positive", c.friction));
            }
            if !(c.min_normal_force.is_finite() && c.min_normal_force >= 0.0) {
                return bad(format!(
                    "contact {i}: min_normal_force {} must be >= 0",
                    c.min_normal_force
                ));
            }
            match c.shape {
                ContactShape::Point { edges } if edges < 3 => {
                    return bad(format!(
                        "contact {i}: a friction pyramid needs 3 edges or more, got {edges}"
                    ))
                }
                ContactShape::Rectangle {
                    half_length,
                    half_width,
                } if !(half_length.is_finite() && half_length > 0.0 && half_width.is_finite() && half_width > 0.0) => {
                    return bad(format!(
                        "contact {i}: sole half sizes {half_length} x {half_width} must be positive"
                    ))
                }
                _ => {}
            }
        }
        let weights = [
            ("com_weight", params.com_weight),
            ("angular_momentum_weight", params.angular_momentum_weight),
            ("posture_weight", params.posture_weight),
            ("posture_stiffness", params.posture_stiffness),
            ("posture_damping", params.posture_damping),
            ("acceleration_regularization", params.acceleration_regularization),
            ("force_regularization", params.force_regularization),
            ("inertia_weight", params.inertia_weight),
            ("inertia_stiffness", params.inertia_stiffness),
            ("inertia_damping", params.inertia_damping),
            ("contact_damping", params.contact_damping),
        ];
        for (name, w) in weights {
            if !(w.is_finite() && w >= 0.0) {
                return bad(format!("{name} = {w} must be finite and >= 0"));
            }
        }
        if params.acceleration_regularization <= 0.0 || params.force_regularization <= 0.0 {
            return bad("the regularizations must be positive (strict convexity)".into());
        }
        if !params.gravity.iter().all(|g| g.is_finite()) {
            return bad("gravity must be finite".into());
        }
        let nq = model.nq();
        let base_dof = if model.is_floating() { 6 } else { 0 };
        let nv = base_dof + nq;
        let mut offsets = Vec::with_capacity(contacts.len());
        let mut nf = 0;
        for c in contacts {
            offsets.push(nv + nf);
            nf += c.shape.wrench_dim();
        }
        let limited: Vec<(usize, f64)> = model
            .joints()
            .iter()
            .enumerate()
            .filter(|(_, j)| j.effort.is_finite())
            .map(|(i, j)| (i, j.effort))
            .collect();
        let n = nv + nf;
        let meq = base_dof + nf;
        let min = 2 * limited.len() + contacts.iter().map(|c| c.shape.cone_rows()).sum::<usize>();
        Ok(Self {
            ws: Workspace::new(model),
            model: model.clone(),
            params,
            contacts: contacts.to_vec(),
            active: vec![true; contacts.len()],
            offsets,
            nv,
            base_dof,
            limited,
            mass: DMatrix::zeros(nv, nv),
            bias: DVector::zeros(nv),
            jacobians: vec![DMatrix::zeros(6, nv); contacts.len()],
            contact_bias: vec![Vector6::zeros(); contacts.len()],
            inertia_target: None,
            inertia_drift: Vector9::zeros(),
            zeros: vec![0.0; nq],
            hessian: DMatrix::zeros(n, n),
            gradient: DVector::zeros(n),
            eq_rhs: DVector::zeros(meq),
            in_rhs: DVector::zeros(min),
            solver: DualSolver::new(n, meq, min),
            solution: TorqueSolution {
                tau: DVector::zeros(nq),
                nu_dot: DVector::zeros(nv),
                wrenches: vec![Vector6::zeros(); contacts.len()],
                cop: vec![None; contacts.len()],
                effort_limits_relaxed: false,
            },
        })
    }

    /// The contacts, as given to [`TorqueQp::new`].
    pub fn contacts(&self) -> &[TorqueContact] {
        &self.contacts
    }

    /// Makes contact `index` active (held, its cone) or inactive (its wrench 0).
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for an index out of range.
    pub fn set_contact_active(&mut self, index: usize, active: bool) -> Result<(), TorqueQpError> {
        let count = self.active.len();
        let slot = self
            .active
            .get_mut(index)
            .ok_or_else(|| RmpError::InvalidInput(format!("contact {index} out of range: the QP has {count}")))?;
        *slot = active;
        Ok(())
    }

    /// Sets (or, with `None`, removes) the target `I*` (kg m^2, world axes,
    /// about the CoM) of the CRB inertia rate task: the six rotational rows
    /// of the centroidal CRB inertia Jacobian `J_I` (eqs. 24-28) as the
    /// acceleration task `J_I nu_dot + (dJ_I/dt) nu = K_I (I* - I_G) - D_I
    /// J_I nu` on the strung-out `(Ixx, Ixy, Ixz, Iyy, Iyz, Izz)`, weight
    /// [`TorqueQpParams::inertia_weight`] (the task is off while it is 0).
    /// The drift `(dJ_I/dt) nu` is rmp-core's
    /// [`crb_inertia_drift`]
    /// (its doc has the derivation).
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for a target that is not finite and symmetric.
    pub fn set_inertia_target(&mut self, target: Option<Matrix3<f64>>) -> Result<(), TorqueQpError> {
        if let Some(t) = &target {
            let scale = t.norm().max(f64::MIN_POSITIVE);
            if !t.iter().all(|x| x.is_finite()) || (t - t.transpose()).norm() > 1e-9 * scale {
                return Err(RmpError::InvalidInput(format!(
                    "the inertia target must be finite and symmetric, got {t}"
                ))
                .into());
            }
        }
        self.inertia_target = target;
        Ok(())
    }

    /// Solves one tick.
    ///
    /// # Errors
    /// [`TorqueQpError::Input`] for a state or target of the wrong length or
    /// not finite (naming it); [`TorqueQpError::Infeasible`],
    /// [`TorqueQpError::DependentConstraints`] or
    /// [`TorqueQpError::NotConverged`] when the QP has no solution.
    pub fn solve(
        &mut self,
        state: &TorqueState<'_>,
        targets: &TorqueTargets<'_>,
    ) -> Result<&TorqueSolution, TorqueQpError> {
        self.check(state, targets)?;
        self.build_dynamics(state)?;
        self.build_cost(state, targets)?;
        self.build_constraints(true);
        let mut relaxed = false;
        let mut result = self.solve_built();
        if result == Err(TorqueQpError::Infeasible) && self.params.relax_effort_limits && !self.limited.is_empty() {
            // the solver factorizes the Hessian in place: build it again
            self.build_cost(state, targets)?;
            self.build_constraints(false);
            relaxed = true;
            result = self.solve_built();
        }
        result?;
        self.solution.effort_limits_relaxed = relaxed;
        self.write_solution()
    }

    /// The dual active-set solve of the QP as built.
    fn solve_built(&mut self) -> Result<(), TorqueQpError> {
        let result = self
            .solver
            .solve(&mut self.hessian, &self.gradient, &self.eq_rhs, &self.in_rhs);
        match result {
            Ok(()) => Ok(()),
            Err(DualFailure::NotConvex) | Err(DualFailure::NotConverged) => Err(TorqueQpError::NotConverged),
            Err(DualFailure::DependentEqualities) => Err(TorqueQpError::DependentConstraints),
            Err(DualFailure::Infeasible) => Err(TorqueQpError::Infeasible),
        }
    }

    fn check(&self, state: &TorqueState<'_>, targets: &TorqueTargets<'_>) -> Result<(), TorqueQpError> {
        let nq = self.model.nq();
        let vectors: [(&str, &[f64], usize); 5] = [
            ("q", state.q, nq),
            ("qdot", state.qdot, nq),
            ("nominal_q", targets.nominal_q, nq),
            ("com_acceleration", targets.com_acceleration.as_slice(), 3),
            ("angular_momentum_rate", targets.angular_momentum_rate.as_slice(), 3),
        ];
        for (name, v, len) in vectors {
            if v.len() != len {
                return Err(RmpError::Shape(format!("{name} has length {}, expected {len}", v.len())).into());
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(RmpError::InvalidInput(format!("{name}[{i}] = {} is not finite", v[i])).into());
            }
        }
        if !state.base.is_finite() {
            return Err(RmpError::InvalidInput("the base pose is not finite".into()).into());
        }
        if let Some(i) = state.v0.iter().position(|x| !x.is_finite()) {
            return Err(RmpError::InvalidInput(format!("v0[{i}] = {} is not finite", state.v0[i])).into());
        }
        for (k, task) in targets.frames.iter().enumerate() {
            if task.frame >= self.model.frames().len() {
                return Err(RmpError::UnknownFrame(format!("#{} (frame task {k})", task.frame)).into());
            }
            let finite = task.acceleration.iter().all(|x| x.is_finite())
                && task.angular_weight.is_finite()
                && task.linear_weight.is_finite()
                && task.angular_weight >= 0.0
                && task.linear_weight >= 0.0;
            if !finite {
                return Err(RmpError::InvalidInput(format!(
                    "frame task {k}: its acceleration and weights must be finite, the weights >= 0"
                ))
                .into());
            }
        }
        Ok(())
    }

    /// `M`, `h`, the contact Jacobians and their biases `dJ_c/dt nu`.
    fn build_dynamics(&mut self, state: &TorqueState<'_>) -> Result<(), TorqueQpError> {
        let (model, ws) = (&self.model, &mut self.ws);
        self.mass.copy_from(mass_matrix(model, ws, state.q, state.base)?);
        let h = bias_forces(model, ws, &state.robot_state(), &self.params.gravity)?;
        self.bias.copy_from(h);
        if self.inertia_target.is_some() && self.params.inertia_weight > 0.0 {
            self.inertia_drift = crb_inertia_drift(model, ws, &self.params.gravity, InertiaFrame::Centroidal)?;
        }
        let damping = self.params.contact_damping;
        for (k, c) in self.contacts.iter().enumerate() {
            self.contact_bias[k] = frame_acceleration_from_dynamics(model, ws, c.frame, &self.params.gravity)?;
            let jac = frame_jacobian_from_kinematics(model, ws, c.frame)?;
            self.jacobians[k].copy_from(jac);
            if damping > 0.0 {
                // + K_c J_c nu: the held contact's velocity, damped.
                for r in 0..6 {
                    let mut v = 0.0;
                    for col in 0..self.base_dof {
                        v += jac[(r, col)] * state.v0[col];
                    }
                    for (j, qd) in state.qdot.iter().enumerate() {
                        v += jac[(r, self.base_dof + j)] * qd;
                    }
                    self.contact_bias[k][r] += damping * v;
                }
            }
        }
        Ok(())
    }

    fn inertia_task_on(&self) -> bool {
        self.inertia_target.is_some() && self.params.inertia_weight > 0.0
    }

    /// The CRB inertia rate task's rows (see [`TorqueQp::set_inertia_target`]).
    fn add_inertia_task(&mut self, state: &TorqueState<'_>) -> Result<(), TorqueQpError> {
        let Some(target) = self.inertia_target else {
            return Ok(());
        };
        let p = &self.params;
        crb_inertia_jacobian(&self.model, &mut self.ws, state.q, state.base, InertiaFrame::Centroidal)?;
        // Its pass leaves the whole robot's inertia about the world origin at the root.
        let inertia = self.ws.subtree_inertia[0].rotational_at_com();
        let jac = &self.ws.crb_inertia_jacobian;
        let skip = 6 - self.base_dof;
        let entries = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
        for (r, &(i, k)) in entries.iter().enumerate() {
            let row = jac.row(r);
            let mut rate = 0.0;
            for (col, a) in row.iter().enumerate() {
                rate += a * if col < 6 { state.v0[col] } else { state.qdot[col - 6] };
            }
            let desired = p.inertia_stiffness * (target[(i, k)] - inertia[(i, k)]) - p.inertia_damping * rate;
            add_task_row(
                &mut self.hessian,
                &mut self.gradient,
                row.iter().skip(skip),
                desired - self.inertia_drift[r],
                p.inertia_weight,
            );
        }
        Ok(())
    }

    /// The tasks' Hessian and gradient over `x`.
    fn build_cost(&mut self, state: &TorqueState<'_>, targets: &TorqueTargets<'_>) -> Result<(), TorqueQpError> {
        let p = &self.params;
        let nv = self.nv;
        self.hessian.fill(0.0);
        self.gradient.fill(0.0);
        // Frame tasks first: their biases read the Newton-Euler pass of
        // build_dynamics, which the centroidal rate below overwrites.
        for task in targets.frames {
            let bias = frame_acceleration_from_dynamics(&self.model, &self.ws, task.frame, &p.gravity)?;
            let jac = frame_jacobian_from_kinematics(&self.model, &mut self.ws, task.frame)?;
            for r in 0..6 {
                let w = if r < 3 { task.angular_weight } else { task.linear_weight };
                add_task_row(
                    &mut self.hessian,
                    &mut self.gradient,
                    jac.row(r).iter(),
                    task.acceleration[r] - bias[r],
                    w,
                );
            }
        }
        // Centroidal tasks: rows of A_G and the bias dA_G/dt nu.
        let no_acceleration = GeneralizedAcceleration {
            qddot: &self.zeros,
            a0: Twist::zeros(),
        };
        let rate = centroidal_momentum_rate(&self.model, &mut self.ws, &state.robot_state(), &no_acceleration)?;
        let ag = centroidal_momentum_matrix_from_kinematics(&self.model, &mut self.ws)?;
        let mass = self.model.total_mass();
        for r in 0..3 {
            let target = targets.angular_momentum_rate[r] - rate[r];
            add_task_row(
                &mut self.hessian,
                &mut self.gradient,
                ag.row(r).iter(),
                target,
                p.angular_momentum_weight,
            );
            // CoM: A_G's linear rows / M, weight per (m/s^2)^2.
            let target = mass * targets.com_acceleration[r] - rate[3 + r];
            add_task_row(
                &mut self.hessian,
                &mut self.gradient,
                ag.row(3 + r).iter(),
                target,
                p.com_weight / (mass * mass),
            );
        }
        if self.inertia_task_on() {
            self.add_inertia_task(state)?;
        }
        let p = &self.params;
        // Posture: qdd_j = kp (q_nom - q) - kd qdot.
        for j in 0..self.model.nq() {
            let i = self.base_dof + j;
            let desired = p.posture_stiffness * (targets.nominal_q[j] - state.q[j]) - p.posture_damping * state.qdot[j];
            self.hessian[(i, i)] += p.posture_weight;
            self.gradient[i] -= p.posture_weight * desired;
        }
        let n = self.hessian.nrows();
        for i in 0..n {
            self.hessian[(i, i)] += if i < nv {
                p.acceleration_regularization
            } else {
                p.force_regularization
            };
        }
        Ok(())
    }

    /// Equalities (Newton-Euler base rows, contacts) and inequalities (torque
    /// limits, cones).
    fn build_constraints(&mut self, effort_limits: bool) {
        let nv = self.nv;
        // Each constraint's normal is a column.
        let (mut eq, mut ineq) = self.solver.normals_mut();
        eq.fill(0.0);
        self.eq_rhs.fill(0.0);
        ineq.fill(0.0);
        self.in_rhs.fill(0.0);
        // Base: M_b nu_dot - J_c,b^T f = -h_b.
        for r in 0..self.base_dof {
            for col in 0..nv {
                eq[(col, r)] = self.mass[(r, col)];
            }
            self.eq_rhs[r] = -self.bias[r];
        }
        let mut row = self.base_dof;
        for (k, c) in self.contacts.iter().enumerate() {
            let first = 6 - c.shape.wrench_dim();
            let offset = self.offsets[k];
            for i in 0..c.shape.wrench_dim() {
                let jr = first + i;
                if self.active[k] {
                    for col in 0..nv {
                        eq[(col, row)] = self.jacobians[k][(jr, col)];
                    }
                    self.eq_rhs[row] = -self.contact_bias[k][jr];
                    for r in 0..self.base_dof {
                        eq[(offset + i, r)] = -self.jacobians[k][(jr, r)];
                    }
                } else {
                    eq[(offset + i, row)] = 1.0;
                }
                row += 1;
            }
        }
        // Torque limits: tau_j = M_j nu_dot + h_j - J_c,j^T f; without
        // `effort_limits`, void rows (0 >= -1).
        let mut row = 0;
        if !effort_limits {
            for r in 0..2 * self.limited.len() {
                ineq.column_mut(r).fill(0.0);
                self.in_rhs[r] = -1.0;
            }
            row = 2 * self.limited.len();
        }
        for &(j, effort) in self.limited.iter().filter(|_| effort_limits) {
            let i = self.base_dof + j;
            for col in 0..nv {
                let m = self.mass[(i, col)];
                ineq[(col, row)] = -m;
                ineq[(col, row + 1)] = m;
            }
            for (k, c) in self.contacts.iter().enumerate() {
                let first = 6 - c.shape.wrench_dim();
                for w in 0..c.shape.wrench_dim() {
                    let jt = self.jacobians[k][(first + w, i)];
                    ineq[(self.offsets[k] + w, row)] = jt;
                    ineq[(self.offsets[k] + w, row + 1)] = -jt;
                }
            }
            // -tau >= -effort and tau >= -effort.
            self.in_rhs[row] = self.bias[i] - effort;
            self.in_rhs[row + 1] = -effort - self.bias[i];
            row += 2;
        }
        for (k, c) in self.contacts.iter().enumerate() {
            let rows = c.shape.cone_rows();
            if self.active[k] {
                cone_rows(c, self.offsets[k], &mut ineq, &mut self.in_rhs, row);
            } else {
                for r in row..row + rows {
                    self.in_rhs[r] = -1.0; // 0 >= -1: void
                }
            }
            row += rows;
        }
    }

    fn write_solution(&mut self) -> Result<&TorqueSolution, TorqueQpError> {
        let x = &self.solver.x;
        let nv = self.nv;
        let sol = &mut self.solution;
        sol.nu_dot.copy_from(&x.rows(0, nv));
        for (k, c) in self.contacts.iter().enumerate() {
            let dim = c.shape.wrench_dim();
            let w = &mut sol.wrenches[k];
            w.fill(0.0);
            w.rows_mut(6 - dim, dim).copy_from(&x.rows(self.offsets[k], dim));
            sol.cop[k] = (self.active[k] && w[5] > 0.0).then(|| Vector2::new(-w[1] / w[5], w[0] / w[5]));
        }
        for j in 0..self.model.nq() {
            let i = self.base_dof + j;
            let mut tau = self.bias[i];
            for col in 0..nv {
                tau += self.mass[(i, col)] * sol.nu_dot[col];
            }
            for (k, c) in self.contacts.iter().enumerate() {
                let first = 6 - c.shape.wrench_dim();
                for w in first..6 {
                    tau -= self.jacobians[k][(w, i)] * sol.wrenches[k][w];
                }
            }
            sol.tau[j] = tau;
        }
        if sol.tau.iter().chain(sol.nu_dot.iter()).any(|v| !v.is_finite()) {
            return Err(TorqueQpError::NotConverged);
        }
        Ok(&self.solution)
    }
}

/// `w (a.x - b)^2` into the Hessian (`2 w a a^T`, halved: the solver
/// minimizes `1/2 x^T H x + g^T x`) and gradient (`-w b a`).
fn add_task_row<'a>(
    hessian: &mut DMatrix<f64>,
    gradient: &mut DVector<f64>,
    row: impl Iterator<Item = &'a f64> + Clone,
    target: f64,
    weight: f64,
) {
    if weight == 0.0 {
        return;
    }
    for (i, &ai) in row.clone().enumerate() {
        if ai == 0.0 {
            continue;
        }
        gradient[i] -= weight * target * ai;
        for (j, &aj) in row.clone().enumerate() {
            hessian[(i, j)] += weight * ai * aj;
        }
    }
}

/// The cone of contact `c` as rows `C x >= d` from `row`, written as the
/// columns `C^T` of `normals`; its wrench starts at `offset` in `x`.
fn cone_rows(
    c: &TorqueContact,
    offset: usize,
    normals: &mut DMatrixViewMut<'_, f64>,
    rhs: &mut DVector<f64>,
    row: usize,
) {
    match c.shape {
        ContactShape::Point { edges } => {
            // x = [fx, fy, fz].
            normals[(offset + 2, row)] = 1.0;
            rhs[row] = c.min_normal_force;
            let face = c.friction * (std::f64::consts::PI / edges as f64).cos();
            for e in 0..edges {
                let theta = 2.0 * std::f64::consts::PI * e as f64 / edges as f64;
                let r = row + 1 + e;
                normals[(offset, r)] = -theta.cos();
                normals[(offset + 1, r)] = -theta.sin();
                normals[(offset + 2, r)] = face;
            }
        }
        ContactShape::Rectangle {
            half_length: x,
            half_width: y,
        } => {
            // w = [tx, ty, tz, fx, fy, fz]; corner pyramids of mu / sqrt(2).
            let mu = c.friction / std::f64::consts::SQRT_2;
            let mut put = |r: usize, coeffs: [f64; 6]| {
                for (i, a) in coeffs.into_iter().enumerate() {
                    normals[(offset + i, row + r)] = a;
                }
            };
            put(0, [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
            put(1, [0.0, 0.0, 0.0, -1.0, 0.0, mu]);
            put(2, [0.0, 0.0, 0.0, 1.0, 0.0, mu]);
            put(3, [0.0, 0.0, 0.0, 0.0, -1.0, mu]);
            put(4, [0.0, 0.0, 0.0, 0.0, 1.0, mu]);
            // CoP: |tx| <= Y fz, |ty| <= X fz.
            put(5, [-1.0, 0.0, 0.0, 0.0, 0.0, y]);
            put(6, [1.0, 0.0, 0.0, 0.0, 0.0, y]);
            put(7, [0.0, -1.0, 0.0, 0.0, 0.0, x]);
            put(8, [0.0, 1.0, 0.0, 0.0, 0.0, x]);
            // Yaw: tz >= -mu (X+Y) fz + |Y fx - mu tx| + |X fy - mu ty| and
            // tz <= mu (X+Y) fz - |Y fx + mu tx| - |X fy + mu ty|.
            let mut r = 9;
            for s1 in [-1.0, 1.0] {
                for s2 in [-1.0, 1.0] {
                    let lower = [s1 * mu, s2 * mu, 1.0, -s1 * y, -s2 * x, mu * (x + y)];
                    let upper = [-s1 * mu, -s2 * mu, -1.0, -s1 * y, -s2 * x, mu * (x + y)];
                    put(r, lower);
                    put(r + 1, upper);
                    r += 2;
                }
            }
            rhs[row] = c.min_normal_force;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rectangle's rows against their definition: the wrench at the
    /// sole's centre of four corner forces, each in its friction pyramid
    /// (`|fx|, |fy| <= mu/sqrt(2) fz`), meets every row, and random wrenches
    /// outside the cone (a CoP past an edge, a yaw torque past the bound for
    /// forces along the sole) fail one.
    #[test]
    fn corner_forces_in_their_pyramids_meet_the_wrench_cone_rows() {
        let (x, y, friction) = (0.1, 0.05, 0.8);
        let contact = TorqueContact {
            frame: 0,
            shape: ContactShape::Rectangle {
                half_length: x,
                half_width: y,
            },
            friction,
            min_normal_force: 0.0,
        };
        let mut normals = DMatrix::zeros(6, 17);
        let mut rhs = DVector::zeros(17);
        cone_rows(&contact, 0, &mut normals.as_view_mut(), &mut rhs, 0);
        let rows = normals.transpose();
        let mu = friction / std::f64::consts::SQRT_2;
        let mut seed = 12345_u64;
        let mut uniform = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let corners = [(x, y), (x, -y), (-x, y), (-x, -y)];
        let mut tightest = f64::INFINITY;
        for _ in 0..2000 {
            let mut w = Vector6::zeros();
            for (px, py) in corners {
                let fz = uniform();
                // Corner pyramids' edges, often at the boundary.
                let fx = mu * fz * if uniform() < 0.3 { 1.0 } else { 2.0 * uniform() - 1.0 };
                let fy = mu * fz * if uniform() < 0.3 { -1.0 } else { 2.0 * uniform() - 1.0 };
                let (p, f) = (Vector3::new(px, py, 0.0), Vector3::new(fx, fy, fz));
                let torque = p.cross(&f);
                w += Vector6::new(torque.x, torque.y, torque.z, f.x, f.y, f.z);
            }
            let slack = &rows * w - &rhs;
            assert!(slack.min() >= -1e-12, "wrench {w} violates row {}", slack.imin());
            tightest = tightest.min(slack.min() / w[5]);
        }
        assert!(tightest < 1e-3, "the rows are loose: least relative slack {tightest}");
        // Outside: the CoP past the toe, a yaw torque beyond mu (X + Y) fz.
        for w in [
            Vector6::new(0.0, -1.01 * x, 0.0, 0.0, 0.0, 1.0),
            Vector6::new(0.0, 0.0, 1.01 * mu * (x + y), 0.0, 0.0, 1.0),
        ] {
            assert!((&rows * w - &rhs).min() < 0.0, "{w} should be outside the cone");
        }
    }
}
