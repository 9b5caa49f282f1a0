//! Building a [`Model`] from MJCF, MuJoCo's XML format (parsed with `roxmltree`).
//!
//! # Conventions
//! - **Tree.** The `<worldbody>` body tree. When the worldbody holds a single
//!   body and that body has a free joint (`<freejoint/>` or
//!   `<joint type="free"/>`) or no joint, it is the base (body 0) and the base
//!   frame is its body frame: floating with a free joint, fixed without
//!   ([`Model::with_base_kind`] overrides). So is the one free top-level body
//!   beside static top-level bodies (no joint in their subtree): those are
//!   scenery, left out of the model. Beside other free top-level bodies (props:
//!   dm_control's dog and quadruped have a free `ball`), the robot is the free
//!   body with the most bodies in its subtree (the first of those in document
//!   order); each other one is left out with a [`LoadWarning`] naming it, or
//!   refused when strict. Otherwise (hinge / slide joints on a
//!   top-level body, as in planar walkers, or several top-level bodies) the
//!   base is MuJoCo's world frame, a massless body named `world`, fixed unless
//!   overridden, and static bodies are welded to it. Bodies without joints are
//!   welded to their parent.
//! - **Joints.** `hinge`, `slide` and `ball` (three bodies and a quaternion
//!   in `q`: see [`crate::model`]'s coordinates; its `range`, `0` and the
//!   largest rotation angle from the identity, a cone, is kept as
//!   [`BallJoint::max_angle`](super::BallJoint::max_angle), in radians; a
//!   hinge or ball after a ball in one body is refused, as MuJoCo does). Several joints in one body are applied
//!   in order, as MuJoCo does, each about its own axis through its `pos`
//!   (given in the body frame): they become a chain of massless intermediate
//!   bodies named `body/joint`, the last one carrying the MJCF body. Since
//!   rmp's revolute axes pass through their body's origin, the rmp body of a
//!   hinge sits at the joint anchor; the MJCF body frame is a [`Frame`] of it.
//! - **Joint order** (`q`): depth-first pre-order of the body tree in document
//!   order, joints of a body in document order: MuJoCo's own `qpos` order
//!   with the free joint left out.
//! - **`q` = `qpos - qpos0`** (a ball joint's entries are its `qpos`, the
//!   quaternion, and its `qvel` is rmp's `qdot`): MuJoCo defines the body poses of the file at
//!   `qpos0`, where a hinge or slide joint's `qpos0` is its `ref` (in the
//!   compiler's angle unit for hinges); `springref` does not move anything.
//!   Joint limits are `range - ref`. A free joint's `qpos` (position, then
//!   the `w x y z` quaternion) is the base pose `T0`; its `qvel` is the
//!   world-frame linear velocity then the body-frame angular velocity, while
//!   rmp's base velocity is the body twist `[omega_body; R^T v_world]`.
//! - **Frames.** Every body (by name; unnamed ones are `body<id>`, `<id>`
//!   MuJoCo's body index) and every named `<site>`, so that contacts can be
//!   named by body or site. MuJoCo keeps bodies and sites in separate name
//!   spaces while rmp's frames share one: a body keeps its name, and a site
//!   named like a body becomes the frame `site:<name>` (the site `pelvis` of
//!   the body `pelvis` is `site:pelvis`). Unnamed joints are `joint<id>`.
//!   Sites of the worldbody are frames of the `world` base only (with a
//!   top-level base body they are not attached to the robot and left out).
//! - **Orientation.** `quat` (`w x y z`, normalised), `axisangle`, `euler`
//!   (`<compiler eulerseq>`, lower case moving axes, upper case fixed axes),
//!   `xyaxes`, `zaxis`, geom and site `fromto`; angles in `<compiler angle>`
//!   (`degree` unless set to `radian`).
//! - **Defaults.** `<default>` classes nest; an element takes its `class`, else
//!   the nearest `childclass` of its enclosing bodies and frames, else `main`.
//!   `<include file>` is resolved relative to the including file's directory.
//! - **Inertia**, as MuJoCo's compiler computes it: the `<inertial>`
//!   (`diaginertia` or `fullinertia`, `pos`, orientation), or, with
//!   `<compiler inertiafromgeom="true">` or "auto" (the default) and no
//!   `<inertial>`, the geoms whose `group` is in `inertiagrouprange`
//!   (sphere, capsule, cylinder, ellipsoid, box, mesh; `density` 1000 unless
//!   given, or `mass`; `shellinertia`), combined about their joint CoM. A massless
//!   geom (`mass="0"`, or `density="0"` without `mass`, given or by its
//!   class) counts for nothing whatever its type, so a visual mesh needs no
//!   mesh file; `contype` / `conaffinity` play no part.
//! - **Meshes** (`<asset><mesh>`, [`super::mesh`]): a `file` (binary STL,
//!   OBJ, MuJoCo's MSH; relative to `<compiler meshdir>`, else `assetdir`,
//!   themselves relative to the main file's directory) or `vertex` / `face`
//!   data; `scale`, `refpos`, `refquat` (`v' = scale R^T (v - refpos)`), and
//!   the mesh's `inertia`: `legacy` (MuJoCo's default: every face's
//!   tetrahedron counted positive), `exact` (signed tetrahedra), `shell` or
//!   `convex` (the solid convex hull of the vertices);
//!   a mesh class in `<default>`. The mesh geom's frame is the mesh's
//!   principal frame at the geom's pose, as MuJoCo places it. Then
//!   `boundmass`, `boundinertia`, the check `A + B >= C` of the principal
//!   moments (or `balanceinertia`) and `settotalmass`. Geoms of the worldbody
//!   have no mass.
//! - **Not supported** (clear errors): free joints below the top
//!   level, hfield / SDF geoms and primitives fitted to a mesh whose inertia
//!   would be needed, `inertia="convex"` with `maxhullvert`, ASCII STL
//!   (MuJoCo refuses it too),
//!   `<replicate>`, `<attach>`, `<composite>`, `<flexcomp>`,
//!   `<compiler coordinate="global">`, free-joint alignment of a childless
//!   body (`align`, `<compiler alignfree>`).

mod inertia;
mod tree;

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use self::inertia::{Bounds, GeomInertia, Inertial, Shape, MJ_EPS};
use self::tree::{Document, Element};
use super::mesh::{self, read_mesh_file, MeshInertia, MeshPlacement, MeshProperties, TriangleMesh};
use super::{BaseKind, Body, Frame, Joint, JointCoordinate, LoadWarning, Model};
use crate::spatial::{stack, Se3, SpatialInertia};
use crate::{Result, RmpError};

pub use self::tree::{MAX_INCLUDES, MAX_INCLUDE_DEPTH};

/// Parses MJCF text (`name` is how messages call it; `base_dir` resolves its
/// includes) and builds the model.
/// `strict` refuses what is otherwise a [`LoadWarning`] (a free body left out).
pub(super) fn build(xml: &str, name: &str, base_dir: &Path, strict: bool) -> Result<Model> {
    let doc = tree::load(xml, name, base_dir)?;
    Builder::new(&doc, base_dir, strict)?.run()
}

const ORIENTATIONS: [&str; 5] = ["quat", "axisangle", "euler", "xyaxes", "zaxis"];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FromGeom {
    False,
    True,
    Auto,
}

struct Compiler {
    degree: bool,
    eulerseq: [u8; 3],
    from_geom: FromGeom,
    group_range: (i64, i64),
    bounds: Bounds,
    settotalmass: f64,
    autolimits: bool,
    alignfree: bool,
    /// `meshdir`, else `assetdir`: where relative mesh files are.
    meshdir: Option<String>,
    assetdir: Option<String>,
}

type Attrs = Vec<(String, String)>;

/// A `<default>` class: the attributes it gives joints, geoms, sites,
/// meshes and motor actuators.
#[derive(Debug, Clone, Default)]
struct Class {
    joint: Attrs,
    geom: Attrs,
    site: Attrs,
    mesh: Attrs,
    motor: Attrs,
}

/// An element with the defaults of its class.
#[derive(Clone, Copy)]
struct Spec<'a> {
    el: &'a Element,
    class: &'a [(String, String)],
}

