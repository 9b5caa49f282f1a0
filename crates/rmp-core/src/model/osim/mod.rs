//! OpenSim models (`.osim`, OpenSim 4.x documents: `<OpenSimDocument
//! Version="40000">` and later).
//!
//! What is read:
//! - `<Ground>`: rmp's base link (body 0), fixed at the world origin: the
//!   world frame is OpenSim's ground frame (Y up; gravity from `<gravity>`,
//!   [`Model::gravity`]).
//! - `<BodySet>` bodies: `mass`, `mass_center`, `inertia` (`Ixx Iyy Izz Ixy
//!   Ixz Iyz` about the mass center, body axes). Each is a [`Frame`] named after it.
//! - `<JointSet>`: `CustomJoint` (its `SpatialTransform`), `PinJoint`
//!   (rotation about z), `SliderJoint` (translation along x), `WeldJoint`,
//!   `UniversalJoint` (x then y), `GimbalJoint` and `BallJoint` (x, y, z:
//!   a `BallJoint`'s coordinates are body-fixed X-Y-Z Euler angles, so it is
//!   a chain of three 1-dof bodies whose `q` is what motion tables hold and
//!   whose `qdot` is their rates, not OpenSim's generalized speeds, which for
//!   a ball are the angular velocity), `PlanarJoint`
//!   (rotation about z, translations along x, y) and `FreeJoint` (rotations
//!   about x, y, z, translations along x, y, z), their parent and child frames
//!   (`PhysicalOffsetFrame`s, chained, or bodies). Each is a `SpatialTransform`
//!   as Simbody's `MobilizedBody::FunctionBased` evaluates it: `X_PC =
//!   (R, p)` with `R = R(a1, f1) R(a2, f2) R(a3, f3)` (body-fixed rotations
//!   about the normalized rotation axes) and `p = f4 a4 + f5 a5 + f6 a6` in
//!   the parent frame: translations first, then rotations. Each moving axis
//!   becomes one 1-dof rmp body (massless but the last, which carries the
//!   child body's inertia); fixed axes fold into the next body's `H_i`.
//! - `<Coordinate>`s: a coordinate of `q` (in tree order, coordinates in
//!   joint order; the root joint's `pelvis_tx`, ... included: the base is
//!   fixed) unless `locked` (it stays at its `default_value`) or the dependent
//!   coordinate of an enforced `CoordinateCouplerConstraint` (it follows its
//!   independent coordinate: `scale_factor f(q)`). `clamped` ranges become
//!   joint limits. An axis driven by a coordinate through `slope 1` is a joint
//!   of `q`, through another linear function a mimic joint, through anything
//!   else a [`CoupledJoint`].
//!
//! Read past: forces (muscles), wrap objects, markers, contact geometry,
//! controllers, probes, geometry. Refused with a clear error: OpenSim 3.x
//! documents, `EllipsoidJoint` and other joint types, reversed
//! joints, transform axes of several coordinates, other constraints' effects
//! (read past: `PointOnLineConstraint` and the like do not change the tree,
//! so they are ignored, and said so in [`Model::warnings`]).

pub mod functions;

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};
use roxmltree::{Document, Node};

use self::functions::{Function, SimmSpline};
use super::coupling::CoupledJoint;
use super::{BaseKind, Body, Frame, Joint, JointCoordinate, LoadWarning, MimicJoint, Model};
use crate::spatial::{Se3, SpatialInertia, Twist};
use crate::{Result, RmpError};

/// The oldest document version read: OpenSim 4.0's.
pub const MIN_OSIM_VERSION: u32 = 40000;

fn parse_err(msg: String) -> RmpError {
    RmpError::OsimParse(msg)
}

/// Builds a model from `.osim` text; `shown` names it in messages.
pub(super) fn build(xml: &str, shown: &str) -> Result<Model> {
    super::xml::prescan(xml, "OpenSim", |m| parse_err(format!("{shown}: {m}")))?;
    let renamed;
    let xml = if xml.contains("::") {
        renamed = without_scoped_tag_names(xml);
        &renamed
    } else {
        xml
    };
    let doc = Document::parse(xml).map_err(|e| parse_err(format!("{shown}: {e}")))?;
    let reader = Reader { doc: &doc, shown };
    reader.run()
}

/// OpenSim writes C++-scoped element names (`<HuntCrossleyForce::ContactParametersSet>`),
/// which are not XML names (a name has at most one colon); rmp never reads
/// them, so each `::` in a tag name becomes `__` (lines and columns unchanged).
fn without_scoped_tag_names(xml: &str) -> String {
    let b = xml.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        out.push(b[i]);
        if b[i] == b'<' {
            let mut j = i + 1;
            if b.get(j) == Some(&b'/') {
                out.push(b'/');
                j += 1;
            }
            while j < b.len()
                && (b[j].is_ascii_alphanumeric() || b[j] == b'_' || b[j] == b':' || b[j] == b'.' || b[j] == b'-')
            {
                if b[j] == b':' && b.get(j + 1) == Some(&b':') {
                    out.extend_from_slice(b"__");
                    j += 2;
                } else {
                    out.push(b[j]);
                    j += 1;
                }
            }
            i = j;
            continue;
        }
        i += 1;
    }
    // Only ASCII bytes were replaced by ASCII bytes: still UTF-8.
    String::from_utf8(out).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
}

