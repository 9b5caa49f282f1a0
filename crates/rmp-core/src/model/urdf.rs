//! Building a [`Model`] from URDF (parsed by `urdf-rs`).
//!
//! Fixed joints are merged: a link welded to its parent belongs to the parent's
//! body (its inertia is added there) and stays addressable as a [`Frame`].

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};
use urdf_rs::JointType;

use super::{BaseKind, Body, Frame, Joint, JointCoordinate, Model};
use crate::spatial::{stack, Se3, SpatialInertia};
use crate::{Result, RmpError};

fn invalid(msg: String) -> RmpError {
    RmpError::InvalidModel(msg)
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|x| x.is_finite())
}

/// Parses URDF text and builds the model.
pub(super) fn build(xml: &str, base_kind: BaseKind) -> Result<Model> {
    super::xml::prescan(xml, "URDF", RmpError::UrdfParse)?;
    let robot = urdf_rs::read_from_string(xml).map_err(|e| RmpError::UrdfParse(e.to_string()))?;
    if robot.links.is_empty() {
        return Err(invalid("the URDF has no links".into()));
    }

    let mut link_index = HashMap::with_capacity(robot.links.len());
    for (i, link) in robot.links.iter().enumerate() {
        if link_index.insert(link.name.as_str(), i).is_some() {
            return Err(invalid(format!("duplicate link name '{}'", link.name)));
        }
    }
    let mut joint_names = HashMap::with_capacity(robot.joints.len());
    // parent_joint[link] = the joint whose child it is; children[link] = its child joints.
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (j, joint) in robot.joints.iter().enumerate() {
        if joint_names.insert(joint.name.as_str(), j).is_some() {
            return Err(invalid(format!("duplicate joint name '{}'", joint.name)));
        }
        let lookup = |role: &str, name: &str| {
            link_index.get(name).copied().ok_or_else(|| {
                invalid(format!("joint '{}' names a {role} link '{name}' that does not exist", joint.name))
            })
        };
        let parent = lookup("parent", &joint.parent.link)?;
        let child = lookup("child", &joint.child.link)?;
        if let Some(other) = parent_joint[child] {
            return Err(invalid(format!(
                "link '{}' is the child of two joints ('{}' and '{}')",
                joint.child.link, robot.joints[other].name, joint.name
            )));
        }
        parent_joint[child] = Some(j);
        children[parent].push(j);
    }

    let roots: Vec<usize> = (0..robot.links.len()).filter(|&l| parent_joint[l].is_none()).collect();
    let root = match roots.as_slice() {
        [root] => *root,
        [] => return Err(invalid("the joints form a cycle: every link has a parent".into())),
        many => {
            let names: Vec<&str> = many.iter().map(|&l| robot.links[l].name.as_str()).collect();
            return Err(invalid(format!("the URDF has several root links: {}", names.join(", "))));
        }
    };

    // Depth-first pre-order with an explicit stack (no recursion: deep chains are fine).
    let mut bodies: Vec<Body> = Vec::new();
    let mut frames: Vec<Frame> = Vec::new();
    let mut joints: Vec<Joint> = Vec::new();
    let mut mimics: Vec<(usize, &urdf_rs::Mimic)> = Vec::new(); // (body, mimic)
    let mut frame_of_link: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut stack_: Vec<usize> = vec![root];
    while let Some(link) = stack_.pop() {
        let frame = match parent_joint[link] {
            None => {
                bodies.push(Body {
                    name: robot.links[link].name.clone(),
                    parent: None,
                    joint_name: String::new(),
                    parent_from_joint: Se3::identity(),
                    screw: Default::default(),
                    coordinate: JointCoordinate::Root,
                    prismatic: false,
                    inertia: SpatialInertia::zero(),
                });
                Frame { name: robot.links[link].name.clone(), body: 0, body_from_frame: Se3::identity() }
            }
            Some(j) => {
                let joint = &robot.joints[j];
                let parent_frame = &frames[frame_of_link[link_index[joint.parent.link.as_str()]]
                    .ok_or_else(|| invalid(format!("internal: parent of '{}' not visited", joint.name)))?];
                let (xyz, rpy) = (joint.origin.xyz.0, joint.origin.rpy.0);
                if !finite(&xyz) || !finite(&rpy) {
                    return Err(invalid(format!("joint '{}' has a non-finite origin", joint.name)));
                }
                let body_from_joint = parent_frame.body_from_frame * Se3::from_xyz_rpy(xyz, rpy);
                if !body_from_joint.translation.iter().all(|x| x.is_finite()) {
                    return Err(invalid(format!(
                        "joint '{}': its origin, composed with the fixed joints above it, overflows",
                        joint.name
                    )));
                }
                match joint.joint_type {
                    JointType::Fixed => Frame {
                        name: robot.links[link].name.clone(),
                        body: parent_frame.body,
                        body_from_frame: body_from_joint,
                    },
                    JointType::Revolute | JointType::Continuous | JointType::Prismatic => {
                        let axis = Vector3::from(joint.axis.xyz.0);
                        let norm = axis.norm();
                        if !norm.is_finite() || norm < 1e-12 {
                            return Err(invalid(format!("joint '{}' has a zero or non-finite axis", joint.name)));
                        }
                        let axis = axis / norm;
                        let prismatic = joint.joint_type == JointType::Prismatic;
                        let screw = if prismatic { stack(&Vector3::zeros(), &axis) } else { stack(&axis, &Vector3::zeros()) };
                        let body = bodies.len();
                        let coordinate = match &joint.mimic {
                            Some(mimic) => {
                                mimics.push((body, mimic));
                                JointCoordinate::Root // resolved below, once every joint has its index
                            }
                            None => {
                                let (lower, upper) = limits(joint)?;
                                joints.push(Joint { name: joint.name.clone(), body, lower, upper });
                                JointCoordinate::Active(joints.len() - 1)
                            }
                        };
                        bodies.push(Body {
                            name: robot.links[link].name.clone(),
                            parent: Some(parent_frame.body),
                            joint_name: joint.name.clone(),
                            parent_from_joint: body_from_joint,
                            screw,
                            coordinate,
                            prismatic,
                            inertia: SpatialInertia::zero(),
                        });
                        Frame { name: robot.links[link].name.clone(), body, body_from_frame: Se3::identity() }
                    }
                    ref other => {
                        return Err(invalid(format!(
                            "joint '{}' has type {other:?}; only revolute, continuous, prismatic and fixed are supported",
                            joint.name
                        )))
                    }
                }
            }
        };
        let inertia = link_inertia(&robot.links[link])?;
        bodies[frame.body].inertia += inertia.transformed(&frame.body_from_frame);
        let total = &bodies[frame.body].inertia;
        if !(total.mass.is_finite() && finite(total.first_moment.as_slice()) && finite(total.rotational.as_slice())) {
            return Err(RmpError::NonPhysicalInertia(format!(
                "link '{}': its inertia, added to the body of '{}', overflows",
                robot.links[link].name, bodies[frame.body].name
            )));
        }
        frame_of_link[link] = Some(frames.len());
        frames.push(frame);
        stack_.extend(children[link].iter().rev().map(|&j| link_index[robot.joints[j].child.link.as_str()]));
    }

    if let Some(l) = frame_of_link.iter().position(Option::is_none) {
        return Err(invalid(format!(
            "link '{}' is not connected to the root '{}' (the joints form a cycle)",
            robot.links[l].name, robot.links[root].name
        )));
    }

    for (body, mimic) in mimics {
        let leader = joints.iter().position(|j| j.name == mimic.joint).ok_or_else(|| {
            invalid(format!(
                "joint '{}' mimics '{}', which is not a movable, non-mimic joint",
                bodies[body].joint_name, mimic.joint
            ))
        })?;
        let (multiplier, offset) = (mimic.multiplier.unwrap_or(1.0), mimic.offset.unwrap_or(0.0));
        if !multiplier.is_finite() || !offset.is_finite() {
            return Err(invalid(format!("mimic joint '{}' has a non-finite multiplier or offset", bodies[body].joint_name)));
        }
        bodies[body].coordinate = JointCoordinate::Mimic { leader, multiplier, offset };
    }

    let model = Model::assemble(robot.name, base_kind, bodies, joints, frames);
    if !model.total_mass().is_finite() {
        return Err(RmpError::NonPhysicalInertia(format!("the total mass ({}) overflows", model.total_mass())));
    }
    Ok(model)
}

