//! The bias forces `h(q, nu) = C(q, nu) nu + g(q)` and inverse dynamics
//! `tau = M(q) dnu/dt + h(q, nu)` by the recursive Newton-Euler algorithm
//! (RNEA, Featherstone's *Rigid Body Dynamics Algorithms*, ch. 5), in world
//! (spatial) coordinates, O(n) and allocation-free.
//!
//! The generalized velocity `nu` and force `tau` are ordered as in
//! [`mass_matrix`](fn@super::mass_matrix): with a floating base the base body twist
//! `v0 = T0^-1 dT0/dt` (angular-first) and the wrench on the base in the base
//! frame `[m; f]` first, then the joints in [`Model::joint_names`] order.
//!
//! - Forward pass: world twists `V_0 = Ad_{T0} v0`, `V_k = V_p(k) + S_k qd_k`,
//!   and world accelerations `A_0 = Ad_{T0} a0 - [0; g]`,
//!   `A_k = A_p(k) + (V_k x S_k) qd_k + S_k qdd_k` (a ball joint's three
//!   columns all with the child's `V_k`: [`Model::joint_parent`]; as in
//!   [`centroidal_momentum`](mod@super::centroidal_momentum); `S_k` is body `k`'s
//!   world screw, a mimic or coupled joint's rate is `rho_k qd[c_k]`, its acceleration
//!   `rho_k qdd[c_k] + f''_k qd[c_k]^2` by [`Model::body_column_bias`]). Starting from `-g` instead of adding a gravity
//!   force to every body is Featherstone's fictitious base acceleration: a
//!   uniform field is the same as the world accelerating upwards.
//! - Each body's net wrench is the rate of its momentum,
//!   `f_k = I_k^w A_k + V_k x* (I_k^w V_k)` with `I_k^w` its world inertia.
//! - Backward pass: `F_k = f_k + sum_children F_c` is what joint `k` transmits,
//!   so `tau[c_k] += rho_k S_k^T F_k`, and the base takes `Ad_{T0}^T F_0`.
//!
//! A fixed base has `V_0 = 0` and `A_0 = -[0; g]`; its base twist and
//! acceleration are only checked.

use nalgebra::{DVector, Vector3};

use super::centroidal_momentum::cross_dual;
use super::kinematics::{forward_kinematics, frame_pose};
use crate::spatial::{ad_apply, stack, Twist};
use crate::validate::{check_dynamics_workspace, check_finite};
use crate::{GeneralizedAcceleration, Model, Result, RobotState, Workspace};

/// The bias forces `h(q, nu) = C(q, nu) nu + g(q)`: the generalized forces that
/// hold the robot at zero acceleration, Coriolis, centrifugal and gravity
/// terms, so that `M(q) dnu/dt + h = tau`. Length `6 + nq` with a floating base
/// (the wrench on the base in the base frame, `[m; f]`, then the joints),
/// `nq` with a fixed one.
///
/// # Arguments
/// The robot's `state` `(q, T0, qdot, v0)` and `gravity`, the gravity
/// acceleration in world coordinates (e.g.
/// `(0, 0, -`[`STANDARD_GRAVITY`](super::cop::STANDARD_GRAVITY)`)`, as in [`Ground`](super::Ground)).
///
/// # Errors
/// As [`forward_kinematics`]; [`RmpError::Shape`](crate::RmpError::Shape) /
/// [`RmpError::InvalidInput`](crate::RmpError::InvalidInput) for `qdot`, `v0`
/// or `gravity`.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use rmp_core::{algorithm::bias_forces, Model, RobotState, Se3, Twist, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let zeros = vec![0.0; model.nq()];
/// let g = Vector3::new(0.0, 0.0, -9.81);
/// // At rest, the base must carry the robot's weight: f_z = M 9.81 (base frame = world).
/// let rest = RobotState { q: &zeros, base: Se3::identity(), qdot: &zeros, v0: Twist::zeros() };
/// let h = bias_forces(&model, &mut ws, &rest, &g).unwrap();
/// assert!((h[5] - 9.81 * model.total_mass()).abs() < 1e-9);
/// ```
pub fn bias_forces<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    state: &RobotState<'_>,
    gravity: &Vector3<f64>,
) -> Result<&'w DVector<f64>> {
    state.check_velocity(model)?;
    newton_euler(model, ws, state, None, gravity)?;
    Ok(&ws.generalized_force)
}

/// Inverse dynamics `tau = M(q) dnu/dt + h(q, nu)`: the generalized forces
/// (ordered as in [`bias_forces`]) that give the robot at `state` the
/// `acceleration`. With a floating base, `tau`'s first six entries are the wrench
/// the base would need from outside (zero for a free-flying robot's motion).
///
/// # Errors
/// As [`bias_forces`], also for `qddot` and `a0`.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use rmp_core::algorithm::inverse_dynamics;
/// use rmp_core::{GeneralizedAcceleration, Model, RobotState, Se3, Twist, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let zeros = vec![0.0; model.nq()];
/// // Free fall: accelerating the base at g with the joints frozen takes no force.
/// let rest = RobotState { q: &zeros, base: Se3::identity(), qdot: &zeros, v0: Twist::zeros() };
/// let falling = GeneralizedAcceleration { qddot: &zeros, a0: Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, -9.81) };
/// let g = Vector3::new(0.0, 0.0, -9.81);
/// let tau = inverse_dynamics(&model, &mut ws, &rest, &falling, &g).unwrap();
/// assert!(tau.norm() < 1e-9);
/// ```
pub fn inverse_dynamics<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    state: &RobotState<'_>,
    acceleration: &GeneralizedAcceleration<'_>,
    gravity: &Vector3<f64>,
) -> Result<&'w DVector<f64>> {
    state.check_velocity(model)?;
    acceleration.check(model)?;
    newton_euler(model, ws, state, Some(acceleration), gravity)?;
    Ok(&ws.generalized_force)
}