impl<'a> Spec<'a> {
    fn get(&self, key: &str) -> Option<&'a str> {
        self.el
            .attr(key)
            .or_else(|| self.class.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str()))
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum JointKind {
    Free,
    Hinge,
    Slide,
    Ball,
}

struct MjJoint {
    name: String,
    kind: JointKind,
    pos: Vector3<f64>,
    axis: Vector3<f64>,
    /// The limits of `q` (hinge, slide); for a ball joint `0` and the largest
    /// rotation angle (`inf` when unlimited).
    lower: f64,
    upper: f64,
}

/// What a body (or the worldbody) holds, `<frame>`s flattened: each item
/// with the pose of its enclosing frames in the body frame and its ambient
/// childclass.
#[derive(Default)]
struct Contents<'d> {
    bodies: Vec<(Se3, &'d Element, Option<&'d str>)>,
    geoms: Vec<(Se3, &'d Element, Option<&'d str>)>,
    sites: Vec<(Se3, &'d Element, Option<&'d str>)>,
    joints: Vec<(&'d Element, Option<&'d str>)>,
    inertial: Option<&'d Element>,
}

struct Builder<'d> {
    doc: &'d Document,
    compiler: Compiler,
    classes: HashMap<String, Class>,
    bodies: Vec<Body>,
    joints: Vec<Joint>,
    frames: Vec<Frame>,
    /// Each frame name so far: its index in `frames` and whether a site gave it.
    frame_names: HashMap<String, (usize, FrameOf)>,
    joint_names: HashSet<String>,
    /// MuJoCo body ids given so far (the world is 0).
    mj_bodies: usize,
    /// MuJoCo joint ids given so far (free joints count).
    mj_joints: usize,
    /// The directory of the main file: mesh files are relative to it.
    base_dir: &'d Path,
    /// The `<mesh>` assets by name.
    meshes: HashMap<String, &'d Element>,
    /// Mesh mass properties computed so far, by mesh name.
    mesh_cache: RefCell<HashMap<String, MeshProperties>>,
    /// Each ball joint's largest rotation angle (`inf`: unlimited), in `q` order.
    ball_max_angles: Vec<f64>,
    /// Refuse what would otherwise be a load warning.
    strict: bool,
    /// What was loaded but flagged (bodies left out).
    warnings: Vec<LoadWarning>,
}

fn parse_error(msg: String) -> RmpError {
    RmpError::MjcfParse(msg)
}

fn invalid(msg: String) -> RmpError {
    RmpError::InvalidModel(msg)
}

/// `R` of a unit quaternion `w x y z`.
fn quat_matrix(w: f64, x: f64, y: f64, z: f64) -> Matrix3<f64> {
    *UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
        .to_rotation_matrix()
        .matrix()
}

/// MuJoCo's `mjuu_z2quat`: the minimal rotation taking `e_z` to `v` (a half
/// turn about `e_x` when `v` points along `-e_z`).
fn z_to(v: &Vector3<f64>) -> Matrix3<f64> {
    let v = v.normalize();
    let c = Vector3::z().cross(&v);
    let s = c.norm();
    let axis = if s < 1e-10 { Vector3::x() } else { c / s };
    let angle = s.atan2(v.z);
    *UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(axis), angle)
        .to_rotation_matrix()
        .matrix()
}

fn translation(p: Vector3<f64>) -> Se3 {
    Se3::from_translation(p)
}

impl<'d> Builder<'d> {
    fn new(doc: &'d Document, base_dir: &'d Path, strict: bool) -> Result<Self> {
        let mut b = Builder {
            doc,
            compiler: Compiler {
                degree: true,
                eulerseq: *b"xyz",
                from_geom: FromGeom::Auto,
                group_range: (0, 5),
                bounds: Bounds {
                    boundmass: 0.0,
                    boundinertia: 0.0,
                    balanceinertia: false,
                },
                settotalmass: -1.0,
                autolimits: true,
                alignfree: false,
                meshdir: None,
                assetdir: None,
            },
            classes: HashMap::from([("main".to_string(), Class::default())]),
            bodies: Vec::new(),
            joints: Vec::new(),
            frames: Vec::new(),
            frame_names: HashMap::new(),
            joint_names: HashSet::new(),
            mj_bodies: 1,
            mj_joints: 0,
            base_dir,
            meshes: HashMap::new(),
            mesh_cache: RefCell::new(HashMap::new()),
            ball_max_angles: Vec::new(),
            strict,
            warnings: Vec::new(),
        };
        for el in doc.root.children.iter().filter(|c| c.tag == "compiler") {
            b.read_compiler(el)?;
        }
        for el in doc.root.children.iter().filter(|c| c.tag == "default") {
            b.read_default(el, None)?;
        }
        for asset in doc.root.children.iter().filter(|c| c.tag == "asset") {
            for mesh in asset.children.iter().filter(|c| c.tag == "mesh") {
                // MuJoCo names an unnamed mesh after its file, without directory or extension.
                let name = match (mesh.attr("name"), mesh.attr("file")) {
                    (Some(n), _) => n.to_string(),
                    (None, Some(f)) => Path::new(f)
                        .file_stem()
                        .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
                    (None, None) => continue,
                };
                if b.meshes.insert(name.clone(), mesh).is_some() {
                    return Err(b.err(mesh, format!("repeated mesh name '{name}'")));
                }
            }
        }
        Ok(b)
    }

    // ---- attribute parsing ----------------------------------------------

    fn err(&self, el: &Element, msg: impl std::fmt::Display) -> RmpError {
        parse_error(format!("{}: <{}>: {msg}", self.doc.locate(el), el.tag))
    }

    /// The numbers of attribute `key` (value `text`) of `el`, `min..=max` of them, finite.
    fn numbers(&self, el: &Element, key: &str, text: &str, min: usize, max: usize) -> Result<Vec<f64>> {
        let mut out = Vec::new();
        for word in text.split_whitespace() {
            let x: f64 = word
                .parse()
                .map_err(|_| self.err(el, format!("attribute '{key}': '{word}' is not a number")))?;
            if !x.is_finite() {
                return Err(self.err(el, format!("attribute '{key}': '{word}' is not finite")));
            }
            out.push(x);
        }
        if out.len() < min || out.len() > max {
            let want = if min == max {
                format!("{min}")
            } else {
                format!("{min} to {max}")
            };
            return Err(self.err(el, format!("attribute '{key}' needs {want} numbers, got '{text}'")));
        }
        Ok(out)
    }

    fn vec3(&self, el: &Element, key: &str, text: Option<&str>, default: Vector3<f64>) -> Result<Vector3<f64>> {
        match text {
            None => Ok(default),
            Some(t) => {
                let v = self.numbers(el, key, t, 3, 3)?;
                Ok(Vector3::new(v[0], v[1], v[2]))
            }
        }
    }

    fn scalar(&self, el: &Element, key: &str, text: Option<&str>) -> Result<Option<f64>> {
        text.map(|t| self.numbers(el, key, t, 1, 1).map(|v| v[0])).transpose()
    }

    fn boolean(&self, el: &Element, key: &str, text: &str) -> Result<bool> {
        match text {
            "true" => Ok(true),
            "false" => Ok(false),
            other => Err(self.err(
                el,
                format!("attribute '{key}' must be 'true' or 'false', got '{other}'"),
            )),
        }
    }

    fn angle(&self, x: f64) -> f64 {
        if self.compiler.degree {
            x.to_radians()
        } else {
            x
        }
    }

