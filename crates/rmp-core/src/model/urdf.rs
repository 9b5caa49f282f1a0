//! Building a [`Model`] from URDF (parsed by `urdf-rs`).
//!
//! Fixed joints are merged: a link welded to its parent belongs to the parent's
//! body (its inertia is added there) and stays addressable as a [`Frame`].
//!
//! What is loaded is what urdfdom (the ROS reference parser, which Pinocchio
//! uses) loads for kinematics and inertia: [`kinematic_subset`] first reduces
//! the document to the elements rmp reads, so that urdf-rs never sees those it
//! is stricter about than urdfdom.

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};
use urdf_rs::JointType;

use super::{Body, Frame, Joint, JointCoordinate, LoadOptions, LoadWarning, MimicJoint, Model};
use crate::spatial::{check_finite_mass, rotational_inertia_violation, stack, Se3, SpatialInertia};
use crate::{Result, RmpError};

fn invalid(msg: String) -> RmpError {
    RmpError::InvalidModel(msg)
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|x| x.is_finite())
}

/// The children rmp reads, per element: `(element, [(child, attributes kept)])`.
/// urdfdom reads the first child of each of these names (`FirstChildElement`)
/// and so does this; every other child is dropped.
const READ: &[(&str, Children)] = &[
    ("link", &[("inertial", &[])]),
    (
        "inertial",
        &[
            ("origin", ORIGIN),
            ("mass", &["value"]),
            ("inertia", &["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]),
        ],
    ),
    (
        "joint",
        &[
            ("origin", ORIGIN),
            ("parent", &["link"]),
            ("child", &["link"]),
            ("axis", &["xyz"]),
            ("limit", &["lower", "upper", "effort", "velocity"]),
            ("mimic", &["joint", "multiplier", "offset"]),
        ],
    ),
];
const ORIGIN: &[&str] = &["xyz", "rpy", "quat_xyzw"];
/// Child elements read, each with the attributes read.
type Children = &'static [(&'static str, &'static [&'static str])];

/// Reduces a URDF document to what rmp reads (links, their first
/// `<inertial>`; joints, their first origin, parent, child, axis, limit and
/// mimic) and repairs what urdfdom defaults but urdf-rs refuses, so that
/// urdf-rs accepts what urdfdom accepts:
///
/// - `<visual>`, `<collision>` and `<material>` (at the top or inside a
///   visual) are dropped. urdf-rs requires `filename` on `<texture>`, a
///   geometry in every visual and collision, and one it knows; urdfdom ignores
///   a texture without a filename, and a link whose visual or collision fails
///   to parse is still loaded (`parseURDF` ignores `parseLink`'s result).
/// - Joint `<dynamics>`, `<calibration>`, `<safety_controller>` and every
///   `<limit>` attribute but `lower`/`upper`/`effort`/`velocity` are dropped
///   (rmp uses none of them); a `velocity` that is missing or not a number
///   becomes 0, unknown (urdf-rs requires it).
/// - A revolute or prismatic joint without `<limit>` gets
///   `lower="-inf" upper="inf"`: unlimited (urdfdom refuses the joint; urdf-rs
///   would read it as locked at 0). A `<limit>` element without
///   `lower`/`upper` keeps urdfdom's default of 0 (URDF 1.2: unlimited).
/// - `<axis>` without `xyz` is the zero axis, as urdfdom reads it (urdf-rs
///   refuses it), which the builder then refuses by name.
/// - An incomplete `<inertial>` is read as urdfdom reads it, with a warning
///   ([`repair_inertial`]).
/// - Namespace prefixes nobody declared are bound first ([`bind_prefixes`]);
///   prefixed elements and attributes are not read.
///
/// # Errors
/// [`RmpError::UrdfParse`]: the XML parser's message, as urdf-rs reports it
/// (the same parser, RustyXML, is used); a root element other than
/// `<robot>`; (strict) an incomplete `<inertial>`.
fn kinematic_subset(xml: &str, strict: bool, warnings: &mut Vec<LoadWarning>) -> Result<String> {
    let bound = bind_prefixes(xml);
    let mut robot: xml::Element = bound
        .parse()
        .map_err(|e: xml::BuilderError| RmpError::UrdfParse(e.to_string()))?;
    if robot.name != "robot" {
        // urdfdom: "Could not find the 'robot' element in the xml file".
        return Err(RmpError::UrdfParse(format!(
            "the document's root element is <{}>, not <robot>: it is not a URDF",
            robot.name
        )));
    }
    let mut kept = Vec::new();
    for child in std::mem::take(&mut robot.children) {
        let xml::Xml::ElementNode(mut e) = child else {
            continue;
        };
        if (e.name == "link" || e.name == "joint") && e.ns == robot.ns {
            e.attributes.retain(|(_, ns), _| ns.is_none());
            let mut e = reduce(e);
            if e.name == "link"
                && let Some(message) = repair_inertial(&mut e)
            {
                let link = e.get_attribute("name", None).unwrap_or_default().to_string();
                let warning = LoadWarning { link, message };
                if strict {
                    return Err(RmpError::UrdfParse(format!("{warning} (strict)")));
                }
                warnings.push(warning);
            }
            kept.push(xml::Xml::ElementNode(e));
        }
    }
    robot.children = kept;
    Ok(robot.to_string())
}