/// A frame's body acceleration `d v_i/dt = J_i dnu/dt + dJ_i/dt nu` (the time
/// derivative of its body twist `v_i = J_i nu`, angular-first, in the frame's
/// axes, as [`frame_jacobian`](fn@super::frame_jacobian)) for the motion of the
/// last [`bias_forces`] or [`inverse_dynamics`] on `ws`, which had gravity
/// `gravity`. After [`bias_forces`] (zero acceleration) it is the bias
/// `dJ_i/dt nu`.
///
/// With `T_i` the frame's pose and `V = Ad_{T_i} v_i` its world twist,
/// `d v_i/dt = Ad_{T_i^-1} dV/dt - ad(v_i) v_i = Ad_{T_i^-1} dV/dt`; `dV/dt` is
/// the forward pass's world acceleration of the frame's body less the
/// fictitious uplift `[0; -g]` that every body carries.
///
/// # Errors
/// [`RmpError::UnknownFrame`](crate::RmpError::UnknownFrame) for a frame index
/// the model does not have; [`RmpError::InvalidInput`](crate::RmpError::InvalidInput)
/// for a non-finite `gravity`; [`RmpError::Shape`](crate::RmpError::Shape) for
/// a workspace of another model.
pub fn frame_acceleration_from_dynamics(
    model: &Model,
    ws: &Workspace,
    frame: usize,
    gravity: &Vector3<f64>,
) -> Result<Twist> {
    check_finite("gravity", gravity.as_slice())?;
    let body = model
        .frames()
        .get(frame)
        .ok_or_else(|| crate::RmpError::UnknownFrame(format!("#{frame}")))?
        .body;
    let world_acceleration = ws.world_acceleration.get(body).ok_or_else(|| {
        crate::RmpError::Shape(format!(
            "the workspace has {} bodies, the model more",
            ws.world_acceleration.len()
        ))
    })?;
    let acceleration = world_acceleration - stack(&Vector3::zeros(), &-gravity);
    Ok(frame_pose(model, ws, frame).inverse_act_twist(&acceleration))
}

/// The two passes of the module docs into `ws.generalized_force`; the
/// state's rates and the `acceleration` are checked by the callers; `None` is
/// zero acceleration.
fn newton_euler(
    model: &Model,
    ws: &mut Workspace,
    state: &RobotState<'_>,
    acceleration: Option<&GeneralizedAcceleration<'_>>,
    gravity: &Vector3<f64>,
) -> Result<()> {
    check_finite("gravity", gravity.as_slice())?;
    check_dynamics_workspace(model, ws)?;
    let RobotState { q, base, qdot, v0 } = *state;
    forward_kinematics(model, ws, q, &base)?;
    let floating = model.is_floating();
    let uplift = stack(&Vector3::zeros(), &-gravity);
    let (v_base, a_base) = match (floating, acceleration) {
        (false, _) => (Twist::zeros(), uplift),
        (true, None) => (base.act_twist(&v0), uplift),
        (true, Some(a)) => (base.act_twist(&v0), base.act_twist(&a.a0) + uplift),
    };

    let bodies = model.bodies();
    for (k, body) in bodies.iter().enumerate() {
        let (v, a) = match (body.parent, model.body_column_bias(k, q, qdot)) {
            (Some(p), Some((col, rate, bias))) => {
                let s = ws.world_screw[k];
                let qd = rate * qdot[col];
                let v = ws.world_twist[p] + s * qd;
                // (V_k x S_k) qd = (V_j x S_k) qd, V_j the joint's parent's
                // twist (a ball joint's axes share theirs: Model::joint_parent).
                // A coupled joint's acceleration has the bias f''(q_c) qd_c^2.
                let relative_to = ws.world_twist[model.joint_parent(k).unwrap_or(p)];
                let mut a = ws.world_acceleration[p] + ad_apply(&relative_to, &s) * qd + s * bias;
                if let Some(acceleration) = acceleration {
                    a += s * (rate * acceleration.qddot[col]);
                }
                (v, a)
            }
            (Some(p), None) => (ws.world_twist[p], ws.world_acceleration[p]),
            (None, _) => (v_base, a_base),
        };
        ws.world_twist[k] = v;
        ws.world_acceleration[k] = a;
        let inertia = body.inertia.transformed(&ws.world_from_body[k]);
        ws.body_wrench[k] = inertia.momentum(&a) + cross_dual(&v, &inertia.momentum(&v));
    }

    let offset = if floating { 6 } else { 0 };
    ws.generalized_force.fill(0.0);
    for k in (1..bodies.len()).rev() {
        let transmitted = ws.body_wrench[k];
        if let Some((col, rate)) = model.body_column(k, q) {
            ws.generalized_force[offset + col] += rate * ws.world_screw[k].dot(&transmitted);
        }
        let parent = bodies[k].parent.unwrap_or(0);
        ws.body_wrench[parent] += transmitted;
    }
    if floating {
        let base_wrench = ws.world_from_body[0].inverse().act_wrench(&ws.body_wrench[0]);
        ws.generalized_force.fixed_rows_mut::<6>(0).copy_from(&base_wrench);
    }
    Ok(())
}
