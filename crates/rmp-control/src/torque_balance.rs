//! [`TorqueBalanceController`]: the whole torque-level balance loop, one tick
//! at a time: the step planner, the regulator, the velocity hierarchy and
//! the torque QP on the measured state.
//!
//! # A tick
//! 1. The measured CoM `c`, its velocity `cd`, the centroidal angular
//!    momentum `k_G` (the rows of `A_G`) and the feet's poses go to the
//!    [`StepPlanner`]; a step it starts releases the swing foot in the
//!    hierarchy and the QP and makes the stance sole's vertices the
//!    regulator's support; a landing holds the foot again.
//! 2. The [`BalanceRegulator`] makes the desired motion, `horizon` ahead:
//!    `com_velocity = cd + horizon cdd*`, `angular_momentum = k_G + horizon
//!    dk*`, the CoM held [`StepLimits::swing_drop`] lower while a capture
//!    step swings. During a swing the swing foot's path
//!    ([`ActiveSwing::trajectory`], with [`StepLimits::swing_feedback`] on
//!    the measured pose) is a frame motion of level 2.
//! 3. The [`BalanceController`] (the hierarchy) turns it into the commanded
//!    velocity `x* = [v0*; qd*]`.
//! 4. The [`TorqueQp`] realizes it: CoM acceleration `cdd* = (com_velocity -
//!    cd) / horizon`, `dk_G/dt* = (angular_momentum - k_G) / horizon` (the
//!    regulator's own accelerations), the swing foot's acceleration (PD
//!    [`StepLimits::swing_kp`], [`StepLimits::swing_kd`] on the path, its
//!    orientation held at lift-off's), and the posture task driven toward the
//!    hierarchy's joint velocities: with `q_nom = q + (k_d / k_p) qd*` the
//!    QP's posture target `k_p (q_nom - q) - k_d qd` is `k_d (qd* - qd)`.
//!    The CRB inertia rate task (weight [`StepParams::inertia_weight`], off
//!    by default) drives `I_G` toward the regulator's nominal inertia. An
//!    [`UprightTask`] (the torso, off by default) holds a frame at the
//!    orientation it had at the first tick: `alpha* = k_p log(R_0 R^T) - k_d
//!    omega` (world axes), `k_p = stiffness omega0^2`, critically damped.
//!
//! The QP's sole of each foot is the largest rectangle centred on the foot
//! frame's origin, along its axes, inside the configured sole polygon (the
//! rectangle cone of [`ContactShape::Rectangle`] is centred on the frame):
//! an inner approximation, exact for a rectangle centred on the frame.
//!
//! Every buffer is allocated by [`TorqueBalanceController::new`]: a tick
//! allocates nothing (`tests/tests/alloc_free.rs` counts).

use std::fmt;

use nalgebra::{Vector2, Vector3};
use rmp_core::algorithm::{
    center_of_mass_from_kinematics, centroidal_momentum_matrix_from_kinematics, forward_kinematics,
    frame_jacobian_from_kinematics, frame_pose,
};
use rmp_core::spatial::log_so3;
use rmp_core::{Model, RmpError, Se3, Twist, Workspace};
use serde::{Deserialize, Serialize};

#[cfg(doc)]
use crate::config::StepParams;
use crate::config::{ConfigError, StepConfig, StepLimits};
use crate::planner::{ActiveSwing, CentroidalState, FootState, MeasuredState, PlannerEvent, StepKind, StepPlanner};
use crate::{
    BalanceController, BalanceRegulator, Contact, ContactKind, ContactShape, ControllerConfig, DesiredMotion,
    FrameAccelerationTask, FrameMotion, RegulatorGains, TorqueContact, TorqueQp, TorqueQpError, TorqueQpParams,
    TorqueSolution, TorqueState, TorqueTargets, MAX_FRAME_MOTIONS,
};

