//! [`BalanceController`]: the prioritized QP hierarchy, one tick at a time.

use clarabel::solver::SolverStatus;
use nalgebra::{Cholesky, DMatrix, DVector, Dyn, Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::motion::{DesiredMotion, MAX_FRAME_MOTIONS};
use crate::qp::{Level, LevelQp};
use rmp_core::algorithm::crb_inertia_jacobian::crb_inertia_jacobian;
use rmp_core::algorithm::shaping::robot_scales;
use rmp_core::algorithm::{
    center_of_mass_from_kinematics, centroidal_momentum_matrix_from_kinematics, com_jacobian_from_kinematics,
    crb_inertia_from_kinematics, forward_kinematics, frame_jacobian_from_kinematics, frame_pose, InertiaFrame,
};
use rmp_core::validate::{check_finite, check_vector};
use rmp_core::{Model, Result, RmpError, Se3, Twist, Workspace, MAX_CONTACTS};

/// How a contact frame touches the ground.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactKind {
    /// A foot flat on the ground: the frame's whole body twist is zero (6 rows).
    Surface,
    /// A point contact: the frame origin's velocity is zero (3 rows).
    Point,
}

/// A contact held at level 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Contact {
    /// Index in [`Model::frames`].
    pub frame: usize,
    /// Surface (6D) or point (3D).
    pub kind: ContactKind,
}

impl Contact {
    /// A 6D (flat foot) contact at the frame `name`.
    ///
    /// # Errors
    /// [`RmpError::UnknownFrame`].
    pub fn surface(model: &Model, name: &str) -> Result<Self> {
        Ok(Self {
            frame: model.frame_id(name)?,
            kind: ContactKind::Surface,
        })
    }

    /// A 3D (point) contact at the origin of the frame `name`.
    ///
    /// # Errors
    /// [`RmpError::UnknownFrame`].
    pub fn point(model: &Model, name: &str) -> Result<Self> {
        Ok(Self {
            frame: model.frame_id(name)?,
            kind: ContactKind::Point,
        })
    }

    fn rows(&self) -> usize {
        match self.kind {
            ContactKind::Surface => 6,
            ContactKind::Point => 3,
        }
    }
}

/// Weights, gains and limits of a [`BalanceController`]. `M` is the robot's
/// mass and `L` its RMS radius about the CoM at the zero pose (as in
/// inertia shaping), so that every level's rows are in comparable units.
/// TOML: every field optional, the defaults below.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    /// Weight of the CoM velocity rows of level 2 (per m/s). Default 1.
    pub com_weight: f64,
    /// Weight of the rows of a [`FrameMotion`] at level 2 (per m/s and per
    /// rad/s). Default 1.
    ///
    /// [`FrameMotion`]: crate::FrameMotion
    pub frame_weight: f64,
    /// Weight of the angular momentum rows of level 2, on `k_G / (M L)`
    /// (per m/s: the speed of a point at radius `L`). Default 1.
    pub angular_momentum_weight: f64,
    /// CoM position feedback `K_c` (1/s): the level-2 CoM velocity task is
    /// `com_velocity + K_c (com - c)`. Default 0 (a [`BalanceRegulator`]
    /// puts its feedback in `com_velocity`).
    ///
    /// [`BalanceRegulator`]: crate::BalanceRegulator
    pub com_gain: f64,
    /// Inertia feedback `K_I` (1/s): the level-3 task is the rate
    /// `dI_G/dt = K_I (I* - I_G)` of the centroidal rotational CRB inertia.
    /// Default 2.
    pub inertia_gain: f64,
    /// Damping `lambda^2` of level 3 (its cost is `|J_I x - e_I|^2 + lambda^2 |x|^2`,
    /// rows weighted as `1/(M L^2)`, velocities in rad/s): an inertia rate
    /// that the joints can only reach fast is given up rather than chased
    /// at the velocity limits. Default 1e-3.
    pub inertia_damping: f64,
    /// Posture feedback `K_p` (1/s): the level-4 task is `qd = K_p (q_nom - q)`.
    /// Default 2.
    pub posture_gain: f64,
    /// Joint velocity limit (rad/s, m/s for prismatic joints), every joint.
    /// Default 5.
    pub velocity_limit: f64,
    /// Per-joint velocity limits, in [`Model::joint_names`] order; overrides
    /// `velocity_limit`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub velocity_limits: Option<Vec<f64>>,
    /// Distance (rad or m) kept from each position limit: a joint may not
    /// move past `limit - margin` within the tick. Default 0.01.
    pub position_margin: f64,
    /// Nominal joint vector of the posture task; `None`: the `q` of the first tick.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nominal_q: Option<Vec<f64>>,
    /// The last level solved (2, 3 or 4; for diagnostics and tests). Default 4.
    pub last_level: usize,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            com_weight: 1.0,
            frame_weight: 1.0,
            angular_momentum_weight: 1.0,
            com_gain: 0.0,
            inertia_gain: 2.0,
            inertia_damping: 1e-3,
            posture_gain: 2.0,
            velocity_limit: 5.0,
            velocity_limits: None,
            position_margin: 0.01,
            nominal_q: None,
            last_level: 4,
        }
    }
}

