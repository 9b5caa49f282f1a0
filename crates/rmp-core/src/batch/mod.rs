//! Many configurations at once: forward kinematics, the CoM, the CRB inertia
//! and the RMP sample of `N` configurations in one call, equal (to the bit)
//! to the single-configuration calls.
//!
//! Inside, the configurations go through the kinematic tree in chunks of
//! [`LANES`] side by side (structure of arrays: every entry of a body's pose
//! holds one number per configuration), so that one vector instruction does
//! the same step of `T_i = T_p(i) H_i exp(s_i q_i)` (section 3.1), of the
//! inertia transform (eq. 10) or of the momentum (eq. 11) for every
//! configuration of the chunk. The hot loops are compiled for AVX-512, AVX2
//! and NEON besides the baseline and chosen at run time, as
//! [`crate::trig::sin_cos`]; the per-configuration tails (the centroidal
//! inertia about the CoM, the ellipsoid and the RMP state of Table 1) are
//! the single calls' own code. A batch not a multiple of [`LANES`] fills the
//! last chunk's spare lanes with its last configuration and discards them.
//!
//! Every joint the model supports is supported: revolute joints about a
//! coordinate axis run lane by lane; other revolute axes, prismatic, ball,
//! mimic and coupled joints compute their joint transform with the single
//! call's code, one configuration at a time, before the chunk's shared pass.
//!
//! A [`BatchWorkspace`] holds every buffer for a model and a largest batch;
//! after it is made no batch call allocates. Single-threaded: run one
//! workspace per thread to use several.
//!
//! Inputs are row-major: `q` of configuration `k` is `qs[k nq..(k + 1) nq]`
//! (a numpy `(N, nq)` array), one base pose per configuration.
//!
//! ```
//! use rmp_core::batch::{crb_inertia_batch, BatchWorkspace};
//! use rmp_core::algorithm::crb_inertia;
//! use rmp_core::{InertiaFrame, Model, Se3, Workspace};
//! let model = Model::humanoid();
//! let n = 5;
//! let qs: Vec<f64> = (0..n * model.nq()).map(|i| 0.01 * i as f64).collect();
//! let bases = vec![Se3::from_xyz_rpy([0.1, 0.0, 1.0], [0.0, 0.2, 0.3]); n];
//! let mut batch = BatchWorkspace::new(&model, 64);
//! let ig = crb_inertia_batch(&model, &mut batch, &qs, &bases, InertiaFrame::Centroidal).unwrap();
//! let mut ws = Workspace::new(&model);
//! let nq = model.nq();
//! for k in 0..n {
//!     let single = crb_inertia(&model, &mut ws, &qs[k * nq..(k + 1) * nq], &bases[k], InertiaFrame::Centroidal);
//!     assert_eq!(ig[k], single.unwrap()); // the same bits
//! }
//! ```

mod lanes;

use nalgebra::Vector3;

pub use lanes::LANES;
use lanes::{LaneInertia, LanePose, Lanes, T6};

use crate::algorithm::centroidal_momentum::Centroidal;
use crate::algorithm::{Ground, InertiaFrame, RmpSample, RmpState};
use crate::model::{JointCoordinate, JointShape, Model};
use crate::spatial::{Se3, SpatialInertia, Twist};
use crate::{GeneralizedAcceleration, Result, RmpError, RobotState};

/// Every buffer of the batch calls, for one [`Model`] and batches of up to
/// [`BatchWorkspace::max_batch`] configurations.
#[derive(Debug, Clone)]
pub struct BatchWorkspace {
    max_batch: usize,
    nq: usize,
    nqdot: usize,
    bodies: usize,
    /// The configurations of the last call.
    len: usize,
    /// `T_i` of every body, chunk by chunk: `world_from_body[c nb + i]`,
    /// lane `l` is configuration `c LANES + l`.
    world_from_body: Vec<LanePose>,
    /// `V_i` and `dV_i/dt` (world twists) of one chunk.
    world_twist: Vec<T6>,
    world_acceleration: Vec<T6>,
    /// Outputs, one per configuration.
    com: Vec<Vector3<f64>>,
    inertia: Vec<SpatialInertia>,
    samples: Vec<RmpSample>,
}