/// The settings of a [`TorqueBalanceController`] beside the feet and the
/// stepping parameters of its [`StepConfig`]. In TOML
/// ([`TorqueBalanceSettings::from_toml`]) every field is optional, with the
/// defaults below; `regulator`, `hierarchy` and `qp` are tables of their
/// types' fields, `upright` a table with a `frame`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TorqueBalanceSettings {
    /// The control period (s). Default 0.001 (1 kHz).
    pub dt: f64,
    /// The regulator's gains; its `horizon` (s) is the time over which the
    /// desired CoM velocity and `k_G` are reached. Default: the regulator's
    /// defaults with `horizon` 0.05 s (the MuJoCo harness's).
    pub regulator: RegulatorGains,
    /// The velocity hierarchy's configuration. Default: its defaults, but
    /// without `velocity_limits` each joint's bound is the robot file's
    /// velocity limit ([`Joint::velocity`](rmp_core::model::Joint::velocity);
    /// `velocity_limit` for a joint without one): the hierarchy's velocities
    /// are the posture task's targets, which the actuators can follow up to
    /// their limits, not motor commands to keep slow. (On the G1, 20-37
    /// rad/s instead of 5: 4 to 5 N s more on the front diagonal pushes of
    /// the guide's MuJoCo experiments, 3 on the side ones.)
    pub hierarchy: ControllerConfig,
    /// The torque QP's weights and gains. Default: its defaults. Its
    /// inertia task's (`inertia_weight`, `inertia_stiffness`,
    /// `inertia_damping`) come from the [`StepConfig`]'s parameters instead,
    /// the TOML configuration's.
    pub qp: TorqueQpParams,
    /// Coulomb friction of the soles. Default 0.7 (rubber on a hard floor).
    pub friction: f64,
    /// Least normal force of a held sole (N). Default 5: a margin against
    /// unloading a foot that is not meant to lift.
    pub min_normal_force: f64,
    /// Weight of the swing foot's acceleration task, per `(m/s^2)^2` and
    /// `(rad/s^2)^2`. Default 100: ten times the CoM task's, the foot
    /// follows its path while the CoM task keeps the balance.
    pub swing_weight: f64,
    /// Whether the planner may start steps (false: both feet stay down).
    /// Default true.
    pub stepping: bool,
    /// A frame (the torso) held at its orientation of the first tick, or
    /// `None` (the default): the posture task alone keeps the upper body.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub upright: Option<UprightTask>,
}

impl TorqueBalanceSettings {
    /// Reads settings from TOML (a missing field takes its default; an
    /// unknown one is an error). The values are checked by
    /// [`TorqueBalanceController::new`].
    ///
    /// # Errors
    /// [`TorqueBalanceError::Setting`] naming the TOML problem (its line and
    /// column, the field).
    pub fn from_toml(text: &str) -> Result<Self, TorqueBalanceError> {
        toml::from_str(text).map_err(|e| TorqueBalanceError::Setting(format!("TOML: {e}")))
    }

    /// The settings as TOML (every field written).
    ///
    /// # Errors
    /// [`TorqueBalanceError::Setting`] for a value TOML cannot hold.
    pub fn to_toml(&self) -> Result<String, TorqueBalanceError> {
        toml::to_string(self).map_err(|e| TorqueBalanceError::Setting(format!("TOML: {e}")))
    }
}

/// A frame held at the orientation it had at the controller's first tick by
/// an angular acceleration task of the torque QP (the module docs give the
/// law). In TOML `frame` is required, the others default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UprightTask {
    /// The frame's name (e.g. the torso link).
    pub frame: String,
    /// Stiffness in units of `omega0^2` (the LIPM's, from the leg length), so
    /// that one value suits robots of any size; the damping is critical.
    /// Default 7: the orientation error's time constant `1 / (sqrt(7)
    /// omega0)`, about a third of the LIPM's, fast against the fall it resists.
    #[serde(default = "UprightTask::default_stiffness")]
    pub stiffness: f64,
    /// Weight of its angular rows, per `(rad/s^2)^2`. Default 10: the CoM
    /// task's weight, below the swing foot's (the torso gives way first).
    #[serde(default = "UprightTask::default_weight")]
    pub weight: f64,
}