/// The element children of `node` named `tag`.
fn children<'a, 'i>(node: Node<'a, 'i>, tag: &'a str) -> impl Iterator<Item = Node<'a, 'i>> + 'a {
    node.children()
        .filter(move |n| n.is_element() && n.tag_name().name() == tag)
}

fn child<'a, 'i>(node: Node<'a, 'i>, tag: &'a str) -> Option<Node<'a, 'i>> {
    children(node, tag).next()
}

fn text<'a>(node: Node<'a, '_>) -> &'a str {
    node.text().unwrap_or("").trim()
}

/// The last component of a frame path (`/bodyset/femur_r`, `femur_r_offset`, `../ground`).
fn path_name(path: &str) -> &str {
    path.trim().trim_end_matches('/').rsplit('/').next().unwrap_or("")
}

/// `R_x(a) R_y(b) R_z(c)`: OpenSim's body-fixed x-y-z orientation.
fn body_fixed_xyz(a: [f64; 3]) -> Matrix3<f64> {
    let r = |axis: Vector3<f64>, angle: f64| {
        *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(axis), angle).matrix()
    };
    r(Vector3::x(), a[0]) * r(Vector3::y(), a[1]) * r(Vector3::z(), a[2])
}

/// How a coordinate's value is given.
#[derive(Debug, Clone)]
enum CoordinateValue {
    /// `q[j]`.
    Free(usize),
    /// A constant (a locked coordinate, or one following a locked coordinate).
    Fixed(f64),
    /// `f_m(... f_1(q[leader]))`.
    Follows { leader: usize, functions: Vec<Function> },
}

/// A coordinate as declared.
struct Coordinate<'a, 'i> {
    node: Node<'a, 'i>,
    joint: String,
    default: f64,
    range: (f64, f64),
    clamped: bool,
    locked: bool,
}

/// One axis of a spatial transform: unit axis, the coordinate it follows
/// (`None`: constant) and its function.
struct Axis {
    name: String,
    axis: Vector3<f64>,
    coordinate: Option<String>,
    function: Function,
}

/// An OpenSim joint reduced to its frames and six axes (three rotations, then three translations).
struct JointSpec<'a, 'i> {
    node: Node<'a, 'i>,
    name: String,
    parent: (String, Se3),
    child: (String, Se3),
    rotations: Vec<Axis>,
    translations: Vec<Axis>,
}

struct Reader<'a, 'i> {
    doc: &'a Document<'i>,
    shown: &'a str,
}

impl<'a, 'i> Reader<'a, 'i> {
    fn at(&self, node: Node) -> String {
        let line = self.doc.text_pos_at(node.range().start).row;
        let name = node.attribute("name").map(|n| format!(" '{n}'")).unwrap_or_default();
        format!("{} line {line}: <{}>{name}", self.shown, node.tag_name().name())
    }

    fn err(&self, node: Node, msg: impl std::fmt::Display) -> RmpError {
        parse_err(format!("{}: {msg}", self.at(node)))
    }