impl BatchWorkspace {
    /// Allocates every buffer for `model` and batches of up to `max_batch`
    /// configurations.
    pub fn new(model: &Model, max_batch: usize) -> Self {
        let nb = model.bodies().len();
        let chunks = max_batch.div_ceil(LANES);
        let identity = LanePose::splat(&Se3::identity());
        Self {
            max_batch,
            nq: model.nq(),
            nqdot: model.nqdot(),
            bodies: nb,
            len: 0,
            world_from_body: vec![identity; chunks * nb],
            world_twist: vec![[Lanes::splat(0.0); 6]; nb],
            world_acceleration: vec![[Lanes::splat(0.0); 6]; nb],
            com: vec![Vector3::zeros(); max_batch],
            inertia: vec![SpatialInertia::zero(); max_batch],
            samples: Vec::with_capacity(max_batch),
        }
    }

    /// The largest batch this workspace takes.
    pub fn max_batch(&self) -> usize {
        self.max_batch
    }

    /// The number of configurations of the last batch call.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the last batch call had no configuration (or there was none).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// `T_i`: body `body` in the world at configuration `config` of the last
    /// batch call (every call runs forward kinematics), as
    /// [`forward_kinematics`](crate::algorithm::forward_kinematics()) leaves
    /// it in `Workspace::world_from_body`.
    ///
    /// # Panics
    /// If `config` is not below [`BatchWorkspace::len`] or `body` not below
    /// the number of bodies.
    pub fn world_from_body(&self, config: usize, body: usize) -> Se3 {
        assert!(
            config < self.len && body < self.bodies,
            "configuration or body out of range"
        );
        self.world_from_body[config / LANES * self.bodies + body].lane(config % LANES)
    }
}

/// The error of configuration `k`, its message saying which.
fn at_config(k: usize, e: RmpError) -> RmpError {
    let named = |m: String| format!("configuration {k}: {m}");
    match e {
        RmpError::Shape(m) => RmpError::Shape(named(m)),
        RmpError::InvalidInput(m) => RmpError::InvalidInput(named(m)),
        RmpError::Undefined(m) => RmpError::Undefined(named(m)),
        other => other,
    }
}

/// Checks the workspace, the lengths and every configuration; returns `N`.
fn check_configs(model: &Model, ws: &BatchWorkspace, qs: &[f64], bases: &[Se3]) -> Result<usize> {
    if ws.bodies != model.bodies().len() || ws.nq != model.nq() || ws.nqdot != model.nqdot() {
        return Err(RmpError::Shape(
            "the batch workspace was created for another model".into(),
        ));
    }
    let n = bases.len();
    if n > ws.max_batch {
        return Err(RmpError::Shape(format!(
            "a batch of {n} configurations, the workspace holds at most {}",
            ws.max_batch
        )));
    }
    let nq = model.nq();
    if qs.len() != n * nq {
        return Err(RmpError::Shape(format!(
            "qs must hold {n} configurations of nq = {nq} values (one per base pose): length {}, got {}",
            n * nq,
            qs.len()
        )));
    }
    for (k, base) in bases.iter().enumerate() {
        model.check_q(&qs[k * nq..(k + 1) * nq]).map_err(|e| at_config(k, e))?;
        if !base.is_finite() {
            return Err(at_config(
                k,
                RmpError::InvalidInput("base pose contains NaN or inf".into()),
            ));
        }
    }
    Ok(n)
}

/// The rows of one chunk: lane `l` is configuration `chunk LANES + l`, the
/// spare lanes of the last chunk repeat configuration `n - 1`.
#[derive(Clone, Copy)]
struct Chunk<'a> {
    qs: &'a [f64],
    bases: &'a [Se3],
    nq: usize,
    first: usize,
    n: usize,
}

impl Chunk<'_> {
    /// The configuration of lane `l`.
    #[inline(always)]
    fn config(&self, l: usize) -> usize {
        (self.first + l).min(self.n - 1)
    }
    /// `q` of lane `l`.
    #[inline(always)]
    fn q(&self, l: usize) -> &[f64] {
        let k = self.config(l);
        &self.qs[k * self.nq..(k + 1) * self.nq]
    }
    /// The configurations it holds (no spare lanes).
    fn configs(&self) -> std::ops::Range<usize> {
        self.first..(self.first + LANES).min(self.n)
    }
}

