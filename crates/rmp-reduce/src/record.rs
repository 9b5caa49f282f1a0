//! The reduction step: one robot state (configuration, velocities and
//! accelerations) to one RMP state, by `rmp-core`:
//!
//! - [`center_of_pressure`](rmp_core::algorithm::center_of_pressure): the analytic centroidal momentum rate
//!   `dh_G/dt` (one recursive pass) and the CoP of chapter 8.1 on the ground
//!   plane `z = h` under gravity `(0, 0, -9.81)`; a flight record (NaN CoP
//!   and leg) when the robot does not push on the ground;
//! - [`rmp_state`](fn@rmp_core::algorithm::rmp_state): CoM, centroidal inertia, the equimomental ellipsoid, the
//!   11 coordinates of Table 1 and the tilt, continuous with the previous
//!   state (axes never swap or flip between samples, the quaternion keeps its
//!   sign, angles unwrapped, `phi` held near upright);
//! - [`centroidal_momentum`](fn@rmp_core::algorithm::centroidal_momentum): `k_G`, and `omega = I_G^-1 k_G`.
//!
//! All three come from one [`rmp_sample`] call per sample ([`Reducer`]), or
//! from one [`rmp_sample_batch`] call per block of [`BLOCK`] samples
//! ([`BlockReducer`], what the pipelines use): the same records to the bit.

use nalgebra::{Matrix3, UnitQuaternion, Vector2, Vector3};
use rmp_core::algorithm::{rmp_sample, Ground, RmpSample, RmpState};
use rmp_core::batch::{rmp_sample_batch, BatchMotion, BatchWorkspace, Continuity};
use rmp_core::spatial::Twist;
use rmp_core::{GeneralizedAcceleration, Model, RmpError, RobotState, Se3, Workspace};

/// Gravity (m/s²) along `-z` of the world: `rmp-core`'s standard ground.
pub const GRAVITY: f64 = rmp_core::algorithm::cop::STANDARD_GRAVITY;

/// The robot's state at one instant: what the reduction needs.
#[derive(Debug, Clone)]
pub struct KinematicSample {
    /// Log time of the joint-state message (ns).
    pub log_time: u64,
    /// Sample time (ns): the header stamp, or the log time if unstamped.
    pub stamp: u64,
    /// Joint positions, in `Model::joint_names` order.
    pub q: Vec<f64>,
    /// Joint velocities.
    pub qd: Vec<f64>,
    /// Joint accelerations.
    pub qdd: Vec<f64>,
    /// World from base.
    pub base: Se3,
    /// Base body twist `T0^-1 dT0/dt`, angular-first.
    pub v0: Twist,
    /// Its rate `dv0/dt`.
    pub a0: Twist,
}

impl Default for KinematicSample {
    /// No joints, at rest at the identity base pose, at time 0.
    fn default() -> Self {
        Self {
            log_time: 0,
            stamp: 0,
            q: Vec::new(),
            qd: Vec::new(),
            qdd: Vec::new(),
            base: Se3::identity(),
            v0: Twist::zeros(),
            a0: Twist::zeros(),
        }
    }
}