    /// The rotation given by one of `quat`, `axisangle`, `euler`, `xyaxes`,
    /// `zaxis` (MuJoCo's `ResolveOrientation`); the element's own attributes
    /// win over its class's.
    fn orientation(&self, spec: Spec<'_>) -> Result<Matrix3<f64>> {
        let el = spec.el;
        let own: Vec<&str> = ORIENTATIONS.iter().copied().filter(|k| el.attr(k).is_some()).collect();
        let (key, text) = match own.as_slice() {
            [k] => (*k, el.attr(k).unwrap_or_default()),
            [] => {
                let inherited: Vec<(&str, &str)> = ORIENTATIONS
                    .iter()
                    .filter_map(|k| spec.class.iter().find(|(a, _)| a == k).map(|(_, v)| (*k, v.as_str())))
                    .collect();
                match inherited.as_slice() {
                    [] => return Ok(Matrix3::identity()),
                    [(k, v)] => (*k, *v),
                    _ => return Err(self.err(el, "its default class gives several orientations")),
                }
            }
            many => return Err(self.err(el, format!("several orientations given ({})", many.join(", ")))),
        };
        match key {
            "quat" => {
                let q = self.numbers(el, key, text, 4, 4)?;
                let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
                if n < MJ_EPS {
                    return Err(self.err(el, "quat is zero"));
                }
                Ok(quat_matrix(q[0] / n, q[1] / n, q[2] / n, q[3] / n))
            }
            "axisangle" => {
                let a = self.numbers(el, key, text, 4, 4)?;
                let axis = Vector3::new(a[0], a[1], a[2]);
                if axis.norm() < MJ_EPS {
                    return Err(self.err(el, "axisangle too small"));
                }
                let r = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), self.angle(a[3]));
                Ok(*r.to_rotation_matrix().matrix())
            }
            "euler" => {
                let e = self.numbers(el, key, text, 3, 3)?;
                let mut q = UnitQuaternion::identity();
                for (k, &c) in self.compiler.eulerseq.iter().enumerate() {
                    let axis = match c.to_ascii_lowercase() {
                        b'x' => Vector3::x_axis(),
                        b'y' => Vector3::y_axis(),
                        _ => Vector3::z_axis(),
                    };
                    let r = UnitQuaternion::from_axis_angle(&axis, self.angle(e[k]));
                    // Lower case: moving axes (post-multiply); upper case: fixed axes.
                    q = if c.is_ascii_lowercase() { q * r } else { r * q };
                }
                Ok(*q.to_rotation_matrix().matrix())
            }
            "xyaxes" => {
                let v = self.numbers(el, key, text, 6, 6)?;
                let x = Vector3::new(v[0], v[1], v[2]);
                if x.norm() < MJ_EPS {
                    return Err(self.err(el, "xaxis too small"));
                }
                let x = x.normalize();
                let y = Vector3::new(v[3], v[4], v[5]);
                let y = y - x * x.dot(&y);
                if y.norm() < MJ_EPS {
                    return Err(self.err(el, "yaxis too small"));
                }
                let y = y.normalize();
                Ok(Matrix3::from_columns(&[x, y, x.cross(&y)]))
            }
            _ => {
                let z = self.vec3(el, key, Some(text), Vector3::zeros())?;
                if z.norm() < MJ_EPS {
                    return Err(self.err(el, "zaxis too small"));
                }
                Ok(z_to(&z))
            }
        }
    }

    /// `pos` and orientation of an element.
    fn pose(&self, spec: Spec<'_>) -> Result<Se3> {
        let p = self.vec3(spec.el, "pos", spec.get("pos"), Vector3::zeros())?;
        Ok(Se3::new(self.orientation(spec)?, p))
    }

    /// The pose of a geom or site with `fromto`: centred between the points,
    /// its z axis along `from - to`; and the half length.
    fn fromto(&self, spec: Spec<'_>, text: &str) -> Result<(Se3, f64)> {
        let el = spec.el;
        let v = self.numbers(el, "fromto", text, 6, 6)?;
        let pos = self.vec3(el, "pos", spec.get("pos"), Vector3::zeros())?;
        if pos != Vector3::zeros() {
            return Err(self.err(el, "both pos and fromto given"));
        }
        let (a, b) = (Vector3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]));
        let half = (a - b).norm() / 2.0;
        if half < MJ_EPS {
            return Err(self.err(el, "fromto points too close"));
        }
        Ok((Se3::new(z_to(&(a - b)), (a + b) / 2.0), half))
    }

    // ---- compiler and defaults --------------------------------------------

    fn read_compiler(&mut self, el: &Element) -> Result<()> {
        for (key, value) in &el.attrs {
            let v = value.as_str();
            match key.as_str() {
                "angle" => {
                    self.compiler.degree = match v {
                        "degree" => true,
                        "radian" => false,
                        _ => return Err(self.err(el, format!("angle must be 'degree' or 'radian', got '{v}'"))),
                    }
                }
                "coordinate" if v != "local" => {
                    return Err(self.err(el, "coordinate='global' is not supported (MuJoCo removed it in 2.3.3)"))
                }
                "eulerseq" => {
                    let b = v.as_bytes();
                    if b.len() != 3 || !b.iter().all(|c| b"xyzXYZ".contains(c)) {
                        return Err(self.err(el, format!("eulerseq must be 3 of x, y, z, X, Y, Z; got '{v}'")));
                    }
                    self.compiler.eulerseq = [b[0], b[1], b[2]];
                }
                "inertiafromgeom" => {
                    self.compiler.from_geom = match v {
                        "true" => FromGeom::True,
                        "false" => FromGeom::False,
                        "auto" => FromGeom::Auto,
                        _ => {
                            return Err(self.err(el, format!("inertiafromgeom must be true, false or auto; got '{v}'")))
                        }
                    }
                }
                "inertiagrouprange" => {
                    let r = self.numbers(el, key, v, 2, 2)?;
                    if r.iter().any(|x| x.fract() != 0.0) {
                        return Err(self.err(el, format!("inertiagrouprange must be two integers, got '{v}'")));
                    }
                    self.compiler.group_range = (r[0] as i64, r[1] as i64);
                }
                "balanceinertia" => self.compiler.bounds.balanceinertia = self.boolean(el, key, v)?,
                "autolimits" => self.compiler.autolimits = self.boolean(el, key, v)?,
                "alignfree" => self.compiler.alignfree = self.boolean(el, key, v)?,
                "boundmass" => self.compiler.bounds.boundmass = self.numbers(el, key, v, 1, 1)?[0],
                "boundinertia" => self.compiler.bounds.boundinertia = self.numbers(el, key, v, 1, 1)?[0],
                "settotalmass" => self.compiler.settotalmass = self.numbers(el, key, v, 1, 1)?[0],
                "meshdir" => self.compiler.meshdir = Some(v.to_string()),
                "assetdir" => self.compiler.assetdir = Some(v.to_string()),
                _ => {}
            }
        }
        Ok(())
    }

    /// Reads a `<default>` element (a class inheriting `parent`'s attributes).
    fn read_default(&mut self, el: &Element, parent: Option<&Class>) -> Result<()> {
        let name = match (el.attr("class"), parent) {
            (Some(c), _) => c.to_string(),
            (None, None) => "main".to_string(),
            (None, Some(_)) => return Err(self.err(el, "a nested <default> needs a 'class'")),
        };
        let mut class = match parent {
            Some(p) => p.clone(),
            None => self.classes.get(&name).cloned().unwrap_or_default(),
        };
        if parent.is_some() && self.classes.contains_key(&name) {
            return Err(self.err(el, format!("default class '{name}' is defined twice")));
        }
        for child in &el.children {
            let target = match child.tag.as_str() {
                "joint" => &mut class.joint,
                "geom" => &mut class.geom,
                "site" => &mut class.site,
                "mesh" => &mut class.mesh,
                "motor" => &mut class.motor,
                _ => continue,
            };
            for (k, v) in &child.attrs {
                match target.iter_mut().find(|(a, _)| a == k) {
                    // MuJoCo reads a partial `size` over the inherited one, entry by entry.
                    Some(slot) if k == "size" => slot.1 = merge_words(&slot.1, v),
                    Some(slot) => slot.1 = v.clone(),
                    None => target.push((k.clone(), v.clone())),
                }
            }
        }
        self.classes.insert(name, class.clone());
        for child in el.children.iter().filter(|c| c.tag == "default") {
            self.read_default(child, Some(&class))?;
        }
        Ok(())
    }

    /// `el` with the defaults of its class (its `class`, else `childclass`, else "main").
    fn spec<'a>(
        &'a self,
        el: &'a Element,
        childclass: Option<&'a str>,
        pick: fn(&Class) -> &Attrs,
    ) -> Result<Spec<'a>> {
        let name = el.attr("class").or(childclass).unwrap_or("main");
        let class = self
            .classes
            .get(name)
            .ok_or_else(|| self.err(el, format!("unknown default class '{name}'")))?;
        Ok(Spec { el, class: pick(class) })
    }

    // ---- the body tree ----------------------------------------------------

    /// Gathers what `el` holds, descending into `<frame>`s.
    fn collect(
        &self,
        el: &'d Element,
        prefix: Se3,
        childclass: Option<&'d str>,
        in_frame: bool,
        out: &mut Contents<'d>,
    ) -> Result<()> {
        for child in &el.children {
            match child.tag.as_str() {
                "body" => out.bodies.push((prefix, child, childclass)),
                "geom" => out.geoms.push((prefix, child, childclass)),
                "site" => out.sites.push((prefix, child, childclass)),
                "joint" | "freejoint" | "inertial" if in_frame => {
                    return Err(self.err(child, "not allowed inside a <frame>"));
                }
                "joint" | "freejoint" => out.joints.push((child, childclass)),
                "inertial" if out.inertial.is_some() => {
                    return Err(self.err(child, "a body has at most one <inertial>"));
                }
                "inertial" => out.inertial = Some(child),
                "frame" => {
                    let pose = self.pose(Spec { el: child, class: &[] })?;
                    let cc = child.attr("childclass").or(childclass);
                    self.collect(child, prefix * pose, cc, true, out)?;
                }
                tag @ ("replicate" | "attach" | "composite" | "flexcomp") => {
                    return Err(invalid(format!(
                        "{}: <{tag}> is not supported; expand it into plain bodies first (e.g. save the model \
                         with MuJoCo's mj_saveLastXML)",
                        self.doc.locate(child)
                    )));
                }
                _ => {}
            }
        }
        Ok(())
    }

    fn joint_kind(&self, el: &Element, childclass: Option<&str>) -> Result<JointKind> {
        if el.tag == "freejoint" {
            return Ok(JointKind::Free);
        }
        let spec = self.spec(el, childclass, |c| &c.joint)?;
        match spec.get("type").unwrap_or("hinge") {
            "hinge" => Ok(JointKind::Hinge),
            "slide" => Ok(JointKind::Slide),
            "free" => Ok(JointKind::Free),
            "ball" => Ok(JointKind::Ball),
            other => Err(self.err(el, format!("unknown joint type '{other}'"))),
        }
    }

    /// Parses a joint, giving it MuJoCo's next joint id.
    fn joint(&mut self, el: &Element, childclass: Option<&str>) -> Result<MjJoint> {
        let id = self.mj_joints;
        self.mj_joints += 1;
        let name = el.attr("name").map_or_else(|| format!("joint{id}"), str::to_string);
        if !self.joint_names.insert(name.clone()) {
            return Err(invalid(format!(
                "{}: duplicate joint name '{name}'",
                self.doc.locate(el)
            )));
        }
        let kind = self.joint_kind(el, childclass)?;
        let unlimited = (f64::NEG_INFINITY, f64::INFINITY);
        if kind == JointKind::Free {
            return Ok(MjJoint {
                name,
                kind,
                pos: Vector3::zeros(),
                axis: Vector3::z(),
                lower: unlimited.0,
                upper: unlimited.1,
            });
        }
        let spec = self.spec(el, childclass, |c| &c.joint)?;
        let pos = self.vec3(el, "pos", spec.get("pos"), Vector3::zeros())?;
        let range = match spec.get("range") {
            Some(t) => self.numbers(el, "range", t, 2, 2)?,
            None => vec![0.0, 0.0],
        };
        let has_range = !(range[0] == 0.0 && range[1] == 0.0);
        let limited = match spec.get("limited").unwrap_or("auto") {
            "true" => true,
            "false" => false,
            "auto" => {
                if !self.compiler.autolimits && has_range {
                    return Err(self.err(
                        el,
                        format!("joint '{name}' has a range but not 'limited', and <compiler autolimits> is false"),
                    ));
                }
                range[0] < range[1]
            }
            other => return Err(self.err(el, format!("limited must be true, false or auto; got '{other}'"))),
        };
        if kind == JointKind::Ball {
            // MuJoCo ignores a ball joint's axis and ref (its qpos0 is the
            // identity); its range is `0` and the largest rotation angle.
            let max_angle = if limited {
                if range[0] != 0.0 {
                    return Err(self.err(el, format!("joint '{name}': range[0] should be 0 in a ball joint")));
                }
                let angle = self.angle(range[1]);
                if angle < 0.0 {
                    return Err(self.err(
                        el,
                        format!("joint '{name}': a ball joint's range[1], its largest rotation angle, is negative"),
                    ));
                }
                angle
            } else {
                f64::INFINITY
            };
            return Ok(MjJoint {
                name,
                kind,
                pos,
                axis: Vector3::z(),
                lower: 0.0,
                upper: max_angle,
            });
        }
        let axis = self.vec3(el, "axis", spec.get("axis"), Vector3::z())?;
        if axis.norm() < MJ_EPS {
            return Err(self.err(el, format!("joint '{name}' has a zero axis")));
        }
        let to_q = |x: f64| {
            if kind == JointKind::Hinge {
                self.angle(x)
            } else {
                x
            }
        };
        let reference = to_q(self.scalar(el, "ref", spec.get("ref"))?.unwrap_or(0.0));
        let (lower, upper) = if limited {
            if range[0] >= range[1] {
                return Err(self.err(el, format!("joint '{name}': range[0] should be smaller than range[1]")));
            }
            (to_q(range[0]) - reference, to_q(range[1]) - reference)
        } else {
            unlimited
        };
        Ok(MjJoint {
            name,
            kind,
            pos,
            axis: axis.normalize(),
            lower,
            upper,
        })
    }

    /// Adds a frame named `name` for a body or a site. MuJoCo keeps bodies
    /// and sites in separate name spaces, rmp's frames share one: a body
    /// keeps its name, and a site named like a body (whichever comes first)
    /// becomes `site:<name>`.
    fn add_frame(&mut self, name: String, of: FrameOf, frame: Frame, el: &Element) -> Result<()> {
        let used_twice =
            |what: &str, name: &str| invalid(format!("{}: {what} name '{name}' is used twice", self.doc.locate(el)));
        let name = match (self.frame_names.get(&name).copied(), of) {
            (None, _) => name,
            (Some((_, FrameOf::Body)), FrameOf::Body) => return Err(used_twice("body", &name)),
            (Some((_, FrameOf::Site)), FrameOf::Site) => return Err(used_twice("site", &name)),
            (Some((_, FrameOf::Body)), FrameOf::Site) => format!("site:{name}"),
            (Some((site, FrameOf::Site)), FrameOf::Body) => {
                // A site took the name of a body defined after it (an unnamed
                // body's `body<id>`, or a child body's name): it moves aside.
                let renamed = format!("site:{name}");
                if self.frame_names.contains_key(&renamed) {
                    return Err(used_twice("site", &renamed));
                }
                self.frames[site].name.clone_from(&renamed);
                self.frame_names.insert(renamed, (site, FrameOf::Site));
                name
            }
        };
        if of == FrameOf::Site && self.frame_names.contains_key(&name) {
            return Err(used_twice("site", &name));
        }
        self.frame_names.insert(name.clone(), (self.frames.len(), of));
        self.frames.push(Frame { name, ..frame });
        Ok(())
    }

    fn run(mut self) -> Result<Model> {
        let doc = self.doc;
        let mut world = Contents::default();
        for wb in doc.root.children.iter().filter(|c| c.tag == "worldbody") {
            self.collect(wb, Se3::identity(), wb.attr("childclass"), false, &mut world)?;
        }
        if let Some((j, _)) = world.joints.first() {
            return Err(self.err(j, "the worldbody cannot have joints"));
        }
        if let Some(i) = world.inertial {
            return Err(self.err(i, "the worldbody cannot have inertia"));
        }
        if world.bodies.is_empty() {
            return Err(invalid(format!("{}: the worldbody has no bodies", doc.files[0])));
        }
        let name = doc.root.attr("model").unwrap_or("MuJoCo Model").to_string();

        // The base: the single top-level body if it has a free joint or no joint;
        // the robot's free body beside other free bodies and static ones; else the world.
        let mut own_kinds = Vec::with_capacity(world.bodies.len());
        for (_, el, cc) in &world.bodies {
            let cc = el.attr("childclass").or(*cc);
            let mut contents = Contents::default();
            self.collect(el, Se3::identity(), cc, false, &mut contents)?;
            let mut kinds = Vec::new();
            for (j, jc) in &contents.joints {
                kinds.push(self.joint_kind(j, *jc)?);
            }
            own_kinds.push(kinds);
        }
        let free: Vec<usize> = (0..own_kinds.len())
            .filter(|&k| own_kinds[k] == [JointKind::Free])
            .collect();
        let others_static = (0..world.bodies.len()).all(|o| free.contains(&o) || !has_joints(world.bodies[o].1));
        let root = match own_kinds.as_slice() {
            [kinds] if kinds.is_empty() => Some((0, BaseKind::Fixed)),
            _ if !free.is_empty() && others_static => Some((robot_among(&free, &world.bodies), BaseKind::Floating)),
            _ => None,
        };
        let base_kind = match root {
            Some((k, kind)) => {
                let mut left_out = Vec::new();
                for (o, (_, el, cc)) in world.bodies.iter().enumerate() {
                    if o == k {
                        if kind == BaseKind::Floating {
                            self.check_no_free_alignment(el)?;
                        }
                        self.walk_body(el, None, Se3::identity(), *cc)?;
                    } else {
                        if free.contains(&o) {
                            let name = el
                                .attr("name")
                                .map_or_else(|| format!("body{}", self.mj_bodies), str::to_string);
                            left_out.push((name, count_bodies(el), *el));
                        }
                        // Static scenery and other free bodies beside the floating robot:
                        // not part of it, but they still take MuJoCo body and joint ids.
                        self.mj_bodies += count_bodies(el);
                        self.mj_joints += count_joints(el);
                    }
                }
                self.leave_out_free_bodies(left_out)?;
                kind
            }
            None => {
                self.bodies.push(root_body("world".into(), String::new()));
                self.add_frame("world".into(), FrameOf::Body, frame(0, Se3::identity()), &doc.root)?;
                for (prefix, site, cc) in &world.sites {
                    self.site(site, *cc, 0, prefix)?;
                }
                for (prefix, el, cc) in &world.bodies {
                    self.walk_body(el, Some(0), *prefix, *cc)?;
                }
                BaseKind::Fixed
            }
        };

        let total: f64 = self.bodies.iter().map(|b| b.inertia.mass).sum();
        if !total.is_finite() {
            return Err(RmpError::NonPhysicalInertia(format!(
                "the total mass ({total}) overflows"
            )));
        }
        if self.compiler.settotalmass > 0.0 {
            if total <= 0.0 {
                return Err(RmpError::NonPhysicalInertia(
                    "<compiler settotalmass> cannot scale a model without mass".into(),
                ));
            }
            let k = self.compiler.settotalmass / total;
            for b in &mut self.bodies {
                b.inertia = inertia::scaled(&b.inertia, k);
            }
        }
        self.read_motors()?;
        let mut model = Model::assemble(name, base_kind, self.bodies, self.joints, self.frames);
        model.set_ball_max_angles(self.ball_max_angles);
        for w in self.warnings {
            model.push_warning(w);
        }
        Ok(model)
    }

    /// The effort limits of the joints that `<motor>` actuators drive: the
    /// actuator force is the control (a motor's gain is 1) clamped to
    /// `forcerange` when force-limited, the control within `ctrlrange` when
    /// control-limited, and the joint torque `gear` times it, so
    /// `effort = |gear| min(max|forcerange|, max|ctrlrange|)` over the limits
    /// that apply (MuJoCo's `actuator_forcerange`, `actuator_ctrlrange`,
    /// `actuator_gear`); a joint without a limited motor stays unbounded.
    fn read_motors(&mut self) -> Result<()> {
        let doc = self.doc;
        for actuator in doc.root.children.iter().filter(|c| c.tag == "actuator") {
            for motor in actuator.children.iter().filter(|c| c.tag == "motor") {
                let spec = self.spec(motor, None, |c| &c.motor)?;
                let Some(joint) = spec.get("joint").map(str::to_string) else {
                    continue; // a tendon's or a site's motor drives no joint of q
                };
                let gear = match spec.get("gear") {
                    Some(t) => self.numbers(motor, "gear", t, 1, 6)?[0],
                    None => 1.0,
                };
                let mut bound = f64::INFINITY;
                for (key, limited) in [("forcerange", "forcelimited"), ("ctrlrange", "ctrllimited")] {
                    if let Some(range) = self.actuator_range(motor, &spec, key, limited)? {
                        bound = bound.min(range[0].abs().max(range[1].abs()));
                    }
                }
                let effort = gear.abs() * bound;
                if let Some(j) = self.joints.iter_mut().find(|j| j.name == joint) {
                    j.effort = if effort > 0.0 { effort } else { f64::INFINITY };
                }
            }
        }
        Ok(())
    }

    /// A motor's `forcerange` or `ctrlrange` when it applies: `*limited`
    /// true, or "auto" (the default) with a range given and `<compiler
    /// autolimits>` on.
    fn actuator_range(&self, el: &Element, spec: &Spec<'_>, key: &str, limited: &str) -> Result<Option<[f64; 2]>> {
        let range = match spec.get(key) {
            Some(t) => {
                let r = self.numbers(el, key, t, 2, 2)?;
                [r[0], r[1]]
            }
            None => [0.0, 0.0],
        };
        let given = range != [0.0, 0.0];
        let applies = match spec.get(limited).unwrap_or("auto") {
            "true" => true,
            "false" => false,
            "auto" => {
                if !self.compiler.autolimits && given {
                    return Err(self.err(
                        el,
                        format!("a motor has a {key} but not '{limited}', and <compiler autolimits> is false"),
                    ));
                }
                given
            }
            other => return Err(self.err(el, format!("{limited} must be true, false or auto; got '{other}'"))),
        };
        if applies && range[0] > range[1] {
            return Err(self.err(el, format!("{key}[0] should not be larger than {key}[1]")));
        }
        Ok(applies.then_some(range))
    }

    /// The free top-level bodies `left_out` beside the robot (props such as a
    /// ball; each with its name and its number of bodies): left out of the
    /// model with a warning naming each, or refused when strict.
    fn leave_out_free_bodies(&mut self, left_out: Vec<(String, usize, &Element)>) -> Result<()> {
        let robot = self.bodies[0].name.clone();
        for (name, count, el) in left_out {
            let message = format!(
                "a free body beside the robot (the free body '{robot}', the one with the most bodies): \
                 left out of the model with its {count} bod{}; rmp models one robot",
                if count == 1 { "y" } else { "ies" }
            );
            if self.strict {
                return Err(invalid(format!("{}: body '{name}': {message}", self.doc.locate(el))));
            }
            self.warnings.push(LoadWarning { link: name, message });
        }
        Ok(())
    }

    /// MuJoCo moves a free body without child bodies to its inertial frame when
    /// its free joint is aligned (`align="true"`, or "auto" with `<compiler
    /// alignfree="true">`), which changes what its `qpos` means: not supported.
    fn check_no_free_alignment(&self, el: &Element) -> Result<()> {
        let mut contents = Contents::default();
        self.collect(el, Se3::identity(), None, false, &mut contents)?;
        let Some((joint, _)) = contents.joints.first() else {
            return Ok(());
        };
        let aligned = match joint.attr("align").unwrap_or("auto") {
            "true" => true,
            "false" => false,
            _ => self.compiler.alignfree,
        };
        if aligned && contents.bodies.is_empty() {
            return Err(invalid(format!(
                "{}: free-joint alignment (align / <compiler alignfree>) of a body without children moves \
                 MuJoCo's body frame to its inertial frame; rmp does not support it",
                self.doc.locate(joint)
            )));
        }
        Ok(())
    }

    /// Adds body `el` (and its subtree) under rmp body `parent` (`None`: it
    /// is the base), `parent_from_frame` being the pose of its enclosing MJCF
    /// frame in `parent`'s frame.
    fn walk_body(
        &mut self,
        el: &'d Element,
        parent: Option<usize>,
        parent_from_frame: Se3,
        childclass: Option<&'d str>,
    ) -> Result<()> {
        let id = self.mj_bodies;
        self.mj_bodies += 1;
        let name = el.attr("name").map_or_else(|| format!("body{id}"), str::to_string);
        let cc = el.attr("childclass").or(childclass);
        let mut contents = Contents::default();
        self.collect(el, Se3::identity(), cc, false, &mut contents)?;
        let mut joints = Vec::with_capacity(contents.joints.len());
        for (j, jc) in &contents.joints {
            joints.push(self.joint(j, *jc)?);
        }

        let (body, body_from_mj) = match parent {
            None => {
                // The base frame is this body's frame: its placement is the base pose
                // at qpos0, an input of rmp; it is still checked.
                self.pose(Spec { el, class: &[] })?;
                let joint_name = joints.first().map(|j| j.name.clone()).unwrap_or_default();
                self.bodies.push(root_body(name.clone(), joint_name));
                (0, Se3::identity())
            }
            Some(parent) => {
                if let Some(free) = joints.iter().find(|j| j.kind == JointKind::Free) {
                    return Err(invalid(format!(
                        "{}: free joint '{}' of body '{name}': a free joint is supported only as the only joint \
                         of a top-level body whose top-level neighbours are free or have no joints (the robot is \
                         then the free body with the most bodies)",
                        self.doc.locate(el),
                        free.name
                    )));
                }
                let here = parent_from_frame * self.pose(Spec { el, class: &[] })?;
                let mut body = parent;
                let mut anchor: Option<Vector3<f64>> = None;
                let last = joints.len().saturating_sub(1);
                // MuJoCo's compiler refuses a rotation after a ball joint in one body.
                if let Some(ball) = joints.iter().position(|j| j.kind == JointKind::Ball)
                    && joints[ball + 1..]
                        .iter()
                        .any(|j| matches!(j.kind, JointKind::Hinge | JointKind::Ball))
                {
                    return Err(self.err(el, format!("ball followed by rotation in body '{name}'")));
                }
                for (k, j) in joints.into_iter().enumerate() {
                    // A hinge's or ball's rmp body sits at its anchor; a slide's anchor does not matter.
                    let p = if matches!(j.kind, JointKind::Hinge | JointKind::Ball) {
                        j.pos
                    } else {
                        Vector3::zeros()
                    };
                    let parent_from_joint = match anchor {
                        None => here * translation(p),
                        Some(prev) => translation(p - prev),
                    };
                    if j.kind == JointKind::Ball {
                        body = self.ball_bodies(j, parent_from_joint, body, &name, k == last);
                        anchor = Some(p);
                        continue;
                    }
                    let prismatic = j.kind == JointKind::Slide;
                    let screw = if prismatic {
                        stack(&Vector3::zeros(), &j.axis)
                    } else {
                        stack(&j.axis, &Vector3::zeros())
                    };
                    let index = self.bodies.len();
                    self.joints.push(Joint {
                        name: j.name.clone(),
                        body: index,
                        lower: j.lower,
                        upper: j.upper,
                        effort: f64::INFINITY,
                        velocity: f64::INFINITY,
                    });
                    self.bodies.push(Body {
                        name: if k == last {
                            name.clone()
                        } else {
                            format!("{name}/{}", j.name)
                        },
                        parent: Some(body),
                        joint_name: j.name,
                        parent_from_joint,
                        screw,
                        coordinate: JointCoordinate::Active(self.joints.len() - 1),
                        prismatic,
                        inertia: SpatialInertia::zero(),
                    });
                    body = index;
                    anchor = Some(p);
                }
                (body, anchor.map_or(here, |p| translation(-p)))
            }
        };
        if !(body_from_mj.is_finite()) {
            return Err(invalid(format!("body '{name}': its pose overflows")));
        }
        self.add_frame(name.clone(), FrameOf::Body, frame(body, body_from_mj), el)?;

        let inertia = self.body_inertia(&name, &contents)?;
        let b = &mut self.bodies[body];
        b.inertia += inertia.transformed(&body_from_mj);
        let i = &b.inertia;
        if !(i.mass.is_finite()
            && i.first_moment.iter().all(|x| x.is_finite())
            && i.rotational.iter().all(|x| x.is_finite()))
        {
            return Err(RmpError::NonPhysicalInertia(format!(
                "body '{name}': its inertia overflows"
            )));
        }

        for (prefix, site, scc) in &contents.sites {
            self.site(site, *scc, body, &(body_from_mj * *prefix))?;
        }
        for (prefix, child, ccc) in &contents.bodies {
            self.walk_body(child, Some(body), body_from_mj * *prefix, *ccc)?;
        }
        Ok(())
    }

    /// A ball joint `j` of the MJCF body `body_name`: the entries `<j>_qw,
    /// _qx, _qy, _qz` of `q` and three rmp bodies under `parent`,
    /// `<body>/<j>_wx` (turned by the quaternion, at `parent_from_joint`),
    /// `<body>/<j>_wy` and then `<body>` if `j` is the body's last joint
    /// (else `<body>/<j>`), the two welded to the first: they carry the
    /// child-frame axes x, y, z. Returns the last one's index.
    fn ball_bodies(&mut self, j: MjJoint, parent_from_joint: Se3, parent: usize, body_name: &str, last: bool) -> usize {
        let quaternion = self.joints.len();
        self.ball_max_angles.push(j.upper);
        for part in ["qw", "qx", "qy", "qz"] {
            self.joints.push(Joint {
                name: format!("{}_{part}", j.name),
                body: self.bodies.len(),
                lower: f64::NEG_INFINITY,
                upper: f64::INFINITY,
                effort: f64::INFINITY,
                velocity: f64::INFINITY,
            });
        }
        let mut body = parent;
        for (axis, part) in ["wx", "wy", "wz"].into_iter().enumerate() {
            let index = self.bodies.len();
            let joint_name = format!("{}_{part}", j.name);
            self.bodies.push(Body {
                name: match (axis, last) {
                    (2, true) => body_name.to_string(),
                    (2, false) => format!("{body_name}/{}", j.name),
                    _ => format!("{body_name}/{joint_name}"),
                },
                parent: Some(body),
                joint_name,
                parent_from_joint: if axis == 0 { parent_from_joint } else { Se3::identity() },
                screw: stack(
                    &Vector3::from_fn(|i, _| if i == axis { 1.0 } else { 0.0 }),
                    &Vector3::zeros(),
                ),
                coordinate: JointCoordinate::Ball { quaternion, axis },
                prismatic: false,
                inertia: SpatialInertia::zero(),
            });
            body = index;
        }
        body
    }

    /// A named site becomes a frame of `body` (`body_from_enclosing`: the pose
    /// of its enclosing MJCF body or frame in the rmp body).
    fn site(&mut self, el: &Element, childclass: Option<&str>, body: usize, body_from_enclosing: &Se3) -> Result<()> {
        let spec = self.spec(el, childclass, |c| &c.site)?;
        let pose = match spec.get("fromto") {
            Some(t) => self.fromto(spec, t)?.0,
            None => self.pose(spec)?,
        };
        match el.attr("name") {
            Some(name) => self.add_frame(
                name.to_string(),
                FrameOf::Site,
                frame(body, *body_from_enclosing * pose),
                el,
            ),
            None => Ok(()),
        }
    }

    /// The body's inertia about and along its MJCF body frame.
    fn body_inertia(&self, body: &str, contents: &Contents<'d>) -> Result<SpatialInertia> {
        let physical = |msg: String| RmpError::NonPhysicalInertia(format!("body '{body}': {msg}"));
        let mut inertial = match contents.inertial {
            Some(el) => Some(self.inertial(el)?),
            None => None,
        };
        let from_geom = self.compiler.from_geom;
        if from_geom == FromGeom::True || (from_geom == FromGeom::Auto && inertial.is_none()) {
            let mut geoms = Vec::new();
            for (prefix, el, cc) in &contents.geoms {
                if let Some(g) = self.geom(el, *cc, body)? {
                    geoms.push(GeomInertia {
                        pos: prefix.transform_point(&g.pos),
                        rotation: prefix.rotation * g.rotation,
                        ..g
                    });
                }
            }
            if let Some(i) = inertia::from_geoms(&geoms).map_err(physical)? {
                inertial = Some(i);
            }
        }
        inertia::finish(inertial.unwrap_or_else(Inertial::zero), &self.compiler.bounds).map_err(physical)
    }

    /// An `<inertial>` element.
    fn inertial(&self, el: &Element) -> Result<Inertial> {
        let mass = self
            .scalar(el, "mass", el.attr("mass"))?
            .ok_or_else(|| self.err(el, "needs a 'mass'"))?;
        let pos = match el.attr("pos") {
            Some(t) => self.vec3(el, "pos", Some(t), Vector3::zeros())?,
            None => return Err(self.err(el, "needs a 'pos'")),
        };
        match (el.attr("diaginertia"), el.attr("fullinertia")) {
            (Some(_), Some(_)) => Err(self.err(el, "fullinertia and diaginertia cannot both be given")),
            (None, Some(t)) => {
                if ORIENTATIONS.iter().any(|k| el.attr(k).is_some()) {
                    return Err(self.err(el, "fullinertia and an inertial orientation cannot both be given"));
                }
                let f = self.numbers(el, "fullinertia", t, 6, 6)?;
                let full = Matrix3::new(f[0], f[3], f[4], f[3], f[1], f[5], f[4], f[5], f[2]);
                Inertial::from_full(mass, pos, full).map_err(|m| self.err(el, format!("fullinertia: {m}")))
            }
            (d, None) => {
                let moments = match d {
                    Some(t) => {
                        let v = self.numbers(el, "diaginertia", t, 3, 3)?;
                        [v[0], v[1], v[2]]
                    }
                    None => [0.0; 3],
                };
                let axes = self.orientation(Spec { el, class: &[] })?;
                Ok(Inertial {
                    mass,
                    pos,
                    axes,
                    moments,
                })
            }
        }
    }

    /// A mesh geom's mass and inertia: the mesh's at the geom's density (or
    /// scaled to its `mass`), its principal frame placed at the geom's pose
    /// (MuJoCo moves the geom frame to the mesh's inertial frame).
    fn mesh_geom(&self, spec: Spec<'_>, body: &str) -> Result<GeomInertia> {
        let el = spec.el;
        let name = spec
            .get("mesh")
            .ok_or_else(|| self.err(el, format!("mesh geom of body '{body}' needs a 'mesh'")))?;
        if spec.get("fromto").is_some() {
            return Err(self.err(el, "fromto cannot be used with mesh geom"));
        }
        if spec.get("shellinertia") == Some("true") {
            return Err(self.err(
                el,
                "for mesh geoms, inertia should be specified in the mesh asset (inertia=\"shell\")",
            ));
        }
        let mesh = self.mesh_properties(el, name)?;
        let pose = self.pose(spec)?;
        let mass = match self.scalar(el, "mass", spec.get("mass"))? {
            Some(_) if mesh.measure <= MJ_EPS => 0.0,
            Some(m) => m,
            None => self.scalar(el, "density", spec.get("density"))?.unwrap_or(1000.0) * mesh.measure,
        };
        if !mass.is_finite() {
            return Err(self.err(el, "its mass overflows"));
        }
        Ok(GeomInertia {
            mass,
            pos: pose.transform_point(&mesh.com),
            rotation: pose.rotation * mesh.axes,
            moments: mesh.moments.map(|i| mass * i / mesh.measure),
        })
    }

    /// The mass properties (unit density) of the mesh asset `name`, read and
    /// computed once (`geom` is the geom using it, for messages).
    fn mesh_properties(&self, geom: &Element, name: &str) -> Result<MeshProperties> {
        if let Some(p) = self.mesh_cache.borrow().get(name) {
            return Ok(*p);
        }
        let el = *self
            .meshes
            .get(name)
            .ok_or_else(|| self.err(geom, format!("mesh '{name}': no <mesh> asset of that name")))?;
        let class_name = el.attr("class").unwrap_or("main");
        let class = self
            .classes
            .get(class_name)
            .ok_or_else(|| self.err(el, format!("unknown default class '{class_name}'")))?;
        let spec = Spec { el, class: &class.mesh };
        let kind = match spec.get("inertia").unwrap_or("legacy") {
            "legacy" => MeshInertia::Legacy,
            "exact" => MeshInertia::Exact,
            "shell" => MeshInertia::Shell,
            "convex" => {
                if spec.get("maxhullvert").is_some_and(|v| v.trim() != "-1") {
                    return Err(invalid(format!(
                        "{}: mesh '{name}': inertia=\"convex\" with maxhullvert (a simplified hull) is not supported",
                        self.doc.locate(el)
                    )));
                }
                MeshInertia::Convex
            }
            other => {
                return Err(self.err(
                    el,
                    format!("inertia must be convex, legacy, exact or shell; got '{other}'"),
                ))
            }
        };
        let refquat = match spec.get("refquat") {
            Some(t) => {
                let q = self.numbers(el, "refquat", t, 4, 4)?;
                let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
                if n < MJ_EPS {
                    return Err(self.err(el, "refquat is zero"));
                }
                quat_matrix(q[0] / n, q[1] / n, q[2] / n, q[3] / n)
            }
            None => Matrix3::identity(),
        };
        let placement = MeshPlacement {
            refpos: self.vec3(el, "refpos", spec.get("refpos"), Vector3::zeros())?,
            refrot: refquat,
            scale: self.vec3(el, "scale", spec.get("scale"), Vector3::repeat(1.0))?,
        };
        let surface = match (el.attr("file"), el.attr("vertex")) {
            (Some(_), Some(_)) => return Err(self.err(el, "a mesh takes a file or vertex data, not both")),
            (Some(file), None) => {
                let path = self.mesh_path(file);
                read_mesh_file(&path).map_err(|e| match e {
                    RmpError::MjcfParse(m) => parse_error(format!("{}: {m}", self.doc.locate(el))),
                    RmpError::Io { kind, message } => RmpError::Io {
                        kind,
                        message: format!("{}: mesh '{name}': {message}", self.doc.locate(el)),
                    },
                    other => other,
                })?
            }
            (None, Some(text)) => self.inline_mesh(el, text)?,
            (None, None) => return Err(self.err(el, format!("mesh '{name}' has neither a file nor vertex data"))),
        };
        let props = mesh::properties(&surface, &placement, kind)
            .map_err(|m| invalid(format!("{}: mesh '{name}': {m}", self.doc.locate(el))))?;
        self.mesh_cache.borrow_mut().insert(name.to_string(), props);
        Ok(props)
    }

    /// Where a mesh file is: as given if absolute, else under `meshdir` (or
    /// `assetdir`), itself relative to the main file's directory unless absolute.
    fn mesh_path(&self, file: &str) -> PathBuf {
        let file = Path::new(file);
        if file.is_absolute() {
            return file.to_path_buf();
        }
        match self.compiler.meshdir.as_ref().or(self.compiler.assetdir.as_ref()) {
            Some(dir) => self.base_dir.join(dir).join(file),
            None => self.base_dir.join(file),
        }
    }

    /// A mesh given by `vertex` (and `face`) attributes, as `f32` as MuJoCo keeps it.
    fn inline_mesh(&self, el: &Element, vertex: &str) -> Result<TriangleMesh> {
        let v = self.numbers(el, "vertex", vertex, 0, usize::MAX)?;
        if v.len() % 3 != 0 {
            return Err(self.err(el, "vertex data must be a multiple of 3"));
        }
        let vertices = v.chunks(3).map(|c| [c[0] as f32, c[1] as f32, c[2] as f32]).collect();
        let f = match el.attr("face") {
            Some(t) => self.numbers(el, "face", t, 0, usize::MAX)?,
            None => Vec::new(),
        };
        if f.len() % 3 != 0 {
            return Err(self.err(el, "face data must be a multiple of 3"));
        }
        if f.iter().any(|&i| i.fract() != 0.0 || i < 0.0 || i > u32::MAX as f64) {
            return Err(self.err(el, "face data must be vertex indices"));
        }
        let faces = f.chunks(3).map(|c| [c[0] as u32, c[1] as u32, c[2] as u32]).collect();
        Ok(TriangleMesh { vertices, faces })
    }

    /// Whether a geom is massless by its attributes alone (`mass="0"`, or no
    /// `mass` and `density="0"`), as `mjCGeom::Compile` decides before it
    /// looks at the geom's shape or mesh; negative values are errors.
    fn zero_mass(&self, spec: Spec<'_>) -> Result<bool> {
        let negative = || self.err(spec.el, "mass, inertia or density are negative");
        match self.scalar(spec.el, "mass", spec.get("mass"))? {
            Some(m) if m < 0.0 => Err(negative()),
            Some(m) => Ok(m == 0.0),
            None => match self.scalar(spec.el, "density", spec.get("density"))? {
                Some(d) if d < 0.0 => Err(negative()),
                Some(d) => Ok(d == 0.0),
                None => Ok(false),
            },
        }
    }

    /// A geom's mass and inertia (MuJoCo's `mjCGeom::Compile`), in the frame
    /// of its enclosing body or frame; `None` when it does not count
    /// (`group` outside `inertiagrouprange`, or massless: then neither its
    /// shape nor its mesh is read).
    fn geom(&self, el: &Element, childclass: Option<&str>, body: &str) -> Result<Option<GeomInertia>> {
        let spec = self.spec(el, childclass, |c| &c.geom)?;
        let group = match self.scalar(el, "group", spec.get("group"))? {
            Some(g) if g.fract() != 0.0 => return Err(self.err(el, "group must be an integer")),
            Some(g) => g as i64,
            None => 0,
        };
        if group < self.compiler.group_range.0 || group > self.compiler.group_range.1 {
            return Ok(None);
        }
        if self.zero_mass(spec)? {
            // MuJoCo gives it no mass whatever its shape or mesh: nothing to read.
            return Ok(None);
        }
        let kind = spec.get("type").unwrap_or("sphere");
        let shape = match kind {
            "sphere" => Shape::Sphere,
            "capsule" => Shape::Capsule,
            "cylinder" => Shape::Cylinder,
            "ellipsoid" => Shape::Ellipsoid,
            "box" => Shape::Box,
            "plane" => return Ok(None),
            "mesh" => return self.mesh_geom(spec, body).map(Some),
            "hfield" | "sdf" => {
                let geom = el
                    .attr("name")
                    .map_or_else(|| "(unnamed)".to_string(), |n| format!("'{n}'"));
                return Err(invalid(format!(
                    "{}: geom {geom} of body '{body}' is a {kind}: rmp cannot compute a {kind}'s inertia; give \
                     the body an <inertial> (or put the geom in a group outside <compiler inertiagrouprange>)",
                    self.doc.locate(el)
                )));
            }
            other => return Err(self.err(el, format!("unknown geom type '{other}'"))),
        };
        if let Some(mesh) = spec.get("mesh") {
            // MuJoCo fits the primitive to the mesh (its size and pose come from the mesh).
            return Err(invalid(format!(
                "{}: a {kind} geom of body '{body}' is fitted to mesh '{mesh}': rmp does not fit primitives to meshes; give \
                 the body an <inertial> (or put the geom in a group outside <compiler inertiagrouprange>)",
                self.doc.locate(el)
            )));
        }
        // Sizes: the class's, overridden entry by entry by the element's.
        let mut size = [0.0; 3];
        for text in [
            spec.class.iter().find(|(k, _)| k == "size").map(|(_, v)| v.as_str()),
            el.attr("size"),
        ]
        .into_iter()
        .flatten()
        {
            for (k, x) in self.numbers(el, "size", text, 1, 3)?.into_iter().enumerate() {
                size[k] = x;
            }
        }
        let pose = match spec.get("fromto") {
            Some(t) => {
                if shape == Shape::Sphere {
                    return Err(self.err(el, "fromto requires capsule, cylinder, box or ellipsoid"));
                }
                let (pose, half) = self.fromto(spec, t)?;
                if matches!(shape, Shape::Ellipsoid | Shape::Box) {
                    size = [size[0], size[0], half];
                } else {
                    size[1] = half;
                }
                pose
            }
            None => self.pose(spec)?,
        };
        let needed = match shape {
            Shape::Sphere => 1,
            Shape::Capsule | Shape::Cylinder => 2,
            Shape::Ellipsoid | Shape::Box => 3,
        };
        if let Some(k) = (0..needed).find(|&k| size[k] <= 0.0) {
            return Err(self.err(el, format!("size {k} of a {kind} geom must be positive")));
        }
        let shell = match spec.get("shellinertia") {
            Some(t) => self.boolean(el, "shellinertia", t)?,
            None => false,
        };
        let volume = inertia::measure(shape, size, shell);
        // Neither is negative nor zero (`zero_mass`).
        let mass = match self.scalar(el, "mass", spec.get("mass"))? {
            Some(_) if volume <= MJ_EPS => 0.0,
            Some(m) => m,
            None => self.scalar(el, "density", spec.get("density"))?.unwrap_or(1000.0) * volume,
        };
        if !mass.is_finite() {
            return Err(self.err(el, "its mass overflows"));
        }
        Ok(Some(GeomInertia {
            mass,
            pos: pose.translation,
            rotation: pose.rotation,
            moments: inertia::moments(shape, size, shell, mass),
        }))
    }
}

