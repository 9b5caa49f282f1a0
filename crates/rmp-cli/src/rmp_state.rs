//! The reduction step: one robot state (configuration, velocities and
//! accelerations) to one RMP state.
//!
//! **ADAPTER.** `rmp-core` has no `center_of_pressure` / `rmp_state` yet, so
//! this module computes them from what the core has (CoM, centroidal CRB
//! inertia, equimomental ellipsoid, centroidal momentum matrix). When the core
//! grows them, [`Reducer::reduce`] becomes a thin call into the core.
//!
//! - **Centroidal momentum rate** `ḣ_G = d/dt (A_G(Θ) ν) = A_G ν̇ + (dA_G/dt) ν`,
//!   with `ν = [v0; q̇]`, `ν̇ = [a0; q̈]`; `dA_G/dt ν` is the directional
//!   derivative along the motion, by a central difference of `A_G ν` at
//!   `Θ(±ε) = (q ± ε q̇, T0 exp(±ε v0))`, `ε = 1e-5 s` (relative error ~1e-10).
//!   `ḣ_G = [k̇_G; l̇]`, `l̇ = M r̈_G`.
//! - **CoP** (chapter 8.1): `f_r = l̇ − M g`, and on the ground plane
//!   `z = h` with normal `n = e_z`: `r_P = n × (k̇_G + r_G' × f_r) / (n · f_r)`
//!   with `r_G' = r_G − h n`, then `r_P += h n`. Undefined when
//!   `n · f_r <= 1% M g` (the robot is not pushing on the ground).
//! - **RMP coordinates** in the order and conventions of
//!   `rmp_core::pendulum::rmp3d` (Table 1): `r_1, r_2, r_3` (point-mass pair
//!   half-distances, `r_k = a_k sqrt(3/5)` so that `(M/3)(r_j² + r_k²)` are the
//!   principal moments), `α, β, γ` (Z-Y-X Euler angles of the principal
//!   axes), `r_l` (leg length CoP → CoM), `θ` (leg elevation above the ground),
//!   `φ` (leg azimuth from world x about z), `x_CoP, y_CoP`.
//! - **Continuity:** principal axes are only defined up to order and sign, so
//!   each state picks, among the 24 proper signed permutations of the core's
//!   sorted axes, the one closest to the previous state's axes (the semi-axes
//!   follow); the orientation quaternion keeps the sign of the previous one,
//!   and the angles `α, β, γ, φ` are unwrapped against the previous state.

use anyhow::{anyhow, bail, Result};
use nalgebra::{DVector, Matrix3, Rotation3, UnitQuaternion, Vector3};
use rmp_core::algorithm::{centroidal_momentum_matrix, crb_inertia, Ellipsoid};
use rmp_core::spatial::{exp_se3, Twist};
use rmp_core::{InertiaFrame, Model, Se3, Workspace};

/// Standard gravity (m/s²), along `-z` of the world.
pub const GRAVITY: f64 = 9.80665;
const EPS_T: f64 = 1e-5;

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
    /// Centroidal rotational inertia, world axes (kg m²).
    pub inertia: Matrix3<f64>,
    /// Semi-axes of the equimomental ellipsoid, matching the columns of `axes` (m).
    pub semi_axes: Vector3<f64>,
    /// Principal axes as the columns of a rotation (world).
    pub axes: Matrix3<f64>,
    /// `axes` as a unit quaternion.
    pub orientation: UnitQuaternion<f64>,
    /// Leg length CoP → CoM (m).
    pub leg_length: f64,
    /// Leg elevation above the ground (rad).
    pub theta: f64,
    /// Leg azimuth about world z from world x (rad).
    pub phi: f64,
    /// The 11 RMP coordinates (Table 1): r1 r2 r3 alpha beta gamma r_l theta phi x_cop y_cop.
    pub coordinates: [f64; 11],
    /// Centroidal angular momentum `k_G` (world axes, N m s).
    pub angular_momentum: Vector3<f64>,
}

/// Names of [`RmpRecord::coordinates`].
pub const COORDINATE_NAMES: [&str; 11] = ["r1", "r2", "r3", "alpha", "beta", "gamma", "r_l", "theta", "phi", "x_cop", "y_cop"];

/// Why a state could not be reduced (the sample is skipped and counted).
#[derive(Debug, Clone, PartialEq)]
pub enum ReduceSkip {
    /// The vertical ground reaction is not positive: no CoP.
    NoCop,
}

/// Reduces robot states to RMP states; holds the workspace and the previous
/// state for continuity.
pub struct Reducer<'m> {
    model: &'m Model,
    ws: Workspace,
    ground_height: f64,
    prev: Option<Continuity>,
    nu: DVector<f64>,
    nu_dot: DVector<f64>,
    q_shift: Vec<f64>,
}

#[derive(Debug, Clone, Copy)]
struct Continuity {
    axes: Matrix3<f64>,
    orientation: UnitQuaternion<f64>,
    euler: [f64; 3],
    phi: f64,
}

