//! The robot model: an immutable kinematic tree of rigid bodies built once from
//! a URDF or an MJCF file (see [`mjcf`] for MuJoCo's conventions; chapter section 3.1: `n + 1` links, the base link indexed 0, 1-dof
//! joints `T_i = T_p(i) H_i exp(s_i q_i)`).
//!
//! # Coordinates and velocities
//! `q` (length [`Model::nq`]) holds one value per 1-dof joint and four per
//! ball joint: its unit quaternion `(w, x, y, z)`, MuJoCo's `qpos` order.
//! `qdot` (length [`Model::nqdot`]) holds one rate per 1-dof joint and three
//! per ball joint: the child's angular velocity relative to its parent, in
//! the child (joint) frame, as MuJoCo's `qvel` and Pinocchio's
//! `JointModelSpherical` define it. Without ball joints `nq == nqdot`.
//! [`Model::joint_names`] names the entries of `q` (a ball joint `b` is
//! `b_qw, b_qx, b_qy, b_qz`), [`Model::velocity_names`] those of `qdot`
//! (`b_wx, b_wy, b_wz`). A ball joint is three bodies in [`Model::bodies`]:
//! two massless ones carrying the `x` and `y` columns, then the child,
//! all at the child's pose.

pub mod coupling;
pub mod mesh;
pub mod mjcf;
pub mod osim;
mod urdf;
mod xml;

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};

use crate::spatial::{skew, Se3, SpatialInertia, Twist};
use crate::{Result, RmpError};

/// Whether the base link (link 0) may move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BaseKind {
    /// A free-floating base: its pose `T0` and body twist `v0` are inputs, and
    /// the first six Jacobian columns are the base body twist.
    #[default]
    Floating,
    /// A base fixed in the world at the pose `T0`: base Jacobian columns are zero.
    Fixed,
}

/// How a body's joint value follows the joint vector `q`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointCoordinate {
    /// The base link: no joint.
    Root,
    /// The joint is `q[index]`.
    Active(usize),
    /// A URDF mimic joint: `multiplier * q[leader] + offset`; not in `q`.
    Mimic {
        /// Index in `q` of the leader joint.
        leader: usize,
        /// Gear ratio.
        multiplier: f64,
        /// Offset (rad or m).
        offset: f64,
    },
    /// One axis of a ball joint: the joint's quaternion is `q[quaternion..quaternion + 4]`
    /// (`w, x, y, z`), its angular velocity about the child frame's axis
    /// `axis` (0, 1, 2) one column of `qdot`. The body of axis 0 turns by the
    /// quaternion; those of axes 1 and 2 are welded to it (identity `H_i`), so
    /// that all three carry the child frame and the screws `[e_axis; 0]`.
    Ball {
        /// Index in `q` of the quaternion's `w`.
        quaternion: usize,
        /// 0, 1 or 2: the child-frame axis of this column.
        axis: usize,
    },
    /// A nonlinear function of one coordinate (OpenSim's `CustomJoint`
    /// transform axes and coupled coordinates): not in `q`; its value and
    /// derivatives are [`Model::coupled_joints`]`[index]`'s.
    Coupled {
        /// Index in `q` of the coordinate it follows.
        leader: usize,
        /// Index in [`Model::coupled_joints`].
        index: usize,
    },
}

/// One rigid body of the reduced tree: a link with a movable parent joint (or
/// the base link) together with every link welded to it by fixed joints.
#[derive(Debug, Clone)]
pub struct Body {
    /// URDF name of the link that carries the body frame.
    pub name: String,
    /// Parent body index (`None` for the base link 0). Parents come first.
    pub parent: Option<usize>,
    /// URDF name of the joint to the parent (empty for the base link).
    pub joint_name: String,
    /// `H_i`: the body frame in its parent's frame at `q_i = 0` (eq. 15).
    pub parent_from_joint: Se3,
    /// `s_i`: the joint screw in the body frame, angular-first (`[a; 0]`
    /// revolute, `[0; a]` prismatic, `a` a unit axis).
    pub screw: Twist,
    /// Which coordinate drives this joint.
    pub coordinate: JointCoordinate,
    /// Whether the joint is prismatic (else revolute).
    pub prismatic: bool,
    /// Spatial inertia about and along the body frame, welded links included.
    pub inertia: SpatialInertia,
}

/// How a body's joint transform is evaluated, classified once from its screw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum JointShape {
    /// Revolute about `sign * e_axis` (a coordinate axis of the body frame).
    RevoluteAxis {
        /// 0, 1 or 2.
        axis: usize,
        /// +1 or -1.
        sign: f64,
    },
    /// Revolute about another unit axis.
    Revolute,
    /// Prismatic.
    Prismatic,
    /// The body of a ball joint's axis 0: turned by the joint's quaternion.
    Ball,
    /// The bodies of a ball joint's axes 1 and 2: welded to the previous one.
    Welded,
}

impl JointShape {
    fn of(body: &Body) -> Self {
        match body.coordinate {
            JointCoordinate::Ball { axis: 0, .. } => return Self::Ball,
            JointCoordinate::Ball { .. } => return Self::Welded,
            _ => {}
        }
        if body.prismatic {
            return Self::Prismatic;
        }
        let a = [body.screw[0], body.screw[1], body.screw[2]];
        for axis in 0..3 {
            let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
            if a[i] == 0.0 && a[j] == 0.0 && a[axis].abs() == 1.0 {
                return Self::RevoluteAxis { axis, sign: a[axis] };
            }
        }
        Self::Revolute
    }
}

/// `R exp(S(sign e_k) q)` for `(s, c) = (sin q, cos q)`: columns `i`, `j` of `R`
/// (`(k, i, j)` cyclic) become `R_i c + R_j s'` and `R_j c - R_i s'`, `s' = sign s`.
#[inline(always)]
fn rotate_about_axis<const K: usize>(r: &Matrix3<f64>, sign: f64, s: f64, c: f64) -> Matrix3<f64> {
    let (i, j) = ((K + 1) % 3, (K + 2) % 3);
    let s = sign * s;
    let (ri, rj) = (r.column(i).into_owned(), r.column(j).into_owned());
    let mut out = *r;
    out.set_column(i, &(ri * c + rj * s));
    out.set_column(j, &(rj * c - ri * s));
    out
}