/// `T_i` of every body for the chunk's lanes: `T_0 = T0`, `T_i = T_p(i)
/// H_i exp(s_i q_i)` (section 3.1; a ball joint's `H_i R(quaternion)`), into
/// `poses` (one per body). The joint's sine and cosine come from
/// [`crate::trig`]'s kernel, as forward kinematics' do.
#[inline(always)]
fn kinematics_chunk(model: &Model, chunk: &Chunk<'_>, poses: &mut [LanePose]) {
    poses[0] = LanePose::from_fn(|l| chunk.bases[chunk.config(l)]);
    for (i, body) in model.bodies().iter().enumerate().skip(1) {
        let parent = body.parent.unwrap_or(0);
        let shape = model.joint_shape(i);
        let local = match (shape, body.coordinate) {
            (JointShape::RevoluteAxis { axis, sign }, _) => {
                let angle = match body.coordinate {
                    // The common case without a call: the joint is q[j].
                    JointCoordinate::Active(j) => {
                        let mut angle = Lanes::splat(0.0);
                        for (l, a) in angle.0.iter_mut().enumerate() {
                            *a = chunk.qs[chunk.config(l) * chunk.nq + j];
                        }
                        angle
                    }
                    _ => Lanes::from_fn(|l| model.body_joint_value(i, chunk.q(l))),
                };
                let (s, c) = crate::trig::sin_cos_array(&angle.0);
                LanePose::revolute_about_axis(&body.parent_from_joint, axis, sign, Lanes(s), Lanes(c))
            }
            (_, JointCoordinate::Ball { quaternion, axis: 0 }) => {
                LanePose::from_fn(|l| body.parent_from_ball(&chunk.q(l)[quaternion..quaternion + 4]))
            }
            _ => LanePose::from_fn(|l| {
                let qi = model.body_joint_value(i, chunk.q(l));
                let (s, c) = crate::trig::sin_cos_one(qi);
                body.parent_from_body_sin_cos(shape, qi, s, c)
            }),
        };
        poses[i] = poses[parent].compose(&local);
    }
}

impl<'a> Chunk<'a> {
    /// Chunk `c` of the batch `(qs, bases)`.
    #[inline(always)]
    fn new(qs: &'a [f64], bases: &'a [Se3], nq: usize, c: usize) -> Self {
        Self {
            qs,
            bases,
            nq,
            first: c * LANES,
            n: bases.len(),
        }
    }
}

#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq", "x86_64+avx2+fma", "aarch64+neon"))]
fn kinematics_pass(model: &Model, ws: &mut BatchWorkspace, qs: &[f64], bases: &[Se3]) {
    // Each pass loops over the chunks itself (no closure: a closure would
    // not be inlined into the dispatched code).
    let nb = ws.bodies;
    for c in 0..bases.len().div_ceil(LANES) {
        let chunk = Chunk::new(qs, bases, model.nq(), c);
        kinematics_chunk(model, &chunk, &mut ws.world_from_body[c * nb..(c + 1) * nb]);
    }
    ws.len = bases.len();
}

/// Forward kinematics of `N = bases.len()` configurations: every body pose
/// `T_i = T_p(i) H_i exp(s_i q_i)` (section 3.1), read with
/// [`BatchWorkspace::world_from_body`]; equal to the bit to
/// [`forward_kinematics`](crate::algorithm::forward_kinematics())'s
/// `world_from_body` for each configuration.
///
/// # Arguments
/// `qs`: `N nq` values, configuration `k`'s `q` at `k nq`; `bases`: `T0` of each.
///
/// # Errors
/// [`RmpError::Shape`] for a workspace of another model, a batch larger than
/// it holds, or `qs` of the wrong length; [`RmpError::InvalidInput`] for
/// NaN/inf or a non-unit ball joint quaternion, naming the configuration.
///
/// # Example
/// ```
/// use rmp_core::batch::{forward_kinematics_batch, BatchWorkspace};
/// use rmp_core::{Model, Se3};
/// let model = Model::humanoid();
/// let mut batch = BatchWorkspace::new(&model, 16);
/// let qs = vec![0.0; 3 * model.nq()];
/// let bases = [Se3::identity(), Se3::from_xyz_rpy([0.0, 0.0, 1.0], [0.0; 3]), Se3::identity()];
/// forward_kinematics_batch(&model, &mut batch, &qs, &bases).unwrap();
/// let sole = model.frames()[model.frame_id("left_sole").unwrap()].body;
/// assert!((batch.world_from_body(1, 0).translation.z - 1.0).abs() < 1e-15);
/// assert!(batch.world_from_body(1, sole).translation.z < 1.0);
/// ```
pub fn forward_kinematics_batch(model: &Model, ws: &mut BatchWorkspace, qs: &[f64], bases: &[Se3]) -> Result<()> {
    check_configs(model, ws, qs, bases)?;
    kinematics_pass(model, ws, qs, bases);
    Ok(())
}