impl<'m> Reducer<'m> {
    /// A reducer for `model` with the ground plane at `z = ground_height`.
    pub fn new(model: &'m Model, ground_height: f64) -> Self {
        let nv = model.nv();
        Self {
            model,
            ws: Workspace::new(model),
            ground_height,
            prev: None,
            nu: DVector::zeros(nv),
            nu_dot: DVector::zeros(nv),
            q_shift: vec![0.0; model.nq()],
        }
    }

    /// Forgets the previous state (after a gap, continuity starts afresh).
    pub fn reset_continuity(&mut self) {
        self.prev = None;
    }

    /// Reduces one state. `Ok(Err(skip))` for a state with no RMP (no CoP).
    ///
    /// # Errors
    /// Whatever the core rejects (non-finite values, a non-rigid base).
    pub fn reduce(&mut self, s: &KinematicSample) -> Result<std::result::Result<RmpRecord, ReduceSkip>> {
        let model = self.model;
        let n = model.nq();
        if s.q.len() != n || s.qd.len() != n || s.qdd.len() != n {
            bail!("state has {} / {} / {} joint values, the model {}", s.q.len(), s.qd.len(), s.qdd.len(), n);
        }
        let mass = model.total_mass();
        // one CRB pass gives the CoM, the centroidal inertia and the ellipsoid
        let world = crb_inertia(model, &mut self.ws, &s.q, &s.base, InertiaFrame::World).map_err(|e| anyhow!("{e}"))?;
        let com = world.com();
        let inertia = world.about_point(&com).rotational;
        let ellipsoid = Ellipsoid::from_inertia(world.mass, com, &inertia).map_err(|e| anyhow!("{e}"))?;

        // ν and ν̇ (the base columns are zero for a fixed base)
        let (v0, a0) = if model.is_floating() { (s.v0, s.a0) } else { (Twist::zeros(), Twist::zeros()) };
        for k in 0..6 {
            self.nu[k] = v0[k];
            self.nu_dot[k] = a0[k];
        }
        for j in 0..n {
            self.nu[6 + j] = s.qd[j];
            self.nu_dot[6 + j] = s.qdd[j];
        }
        // ḣ_G = A_G ν̇ + d/dε [A_G(Θ(ε)) ν]
        self.q_shift.copy_from_slice(&s.q);
        let (a_nu_dot, h_now) = {
            let a = centroidal_momentum_matrix(model, &mut self.ws, &self.q_shift, &s.base).map_err(|e| anyhow!("{e}"))?;
            (a * &self.nu_dot, a * &self.nu)
        };
        let mut h = [nalgebra::Vector6::zeros(); 2];
        for (k, sign) in [1.0, -1.0].into_iter().enumerate() {
            for j in 0..n {
                self.q_shift[j] = s.q[j] + sign * EPS_T * s.qd[j];
            }
            let base = s.base.compose(&exp_se3(&(v0 * (sign * EPS_T))));
            h[k] = a_g_times(model, &mut self.ws, &self.q_shift, &base, &self.nu)?;
        }
        let h_dot = a_nu_dot + (h[0] - h[1]) / (2.0 * EPS_T);
        let k_dot = Vector3::new(h_dot[0], h_dot[1], h_dot[2]);
        let l_dot = Vector3::new(h_dot[3], h_dot[4], h_dot[5]);

        // CoP (chapter 8.1) on the plane z = ground_height
        let nrm = Vector3::z();
        let f_r = l_dot + mass * GRAVITY * nrm;
        let fz = nrm.dot(&f_r);
        if fz.is_nan() || fz <= 0.01 * mass * GRAVITY {
            return Ok(Err(ReduceSkip::NoCop));
        }
        let r_g = com - self.ground_height * nrm;
        let mut cop = nrm.cross(&(k_dot + r_g.cross(&f_r))) / fz;
        cop += self.ground_height * nrm;

        // principal axes, continuous with the previous state
        let (semi_axes, axes) = match &self.prev {
            None => (ellipsoid.semi_axes, ellipsoid.rotation),
            Some(p) => closest_signed_permutation(&ellipsoid.semi_axes, &ellipsoid.rotation, &p.axes),
        };
        let mut orientation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(axes));
        if let Some(p) = &self.prev {
            if orientation.coords.dot(&p.orientation.coords) < 0.0 {
                orientation = UnitQuaternion::new_unchecked(-orientation.into_inner());
            }
        }
        // Z-Y-X Euler angles: R = Rz(alpha) Ry(beta) Rx(gamma)
        let (roll, pitch, yaw) = Rotation3::from_matrix_unchecked(axes).euler_angles();
        let mut euler = [yaw, pitch, roll];
        // leg
        let leg = com - cop;
        let leg_length = leg.norm();
        let theta = (leg.z / leg_length.max(f64::MIN_POSITIVE)).clamp(-1.0, 1.0).asin();
        let mut phi = leg.y.atan2(leg.x);
        if let Some(p) = &self.prev {
            for (e, pe) in euler.iter_mut().zip(p.euler) {
                *e = unwrap(*e, pe);
            }
            phi = unwrap(phi, p.phi);
        }
        let rk = semi_axes * (3.0f64 / 5.0).sqrt();
        let coordinates = [rk.x, rk.y, rk.z, euler[0], euler[1], euler[2], leg_length, theta, phi, cop.x, cop.y];
        self.prev = Some(Continuity { axes, orientation, euler, phi });
        let record = RmpRecord {
            log_time: s.log_time,
            stamp: s.stamp,
            mass,
            com,
            cop,
            inertia,
            semi_axes,
            axes,
            orientation,
            leg_length,
            theta,
            phi,
            coordinates,
            angular_momentum: Vector3::new(h_now[0], h_now[1], h_now[2]),
        };
        if !record_is_finite(&record) {
            bail!("the reduction produced non-finite values");
        }
        Ok(Ok(record))
    }
}