impl Body {
    /// `H_i exp(s_i q_i)`: the body frame in its parent's frame at joint value `qi`.
    ///
    /// A revolute joint's rotation is `exp(S(a) q) = cos q 1 + sin q S(a) +
    /// (1 - cos q) a a^T` for its unit axis `a` (one `sin_cos`); about a
    /// coordinate axis (`a = +-e_k`, the common case) `H_i`'s rotation is
    /// multiplied by it in closed form, mixing two of its columns.
    /// A ball joint's bodies ignore `qi`: see [`Body::parent_from_ball`].
    #[inline]
    pub fn parent_from_body(&self, qi: f64) -> Se3 {
        let (s, c) = crate::trig::sin_cos_one(qi);
        self.parent_from_body_sin_cos(JointShape::of(self), qi, s, c)
    }

    /// `H_i R(quaternion)`: a ball joint's child frame in its parent's frame,
    /// for a quaternion `(w, x, y, z)` of any nonzero norm (it is normalized).
    #[inline]
    pub fn parent_from_ball(&self, quaternion: &[f64]) -> Se3 {
        let h = &self.parent_from_joint;
        Se3::new(h.rotation * ball_rotation(quaternion), h.translation)
    }

    /// [`Body::parent_from_body`] with the joint's shape and `(sin qi, cos qi)`
    /// known (forward kinematics computes every joint's in one pass:
    /// [`crate::trig::sin_cos`]).
    #[inline]
    pub(crate) fn parent_from_body_sin_cos(&self, shape: JointShape, qi: f64, s: f64, c: f64) -> Se3 {
        let h = &self.parent_from_joint;
        let rotation = match shape {
            JointShape::Prismatic => {
                let axis = Vector3::new(self.screw[3], self.screw[4], self.screw[5]);
                return Se3::new(h.rotation, h.translation + h.rotation * (axis * qi));
            }
            JointShape::RevoluteAxis { axis, sign } => {
                // Constant column indices for each axis.
                match axis {
                    0 => rotate_about_axis::<0>(&h.rotation, sign, s, c),
                    1 => rotate_about_axis::<1>(&h.rotation, sign, s, c),
                    _ => rotate_about_axis::<2>(&h.rotation, sign, s, c),
                }
            }
            JointShape::Ball | JointShape::Welded => return *h,
            JointShape::Revolute => {
                let a = Vector3::new(self.screw[0], self.screw[1], self.screw[2]);
                let joint = Matrix3::from_diagonal_element(c) + skew(&a) * s + (a * a.transpose()) * (1.0 - c);
                h.rotation * joint
            }
        };
        Se3::new(rotation, h.translation)
    }
}

/// The rotation matrix of the quaternion `(w, x, y, z)`, normalized first.
pub fn ball_rotation(quaternion: &[f64]) -> Matrix3<f64> {
    let q = nalgebra::Quaternion::new(quaternion[0], quaternion[1], quaternion[2], quaternion[3]);
    nalgebra::UnitQuaternion::from_quaternion(q)
        .to_rotation_matrix()
        .into_inner()
}

/// How far from 1 the norm of a ball joint's quaternion in `q` may be:
/// `1e-6` (a unit quaternion stored as `f32` is within about `1.2e-7`).
/// Within it the quaternion is used normalized; beyond it [`Model::check_q`]
/// refuses `q` (a zero or half-filled quaternion, or angles in its slots,
/// is a mistake that normalizing would hide).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-6;

/// [`Model::parents`]' entry for the root body.
pub const NO_PARENT: usize = usize::MAX;

/// A ball joint (MJCF `type="ball"`): 4 entries of `q`, 3 of `qdot`.
#[derive(Debug, Clone)]
pub struct BallJoint {
    /// The joint's name (its coordinates are `<name>_qw, ..`, `<name>_wx, ..`).
    pub name: String,
    /// Index in `q` of the quaternion's `w`.
    pub quaternion: usize,
    /// Index in `qdot` of the angular velocity's `x`.
    pub velocity: usize,
    /// The body of axis 0 (axes 1 and 2, and the child, follow it).
    pub body: usize,
    /// The largest rotation angle from the identity (rad), a cone limit
    /// (MJCF `range="0 angle"`, MuJoCo's `jnt_range[1]`); `inf` when unlimited.
    pub max_angle: f64,
}

/// A named frame rigidly attached to a body: every URDF link is one, including
/// links welded by fixed joints (e.g. Talos' `left_sole_link`).
#[derive(Debug, Clone)]
pub struct Frame {
    /// URDF link name.
    pub name: String,
    /// Index of the body it is attached to.
    pub body: usize,
    /// Its pose in the body frame.
    pub body_from_frame: Se3,
}

/// A joint of the joint vector `q`.
#[derive(Debug, Clone)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Index of the body it moves.
    pub body: usize,
    /// Lower limit (rad or m); `-inf` when unlimited (continuous joints).
    pub lower: f64,
    /// Upper limit; `+inf` when unlimited.
    pub upper: f64,
    /// Effort limit `|tau| <= effort` (N m or N): URDF's `<limit effort>`;
    /// in MJCF, `|gear|` times the `forcerange` / `ctrlrange` bound of the
    /// `<motor>` driving the joint; `+inf` when unknown (no or a zero
    /// `effort`, no limited motor, a planar joint's coordinates, OpenSim
    /// models, whose actuators are not read).
    pub effort: f64,
    /// Velocity limit `|qdot| <= velocity` (rad/s or m/s): URDF's `<limit
    /// velocity>`; `+inf` when unknown (no or a zero `velocity`, MJCF and
    /// OpenSim models, which have none).
    pub velocity: f64,
}