#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq", "x86_64+avx2+fma", "aarch64+neon"))]
fn first_moment_pass(model: &Model, ws: &mut BatchWorkspace, qs: &[f64], bases: &[Se3]) {
    let nb = ws.bodies;
    for c in 0..bases.len().div_ceil(LANES) {
        let chunk = Chunk::new(qs, bases, model.nq(), c);
        let poses = &mut ws.world_from_body[c * nb..(c + 1) * nb];
        kinematics_chunk(model, &chunk, poses);
        // sum_i m_i T_i c_i = sum_i (R_i h_i + m_i p_i), added in that order.
        let mut sum = [Lanes::splat(0.0); 3];
        for (body, t) in model.bodies().iter().zip(poses) {
            sum = lanes::add3(&sum, &t.rotate_constant(&body.inertia.first_moment));
            sum = lanes::add3(&sum, &lanes::scale3(&t.p, Lanes::splat(body.inertia.mass)));
        }
        for k in chunk.configs() {
            let l = k - chunk.first;
            ws.com[k] = Vector3::new(sum[0].0[l], sum[1].0[l], sum[2].0[l]) / model.total_mass();
        }
    }
    ws.len = bases.len();
}

/// The CoM `r_G = (1/M) sum_i m_i T_i c_i` (world) of `N = bases.len()`
/// configurations, equal to the bit to
/// [`center_of_mass`](crate::algorithm::center_of_mass()) for each.
///
/// # Errors
/// As [`forward_kinematics_batch`]; [`RmpError::Undefined`] for a massless robot.
pub fn center_of_mass_batch<'w>(
    model: &Model,
    ws: &'w mut BatchWorkspace,
    qs: &[f64],
    bases: &[Se3],
) -> Result<&'w [Vector3<f64>]> {
    let n = check_configs(model, ws, qs, bases)?;
    if model.total_mass() <= 0.0 {
        return Err(RmpError::Undefined(
            "the robot has no mass, so no center of mass".into(),
        ));
    }
    first_moment_pass(model, ws, qs, bases);
    Ok(&ws.com[..n])
}

#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq", "x86_64+avx2+fma", "aarch64+neon"))]
fn inertia_pass(model: &Model, ws: &mut BatchWorkspace, qs: &[f64], bases: &[Se3], base_frame: bool) {
    let nb = ws.bodies;
    for c in 0..bases.len().div_ceil(LANES) {
        let chunk = Chunk::new(qs, bases, model.nq(), c);
        let poses = &mut ws.world_from_body[c * nb..(c + 1) * nb];
        kinematics_chunk(model, &chunk, poses);
        let poses = &*poses;
        // I = sum_i Ad*_{X_i^-1} I_i Ad_{X_i^-1} (eq. 12), X_i = T_i (world)
        // or G_i = T0^-1 T_i (base).
        let mut sum = LaneInertia::zero();
        for (body, t) in model.bodies().iter().zip(poses) {
            sum += if base_frame {
                LaneInertia::transformed(&body.inertia, &poses[0].inverse_compose(t))
            } else {
                LaneInertia::transformed(&body.inertia, t)
            };
        }
        for k in chunk.configs() {
            ws.inertia[k] = sum.lane(k - chunk.first);
        }
    }
    ws.len = bases.len();
}