/// What became of a level in a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LevelStatus {
    /// The QP was solved (to clarabel's full or reduced accuracy).
    Solved,
    /// The level was not run (no inertia target, or past `last_level`).
    Skipped,
    /// The solver failed; the result of the level above was kept.
    Failed,
}

/// The result of a [`BalanceController::tick`].
#[derive(Debug, Clone, PartialEq)]
pub struct TickOutput {
    /// Commanded joint velocities `qd` (rad/s, m/s), [`Model::joint_names`] order.
    pub joint_velocities: Vec<f64>,
    /// Commanded base body twist `[omega_b; v_b]` (zero with a fixed base).
    pub base_twist: Twist,
    /// `max |J_c [v0; qd]|` over the contact rows (rad/s, m/s).
    pub contact_residual: f64,
    /// Weighted task residual norms of levels 2, 3 and 4 (0 when skipped).
    pub task_residuals: [f64; 3],
    /// Status of levels 2, 3 and 4.
    pub levels: [LevelStatus; 3],
    /// Interior-point iterations of levels 2, 3 and 4 (0 for a level that
    /// the exact active-set solve settled: see the [module docs](super)).
    pub iterations: [u32; 3],
    /// The measured CoM (m, world).
    pub com: Vector3<f64>,
    /// The measured CoM velocity (m/s), from the given `qd` and base twist.
    pub com_velocity: Vector3<f64>,
    /// The measured centroidal angular momentum `k_G` (kg m^2/s, world axes).
    pub angular_momentum: Vector3<f64>,
    /// The measured centroidal rotational CRB inertia `I_G` (kg m^2, world axes).
    pub crb_inertia: Matrix3<f64>,
}

/// A control-rate balance controller: each tick, joint velocities (and the
/// base twist) from a hierarchy of QPs (see the [module docs](super)).
///
/// # Example
/// ```
/// use rmp_control::{BalanceController, Contact, ControllerConfig, DesiredMotion};
/// use rmp_core::{Model, Se3, Twist};
/// let model = Model::humanoid();
/// let feet = [Contact::surface(&model, "left_sole")?, Contact::surface(&model, "right_sole")?];
/// let mut controller = BalanceController::new(&model, &feet, 0.002, ControllerConfig::default())?;
/// let (q, base) = (vec![0.0; model.nq()], Se3::identity());
/// let (qd, v0) = (vec![0.0; model.nq()], Twist::zeros());
/// let mut desired = DesiredMotion::at_rest(controller.com_at(&q, &base)?);
/// desired.com_velocity.x = 0.05; // move the CoM forward at 5 cm/s
/// let out = controller.tick(&q, &base, &qd, &v0, &desired)?;
/// assert!(out.contact_residual < 1e-9);
/// # Ok::<(), rmp_core::RmpError>(())
/// ```
#[derive(Debug, Clone)]
pub struct BalanceController {
    model: Model,
    ws: Workspace,
    contacts: Vec<Contact>,
    /// Which contacts are held (all, at construction).
    active: Vec<bool>,
    dt: f64,
    config: ControllerConfig,
    velocity_limits: Vec<f64>,
    nominal_q: Vec<f64>,
    has_nominal: bool,
    /// `M L` and `M L^2` (see [`ControllerConfig`]).
    moment_scale: f64,
    inertia_scale: f64,
    /// Joint columns start here (6 with a floating base, else 0).
    offset: usize,
    /// The contact rows `J_c` (rows x nx).
    contact_matrix: DMatrix<f64>,
    /// Weighted task rows and targets of levels 2, 3 and 4.
    task: [DMatrix<f64>; 3],
    target: [Vec<f64>; 3],
    /// The frozen rows (levels 2 and 3 stacked) and their optima.
    frozen: DMatrix<f64>,
    frozen_values: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Columns held at a bound by a level above.
    fixed: Vec<bool>,
    /// The measured `[v0; qd]`.
    measured: Vec<f64>,
    level2: LevelQp,
    level3: LevelQp,
    /// Level 4 below levels 2 and 3, and below level 2 only.
    level4_after3: LevelQp,
    level4_after2: LevelQp,
    x: DVector<f64>,
    gram: DMatrix<f64>,
    u: DVector<f64>,
    output: TickOutput,
}