/// A URDF mimic joint (`<mimic joint="leader" multiplier="m" offset="o"/>`):
/// not in `q`, its value is `m q[leader] + o`. Its URDF limits bound the
/// leader (see [`Model::joint_range`]).
#[derive(Debug, Clone)]
pub struct MimicJoint {
    /// URDF joint name.
    pub name: String,
    /// Index of the body it moves.
    pub body: usize,
    /// Index in `q` of the leader joint (chains of mimic joints resolved).
    pub leader: usize,
    /// Gear ratio `m`.
    pub multiplier: f64,
    /// Offset `o` (rad or m).
    pub offset: f64,
    /// Lower limit of the follower's own value; `-inf` when unlimited.
    pub lower: f64,
    /// Upper limit; `+inf` when unlimited.
    pub upper: f64,
}

/// Something in a robot file that rmp loads as given but that is probably a
/// mistake, e.g. a link inertia that no rigid body has (CAD exports round
/// principal moments below zero or past the triangle inequality), or that it
/// leaves out (an MJCF free body beside the robot). The model keeps these in
/// [`Model::warnings`]; the library never prints them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LoadWarning {
    /// The URDF link or MJCF body it concerns (for a joint: the joint's child link).
    pub link: String,
    /// What is wrong, e.g. `principal moments ... violate the triangle inequality`.
    pub message: String,
}

impl std::fmt::Display for LoadWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "link '{}': {}", self.link, self.message)
    }
}

/// How [`Model::from_urdf_str_with`] loads a robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LoadOptions {
    /// Floating (the default) or fixed base.
    pub base_kind: BaseKind,
    /// Refuse what would otherwise be a [`LoadWarning`]: a non-physical link
    /// inertia becomes [`RmpError::NonPhysicalInertia`], an inverted joint
    /// range or an unresolvable mimic joint [`RmpError::InvalidModel`]. Off by
    /// default.
    pub strict: bool,
}

impl LoadOptions {
    /// Non-strict options with this base.
    pub fn new(base_kind: BaseKind) -> Self {
        Self {
            base_kind,
            strict: false,
        }
    }
}

/// An immutable robot model: bodies in topological order (parents first), the
/// joints of `q` in that order, and named frames.
#[derive(Debug, Clone)]
pub struct Model {
    name: String,
    base_kind: BaseKind,
    bodies: Vec<Body>,
    joints: Vec<Joint>,
    frames: Vec<Frame>,
    frame_index: HashMap<String, usize>,
    joint_index: HashMap<String, usize>,
    total_mass: f64,
    /// Per body, how its joint transform is evaluated (body 0's entry is unused).
    shapes: Vec<JointShape>,
    /// Each body's parent, [`NO_PARENT`] for the root: the ancestor walks'
    /// compact copy of `bodies[i].parent`.
    parents: Vec<usize>,
    /// What the loader accepted but flagged.
    warnings: Vec<LoadWarning>,
    /// The mimic joints (followers), by body order.
    mimic_joints: Vec<MimicJoint>,
    /// Per joint of `q`: its limits intersected with those its followers imply.
    ranges: Vec<(f64, f64)>,
    /// The joints that are nonlinear functions of a coordinate, by body order.
    coupled_joints: Vec<coupling::CoupledJoint>,
    /// The gravity the robot file states (world frame), if it states one.
    gravity: Option<Vector3<f64>>,
    /// Per entry of `q`: its column in `qdot` (a ball joint's four entries
    /// all give the joint's first column).
    velocity_of_q: Vec<usize>,
    /// The length of `qdot`.
    nqdot: usize,
    /// The ball joints, in `q` order.
    balls: Vec<BallJoint>,
    /// Per column of `qdot`: its name.
    velocity_names: Vec<String>,
}

/// The largest URDF text [`Model::from_urdf_str`] accepts: 16 MiB. Real robot
/// descriptions are well under 1 MiB; parsing costs about 45 bytes of memory
/// per input byte, so the cap keeps a hostile input under about 1 GB.
pub const MAX_URDF_BYTES: usize = 16 << 20;

/// The deepest XML element nesting [`Model::from_urdf_str`] accepts: 100
/// (a URDF needs about 6: robot, link, visual, geometry, mesh). The parsers
/// beneath it recurse once per level.
pub const MAX_XML_DEPTH: usize = 100;

/// Reads a URDF file: a regular file of at most [`MAX_URDF_BYTES`], read
/// through a bounded reader (so `/dev/zero` or a FIFO fails fast, not never).
///
/// # Errors
/// [`RmpError::Io`] naming the file and the problem.
pub fn read_urdf_file(path: &std::path::Path) -> Result<String> {
    xml::read_bounded(path, "URDF")
}

/// Reads a robot file, URDF, MJCF or OpenSim, with the bounds of [`read_urdf_file`].
///
/// # Errors
/// [`RmpError::Io`] naming the file and the problem.
pub fn read_robot_file(path: &std::path::Path) -> Result<String> {
    xml::read_bounded(path, "robot file")
}

/// The robot description formats [`Model::from_file`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotFormat {
    /// URDF (root element `<robot>`).
    Urdf,
    /// MJCF, MuJoCo's XML (root element `<mujoco>`).
    Mjcf,
    /// An OpenSim model, `.osim` (root element `<OpenSimDocument>`).
    Osim,
}

/// The format of a robot description, told by its root element (`<robot>`,
/// `<mujoco>` or `<OpenSimDocument>`); `None` for anything else.
pub fn robot_format(xml: &str) -> Option<RobotFormat> {
    match xml::root_tag(xml)? {
        "robot" => Some(RobotFormat::Urdf),
        "mujoco" => Some(RobotFormat::Mjcf),
        "OpenSimDocument" => Some(RobotFormat::Osim),
        _ => None,
    }
}

pub use mjcf::{MAX_INCLUDES, MAX_INCLUDE_DEPTH};

/// The shipped humanoid's URDF (28 joints, sole frames `left_sole`, `right_sole`).
pub const HUMANOID_URDF: &str = include_str!("../../models/humanoid.urdf");