impl UprightTask {
    /// The task on `frame` with the default stiffness and weight.
    pub fn new(frame: &str) -> Self {
        Self {
            frame: frame.to_string(),
            stiffness: Self::default_stiffness(),
            weight: Self::default_weight(),
        }
    }

    fn default_stiffness() -> f64 {
        7.0
    }

    fn default_weight() -> f64 {
        10.0
    }
}

impl Default for TorqueBalanceSettings {
    fn default() -> Self {
        Self {
            dt: 0.001,
            regulator: RegulatorGains {
                horizon: 0.05,
                ..RegulatorGains::default()
            },
            hierarchy: ControllerConfig::default(),
            qp: TorqueQpParams::default(),
            friction: 0.7,
            min_normal_force: 5.0,
            swing_weight: 100.0,
            stepping: true,
            upright: None,
        }
    }
}

/// Why a [`TorqueBalanceController`] could not be made or could not tick;
/// each names the problem.
#[derive(Debug, Clone, PartialEq)]
pub enum TorqueBalanceError {
    /// The stepping configuration (feet, soles, parameters).
    Config(ConfigError),
    /// A setting out of its range (names it).
    Setting(String),
    /// rmp-core, the regulator or the hierarchy (a bad state: names it).
    Rmp(RmpError),
    /// The torque QP.
    Qp(TorqueQpError),
    /// The tick's time did not move forward (s): the state is stale.
    StaleState {
        /// The last tick's time.
        previous: f64,
        /// This tick's.
        time: f64,
    },
}

impl fmt::Display for TorqueBalanceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Config(e) => write!(f, "torque balance: {e}"),
            Self::Setting(m) => write!(f, "torque balance setting: {m}"),
            Self::Rmp(e) => write!(f, "torque balance: {e}"),
            Self::Qp(e) => write!(f, "torque balance: {e}"),
            Self::StaleState { previous, time } => write!(
                f,
                "torque balance: stale state, time {time} s does not follow the last tick's {previous} s"
            ),
        }
    }
}

impl std::error::Error for TorqueBalanceError {}

impl From<ConfigError> for TorqueBalanceError {
    fn from(e: ConfigError) -> Self {
        Self::Config(e)
    }
}

impl From<RmpError> for TorqueBalanceError {
    fn from(e: RmpError) -> Self {
        Self::Rmp(e)
    }
}

impl From<TorqueQpError> for TorqueBalanceError {
    fn from(e: TorqueQpError) -> Self {
        Self::Qp(e)
    }
}

/// One foot of the controller.
#[derive(Debug, Clone, Copy)]
struct Foot {
    frame: usize,
    /// The sole's vertices in the foot frame (the first `len`).
    vertices: [Vector3<f64>; crate::config::MAX_SOLE_VERTICES],
    len: usize,
}

/// The full torque-level balance controller (see the [module docs](self)).
///
/// # Example
/// ```
/// use rmp_control::config::{FootConfig, StepConfig, StepParams};
/// use rmp_control::torque_balance::{TorqueBalanceController, TorqueBalanceSettings};
/// use rmp_control::TorqueState;
/// use rmp_core::{Model, Se3, Twist};
/// let model = Model::humanoid();
/// let sole = vec![[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]];
/// let foot = |frame: &str| FootConfig { frame: frame.into(), sole: sole.clone() };
/// let (q, base) = (vec![0.0; model.nq()], Se3::identity());
/// let config = StepConfig::from_model(&model, &q, &base, foot("left_sole"), foot("right_sole"), StepParams::default())?;
/// let mut controller = TorqueBalanceController::new(&model, &config, TorqueBalanceSettings::default())?;
/// let (qd, v0) = (vec![0.0; model.nq()], Twist::zeros());
/// let state = TorqueState { q: &q, base: &base, qdot: &qd, v0: &v0 };
/// let solution = controller.tick(0.0, &state)?;
/// assert!(solution.tau.iter().all(|t| t.is_finite()));
/// # Ok::<(), rmp_control::torque_balance::TorqueBalanceError>(())
/// ```
#[derive(Clone)]
pub struct TorqueBalanceController {
    model: Model,
    ws: Workspace,
    settings: TorqueBalanceSettings,
    limits: StepLimits,
    feet: [Foot; 2],
    planner: StepPlanner,
    regulator: BalanceRegulator,
    hierarchy: BalanceController,
    qp: TorqueQp,
    /// Both soles' vertices as support points, and one sole's.
    support: Vec<(usize, Vector3<f64>)>,
    nominal_q: Vec<f64>,
    /// The orientation of the swing foot at lift-off.
    swing_rotation: nalgebra::Matrix3<f64>,
    /// The upright task's frame and its orientation at the first tick.
    upright: Option<(usize, Option<nalgebra::Matrix3<f64>>)>,
    last_time: Option<f64>,
    last_event: PlannerEvent,
    /// The last tick's desired motion.
    desired: DesiredMotion,
}