/// The CRB inertia `I = sum_i Ad*_{T_i^-1} I_i Ad_{T_i^-1}` (eq. 12) in
/// `frame` of `N = bases.len()` configurations, equal to the bit to
/// [`crb_inertia`](crate::algorithm::crb_inertia()) for each; with
/// [`InertiaFrame::Centroidal`] the locked inertia about the CoM (world
/// axes), its first moment zero.
///
/// # Errors
/// As [`forward_kinematics_batch`]; [`RmpError::Undefined`] for the
/// centroidal frame of a massless robot.
pub fn crb_inertia_batch<'w>(
    model: &Model,
    ws: &'w mut BatchWorkspace,
    qs: &[f64],
    bases: &[Se3],
    frame: InertiaFrame,
) -> Result<&'w [SpatialInertia]> {
    let n = check_configs(model, ws, qs, bases)?;
    inertia_pass(model, ws, qs, bases, frame == InertiaFrame::Base);
    if frame == InertiaFrame::Centroidal {
        for (k, inertia) in ws.inertia[..n].iter_mut().enumerate() {
            if inertia.mass <= 0.0 {
                return Err(at_config(
                    k,
                    RmpError::Undefined("the robot has no mass, so no center of mass".into()),
                ));
            }
            *inertia = inertia.about_point(&inertia.com());
        }
    }
    Ok(&ws.inertia[..n])
}

/// The states and accelerations of a batch: configuration `k`'s
/// [`RobotState`] is `(q[k nq..], bases[k], qdot[k nqdot..], v0[k])` and
/// its [`GeneralizedAcceleration`] `(qddot[k nqdot..], a0[k])`, `N =
/// bases.len()`.
#[derive(Debug, Clone, Copy)]
pub struct BatchMotion<'a> {
    /// `N nq` joint coordinates, row-major.
    pub q: &'a [f64],
    /// `N` base poses `T0`.
    pub bases: &'a [Se3],
    /// `N nqdot` joint rates, row-major.
    pub qdot: &'a [f64],
    /// `N` base body twists `v0 = T0^-1 dT0/dt`.
    pub v0: &'a [Twist],
    /// `N nqdot` joint accelerations, row-major.
    pub qddot: &'a [f64],
    /// `N` base accelerations `a0 = dv0/dt`.
    pub a0: &'a [Twist],
}

impl<'a> BatchMotion<'a> {
    /// Configuration `k`'s state and acceleration for `model` (the inputs of
    /// the single [`rmp_sample`](crate::algorithm::rmp_sample())); `None`
    /// when the slices are too short to hold it. Nothing else is checked.
    pub fn get(&self, model: &Model, k: usize) -> Option<(RobotState<'a>, GeneralizedAcceleration<'a>)> {
        let (nq, nqdot) = (model.nq(), model.nqdot());
        let rates = k * nqdot..(k + 1) * nqdot;
        Some((
            RobotState {
                q: self.q.get(k * nq..(k + 1) * nq)?,
                base: *self.bases.get(k)?,
                qdot: self.qdot.get(rates.clone())?,
                v0: *self.v0.get(k)?,
            },
            GeneralizedAcceleration {
                qddot: self.qddot.get(rates)?,
                a0: *self.a0.get(k)?,
            },
        ))
    }

    /// Checks the lengths and every velocity and acceleration (the
    /// configurations are [`check_configs`]'s).
    fn check(&self, model: &Model) -> Result<()> {
        let (n, nqdot) = (self.bases.len(), model.nqdot());
        for (name, len) in [("qdot", self.qdot.len()), ("qddot", self.qddot.len())] {
            if len != n * nqdot {
                return Err(RmpError::Shape(format!(
                    "{name} must hold {n} rows of nqdot = {nqdot} values (one per base pose): length {}, got {len}",
                    n * nqdot
                )));
            }
        }
        for (name, len) in [("v0", self.v0.len()), ("a0", self.a0.len())] {
            if len != n {
                return Err(RmpError::Shape(format!(
                    "{name} must hold one twist per base pose ({n}), got {len}"
                )));
            }
        }
        for k in 0..n {
            let Some((state, acceleration)) = self.get(model, k) else {
                return Err(RmpError::Shape(format!(
                    "q must hold {n} rows of nq = {} values",
                    model.nq()
                )));
            };
            state.check_velocity(model).map_err(|e| at_config(k, e))?;
            acceleration.check(model).map_err(|e| at_config(k, e))?;
        }
        Ok(())
    }
}

