//! Shared helpers of the rmp-core integration tests: seeded random states and
//! finite-difference body twists (independent of the analytic Jacobians).
#![allow(dead_code)]

use nalgebra::{DVector, Vector3};
use rmp_core::spatial::{exp_se3, log_se3, stack, Twist};
use rmp_core::{algorithm::forward_kinematics, Model, Se3, SpatialInertia, Workspace};

/// xorshift64: deterministic, dependency-free.
pub struct Rng(pub u64);
impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn symmetric(&mut self) -> f64 {
        2.0 * self.uniform() - 1.0
    }
    pub fn twist(&mut self, scale: f64) -> Twist {
        Twist::from_fn(|_, _| scale * self.symmetric())
    }
    /// `q` uniform within limits (+-pi where unlimited), ball joint
    /// quaternions random unit ones.
    pub fn q(&mut self, model: &Model) -> Vec<f64> {
        let mut q: Vec<f64> = model
            .joints()
            .iter()
            .map(|j| {
                let (lo, hi) = if j.lower.is_finite() {
                    (j.lower, j.upper)
                } else {
                    (-3.0, 3.0)
                };
                lo + (hi - lo) * self.uniform()
            })
            .collect();
        for b in model.ball_joints() {
            let quaternion = &mut q[b.quaternion..b.quaternion + 4];
            let norm = quaternion.iter().map(|x| x * x).sum::<f64>().sqrt();
            quaternion.iter_mut().for_each(|x| *x /= norm);
        }
        q
    }
    pub fn base(&mut self) -> Se3 {
        exp_se3(&self.twist(1.5))
    }
}

/// The pose of every body at `(q, base)`.
pub fn body_poses(model: &Model, q: &[f64], base: &Se3) -> Vec<Se3> {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, q, base).unwrap();
    ws.world_from_body.clone()
}

/// Moves `(q, base)` along `[v0; qdot]` by `t`: `T0 exp(t v0)`, `q + t qdot`.
pub fn moved(q: &[f64], base: &Se3, direction: &DVector<f64>, t: f64) -> (Vec<f64>, Se3) {
    let v0 = Twist::from_fn(|i, _| direction[i]);
    let q2 = q.iter().enumerate().map(|(j, x)| x + t * direction[6 + j]).collect();
    (q2, *base * exp_se3(&(v0 * t)))
}

/// [`moved`] for any model: `T0 exp(t v0)`, `q (+) t qdot` ([`Model::integrate`]:
/// ball joints turn by `exp(t w)` about their child frame).
pub fn moved_on(model: &Model, q: &[f64], base: &Se3, direction: &DVector<f64>, t: f64) -> (Vec<f64>, Se3) {
    let v0 = Twist::from_fn(|i, _| direction[i]);
    let mut q2 = q.to_vec();
    model.integrate(&mut q2, &direction.as_slice()[6..], t);
    (q2, *base * exp_se3(&(v0 * t)))
}

/// The body twist of every body along `direction`, by central differences of FK.
pub fn fd_body_twists(model: &Model, q: &[f64], base: &Se3, direction: &DVector<f64>) -> Vec<Twist> {
    let h = 1e-6;
    let (qp, bp) = moved_on(model, q, base, direction, h);
    let (qm, bm) = moved_on(model, q, base, direction, -h);
    let (plus, minus) = (body_poses(model, &qp, &bp), body_poses(model, &qm, &bm));
    plus.iter()
        .zip(&minus)
        .map(|(p, m)| log_se3(&m.inverse_compose(p)) / (2.0 * h))
        .collect()
}

/// `sum_i` of each body's momentum (body frame, eq. 11) expressed about `point` in world axes.
pub fn fd_momentum_about(
    model: &Model,
    q: &[f64],
    base: &Se3,
    direction: &DVector<f64>,
    point: &Vector3<f64>,
) -> Twist {
    let poses = body_poses(model, q, base);
    let twists = fd_body_twists(model, q, base, direction);
    let mut h = Twist::zeros();
    for (i, body) in model.bodies().iter().enumerate() {
        let world = poses[i].act_wrench(&body.inertia.momentum(&twists[i]));
        let l = Vector3::new(world[3], world[4], world[5]);
        h += stack(&(Vector3::new(world[0], world[1], world[2]) - point.cross(&l)), &l);
    }
    h
}

/// Brute-force CoM: `sum m_i T_i c_i / M`, body by body.
pub fn brute_com(model: &Model, q: &[f64], base: &Se3) -> Vector3<f64> {
    let poses = body_poses(model, q, base);
    let mut total = SpatialInertia::zero();
    for (i, b) in model.bodies().iter().enumerate() {
        total += SpatialInertia::from_com(
            b.inertia.mass,
            poses[i].transform_point(&b.inertia.com()),
            nalgebra::Matrix3::zeros(),
        );
    }
    total.first_moment / total.mass
}

/// `|a - b| <= tol * max(1, |b|)`.
pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

/// A random direction `[v0; qdot]`.
pub fn direction(rng: &mut Rng, model: &Model) -> DVector<f64> {
    DVector::from_fn(model.nv(), |_, _| rng.symmetric())
}
