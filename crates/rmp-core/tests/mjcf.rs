//! MJCF parsing details: every orientation form against hand-derived
//! rotations, defaults and `childclass`, `<include>`, geom inertia against
//! closed forms and numeric integration, the joint chain of a multi-joint
//! body, and clear errors. (MuJoCo itself is the oracle of the Python suite,
//! `crates/rmp-py/tests/test_mjcf.py`.)

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Matrix3, Vector3};
use rmp_core::algorithm::{forward_kinematics, frame_pose};
use rmp_core::model::{robot_format, RobotFormat, MAX_INCLUDES, MAX_INCLUDE_DEPTH};
use rmp_core::{BaseKind, Model, RmpError, Se3, Workspace};

fn load(xml: &str) -> Model {
    Model::from_mjcf_str(xml, ".").unwrap_or_else(|e| panic!("{e}\n{xml}"))
}

fn load_err(xml: &str) -> RmpError {
    Model::from_mjcf_str(xml, ".").expect_err("should fail")
}

fn world(body: &str) -> String {
    format!("<mujoco><worldbody>{body}</worldbody></mujoco>")
}

fn frame<'m>(model: &'m Model, name: &str) -> &'m rmp_core::model::Frame {
    &model.frames()[model.frame_id(name).unwrap()]
}

fn assert_mat(a: &Matrix3<f64>, b: &Matrix3<f64>, what: &str) {
    assert!((a - b).abs().max() < 1e-12, "{what}: got {a}, want {b}");
}