impl Model {
    /// Builds a model from URDF text, warnings collected (not strict): as
    /// [`Model::from_urdf_str_with`] with [`LoadOptions::new`]`(base_kind)`.
    ///
    /// # Example
    /// ```
    /// use rmp_core::{Model, BaseKind};
    /// let model = Model::from_urdf_str(rmp_core::model::HUMANOID_URDF, BaseKind::Floating).unwrap();
    /// assert_eq!(model.nq(), 28);
    /// assert!(model.warnings().is_empty());
    /// ```
    ///
    /// # Errors
    /// As [`Model::from_urdf_str_with`].
    pub fn from_urdf_str(xml: &str, base_kind: BaseKind) -> Result<Self> {
        urdf::build(xml, &LoadOptions::new(base_kind))
    }

    /// Builds a model from URDF text.
    ///
    /// What urdfdom (the ROS parser, also Pinocchio's) accepts for kinematics
    /// and inertia is accepted: `<visual>`, `<collision>` and `<material>` are
    /// not read at all, nor joint `<dynamics>`, `<calibration>`,
    /// `<safety_controller>` or `effort`/`velocity` limits. Link inertias are
    /// used as given; one that is not physical (not positive semi-definite, or
    /// principal moments violating the triangle inequality) is a
    /// [`LoadWarning`] in [`Model::warnings`], or an error when
    /// `options.strict`. So are an inverted joint range and a mimic joint whose
    /// leader is missing (then it is a joint of `q`, as Pinocchio without
    /// mimic support loads it). A `floating` joint as the one joint of a
    /// massless root link (`world`) makes its child the base.
    ///
    /// Joint order (`q`): movable, non-mimic joints in depth-first pre-order of
    /// the tree from the URDF root, children in URDF declaration order.
    ///
    /// Joint limits: continuous joints are unlimited; a revolute or prismatic
    /// joint without `<limit>` is unlimited (urdfdom refuses it); a missing
    /// `lower`/`upper` attribute is 0 (urdfdom's default; URDF 1.2: unlimited);
    /// `lower == upper` locks the joint there; `lower > upper` is unlimited with
    /// a warning.
    ///
    /// # Errors
    /// [`RmpError::UrdfParse`] for malformed XML, text over [`MAX_URDF_BYTES`],
    /// elements nested deeper than [`MAX_XML_DEPTH`] or DTD entity
    /// declarations (never expanded); [`RmpError::InvalidModel`]
    /// for a tree that is not one (no links, missing links, cycles, several
    /// roots, duplicate names, unsupported joints, zero axes, non-finite
    /// origins, axes, NaN limits or mimic factors);
    /// [`RmpError::NonPhysicalInertia`] for a non-finite `<inertial>`, a
    /// negative mass, or (strict) a non-physical link inertia. A robot
    /// without mass (no `<inertial>` at all: a kinematic stub) loads; what
    /// needs mass (CoM, centroidal quantities, the ellipsoid, the RMP state,
    /// shaping) is then [`RmpError::Undefined`] at that call.
    pub fn from_urdf_str_with(xml: &str, options: &LoadOptions) -> Result<Self> {
        urdf::build(xml, options)
    }

    /// Reads and builds a model from a URDF file (not strict).
    ///
    /// # Errors
    /// [`RmpError::Io`] when the file cannot be read, else as [`Model::from_urdf_str`].
    pub fn from_urdf_file(path: impl AsRef<std::path::Path>, base_kind: BaseKind) -> Result<Self> {
        let path = path.as_ref();
        Self::from_urdf_str(&read_urdf_file(path)?, base_kind).map_err(|e| e.in_file(path))
    }

    /// Reads and builds a model from a URDF file.
    ///
    /// # Errors
    /// [`RmpError::Io`] when the file cannot be read, else as [`Model::from_urdf_str_with`].
    pub fn from_urdf_file_with(path: impl AsRef<std::path::Path>, options: &LoadOptions) -> Result<Self> {
        let path = path.as_ref();
        Self::from_urdf_str_with(&read_urdf_file(path)?, options).map_err(|e| e.in_file(path))
    }

    /// Builds a model from MJCF (MuJoCo XML) text, warnings collected (not
    /// strict); `<include>`d files are read relative to `base_dir`. The base
    /// floats when the single top-level body has a free joint and is fixed
    /// otherwise ([`Model::with_base_kind`] overrides); beside other free
    /// top-level bodies (props such as a ball), the robot is the free body
    /// with the most bodies and the others are left out, each a
    /// [`LoadWarning`]. [`mjcf`] states the conventions (`q = qpos - qpos0`,
    /// joint order, frames, inertia from geoms).
    ///
    /// # Errors
    /// [`RmpError::MjcfParse`] for malformed XML, the limits of
    /// [`Model::from_urdf_str`] (over all included files together), include
    /// cycles, nesting over [`MAX_INCLUDE_DEPTH`] or more than
    /// [`MAX_INCLUDES`] includes, and values MuJoCo
    /// rejects (bad numbers, orientations, ranges, unknown classes);
    /// [`RmpError::InvalidModel`] for what rmp does not support (free joints
    /// below the top level, fitted primitives whose inertia is needed, ...);
    /// [`RmpError::NonPhysicalInertia`] for an inertia MuJoCo refuses;
    /// [`RmpError::Io`] for an unreadable include.
    ///
    /// # Example
    /// ```
    /// use rmp_core::{Model, BaseKind};
    /// let xml = r#"<mujoco><worldbody><body name="torso"><freejoint/>
    ///     <geom type="sphere" size="0.1"/>
    ///     <body name="leg"><joint name="hip" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0 0 -0.5" size="0.05"/></body>
    ///   </body></worldbody></mujoco>"#;
    /// let model = Model::from_mjcf_str(xml, ".").unwrap();
    /// assert_eq!((model.nq(), model.base_kind()), (1, BaseKind::Floating));
    /// ```
    pub fn from_mjcf_str(xml: &str, base_dir: impl AsRef<std::path::Path>) -> Result<Self> {
        Self::from_mjcf_str_with(xml, base_dir, false)
    }

