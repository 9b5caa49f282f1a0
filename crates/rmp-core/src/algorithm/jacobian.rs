//! Link (frame) Jacobians (eqs. 13-16) and the CoM Jacobian.

use nalgebra::{Matrix3xX, Matrix6xX};

use super::crb_inertia::subtree_first_moments;
use super::kinematics::forward_kinematics;
use crate::linalg::add_to_column;
use crate::model::Model;
use crate::spatial::{angular, linear, skew, Se3};
use crate::{Result, RmpError, Workspace};

/// The body Jacobian `J_i = [Ad_{G_i^-1}, J_{i,q}]` (eqs. 13-14) of a frame:
/// `v_i = J_i [v0; qdot]` (eq. 16) is the frame's body twist, angular-first.
///
/// Column `j` of `J_{i,q}` is the recursion of eq. 15 unrolled,
/// `J_{i,j} = Ad_{(G_i^-1 G_j)} s_j` for the joints `j` on the path from the
/// base to `i` (zero elsewhere). With a fixed base the first six columns are 0.
///
/// # Errors
/// As [`forward_kinematics`].
pub fn frame_jacobian<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    base: &Se3,
    frame: usize,
) -> Result<&'w Matrix6xX<f64>> {
    forward_kinematics(model, ws, q, base)?;
    frame_jacobian_from_kinematics(model, ws, frame)
}

/// [`frame_jacobian`] from the last [`forward_kinematics`] on `ws`.
///
/// # Errors
/// [`RmpError::UnknownFrame`] for a frame index the model does not have.
pub fn frame_jacobian_from_kinematics<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    frame: usize,
) -> Result<&'w Matrix6xX<f64>> {
    let frame = model
        .frames()
        .get(frame)
        .ok_or_else(|| RmpError::UnknownFrame(format!("#{frame}")))?;
    let base = ws.world_from_body[0];
    let world_from_frame = frame_pose_of(ws, frame.body, &frame.body_from_frame);
    ws.jacobian.as_mut_slice().fill(0.0);
    if model.is_floating() {
        // Ad_{G_i^-1}: the base body twist seen in the frame.
        let frame_from_base = world_from_frame.inverse_compose(&base).adjoint();
        ws.jacobian.fixed_view_mut::<6, 6>(0, 0).copy_from(&frame_from_base);
    }
    let mut body = Some(frame.body);
    while let Some(k) = body {
        if let Some((col, factor)) = model.body_column(k, &ws.q) {
            let column = world_from_frame.inverse_act_twist(&ws.world_screw[k]) * factor;
            add_to_column(ws.jacobian.as_mut_slice(), 6 + col, &column);
        }
        body = model.bodies()[k].parent;
    }
    Ok(&ws.jacobian)
}

fn frame_pose_of(ws: &Workspace, body: usize, body_from_frame: &Se3) -> Se3 {
    ws.world_from_body[body] * *body_from_frame
}

/// The CoM Jacobian `d r_G / d[v0; q]` (3 x (6+n)), world coordinates.
///
/// Joint column `j`: `(omega_j x h_j + M_j v_j) / M`, where `[omega_j; v_j]` is
/// joint `j`'s world screw and `(M_j, h_j)` the mass and first moment of the
/// subtree it moves. Base columns: `[-S(r_G - p0) R0, R0]` (zero if fixed).
///
/// # Errors
/// As [`forward_kinematics`]; [`RmpError::Undefined`] for a massless robot.
pub fn com_jacobian<'w>(model: &Model, ws: &'w mut Workspace, q: &[f64], base: &Se3) -> Result<&'w Matrix3xX<f64>> {
    forward_kinematics(model, ws, q, base)?;
    com_jacobian_from_kinematics(model, ws)
}

/// [`com_jacobian`] from the last [`forward_kinematics`] on `ws`.
///
/// # Errors
/// [`RmpError::Undefined`] for a massless robot.
pub fn com_jacobian_from_kinematics<'w>(model: &Model, ws: &'w mut Workspace) -> Result<&'w Matrix3xX<f64>> {
    let base = ws.world_from_body[0];
    // Only subtree masses and first moments: the root's are the robot's.
    subtree_first_moments(model, ws);
    let mass = ws.subtree_mass[0];
    if mass <= 0.0 {
        return Err(RmpError::Undefined(
            "the robot has no mass, so no center of mass".into(),
        ));
    }
    let com = ws.subtree_first_moment[0] / mass;
    ws.com_jacobian.as_mut_slice().fill(0.0);
    if model.is_floating() {
        let r = base.rotation;
        let lever = -skew(&(com - base.translation)) * r;
        ws.com_jacobian.fixed_view_mut::<3, 3>(0, 0).copy_from(&lever);
        ws.com_jacobian.fixed_view_mut::<3, 3>(0, 3).copy_from(&r);
    }
    for k in 1..model.bodies().len() {
        if let Some((col, factor)) = model.body_column(k, &ws.q) {
            let (screw, h, m) = (&ws.world_screw[k], &ws.subtree_first_moment[k], ws.subtree_mass[k]);
            let rate = angular(screw).cross(h) + linear(screw) * m;
            add_to_column(ws.com_jacobian.as_mut_slice(), 6 + col, &(rate * (factor / mass)));
        }
    }
    Ok(&ws.com_jacobian)
}

/// The body Jacobian of a frame by name; see [`frame_jacobian`].
///
/// # Errors
/// [`RmpError::UnknownFrame`], or as [`forward_kinematics`].
pub fn frame_jacobian_by_name<'w>(
    model: &Model,
    ws: &'w mut Workspace,
    q: &[f64],
    base: &Se3,
    name: &str,
) -> Result<&'w Matrix6xX<f64>> {
    let id = model.frame_id(name)?;
    frame_jacobian(model, ws, q, base, id)
}
