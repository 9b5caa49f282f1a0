//! Spatial momentum (eq. 17), the mechanical connection `A(q)` and the
//! centroidal momentum matrix.

use nalgebra::{Cholesky, Matrix6xX, Vector6};

use super::crb_inertia::subtree_inertias;
use super::kinematics::forward_kinematics;
use crate::linalg::{add_to_column, set_column};
use crate::spatial::{angular, linear, stack, Se3, SpatialInertia, Wrench};
use crate::{Model, Result, RmpError, RobotState, Workspace};

/// A momentum about the world origin moved to the point `c`: `k_c = k_O - c x l`.
#[inline]
fn about_point(h: &Wrench, c: &nalgebra::Vector3<f64>) -> Wrench {
    let l = linear(h);
    stack(&(angular(h) - c.cross(&l)), &l)
}

/// The spatial momentum of the robot about and along the base frame,
/// `0h = sum_i 0I_i 0v_i = 0I (v0 + A qdot)` (eq. 17), at the robot's `state`
/// (base body twist `v0`, joint rates `qdot`).
///
/// # Errors
/// As [`forward_kinematics`]; [`RmpError::Shape`] / [`RmpError::InvalidInput`]
/// for `qdot` or `v0` ([`RobotState::check_velocity`]).
pub fn spatial_momentum(model: &Model, ws: &mut Workspace, state: &RobotState<'_>) -> Result<Wrench> {
    let RobotState { q, base, qdot, v0 } = *state;
    forward_kinematics(model, ws, q, &base)?;
    state.check_velocity(model)?;
    subtree_inertias(model, ws);
    let mut world = Wrench::zeros();
    if model.is_floating() {
        world += ws.subtree_inertia[0].momentum(&base.act_twist(&v0));
    }
    for k in 1..model.bodies().len() {
        if let Some((col, factor)) = model.body_column(k, &ws.q) {
            world += ws.subtree_inertia[k].momentum(&ws.world_screw[k]) * (factor * qdot[col]);
        }
    }
    Ok(base.inverse().act_wrench(&world))
}

/// The centroidal momentum matrix `A_G` (6 x (6+n)): `h_G = [k_G; l] = A_G [v0; qdot]`,
/// the momentum about the CoM with world axes. Joint column `j` is the
/// momentum of joint `j`'s subtree moving with its unit screw, moved to the CoM.
///
/// # Errors
/// As [`forward_kinematics`]; [`RmpError::Undefined`] for a massless robot.
pub fn centroidal_momentum_matrix<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    base: &Se3,
) -> Result<&'w Matrix6xX<f64>> {
    forward_kinematics(model, ws, q, base)?;
    centroidal_momentum_matrix_from_kinematics(model, ws)
}

/// [`centroidal_momentum_matrix`] from the last [`forward_kinematics`] on `ws`.
///
/// # Errors
/// [`RmpError::Undefined`] for a massless robot.
pub fn centroidal_momentum_matrix_from_kinematics<'w>(
    model: &Model,
    ws: &'w mut Workspace,
) -> Result<&'w Matrix6xX<f64>> {
    let base = ws.world_from_body[0];
    // The root subtree's inertia is the robot's: one pass gives both.
    subtree_inertias(model, ws);
    let total = ws.subtree_inertia[0];
    if total.mass <= 0.0 {
        return Err(RmpError::Undefined(
            "the robot has no mass, so no center of mass".into(),
        ));
    }
    let c = total.com();
    let jac = ws.jacobian.as_mut_slice();
    jac.fill(0.0);
    if model.is_floating() {
        let ad = base.adjoint();
        for k in 0..6 {
            let h = about_point(&total.momentum(&ad.column(k).into_owned()), &c);
            set_column(jac, k, &h);
        }
    }
    for k in 1..model.bodies().len() {
        if let Some((col, factor)) = model.body_column(k, &ws.q) {
            let h = about_point(&ws.subtree_inertia[k].momentum(&ws.world_screw[k]), &c) * factor;
            add_to_column(jac, 6 + col, &h);
        }
    }
    Ok(&ws.jacobian)
}

/// The mechanical connection `A(q)` (6 x n) of eq. 17: `0h = 0I (v0 + A qdot)`,
/// i.e. `A = 0I^-1 [0I_j 0s_j]` with `0I_j` the base-frame inertia of the
/// subtree below joint `j` and `0s_j` its screw in base coordinates.
/// It depends on `q` only.
///
/// # Errors
/// As [`forward_kinematics`]; [`RmpError::Undefined`] when `0I` is singular.
pub fn mechanical_connection<'w>(model: &Model, ws: &'w mut Workspace, q: &[f64]) -> Result<&'w Matrix6xX<f64>> {
    // With T0 = 1 the world frame is the base frame.
    forward_kinematics(model, ws, q, &Se3::identity())?;
    subtree_inertias(model, ws);
    let base_inertia: SpatialInertia = ws.subtree_inertia[0];
    let chol = Cholesky::new(base_inertia.matrix())
        .ok_or_else(|| RmpError::Undefined("the CRB inertia is singular, so A(q) is undefined".into()))?;
    ws.connection.fill(0.0);
    for k in 1..model.bodies().len() {
        if let Some((col, factor)) = model.body_column(k, &ws.q) {
            let h: Vector6<f64> = ws.subtree_inertia[k].momentum(&ws.world_screw[k]) * factor;
            let mut dst = ws.connection.column_mut(col);
            dst += chol.solve(&h);
        }
    }
    Ok(&ws.connection)
}