/// One RMP state: what `/rmp/state` and the CSV rows hold.
#[derive(Debug, Clone, PartialEq)]
pub struct RmpRecord {
    /// Log time of the source joint-state message (ns).
    pub log_time: u64,
    /// Sample time (ns).
    pub stamp: u64,
    /// Total mass (kg).
    pub mass: f64,
    /// CoM, world (m).
    pub com: Vector3<f64>,
    /// CoP on the ground plane, world (m).
    pub cop: Vector3<f64>,
    /// Total ground reaction force measured by force plates, world (N); NaN
    /// without force plates.
    pub measured_force: Vector3<f64>,
    /// CoP measured by force plates, on the same ground plane, world (m); NaN
    /// without force plates or when they carry less than
    /// [`MIN_NORMAL_FORCE`](crate::input::grf::MIN_NORMAL_FORCE).
    pub measured_cop: Vector3<f64>,
    /// Centroidal rotational inertia, world axes (kg m²).
    pub inertia: Matrix3<f64>,
    /// Semi-axes of the equimomental ellipsoid, matching the columns of `axes` (m).
    pub semi_axes: Vector3<f64>,
    /// Principal axes as the columns of a rotation (world).
    pub axes: Matrix3<f64>,
    /// `axes` as a unit quaternion, its sign continuous with the previous sample's.
    pub orientation: UnitQuaternion<f64>,
    /// The smallest relative gap between principal moments (near 0: the axes
    /// in that plane are free to turn).
    pub moment_gap: f64,
    /// Leg length CoP → CoM (m).
    pub leg_length: f64,
    /// Leg elevation above the ground (rad).
    pub theta: f64,
    /// Leg azimuth about world z from world x (rad); held near upright.
    pub phi: f64,
    /// The unit leg vector's components along the ground's x and y axes:
    /// smooth through upright, where `phi` is not.
    pub tilt: Vector2<f64>,
    /// The 11 RMP coordinates (Table 1): r1 r2 r3 alpha beta gamma r_l theta phi x_cop y_cop.
    pub coordinates: [f64; 11],
    /// Centroidal angular momentum `k_G` (world axes, N m s).
    pub angular_momentum: Vector3<f64>,
    /// `omega = I_G^-1 k_G`, the locked angular velocity that reproduces
    /// `k_G` (world axes, rad/s).
    pub angular_velocity: Vector3<f64>,
    /// The ground does not push (`n . f_r <= 0`): no CoP, NaN leg fields.
    pub flight: bool,
}

/// Names of [`RmpRecord::coordinates`].
pub const COORDINATE_NAMES: [&str; 11] = rmp_core::algorithm::rmp_state::COORDINATE_NAMES;

/// Reduces robot states to RMP states; holds the workspace and the previous
/// state for continuity.
pub struct Reducer<'m> {
    model: &'m Model,
    ws: Workspace,
    ground: Ground,
    prev: Option<RmpState>,
}

impl<'m> Reducer<'m> {
    /// A reducer for `model` with the ground plane at `z = ground_height`.
    pub fn new(model: &'m Model, ground_height: f64) -> Self {
        Self::with_ground(model, Ground::flat(ground_height))
    }

    /// A reducer for `model` on `ground` (its gravity, normal and height).
    pub fn with_ground(model: &'m Model, ground: Ground) -> Self {
        Self {
            model,
            ws: Workspace::new(model),
            ground,
            prev: None,
        }
    }

    /// Forgets the previous state (continuity starts afresh).
    pub fn reset_continuity(&mut self) {
        self.prev = None;
    }

    /// Reduces one state. In flight (the normal ground reaction is not
    /// positive) the record has `flight` set and NaN CoP and leg fields.
    ///
    /// # Errors
    /// Whatever the core rejects (non-finite values, a non-rigid base).
    pub fn reduce(&mut self, s: &KinematicSample) -> Result<RmpRecord, RmpError> {
        let (v0, a0) = base_twists(self.model, s);
        let state = RobotState {
            q: &s.q,
            base: s.base,
            qdot: &s.qd,
            v0,
        };
        let acceleration = GeneralizedAcceleration { qddot: &s.qdd, a0 };
        self.reduce_state(s.log_time, s.stamp, &state, &acceleration)
    }

    /// [`Reducer::reduce`] of a state already in `rmp-core`'s terms (the
    /// base twists as the model's base kind takes them).
    fn reduce_state(
        &mut self,
        log_time: u64,
        stamp: u64,
        state: &RobotState<'_>,
        acceleration: &GeneralizedAcceleration<'_>,
    ) -> Result<RmpRecord, RmpError> {
        let sample = rmp_sample(
            self.model,
            &mut self.ws,
            state,
            acceleration,
            &self.ground,
            self.prev.as_ref(),
        )?;
        let record = to_record(log_time, stamp, &sample)?;
        self.prev = Some(sample.state);
        Ok(record)
    }
}