    /// As [`Model::from_mjcf_str`]; `strict` refuses what is otherwise a
    /// [`LoadWarning`] (a free body left out) with [`RmpError::InvalidModel`].
    ///
    /// # Errors
    /// As [`Model::from_mjcf_str`], and (strict) a second free top-level body.
    pub fn from_mjcf_str_with(xml: &str, base_dir: impl AsRef<std::path::Path>, strict: bool) -> Result<Self> {
        mjcf::build(xml, "MJCF text", base_dir.as_ref(), strict)
    }

    /// Reads and builds a model from an MJCF file (its includes relative to
    /// its directory), not strict.
    ///
    /// # Errors
    /// [`RmpError::Io`] when the file cannot be read, else as [`Model::from_mjcf_str`].
    pub fn from_mjcf_file(path: impl AsRef<std::path::Path>) -> Result<Self> {
        Self::from_mjcf_file_with(path, false)
    }

    /// Reads and builds a model from an MJCF file; `strict` as for
    /// [`Model::from_mjcf_str_with`].
    ///
    /// # Errors
    /// [`RmpError::Io`] when the file cannot be read, else as [`Model::from_mjcf_str_with`].
    pub fn from_mjcf_file_with(path: impl AsRef<std::path::Path>, strict: bool) -> Result<Self> {
        let path = path.as_ref();
        let xml = xml::read_bounded(path, "MJCF")?;
        let dir = path
            .parent()
            .map_or_else(|| std::path::PathBuf::from("."), std::path::Path::to_path_buf);
        mjcf::build(&xml, &path.display().to_string(), &dir, strict)
    }

    /// Builds a model from an OpenSim model's text (`.osim`, OpenSim 4.x); see
    /// [`osim`] for what is read. The base (the ground) is fixed at the world
    /// origin, the world is OpenSim's ground frame (Y up, [`Model::gravity`]),
    /// and the root joint's coordinates (`pelvis_tx`, ...) are in `q`.
    ///
    /// # Errors
    /// [`RmpError::OsimParse`] for malformed XML, the limits of
    /// [`Model::from_urdf_str`], a bad or non-finite number, an unknown
    /// function type, a coordinate declared twice, a missing frame;
    /// [`RmpError::InvalidModel`] for OpenSim 3.x documents and what rmp does
    /// not support (`EllipsoidJoint`, reversed joints, loops, couplers of several
    /// coordinates); [`RmpError::NonPhysicalInertia`] for a negative or zero
    /// total mass.
    pub fn from_osim_str(xml: &str) -> Result<Self> {
        osim::build(xml, "OpenSim model text")
    }

    /// Reads and builds a model from an OpenSim model file (`.osim`).
    ///
    /// # Errors
    /// [`RmpError::Io`] when the file cannot be read, else as [`Model::from_osim_str`].
    pub fn from_osim_file(path: impl AsRef<std::path::Path>) -> Result<Self> {
        let path = path.as_ref();
        osim::build(&xml::read_bounded(path, "OpenSim model")?, &path.display().to_string())
    }

    /// Reads a URDF, MJCF or OpenSim file, told apart by its root element. The base is
    /// `base_kind` if given, else floating for URDF, as
    /// [`Model::from_mjcf_str`] decides for MJCF, and fixed for OpenSim. `strict` refuses a URDF's
    /// or an MJCF model's load warnings ([`LoadOptions::strict`], [`Model::from_mjcf_str_with`]).
    ///
    /// # Errors
    /// [`RmpError::InvalidModel`] when the root element is none of `<robot>`,
    /// `<mujoco>` and `<OpenSimDocument>`, else as the loader of its format.
    pub fn from_file(path: impl AsRef<std::path::Path>, base_kind: Option<BaseKind>, strict: bool) -> Result<Self> {
        let path = path.as_ref();
        let xml = xml::read_bounded(path, "robot file")?;
        let model = match robot_format(&xml) {
            Some(RobotFormat::Urdf) => {
                let options = LoadOptions {
                    base_kind: base_kind.unwrap_or_default(),
                    strict,
                };
                return Self::from_urdf_str_with(&xml, &options).map_err(|e| e.in_file(path));
            }
            Some(RobotFormat::Osim) => osim::build(&xml, &path.display().to_string())?,
            Some(RobotFormat::Mjcf) => {
                let dir = path
                    .parent()
                    .map_or_else(|| std::path::PathBuf::from("."), std::path::Path::to_path_buf);
                mjcf::build(&xml, &path.display().to_string(), &dir, strict)?
            }
            None => {
                return Err(RmpError::InvalidModel(format!(
                    "'{}' is neither URDF (<robot>), MJCF (<mujoco>) nor OpenSim (<OpenSimDocument>)",
                    path.display()
                )))
            }
        };
        Ok(match base_kind {
            Some(kind) => model.with_base_kind(kind),
            None => model,
        })
    }

    /// The same model with its base floating or fixed.
    pub fn with_base_kind(mut self, base_kind: BaseKind) -> Self {
        self.base_kind = base_kind;
        self
    }

    /// The shipped humanoid, floating base.
    pub fn humanoid() -> Self {
        // The shipped URDF is tested to build; failing here is a packaging bug.
        Self::from_urdf_str(HUMANOID_URDF, BaseKind::Floating).unwrap_or_else(|e| unreachable!("shipped URDF: {e}"))
    }