/// How the RMP states of a batch are made continuous (the `previous`
/// argument of [`rmp_sample`](crate::algorithm::rmp_sample())).
#[derive(Debug, Clone, Copy)]
pub enum Continuity<'a> {
    /// Every configuration on its own (`previous = None`): a data set.
    Independent,
    /// The configurations are consecutive samples of one motion: each is
    /// continuous with the one before it, the first with this state (if any).
    Sequence(Option<&'a RmpState>),
}

/// The lane-wise centroidal momentum pass (as
/// `algorithm::centroidal_momentum`'s, with the rate) over one chunk; the
/// per-configuration tail makes each [`RmpSample`].
#[inline(always)]
fn momentum_chunk(
    model: &Model,
    (world_twist, world_acceleration): (&mut [T6], &mut [T6]),
    chunk: &Chunk<'_>,
    poses: &[LanePose],
    motion: &BatchMotion<'_>,
) -> (LaneInertia, T6, T6) {
    let nqdot = model.nqdot();
    let mut total = LaneInertia::zero();
    let mut h_o = [Lanes::splat(0.0); 6];
    let mut dh_o = [Lanes::splat(0.0); 6];
    for (k, body) in model.bodies().iter().enumerate() {
        let t = &poses[k];
        let (v, a) = match body.parent {
            None if model.is_floating() => (
                lanes::twist_from_fn(|l| chunk.bases[chunk.config(l)].act_twist(&motion.v0[chunk.config(l)])),
                lanes::twist_from_fn(|l| chunk.bases[chunk.config(l)].act_twist(&motion.a0[chunk.config(l)])),
            ),
            None => ([Lanes::splat(0.0); 6], [Lanes::splat(0.0); 6]),
            Some(p) => {
                // S_k = Ad_{T_k} s_k; for s_k = [+-e_axis; 0] its angular part is +-column axis of R_k.
                let s = match model.joint_shape(k) {
                    JointShape::RevoluteAxis { axis, sign } => {
                        let w = [t.r[0][axis] * sign, t.r[1][axis] * sign, t.r[2][axis] * sign];
                        lanes::stack(&w, &lanes::cross(&t.p, &w))
                    }
                    _ => {
                        let rw = t.rotate_constant(&crate::spatial::angular(&body.screw));
                        let lin = lanes::add3(
                            &lanes::cross(&t.p, &rw),
                            &t.rotate_constant(&crate::spatial::linear(&body.screw)),
                        );
                        lanes::stack(&rw, &lin)
                    }
                };
                // The joint rate f' qdot_c and acceleration f' qddot_c + f'' qdot_c^2 per lane.
                let mut qd = Lanes::splat(0.0);
                let mut qdd = Lanes::splat(0.0);
                let mut moving = false;
                if let JointCoordinate::Active(j) = body.coordinate {
                    // Model::body_column_bias of a joint of q, without the call: its
                    // column, rate factor 1 and bias 0.
                    let col = model.velocity_index(j);
                    for l in 0..LANES {
                        let row = chunk.config(l) * nqdot;
                        qd.0[l] = 1.0 * motion.qdot[row + col];
                        qdd.0[l] = 1.0 * motion.qddot[row + col] + 0.0;
                    }
                    moving = true;
                } else {
                    for l in 0..LANES {
                        let rates = chunk.config(l) * nqdot..(chunk.config(l) + 1) * nqdot;
                        let (qdot, qddot) = (&motion.qdot[rates.clone()], &motion.qddot[rates]);
                        if let Some((col, factor, bias)) = model.body_column_bias(k, chunk.q(l), qdot) {
                            qd.0[l] = factor * qdot[col];
                            qdd.0[l] = factor * qddot[col] + bias;
                            moving = true;
                        }
                    }
                }
                if moving {
                    let v = lanes::add6(&world_twist[p], &lanes::scale6(&s, qd));
                    let relative_to = &world_twist[model.joint_parent(k).unwrap_or(p)];
                    let a = lanes::add6(
                        &lanes::add6(
                            &world_acceleration[p],
                            &lanes::scale6(&lanes::ad_apply(relative_to, &s), qd),
                        ),
                        &lanes::scale6(&s, qdd),
                    );
                    (v, a)
                } else {
                    (world_twist[p], world_acceleration[p])
                }
            }
        };
        world_twist[k] = v;
        world_acceleration[k] = a;
        // I_k^w (eq. 10), h_k = I_k^w V_k (eq. 11), d/dt h_k = I_k^w A_k + V_k x* h_k.
        let inertia = LaneInertia::transformed(&body.inertia, t);
        let h_k = inertia.momentum(&v);
        h_o = lanes::add6(&h_o, &h_k);
        dh_o = lanes::add6(&dh_o, &lanes::add6(&inertia.momentum(&a), &lanes::cross_dual(&v, &h_k)));
        total += inertia;
    }
    (total, h_o, dh_o)
}