/// The text with a declaration `xmlns:p="urn:rmp:unbound:p"` added to the root
/// element for every namespace prefix `p` used in a tag or attribute name but
/// not declared there. urdfdom's XML parser (tinyxml2) ignores namespaces, so
/// URDFs with undeclared prefixes (`<gazebo:plugin>`, `xacro:` attributes left
/// by hand edits) load there; RustyXML, beneath urdf-rs, refuses them. An
/// element so bound is then not one rmp reads.
fn bind_prefixes(xml: &str) -> std::borrow::Cow<'_, str> {
    let b = xml.as_bytes();
    let skip_to = |from: usize, pat: &[u8]| -> usize {
        b.get(from..)
            .and_then(|rest| rest.windows(pat.len()).position(|w| w == pat))
            .map_or(b.len(), |k| from + k + pat.len())
    };
    let name_end = |from: usize| {
        from + b[from..]
            .iter()
            .position(|&c| c.is_ascii_whitespace() || matches!(c, b'/' | b'>' | b'='))
            .unwrap_or(b.len() - from)
    };
    fn prefix(name: &[u8]) -> Option<&[u8]> {
        name.iter().position(|&c| c == b':').map(|k| &name[..k])
    }
    let (mut used, mut declared): (Vec<&[u8]>, Vec<&[u8]>) = (Vec::new(), Vec::new());
    let mut root_name_end = None;
    let mut i = 0;
    while let Some(k) = b[i..].iter().position(|&c| c == b'<') {
        let s = i + k;
        let rest = &b[s..];
        i = if rest.starts_with(b"<!--") {
            skip_to(s + 4, b"-->")
        } else if rest.starts_with(b"<![CDATA[") {
            skip_to(s + 9, b"]]>")
        } else if rest.starts_with(b"<?") {
            skip_to(s + 2, b"?>")
        } else if rest.starts_with(b"<!") || rest.starts_with(b"</") {
            // A DOCTYPE (entity declarations are refused before this) or an end tag.
            skip_to(s + 2, b">")
        } else {
            let end = name_end(s + 1);
            used.extend(prefix(&b[s + 1..end]));
            let is_root = root_name_end.is_none();
            root_name_end.get_or_insert(end);
            // Attributes: name = "value" (or 'value'), up to the tag's end.
            let mut j = end;
            while j < b.len() && !matches!(b[j], b'>') {
                if b[j].is_ascii_whitespace() || b[j] == b'/' {
                    j += 1;
                    continue;
                }
                let attr_end = name_end(j).max(j + 1);
                let name = &b[j..attr_end.min(b.len())];
                match name.strip_prefix(b"xmlns:") {
                    Some(p) if is_root => declared.push(p),
                    Some(_) => {}
                    None => used.extend(prefix(name)),
                }
                j = attr_end;
                while j < b.len() && (b[j].is_ascii_whitespace() || b[j] == b'=') {
                    j += 1;
                }
                if let Some(&q) = b.get(j).filter(|&&c| c == b'"' || c == b'\'') {
                    j = b[j + 1..].iter().position(|&c| c == q).map_or(b.len(), |k| j + 2 + k);
                }
            }
            j + 1
        };
        if i >= b.len() {
            break;
        }
    }
    let mut missing: Vec<&[u8]> = used
        .into_iter()
        .filter(|p| !matches!(*p, b"xml" | b"xmlns") && !declared.contains(p))
        .collect();
    missing.sort_unstable();
    missing.dedup();
    match (root_name_end, missing.is_empty()) {
        (Some(at), false) => {
            let mut out = String::with_capacity(xml.len() + 40 * missing.len());
            out.push_str(&xml[..at]);
            for p in missing {
                let p = String::from_utf8_lossy(p);
                out.push_str(&format!(" xmlns:{p}=\"urn:rmp:unbound:{p}\""));
            }
            out.push_str(&xml[at..]);
            std::borrow::Cow::Owned(out)
        }
        _ => std::borrow::Cow::Borrowed(xml),
    }
}