fn rx(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn ry(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rz(t: f64) -> Matrix3<f64> {
    let (s, c) = t.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// A site on a fixed root body, in the given compiler settings.
fn site_rotation(compiler: &str, orientation: &str) -> Matrix3<f64> {
    let xml = format!(
        r#"<mujoco>{compiler}<worldbody><body name="b"><geom size="0.1"/><site name="s" {orientation}/></body></worldbody></mujoco>"#
    );
    frame(&load(&xml), "s").body_from_frame.rotation
}

#[test]
fn every_orientation_form() {
    let deg = "";
    let rad = r#"<compiler angle="radian"/>"#;
    let cases: Vec<(&str, &str, Matrix3<f64>)> = vec![
        // quat is w x y z, normalised
        (deg, r#"quat="0 1 0 0""#, rx(PI)),
        (deg, r#"quat="2 0 0 2""#, rz(FRAC_PI_2)),
        // axisangle: degrees by default, radians when told; the axis is normalised
        (deg, r#"axisangle="0 0 3 90""#, rz(FRAC_PI_2)),
        (rad, r#"axisangle="0 1 0 0.3""#, ry(0.3)),
        // euler: default sequence xyz, moving axes: R = Rx(a) Ry(b) Rz(c)
        (deg, r#"euler="90 0 0""#, rx(FRAC_PI_2)),
        (rad, r#"euler="0.1 0.2 0.3""#, rx(0.1) * ry(0.2) * rz(0.3)),
        // xyaxes: columns x, y (orthogonalised), x cross y
        (deg, r#"xyaxes="0 1 0 -1 0 0""#, rz(FRAC_PI_2)),
        (deg, r#"xyaxes="2 0 0 1 1 0""#, Matrix3::identity()),
        // zaxis: the minimal rotation taking e_z to it; a half turn about x for -e_z
        (deg, r#"zaxis="1 0 0""#, ry(FRAC_PI_2)),
        (deg, r#"zaxis="0 0 -2""#, rx(PI)),
        (deg, r#"zaxis="0 -1 1""#, rx(PI / 4.0)),
        // fromto: z along from - to
        (deg, r#"fromto="0 0 1 0 0 0""#, Matrix3::identity()),
    ];
    for (compiler, orientation, want) in cases {
        assert_mat(&site_rotation(compiler, orientation), &want, orientation);
    }
}

#[test]
fn euler_sequences() {
    let (a, b, c) = (0.1, 0.2, 0.3);
    let e = r#"euler="0.1 0.2 0.3""#;
    let seq = |s: &str| format!(r#"<compiler angle="radian" eulerseq="{s}"/>"#);
    // lower case: moving (intrinsic) axes, post-multiplied
    assert_mat(&site_rotation(&seq("zyx"), e), &(rz(a) * ry(b) * rx(c)), "zyx");
    // upper case: fixed (extrinsic) axes, pre-multiplied
    assert_mat(&site_rotation(&seq("XYZ"), e), &(rz(c) * ry(b) * rx(a)), "XYZ");
    // mixed: x moving, Y fixed, z moving: R = Ry(b) (Rx(a)) then * Rz(c)
    assert_mat(&site_rotation(&seq("xYz"), e), &(ry(b) * rx(a) * rz(c)), "xYz");
    let err = load_err(
        &world(r#"<body><geom size="1"/></body>"#).replace("<worldbody>", r#"<compiler eulerseq="xyw"/><worldbody>"#),
    );
    assert!(
        matches!(&err, RmpError::MjcfParse(m) if m.contains("eulerseq")),
        "{err}"
    );
}

#[test]
fn body_site_and_frame_placement() {
    // Frames compose: body pos/quat, then a <frame>, then the site.
    let xml = r#"<mujoco><compiler angle="radian"/><worldbody><body name="root"><geom size="0.1"/>
        <frame pos="1 0 0" euler="0 0 1.5707963267948966">
          <body name="child" pos="0 2 0"><geom size="0.1"/><site name="tip" pos="0 0 3"/></body>
        </frame></body></worldbody></mujoco>"#;
    let m = load(xml);
    // child is welded to the root body: its frame is pos (1,0,0) + Rz(90)(0,2,0) = (-1, 0, 0)
    let child = frame(&m, "child");
    assert_eq!(child.body, 0);
    assert!((child.body_from_frame.translation - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
    assert_mat(&child.body_from_frame.rotation, &rz(FRAC_PI_2), "child");
    let tip = frame(&m, "tip");
    assert!((tip.body_from_frame.translation - Vector3::new(-1.0, 0.0, 3.0)).norm() < 1e-12);
}

#[test]
fn defaults_nest_and_childclass_applies() {
    let xml = r#"<mujoco><default>
          <joint axis="1 0 0"/>
          <default class="a"><joint axis="0 1 0"/><geom type="box" size="0.1 0.2 0.3"/>
            <default class="b"><geom size="0.4"/></default>
          </default>
        </default>
        <worldbody><body name="base"><geom size="0.1"/>
          <body name="l1"><joint name="j_main"/><geom size="0.1"/></body>
          <body name="l2" childclass="a"><joint name="j_a"/><geom name="g_a"/>
            <body name="l3"><joint name="j_a_inherited"/><joint name="j_main_explicit" class="main"/>
              <geom class="b"/></body>
          </body>
        </body></worldbody></mujoco>"#;
    let m = load(xml);
    let axis = |joint: &str| {
        let b = &m.bodies()[m.joints()[m.joint_id(joint).unwrap()].body];
        Vector3::new(b.screw[0], b.screw[1], b.screw[2])
    };
    assert_eq!(axis("j_main"), Vector3::x());
    assert_eq!(axis("j_a"), Vector3::y());
    assert_eq!(axis("j_a_inherited"), Vector3::y());
    assert_eq!(axis("j_main_explicit"), Vector3::x());
    // g_a: a 0.2 x 0.4 x 0.6 box of density 1000; class b's partial size keeps 0.2 0.3
    let mass = |body: &str| m.bodies()[frame(&m, body).body].inertia.mass;
    assert!((mass("l2") - 1000.0 * 0.2 * 0.4 * 0.6).abs() < 1e-9);
    assert!((mass("l3") - 1000.0 * 0.8 * 0.4 * 0.6).abs() < 1e-9);
}

#[test]
fn includes_are_relative_to_the_including_file() {
    let dir = std::env::temp_dir().join(format!("rmp_mjcf_include_{}", std::process::id()));
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    std::fs::write(
        dir.join("sub/arm.xml"),
        r#"<mujoco><body name="arm"><joint name="shoulder"/><geom size="0.1"/><include file="hand.xml"/></body></mujoco>"#,
    )
    .unwrap();
    std::fs::write(dir.join("sub/hand.xml"), r#"<mujoco><site name="hand"/></mujoco>"#).unwrap();
    std::fs::write(
        dir.join("robot.xml"),
        r#"<mujoco model="r"><worldbody><body name="base"><geom size="0.1"/><include file="sub/arm.xml"/></body></worldbody></mujoco>"#,
    )
    .unwrap();
    let m = Model::from_mjcf_file(dir.join("robot.xml")).unwrap();
    assert_eq!(m.name(), "r");
    assert_eq!(m.joint_names().collect::<Vec<_>>(), ["shoulder"]);
    assert!(m.frame_id("hand").is_ok());
    assert_eq!(Model::from_file(dir.join("robot.xml"), None, false).unwrap().nq(), 1);

    // a cycle: a.xml includes b.xml includes a.xml
    std::fs::write(dir.join("a.xml"), r#"<mujoco><include file="b.xml"/></mujoco>"#).unwrap();
    std::fs::write(dir.join("b.xml"), r#"<mujoco><include file="a.xml"/></mujoco>"#).unwrap();
    let main = r#"<mujoco><worldbody><include file="a.xml"/></worldbody></mujoco>"#;
    let err = Model::from_mjcf_str(main, &dir).unwrap_err();
    assert!(
        matches!(&err, RmpError::MjcfParse(m) if m.contains("include cycle")),
        "{err}"
    );
    // a missing include is an I/O error naming it
    let err = Model::from_mjcf_str(r#"<mujoco><include file="nope.xml"/></mujoco>"#, &dir).unwrap_err();
    assert!(
        matches!(&err, RmpError::Io { message, kind } if message.contains("nope.xml") && *kind == std::io::ErrorKind::NotFound),
        "{err}"
    );
    // a chain deeper than MAX_INCLUDE_DEPTH
    for k in 0..=MAX_INCLUDE_DEPTH + 1 {
        std::fs::write(
            dir.join(format!("d{k}.xml")),
            format!(r#"<mujoco><include file="d{}.xml"/></mujoco>"#, k + 1),
        )
        .unwrap();
    }
    let err = Model::from_mjcf_str(r#"<mujoco><include file="d0.xml"/></mujoco>"#, &dir).unwrap_err();
    assert!(
        matches!(&err, RmpError::MjcfParse(m) if m.contains("nested more than")),
        "{err}"
    );
    // a fan-out: each level includes the next one four times (4^8 includes, no cycle)
    for k in 0..8 {
        let inc = format!(r#"<include file="f{}.xml"/>"#, k + 1);
        std::fs::write(
            dir.join(format!("f{k}.xml")),
            format!("<mujoco>{}</mujoco>", inc.repeat(4)),
        )
        .unwrap();
    }
    std::fs::write(dir.join("f8.xml"), "<mujoco/>").unwrap();
    let err = Model::from_mjcf_str(r#"<mujoco><include file="f0.xml"/></mujoco>"#, &dir).unwrap_err();
    assert!(
        matches!(&err, RmpError::MjcfParse(m) if m.contains(&format!("more than {MAX_INCLUDES}"))),
        "{err}"
    );
    // two includes of 9 MiB each: over the budget of all files together
    let big = format!("<mujoco>{}</mujoco>", " ".repeat(9 << 20));
    std::fs::write(dir.join("big.xml"), big).unwrap();
    let two = r#"<mujoco><include file="big.xml"/><include file="big.xml"/></mujoco>"#;
    let err = Model::from_mjcf_str(two, &dir).unwrap_err();
    assert!(
        matches!(&err, RmpError::MjcfParse(m) if m.contains("files together are over the limit")),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The single body's mass, CoM and inertia about the CoM (body axes).
fn body_inertia(geoms: &str) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let m = load(&format!(
        r#"<mujoco><compiler angle="radian"/><worldbody><body name="b">{geoms}</body></worldbody></mujoco>"#
    ));
    let i = &m.bodies()[0].inertia;
    (i.mass, i.com(), i.rotational_at_com())
}

fn assert_close(a: f64, b: f64, rel: f64, what: &str) {
    assert!((a - b).abs() <= rel * b.abs().max(1e-300), "{what}: got {a}, want {b}");
}

/// Mass and principal moments (transverse, axial) of a solid of revolution
/// about z of unit density with radius profile `r(z)` on `[z0, z1]`, by
/// Simpson's rule on thin disks: `dm = pi r^2 dz`,
/// `dIzz = pi r^4 / 2 dz`, `dIxx = (pi r^4 / 4 + pi r^2 z^2) dz` (about z = 0).
fn revolution(r: impl Fn(f64) -> f64, z0: f64, z1: f64) -> (f64, f64, f64) {
    let n = 20_000;
    let h = (z1 - z0) / n as f64;
    let (mut m, mut ixx, mut izz) = (0.0, 0.0, 0.0);
    for k in 0..=n {
        let z = z0 + k as f64 * h;
        let w = if k == 0 || k == n {
            1.0
        } else if k % 2 == 1 {
            4.0
        } else {
            2.0
        } * h
            / 3.0;
        let r2 = r(z).powi(2);
        m += w * PI * r2;
        izz += w * PI * r2 * r2 / 2.0;
        ixx += w * (PI * r2 * r2 / 4.0 + PI * r2 * z * z);
    }
    (m, ixx, izz)
}

#[test]
fn geom_inertia_closed_forms() {
    let rho = 1000.0;
    // sphere: m = 4/3 pi r^3 rho, I = 2/5 m r^2
    let (m, c, i) = body_inertia(r#"<geom type="sphere" size="0.2" pos="0.1 0 0"/>"#);
    let ms = 4.0 / 3.0 * PI * 0.008 * rho;
    assert_close(m, ms, 1e-12, "sphere mass");
    assert!((c - Vector3::new(0.1, 0.0, 0.0)).norm() < 1e-12);
    assert_mat(&(i / ms), &(Matrix3::identity() * 0.4 * 0.04), "sphere");
    // box, half sides a b c: m = 8abc rho, Ixx = m (b^2 + c^2) / 3
    let (m, _, i) = body_inertia(r#"<geom type="box" size="0.1 0.2 0.3" density="500"/>"#);
    let mb = 8.0 * 0.006 * 500.0;
    assert_close(m, mb, 1e-12, "box mass");
    assert_mat(
        &i,
        &Matrix3::from_diagonal(&Vector3::new(0.13, 0.10, 0.05).scale(mb / 3.0)),
        "box",
    );
    // cylinder r, half height h: m = pi r^2 2h rho, Ixx = m (3 r^2 + (2h)^2) / 12, Izz = m r^2 / 2
    let (m, _, i) = body_inertia(r#"<geom type="cylinder" size="0.1 0.25" mass="2"/>"#);
    assert_close(m, 2.0, 1e-12, "cylinder mass");
    let t = 2.0 * (3.0 * 0.01 + 0.25) / 12.0;
    assert_mat(&i, &Matrix3::from_diagonal(&Vector3::new(t, t, 0.01)), "cylinder");
    // ellipsoid: m = 4/3 pi abc rho, Ixx = m (b^2 + c^2) / 5
    let (m, _, i) = body_inertia(r#"<geom type="ellipsoid" size="0.1 0.2 0.3"/>"#);
    let me = 4.0 / 3.0 * PI * 0.006 * rho;
    assert_close(m, me, 1e-12, "ellipsoid mass");
    assert_mat(
        &i,
        &Matrix3::from_diagonal(&Vector3::new(0.13, 0.10, 0.05).scale(me / 5.0)),
        "ellipsoid",
    );
    // thin spherical shell: I = 2/3 m r^2
    let (m, _, i) = body_inertia(r#"<geom type="sphere" size="0.2" mass="3" shellinertia="true"/>"#);
    assert_close(m, 3.0, 1e-12, "shell mass");
    assert_mat(&i, &(Matrix3::identity() * 2.0 / 3.0 * 3.0 * 0.04), "sphere shell");
}

#[test]
fn capsule_inertia_matches_numeric_integration() {
    let (r, half) = (0.07, 0.2);
    let profile = |z: f64| {
        let d = (z.abs() - half).max(0.0);
        (r * r - d * d).max(0.0).sqrt()
    };
    let (m_int, ixx_int, izz_int) = revolution(profile, -half - r, half + r);
    let (m, c, i) = body_inertia(r#"<geom type="capsule" size="0.07 0.2" density="1"/>"#);
    assert_close(m, m_int, 1e-9, "capsule mass");
    assert!(c.norm() < 1e-15);
    assert_close(i[(0, 0)], ixx_int, 1e-6, "capsule Ixx");
    assert_close(i[(1, 1)], ixx_int, 1e-6, "capsule Iyy");
    assert_close(i[(2, 2)], izz_int, 1e-6, "capsule Izz");
    // fromto along x: same capsule, axial moment now about x, centred between the points
    let (m2, c2, i2) = body_inertia(r#"<geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.07" density="1"/>"#);
    assert_close(m2, m_int, 1e-9, "fromto capsule mass");
    assert!((c2 - Vector3::new(0.2, 0.0, 0.0)).norm() < 1e-12);
    assert_close(i2[(0, 0)], izz_int, 1e-6, "fromto capsule Ixx (axial)");
    assert_close(i2[(1, 1)], ixx_int, 1e-6, "fromto capsule Iyy");
}

#[test]
fn several_geoms_combine_about_their_com() {
    // two unit-mass spheres of radius 0.1 at x = +-0.5: I = 2 (2/5 m r^2) + 2 m 0.25 off x
    let (m, c, i) =
        body_inertia(r#"<geom size="0.1" mass="1" pos="0.5 0 0"/><geom size="0.1" mass="1" pos="-0.5 0 0"/>"#);
    assert_close(m, 2.0, 1e-12, "mass");
    assert!(c.norm() < 1e-12);
    let s = 2.0 * 0.4 * 0.01;
    assert_mat(
        &i,
        &Matrix3::from_diagonal(&Vector3::new(s, s + 0.5, s + 0.5)),
        "two spheres",
    );
    // a geom in a group outside inertiagrouprange does not count; group/contype do not otherwise matter
    let (m, _, _) =
        body_inertia(r#"<geom size="0.1" mass="1" contype="0" conaffinity="0"/><geom size="0.1" mass="5" group="4"/>"#);
    assert_close(m, 6.0, 1e-12, "groups 0 and 4 count by default");
    let xml = r#"<mujoco><compiler inertiagrouprange="0 3"/><worldbody><body><geom size="0.1" mass="1"/><geom size="0.1" mass="5" group="4"/></body></worldbody></mujoco>"#;
    assert_close(load(xml).total_mass(), 1.0, 1e-12, "group 4 left out");
}

#[test]
fn inertial_element_forms() {
    // diaginertia in a rotated inertial frame: I = R diag R^T
    let (m, c, i) = body_inertia(
        r#"<inertial pos="0 0.1 0" euler="0 0 1.5707963267948966" mass="2" diaginertia="1 2 2.5"/><geom size="1"/>"#,
    );
    assert_close(m, 2.0, 1e-12, "mass (auto: the inertial wins over geoms)");
    assert!((c - Vector3::new(0.0, 0.1, 0.0)).norm() < 1e-12);
    assert_mat(
        &i,
        &(rz(FRAC_PI_2) * Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 2.5)) * rz(FRAC_PI_2).transpose()),
        "diag",
    );
    // fullinertia: ixx iyy izz ixy ixz iyz
    let (_, _, i) = body_inertia(r#"<inertial pos="0 0 0" mass="1" fullinertia="2 3 4 0.1 -0.2 0.3"/>"#);
    assert_mat(&i, &Matrix3::new(2.0, 0.1, -0.2, 0.1, 3.0, 0.3, -0.2, 0.3, 4.0), "full");
    // inertiafromgeom="true" uses the geoms even when an inertial is given
    let xml = r#"<mujoco><compiler inertiafromgeom="true"/><worldbody><body><inertial pos="0 0 0" mass="9" diaginertia="1 1 1"/><geom size="0.1" mass="2"/></body></worldbody></mujoco>"#;
    assert_close(load(xml).total_mass(), 2.0, 1e-12, "inertiafromgeom true");
    // inertiafromgeom="false": geom-only bodies are massless
    let xml = r#"<mujoco><compiler inertiafromgeom="false"/><worldbody><body><geom size="0.1" mass="2"/></body></worldbody></mujoco>"#;
    assert_eq!(load(xml).total_mass(), 0.0);
    // the triangle inequality, as MuJoCo checks it, and balanceinertia's fix (the mean)
    let bad = r#"<body><inertial pos="0 0 0" mass="1" diaginertia="1 1 3"/></body>"#;
    let err = load_err(&world(bad));
    assert!(
        matches!(&err, RmpError::NonPhysicalInertia(m) if m.contains("A + B >= C")),
        "{err}"
    );
    let fixed = load(&format!(
        r#"<mujoco><compiler balanceinertia="true"/><worldbody>{bad}</worldbody></mujoco>"#
    ));
    assert_mat(
        &fixed.bodies()[0].inertia.rotational_at_com(),
        &(Matrix3::identity() * 5.0 / 3.0),
        "balanced",
    );
}

#[test]
fn a_body_with_several_joints_is_a_chain_at_the_joint_anchors() {
    let xml = r#"<mujoco><compiler angle="radian"/><worldbody><body name="trunk"><freejoint name="root"/><geom size="0.1"/>
        <body name="thigh" pos="0 0 -0.1">
          <joint name="hx" axis="1 0 0" pos="0 0 0.05"/>
          <joint name="hy" axis="0 1 0" pos="0 0.02 0.05" ref="0.4" range="-1 1"/>
          <joint name="slide" type="slide" axis="0 0 2" pos="9 9 9"/>
          <geom size="0.05" pos="0 0 -0.2"/><site name="knee" pos="0 0 -0.4"/>
        </body></body></worldbody></mujoco>"#;
    let m = load(xml);
    assert_eq!(m.base_kind(), BaseKind::Floating);
    assert_eq!(m.bodies()[0].joint_name, "root");
    assert_eq!(m.joint_names().collect::<Vec<_>>(), ["hx", "hy", "slide"]);
    let names: Vec<&str> = m.link_names().collect();
    assert_eq!(names, ["trunk", "thigh/hx", "thigh/hy", "thigh"]);
    let b = m.bodies();
    assert_eq!((b[1].inertia.mass, b[2].inertia.mass), (0.0, 0.0));
    assert!(b[3].prismatic && (b[3].screw[5] - 1.0).abs() < 1e-15);
    // hx's body at its anchor, hy's 0.02 further along y, the slide's back at the
    // MJCF body origin (a slide's anchor does not matter)
    assert!((b[1].parent_from_joint.translation - Vector3::new(0.0, 0.0, -0.05)).norm() < 1e-15);
    assert!((b[2].parent_from_joint.translation - Vector3::new(0.0, 0.02, 0.0)).norm() < 1e-15);
    assert!((b[3].parent_from_joint.translation - Vector3::new(0.0, -0.02, -0.05)).norm() < 1e-15);
    // the MJCF body frame sits at minus the last anchor (0 for the slide) in the last body
    assert!(frame(&m, "thigh").body_from_frame.translation.norm() < 1e-15);
    // limits are range - ref
    let hy = &m.joints()[1];
    assert!((hy.lower + 1.4).abs() < 1e-15 && (hy.upper - 0.6).abs() < 1e-15);

    // A hinge off the body origin turns the body about its anchor: the anchor of hx is at
    // z = -0.05 in the trunk, the thigh origin 0.05 below it; a half turn puts it 0.05 above.
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &mut ws, &[PI, 0.0, 0.0], &Se3::identity()).unwrap();
    let p = frame_pose(&m, &ws, m.frame_id("thigh").unwrap()).translation;
    assert!((p - Vector3::new(0.0, 0.0, 0.0)).norm() < 1e-12, "{p}");
}

#[test]
fn base_choice() {
    // no joint on the single top-level body: fixed, its frame is the base
    let m = load(&world(
        r#"<body name="arm_base"><geom size="0.1"/><body><joint/><geom size="0.1"/></body></body>"#,
    ));
    assert_eq!(
        (m.base_kind(), m.bodies()[0].name.as_str()),
        (BaseKind::Fixed, "arm_base")
    );
    assert_eq!(m.with_base_kind(BaseKind::Floating).base_kind(), BaseKind::Floating);
    // hinge on the top-level body: the world is the base
    let m = load(&world(
        r#"<body name="link"><joint name="j"/><geom size="0.1"/></body>"#,
    ));
    assert_eq!(m.bodies()[0].name, "world");
    assert_eq!(m.nq(), 1);
    assert!(m.frame_id("link").is_ok());
    // a free body beside static top-level bodies: they are scenery, left out
    let m = load(&world(
        r#"<body name="table"><geom size="1"/></body><body name="r"><freejoint/><geom size="0.1" mass="2"/></body>"#,
    ));
    assert_eq!(
        (m.base_kind(), m.bodies()[0].name.as_str(), m.total_mass()),
        (BaseKind::Floating, "r", 2.0)
    );
    assert!(m.frame_id("table").is_err());
    // but beside a top-level body with joints, the robot is not told apart: an error
    let e = load_err(&world(
        r#"<body><joint/><geom size="1"/></body><body name="r"><freejoint/><geom size="0.1"/></body>"#,
    ));
    assert!(
        matches!(&e, RmpError::InvalidModel(m) if m.contains("free joint")),
        "{e}"
    );
    // a top-level body inside a <frame childclass> takes that class
    let m = load(
        r#"<mujoco><default><default class="heavy"><geom mass="7"/></default></default><worldbody>
        <frame childclass="heavy"><body><geom size="0.1"/></body></frame></worldbody></mujoco>"#,
    );
    assert_eq!(m.total_mass(), 7.0);
    // unnamed bodies and joints get MuJoCo's ids
    let m = load(&world(
        r#"<body><geom size="0.1"/><body><joint/><geom size="0.1"/></body></body>"#,
    ));
    assert_eq!(m.frame_names().collect::<Vec<_>>(), ["body1", "body2"]);
    assert_eq!(m.joint_names().collect::<Vec<_>>(), ["joint0"]);
}

/// Free top-level bodies beside the robot (props: a ball, a target) are left
/// out with a warning naming each; the robot is the free body with the most
/// bodies, whatever its place; ids of unnamed bodies and joints stay MuJoCo's.
#[test]
fn free_props_beside_the_robot_are_left_out() {
    let xml = world(
        r#"<geom type="plane" size="5 5 0.1"/>
        <body name="ball" pos="1 0 0.1"><freejoint name="ball_root"/><geom size="0.1" mass="0.5"/></body>
        <body name="robot" pos="0 0 1"><freejoint/><geom size="0.1" mass="3"/>
          <body><joint axis="0 1 0"/><geom size="0.05" mass="1"/></body></body>
        <body name="target"><freejoint/><geom size="0.1" mass="9"/><body name="target_arm"><geom size="0.1"/></body></body>"#,
    );
    let m = load(&xml);
    assert_eq!(
        (m.base_kind(), m.bodies()[0].name.as_str(), m.total_mass()),
        (BaseKind::Floating, "robot", 4.0)
    );
    // MuJoCo's ids: world 0, ball 1, robot 2, its child 3; joints: ball_root 0,
    // the robot's free joint 1, its hinge 2.
    assert_eq!(m.frame_names().collect::<Vec<_>>(), ["robot", "body3"]);
    assert_eq!(m.joint_names().collect::<Vec<_>>(), ["joint2"]);
    let left_out: Vec<_> = m.warnings().iter().map(|w| w.link.as_str()).collect();
    assert_eq!(left_out, ["ball", "target"]);
    assert!(m.warnings()[1].message.contains("its 2 bodies"), "{}", m.warnings()[1]);
    assert!(m.warnings()[0].message.contains("'robot'"), "{}", m.warnings()[0]);
    let e = Model::from_mjcf_str_with(&xml, ".", true).expect_err("strict refuses a left-out body");
    assert!(
        matches!(&e, RmpError::InvalidModel(msg) if msg.contains("body 'ball'") && msg.contains("line 2")),
        "{e}"
    );
    // Two free bodies of one body each: the first is the robot.
    let m = load(&world(
        r#"<body name="a"><freejoint/><geom size="0.1"/></body><body name="b"><freejoint/><geom size="0.1"/></body>"#,
    ));
    assert_eq!((m.bodies()[0].name.as_str(), m.warnings()[0].link.as_str()), ("a", "b"));
    // One free body alone has nothing left out.
    assert!(load(&world(r#"<body><freejoint/><geom size="0.1"/></body>"#))
        .warnings()
        .is_empty());
}

/// A ball joint's `range` is `0` and a cone's angle (`<compiler angle>`:
/// degrees by default), kept as `max_angle`; MuJoCo's rules for `limited`.
#[test]
fn ball_joint_range_is_a_cone_limit() {
    let ball = |compiler: &str, joint: &str| {
        format!(
            r#"<mujoco><compiler {compiler}/><worldbody><body><freejoint/><geom size="0.1"/>
            <body pos="0 0 1"><joint name="b" type="ball" {joint}/><geom size="0.1"/></body></body></worldbody></mujoco>"#
        )
    };
    let max_angle = |xml: &str| load(xml).ball_joints()[0].max_angle;
    assert!((max_angle(&ball("", r#"range="0 60""#)) - PI / 3.0).abs() < 1e-15);
    assert_eq!(max_angle(&ball(r#"angle="radian""#, r#"range="0 1.25""#)), 1.25);
    assert_eq!(max_angle(&ball("", "")), f64::INFINITY);
    assert_eq!(max_angle(&ball("", r#"range="0 60" limited="false""#)), f64::INFINITY);
    // auto: limited when range[0] < range[1] (MuJoCo 3.x / 4.x)
    assert_eq!(max_angle(&ball("", r#"range="5 0""#)), f64::INFINITY);
    assert_eq!(max_angle(&ball("", r#"range="0 0" limited="true""#)), 0.0);
    // the quaternion's entries stay unbounded
    let m = load(&ball("", r#"range="0 60""#));
    assert!((0..4).all(|j| m.joint_range(j) == (f64::NEG_INFINITY, f64::INFINITY)));
    let parse = |xml: &str, needle: &str| {
        let e = load_err(xml);
        assert!(
            matches!(&e, RmpError::MjcfParse(m) if m.contains(needle)),
            "want MjcfParse '{needle}', got {e}"
        );
    };
    parse(
        &ball("", r#"range="10 60""#),
        "joint 'b': range[0] should be 0 in a ball joint",
    );
    parse(
        &ball("", r#"range="0 -5" limited="true""#),
        "largest rotation angle, is negative",
    );
    parse(
        &ball(r#"autolimits="false""#, r#"range="0 60""#),
        "joint 'b' has a range but not 'limited'",
    );
}

#[test]
fn format_detection() {
    assert_eq!(
        robot_format(r#"<?xml version="1.0"?><!-- hi --><mujoco model="x"/>"#),
        Some(RobotFormat::Mjcf)
    );
    assert_eq!(robot_format("\u{feff}<robot name='r'>"), Some(RobotFormat::Urdf));
    assert_eq!(robot_format("<sdf/>"), None);
    assert_eq!(robot_format("not xml"), None);
}

#[test]
fn clear_errors() {
    let parse = |xml: &str, needle: &str| {
        let e = load_err(xml);
        assert!(
            matches!(&e, RmpError::MjcfParse(m) if m.contains(needle)),
            "want MjcfParse '{needle}', got {e}"
        );
    };
    let invalid = |xml: &str, needle: &str| {
        let e = load_err(xml);
        assert!(
            matches!(&e, RmpError::InvalidModel(m) if m.contains(needle)),
            "want InvalidModel '{needle}', got {e}"
        );
    };
    parse(
        &world(r#"<body><joint name="shoulder" type="socket"/><geom size="1"/></body>"#),
        "unknown joint type 'socket'",
    );
    parse(
        &world(r#"<body name="arm"><joint type="ball"/><joint type="hinge"/><geom size="1"/></body>"#),
        "ball followed by rotation in body 'arm'",
    );
    parse(
        &world(r#"<body><geom name="shell" type="mesh" mesh="m"/></body>"#),
        "mesh 'm': no <mesh> asset of that name",
    );
    invalid(
        &world(r#"<body><geom name="ground" type="hfield" hfield="h"/></body>"#),
        "geom 'ground' of body 'body1' is a hfield",
    );
    invalid(
        &world(r#"<body><geom type="capsule" mesh="arm"/></body>"#),
        "fitted to mesh 'arm'",
    );
    invalid(
        &world(r#"<body><freejoint/><geom size="1"/><body><freejoint name="f2"/><geom size="1"/></body></body>"#),
        "free joint 'f2'",
    );
    invalid(
        &world(r#"<replicate count="2"><body/></replicate>"#),
        "<replicate> is not supported",
    );
    invalid(&world(""), "no bodies");
    invalid(
        &world(r#"<body><freejoint align="true"/><geom size="1"/></body>"#),
        "free-joint alignment",
    );
    let aligned = r#"<mujoco><compiler alignfree="true"/><worldbody><body><freejoint/><geom size="1"/></body></worldbody></mujoco>"#;
    invalid(aligned, "free-joint alignment");
    // with child bodies MuJoCo does not align: fine
    load(&aligned.replace(
        r#"<geom size="1"/>"#,
        r#"<geom size="1"/><body><joint/><geom size="1"/></body>"#,
    ));
    invalid(
        &world(r#"<body name="a"><geom size="1"/><site name="s"/><site name="s"/></body>"#),
        "site name 's' is used twice",
    );
    invalid(
        &world(r#"<body name="a"><geom size="1"/><body name="a"><geom size="1"/></body></body>"#),
        "body name 'a' is used twice",
    );
    // a mesh geom is fine when the body's inertia comes from its <inertial>
    assert_eq!(
        load(&world(
            r#"<body><inertial pos="0 0 0" mass="2" diaginertia="1 1 1"/><geom type="mesh" mesh="m"/></body>"#
        ))
        .total_mass(),
        2.0
    );
    parse("<robot name='r'/>", "the root element is <robot>, not <mujoco>");
    parse("<mujoco><worldbody>", "MJCF text");
    parse(r#"<!DOCTYPE m [<!ENTITY a "aaaa">]><mujoco/>"#, "entity");
    parse(
        &format!("<mujoco>{}{}</mujoco>", "<a>".repeat(200), "</a>".repeat(200)),
        "nested more than",
    );
    parse(
        &world(r#"<body pos="1 2"><geom size="1"/></body>"#),
        "'pos' needs 3 numbers",
    );
    parse(
        &world(r#"<body pos="1 2 x"><geom size="1"/></body>"#),
        "'x' is not a number",
    );
    parse(&world(r#"<body pos="1 2 nan"><geom size="1"/></body>"#), "not finite");
    parse(
        &world(r#"<body><geom size="1" class="nope"/></body>"#),
        "unknown default class 'nope'",
    );
    parse(
        &world(r#"<body><geom size="1" quat="1 0 0 0" euler="0 0 1"/></body>"#),
        "several orientations",
    );
    parse(
        &world(r#"<body><joint range="1 -1" limited="true"/><geom size="1"/></body>"#),
        "range[0] should be smaller",
    );
    parse(
        &world(r#"<body><geom type="capsule" size="0.1"/></body>"#),
        "size 1 of a capsule geom must be positive",
    );
    parse(
        &world(r#"<body><geom type="sphere" fromto="0 0 0 1 0 0" size="1"/></body>"#),
        "fromto requires",
    );
    parse(
        &world(r#"<body><geom type="capsule" fromto="0 0 0 0 0 0" size="1"/></body>"#),
        "fromto points too close",
    );
    parse(
        &world(r#"<body><joint axis="0 0 0"/><geom size="1"/></body>"#),
        "zero axis",
    );
    parse(
        &world(r#"<body><geom size="1" quat="0 0 0 0"/></body>"#),
        "quat is zero",
    );
    parse(r#"<mujoco><compiler coordinate="global"/></mujoco>"#, "global");
    parse(r#"<mujoco><compiler angle="grad"/></mujoco>"#, "angle must be");
    parse(
        r#"<mujoco><compiler autolimits="false"/><worldbody><body><joint range="-1 1"/><geom size="1"/></body></worldbody></mujoco>"#,
        "autolimits",
    );
    // like MuJoCo, boundmass / boundinertia (default 0) clamp negative values before the checks
    let m = load(&world(
        r#"<body><inertial pos="0 0 0" mass="-1" diaginertia="-1 1 1"/></body>"#,
    ));
    assert_eq!(m.total_mass(), 0.0);
    assert_mat(
        &m.bodies()[0].inertia.rotational,
        &Matrix3::from_diagonal(&Vector3::new(0.0, 1.0, 1.0)),
        "clamped",
    );
    // overflowing sizes: an error, not a hang in the eigen solver
    let e = load_err(&world(
        r#"<body><geom size="1e200" mass="1"/><geom size="1" mass="1" pos="1 0 0"/></body>"#,
    ));
    assert!(
        matches!(&e, RmpError::NonPhysicalInertia(m) if m.contains("overflows")),
        "{e}"
    );
    let e = load_err(&world(r#"<body><geom size="1e200"/></body>"#));
    assert!(matches!(&e, RmpError::MjcfParse(m) if m.contains("overflows")), "{e}");
    let e = load_err(&world(
        r#"<body><inertial pos="0 0 0" mass="1" fullinertia="1 1 1 2 0 0"/></body>"#,
    ));
    assert!(
        matches!(&e, RmpError::MjcfParse(m) if m.contains("positive eigenvalues")),
        "{e}"
    );
}

/// Thousands of corrupted variants of a model that uses most features (bytes
/// replaced, deleted or duplicated): each gives a model or an error, never a panic.
#[test]
fn corrupted_models_never_panic() {
    let base = r#"<mujoco model="m"><compiler angle="radian" eulerseq="zyx"/>
      <default><geom density="800"/><default class="a"><geom type="capsule" size="0.04 0.1"/><joint axis="0 1 0" range="-1 1"/></default></default>
      <worldbody><geom type="plane" size="1 1 1"/>
        <body name="t" pos="0 0 1" euler="0.1 0.2 0.3"><freejoint/><geom type="ellipsoid" size="0.1 0.2 0.3"/>
          <site name="s" fromto="0 0 0 0 0 1"/>
          <frame pos="0 0.1 0" childclass="a"><body name="b" xyaxes="0 1 0 -1 0 0"><joint pos="0 0 0.1"/><joint type="slide"/>
            <geom fromto="0 0 0 0.3 0 0"/><inertial pos="0 0 0" mass="1" fullinertia="1 1 1 0 0 0"/></body></frame>
          <body name="c" zaxis="1 0 0" axisangle="0 0 1 1"><joint/><geom type="box" size="0.1 0.1 0.1"/></body>
        </body></worldbody></mujoco>"#;
    let alphabet = b"<>/=\" .-0123e9xyzbodyjointgeom";
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n as u64) as usize
    };
    for _ in 0..3000 {
        let mut bytes = base.as_bytes().to_vec();
        for _ in 0..1 + next(4) {
            let at = next(bytes.len());
            match next(3) {
                0 => bytes[at] = alphabet[next(alphabet.len())],
                1 => {
                    bytes.remove(at);
                }
                _ => {
                    let end = (at + next(40)).min(bytes.len());
                    let piece = bytes[at..end].to_vec();
                    bytes.splice(at..at, piece);
                }
            }
        }
        let text = String::from_utf8(bytes).expect("ASCII edits keep UTF-8");
        let outcome = std::panic::catch_unwind(|| Model::from_mjcf_str(&text, "."));
        assert!(outcome.is_ok(), "panic on:\n{text}");
    }
}

#[test]
fn massless_mesh_geoms_need_no_mesh_file() {
    // Visual meshes as real models write them: a class with density 0, an
    // explicit mass 0, a group outside inertiagrouprange; none of the mesh
    // files exists. Only the sphere (1000 kg/m^3, r = 0.1) has mass.
    let xml = r#"<mujoco><compiler inertiagrouprange="0 2"/>
      <asset><mesh name="shell" file="no/such/shell.stl"/></asset>
      <default><default class="visual"><geom type="mesh" density="0" contype="0" conaffinity="0"/></default></default>
      <worldbody><body name="b"><freejoint/>
        <geom size="0.1"/>
        <geom class="visual" mesh="shell"/>
        <geom type="mesh" mesh="shell" mass="0"/>
        <geom type="mesh" mesh="shell" group="3"/>
        <geom type="box" mesh="shell" density="0"/>
        <geom type="sdf" mesh="shell" mass="0"/>
      </body></worldbody></mujoco>"#;
    let m = load(xml);
    let sphere = 1000.0 * 4.0 / 3.0 * PI * 0.1_f64.powi(3);
    assert_close(m.total_mass(), sphere, 1e-15, "mass");
    let i = m.bodies()[0].inertia.rotational_at_com();
    assert_mat(&i, &(Matrix3::identity() * 0.4 * sphere * 0.01), "inertia");
    // a negative mass or density is still MuJoCo's error, mesh or not
    for bad in [r#"mass="-1""#, r#"density="-1""#] {
        let e = load_err(&world(&format!(r#"<body><geom type="mesh" mesh="m" {bad}/></body>"#)));
        assert!(matches!(&e, RmpError::MjcfParse(m) if m.contains("negative")), "{e}");
    }
}

#[test]
fn sites_named_like_bodies_become_site_frames() {
    // MuJoCo's bodies and sites have separate name spaces: the body keeps its
    // name, the site is `site:<name>`, whether the site comes before the body
    // (`leg` sits in the trunk, above the body `leg`; `body3` is the unnamed
    // body's name) or after it (`pelvis`).
    let xml = r#"<mujoco><compiler angle="radian"/><worldbody>
      <body name="pelvis"><freejoint/><geom size="0.1"/>
        <site name="pelvis" pos="0 0 0.3"/>
        <site name="leg" pos="0.1 0 0"/>
        <site name="body3" pos="0 0.2 0"/>
        <body name="leg" pos="0 0 -0.5"><joint axis="0 1 0"/><geom size="0.1"/><site name="foot" pos="0 0 -0.4"/></body>
        <body pos="0 0.3 0"><joint axis="1 0 0"/><geom size="0.1"/></body>
      </body></worldbody></mujoco>"#;
    let m = load(xml);
    let names: Vec<&str> = m.frame_names().collect();
    for name in [
        "pelvis",
        "site:pelvis",
        "leg",
        "site:leg",
        "body3",
        "site:body3",
        "foot",
    ] {
        assert!(names.contains(&name), "{name} missing from {names:?}");
    }
    assert_eq!(names.len(), 7);
    let at = |name: &str| {
        let f = frame(&m, name);
        (m.bodies()[f.body].name.clone(), f.body_from_frame.translation)
    };
    assert_eq!(at("pelvis"), ("pelvis".into(), Vector3::zeros()));
    assert_eq!(at("site:pelvis"), ("pelvis".into(), Vector3::new(0.0, 0.0, 0.3)));
    assert_eq!(at("site:leg"), ("pelvis".into(), Vector3::new(0.1, 0.0, 0.0)));
    assert_eq!(at("leg").0, "leg");
    assert_eq!(at("site:body3"), ("pelvis".into(), Vector3::new(0.0, 0.2, 0.0)));
    assert_eq!(at("body3").0, "body3");
    // a literal `site:` name that the renaming would take is refused
    let e = load_err(&world(
        r#"<body name="a"><geom size="1"/><site name="site:a"/><site name="a"/></body>"#,
    ));
    assert!(
        matches!(&e, RmpError::InvalidModel(m) if m.contains("site name 'site:a' is used twice")),
        "{e}"
    );
}

/// `<motor>` actuators give their joints' effort limits, `|gear|` times the
/// smaller of the force and control bounds that apply, class defaults
/// included. MuJoCo 4.0 parses this model to (`actuator_gear[:, 0]`,
/// `actuator_forcelimited`, `actuator_forcerange`, `actuator_ctrllimited`,
/// `actuator_ctrlrange`): ja (2, no, -, yes, [-1, 1]); jb (50, yes, [-3,
/// 2.5], yes, [-1, 1]); jc (-4, no, -, yes, [-0.5, 3]); jd (2, no, -, no, -).
#[test]
fn motor_ranges_times_gear_are_the_joints_effort_limits() {
    let xml = r#"<mujoco model="motors">
  <default>
    <motor ctrlrange="-1 1" gear="2"/>
    <default class="strong"><motor gear="50" forcerange="-3 2.5"/></default>
  </default>
  <worldbody>
    <body name="base"><freejoint/><geom type="box" size="0.1 0.1 0.1" mass="5"/>
      <body name="a" pos="0 0 -0.2"><joint name="ja" axis="0 1 0"/><geom type="sphere" size="0.05" mass="1"/>
        <body name="b" pos="0 0 -0.2"><joint name="jb" axis="1 0 0"/><geom type="sphere" size="0.05" mass="1"/>
          <body name="c" pos="0 0 -0.2"><joint name="jc" axis="0 0 1"/><geom type="sphere" size="0.05" mass="1"/>
            <body name="d" pos="0 0 -0.2"><joint name="jd" axis="0 0 1"/><geom type="sphere" size="0.05" mass="1"/>
              <body name="e" pos="0 0 -0.2"><joint name="je" axis="0 0 1"/><geom type="sphere" size="0.05" mass="1"/></body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="ja"/>
    <motor joint="jb" class="strong"/>
    <motor joint="jc" gear="-4" ctrlrange="-0.5 3" ctrllimited="true"/>
    <motor joint="jd" ctrllimited="false"/>
  </actuator>
</mujoco>"#;
    let model = rmp_core::Model::from_mjcf_str(xml, ".").unwrap();
    let effort = |name: &str| model.joints()[model.joint_id(name).unwrap()].effort;
    // ja: 2 * 1; jb: 50 * min(3, 1); jc: |-4| * 3; jd: no limit applies; je: no motor.
    assert_eq!(effort("ja"), 2.0);
    assert_eq!(effort("jb"), 50.0);
    assert_eq!(effort("jc"), 12.0);
    assert_eq!(effort("jd"), f64::INFINITY);
    assert_eq!(effort("je"), f64::INFINITY);
    // A reversed range names the problem.
    let bad = xml.replace(r#"ctrlrange="-0.5 3""#, r#"ctrlrange="3 -0.5""#);
    let err = rmp_core::Model::from_mjcf_str(&bad, ".").unwrap_err().to_string();
    assert!(err.contains("ctrlrange[0] should not be larger"), "{err}");
}
