//! Centroidal momentum `h_G = [k_G; l]` (section 3.1, eq. 17 moved to the CoM)
//! and its analytic time derivative `dh_G/dt`.
//!
//! Both come from one forward pass over the bodies (parents first) in world
//! (spatial) coordinates, O(n) and allocation-free:
//!
//! - world twists `V_0 = Ad_{T0} v0`, `V_k = V_p(k) + S_k qd_k`, with
//!   `S_k = Ad_{T_k} s_k` the joint's world screw (`ws.world_screw[k]`);
//! - world accelerations `A_0 = dV_0/dt = Ad_{T0} a0` (because
//!   `d/dt Ad_{T0} = Ad_{T0} ad_{v0}` and `ad_{v0} v0 = 0`), and
//!   `A_k = A_p(k) + (V_k x S_k) qd_k + S_k qdd_k`, since a screw fixed in body
//!   `k` moves as `dS_k/dt = ad_{V_k} S_k`;
//! - the momentum about the world origin `h_O = sum_k I_k^w V_k` (eq. 11 with the
//!   world-frame inertias `I_k^w = Ad*_{T_k^-1} I_k Ad_{T_k^-1}`, eq. 10) and its
//!   rate `dh_O/dt = sum_k (I_k^w A_k + V_k x* (I_k^w V_k))`, the standard result
//!   for spatial quantities (`dI^w/dt = V x* I^w - I^w V x`), where the dual
//!   cross product is `[w; v] x* [m; f] = [w x m + v x f; w x f] = -ad*_V`;
//! - finally the CoM `c` as reference point: `k_G = k_O - c x l`, and
//!   `dk_G/dt = dk_O/dt - c x dl/dt` because `dc/dt x l = dc/dt x M dc/dt = 0`.
//!
//! A mimic joint contributes `qd_k = m qd_leader`, `qdd_k = m qdd_leader`; a
//! coupled joint `q_k = f(q_l)` contributes `qd_k = f'(q_l) qd_l` and
//! `qdd_k = f'(q_l) qdd_l + f''(q_l) qd_l^2`.
//! With a fixed base `V_0 = A_0 = 0` and the base arguments are only checked.
//! Gravity plays no part here: `dh_G/dt` is the rate of the momentum, which
//! equals the sum of external wrenches gravity included (see [`super::cop`]).

use nalgebra::Vector3;

use super::kinematics::forward_kinematics;
use crate::spatial::{ad_apply, angular, linear, stack, SpatialInertia, Twist, Wrench};
use crate::{GeneralizedAcceleration, Model, Result, RmpError, RobotState, Workspace};

/// Mass, CoM, centroidal momentum and (optionally) its rate from one pass.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Centroidal {
    /// Total mass `M`.
    pub mass: f64,
    /// CoM `r_G`, world.
    pub com: Vector3<f64>,
    /// `h_G = [k_G; l]`.
    pub momentum: Wrench,
    /// `dh_G/dt` (zero when the pass ran without accelerations).
    pub rate: Wrench,
    /// The CRB inertia about the world origin (eq. 12).
    pub inertia: SpatialInertia,
}

/// The dual cross product `V x* f = [w x m + v x f; w x f]` (`= -ad*_V f`).
#[inline]
pub(crate) fn cross_dual(v: &Twist, f: &Wrench) -> Wrench {
    let (w, lin, m, force) = (angular(v), linear(v), angular(f), linear(f));
    stack(&(w.cross(&m) + lin.cross(&force)), &w.cross(&force))
}

/// A momentum about the world origin moved to the point `c`: `k_c = k_O - c x l`.
#[inline]
fn about_point(h: &Wrench, c: &Vector3<f64>) -> Wrench {
    let l = linear(h);
    stack(&(angular(h) - c.cross(&l)), &l)
}