/// `(v0, a0)` of `s` as `model` takes them: zero for a fixed base.
fn base_twists(model: &Model, s: &KinematicSample) -> (Twist, Twist) {
    if model.is_floating() {
        (s.v0, s.a0)
    } else {
        (Twist::zeros(), Twist::zeros())
    }
}

/// The record of `sample`.
///
/// # Errors
/// [`RmpError::InvalidInput`] if a value is not finite (but the CoP and leg
/// fields of a flight state).
fn to_record(log_time: u64, stamp: u64, sample: &RmpSample) -> Result<RmpRecord, RmpError> {
    let (state, h) = (&sample.state, &sample.momentum);
    let record = RmpRecord {
        log_time,
        stamp,
        mass: state.mass,
        com: state.com,
        cop: state.cop,
        measured_force: Vector3::repeat(f64::NAN),
        measured_cop: Vector3::repeat(f64::NAN),
        inertia: state.centroidal_inertia(),
        semi_axes: state.semi_axes,
        axes: state.rotation,
        orientation: state.quaternion,
        moment_gap: state.moment_gap,
        leg_length: state.leg_length,
        theta: state.theta,
        phi: state.phi,
        tilt: state.tilt,
        coordinates: state.coordinates(),
        angular_momentum: Vector3::new(h[0], h[1], h[2]),
        angular_velocity: state.angular_velocity.unwrap_or_else(|| Vector3::repeat(f64::NAN)),
        flight: state.flight,
    };
    if !record_is_finite(&record) {
        return Err(RmpError::InvalidInput(
            "the reduction produced non-finite values".into(),
        ));
    }
    Ok(record)
}

/// Samples a [`BlockReducer`] buffers before one batch call.
pub const BLOCK: usize = 64;

/// A [`Reducer`] that evaluates its samples in blocks of [`BLOCK`] through
/// `rmp-core`'s batch path ([`rmp_sample_batch`], 0.4-0.5x the cost of a
/// single call per sample), with the same records, errors and continuity as
/// [`Reducer::reduce`] called on each sample in turn.
///
/// [`BlockReducer::push`] copies a sample into the block; a full block, or
/// [`BlockReducer::flush`], reduces the samples buffered and hands each
/// result, in order, to `out`. The ellipsoid's continuity runs through the
/// block ([`Continuity::Sequence`]) from the last state accepted before it.
/// A sample the batch call cannot take (wrong lengths) is reduced alone in
/// its place; when the batch call fails the block is reduced by
/// [`Reducer::reduce`], and from a record that is not finite on, the rest
/// of it: a failing sample fails as it does alone and the samples after it
/// are continuous with the last accepted one. Nothing is allocated after
/// [`BlockReducer::new`] (but the error of a failing sample).
pub struct BlockReducer<'m> {
    single: Reducer<'m>,
    batch: BatchWorkspace,
    /// `(log_time, stamp)` of the samples buffered.
    times: Vec<(u64, u64)>,
    /// Their rows, as [`BatchMotion`] takes them.
    q: Vec<f64>,
    bases: Vec<Se3>,
    qd: Vec<f64>,
    v0: Vec<Twist>,
    qdd: Vec<f64>,
    a0: Vec<Twist>,
}

impl<'m> BlockReducer<'m> {
    /// A block reducer for `model` on `ground`.
    pub fn new(model: &'m Model, ground: Ground) -> Self {
        let (nq, nqdot) = (model.nq(), model.nqdot());
        Self {
            single: Reducer::with_ground(model, ground),
            batch: BatchWorkspace::new(model, BLOCK),
            times: Vec::with_capacity(BLOCK),
            q: Vec::with_capacity(BLOCK * nq),
            bases: Vec::with_capacity(BLOCK),
            qd: Vec::with_capacity(BLOCK * nqdot),
            v0: Vec::with_capacity(BLOCK),
            qdd: Vec::with_capacity(BLOCK * nqdot),
            a0: Vec::with_capacity(BLOCK),
        }
    }