/// Joint limits; continuous joints and missing or empty ranges are unlimited.
///
/// # Errors
/// [`RmpError::InvalidModel`] for a NaN limit, a lower limit of `+inf` or an
/// upper limit of `-inf` (infinite limits the other way round mean unlimited).
fn limits(joint: &urdf_rs::Joint) -> Result<(f64, f64)> {
    let (lo, hi) = (joint.limit.lower, joint.limit.upper);
    for (what, value, bad) in [("lower", lo, f64::INFINITY), ("upper", hi, f64::NEG_INFINITY)] {
        if value.is_nan() || value == bad {
            return Err(invalid(format!("joint '{}': its {what} limit is {value}", joint.name)));
        }
    }
    Ok(if joint.joint_type == JointType::Continuous || !(lo < hi) {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (lo, hi)
    })
}

/// The link's `<inertial>` as a spatial inertia about and along the link frame.
fn link_inertia(link: &urdf_rs::Link) -> Result<SpatialInertia> {
    let inertial = &link.inertial;
    let i = &inertial.inertia;
    let (xyz, rpy) = (inertial.origin.xyz.0, inertial.origin.rpy.0);
    let inertia = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    let frame = Se3::from_xyz_rpy(xyz, rpy);
    let at_com = SpatialInertia::from_com_checked(inertial.mass.value, Vector3::zeros(), inertia)
        .and_then(|s| {
            if finite(&xyz) && finite(&rpy) {
                Ok(s)
            } else {
                Err(RmpError::NonPhysicalInertia("inertial origin must be finite".into()))
            }
        })
        .map_err(|e| match e {
            RmpError::NonPhysicalInertia(msg) => RmpError::NonPhysicalInertia(format!("link '{}': {msg}", link.name)),
            other => other,
        })?;
    Ok(at_com.transformed(&frame))
}