/// Whether a link has no `<inertial>` or a zero one.
fn massless(link: &urdf_rs::Link) -> bool {
    let i = &link.inertial.inertia;
    link.inertial.mass.value == 0.0 && [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz].iter().all(|&x| x == 0.0)
}

/// An incomplete `<inertial>` read as urdfdom reads it (it parses origin, mass,
/// inertia in turn and stops at the first missing or non-numeric value, and
/// `parseURDF` keeps the link): no usable `<mass value>` makes the link
/// massless; a usable mass with no complete `<inertia>` is a point mass at the
/// inertial origin. Returns the warning, or `None` for a complete one.
fn repair_inertial(link: &mut xml::Element) -> Option<String> {
    let number = |e: &xml::Element, attribute: &str| {
        e.get_attribute(attribute, None)
            .and_then(|v| v.trim().parse::<f64>().ok())
    };
    let at = link
        .children
        .iter()
        .position(|c| matches!(c, xml::Xml::ElementNode(e) if e.name == "inertial"))?;
    let xml::Xml::ElementNode(inertial) = &mut link.children[at] else {
        return None;
    };
    let mass = inertial.get_child("mass", None).and_then(|m| number(m, "value"));
    let Some(mass) = mass else {
        link.children.remove(at);
        return Some(
            "its <inertial> has no <mass> with a numeric value; the link is massless, as urdfdom reads it".into(),
        );
    };
    const MOMENTS: [&str; 6] = ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"];
    let missing = match inertial.get_child("inertia", None) {
        None => Some("no <inertia>".to_string()),
        Some(i) => MOMENTS
            .iter()
            .find(|a| number(i, a).is_none())
            .map(|a| format!("no numeric '{a}' in its <inertia>")),
    }?;
    inertial
        .children
        .retain(|c| !matches!(c, xml::Xml::ElementNode(e) if e.name == "inertia"));
    let zeros = MOMENTS.iter().map(|a| (a.to_string(), None, "0".to_string()));
    inertial
        .children
        .push(xml::Xml::ElementNode(xml::Element::new("inertia".into(), None, zeros)));
    Some(format!(
        "its <inertial> has {missing}; loaded as a point mass of {mass} kg at the inertial origin, as urdfdom reads it"
    ))
}