    /// Buffers `s` (the next sample of the motion); a full block is reduced,
    /// its results handed to `out` with each sample's stamp.
    ///
    /// # Errors
    /// The first error of `out`, which ends the block there.
    pub fn push<E>(
        &mut self,
        s: &KinematicSample,
        out: &mut impl FnMut(u64, Result<RmpRecord, RmpError>) -> Result<(), E>,
    ) -> Result<(), E> {
        let model = self.single.model;
        if s.q.len() != model.nq() || s.qd.len() != model.nqdot() || s.qdd.len() != model.nqdot() {
            self.flush(out)?;
            return out(s.stamp, self.single.reduce(s));
        }
        let (v0, a0) = base_twists(model, s);
        self.times.push((s.log_time, s.stamp));
        self.q.extend_from_slice(&s.q);
        self.bases.push(s.base);
        self.qd.extend_from_slice(&s.qd);
        self.v0.push(v0);
        self.qdd.extend_from_slice(&s.qdd);
        self.a0.push(a0);
        if self.times.len() == BLOCK {
            self.flush(out)?;
        }
        Ok(())
    }

    /// Reduces the samples buffered (a partial block: the end of a motion),
    /// handing each result to `out` in order.
    ///
    /// # Errors
    /// The first error of `out`, which ends the block there.
    pub fn flush<E>(
        &mut self,
        out: &mut impl FnMut(u64, Result<RmpRecord, RmpError>) -> Result<(), E>,
    ) -> Result<(), E> {
        let result = self.reduce_block(out);
        self.times.clear();
        self.q.clear();
        self.bases.clear();
        self.qd.clear();
        self.v0.clear();
        self.qdd.clear();
        self.a0.clear();
        result
    }

    /// [`BlockReducer::flush`] but for emptying the block.
    fn reduce_block<E>(
        &mut self,
        out: &mut impl FnMut(u64, Result<RmpRecord, RmpError>) -> Result<(), E>,
    ) -> Result<(), E> {
        if self.times.is_empty() {
            return Ok(());
        }
        let single = &mut self.single;
        let motion = BatchMotion {
            q: &self.q,
            bases: &self.bases,
            qdot: &self.qd,
            v0: &self.v0,
            qddot: &self.qdd,
            a0: &self.a0,
        };
        let continuity = Continuity::Sequence(single.prev.as_ref());
        // the samples the batch call gave records for
        let mut done = 0;
        if let Ok(samples) = rmp_sample_batch(single.model, &mut self.batch, &motion, &single.ground, continuity) {
            for (sample, &(log_time, stamp)) in samples.iter().zip(&self.times) {
                let Ok(record) = to_record(log_time, stamp, sample) else {
                    break;
                };
                single.prev = Some(sample.state);
                done += 1;
                out(stamp, Ok(record))?;
            }
        }
        let (nq, nqdot) = (single.model.nq(), single.model.nqdot());
        for (k, &(log_time, stamp)) in self.times.iter().enumerate().skip(done) {
            let rates = k * nqdot..(k + 1) * nqdot;
            let state = RobotState {
                q: &self.q[k * nq..(k + 1) * nq],
                base: self.bases[k],
                qdot: &self.qd[rates.clone()],
                v0: self.v0[k],
            };
            let acceleration = GeneralizedAcceleration {
                qddot: &self.qdd[rates],
                a0: self.a0[k],
            };
            out(stamp, single.reduce_state(log_time, stamp, &state, &acceleration))?;
        }
        Ok(())
    }
}

/// Every value finite, except the CoP and leg fields of a flight state
/// (NaN by definition there).
fn record_is_finite(r: &RmpRecord) -> bool {
    let always = r
        .com
        .iter()
        .chain(r.inertia.iter())
        .chain(r.semi_axes.iter())
        .chain(r.orientation.coords.iter())
        .chain(r.angular_momentum.iter())
        .chain(r.angular_velocity.iter())
        .chain(&r.coordinates[..6])
        .chain([&r.mass, &r.moment_gap])
        .all(|x| x.is_finite());
    let leg = r
        .cop
        .iter()
        .chain(r.tilt.iter())
        .chain(&r.coordinates[6..])
        .chain([&r.leg_length, &r.theta, &r.phi]);
    always
        && if r.flight {
            leg.clone().all(|x| x.is_nan())
        } else {
            leg.clone().all(|x| x.is_finite())
        }
}