/// The momentum pass, then each configuration's [`RmpSample`]; stops at the
/// first failing configuration.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512dq", "x86_64+avx2+fma", "aarch64+neon"))]
fn sample_pass(
    model: &Model,
    ws: &mut BatchWorkspace,
    motion: &BatchMotion<'_>,
    ground: &Ground,
    continuity: Continuity<'_>,
) -> Result<()> {
    ws.samples.clear();
    let nb = ws.bodies;
    for c in 0..motion.bases.len().div_ceil(LANES) {
        let chunk = Chunk::new(motion.q, motion.bases, model.nq(), c);
        let poses = &mut ws.world_from_body[c * nb..(c + 1) * nb];
        kinematics_chunk(model, &chunk, poses);
        let rates = (&mut ws.world_twist[..], &mut ws.world_acceleration[..]);
        let (total, h_o, dh_o) = momentum_chunk(model, rates, &chunk, poses, motion);
        for k in chunk.configs() {
            let l = k - chunk.first;
            let c = Centroidal::from_world(total.lane(l), &lanes::twist_lane(&h_o, l), &lanes::twist_lane(&dh_o, l))
                .map_err(|e| at_config(k, e))?;
            let previous = match continuity {
                Continuity::Independent => None,
                Continuity::Sequence(first) => ws.samples.last().map(|s| &s.state).or(first),
            };
            let sample = RmpSample::from_centroidal(&c, ground, previous).map_err(|e| at_config(k, e))?;
            ws.samples.push(sample);
        }
    }
    ws.len = motion.bases.len();
    Ok(())
}

/// The RMP sample of `N = motion.bases.len()` states (what
/// [`rmp_sample`](crate::algorithm::rmp_sample()) gives each: the RMP state
/// of Table 1 with `k_G` and `omega`, the CoP and contact wrench of
/// appendix 8.1, `h_G` and `dh_G/dt`), equal to the bit to the single call
/// for each, with `previous` as `continuity` says.
///
/// # Errors
/// As [`forward_kinematics_batch`], for the rates and accelerations too;
/// as [`rmp_sample`](crate::algorithm::rmp_sample()), naming the first failing
/// configuration (the samples before it are computed, the rest are not).
///
/// # Example
/// ```
/// use rmp_core::batch::{rmp_sample_batch, BatchMotion, BatchWorkspace, Continuity};
/// use rmp_core::algorithm::Ground;
/// use rmp_core::{Model, Se3, Twist};
/// let model = Model::humanoid();
/// let n = 3;
/// let (q, rates) = (vec![0.0; n * model.nq()], vec![0.0; n * model.nqdot()]);
/// let (bases, twists) = (vec![Se3::identity(); n], vec![Twist::zeros(); n]);
/// let motion = BatchMotion { q: &q, bases: &bases, qdot: &rates, v0: &twists, qddot: &rates, a0: &twists };
/// let mut batch = BatchWorkspace::new(&model, 8);
/// let samples = rmp_sample_batch(&model, &mut batch, &motion, &Ground::flat(-0.7), Continuity::Sequence(None)).unwrap();
/// // At rest the CoP is below the CoM.
/// let s = &samples[2].state;
/// assert!((s.cop.xy() - s.com.xy()).norm() < 1e-12 && !s.flight);
/// ```
pub fn rmp_sample_batch<'w>(
    model: &Model,
    ws: &'w mut BatchWorkspace,
    motion: &BatchMotion<'_>,
    ground: &Ground,
    continuity: Continuity<'_>,
) -> Result<&'w [RmpSample]> {
    check_configs(model, ws, motion.q, motion.bases)?;
    motion.check(model)?;
    ground.unit_normal()?;
    sample_pass(model, ws, motion, ground, continuity)?;
    Ok(&ws.samples)
}