    fn numbers(&self, node: Node) -> Result<Vec<f64>> {
        text(node)
            .split_whitespace()
            .map(|w| match w.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(self.err(node, format!("'{w}' is not a finite number"))),
                Err(_) => Err(self.err(node, format!("'{w}' is not a number"))),
            })
            .collect()
    }

    fn fixed<const N: usize>(&self, node: Node) -> Result<[f64; N]> {
        let v = self.numbers(node)?;
        v.as_slice()
            .try_into()
            .map_err(|_| self.err(node, format!("{N} numbers expected, got {}", v.len())))
    }

    /// `<tag>` of `node` as `N` numbers, `default` when absent.
    fn field<const N: usize>(&self, node: Node, tag: &str, default: [f64; N]) -> Result<[f64; N]> {
        child(node, tag).map_or(Ok(default), |c| self.fixed(c))
    }

    fn flag(&self, node: Node, tag: &str) -> Result<bool> {
        match child(node, tag).map(text) {
            None | Some("false") | Some("0") => Ok(false),
            Some("true") | Some("1") => Ok(true),
            Some(other) => Err(self.err(node, format!("<{tag}> must be true or false, got '{other}'"))),
        }
    }

    fn run(&self) -> Result<Model> {
        let root = self.doc.root_element();
        if root.tag_name().name() != "OpenSimDocument" {
            return Err(parse_err(format!(
                "{}: the root element is <{}>, not <OpenSimDocument>",
                self.shown,
                root.tag_name().name()
            )));
        }
        let version = root.attribute("Version").unwrap_or("");
        match version.trim().parse::<u32>() {
            Ok(v) if v >= MIN_OSIM_VERSION => {}
            Ok(v) => {
                return Err(RmpError::InvalidModel(format!(
                    "{}: an OpenSim 3.x document (Version=\"{v}\"): rmp reads OpenSim 4.x documents (Version {MIN_OSIM_VERSION} and later); open and save it in OpenSim 4 to convert it",
                    self.shown
                )))
            }
            Err(_) => return Err(self.err(root, format!("Version=\"{version}\" is not a document version number"))),
        }
        let model = child(root, "Model").ok_or_else(|| self.err(root, "no <Model> element"))?;
        let name = model.attribute("name").unwrap_or("osim").to_string();
        let gravity = Vector3::from(self.field(model, "gravity", [0.0, -9.80665, 0.0])?);
        let ground_name = child(model, "Ground")
            .and_then(|g| g.attribute("name"))
            .unwrap_or("ground")
            .to_string();

        // Bodies: name -> node.
        let mut bodies: HashMap<String, Node> = HashMap::new();
        let mut body_order = Vec::new();
        for b in self.set_objects(model, "BodySet") {
            if b.tag_name().name() != "Body" {
                continue;
            }
            let name = b.attribute("name").ok_or_else(|| self.err(b, "a body needs a name"))?;
            if name == ground_name || bodies.insert(name.to_string(), b).is_some() {
                return Err(self.err(b, format!("body '{name}' is declared twice")));
            }
            body_order.push(name.to_string());
        }

        let joints = self
            .set_objects(model, "JointSet")
            .map(|j| self.joint(j, &ground_name, &bodies))
            .collect::<Result<Vec<_>>>()?;
        // Every joint's coordinates, by name.
        let mut coordinates: HashMap<String, Coordinate> = HashMap::new();
        let mut coordinate_order = Vec::new();
        for j in &joints {
            for c in self.joint_coordinates(j.node)? {
                let cname = c.node.attribute("name").unwrap_or_default().to_string();
                if let Some(old) = coordinates.get(&cname) {
                    return Err(self.err(
                        c.node,
                        format!(
                            "coordinate '{cname}' is declared twice (joints '{}' and '{}')",
                            old.joint, j.name
                        ),
                    ));
                }
                coordinate_order.push((j.name.clone(), cname.clone()));
                coordinates.insert(cname, c);
            }
        }

        // Tree order: joints whose parent is placed, from the ground.
        let mut placed: HashMap<String, ()> = HashMap::from([(ground_name.clone(), ())]);
        let mut by_child: HashMap<&str, usize> = HashMap::new();
        for (k, j) in joints.iter().enumerate() {
            if j.child.0 == ground_name {
                return Err(RmpError::InvalidModel(format!(
                    "{}: joint '{}' has the ground as its child (a reversed joint): not supported",
                    self.at(j.node),
                    j.name
                )));
            }
            if let Some(other) = by_child.insert(j.child.0.as_str(), k) {
                return Err(RmpError::InvalidModel(format!(
                    "{}: body '{}' is the child of joints '{}' and '{}' (a closed loop): not supported",
                    self.at(j.node),
                    j.child.0,
                    joints[other].name,
                    j.name
                )));
            }
        }
        let mut order = Vec::with_capacity(joints.len());
        let mut done = vec![false; joints.len()];
        while order.len() < joints.len() {
            let before = order.len();
            for (k, j) in joints.iter().enumerate() {
                if !done[k] && placed.contains_key(&j.parent.0) {
                    done[k] = true;
                    order.push(k);
                    placed.insert(j.child.0.clone(), ());
                }
            }
            if order.len() == before {
                let k = (0..joints.len()).find(|&k| !done[k]).unwrap_or(0);
                return Err(RmpError::InvalidModel(format!(
                    "{}: joint '{}' does not connect to the ground (reversed joint or a loop): not supported",
                    self.at(joints[k].node),
                    joints[k].name
                )));
            }
        }
        if let Some(b) = body_order.iter().find(|b| !placed.contains_key(*b)) {
            return Err(RmpError::InvalidModel(format!(
                "{}: body '{b}' has no joint",
                self.shown
            )));
        }

        // The joints of q: free coordinates in tree order.
        let constraints = self.couplers(model)?;
        let mut q_joints: Vec<Joint> = Vec::new();
        let mut q_index: HashMap<String, usize> = HashMap::new();
        for &k in &order {
            for (_, cn) in coordinate_order.iter().filter(|(jn, _)| *jn == joints[k].name) {
                let c = &coordinates[cn];
                if c.locked || constraints.contains_key(cn) {
                    continue;
                }
                let (lower, upper) = if c.clamped {
                    c.range
                } else {
                    (f64::NEG_INFINITY, f64::INFINITY)
                };
                if c.clamped && lower > upper {
                    return Err(self.err(c.node, format!("range [{lower}, {upper}] is inverted")));
                }
                q_index.insert(cn.clone(), q_joints.len());
                q_joints.push(Joint {
                    name: cn.clone(),
                    body: 0, // the first body it moves, set below
                    lower,
                    upper,
                    effort: f64::INFINITY,
                    velocity: f64::INFINITY,
                });
            }
        }
        let mut values: HashMap<String, CoordinateValue> = HashMap::new();
        for cn in coordinates.keys() {
            self.resolve(cn, &coordinates, &constraints, &q_index, &mut values, 0)?;
        }

        // Bodies: ground, then each joint's chain.
        let mut out = Builder {
            bodies: vec![Body {
                name: ground_name.clone(),
                parent: None,
                joint_name: String::new(),
                parent_from_joint: Se3::identity(),
                screw: Twist::zeros(),
                coordinate: JointCoordinate::Root,
                prismatic: false,
                inertia: SpatialInertia::zero(),
            }],
            frames: vec![Frame {
                name: ground_name.clone(),
                body: 0,
                body_from_frame: Se3::identity(),
            }],
            mimics: Vec::new(),
            coupled: Vec::new(),
            warnings: Vec::new(),
            first_body: vec![None; q_joints.len()],
        };
        // Each OpenSim body: its rmp body and the pose of its frame there.
        let mut located: HashMap<String, (usize, Se3)> = HashMap::from([(ground_name.clone(), (0, Se3::identity()))]);
        for &k in &order {
            let j = &joints[k];
            let (parent_body, body_from_parent) = located[&j.parent.0];
            let start = body_from_parent * j.parent.1;
            let (last, last_from_c) = self.chain(j, parent_body, start, &values, &mut out)?;
            let last_from_body = last_from_c * j.child.1.inverse();
            let bnode = bodies[&j.child.0];
            out.add_inertia(self, bnode, &j.child.0, last, &last_from_body)?;
            out.frames.push(Frame {
                name: j.child.0.clone(),
                body: last,
                body_from_frame: last_from_body,
            });
            located.insert(j.child.0.clone(), (last, last_from_body));
        }
        for (j, joint) in q_joints.iter_mut().enumerate() {
            joint.body = out.first_body[j].map_or(0, |(body, _)| body);
        }
        for c in self.set_objects(model, "ConstraintSet") {
            if c.tag_name().name() != "CoordinateCouplerConstraint" {
                out.warnings.push(LoadWarning {
                    link: c.attribute("name").unwrap_or_default().to_string(),
                    message: format!(
                        "<{}> is not enforced by rmp (the tree is kept as is)",
                        c.tag_name().name()
                    ),
                });
            }
        }
        let mut model = Model::assemble(name, BaseKind::Fixed, out.bodies, q_joints, out.frames);
        model.set_mimic_joints(out.mimics);
        model.set_coupled_joints(out.coupled);
        model.set_gravity(gravity);
        for w in out.warnings {
            model.push_warning(w);
        }
        if model.total_mass() <= 0.0 {
            return Err(RmpError::NonPhysicalInertia(format!(
                "{}: the model has no mass",
                self.shown
            )));
        }
        Ok(model)
    }

    /// The `<objects>` of `<set>` under the model.
    fn set_objects(&self, model: Node<'a, 'i>, set: &'a str) -> impl Iterator<Item = Node<'a, 'i>> + 'a {
        child(model, set)
            .and_then(|s| child(s, "objects"))
            .into_iter()
            .flat_map(|o| o.children().filter(|n| n.is_element()))
    }

    fn joint_coordinates(&self, joint: Node<'a, 'i>) -> Result<Vec<Coordinate<'a, 'i>>> {
        let jname = joint.attribute("name").unwrap_or_default().to_string();
        let mut out = Vec::new();
        for c in self.coordinate_nodes(joint) {
            if c.attribute("name").is_none_or(str::is_empty) {
                return Err(self.err(c, "a coordinate needs a name"));
            }
            let [default] = self.field(c, "default_value", [0.0])?;
            let [lo, hi] = self.field(c, "range", [f64::NEG_INFINITY, f64::INFINITY])?;
            out.push(Coordinate {
                node: c,
                joint: jname.clone(),
                default,
                range: (lo, hi),
                clamped: self.flag(c, "clamped")?,
                locked: self.flag(c, "locked")?,
            });
        }
        Ok(out)
    }

    /// A joint's `<Coordinate>`s in OpenSim's order: a `CustomJoint`'s as
    /// they first appear in its transform axes (OpenSim reorders them so),
    /// the others in their list order.
    fn coordinate_nodes(&self, joint: Node<'a, 'i>) -> Vec<Node<'a, 'i>> {
        let mut nodes: Vec<Node> = child(joint, "coordinates")
            .into_iter()
            .flat_map(|cs| children(cs, "Coordinate"))
            .collect();
        if joint.tag_name().name() == "CustomJoint" {
            let axes: Vec<&str> = child(joint, "SpatialTransform")
                .into_iter()
                .flat_map(|st| children(st, "TransformAxis"))
                .flat_map(|ax| child(ax, "coordinates").map(text).unwrap_or("").split_whitespace())
                .collect();
            let first = |n: &Node| {
                axes.iter()
                    .position(|a| Some(*a) == n.attribute("name"))
                    .unwrap_or(usize::MAX)
            };
            nodes.sort_by_key(first); // stable: unused coordinates keep their order, last
        }
        nodes
    }

    /// Enforced coordinate couplers: dependent -> (independent, scaled function).
    fn couplers(&self, model: Node<'a, 'i>) -> Result<HashMap<String, (String, Function, Node<'a, 'i>)>> {
        let mut out = HashMap::new();
        for c in self.set_objects(model, "ConstraintSet") {
            if c.tag_name().name() != "CoordinateCouplerConstraint" {
                continue;
            }
            let enforced = match child(c, "isEnforced") {
                Some(_) => self.flag(c, "isEnforced")?,
                None => !self.flag(c, "isDisabled")?,
            };
            if !enforced {
                continue;
            }
            let independent: Vec<&str> = child(c, "independent_coordinate_names")
                .map(text)
                .unwrap_or("")
                .split_whitespace()
                .collect();
            let [independent] = independent.as_slice() else {
                return Err(RmpError::InvalidModel(format!(
                    "{}: a coupler of {} independent coordinates is not supported (one is)",
                    self.at(c),
                    independent.len()
                )));
            };
            let dependent = child(c, "dependent_coordinate_name")
                .map(text)
                .filter(|d| !d.is_empty())
                .ok_or_else(|| self.err(c, "no <dependent_coordinate_name>"))?;
            let f = child(c, "coupled_coordinates_function")
                .ok_or_else(|| self.err(c, "no <coupled_coordinates_function>"))?;
            let [scale] = self.field(c, "scale_factor", [1.0])?;
            let function = self.function_in(f)?.scaled(scale);
            if out
                .insert(dependent.to_string(), (independent.to_string(), function, c))
                .is_some()
            {
                return Err(self.err(c, format!("coordinate '{dependent}' is the dependent of two couplers")));
            }
        }
        Ok(out)
    }

    fn resolve(
        &self,
        name: &str,
        coordinates: &HashMap<String, Coordinate>,
        constraints: &HashMap<String, (String, Function, Node)>,
        q_index: &HashMap<String, usize>,
        values: &mut HashMap<String, CoordinateValue>,
        depth: usize,
    ) -> Result<CoordinateValue> {
        if let Some(v) = values.get(name) {
            return Ok(v.clone());
        }
        let c = &coordinates[name];
        let value = if c.locked {
            CoordinateValue::Fixed(c.default)
        } else if let Some((independent, f, node)) = constraints.get(name) {
            if depth > coordinates.len() {
                return Err(self.err(*node, "the coordinate couplers form a cycle"));
            }
            if !coordinates.contains_key(independent) {
                return Err(self.err(*node, format!("unknown independent coordinate '{independent}'")));
            }
            match self.resolve(independent, coordinates, constraints, q_index, values, depth + 1)? {
                CoordinateValue::Free(j) => CoordinateValue::Follows {
                    leader: j,
                    functions: vec![f.clone()],
                },
                CoordinateValue::Fixed(v) => CoordinateValue::Fixed(f.value(v)),
                CoordinateValue::Follows { leader, mut functions } => {
                    functions.push(f.clone());
                    CoordinateValue::Follows { leader, functions }
                }
            }
        } else {
            CoordinateValue::Free(q_index[name])
        };
        values.insert(name.to_string(), value.clone());
        Ok(value)
    }

    /// The function element inside `node` (directly, or in a `<function>` wrapper).
    fn function_in(&self, node: Node<'a, 'i>) -> Result<Function> {
        let mut elements = node.children().filter(|n| n.is_element());
        let f = elements
            .find(|n| n.tag_name().name() != "coordinates" && n.tag_name().name() != "axis")
            .ok_or_else(|| self.err(node, "no function"))?;
        if f.tag_name().name() == "function" {
            return self.function_in(f);
        }
        self.function(f)
    }

    fn function(&self, f: Node<'a, 'i>) -> Result<Function> {
        Ok(match f.tag_name().name() {
            "Constant" => Function::Constant(self.field(f, "value", [0.0])?[0]),
            "LinearFunction" => {
                let [slope, intercept] = self.field(f, "coefficients", [1.0, 0.0])?;
                Function::Linear { slope, intercept }
            }
            "PolynomialFunction" => Function::Polynomial(match child(f, "coefficients") {
                Some(c) => self.numbers(c)?,
                None => vec![1.0],
            }),
            "SimmSpline" | "NaturalCubicSpline" => {
                let x = child(f, "x").map_or(Ok(Vec::new()), |n| self.numbers(n))?;
                let y = child(f, "y").map_or(Ok(Vec::new()), |n| self.numbers(n))?;
                Function::Spline(SimmSpline::new(x, y).map_err(|e| self.err(f, e))?)
            }
            "MultiplierFunction" => {
                let [scale] = self.field(f, "scale", [1.0])?;
                let inner = child(f, "function").ok_or_else(|| self.err(f, "no <function>"))?;
                self.function_in(inner)?.scaled(scale)
            }
            other => {
                return Err(self.err(
                    f,
                    format!("unknown function type '{other}' (rmp reads Constant, LinearFunction, PolynomialFunction, SimmSpline, NaturalCubicSpline, MultiplierFunction)"),
                ))
            }
        })
    }

    /// A frame reference of `joint` resolved to (OpenSim body, `X_body_frame`).
    fn frame(
        &self,
        joint: Node<'a, 'i>,
        socket: &str,
        ground: &str,
        bodies: &HashMap<String, Node>,
    ) -> Result<(String, Se3)> {
        let path = child(joint, socket)
            .map(text)
            .filter(|p| !p.is_empty())
            .ok_or_else(|| self.err(joint, format!("no <{socket}>")))?;
        let mut name = path_name(path).to_string();
        let mut pose = Se3::identity();
        for _ in 0..=crate::model::MAX_XML_DEPTH {
            if name == ground || bodies.contains_key(&name) {
                return Ok((name, pose));
            }
            let offset = child(joint, "frames")
                .into_iter()
                .flat_map(|f| children(f, "PhysicalOffsetFrame"))
                .find(|f| f.attribute("name") == Some(name.as_str()))
                .ok_or_else(|| self.err(joint, format!("<{socket}> '{path}': no body or frame '{name}'")))?;
            let t = self.field(offset, "translation", [0.0; 3])?;
            let o = self.field(offset, "orientation", [0.0; 3])?;
            pose = Se3::new(body_fixed_xyz(o), Vector3::from(t)) * pose;
            let parent = child(offset, "socket_parent")
                .map(text)
                .ok_or_else(|| self.err(offset, "no <socket_parent>"))?;
            name = path_name(parent).to_string();
        }
        Err(self.err(joint, format!("<{socket}> '{path}': offset frames nested too deep")))
    }

    fn joint(&self, j: Node<'a, 'i>, ground: &str, bodies: &HashMap<String, Node>) -> Result<JointSpec<'a, 'i>> {
        let name = j
            .attribute("name")
            .filter(|n| !n.is_empty())
            .ok_or_else(|| self.err(j, "a joint needs a name"))?
            .to_string();
        let kind = j.tag_name().name();
        let coords: Vec<String> = self
            .coordinate_nodes(j)
            .iter()
            .map(|c| c.attribute("name").unwrap_or_default().to_string())
            .collect();
        let need = |n: usize| -> Result<()> {
            if coords.len() == n {
                Ok(())
            } else {
                Err(self.err(j, format!("a {kind} has {n} coordinates, this one {}", coords.len())))
            }
        };
        let axis = |name: &str, a: Vector3<f64>, c: Option<&String>| Axis {
            name: name.into(),
            axis: a,
            coordinate: c.cloned(),
            function: if c.is_some() {
                Function::Linear {
                    slope: 1.0,
                    intercept: 0.0,
                }
            } else {
                Function::Constant(0.0)
            },
        };
        let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
        let (rotations, translations) = match kind {
            "CustomJoint" => self.spatial_transform(j, &coords)?,
            "PinJoint" => {
                need(1)?;
                (vec![axis("rotation", z, coords.first())], vec![])
            }
            "SliderJoint" => {
                need(1)?;
                (vec![], vec![axis("translation", x, coords.first())])
            }
            "WeldJoint" => {
                need(0)?;
                (vec![], vec![])
            }
            "UniversalJoint" => {
                need(2)?;
                (vec![axis("rotation1", x, coords.first()), axis("rotation2", y, coords.get(1))], vec![])
            }
            // A BallJoint's coordinates are body-fixed X-Y-Z Euler angles
            // (Simbody's Ball in Euler-angle mode), what motion tables hold:
            // the Gimbal chain, with qdot their rates (OpenSim's speeds are
            // the angular velocity instead, not the rates of its coordinates).
            "GimbalJoint" | "BallJoint" => {
                need(3)?;
                (
                    vec![
                        axis("rotation1", x, coords.first()),
                        axis("rotation2", y, coords.get(1)),
                        axis("rotation3", z, coords.get(2)),
                    ],
                    vec![],
                )
            }
            "PlanarJoint" => {
                need(3)?;
                (
                    vec![axis("rotation", z, coords.first())],
                    vec![axis("translation1", x, coords.get(1)), axis("translation2", y, coords.get(2))],
                )
            }
            "FreeJoint" => {
                need(6)?;
                (
                    vec![
                        axis("rotation1", x, coords.first()),
                        axis("rotation2", y, coords.get(1)),
                        axis("rotation3", z, coords.get(2)),
                    ],
                    vec![
                        axis("translation1", x, coords.get(3)),
                        axis("translation2", y, coords.get(4)),
                        axis("translation3", z, coords.get(5)),
                    ],
                )
            }
            other => {
                return Err(RmpError::InvalidModel(format!(
                    "{}: joint type '{other}' is not supported (rmp reads CustomJoint, PinJoint, SliderJoint, WeldJoint, UniversalJoint, GimbalJoint, BallJoint, PlanarJoint, FreeJoint)",
                    self.at(j)
                )))
            }
        };
        if self.flag(j, "reverse")? {
            return Err(RmpError::InvalidModel(format!(
                "{}: reversed joints are not supported",
                self.at(j)
            )));
        }
        Ok(JointSpec {
            node: j,
            parent: self.frame(j, "socket_parent_frame", ground, bodies)?,
            child: self.frame(j, "socket_child_frame", ground, bodies)?,
            name,
            rotations,
            translations,
        })
    }

    fn spatial_transform(&self, j: Node<'a, 'i>, coords: &[String]) -> Result<(Vec<Axis>, Vec<Axis>)> {
        let st = child(j, "SpatialTransform").ok_or_else(|| self.err(j, "a CustomJoint needs a <SpatialTransform>"))?;
        let mut axes = Vec::new();
        for (k, ax) in children(st, "TransformAxis").enumerate() {
            let name = ax.attribute("name").unwrap_or_default();
            let expected = [
                "rotation1",
                "rotation2",
                "rotation3",
                "translation1",
                "translation2",
                "translation3",
            ];
            if expected.get(k) != Some(&name) {
                return Err(self.err(
                    ax,
                    format!(
                        "transform axis {} should be named '{}'",
                        k + 1,
                        expected.get(k).unwrap_or(&"(none)")
                    ),
                ));
            }
            let a = Vector3::from(self.field(ax, "axis", [0.0; 3])?);
            if a.norm() == 0.0 {
                return Err(self.err(ax, "the axis is zero"));
            }
            let on: Vec<&str> = child(ax, "coordinates")
                .map(text)
                .unwrap_or("")
                .split_whitespace()
                .collect();
            let coordinate = match on.as_slice() {
                [] => None,
                [c] => {
                    if !coords.iter().any(|n| n == c) {
                        return Err(self.err(ax, format!("coordinate '{c}' is not one of the joint's")));
                    }
                    Some(c.to_string())
                }
                _ => {
                    return Err(RmpError::InvalidModel(format!(
                        "{}: a transform axis of {} coordinates is not supported (one is)",
                        self.at(ax),
                        on.len()
                    )))
                }
            };
            let function = self.function_in(ax)?;
            if coordinate.is_none() && function.as_constant().is_none() {
                return Err(self.err(ax, "a transform axis without coordinates must be a constant"));
            }
            axes.push(Axis {
                name: name.into(),
                axis: a.normalize(),
                coordinate,
                function,
            });
        }
        if axes.len() != 6 {
            return Err(self.err(st, format!("6 transform axes expected, got {}", axes.len())));
        }
        let translations = axes.split_off(3);
        Ok((axes, translations))
    }

    /// Builds the chain of 1-dof bodies of joint `j` from `parent` (where the
    /// joint's parent frame is at `start`); returns the last body and the
    /// pose of the joint's child frame in it.
    fn chain(
        &self,
        j: &JointSpec,
        parent: usize,
        start: Se3,
        values: &HashMap<String, CoordinateValue>,
        out: &mut Builder,
    ) -> Result<(usize, Se3)> {
        let (mut last, mut pending) = (parent, start);
        let first = out.bodies.len();
        for (axis, prismatic) in j
            .translations
            .iter()
            .map(|a| (a, true))
            .chain(j.rotations.iter().map(|a| (a, false)))
        {
            let value = match &axis.coordinate {
                None => Drive::Fixed(axis.function.as_constant().unwrap_or(0.0)),
                Some(c) => match &values[c] {
                    CoordinateValue::Free(q) => Drive::Of(*q, vec![axis.function.clone()]),
                    CoordinateValue::Fixed(v) => Drive::Fixed(axis.function.value(*v)),
                    CoordinateValue::Follows { leader, functions } => {
                        let mut f = functions.clone();
                        f.push(axis.function.clone());
                        Drive::Of(*leader, f)
                    }
                },
            };
            let motion = |v: f64| {
                if prismatic {
                    Se3::from_translation(axis.axis * v)
                } else {
                    Se3::new(body_fixed_axis(&axis.axis, v), Vector3::zeros())
                }
            };
            let (leader, functions) = match value {
                Drive::Fixed(v) => {
                    pending = pending * motion(v);
                    continue;
                }
                Drive::Of(leader, functions) => (leader, functions),
            };
            let linear = functions.iter().try_fold((1.0, 0.0), |(m, c), f| {
                f.as_linear().map(|(fm, fc)| (fm * m, fm * c + fc))
            });
            if let Some((0.0, c)) = linear {
                pending = pending * motion(c);
                continue;
            }
            let index = out.bodies.len();
            let joint_name = format!("{}/{}", j.name, axis.name);
            let coordinate = match linear {
                Some((1.0, 0.0)) => JointCoordinate::Active(leader),
                Some((multiplier, offset)) => {
                    out.mimics.push(MimicJoint {
                        name: joint_name.clone(),
                        body: index,
                        leader,
                        multiplier,
                        offset,
                        lower: f64::NEG_INFINITY,
                        upper: f64::INFINITY,
                    });
                    JointCoordinate::Mimic {
                        leader,
                        multiplier,
                        offset,
                    }
                }
                None => {
                    out.coupled.push(CoupledJoint {
                        name: joint_name.clone(),
                        body: index,
                        leader,
                        functions,
                    });
                    JointCoordinate::Root // set by set_coupled_joints
                }
            };
            // The body a coordinate moves as itself (OpenSim: slope +-1) names its motion.
            let pure = matches!(linear, Some((m, 0.0)) if m.abs() == 1.0);
            out.first_body[leader] = match out.first_body[leader] {
                Some((_, false)) | None if pure => Some((index, true)),
                None => Some((index, false)),
                kept => kept,
            };
            let screw = if prismatic {
                Twist::new(0.0, 0.0, 0.0, axis.axis.x, axis.axis.y, axis.axis.z)
            } else {
                Twist::new(axis.axis.x, axis.axis.y, axis.axis.z, 0.0, 0.0, 0.0)
            };
            out.bodies.push(Body {
                name: joint_name.clone(),
                parent: Some(last),
                joint_name,
                parent_from_joint: pending,
                screw,
                coordinate,
                prismatic,
                inertia: SpatialInertia::zero(),
            });
            last = index;
            pending = Se3::identity();
        }
        // The last moving body carries the child body's name (its frame is
        // the child's, added by the caller); the others are frames of their own.
        if last != parent {
            out.bodies[last].name = j.child.0.clone();
        }
        for index in first..last {
            out.frames.push(Frame {
                name: out.bodies[index].name.clone(),
                body: index,
                body_from_frame: Se3::identity(),
            });
        }
        Ok((last, pending))
    }
}