/// [`kinematic_subset`] for one `<link>`, `<inertial>` or `<joint>`.
fn reduce(mut element: xml::Element) -> xml::Element {
    let read = READ
        .iter()
        .find(|(name, _)| *name == element.name)
        .map_or(&[][..], |(_, read)| *read);
    let mut kept: Vec<xml::Xml> = Vec::new();
    for child in std::mem::take(&mut element.children) {
        let xml::Xml::ElementNode(mut c) = child else {
            continue;
        };
        let Some((_, attributes)) = read
            .iter()
            .find(|(name, _)| *name == c.name)
            .filter(|_| c.ns == element.ns)
        else {
            continue;
        };
        if kept
            .iter()
            .any(|k| matches!(k, xml::Xml::ElementNode(k) if k.name == c.name))
        {
            continue; // not the first of its name
        }
        c.attributes
            .retain(|(name, ns), _| ns.is_none() && attributes.contains(&name.as_str()));
        if c.name == "limit" {
            // urdf-rs requires `velocity`: the file's number, else 0 (unknown).
            let velocity = c
                .get_attribute("velocity", None)
                .map(str::trim)
                .filter(|v| v.parse::<f64>().is_ok())
                .unwrap_or("0")
                .to_string();
            c.set_attribute("velocity".into(), None, velocity);
        }
        if c.name == "axis" && c.get_attribute("xyz", None).is_none() {
            c.set_attribute("xyz".into(), None, "0 0 0".into());
        }
        let c = if c.name == "inertial" {
            reduce(c)
        } else {
            c.children.clear();
            c
        };
        kept.push(xml::Xml::ElementNode(c));
    }
    if element.name == "joint" {
        let bounded = matches!(element.get_attribute("type", None), Some("revolute" | "prismatic"));
        if bounded
            && !kept
                .iter()
                .any(|k| matches!(k, xml::Xml::ElementNode(k) if k.name == "limit"))
        {
            let limit = [("lower", "-inf"), ("upper", "inf"), ("velocity", "0")];
            kept.push(xml::Xml::ElementNode(xml::Element::new(
                "limit".into(),
                None,
                limit.iter().map(|(k, v)| (k.to_string(), None, v.to_string())),
            )));
        }
    }
    element.children = kept;
    element
}