/// `A_G(q, base) x`.
fn a_g_times(model: &Model, ws: &mut Workspace, q: &[f64], base: &Se3, x: &DVector<f64>) -> Result<nalgebra::Vector6<f64>> {
    let a = centroidal_momentum_matrix(model, ws, q, base).map_err(|e| anyhow!("{e}"))?;
    Ok(a * x)
}

fn record_is_finite(r: &RmpRecord) -> bool {
    r.com.iter().chain(r.cop.iter()).chain(r.inertia.iter()).chain(r.semi_axes.iter()).all(|x| x.is_finite())
        && r.coordinates.iter().all(|x| x.is_finite())
        && r.orientation.coords.iter().all(|x| x.is_finite())
}

/// `angle + 2πk` closest to `reference`.
fn unwrap(angle: f64, reference: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    angle + two_pi * ((reference - angle) / two_pi).round()
}

/// Among the proper signed permutations `R P` of the columns of `rotation`,
/// the one closest to `previous`; `semi_axes` permuted alike.
pub fn closest_signed_permutation(
    semi_axes: &Vector3<f64>,
    rotation: &Matrix3<f64>,
    previous: &Matrix3<f64>,
) -> (Vector3<f64>, Matrix3<f64>) {
    const PERMS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    let mut best = (f64::NEG_INFINITY, *semi_axes, *rotation);
    for perm in PERMS {
        for signs in 0..8u8 {
            let s = [0, 1, 2].map(|k| if signs & (1 << k) != 0 { -1.0 } else { 1.0 });
            let cols = [0, 1, 2].map(|k| rotation.column(perm[k]) * s[k]);
            let m = Matrix3::from_columns(&cols);
            if m.determinant() < 0.0 {
                continue;
            }
            // trace(prev^T m): larger is closer
            let score = (previous.transpose() * m).trace();
            if score > best.0 {
                best = (score, Vector3::new(semi_axes[perm[0]], semi_axes[perm[1]], semi_axes[perm[2]]), m);
            }
        }
    }
    (best.1, best.2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rmp_core::algorithm::center_of_mass;
    use rmp_core::spatial::exp_so3;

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
        let rec = r.reduce(&standing(&model)).unwrap().unwrap();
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
            assert!((sig[(i, i)] - want).abs() < 1e-9 * want.max(1.0), "{} vs {}", sig[(i, i)], want);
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
        let rec = r.reduce(&s).unwrap().unwrap();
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
        let rec = r.reduce(&s).unwrap().unwrap();
        let k_dot = w.cross(&(rec.inertia * w));
        assert!(k_dot.norm() > 0.05, "the test needs a non-principal axis: {k_dot:?}");
        let want = Vector3::new(com.x, com.y, 0.0) + Vector3::z().cross(&k_dot) / (model.total_mass() * GRAVITY);
        assert!((rec.cop - want).norm() < 1e-7, "{:?} vs {:?}", rec.cop, want);
        assert!((rec.angular_momentum - rec.inertia * w).norm() < 1e-9);
    }

    #[test]
    fn no_cop_in_free_fall() {
        let model = Model::humanoid();
        let mut r = Reducer::new(&model, 0.0);
        let mut s = standing(&model);
        s.a0 = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, -GRAVITY);
        assert_eq!(r.reduce(&s).unwrap(), Err(ReduceSkip::NoCop));
    }

    #[test]
    fn signed_permutation_picks_closest() {
        let r = exp_so3(&Vector3::new(0.1, 0.2, 0.3));
        let a = Vector3::new(3.0, 2.0, 1.0);
        // previous = R with columns 1,2 swapped and column 0 negated (a proper rotation)
        let prev = Matrix3::from_columns(&[-r.column(1).into_owned(), r.column(0).into_owned(), r.column(2).into_owned()]);
        let (sa, m) = closest_signed_permutation(&a, &r, &prev);
        assert!((m - prev).norm() < 1e-12);
        assert_eq!(sa, Vector3::new(2.0, 3.0, 1.0));
        assert!((unwrap(0.1, 6.3) - (0.1 + std::f64::consts::TAU)).abs() < 1e-12);
    }
}