/// What drives an axis: a constant, or functions of `q[leader]`.
enum Drive {
    Fixed(f64),
    Of(usize, Vec<Function>),
}

/// The rotation by `angle` about the unit `axis`.
fn body_fixed_axis(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(*axis), angle).matrix()
}

/// The model being built.
struct Builder {
    bodies: Vec<Body>,
    frames: Vec<Frame>,
    mimics: Vec<MimicJoint>,
    coupled: Vec<CoupledJoint>,
    warnings: Vec<LoadWarning>,
    /// Per joint of `q`: the first body it moves as itself (`true`), else
    /// the first it moves through a function.
    first_body: Vec<Option<(usize, bool)>>,
}

impl Builder {
    /// Adds OpenSim body `node`'s inertia to rmp body `target`, whose frame sees it at `target_from_body`.
    fn add_inertia(&mut self, r: &Reader, node: Node, name: &str, target: usize, target_from_body: &Se3) -> Result<()> {
        let non_physical = |m: String| RmpError::NonPhysicalInertia(format!("{}: {m}", r.at(node)));
        let [mass] = r.field(node, "mass", [0.0])?;
        if mass < 0.0 {
            return Err(non_physical(format!("mass {mass} is negative")));
        }
        let com = Vector3::from(r.field(node, "mass_center", [0.0; 3])?);
        let [xx, yy, zz, xy, xz, yz] = r.field(node, "inertia", [0.0; 6])?;
        let i = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
        let inertia = match SpatialInertia::from_com_checked(mass, com, i) {
            Ok(s) => s,
            Err(e) => {
                self.warnings.push(LoadWarning {
                    link: name.to_string(),
                    message: e.to_string(),
                });
                SpatialInertia::from_com(mass, com, i)
            }
        };
        self.bodies[target].inertia += inertia.transformed(target_from_body);
        Ok(())
    }
}

#[cfg(test)]
mod tests;