/// Parses URDF text and builds the model.
pub(super) fn build(xml: &str, options: &LoadOptions) -> Result<Model> {
    super::xml::prescan(xml, "URDF", RmpError::UrdfParse)?;
    let mut warnings: Vec<LoadWarning> = Vec::new();
    let subset = kinematic_subset(xml, options.strict, &mut warnings)?;
    let robot = urdf_rs::read_from_string(&subset).map_err(|e| RmpError::UrdfParse(e.to_string()))?;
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
                invalid(format!(
                    "joint '{}' names a {role} link '{name}' that does not exist",
                    joint.name
                ))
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
    let mut root = match roots.as_slice() {
        [root] => *root,
        [] => return Err(invalid("the joints form a cycle: every link has a parent".into())),
        many => {
            let names: Vec<&str> = many.iter().map(|&l| robot.links[l].name.as_str()).collect();
            return Err(invalid(format!(
                "the URDF has several root links: {}",
                names.join(", ")
            )));
        }
    };
    // `world --floating--> base`: a massless root whose one joint is floating
    // only says that the base is free, which the base pose T0 already is
    // (Pinocchio nests a free-flyer there). The child is the base; the root is
    // the world, not a frame of the robot.
    let world = match children[root].as_slice() {
        [j] if robot.joints[*j].joint_type == JointType::Floating && massless(&robot.links[root]) => {
            let base = link_index[robot.joints[*j].child.link.as_str()];
            parent_joint[base] = None;
            Some(std::mem::replace(&mut root, base))
        }
        _ => None,
    };

    // Depth-first pre-order with an explicit stack (no recursion: deep chains are fine).
    let mut bodies: Vec<Body> = Vec::new();
    let mut frames: Vec<Frame> = Vec::new();
    let mut joints: Vec<Joint> = Vec::new();
    let leaders = resolve_mimics(&robot, &joint_names)?;
    let mut mimics: Vec<Follower> = Vec::new();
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
                Frame {
                    name: robot.links[link].name.clone(),
                    body: 0,
                    body_from_frame: Se3::identity(),
                }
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
                        let range = limits(joint, &robot.links[link].name, options.strict, &mut warnings)?;
                        let coordinate = match &leaders[j] {
                            Some(Ok(leader)) => {
                                mimics.push(Follower { body, leader: *leader, range });
                                JointCoordinate::Root // resolved below, once every joint has its index
                            }
                            unresolved => {
                                if let Some(Err(reason)) = unresolved {
                                    let message = format!("{reason}; it is loaded as an independent joint of q");
                                    if options.strict {
                                        return Err(invalid(format!("{message} (strict)")));
                                    }
                                    warnings.push(LoadWarning { link: robot.links[link].name.clone(), message });
                                }
                                let (lower, upper) = range;
                                let positive = |v: f64| if v.is_finite() && v > 0.0 { v } else { f64::INFINITY };
                                joints.push(Joint {
                                    name: joint.name.clone(),
                                    body,
                                    lower,
                                    upper,
                                    effort: positive(joint.limit.effort),
                                    velocity: positive(joint.limit.velocity),
                                });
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
                    JointType::Planar => {
                        let body = planar_chain(joint, &robot.links[link].name, parent_frame.body, body_from_joint, &mut bodies, &mut joints)?;
                        Frame { name: robot.links[link].name.clone(), body, body_from_frame: Se3::identity() }
                    }
                    ref other => {
                        return Err(invalid(format!(
                            "joint '{}' has type {other:?}; only revolute, continuous, prismatic, planar and fixed are supported (and floating as the one joint of a massless root link)",
                            joint.name
                        )))
                    }
                }
            }
        };
        let inertia = link_inertia(&robot.links[link], options.strict, &mut warnings)?;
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
        stack_.extend(
            children[link]
                .iter()
                .rev()
                .map(|&j| link_index[robot.joints[j].child.link.as_str()]),
        );
    }

    if let Some(l) = (0..robot.links.len()).find(|&l| frame_of_link[l].is_none() && Some(l) != world) {
        return Err(invalid(format!(
            "link '{}' is not connected to the root '{}' (the joints form a cycle)",
            robot.links[l].name, robot.links[root].name
        )));
    }

    let mut mimic_joints = Vec::with_capacity(mimics.len());
    for Follower {
        body,
        leader: (leader, multiplier, offset),
        range: (lower, upper),
    } in mimics
    {
        let leader_name = &robot.joints[leader].name;
        let leader = joints.iter().position(|j| &j.name == leader_name).ok_or_else(|| {
            invalid(format!(
                "internal: mimic leader '{leader_name}' of '{}' not in q",
                bodies[body].joint_name
            ))
        })?;
        bodies[body].coordinate = JointCoordinate::Mimic {
            leader,
            multiplier,
            offset,
        };
        let name = bodies[body].joint_name.clone();
        mimic_joints.push(MimicJoint {
            name,
            body,
            leader,
            multiplier,
            offset,
            lower,
            upper,
        });
    }

    let mut model = Model::assemble(robot.name, options.base_kind, bodies, joints, frames);
    if !model.total_mass().is_finite() {
        return Err(RmpError::NonPhysicalInertia(format!(
            "the total mass ({}) overflows",
            model.total_mass()
        )));
    }
    for w in warnings {
        model.push_warning(w);
    }
    let before = model.warnings().len();
    model.set_mimic_joints(mimic_joints);
    if options.strict
        && let Some(w) = model.warnings().get(before)
    {
        return Err(invalid(format!("{w} (strict)")));
    }
    Ok(model)
}

/// A mimic joint met in the traversal: its body, `(URDF leader joint,
/// multiplier, offset)` and its own limits.
struct Follower {
    body: usize,
    leader: (usize, f64, f64),
    range: (f64, f64),
}

/// A mimic joint's leader and factors `(URDF joint index, multiplier,
/// offset)`, or why it has none.
type Leader = std::result::Result<(usize, f64, f64), String>;

