//! Composite-rigid-body (CRB) inertia (eq. 12), total mass and CoM.

use nalgebra::Vector3;

use super::kinematics::forward_kinematics;
use crate::model::Model;
use crate::spatial::{Se3, SpatialInertia};
use crate::{Result, RmpError, Workspace};

/// The frame a CRB inertia is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InertiaFrame {
    /// About the world origin, world axes (the chapter's spatial frame).
    World,
    /// About and along the base frame (`0I` of eq. 12).
    Base,
    /// About the CoM, world axes (the centroidal CRB inertia `gI`).
    Centroidal,
}

impl std::str::FromStr for InertiaFrame {
    type Err = RmpError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "world" => Ok(Self::World),
            "base" => Ok(Self::Base),
            "centroidal" => Ok(Self::Centroidal),
            other => Err(RmpError::InvalidInput(format!(
                "unknown inertia frame '{other}': expected 'world', 'base' or 'centroidal'"
            ))),
        }
    }
}

/// Fills `ws.subtree_inertia` with each subtree's composite inertia about the
/// world origin, by one backward pass (children before parents). Needs FK.
pub(crate) fn subtree_inertias(model: &Model, ws: &mut Workspace) {
    for (i, body) in model.bodies().iter().enumerate() {
        ws.subtree_inertia[i] = body.inertia.transformed(&ws.world_from_body[i]);
    }
    for i in (1..model.bodies().len()).rev() {
        let parent = model.bodies()[i].parent.unwrap_or(0);
        let child = ws.subtree_inertia[i];
        ws.subtree_inertia[parent] += child;
    }
}

/// Fills `ws.subtree_mass` and `ws.subtree_first_moment` (world) of every
/// subtree by one backward pass: what the CoM and its Jacobian need, without
/// the rotational inertias. Needs FK.
pub(crate) fn subtree_first_moments(model: &Model, ws: &mut Workspace) {
    for (i, body) in model.bodies().iter().enumerate() {
        let t = &ws.world_from_body[i];
        ws.subtree_mass[i] = body.inertia.mass;
        ws.subtree_first_moment[i] = t.rotation * body.inertia.first_moment + t.translation * body.inertia.mass;
    }
    for i in (1..model.bodies().len()).rev() {
        let parent = model.bodies()[i].parent.unwrap_or(0);
        let (m, h) = (ws.subtree_mass[i], ws.subtree_first_moment[i]);
        ws.subtree_mass[parent] += m;
        ws.subtree_first_moment[parent] += h;
    }
}

/// The CRB inertia `I = sum_i Ad*_{T_i^-1} I_i Ad_{T_i^-1}` (eq. 12) in `frame`.
///
/// # Errors
/// As [`forward_kinematics`]; [`RmpError::Undefined`] for the centroidal
/// frame of a massless robot.
///
/// # Example
/// ```
/// use rmp_core::{algorithm::{crb_inertia, InertiaFrame}, Model, Se3, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let q = vec![0.0; model.nq()];
/// let ig = crb_inertia(&model, &mut ws, &q, &Se3::identity(), InertiaFrame::Centroidal).unwrap();
/// assert!((ig.mass - model.total_mass()).abs() < 1e-12);
/// assert!(ig.first_moment.norm() < 1e-12); // about the CoM
/// ```
pub fn crb_inertia(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    base: &Se3,
    frame: InertiaFrame,
) -> Result<SpatialInertia> {
    forward_kinematics(model, ws, q, base)?;
    crb_inertia_from_kinematics(model, ws, frame)
}

/// [`crb_inertia`] from the last [`forward_kinematics`] on `ws`, for several
/// queries at one configuration (see the crate docs' "kinematics once").
///
/// # Errors
/// [`RmpError::Undefined`] for the centroidal frame of a massless robot.
pub fn crb_inertia_from_kinematics(model: &Model, ws: &Workspace, frame: InertiaFrame) -> Result<SpatialInertia> {
    let bodies = model.bodies().iter().enumerate();
    Ok(match frame {
        InertiaFrame::World => bodies.fold(SpatialInertia::zero(), |acc, (i, b)| {
            acc + b.inertia.transformed(&ws.world_from_body[i])
        }),
        InertiaFrame::Base => {
            // G_i = T0^-1 T_i (T0 = T_0, the base body's world pose).
            let base = &ws.world_from_body[0];
            bodies.fold(SpatialInertia::zero(), |acc, (i, b)| {
                acc + b.inertia.transformed(&base.inverse_compose(&ws.world_from_body[i]))
            })
        }
        InertiaFrame::Centroidal => {
            let world = crb_inertia_from_kinematics(model, ws, InertiaFrame::World)?;
            if world.mass <= 0.0 {
                return Err(RmpError::Undefined(
                    "the robot has no mass, so no center of mass".into(),
                ));
            }
            world.about_point(&world.com())
        }
    })
}

/// The CoM `r_G = (1/M) sum_i m_i T_i c_i` in world coordinates.
///
/// # Errors
/// As [`forward_kinematics`]; [`RmpError::Undefined`] for a massless robot.
pub fn center_of_mass(model: &Model, ws: &mut Workspace, q: &[f64], base: &Se3) -> Result<Vector3<f64>> {
    forward_kinematics(model, ws, q, base)?;
    center_of_mass_from_kinematics(model, ws)
}

/// [`center_of_mass`] from the last [`forward_kinematics`] on `ws`.
///
/// # Errors
/// [`RmpError::Undefined`] for a massless robot.
pub fn center_of_mass_from_kinematics(model: &Model, ws: &Workspace) -> Result<Vector3<f64>> {
    if model.total_mass() <= 0.0 {
        return Err(RmpError::Undefined(
            "the robot has no mass, so no center of mass".into(),
        ));
    }
    // Only the first moments: m_i T_i c_i = R_i h_i + m_i p_i.
    let first_moment = model
        .bodies()
        .iter()
        .zip(&ws.world_from_body)
        .fold(Vector3::zeros(), |acc, (b, t)| {
            acc + t.rotation * b.inertia.first_moment + t.translation * b.inertia.mass
        });
    Ok(first_moment / model.total_mass())
}