impl BalanceController {
    /// A controller for `model` holding `contacts`, ticking every `dt` seconds.
    /// Allocates every buffer; the QP solvers are set up on the first tick.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for a non-positive `dt`, bad gains,
    /// weights or limits, a frame listed twice or more than
    /// [`MAX_CONTACTS`] contacts; [`RmpError::UnknownFrame`];
    /// [`RmpError::Shape`] for `nominal_q` or `velocity_limits` of the wrong
    /// length; [`RmpError::InvalidInput`] also for a massless robot and a
    /// robot with ball joints.
    pub fn new(model: &Model, contacts: &[Contact], dt: f64, config: ControllerConfig) -> Result<Self> {
        let bad = |m: String| Err(RmpError::InvalidInput(m));
        crate::check_one_velocity_per_coordinate(model)?;
        if !(dt.is_finite() && dt > 0.0) {
            return bad(format!("the tick dt must be positive and finite, got {dt}"));
        }
        let c = &config;
        for (name, value) in [
            ("com_weight", c.com_weight),
            ("frame_weight", c.frame_weight),
            ("angular_momentum_weight", c.angular_momentum_weight),
            ("com_gain", c.com_gain),
            ("inertia_gain", c.inertia_gain),
            ("inertia_damping", c.inertia_damping),
            ("posture_gain", c.posture_gain),
            ("position_margin", c.position_margin),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return bad(format!("{name} must be finite and >= 0, got {value}"));
            }
        }
        if !(2..=4).contains(&c.last_level) {
            return bad(format!("last_level must be 2, 3 or 4, got {}", c.last_level));
        }
        let n = model.nq();
        let velocity_limits = match &c.velocity_limits {
            Some(v) => {
                check_vector("velocity_limits", v, n)?;
                v.clone()
            }
            None => vec![c.velocity_limit; n],
        };
        if let Some(j) = velocity_limits.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return bad(format!(
                "the velocity limit of joint {j} must be positive and finite, got {}",
                velocity_limits[j]
            ));
        }
        let nominal_q = match &c.nominal_q {
            Some(q) => {
                model.check_q(q)?;
                q.clone()
            }
            None => vec![0.0; n],
        };
        if contacts.len() > MAX_CONTACTS {
            return bad(format!("at most {MAX_CONTACTS} contacts, got {}", contacts.len()));
        }
        for (i, contact) in contacts.iter().enumerate() {
            let frame = model
                .frames()
                .get(contact.frame)
                .ok_or_else(|| RmpError::UnknownFrame(format!("#{}", contact.frame)))?;
            if contacts[..i].iter().any(|o| o.frame == contact.frame) {
                return bad(format!("contact '{}' is listed twice", frame.name));
            }
        }
        let (inertia_scale, moment_scale) = robot_scales(model)?;
        let offset = if model.is_floating() { 6 } else { 0 };
        let nx = offset + n;
        let rc: usize = contacts.iter().map(Contact::rows).sum();
        // Level 2: CoM, k_G and the frame motions' twists (zero rows when unused).
        let level2_rows = 6 + 6 * MAX_FRAME_MOTIONS;
        let frozen_rows = [0, level2_rows, level2_rows + 6, level2_rows];
        let inertia_damping = c.inertia_damping.max(crate::qp::REGULARIZATION);
        let output = TickOutput {
            joint_velocities: vec![0.0; n],
            base_twist: Twist::zeros(),
            contact_residual: 0.0,
            task_residuals: [0.0; 3],
            levels: [LevelStatus::Skipped; 3],
            iterations: [0; 3],
            com: Vector3::zeros(),
            com_velocity: Vector3::zeros(),
            angular_momentum: Vector3::zeros(),
            crb_inertia: Matrix3::zeros(),
        };
        Ok(Self {
            model: model.clone(),
            ws: Workspace::new(model),
            contacts: contacts.to_vec(),
            active: vec![true; contacts.len()],
            dt,
            has_nominal: c.nominal_q.is_some(),
            config,
            velocity_limits,
            nominal_q,
            moment_scale,
            inertia_scale,
            offset,
            contact_matrix: DMatrix::zeros(rc, nx),
            task: [
                DMatrix::zeros(level2_rows, nx),
                DMatrix::zeros(6, nx),
                DMatrix::zeros(n, nx),
            ],
            target: [vec![0.0; level2_rows], vec![0.0; 6], vec![0.0; n]],
            frozen: DMatrix::zeros(level2_rows + 6, nx),
            frozen_values: vec![0.0; level2_rows + 6],
            lo: vec![0.0; n],
            hi: vec![0.0; n],
            fixed: vec![false; nx],
            measured: vec![0.0; nx],
            level2: LevelQp::new(nx, offset, rc, frozen_rows[0], false),
            level3: LevelQp::new(nx, offset, rc, frozen_rows[1], false).with_regularization(inertia_damping),
            level4_after3: LevelQp::new(nx, offset, rc, frozen_rows[2], true),
            level4_after2: LevelQp::new(nx, offset, rc, frozen_rows[3], true),
            x: DVector::zeros(nx),
            gram: DMatrix::zeros(rc, rc),
            u: DVector::zeros(rc),
            output,
        })
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The contacts held.
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }

    /// Which of [`BalanceController::contacts`] are held.
    pub fn contact_active(&self) -> &[bool] {
        &self.active
    }

    /// Holds (`true`) or releases contact `index` (of [`BalanceController::contacts`])
    /// from the next tick on: a released foot can swing, driven by a
    /// [`FrameMotion`] in the desired motion; holding it again fixes it
    /// where it then is.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for an index out of range.
    ///
    /// [`FrameMotion`]: crate::FrameMotion
    pub fn set_contact_active(&mut self, index: usize, active: bool) -> Result<()> {
        let count = self.contacts.len();
        let slot = self.active.get_mut(index).ok_or_else(|| {
            RmpError::InvalidInput(format!("contact {index} out of range: the controller has {count}"))
        })?;
        *slot = active;
        Ok(())
    }

    /// The tick (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The output of the last tick (zeros before the first).
    pub fn last_output(&self) -> &TickOutput {
        &self.output
    }

    /// The nominal posture (meaningful after the first tick when none was configured).
    pub fn nominal_q(&self) -> &[f64] {
        &self.nominal_q
    }

    /// Sets the nominal posture of level 4.
    ///
    /// # Errors
    /// As [`Model::check_q`].
    pub fn set_nominal_q(&mut self, q: &[f64]) -> Result<()> {
        self.model.check_q(q)?;
        self.nominal_q.copy_from_slice(q);
        self.has_nominal = true;
        Ok(())
    }

    /// The CoM at `(q, base)` (m, world): a convenience for building a [`DesiredMotion`].
    ///
    /// # Errors
    /// As [`forward_kinematics`].
    pub fn com_at(&mut self, q: &[f64], base: &Se3) -> Result<Vector3<f64>> {
        forward_kinematics(&self.model, &mut self.ws, q, base)?;
        center_of_mass_from_kinematics(&self.model, &self.ws)
    }

    /// One control tick: from the measured state `(q, base, qd, base_twist)`
    /// and the desired motion, the commanded joint velocities and base twist.
    ///
    /// # Errors
    /// [`RmpError::Shape`] / [`RmpError::InvalidInput`] for inputs of the
    /// wrong length or not finite (and as [`forward_kinematics`]);
    /// [`RmpError::UnknownFrame`] for a frame motion's frame;
    /// [`RmpError::Undefined`] when the level-2 QP cannot be solved.
    pub fn tick(
        &mut self,
        q: &[f64],
        base: &Se3,
        qd: &[f64],
        base_twist: &Twist,
        desired: &DesiredMotion,
    ) -> Result<&TickOutput> {
        let model = &self.model;
        let n = model.nq();
        forward_kinematics(model, &mut self.ws, q, base)?;
        check_vector("qd", qd, n)?;
        check_finite("base_twist", base_twist.as_slice())?;
        desired.check()?;
        if !self.has_nominal {
            self.nominal_q.copy_from_slice(q);
            self.has_nominal = true;
        }
        let (offset, nx) = (self.offset, self.offset + n);
        let first = 6 - offset;
        if offset == 6 {
            self.measured[..6].copy_from_slice(base_twist.as_slice());
        }
        self.measured[offset..].copy_from_slice(qd);

        // Level 1: the contact rows, from each frame's body Jacobian (zero
        // rows for a released contact).
        let mut row = 0;
        for (contact, &active) in self.contacts.iter().zip(&self.active) {
            let from = if contact.kind == ContactKind::Point { 3 } else { 0 };
            if !active {
                for r in row..row + 6 - from {
                    self.contact_matrix.row_mut(r).fill(0.0);
                }
                row += 6 - from;
                continue;
            }
            let jac = frame_jacobian_from_kinematics(model, &mut self.ws, contact.frame)?;
            for r in from..6 {
                for j in 0..nx {
                    self.contact_matrix[(row, j)] = jac[(r, first + j)];
                }
                row += 1;
            }
        }

        // Level 2: CoM velocity and centroidal angular momentum.
        let com = center_of_mass_from_kinematics(model, &self.ws)?;
        let (wc, wk) = (
            self.config.com_weight,
            self.config.angular_momentum_weight / self.moment_scale,
        );
        let jcom = com_jacobian_from_kinematics(model, &mut self.ws)?;
        let mut com_velocity = Vector3::zeros();
        for r in 0..3 {
            for j in 0..nx {
                let v = jcom[(r, first + j)];
                self.task[0][(r, j)] = wc * v;
                com_velocity[r] += v * self.measured[j];
            }
        }
        let ag = centroidal_momentum_matrix_from_kinematics(model, &mut self.ws)?;
        let mut angular_momentum = Vector3::zeros();
        for r in 0..3 {
            for j in 0..nx {
                let v = ag[(r, first + j)];
                self.task[0][(3 + r, j)] = wk * v;
                angular_momentum[r] += v * self.measured[j];
            }
        }
        let com_task = desired.com_velocity + (desired.com - com) * self.config.com_gain;
        for r in 0..3 {
            self.target[0][r] = wc * com_task[r];
            self.target[0][3 + r] = wk * desired.angular_momentum[r];
        }
        // Each frame's body twist [R^T w; R^T v] (its body Jacobian's rows),
        // the parts given packed after the CoM and k_G rows: level 2 has
        // `level2_rows` rows, the ones below are zero.
        let mut row = 6;
        for motion in desired.frame_motions.iter().flatten() {
            if motion.frame >= model.frames().len() {
                return Err(RmpError::UnknownFrame(format!("#{}", motion.frame)));
            }
            let rotation = frame_pose(model, &self.ws, motion.frame).rotation;
            let wf = self.config.frame_weight;
            let jac = frame_jacobian_from_kinematics(model, &mut self.ws, motion.frame)?;
            for (part, velocity) in [motion.angular_velocity, motion.linear_velocity].iter().enumerate() {
                let Some(velocity) = velocity else { continue };
                let body = rotation.transpose() * velocity;
                for r in 0..3 {
                    self.target[0][row] = wf * body[r];
                    for j in 0..nx {
                        self.task[0][(row, j)] = wf * jac[(3 * part + r, first + j)];
                    }
                    row += 1;
                }
            }
        }
        let level2_rows = row;
        for r in row..self.task[0].nrows() {
            self.task[0].row_mut(r).fill(0.0);
            self.target[0][r] = 0.0;
        }
        let crb = crb_inertia_from_kinematics(model, &self.ws, InertiaFrame::Centroidal)?.rotational;

        // Level 3: the rate of the centroidal CRB inertia (eqs. 24-28), the
        // six entries of the symmetric 3x3, off-diagonals weighted sqrt(2)
        // (the Frobenius norm), over M L^2.
        let level3 = self.config.last_level >= 3 && desired.crb_inertia.is_some();
        if let Some(goal) = desired.crb_inertia.filter(|_| level3) {
            let ji = crb_inertia_jacobian(model, &mut self.ws, q, base, InertiaFrame::Centroidal)?;
            const ENTRIES: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
            for (r, &(a, b)) in ENTRIES.iter().enumerate() {
                let w = if a == b { 1.0 } else { std::f64::consts::SQRT_2 } / self.inertia_scale;
                for j in 0..nx {
                    self.task[1][(r, j)] = w * ji[(r, first + j)];
                }
                self.target[1][r] = w * self.config.inertia_gain * (goal[(a, b)] - crb[(a, b)]);
            }
        }

        // Level 4: posture.
        let kp = self.config.posture_gain;
        for (j, x) in q.iter().enumerate() {
            self.task[2][(j, offset + j)] = 1.0;
            self.target[2][j] = kp * (self.nominal_q[j] - x);
        }

        // Position limits as velocity bounds over the tick, within the
        // velocity limits; a joint past `limit - margin` may not move further
        // out, and is never forced back (which could fight the contacts).
        let margin = self.config.position_margin;
        for (j, x) in q.iter().enumerate() {
            let (lower, upper) = model.joint_range(j);
            let m = margin.min(0.5 * (upper - lower));
            let vmax = self.velocity_limits[j];
            self.lo[j] = (((lower + m - x) / self.dt).min(0.0)).max(-vmax);
            self.hi[j] = (((upper - m - x) / self.dt).max(0.0)).min(vmax);
        }

        // The hierarchy.
        let mut levels = [LevelStatus::Skipped; 3];
        let mut iterations = [0; 3];
        self.fixed.fill(false);
        let status = self.level2.solve(&Level {
            task: self.task[0].rows(0, level2_rows),
            target: &self.target[0][..level2_rows],
            contacts: self.contact_matrix.as_view(),
            lo: &self.lo,
            hi: &self.hi,
            frozen: self.frozen.as_view(),
            frozen_values: &[],
            fixed: &self.fixed,
            values: self.x.as_slice(),
        })?;
        if !solved(status) {
            return Err(RmpError::Undefined(format!(
                "the level-2 (CoM and angular momentum) QP failed: {status:?}"
            )));
        }
        levels[0] = LevelStatus::Solved;
        iterations[0] = self.level2.iterations;
        self.x.as_mut_slice().copy_from_slice(&self.level2.x);
        let frozen2 = freeze(&self.task[0], &self.x, &mut self.frozen, &mut self.frozen_values, 0);
        fix_at_bounds(&mut self.fixed, &self.x, offset, &self.lo, &self.hi);
        if level3 {
            let status = self.level3.solve(&Level {
                task: self.task[1].as_view(),
                target: &self.target[1],
                contacts: self.contact_matrix.as_view(),
                lo: &self.lo,
                hi: &self.hi,
                frozen: self.frozen.as_view(),
                frozen_values: &self.frozen_values[..frozen2],
                fixed: &self.fixed,
                values: self.x.as_slice(),
            })?;
            iterations[1] = self.level3.iterations;
            if solved(status) {
                levels[1] = LevelStatus::Solved;
                self.x.as_mut_slice().copy_from_slice(&self.level3.x);
                fix_at_bounds(&mut self.fixed, &self.x, offset, &self.lo, &self.hi);
            } else {
                levels[1] = LevelStatus::Failed;
            }
        }
        if self.config.last_level >= 4 {
            let after3 = levels[1] == LevelStatus::Solved;
            let (qp, rows) = if after3 {
                let frozen3 = freeze(
                    &self.task[1],
                    &self.x,
                    &mut self.frozen,
                    &mut self.frozen_values,
                    frozen2,
                );
                (&mut self.level4_after3, frozen2 + frozen3)
            } else {
                (&mut self.level4_after2, frozen2)
            };
            let status = qp.solve(&Level {
                task: self.task[2].as_view(),
                target: &self.target[2],
                contacts: self.contact_matrix.as_view(),
                lo: &self.lo,
                hi: &self.hi,
                frozen: self.frozen.as_view(),
                frozen_values: &self.frozen_values[..rows],
                fixed: &self.fixed,
                values: self.x.as_slice(),
            })?;
            iterations[2] = qp.iterations;
            if solved(status) {
                levels[2] = LevelStatus::Solved;
                self.x.as_mut_slice().copy_from_slice(&qp.x);
            } else {
                levels[2] = LevelStatus::Failed;
            }
        }
        self.project_on_contacts()?;

        // The output.
        let out = &mut self.output;
        out.contact_residual = 0.0;
        for r in 0..self.contact_matrix.nrows() {
            let v = row_dot(&self.contact_matrix, r, &self.x);
            out.contact_residual = out.contact_residual.max(v.abs());
        }
        for (k, residual) in out.task_residuals.iter_mut().enumerate() {
            let ran = levels[k] != LevelStatus::Skipped;
            let mut s = 0.0;
            for r in 0..self.task[k].nrows() {
                let e = row_dot(&self.task[k], r, &self.x) - self.target[k][r];
                s += e * e;
            }
            *residual = if ran { s.sqrt() } else { 0.0 };
        }
        out.joint_velocities.copy_from_slice(&self.x.as_slice()[offset..]);
        out.base_twist = if offset == 6 {
            Twist::from_column_slice(&self.x.as_slice()[..6])
        } else {
            Twist::zeros()
        };
        out.levels = levels;
        out.iterations = iterations;
        out.com = com;
        out.com_velocity = com_velocity;
        out.angular_momentum = angular_momentum;
        out.crb_inertia = crb;
        Ok(&self.output)
    }

    /// `x -= J_c^T (J_c J_c^T + d)^-1 J_c x`: the solver holds the contact
    /// equalities to its tolerance; this holds them to rounding.
    fn project_on_contacts(&mut self) -> Result<()> {
        let rc = self.contact_matrix.nrows();
        if rc == 0 {
            return Ok(());
        }
        let c = &self.contact_matrix;
        let mut gram = std::mem::replace(&mut self.gram, DMatrix::zeros(0, 0));
        let mut scale: f64 = 0.0;
        for i in 0..rc {
            for k in 0..=i {
                let g = c.row(i).dot(&c.row(k));
                gram[(i, k)] = g;
                gram[(k, i)] = g;
            }
            scale = scale.max(gram[(i, i)]);
            self.u[i] = row_dot(c, i, &self.x);
        }
        // Redundant point contacts make the Gram matrix singular: a
        // rounding-level damping keeps the factorization defined.
        for i in 0..rc {
            gram[(i, i)] += 1e-14 * scale.max(1.0);
        }
        let chol: Cholesky<f64, Dyn> = Cholesky::new(gram)
            .ok_or_else(|| RmpError::Undefined("the contact Gram matrix is not positive definite".into()))?;
        chol.solve_mut(&mut self.u);
        self.gram = chol.unpack_dirty();
        for j in 0..self.x.len() {
            let mut s = 0.0;
            for i in 0..rc {
                s += c[(i, j)] * self.u[i];
            }
            self.x[j] -= s;
        }
        Ok(())
    }
}