/// The forward pass of the module docs; `acceleration` also computes the
/// rate. Checks every input first.
pub(crate) fn centroidal_pass(
    model: &Model,
    ws: &mut Workspace,
    state: &RobotState<'_>,
    acceleration: Option<&GeneralizedAcceleration<'_>>,
) -> Result<Centroidal> {
    state.check_velocity(model)?;
    if let Some(acceleration) = acceleration {
        acceleration.check(model)?;
    }
    let RobotState { q, base, qdot, v0 } = *state;
    forward_kinematics(model, ws, q, &base)?;

    let with_rate = acceleration.is_some();
    let qddot = acceleration.map_or(&[][..], |a| a.qddot);
    let (v_base, a_base) = if model.is_floating() {
        (
            base.act_twist(&v0),
            acceleration.map_or_else(Twist::zeros, |a| base.act_twist(&a.a0)),
        )
    } else {
        (Twist::zeros(), Twist::zeros())
    };

    let mut total = SpatialInertia::zero();
    let mut h_o = Wrench::zeros();
    let mut dh_o = Wrench::zeros();
    for (k, body) in model.bodies().iter().enumerate() {
        // V_k, A_k from the parent's (the base link has no joint).
        let (v, a) = match (body.parent, model.body_column_bias(k, q, qdot)) {
            (Some(p), Some((col, factor, bias))) => {
                let s = ws.world_screw[k];
                let qd = factor * qdot[col];
                let v = ws.world_twist[p] + s * qd;
                let a = if with_rate {
                    // (V_k x S_k) qd with V_k the joint parent's twist (Model::joint_parent:
                    // a ball joint's three columns are fixed in its child frame).
                    let relative_to = ws.world_twist[model.joint_parent(k).unwrap_or(p)];
                    ws.world_acceleration[p] + ad_apply(&relative_to, &s) * qd + s * (factor * qddot[col] + bias)
                } else {
                    Twist::zeros()
                };
                (v, a)
            }
            (Some(p), None) => (ws.world_twist[p], ws.world_acceleration[p]),
            (None, _) => (v_base, a_base),
        };
        ws.world_twist[k] = v;
        ws.world_acceleration[k] = a;

        // I_k^w (eq. 10), h_k = I_k^w V_k (eq. 11), d/dt h_k = I_k^w A_k + V_k x* h_k.
        let inertia = body.inertia.transformed(&ws.world_from_body[k]);
        let h_k = inertia.momentum(&v);
        h_o += h_k;
        if with_rate {
            dh_o += inertia.momentum(&a) + cross_dual(&v, &h_k);
        }
        total += inertia;
    }
    Centroidal::from_world(total, &h_o, &dh_o)
}

impl Centroidal {
    /// From the sums of the pass about the world origin: the CRB inertia
    /// `total`, the momentum `h_O` and its rate `dh_O/dt`, moved to the CoM.
    ///
    /// # Errors
    /// [`RmpError::Undefined`] for a massless robot.
    pub(crate) fn from_world(total: SpatialInertia, h_o: &Wrench, dh_o: &Wrench) -> Result<Self> {
        if total.mass <= 0.0 {
            return Err(RmpError::Undefined(
                "the robot has no mass, so no center of mass".into(),
            ));
        }
        let com = total.com();
        Ok(Self {
            mass: total.mass,
            com,
            momentum: about_point(h_o, &com),
            rate: about_point(dh_o, &com),
            inertia: total,
        })
    }
}

/// The centroidal momentum `h_G = [k_G; l]`: angular momentum about the CoM and
/// linear momentum, world axes, at the robot's `state` (joint rates `qdot`
/// and base body twist `v0 = T0^-1 dT0/dt`, angular-first). Equals
/// `A_G [v0; qdot]` with `A_G` the
/// [`centroidal_momentum_matrix`](super::centroidal_momentum_matrix).
///
/// # Returns
/// `[k_G; l]` (`l = M dr_G/dt`).
///
/// # Errors
/// [`RmpError::Shape`] / [`RmpError::InvalidInput`] for wrong lengths or
/// NaN/inf; [`RmpError::Undefined`] for a massless robot.
///
/// # Example
/// ```
/// use rmp_core::algorithm::centroidal_momentum;
/// use rmp_core::{Model, RobotState, Se3, Twist, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let (q, qdot) = (vec![0.0; model.nq()], vec![0.0; model.nq()]);
/// // The whole robot translating at 1 m/s along x: l = M (1, 0, 0), k_G = 0.
/// let v0 = Twist::new(0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
/// let state = RobotState { q: &q, base: Se3::identity(), qdot: &qdot, v0 };
/// let h = centroidal_momentum(&model, &mut ws, &state).unwrap();
/// assert!((h[3] - model.total_mass()).abs() < 1e-12);
/// assert!(h.fixed_rows::<3>(0).norm() < 1e-12);
/// ```
pub fn centroidal_momentum(model: &Model, ws: &mut Workspace, state: &RobotState<'_>) -> Result<Wrench> {
    Ok(centroidal_pass(model, ws, state, None)?.momentum)
}

