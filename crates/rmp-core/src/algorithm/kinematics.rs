//! Forward kinematics: `T_i = T_p(i) H_i exp(s_i q_i)` (section 3.1), and
//! `T_i = T_p(i) H_i R(quaternion)` for a ball joint.

use nalgebra::Vector3;

use crate::model::{JointCoordinate, JointShape, Model};
use crate::spatial::{stack, Se3};
use crate::trig;
use crate::validate::check_workspace;
use crate::{Result, RmpError, Workspace};

/// Computes every body pose `T_i` (world), `H_i exp(s_i q_i)` (parent) and
/// each joint's world screw `Ad_{T_i} s_i`, for joint vector `q` and base pose
/// `T0`. The base-frame poses `G_i = T0^-1 T_i` are one call away:
/// [`base_kinematics`].
///
/// # Errors
/// [`RmpError::Shape`] if `q` has the wrong length or the workspace belongs
/// to another model; [`RmpError::InvalidInput`] for NaN/inf in `q` or
/// `base`, or a ball joint quaternion that is not a unit one ([`Model::check_q`]).
///
/// # Example
/// ```
/// use rmp_core::{algorithm::forward_kinematics, Model, Se3, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// forward_kinematics(&model, &mut ws, &vec![0.0; model.nq()], &Se3::identity()).unwrap();
/// let sole = rmp_core::algorithm::frame_pose(&model, &ws, model.frame_id("left_sole").unwrap());
/// assert!((sole.translation.z + 0.68).abs() < 1e-9); // the soles are 0.68 m below the pelvis
/// ```
pub fn forward_kinematics(model: &Model, ws: &mut Workspace, q: &[f64], base: &Se3) -> Result<()> {
    check_workspace(model, ws)?;
    model.check_q(q)?;
    if !base.is_finite() {
        return Err(RmpError::InvalidInput("base pose contains NaN or inf".into()));
    }
    ws.q.copy_from_slice(q);
    ws.world_from_body[0] = *base;
    ws.parent_from_body[0] = Se3::identity();
    // Every joint's sine and cosine in one vectorized pass.
    for i in 1..model.bodies().len() {
        ws.joint_value[i] = model.body_joint_value(i, q);
    }
    trig::sin_cos(&ws.joint_value, &mut ws.joint_sin, &mut ws.joint_cos);
    for (i, body) in model.bodies().iter().enumerate().skip(1) {
        let parent = body.parent.unwrap_or(0);
        let shape = model.joint_shape(i);
        let local = match body.coordinate {
            JointCoordinate::Ball { quaternion, axis: 0 } => body.parent_from_ball(&q[quaternion..quaternion + 4]),
            _ => body.parent_from_body_sin_cos(shape, ws.joint_value[i], ws.joint_sin[i], ws.joint_cos[i]),
        };
        ws.parent_from_body[i] = local;
        let t = ws.world_from_body[parent] * local;
        ws.world_from_body[i] = t;
        // Ad_{T_i} s_i; for s_i = [+-e_k; 0] its angular part is +-column k of R_i.
        ws.world_screw[i] = match shape {
            JointShape::RevoluteAxis { axis, sign } => {
                let r = &t.rotation;
                let w = match axis {
                    0 => Vector3::new(r[(0, 0)], r[(1, 0)], r[(2, 0)]),
                    1 => Vector3::new(r[(0, 1)], r[(1, 1)], r[(2, 1)]),
                    _ => Vector3::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]),
                } * sign;
                stack(&w, &t.translation.cross(&w))
            }
            _ => t.act_twist(&body.screw),
        };
    }
    Ok(())
}

/// Fills `ws.base_from_body` with `G_i = T0^-1 T_i`, every body in the base
/// frame, from the last [`forward_kinematics`].
///
/// # Example
/// ```
/// use rmp_core::{algorithm::kinematics::{base_kinematics, forward_kinematics}, Model, Se3, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let base = Se3::from_xyz_rpy([0.3, -0.2, 1.0], [0.1, 0.2, 0.3]);
/// forward_kinematics(&model, &mut ws, &vec![0.1; model.nq()], &base).unwrap();
/// base_kinematics(&model, &mut ws);
/// let (g, t) = (ws.base_from_body[5], ws.world_from_body[5]);
/// assert!(((base * g).translation - t.translation).norm() < 1e-12);
/// ```
pub fn base_kinematics(model: &Model, ws: &mut Workspace) {
    let base = ws.world_from_body[0];
    for i in 0..model.bodies().len() {
        ws.base_from_body[i] = base.inverse_compose(&ws.world_from_body[i]);
    }
}

/// The world pose of a frame, from the last [`forward_kinematics`].
pub fn frame_pose(model: &Model, ws: &Workspace, frame: usize) -> Se3 {
    let f = &model.frames()[frame];
    ws.world_from_body[f.body] * f.body_from_frame
}