/// A record with every field set, NaN where a field may be NaN and a
/// number that needs an exponent, for the writers' tests.
#[cfg(test)]
pub(crate) fn test_record() -> RmpRecord {
    RmpRecord {
        log_time: 7,
        stamp: 12_000_000_345,
        mass: 49.25,
        com: Vector3::new(0.1, -0.2, 0.68),
        measured_force: Vector3::repeat(f64::NAN),
        measured_cop: Vector3::repeat(f64::NAN),
        cop: Vector3::new(0.01, 1e-7, 0.0),
        inertia: Matrix3::new(3.0, 0.1, 0.2, 0.1, 2.5, -0.3, 0.2, -0.3, 1.0),
        semi_axes: Vector3::new(0.5, 0.25, 0.125),
        axes: Matrix3::identity(),
        orientation: UnitQuaternion::identity(),
        moment_gap: 0.25,
        leg_length: 0.68,
        theta: 1.5,
        phi: f64::NAN,
        tilt: Vector2::new(0.07, -0.02),
        coordinates: std::array::from_fn(|k| k as f64 * 0.5 - 1.0 / 3.0),
        angular_momentum: Vector3::new(-1.5, 2.0, 1e300),
        angular_velocity: Vector3::new(0.5, -0.25, 0.0),
        flight: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rmp_core::algorithm::center_of_mass;

    fn standing(model: &Model) -> KinematicSample {
        let n = model.nq();
        KinematicSample {
            log_time: 1,
            stamp: 1,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            qdd: vec![0.0; n],
            base: Se3::from_translation(Vector3::new(0.3, -0.2, 0.68)),
            v0: Twist::zeros(),
            a0: Twist::zeros(),
        }
    }

    /// At rest the CoP is the ground projection of the CoM.
    #[test]
    fn static_cop_is_com_projection() {
        let model = Model::humanoid();
        let mut r = Reducer::new(&model, 0.0);
        let rec = r.reduce(&standing(&model)).unwrap();
        assert!((rec.cop.x - rec.com.x).abs() < 1e-9 && (rec.cop.y - rec.com.y).abs() < 1e-9);
        assert!(rec.cop.z.abs() < 1e-12);
        assert!((rec.leg_length - rec.com.z).abs() < 1e-9);
        assert!((rec.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-6);
        assert!((rec.mass - model.total_mass()).abs() < 1e-12);
        // the ellipsoid reproduces the inertia: sigma_i = M (a_j^2 + a_k^2) / 5
        let a = rec.semi_axes;
        let sig = rec.axes.transpose() * rec.inertia * rec.axes;
        for (i, j, k) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)] {
            let want = rec.mass * (a[j] * a[j] + a[k] * a[k]) / 5.0;
            assert!(
                (sig[(i, i)] - want).abs() < 1e-9 * want.max(1.0),
                "{} vs {}",
                sig[(i, i)],
                want
            );
        }
    }

    /// A rigid robot (joints frozen) translating with constant base
    /// acceleration `a` (body twist rate, no rotation): `l̇ = M a`, `k̇_G = 0`,
    /// so `r_P = r_G - z_G (a_x, a_y) / (a_z + g)` — an independent closed form.
    #[test]
    fn cop_of_an_accelerating_rigid_robot() {
        let model = Model::humanoid();
        let mut r = Reducer::new(&model, 0.0);
        let mut s = standing(&model);
        let acc = Vector3::new(0.8, -0.5, 0.3);
        s.a0 = Twist::new(0.0, 0.0, 0.0, acc.x, acc.y, acc.z);
        s.v0 = Twist::new(0.0, 0.0, 0.0, 0.2, 0.1, 0.0);
        let rec = r.reduce(&s).unwrap();
        let want_x = rec.com.x - rec.com.z * acc.x / (acc.z + GRAVITY);
        let want_y = rec.com.y - rec.com.z * acc.y / (acc.z + GRAVITY);
        assert!((rec.cop.x - want_x).abs() < 1e-7, "{} vs {want_x}", rec.cop.x);
        assert!((rec.cop.y - want_y).abs() < 1e-7, "{} vs {want_y}", rec.cop.y);
    }

    /// A rigid robot spinning at a constant rate `w` about the vertical
    /// through its CoM (constant spatial twist, so `a0 = 0`): `l̇ = 0` and
    /// `k̇_G = w × (I_G w)`, so `r_P = (x_G, y_G, 0) + e_z × k̇_G / (M g)`.
    /// Checks the `dA_G/dt ν` term.
    #[test]
    fn steady_spin_about_the_vertical() {
        let model = Model::humanoid();
        let mut r = Reducer::new(&model, 0.0);
        let mut s = standing(&model);
        s.q[14] = 0.7; // an arm forward: the vertical is not a principal axis
        let com = center_of_mass(&model, &mut Workspace::new(&model), &s.q, &s.base).unwrap();
        let w = Vector3::new(0.0, 0.0, 2.0);
        let v = com.cross(&w); // spatial twist [w; c x w] fixes the point c
        s.v0 = s.base.inverse_act_twist(&Twist::new(w.x, w.y, w.z, v.x, v.y, v.z));
        let rec = r.reduce(&s).unwrap();
        let k_dot = w.cross(&(rec.inertia * w));
        assert!(k_dot.norm() > 0.05, "the test needs a non-principal axis: {k_dot:?}");
        let want = Vector3::new(com.x, com.y, 0.0) + Vector3::z().cross(&k_dot) / (model.total_mass() * GRAVITY);
        assert!((rec.cop - want).norm() < 1e-7, "{:?} vs {:?}", rec.cop, want);
        assert!((rec.angular_momentum - rec.inertia * w).norm() < 1e-9);
    }

    /// Consecutive states keep their axes: no swap or flip as the arms move.
    #[test]
    fn axes_are_continuous() {
        let model = Model::humanoid();
        let mut r = Reducer::new(&model, 0.0);
        let mut s = standing(&model);
        let mut prev: Option<RmpRecord> = None;
        for k in 0..60 {
            s.q[15] = 0.05 * k as f64; // left shoulder roll sweeps up
            s.q[23] = -0.05 * k as f64;
            let rec = r.reduce(&s).unwrap();
            if let Some(p) = &prev {
                assert!((rec.axes - p.axes).norm() < 0.2, "axes jumped at step {k}");
                assert!(rec.orientation.coords.dot(&p.orientation.coords) > 0.99);
                assert!((rec.coordinates[3] - p.coordinates[3]).abs() < 0.2);
            }
            prev = Some(rec);
        }
    }

    /// In free fall the ground does not push: a flight record, NaN CoP and
    /// leg, the rest as when standing still at the same pose.
    #[test]
    fn flight_in_free_fall() {
        let model = Model::humanoid();
        let standing_still = Reducer::new(&model, 0.0).reduce(&standing(&model)).unwrap();
        let mut r = Reducer::new(&model, 0.0);
        let mut s = standing(&model);
        // the base accelerates down at g (body frame = world here: the base is upright)
        s.a0 = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, -GRAVITY);
        let rec = r.reduce(&s).unwrap();
        assert!(rec.flight && !standing_still.flight);
        assert!(rec.cop.iter().chain(rec.tilt.iter()).all(|x| x.is_nan()));
        assert!(rec.leg_length.is_nan() && rec.theta.is_nan() && rec.phi.is_nan());
        assert_eq!(rec.com, standing_still.com);
        assert_eq!(rec.semi_axes, standing_still.semi_axes);
        assert_eq!(rec.coordinates[..6], standing_still.coordinates[..6]);
    }

    /// A motion of `n` samples, stamped 0, 1000, 2000, ... ns: the base turning about the vertical through
    /// two full turns (so the ellipsoid's unwrapped yaw passes pi: only the
    /// continuity with the sample before gives it), the arms sweeping, some
    /// samples in free fall.
    fn turning(model: &Model, n: usize) -> Vec<KinematicSample> {
        (0..n)
            .map(|k| {
                let mut s = standing(model);
                let x = k as f64 / n as f64;
                let yaw = 4.0 * std::f64::consts::PI * x;
                s.log_time = k as u64;
                s.stamp = 1_000 * k as u64;
                s.base = Se3::from_xyz_rpy([0.1, 0.0, 0.7], [0.0, 0.05, yaw]);
                s.q[15] = 1.2 * x;
                s.q[23] = -0.8 * x;
                s.qd.iter_mut().enumerate().for_each(|(j, v)| *v = 0.01 * j as f64);
                s.qdd[14] = 0.3;
                s.v0 = Twist::new(0.0, 0.0, 1.5, 0.1, 0.0, 0.0);
                if k % 37 == 5 {
                    s.a0 = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, -GRAVITY);
                }
                s
            })
            .collect()
    }

    /// Blocks give what one call per sample gives: the same records, the
    /// same errors for the same samples (a NaN joint, rows of the wrong
    /// length, on both sides of a block's boundary and in the last partial
    /// block), the samples after a failing one continuous with the one before
    /// it, and the continuity carried from block to block.
    #[test]
    fn blocks_give_the_single_calls_results() {
        let model = Model::humanoid();
        let n = 2 * BLOCK + 11;
        let mut samples = turning(&model, n);
        for k in [3, BLOCK - 1, BLOCK, 2 * BLOCK + 4] {
            samples[k].q[7] = f64::NAN;
        }
        samples[BLOCK + 9].qd.pop();
        samples[2 * BLOCK + 6].q.push(0.0);
        let mut r = Reducer::new(&model, 0.0);
        let carried: Vec<_> = samples.iter().map(|s| r.reduce(s)).collect();
        let single: Vec<_> = samples
            .iter()
            .zip(&carried)
            .map(|(s, r)| (s.stamp, format!("{r:?}")))
            .collect();
        let mut blocks = Vec::new();
        let mut r = BlockReducer::new(&model, Ground::flat(0.0));
        let mut out = |stamp, result: Result<RmpRecord, RmpError>| -> Result<(), ()> {
            blocks.push((stamp, format!("{result:?}")));
            Ok(())
        };
        for s in &samples {
            r.push(s, &mut out).unwrap();
        }
        r.flush(&mut out).unwrap();
        assert_eq!(single.len(), n);
        let failed = single.iter().filter(|(_, r)| r.starts_with("Err")).count();
        assert_eq!(failed, 6, "{single:?}");
        for (k, (a, b)) in single.iter().zip(&blocks).enumerate() {
            assert_eq!(a, b, "sample {k}");
        }
        assert_eq!(blocks.len(), n);
        // the test sees the continuity: at the start of the last block the
        // yaw has turned past pi, which a fresh reducer wraps
        let k = 2 * BLOCK;
        let fresh = Reducer::new(&model, 0.0).reduce(&samples[k]).unwrap();
        let alpha = carried[k].as_ref().unwrap().coordinates[3];
        assert!(
            alpha > std::f64::consts::PI && fresh.coordinates[3] <= std::f64::consts::PI,
            "{alpha} {}",
            fresh.coordinates[3]
        );
    }

    /// An error of `out` is the caller's, from the push that filled the
    /// block, and ends the block: nothing of it is left for the next flush.
    #[test]
    fn an_error_of_out_ends_the_block() {
        let model = Model::humanoid();
        let samples = turning(&model, BLOCK);
        let mut r = BlockReducer::new(&model, Ground::flat(0.0));
        let handed = std::cell::Cell::new(0);
        let mut out = |_, _| -> Result<(), &str> {
            handed.set(handed.get() + 1);
            if handed.get() == 3 {
                Err("disk full")
            } else {
                Ok(())
            }
        };
        let failed: Vec<usize> = (0..BLOCK).filter(|&k| r.push(&samples[k], &mut out).is_err()).collect();
        r.flush(&mut out).unwrap();
        assert_eq!((failed, handed.get()), (vec![BLOCK - 1], 3));
    }
}