    pub(crate) fn assemble(
        name: String,
        base_kind: BaseKind,
        bodies: Vec<Body>,
        joints: Vec<Joint>,
        frames: Vec<Frame>,
    ) -> Self {
        let frame_index = frames.iter().enumerate().map(|(i, f)| (f.name.clone(), i)).collect();
        let joint_index = joints.iter().enumerate().map(|(i, j)| (j.name.clone(), i)).collect();
        let total_mass = bodies.iter().map(|b| b.inertia.mass).sum();
        let shapes = bodies.iter().map(JointShape::of).collect();
        let parents = bodies.iter().map(|b| b.parent.unwrap_or(NO_PARENT)).collect();
        let ranges = joints.iter().map(|j| (j.lower, j.upper)).collect();
        let mut balls = Vec::new();
        for (body, b) in bodies.iter().enumerate() {
            if let JointCoordinate::Ball { quaternion, axis: 0 } = b.coordinate {
                let name = joints[quaternion]
                    .name
                    .strip_suffix("_qw")
                    .unwrap_or(&joints[quaternion].name);
                balls.push(BallJoint {
                    name: name.to_string(),
                    quaternion,
                    velocity: 0,
                    body,
                    max_angle: f64::INFINITY,
                });
            }
        }
        balls.sort_by_key(|b| b.quaternion);
        let (mut velocity_of_q, mut velocity_names) = (Vec::with_capacity(joints.len()), Vec::new());
        let mut next_ball = balls.iter_mut().peekable();
        let mut j = 0;
        while j < joints.len() {
            match next_ball.next_if(|b| b.quaternion == j) {
                Some(ball) => {
                    ball.velocity = velocity_names.len();
                    velocity_of_q.extend([ball.velocity; 4]);
                    velocity_names.extend(["wx", "wy", "wz"].map(|a| format!("{}_{a}", ball.name)));
                    j += 4;
                }
                None => {
                    velocity_of_q.push(velocity_names.len());
                    velocity_names.push(joints[j].name.clone());
                    j += 1;
                }
            }
        }
        Self {
            name,
            base_kind,
            bodies,
            joints,
            frames,
            frame_index,
            joint_index,
            total_mass,
            shapes,
            parents,
            warnings: Vec::new(),
            mimic_joints: Vec::new(),
            ranges,
            coupled_joints: Vec::new(),
            gravity: None,
            nqdot: velocity_names.len(),
            velocity_of_q,
            balls,
            velocity_names,
        }
    }

    /// Sets the mimic joints and narrows each leader's range to keep its
    /// followers within their limits: `m q + o in [lo, hi]` gives
    /// `q in [(lo - o) / m, (hi - o) / m]` (bounds swapped for `m < 0`). A
    /// follower whose range misses its leader's is left out, with a warning.
    pub(crate) fn set_mimic_joints(&mut self, mimics: Vec<MimicJoint>) {
        for m in &mimics {
            if m.multiplier == 0.0 {
                continue; // a constant follower: no bound on its leader
            }
            let (a, b) = ((m.lower - m.offset) / m.multiplier, (m.upper - m.offset) / m.multiplier);
            let (lo, hi) = if m.multiplier > 0.0 { (a, b) } else { (b, a) };
            let range = &mut self.ranges[m.leader];
            let (new_lo, new_hi) = (range.0.max(lo), range.1.min(hi));
            if new_lo <= new_hi {
                *range = (new_lo, new_hi);
            } else {
                self.warnings.push(LoadWarning {
                    link: self.bodies[m.body].name.clone(),
                    message: format!(
                        "mimic joint '{}': no value of its leader '{}' in [{}, {}] keeps it within [{}, {}]; its limits are ignored",
                        m.name, self.joints[m.leader].name, range.0, range.1, m.lower, m.upper
                    ),
                });
            }
        }
        self.mimic_joints = mimics;
    }

    /// Sets each ball joint's largest rotation angle, in `q` order (as
    /// [`Model::ball_joints`]).
    pub(crate) fn set_ball_max_angles(&mut self, angles: Vec<f64>) {
        debug_assert_eq!(angles.len(), self.balls.len());
        for (ball, angle) in self.balls.iter_mut().zip(angles) {
            ball.max_angle = angle;
        }
    }

    /// Sets the coupled joints; each body they name gets the coordinate
    /// [`JointCoordinate::Coupled`].
    pub(crate) fn set_coupled_joints(&mut self, coupled: Vec<coupling::CoupledJoint>) {
        for (index, c) in coupled.iter().enumerate() {
            self.bodies[c.body].coordinate = JointCoordinate::Coupled {
                leader: c.leader,
                index,
            };
        }
        self.coupled_joints = coupled;
    }

    /// The joints whose value is a nonlinear function of a coordinate of `q`
    /// (not in `q`).
    pub fn coupled_joints(&self) -> &[coupling::CoupledJoint] {
        &self.coupled_joints
    }

    /// Sets the gravity the robot file states.
    pub(crate) fn set_gravity(&mut self, gravity: Vector3<f64>) {
        self.gravity = Some(gravity);
    }

    /// The gravity acceleration the robot file states, world coordinates:
    /// an OpenSim model's `<gravity>` (its ground has Y up: `(0, -9.80665, 0)`);
    /// `None` for URDF and MJCF, whose world is Z up (rmp's default
    /// [`Ground`](crate::algorithm::Ground)).
    pub fn gravity(&self) -> Option<Vector3<f64>> {
        self.gravity
    }

    /// Adds a load warning.
    pub(crate) fn push_warning(&mut self, warning: LoadWarning) {
        self.warnings.push(warning);
    }

    /// What the loader accepted but flagged (e.g. non-physical link inertias),
    /// in load order; empty for a clean robot.
    pub fn warnings(&self) -> &[LoadWarning] {
        &self.warnings
    }

    /// The mimic joints (URDF followers, not in `q`).
    pub fn mimic_joints(&self) -> &[MimicJoint] {
        &self.mimic_joints
    }

    /// The range `[lower, upper]` of `q[j]`: the joint's own limits narrowed so
    /// that every mimic joint following it stays within its limits (what
    /// inertia shaping clamps to).
    ///
    /// # Panics
    /// If `j >= nq`.
    pub fn joint_range(&self, j: usize) -> (f64, f64) {
        self.ranges[j]
    }

    /// Each body's parent index ([`Body::parent`] in one compact slice),
    /// [`NO_PARENT`] for the root.
    #[inline]
    pub fn parents(&self) -> &[usize] {
        &self.parents
    }

    /// Body `i`'s joint shape.
    #[inline]
    pub(crate) fn joint_shape(&self, i: usize) -> JointShape {
        self.shapes[i]
    }