/// Per URDF joint, its mimic relation resolved to a movable joint that mimics
/// none: `Some(Ok((leader, m, o)))` with `value = m q[leader] + o`, chains
/// `a` mimics `b` mimics `c` composed (`m_a m_b`, `m_a o_b + o_a`);
/// `Some(Err(why))` when the chain ends at no such joint (a missing or fixed
/// joint, a cycle), which urdfdom accepts (it does not check mimic targets);
/// `None` for a joint that mimics nothing.
///
/// # Errors
/// [`RmpError::InvalidModel`] for a non-finite multiplier or offset.
/// A planar joint as three 1-dof joints: slides along `u` and `w`, then a
/// rotation about the axis `a`, `(u, w, a)` being the joint frame turned by
/// the smallest rotation taking `e_z` to `a` (for `a = e_z`, the joint
/// frame's own x and y). They are the coordinates `<joint>_x`, `<joint>_y`,
/// `<joint>_yaw` of `q`, unlimited (urdfdom reads no planar limits), moving
/// the massless bodies `<link>/<joint>_x`, `<link>/<joint>_y` and then
/// `link`: the child frame is `H Trans(x u + y w) Rot(a, yaw)`, Pinocchio's
/// `JointModelPlanar` for `a = e_z` (Pinocchio ignores the axis and always
/// uses the joint frame's xy plane). Returns the index of `link`'s body.
fn planar_chain(
    joint: &urdf_rs::Joint,
    link: &str,
    parent: usize,
    parent_from_joint: Se3,
    bodies: &mut Vec<Body>,
    joints: &mut Vec<Joint>,
) -> Result<usize> {
    let axis = Vector3::from(joint.axis.xyz.0);
    let norm = axis.norm();
    if !norm.is_finite() || norm < 1e-12 {
        return Err(invalid(format!("joint '{}' has a zero or non-finite axis", joint.name)));
    }
    let a = axis / norm;
    let turn = nalgebra::Rotation3::rotation_between(&Vector3::z(), &a)
        .unwrap_or_else(|| nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
    let (u, w) = (turn * Vector3::x(), turn * Vector3::y());
    let steps = [
        ("x", stack(&Vector3::zeros(), &u), true),
        ("y", stack(&Vector3::zeros(), &w), true),
        ("yaw", stack(&a, &Vector3::zeros()), false),
    ];
    let mut parent = parent;
    for (k, (suffix, screw, prismatic)) in steps.into_iter().enumerate() {
        let body = bodies.len();
        let name = format!("{}_{suffix}", joint.name);
        joints.push(Joint {
            name: name.clone(),
            body,
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: f64::INFINITY,
            velocity: f64::INFINITY,
        });
        bodies.push(Body {
            name: if k == 2 {
                link.to_string()
            } else {
                format!("{link}/{name}")
            },
            parent: Some(parent),
            joint_name: name,
            parent_from_joint: if k == 0 { parent_from_joint } else { Se3::identity() },
            screw,
            coordinate: JointCoordinate::Active(joints.len() - 1),
            prismatic,
            inertia: SpatialInertia::zero(),
        });
        parent = body;
    }
    Ok(parent)
}

fn resolve_mimics(robot: &urdf_rs::Robot, index: &HashMap<&str, usize>) -> Result<Vec<Option<Leader>>> {
    let movable = |j: &urdf_rs::Joint| {
        matches!(
            j.joint_type,
            JointType::Revolute | JointType::Continuous | JointType::Prismatic
        )
    };
    let factors = |j: &urdf_rs::Joint, mimic: &urdf_rs::Mimic| {
        let (m, o) = (mimic.multiplier.unwrap_or(1.0), mimic.offset.unwrap_or(0.0));
        if m.is_finite() && o.is_finite() {
            Ok((m, o))
        } else {
            Err(invalid(format!(
                "mimic joint '{}' has a non-finite multiplier or offset",
                j.name
            )))
        }
    };
    let mut out = Vec::with_capacity(robot.joints.len());
    for joint in &robot.joints {
        let Some(mimic) = joint.mimic.as_ref().filter(|_| movable(joint)) else {
            out.push(None);
            continue;
        };
        let (mut multiplier, mut offset) = factors(joint, mimic)?;
        let mut target = mimic.joint.as_str();
        let mut resolved = Err(String::new());
        for _ in 0..robot.joints.len() {
            let Some(&k) = index.get(target).filter(|&&k| movable(&robot.joints[k])) else {
                let what = if index.contains_key(target) {
                    "is not a movable joint"
                } else {
                    "does not exist"
                };
                resolved = Err(format!("joint '{}' mimics '{target}', which {what}", joint.name));
                break;
            };
            match &robot.joints[k].mimic {
                None => {
                    resolved = Ok((k, multiplier, offset));
                    break;
                }
                Some(next) => {
                    let (m, o) = factors(&robot.joints[k], next)?;
                    (multiplier, offset) = (multiplier * m, multiplier * o + offset);
                    target = next.joint.as_str();
                }
            }
        }
        if let Err(reason) = &mut resolved
            && reason.is_empty()
        {
            *reason = format!("joint '{}': its chain of mimic joints is a cycle", joint.name);
        }
        if let Ok((_, m, o)) = resolved
            && (!m.is_finite() || !o.is_finite())
        {
            return Err(invalid(format!(
                "mimic joint '{}': its chain of multipliers and offsets overflows",
                joint.name
            )));
        }
        out.push(Some(resolved));
    }
    Ok(out)
}

/// Joint limits `(lower, upper)` as URDF means them: continuous joints are
/// unlimited; `lower == upper` locks the joint; an infinite bound is an
/// unlimited side (URDF 1.2; also a revolute or prismatic joint without
/// `<limit>`, see [`kinematic_subset`]); `lower > upper`, an empty range, is
/// unlimited with a warning (strict: an error).
///
/// # Errors
/// [`RmpError::InvalidModel`] for a NaN limit, a lower limit of `+inf` or an
/// upper limit of `-inf`, and (strict) `lower > upper`.
fn limits(joint: &urdf_rs::Joint, child: &str, strict: bool, warnings: &mut Vec<LoadWarning>) -> Result<(f64, f64)> {
    let (lo, hi) = (joint.limit.lower, joint.limit.upper);
    for (what, value, bad) in [("lower", lo, f64::INFINITY), ("upper", hi, f64::NEG_INFINITY)] {
        if value.is_nan() || value == bad {
            return Err(invalid(format!("joint '{}': its {what} limit is {value}", joint.name)));
        }
    }
    if joint.joint_type == JointType::Continuous {
        return Ok((f64::NEG_INFINITY, f64::INFINITY));
    }
    if lo > hi {
        let message = format!(
            "joint '{}': its lower limit {lo} is above its upper limit {hi}; the joint is treated as unlimited",
            joint.name
        );
        if strict {
            return Err(invalid(format!("{message} (strict)")));
        }
        warnings.push(LoadWarning {
            link: child.to_string(),
            message,
        });
        return Ok((f64::NEG_INFINITY, f64::INFINITY));
    }
    Ok((lo, hi))
}

/// The link's `<inertial>` as a spatial inertia about and along the link frame,
/// used as given: one that is not physical (not positive semi-definite, or
/// violating the triangle inequality) adds a warning, or is an error when
/// `strict`.
///
/// # Errors
/// [`RmpError::NonPhysicalInertia`] naming the link for non-finite numbers, a
/// negative mass, and (strict) a non-physical rotational inertia.
fn link_inertia(link: &urdf_rs::Link, strict: bool, warnings: &mut Vec<LoadWarning>) -> Result<SpatialInertia> {
    let inertial = &link.inertial;
    let i = &inertial.inertia;
    let (xyz, rpy) = (inertial.origin.xyz.0, inertial.origin.rpy.0);
    let inertia = Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    let named = |msg: String| RmpError::NonPhysicalInertia(format!("link '{}': {msg}", link.name));
    let mass = inertial.mass.value;
    check_finite_mass(mass, &Vector3::zeros(), &inertia).map_err(|e| match e {
        RmpError::NonPhysicalInertia(msg) => named(msg),
        other => other,
    })?;
    if !finite(&xyz) || !finite(&rpy) {
        return Err(named("inertial origin must be finite".into()));
    }
    if let Some(message) = rotational_inertia_violation(&inertia) {
        if strict {
            return Err(named(message));
        }
        warnings.push(LoadWarning {
            link: link.name.clone(),
            message,
        });
    }
    Ok(SpatialInertia::from_com(mass, Vector3::zeros(), inertia).transformed(&Se3::from_xyz_rpy(xyz, rpy)))
}