impl TorqueBalanceController {
    /// A controller for `model` on the feet of `config` (their frames and
    /// sole polygons, the stepping parameters).
    ///
    /// # Errors
    /// [`TorqueBalanceError::Config`] for a bad configuration or a foot frame
    /// the model lacks; [`TorqueBalanceError::Setting`] for a setting out of
    /// range or a sole whose polygon does not contain its frame's origin;
    /// the regulator's, hierarchy's and QP's construction errors.
    pub fn new(
        model: &Model,
        config: &StepConfig,
        settings: TorqueBalanceSettings,
    ) -> Result<Self, TorqueBalanceError> {
        let limits = config.resolve()?;
        config.check_frames(model)?;
        if !model.is_floating() {
            return Err(TorqueBalanceError::Setting(
                "the torque balance controller needs a floating-base model".into(),
            ));
        }
        for (name, value) in [("dt", settings.dt), ("friction", settings.friction)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(TorqueBalanceError::Setting(format!(
                    "{name} = {value} must be positive and finite"
                )));
            }
        }
        for (name, value) in [
            ("min_normal_force", settings.min_normal_force),
            ("swing_weight", settings.swing_weight),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(TorqueBalanceError::Setting(format!(
                    "{name} = {value} must be finite and >= 0"
                )));
            }
        }
        let upright = match &settings.upright {
            None => None,
            Some(task) => {
                for (name, value) in [("upright stiffness", task.stiffness), ("upright weight", task.weight)] {
                    if !(value.is_finite() && value >= 0.0) {
                        return Err(TorqueBalanceError::Setting(format!(
                            "{name} = {value} must be finite and >= 0"
                        )));
                    }
                }
                Some((model.frame_id(&task.frame)?, None))
            }
        };
        let mut feet = [Foot {
            frame: 0,
            vertices: [Vector3::zeros(); crate::config::MAX_SOLE_VERTICES],
            len: 0,
        }; 2];
        let mut contacts = Vec::with_capacity(2);
        let mut torque_contacts = Vec::with_capacity(2);
        for (foot, cfg) in feet.iter_mut().zip([&config.left, &config.right]) {
            foot.frame = model.frame_id(&cfg.frame)?;
            foot.len = cfg.sole.len();
            for (slot, v) in foot.vertices.iter_mut().zip(&cfg.sole) {
                *slot = Vector3::new(v[0], v[1], 0.0);
            }
            let (half_length, half_width) = centred_rectangle(&cfg.sole).ok_or_else(|| {
                TorqueBalanceError::Setting(format!(
                    "the sole of `{}` does not contain its frame's origin: the QP's sole rectangle is centred there",
                    cfg.frame
                ))
            })?;
            contacts.push(Contact {
                frame: foot.frame,
                kind: ContactKind::Surface,
            });
            torque_contacts.push(TorqueContact {
                frame: foot.frame,
                shape: ContactShape::Rectangle {
                    half_length,
                    half_width,
                },
                friction: settings.friction,
                min_normal_force: settings.min_normal_force,
            });
        }
        let frames = [feet[0].frame, feet[1].frame];
        let mut regulator = BalanceRegulator::new(model, &frames, settings.regulator.clone())?;
        let mut support = Vec::with_capacity(2 * crate::config::MAX_SOLE_VERTICES);
        fill_support(&mut support, &feet, None);
        regulator.set_support_points(&support)?;
        let mut hierarchy_config = settings.hierarchy.clone();
        if hierarchy_config.velocity_limits.is_none() {
            // The file's limits (the velocity_limit where it has none).
            let limit = hierarchy_config.velocity_limit;
            let file = model
                .joints()
                .iter()
                .map(|j| if j.velocity.is_finite() { j.velocity } else { limit });
            hierarchy_config.velocity_limits = Some(file.collect());
        }
        let hierarchy = BalanceController::new(model, &contacts, settings.dt, hierarchy_config)?;
        let qp_params = TorqueQpParams {
            inertia_weight: limits.inertia_weight,
            inertia_stiffness: limits.inertia_stiffness,
            inertia_damping: limits.inertia_damping,
            ..settings.qp.clone()
        };
        let qp = TorqueQp::new(model, &torque_contacts, qp_params)?;
        Ok(Self {
            ws: Workspace::new(model),
            model: model.clone(),
            limits,
            feet,
            planner: StepPlanner::new(config)?,
            regulator,
            hierarchy,
            qp,
            support,
            nominal_q: vec![0.0; model.nq()],
            swing_rotation: nalgebra::Matrix3::identity(),
            upright,
            last_time: None,
            last_event: PlannerEvent::None,
            desired: DesiredMotion::at_rest(Vector3::zeros()),
            settings,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &TorqueBalanceSettings {
        &self.settings
    }

    /// The step planner (its swing in progress, the steps taken).
    pub fn planner(&self) -> &StepPlanner {
        &self.planner
    }

    /// What the planner did in the last tick.
    pub fn last_event(&self) -> PlannerEvent {
        self.last_event
    }

    /// The torque QP (its contacts; which are held).
    pub fn qp(&self) -> &TorqueQp {
        &self.qp
    }

    /// The velocity hierarchy (its last output).
    pub fn hierarchy(&self) -> &BalanceController {
        &self.hierarchy
    }

    /// The last tick's desired motion: the regulator's (CoM, its velocity
    /// and `k_G` one `horizon` ahead, the nominal CRB inertia), a swing
    /// foot's path as its frame motion (at rest before the first tick).
    pub fn desired(&self) -> &DesiredMotion {
        &self.desired
    }

    /// One tick at `time` (s) on the measured state: the joint torques and
    /// the QP's accelerations and contact wrenches. The feet's contact is
    /// told by their height and speed (the planner's thresholds).
    ///
    /// # Errors
    /// [`TorqueBalanceError::StaleState`] for a time that is not after the
    /// last tick's (or not finite); [`TorqueBalanceError::Rmp`] for a state
    /// of the wrong length or not finite (naming it);
    /// [`TorqueBalanceError::Qp`] when the torque QP has no solution.
    pub fn tick(&mut self, time: f64, state: &TorqueState<'_>) -> Result<&TorqueSolution, TorqueBalanceError> {
        if !time.is_finite() || self.last_time.is_some_and(|t| time <= t) {
            return Err(TorqueBalanceError::StaleState {
                previous: self.last_time.unwrap_or(f64::NEG_INFINITY),
                time,
            });
        }
        let model = &self.model;
        rmp_core::validate::check_vector("qdot", state.qdot, model.nq())?;
        rmp_core::validate::check_finite("v0", state.v0.as_slice())?;
        forward_kinematics(model, &mut self.ws, state.q, state.base)?;
        let (centroidal, feet) = self.measure(state)?;
        self.last_time = Some(time);

        // 1. The planner.
        self.last_event = if self.settings.stepping {
            self.planner
                .update(&MeasuredState { centroidal, feet }, self.settings.dt)
        } else {
            PlannerEvent::None
        };
        match self.last_event {
            PlannerEvent::Started(step) => {
                self.hierarchy.set_contact_active(step.foot, false)?;
                self.qp.set_contact_active(step.foot, false)?;
                fill_support(&mut self.support, &self.feet, Some(1 - step.foot));
                self.regulator.set_support_points(&self.support)?;
                self.swing_rotation = frame_pose(&self.model, &self.ws, self.feet[step.foot].frame).rotation;
            }
            PlannerEvent::Landed(foot) => {
                self.hierarchy.set_contact_active(foot, true)?;
                self.qp.set_contact_active(foot, true)?;
                fill_support(&mut self.support, &self.feet, None);
                self.regulator.set_support_points(&self.support)?;
            }
            PlannerEvent::None | PlannerEvent::Replanned(_) => {}
        }

        // 2. The regulator (the CoM lowered while a capture step swings); the
        // swing foot's path at level 2.
        let drop = match self.planner.swing() {
            Some(swing) if swing.step.kind == StepKind::Capture => self.limits.swing_drop,
            _ => 0.0,
        };
        self.regulator.set_height_drop(drop)?;
        let mut desired: DesiredMotion = *self.regulator.desired(state.q, state.base, state.qdot, state.v0)?;
        let swing = self.planner.swing().copied();
        let mut frame_tasks = [FrameAccelerationTask {
            frame: 0,
            acceleration: Twist::zeros(),
            angular_weight: 0.0,
            linear_weight: 0.0,
        }; 2];
        let mut frame_count = 0;
        if let Some(swing) = &swing {
            let (motion, task) = self.swing_tasks(swing, state)?;
            desired.frame_motions = [None; MAX_FRAME_MOTIONS];
            desired.frame_motions[0] = Some(motion);
            frame_tasks[0] = task;
            frame_count = 1;
        }
        if let Some(task) = self.upright_task(state)? {
            frame_tasks[frame_count] = task;
            frame_count += 1;
        }

        // 3. The hierarchy's velocity.
        let commanded = self
            .hierarchy
            .tick(state.q, state.base, state.qdot, state.v0, &desired)?;
        let p = &self.settings.qp;
        let lead = if p.posture_stiffness > 0.0 {
            p.posture_damping / p.posture_stiffness
        } else {
            0.0
        };
        for ((nominal, q), qd) in self.nominal_q.iter_mut().zip(state.q).zip(&commanded.joint_velocities) {
            *nominal = q + lead * qd;
        }

        // 4. The torque QP (the inertia task toward the regulator's nominal I_G).
        self.desired = desired;
        self.qp.set_inertia_target(desired.crb_inertia)?;
        let horizon = self.settings.regulator.horizon;
        let targets = TorqueTargets {
            com_acceleration: (desired.com_velocity - centroidal.com_velocity) / horizon,
            angular_momentum_rate: (desired.angular_momentum - centroidal.angular_momentum) / horizon,
            nominal_q: &self.nominal_q,
            frames: &frame_tasks[..frame_count],
        };
        Ok(self.qp.solve(state, &targets)?)
    }

    /// The measured centroidal state and feet (after forward kinematics).
    fn measure(&mut self, state: &TorqueState<'_>) -> Result<(CentroidalState, [FootState; 2]), TorqueBalanceError> {
        let model = &self.model;
        let com = center_of_mass_from_kinematics(model, &self.ws)?;
        let ag = centroidal_momentum_matrix_from_kinematics(model, &mut self.ws)?;
        let momentum = ag.fixed_columns::<6>(0) * state.v0
            + ag.columns(6, model.nq()) * nalgebra::DVectorView::from_slice(state.qdot, state.qdot.len());
        let centroidal = CentroidalState {
            com,
            com_velocity: momentum.fixed_rows::<3>(3) / model.total_mass(),
            angular_momentum: momentum.fixed_rows::<3>(0).into_owned(),
        };
        let mut feet = [FootState {
            position: Vector3::zeros(),
            yaw: 0.0,
            vertical_speed: 0.0,
            contact: None,
        }; 2];
        for (out, foot) in feet.iter_mut().zip(&self.feet) {
            let pose = frame_pose(model, &self.ws, foot.frame);
            let twist = body_twist(frame_jacobian_from_kinematics(model, &mut self.ws, foot.frame)?, state);
            let velocity = pose.rotation * twist.fixed_rows::<3>(3);
            *out = FootState {
                position: pose.translation,
                yaw: pose.rotation[(1, 0)].atan2(pose.rotation[(0, 0)]),
                vertical_speed: velocity.z,
                contact: None,
            };
        }
        Ok((centroidal, feet))
    }

    /// The upright frame's acceleration task (the module docs give the law),
    /// its reference orientation recorded at the first tick; `None` without
    /// an [`UprightTask`].
    fn upright_task(&mut self, state: &TorqueState<'_>) -> Result<Option<FrameAccelerationTask>, TorqueBalanceError> {
        let (Some(settings), Some((frame, reference))) = (&self.settings.upright, &mut self.upright) else {
            return Ok(None);
        };
        let frame = *frame;
        let rotation = frame_pose(&self.model, &self.ws, frame).rotation;
        let reference = *reference.get_or_insert(rotation);
        let twist = body_twist(frame_jacobian_from_kinematics(&self.model, &mut self.ws, frame)?, state);
        let omega = rotation * twist.fixed_rows::<3>(0);
        let omega0 = self.limits.omega0;
        let (kp, kd) = (
            settings.stiffness * omega0 * omega0,
            2.0 * settings.stiffness.sqrt() * omega0,
        );
        // World angular acceleration, then the body one: d/dt (R^T w) = R^T dw/dt.
        let angular = rotation.transpose() * (kp * log_so3(&(reference * rotation.transpose())) - kd * omega);
        Ok(Some(FrameAccelerationTask {
            frame,
            acceleration: Twist::new(angular.x, angular.y, angular.z, 0.0, 0.0, 0.0),
            angular_weight: settings.weight,
            linear_weight: 0.0,
        }))
    }

    /// The swing foot's level-2 velocity and its acceleration task, from its
    /// path and the measured pose.
    fn swing_tasks(
        &mut self,
        swing: &ActiveSwing,
        state: &TorqueState<'_>,
    ) -> Result<(FrameMotion, FrameAccelerationTask), TorqueBalanceError> {
        let frame = self.feet[swing.step.foot].frame;
        let pose: Se3 = frame_pose(&self.model, &self.ws, frame);
        let twist = body_twist(frame_jacobian_from_kinematics(&self.model, &mut self.ws, frame)?, state);
        let (omega_b, v_b) = (
            twist.fixed_rows::<3>(0).into_owned(),
            twist.fixed_rows::<3>(3).into_owned(),
        );
        let velocity = pose.rotation * v_b;
        let omega = pose.rotation * omega_b;
        let [p_ref, v_ref, a_ref] = swing.trajectory.sample(swing.elapsed);
        // The orientation error as a world rotation vector: R_ref R^T = exp(S(e)).
        let rotation_error = log_so3(&(self.swing_rotation * pose.rotation.transpose()));
        let l = &self.limits;
        let motion = FrameMotion {
            frame,
            angular_velocity: Some(l.swing_feedback * rotation_error),
            linear_velocity: Some(v_ref + l.swing_feedback * (p_ref - pose.translation)),
        };
        // World accelerations, then the body acceleration the task takes:
        // d/dt (R^T w) = R^T dw/dt, d/dt (R^T v) = R^T dv/dt - omega_b x v_b.
        let linear = a_ref + l.swing_kp * (p_ref - pose.translation) + l.swing_kd * (v_ref - velocity);
        let angular = l.swing_kp * rotation_error - l.swing_kd * omega;
        let rt = pose.rotation.transpose();
        let body_linear = rt * linear - omega_b.cross(&v_b);
        let body_angular = rt * angular;
        let task = FrameAccelerationTask {
            frame,
            acceleration: Twist::new(
                body_angular.x,
                body_angular.y,
                body_angular.z,
                body_linear.x,
                body_linear.y,
                body_linear.z,
            ),
            angular_weight: self.settings.swing_weight,
            linear_weight: self.settings.swing_weight,
        };
        Ok((motion, task))
    }
}

/// The body twist `J [v0; qdot]` of a frame from its body Jacobian.
fn body_twist(jacobian: &nalgebra::Matrix6xX<f64>, state: &TorqueState<'_>) -> Twist {
    let nq = state.qdot.len();
    jacobian.fixed_columns::<6>(0) * state.v0
        + jacobian.columns(6, nq) * nalgebra::DVectorView::from_slice(state.qdot, state.qdot.len())
}

/// The support points: both soles' vertices, or only foot `only`'s.
fn fill_support(support: &mut Vec<(usize, Vector3<f64>)>, feet: &[Foot; 2], only: Option<usize>) {
    support.clear();
    for (k, foot) in feet.iter().enumerate() {
        if only.is_none_or(|o| o == k) {
            support.extend(foot.vertices[..foot.len].iter().map(|v| (foot.frame, *v)));
        }
    }
}

/// The half sizes of the largest axis-aligned rectangle centred on the
/// origin inside the convex polygon `sole` (the rectangle of the polygon's
/// bounding box's nearer sides, shrunk until its corners are inside);
/// `None` when the origin is not strictly inside.
fn centred_rectangle(sole: &[[f64; 2]]) -> Option<(f64, f64)> {
    let n = sole.len();
    let v = |i: usize| Vector2::new(sole[i % n][0], sole[i % n][1]);
    // Edges as n . x <= d with outward n; orientation from the signed area.
    let area2: f64 = (0..n).map(|i| v(i).perp(&v(i + 1))).sum();
    let orientation = area2.signum();
    let mut edges = Vec::with_capacity(n);
    for i in 0..n {
        let (a, b) = (v(i), v(i + 1));
        let d = b - a;
        let normal = Vector2::new(d.y, -d.x) * orientation;
        let offset = normal.dot(&a);
        if offset <= 0.0 {
            return None;
        }
        edges.push((normal, offset));
    }
    let (lo, hi) = sole.iter().fold(
        (Vector2::repeat(f64::INFINITY), Vector2::repeat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.inf(&Vector2::new(p[0], p[1])), hi.sup(&Vector2::new(p[0], p[1]))),
    );
    let half = Vector2::new((-lo.x).min(hi.x), (-lo.y).min(hi.y));
    let mut scale = 1.0_f64;
    for corner in [
        Vector2::new(half.x, half.y),
        Vector2::new(-half.x, half.y),
        Vector2::new(-half.x, -half.y),
        Vector2::new(half.x, -half.y),
    ] {
        for (normal, offset) in &edges {
            let reach = normal.dot(&corner);
            if reach > 0.0 {
                scale = scale.min(offset / reach);
            }
        }
    }
    Some((scale * half.x, scale * half.y))
}

#[cfg(test)]
mod tests {
    use super::centred_rectangle;

    #[test]
    fn the_centred_rectangle_of_an_off_centre_sole_and_of_a_diamond() {
        // The G1's sole: 12 cm ahead, 5 cm behind, 3 cm to each side.
        let g1 = [[0.12, 0.03], [-0.05, 0.03], [-0.05, -0.03], [0.12, -0.03]];
        let (x, y) = centred_rectangle(&g1).unwrap();
        assert!((x - 0.05).abs() < 1e-15 && (y - 0.03).abs() < 1e-15);
        // A diamond |x| + |y| <= 1: the bounding box's corners are outside,
        // shrunk by half they touch its edges.
        let diamond = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
        let (x, y) = centred_rectangle(&diamond).unwrap();
        assert!((x - 0.5).abs() < 1e-15 && (y - 0.5).abs() < 1e-15);
        // The origin on an edge or outside: no centred rectangle.
        assert!(centred_rectangle(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]).is_none());
        assert!(centred_rectangle(&[[1.0, 1.0], [2.0, 1.0], [2.0, 2.0]]).is_none());
    }
}