    /// The robot name (URDF `<robot name>`, MJCF `<mujoco model>`).
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Floating or fixed base.
    pub fn base_kind(&self) -> BaseKind {
        self.base_kind
    }
    /// True for a floating base.
    pub fn is_floating(&self) -> bool {
        self.base_kind == BaseKind::Floating
    }
    /// The length of `q`: one per 1-dof joint, four per ball joint.
    pub fn nq(&self) -> usize {
        self.joints.len()
    }
    /// The length of `qdot` (and `qddot`, joint torques): one per 1-dof
    /// joint, three per ball joint; `nq` without ball joints.
    pub fn nqdot(&self) -> usize {
        self.nqdot
    }
    /// `6 + nqdot`, the number of Jacobian columns (base body twist, then
    /// `qdot`): Pinocchio's `nv` of the robot with a free-flyer root.
    pub fn nv(&self) -> usize {
        6 + self.nqdot
    }
    /// The ball joints, in `q` order.
    pub fn ball_joints(&self) -> &[BallJoint] {
        &self.balls
    }
    /// Names of the entries of `qdot`, in order: the joint names, a ball
    /// joint `b` as `b_wx, b_wy, b_wz`.
    pub fn velocity_names(&self) -> impl ExactSizeIterator<Item = &str> {
        self.velocity_names.iter().map(String::as_str)
    }
    /// The column of `qdot` of the entry `j` of `q` (for a ball joint's
    /// quaternion entries, the joint's first column).
    ///
    /// # Panics
    /// If `j >= nq`.
    pub fn velocity_index(&self, j: usize) -> usize {
        self.velocity_of_q[j]
    }
    /// Whether the entry `j` of `q` is part of a ball joint's quaternion.
    pub fn is_ball_coordinate(&self, j: usize) -> bool {
        self.balls.iter().any(|b| (b.quaternion..b.quaternion + 4).contains(&j))
    }
    /// The neutral configuration: zeros, ball joints at the identity
    /// quaternion `(1, 0, 0, 0)` (MuJoCo's `qpos0` for them).
    pub fn neutral(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nq()];
        for b in &self.balls {
            q[b.quaternion] = 1.0;
        }
        q
    }
    /// `q <- q (+) scale dqdot`: each 1-dof coordinate moves by `scale
    /// dqdot[c]`, each ball joint's quaternion turns by the rotation
    /// `exp(scale w)` about its child frame, `w` its three columns, and is
    /// renormalized (`R <- R exp(S(scale w))`, the motion that the
    /// angular velocity `w` held for time `scale` gives).
    ///
    /// # Panics
    /// If `q` is not `nq` long or `dqdot` not `nqdot`.
    pub fn integrate(&self, q: &mut [f64], dqdot: &[f64], scale: f64) {
        assert!(q.len() == self.nq() && dqdot.len() == self.nqdot);
        let mut j = 0;
        for ball in &self.balls {
            for k in j..ball.quaternion {
                q[k] += scale * dqdot[self.velocity_of_q[k]];
            }
            let (c, w) = (ball.velocity, ball.quaternion);
            let turn =
                nalgebra::UnitQuaternion::from_scaled_axis(Vector3::new(dqdot[c], dqdot[c + 1], dqdot[c + 2]) * scale);
            let now = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q[w],
                q[w + 1],
                q[w + 2],
                q[w + 3],
            ));
            let next = (now * turn).into_inner();
            q[w..w + 4].copy_from_slice(&[next.w, next.i, next.j, next.k]);
            j = w + 4;
        }
        for k in j..q.len() {
            q[k] += scale * dqdot[self.velocity_of_q[k]];
        }
    }
    /// The velocity `dqdot` (length `nqdot`) that [`Model::integrate`]s
    /// `from` into `to` in unit time: coordinate differences, and for a ball
    /// joint the log map `log(R_from^T R_to)` (the child-frame rotation
    /// vector, the shorter way round).
    ///
    /// # Panics
    /// If `from` or `to` is not `nq` long or `dqdot` not `nqdot`.
    pub fn difference(&self, from: &[f64], to: &[f64], dqdot: &mut [f64]) {
        assert!(from.len() == self.nq() && to.len() == self.nq() && dqdot.len() == self.nqdot);
        for (j, (a, b)) in from.iter().zip(to).enumerate() {
            dqdot[self.velocity_of_q[j]] = b - a;
        }
        for ball in &self.balls {
            let (w, c) = (ball.quaternion, ball.velocity);
            let rotation = ball_rotation(&from[w..w + 4]).transpose() * ball_rotation(&to[w..w + 4]);
            dqdot[c..c + 3].copy_from_slice(crate::spatial::log_so3(&rotation).as_slice());
        }
    }
    /// Total mass `M`.
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }
    /// Bodies in topological order; body 0 is the base link.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }
    /// The joints of `q`, in order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    /// Every named frame (all URDF links).
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }
    /// Names of the joints of `q`, in order.
    pub fn joint_names(&self) -> impl ExactSizeIterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }
    /// Names of the bodies (links carrying a movable joint, and the base link).
    pub fn link_names(&self) -> impl ExactSizeIterator<Item = &str> {
        self.bodies.iter().map(|b| b.name.as_str())
    }
    /// Names of every frame: every URDF link, welded ones included.
    pub fn frame_names(&self) -> impl ExactSizeIterator<Item = &str> {
        self.frames.iter().map(|f| f.name.as_str())
    }
    /// Index of a frame by name: a URDF link; an MJCF body or named site,
    /// where a site named like a body is `site:<name>` (MuJoCo keeps the two
    /// in separate name spaces, e.g. the body `pelvis` and its site
    /// `pelvis` are the frames `pelvis` and `site:pelvis`).
    ///
    /// # Errors
    /// [`RmpError::UnknownFrame`].
    pub fn frame_id(&self, name: &str) -> Result<usize> {
        self.frame_index
            .get(name)
            .copied()
            .ok_or_else(|| RmpError::UnknownFrame(name.to_string()))
    }
    /// Index in `q` of a joint by name.
    ///
    /// # Errors
    /// [`RmpError::UnknownJoint`] (also for fixed and mimic joints).
    pub fn joint_id(&self, name: &str) -> Result<usize> {
        self.joint_index
            .get(name)
            .copied()
            .ok_or_else(|| RmpError::UnknownJoint(name.to_string()))
    }
    /// The joint value of body `i` (`q_i` of eq. 15, mimic and coupled joints resolved).
    #[inline(always)]
    pub fn body_joint_value(&self, i: usize, q: &[f64]) -> f64 {
        match self.bodies[i].coordinate {
            JointCoordinate::Root => 0.0,
            JointCoordinate::Active(j) => q[j],
            JointCoordinate::Mimic {
                leader,
                multiplier,
                offset,
            } => multiplier * q[leader] + offset,
            JointCoordinate::Coupled { leader, index } => self.coupled_value(index, q[leader]).0,
            JointCoordinate::Ball { .. } => 0.0,
        }
    }
    /// A coupled joint's value and its first two derivatives at its leader's
    /// `x`: out of line, so that the per-body lookups around it stay small
    /// enough to inline in the kinematic loops.
    #[cold]
    #[inline(never)]
    fn coupled_value(&self, index: usize, x: f64) -> (f64, f64, f64) {
        self.coupled_joints[index].value_d1_d2(x)
    }
    /// The body whose world twist body `i`'s joint rate is relative to: its
    /// parent, but for a ball joint's axes 1 and 2 the parent of the joint's
    /// first body (all three columns are fixed in the child frame, so the
    /// rate of each is the child's twist crossed with it, `V_c x S_k =
    /// V_p x S_k + (sum_j S_j w_j) x S_k`, summing to `V_p x (sum_k S_k w_k)`).
    #[inline]
    pub fn joint_parent(&self, i: usize) -> Option<usize> {
        let steps = match self.bodies[i].coordinate {
            JointCoordinate::Ball { axis, .. } => axis + 1,
            _ => 1,
        };
        let mut body = Some(i);
        for _ in 0..steps {
            body = body.and_then(|b| self.bodies[b].parent);
        }
        body
    }
    /// The column `c` of `qdot` that body `i`'s joint moves, with its rate factor
    /// `d q_i / d q_c` at the configuration `q` (1 for a joint of `q` and a
    /// ball joint's axis, the multiplier of a mimic joint, `f'(q_c)` for a
    /// coupled joint).
    #[inline(always)]
    pub fn body_column(&self, i: usize, q: &[f64]) -> Option<(usize, f64)> {
        let column = |j: usize| self.velocity_of_q[j];
        match self.bodies[i].coordinate {
            JointCoordinate::Root => None,
            JointCoordinate::Active(j) => Some((column(j), 1.0)),
            JointCoordinate::Mimic { leader, multiplier, .. } => Some((column(leader), multiplier)),
            JointCoordinate::Coupled { leader, index } => {
                Some((column(leader), self.coupled_value(index, q[leader]).1))
            }
            JointCoordinate::Ball { quaternion, axis } => Some((column(quaternion) + axis, 1.0)),
        }
    }
    /// [`Model::body_column`] with the joint's acceleration bias: `(c, f',
    /// f'' qdot[c]^2)`, so that body `i`'s joint rate is `f' qdot[c]` and its
    /// acceleration `f' qddot[c] + f'' qdot[c]^2` (the bias is 0 but for
    /// coupled joints).
    #[inline]
    pub fn body_column_bias(&self, i: usize, q: &[f64], qdot: &[f64]) -> Option<(usize, f64, f64)> {
        match self.bodies[i].coordinate {
            JointCoordinate::Coupled { leader, index } => {
                let (_, d1, d2) = self.coupled_value(index, q[leader]);
                let c = self.velocity_of_q[leader];
                Some((c, d1, d2 * qdot[c] * qdot[c]))
            }
            _ => self.body_column(i, q).map(|(c, factor)| (c, factor, 0.0)),
        }
    }

    /// What `nq` and `nqdot` are, for a length error: empty without ball joints.
    fn lengths_note(&self) -> String {
        if self.nq() == self.nqdot {
            String::new()
        } else {
            format!(
                " (nq = {} positions, a ball joint's quaternion 4 of them; nqdot = {} velocities)",
                self.nq(),
                self.nqdot
            )
        }
    }

    /// Checks that `q` has length `nq`, finite entries, and unit ball joint
    /// quaternions (to [`QUATERNION_NORM_TOLERANCE`]).
    ///
    /// # Errors
    /// [`RmpError::Shape`] or [`RmpError::InvalidInput`].
    pub fn check_q(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.nq() {
            return Err(RmpError::Shape(format!(
                "q must have length {}, got {}{}",
                self.nq(),
                q.len(),
                self.lengths_note()
            )));
        }
        if let Some(i) = q.iter().position(|x| !x.is_finite()) {
            return Err(RmpError::InvalidInput(format!(
                "q[{i}] ({}) is not finite",
                self.joints[i].name
            )));
        }
        for b in &self.balls {
            let w = b.quaternion;
            let norm = q[w..w + 4].iter().map(|x| x * x).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
                return Err(RmpError::InvalidInput(format!(
                    "q[{w}..{}] (ball joint '{}', quaternion w, x, y, z) has norm {norm}, not 1: \
                     a ball joint's quaternion must be a unit quaternion (Model::neutral gives the identity)",
                    w + 4,
                    b.name
                )));
            }
        }
        Ok(())
    }

    /// Checks that a velocity-like vector (`qdot`, `qddot`, torques) has
    /// length `nqdot` and finite entries.
    ///
    /// # Errors
    /// [`RmpError::Shape`] or [`RmpError::InvalidInput`], naming `name`.
    pub fn check_qdot(&self, name: &str, values: &[f64]) -> Result<()> {
        if values.len() != self.nqdot {
            return Err(RmpError::Shape(format!(
                "{name} must have length {}, got {}{}",
                self.nqdot,
                values.len(),
                self.lengths_note()
            )));
        }
        crate::validate::check_finite(name, values)
    }
}

#[cfg(test)]
mod tests;