/// The analytic rate of the centroidal momentum `dh_G/dt = [dk_G/dt; dl/dt]`
/// (world axes, about the moving CoM) at `state`, for the joint accelerations
/// `qddot` and base acceleration `a0 = dv0/dt` (the time derivative of the
/// base body twist) of `acceleration`.
/// No finite differences: one recursive pass (see the module docs).
///
/// Newton-Euler: `dl/dt = M d^2 r_G/dt^2` and `dh_G/dt` is the total external
/// wrench about the CoM (gravity and ground reaction).
///
/// # Errors
/// As [`centroidal_momentum`], also for `qddot` and `a0`.
///
/// # Example
/// ```
/// use rmp_core::algorithm::centroidal_momentum_rate;
/// use rmp_core::{GeneralizedAcceleration, Model, RobotState, Se3, Twist, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let zeros = vec![0.0; model.nq()];
/// // Joints frozen, the base accelerating at 2 m/s^2 along z from rest.
/// let rest = RobotState { q: &zeros, base: Se3::identity(), qdot: &zeros, v0: Twist::zeros() };
/// let lift = GeneralizedAcceleration { qddot: &zeros, a0: Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 2.0) };
/// let dh = centroidal_momentum_rate(&model, &mut ws, &rest, &lift).unwrap();
/// assert!((dh[5] - 2.0 * model.total_mass()).abs() < 1e-12);
/// ```
pub fn centroidal_momentum_rate(
    model: &Model,
    ws: &mut Workspace,
    state: &RobotState<'_>,
    acceleration: &GeneralizedAcceleration<'_>,
) -> Result<Wrench> {
    Ok(centroidal_pass(model, ws, state, Some(acceleration))?.rate)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::{ad, Se3};

    #[test]
    fn dual_cross_is_minus_ad_transpose() {
        let v = Twist::new(0.3, -1.2, 0.7, 2.0, 0.1, -0.4);
        let f = Wrench::new(-0.5, 0.9, 1.1, 0.2, -2.2, 0.6);
        assert!((cross_dual(&v, &f) + ad(&v).transpose() * f).norm() < 1e-14);
    }

    #[test]
    fn rejects_bad_rates_before_touching_the_workspace() {
        let model = Model::humanoid();
        let mut ws = Workspace::new(&model);
        let n = model.nq();
        let (q, ok) = (vec![0.0; n], vec![0.0; n]);
        let base = Se3::identity();
        let v0 = Twist::zeros();
        let rate = |qdot: &[f64], v0: &Twist, qddot: &[f64], a0: &Twist, ws: &mut Workspace| {
            let state = RobotState {
                q: &q,
                base,
                qdot,
                v0: *v0,
            };
            centroidal_momentum_rate(&model, ws, &state, &GeneralizedAcceleration { qddot, a0: *a0 })
        };
        assert!(matches!(
            rate(&ok[1..], &v0, &ok, &v0, &mut ws),
            Err(RmpError::Shape(_))
        ));
        assert!(matches!(
            rate(&ok, &v0, &ok[1..], &v0, &mut ws),
            Err(RmpError::Shape(_))
        ));
        let mut nan = ok.clone();
        nan[3] = f64::NAN;
        assert!(matches!(
            rate(&ok, &v0, &nan, &v0, &mut ws),
            Err(RmpError::InvalidInput(_))
        ));
        let bad = Twist::new(0.0, f64::INFINITY, 0.0, 0.0, 0.0, 0.0);
        assert!(matches!(
            rate(&ok, &v0, &ok, &bad, &mut ws),
            Err(RmpError::InvalidInput(_))
        ));
        assert!(matches!(
            rate(&ok, &bad, &ok, &v0, &mut ws),
            Err(RmpError::InvalidInput(_))
        ));
        assert!(rate(&ok, &v0, &ok, &v0, &mut ws).is_ok());
    }
}