fn solved(status: SolverStatus) -> bool {
    matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
}

/// The rows of `task` that are not all zero (an unused frame motion, a zero
/// weight) copied to `frozen` from row `from` on, with their values at `x`;
/// the rows below are zeroed. Returns how many were copied: the level below
/// gets only those as equalities (a zero row would be `0 = 0`).
fn freeze(task: &DMatrix<f64>, x: &DVector<f64>, frozen: &mut DMatrix<f64>, values: &mut [f64], from: usize) -> usize {
    let mut row = from;
    for r in 0..task.nrows() {
        if (0..task.ncols()).all(|j| task[(r, j)] == 0.0) {
            continue;
        }
        let mut s = 0.0;
        for j in 0..task.ncols() {
            frozen[(row, j)] = task[(r, j)];
            s += task[(r, j)] * x[j];
        }
        values[row] = s;
        row += 1;
    }
    for r in row..frozen.nrows() {
        frozen.row_mut(r).fill(0.0);
    }
    values[row..].fill(0.0);
    row - from
}

/// A joint within [`AT_BOUND`] of a bound at a level's optimum keeps its
/// value for the levels below (active-set transfer: see the [module docs](super)).
fn fix_at_bounds(fixed: &mut [bool], x: &DVector<f64>, offset: usize, lo: &[f64], hi: &[f64]) {
    for (j, (l, h)) in lo.iter().zip(hi).enumerate() {
        let v = x[offset + j];
        if v >= h - AT_BOUND * h.abs().max(1.0) || v <= l + AT_BOUND * l.abs().max(1.0) {
            fixed[offset + j] = true;
        }
    }
}

/// How close (relative) to a bound a joint velocity counts as at it: a
/// little above the solver's tolerance.
const AT_BOUND: f64 = 1e-6;

/// Row `r` of `m` times `x` (a plain loop: `row.dot(&x.transpose())` would
/// allocate the transpose).
fn row_dot(m: &DMatrix<f64>, r: usize, x: &DVector<f64>) -> f64 {
    (0..m.ncols()).map(|j| m[(r, j)] * x[j]).sum()
}