/// Whether a body's subtree has a joint.
fn has_joints(el: &Element) -> bool {
    el.children.iter().any(|c| match c.tag.as_str() {
        "joint" | "freejoint" => true,
        "body" | "frame" => has_joints(c),
        _ => false,
    })
}

/// The number of joints (free ones included) in a body's subtree.
fn count_joints(el: &Element) -> usize {
    el.children
        .iter()
        .map(|c| match c.tag.as_str() {
            "joint" | "freejoint" => 1,
            "body" | "frame" => count_joints(c),
            _ => 0,
        })
        .sum()
}

/// The robot among the free top-level bodies `free` (indices into `bodies`):
/// the one with the most bodies in its subtree, the first in document order
/// of those.
fn robot_among(free: &[usize], bodies: &[(Se3, &Element, Option<&str>)]) -> usize {
    let mut best = free[0];
    for &k in &free[1..] {
        if count_bodies(bodies[k].1) > count_bodies(bodies[best].1) {
            best = k;
        }
    }
    best
}

/// The number of bodies in a body's subtree, itself included.
fn count_bodies(el: &Element) -> usize {
    let below: usize = el
        .children
        .iter()
        .map(|c| match c.tag.as_str() {
            "body" => count_bodies(c),
            "frame" => count_bodies(c) - 1,
            _ => 0,
        })
        .sum();
    below + usize::from(el.tag == "body")
}

/// `over`'s words replacing the first ones of `base`'s.
fn merge_words(base: &str, over: &str) -> String {
    let over: Vec<&str> = over.split_whitespace().collect();
    let rest = base.split_whitespace().skip(over.len());
    over.iter().copied().chain(rest).collect::<Vec<_>>().join(" ")
}

/// What gave a frame its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FrameOf {
    Body,
    Site,
}

/// An unnamed frame of rmp body `body` (the name is set by `add_frame`).
fn frame(body: usize, body_from_frame: Se3) -> Frame {
    Frame {
        name: String::new(),
        body,
        body_from_frame,
    }
}

fn root_body(name: String, joint_name: String) -> Body {
    Body {
        name,
        parent: None,
        joint_name,
        parent_from_joint: Se3::identity(),
        screw: Default::default(),
        coordinate: JointCoordinate::Root,
        prismatic: false,
        inertia: SpatialInertia::zero(),
    }
}
