//! The `.osim` reader: structure, transforms by hand, errors.

use nalgebra::Vector3;

use crate::algorithm::{center_of_mass, forward_kinematics, frame_pose};
use crate::{BaseKind, Model, RmpError, Se3, Workspace};

/// A model of `bodies` and `joints` XML (OpenSim 4.0 layout).
fn doc(bodies: &str, joints: &str, extra: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40000"><Model name="m">
  <Ground name="ground"/>
  <gravity>0 -9.81 0</gravity>
  <BodySet><objects>{bodies}</objects></BodySet>
  <JointSet><objects>{joints}</objects></JointSet>
  {extra}
</Model></OpenSimDocument>"#
    )
}

fn body(name: &str, mass: f64, com: &str) -> String {
    format!(
        r#"<Body name="{name}"><mass>{mass}</mass><mass_center>{com}</mass_center><inertia>0.1 0.2 0.3 0 0 0</inertia></Body>"#
    )
}

fn coordinate(name: &str, extra: &str) -> String {
    format!(r#"<Coordinate name="{name}"><default_value>0</default_value><range>-1 1</range>{extra}</Coordinate>"#)
}

fn offset(name: &str, parent: &str, t: &str, o: &str) -> String {
    format!(
        r#"<PhysicalOffsetFrame name="{name}"><socket_parent>{parent}</socket_parent><translation>{t}</translation><orientation>{o}</orientation></PhysicalOffsetFrame>"#
    )
}

fn pin(name: &str, parent: &str, child: &str, coord: &str, frames: &str) -> String {
    format!(
        r#"<PinJoint name="{name}"><socket_parent_frame>{parent}</socket_parent_frame><socket_child_frame>{child}</socket_child_frame>
        <coordinates>{coord}</coordinates><frames>{frames}</frames></PinJoint>"#
    )
}

fn axis(name: &str, coords: &str, a: &str, function: &str) -> String {
    format!(
        r#"<TransformAxis name="{name}"><coordinates>{coords}</coordinates><axis>{a}</axis>{function}</TransformAxis>"#
    )
}

const ZERO: &str = r#"<Constant name="function"><value>0</value></Constant>"#;
const IDENTITY: &str = r#"<LinearFunction name="function"><coefficients>1 0</coefficients></LinearFunction>"#;

/// A CustomJoint `knee` with a rotation about z and a spline translation along x.
fn knee(spline_type: &str) -> String {
    let spline = format!(
        r#"<MultiplierFunction name="function"><function><{spline_type}><x>-2 -1 0 1 2</x><y>0.01 0.02 0 -0.01 0.03</y></{spline_type}></function><scale>2</scale></MultiplierFunction>"#
    );
    format!(
        r#"<CustomJoint name="knee"><socket_parent_frame>thigh_offset</socket_parent_frame><socket_child_frame>/bodyset/shank</socket_child_frame>
        <coordinates>{}</coordinates><frames>{}</frames>
        <SpatialTransform>{}{}{}{}{}{}</SpatialTransform></CustomJoint>"#,
        coordinate("knee_angle", ""),
        offset("thigh_offset", "/bodyset/thigh", "0 -0.4 0", "0 0 0"),
        axis("rotation1", "knee_angle", "0 0 1", IDENTITY),
        axis("rotation2", "", "0 1 0", ZERO),
        axis("rotation3", "", "1 0 0", ZERO),
        axis("translation1", "knee_angle", "1 0 0", &spline),
        axis(
            "translation2",
            "",
            "0 1 0",
            r#"<Constant name="function"><value>-0.05</value></Constant>"#
        ),
        axis("translation3", "", "0 0 1", ZERO),
    )
}

fn leg() -> String {
    doc(
        &[body("thigh", 3.0, "0 -0.2 0"), body("shank", 2.0, "0.01 -0.2 0")].concat(),
        &[
            pin(
                "hip",
                "ground_offset",
                "thigh",
                &coordinate("hip_flexion", "<clamped>true</clamped>"),
                &offset("ground_offset", "/ground", "0 1 0", "0 0 0.3"),
            ),
            knee("SimmSpline"),
        ]
        .concat(),
        "",
    )
}

#[test]
fn a_leg_loads_with_its_coordinates_limits_and_gravity() {
    let m = Model::from_osim_str(&leg()).unwrap();
    assert_eq!(m.base_kind(), BaseKind::Fixed);
    assert_eq!(m.joint_names().collect::<Vec<_>>(), ["hip_flexion", "knee_angle"]);
    assert_eq!(m.joint_range(0), (-1.0, 1.0));
    assert_eq!(m.joint_range(1), (f64::NEG_INFINITY, f64::INFINITY));
    assert_eq!(m.gravity(), Some(Vector3::new(0.0, -9.81, 0.0)));
    assert_eq!(m.total_mass(), 5.0);
    // ground, hip, knee translation1 (spline), knee rotation1.
    assert_eq!(m.bodies().len(), 4);
    assert_eq!(m.coupled_joints().len(), 1);
    assert_eq!(m.coupled_joints()[0].name, "knee/translation1");
    // A joint of q names the body it moves as itself: the knee's rotation, not its translation.
    assert!(!m.bodies()[m.joints()[1].body].prismatic);
    for f in ["ground", "thigh", "shank"] {
        assert!(m.frame_id(f).is_ok(), "{f}");
    }
    assert!(m.warnings().is_empty(), "{:?}", m.warnings());
}

#[test]
fn body_poses_follow_the_spatial_transform_by_hand() {
    let m = Model::from_osim_str(&leg()).unwrap();
    let mut ws = Workspace::new(&m);
    let (hip, knee) = (0.4, -0.7);
    forward_kinematics(&m, &mut ws, &[hip, knee], &Se3::identity()).unwrap();
    let rz = |a: f64| Se3::from_xyz_rpy([0.0; 3], [0.0, 0.0, a]);
    let t = |x: f64, y: f64| Se3::from_translation(Vector3::new(x, y, 0.0));
    let spline = &m.coupled_joints()[0];
    // thigh = offset (0 1 0, z 0.3) * Rz(hip); shank = thigh * (0 -0.4 0) * T(2 s(knee), -0.05) * Rz(knee).
    let thigh = t(0.0, 1.0) * rz(0.3) * rz(hip);
    let tx = spline.value_d1_d2(knee).0;
    let shank = thigh * t(0.0, -0.4) * t(tx, -0.05) * rz(knee);
    for (name, want) in [("thigh", thigh), ("shank", shank)] {
        let got = frame_pose(&m, &ws, m.frame_id(name).unwrap());
        assert!((got.to_matrix() - want.to_matrix()).norm() < 1e-14, "{name}");
    }
    // The spline is 2 s(x) for the SimmSpline through the points.
    let s =
        super::functions::SimmSpline::new(vec![-2.0, -1.0, 0.0, 1.0, 2.0], vec![0.01, 0.02, 0.0, -0.01, 0.03]).unwrap();
    assert!((tx - 2.0 * s.value_d1_d2(knee).0).abs() < 1e-16);
    let com = center_of_mass(&m, &mut ws, &[hip, knee], &Se3::identity()).unwrap();
    let want = (thigh.transform_point(&Vector3::new(0.0, -0.2, 0.0)) * 3.0
        + shank.transform_point(&Vector3::new(0.01, -0.2, 0.0)) * 2.0)
        / 5.0;
    assert!((com - want).norm() < 1e-14);
}

#[test]
fn scoped_element_names_of_forces_are_read_past() {
    let forces = r#"<ForceSet><objects><HuntCrossleyForce name="c"><HuntCrossleyForce::ContactParametersSet name="p"><objects>
        <HuntCrossleyForce::ContactParameters><stiffness>1e8</stiffness></HuntCrossleyForce::ContactParameters>
        </objects></HuntCrossleyForce::ContactParametersSet></HuntCrossleyForce></objects></ForceSet>"#;
    let m = Model::from_osim_str(&leg().replace("</Model>", &format!("{forces}</Model>"))).unwrap();
    assert_eq!(m.nq(), 2);
}

#[test]
fn natural_cubic_spline_is_read_as_opensim_reads_it_a_simm_spline() {
    let a = Model::from_osim_str(&leg()).unwrap();
    let b = Model::from_osim_str(&leg().replace(&knee("SimmSpline"), &knee("NaturalCubicSpline"))).unwrap();
    assert_eq!(a.coupled_joints(), b.coupled_joints());
}

#[test]
fn locked_coordinates_stay_and_couplers_follow() {
    let xml = leg()
        .replace(
            &coordinate("knee_angle", ""),
            &coordinate("knee_angle", "<default_value>0.3</default_value><locked>true</locked>"),
        )
        .replace(
            r#"<Coordinate name="knee_angle"><default_value>0</default_value>"#,
            r#"<Coordinate name="knee_angle">"#,
        );
    let m = Model::from_osim_str(&xml).unwrap();
    assert_eq!(m.joint_names().collect::<Vec<_>>(), ["hip_flexion"]);
    assert_eq!(m.bodies().len(), 2); // the knee folded into the hip's body
    let coupler = r#"<ConstraintSet><objects><CoordinateCouplerConstraint name="c"><isEnforced>true</isEnforced>
        <coupled_coordinates_function><LinearFunction><coefficients>-2 0.1</coefficients></LinearFunction></coupled_coordinates_function>
        <independent_coordinate_names>hip_flexion</independent_coordinate_names><dependent_coordinate_name>knee_angle</dependent_coordinate_name>
        <scale_factor>1.5</scale_factor></CoordinateCouplerConstraint></objects></ConstraintSet>"#;
    let xml = leg().replace("</Model>", &format!("{coupler}</Model>"));
    let m = Model::from_osim_str(&xml).unwrap();
    assert_eq!(m.joint_names().collect::<Vec<_>>(), ["hip_flexion"]);
    // knee = 1.5 (-2 hip + 0.1): the rotation is a mimic joint, the translation a spline of it.
    let mimic = &m.mimic_joints()[0];
    assert_eq!(
        (mimic.leader, mimic.multiplier, mimic.offset),
        (0, -3.0, 0.15000000000000002)
    );
    let hip = 0.2;
    let c = &m.coupled_joints()[0];
    let s =
        super::functions::SimmSpline::new(vec![-2.0, -1.0, 0.0, 1.0, 2.0], vec![0.01, 0.02, 0.0, -0.01, 0.03]).unwrap();
    let knee = 1.5 * (-2.0 * hip + 0.1);
    let (v, d1, d2) = c.value_d1_d2(hip);
    let (sv, s1, s2) = s.value_d1_d2(knee);
    assert!(
        (v - 2.0 * sv).abs() < 1e-16 && (d1 - 2.0 * s1 * -3.0).abs() < 1e-14 && (d2 - 2.0 * s2 * 9.0).abs() < 1e-13
    );
}

#[test]
fn every_supported_joint_type_loads() {
    let j = |kind: &str, coords: &[&str]| {
        let cs: String = coords.iter().map(|c| coordinate(c, "")).collect();
        format!(
            r#"<{kind} name="j"><socket_parent_frame>/ground</socket_parent_frame><socket_child_frame>/bodyset/b</socket_child_frame><coordinates>{cs}</coordinates></{kind}>"#
        )
    };
    for (kind, coords, bodies) in [
        ("WeldJoint", &[][..], 1),
        ("SliderJoint", &["x"][..], 2),
        ("UniversalJoint", &["a", "b"][..], 3),
        ("GimbalJoint", &["a", "b", "c"][..], 4),
        ("BallJoint", &["a", "b", "c"][..], 4),
        ("PlanarJoint", &["rz", "tx", "ty"][..], 4),
        ("FreeJoint", &["rx", "ry", "rz", "tx", "ty", "tz"][..], 7),
    ] {
        let m = Model::from_osim_str(&doc(&body("b", 1.0, "0 0 0"), &j(kind, coords), "")).unwrap();
        assert_eq!(m.nq(), coords.len(), "{kind}");
        assert_eq!(m.bodies().len(), bodies, "{kind}");
    }
    // A planar joint: rotation about z after the translations along x, y.
    let m = Model::from_osim_str(&doc(
        &body("b", 1.0, "0 0 0"),
        &j("PlanarJoint", &["rz", "tx", "ty"]),
        "",
    ))
    .unwrap();
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &mut ws, &[0.5, 1.0, 2.0], &Se3::identity()).unwrap();
    let pose = frame_pose(&m, &ws, m.frame_id("b").unwrap());
    let want = Se3::from_translation(Vector3::new(1.0, 2.0, 0.0)) * Se3::from_xyz_rpy([0.0; 3], [0.0, 0.0, 0.5]);
    assert!((pose.to_matrix() - want.to_matrix()).norm() < 1e-15);
}

/// A BallJoint's coordinates are OpenSim's body-fixed X-Y-Z Euler angles
/// (BallJoint.h: "a fixed 1-2-3 (X-Y-Z) body-fixed Euler sequence"): the
/// child turns by `Rx(a) Ry(b) Rz(c)`, composed here from elementary rotations.
#[test]
fn a_ball_joint_turns_by_its_body_fixed_xyz_angles() {
    let joint = r#"<BallJoint name="ball"><socket_parent_frame>/ground</socket_parent_frame><socket_child_frame>/bodyset/b</socket_child_frame>
        <coordinates><Coordinate name="rx"/><Coordinate name="ry"/><Coordinate name="rz"/></coordinates></BallJoint>"#;
    let m = Model::from_osim_str(&doc(&body("b", 1.0, "0.1 -0.2 0.3"), joint, "")).unwrap();
    assert_eq!(m.joint_names().collect::<Vec<_>>(), ["rx", "ry", "rz"]);
    assert_eq!((m.nq(), m.nqdot()), (3, 3));
    let (a, b, c) = (0.7, -1.2, 2.5);
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &mut ws, &[a, b, c], &Se3::identity()).unwrap();
    let pose = frame_pose(&m, &ws, m.frame_id("b").unwrap());
    let turn = |axis: Vector3<f64>, angle: f64| {
        nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle)
    };
    let want = turn(Vector3::x(), a) * turn(Vector3::y(), b) * turn(Vector3::z(), c);
    assert!((pose.rotation - want.matrix()).norm() < 1e-15);
    assert!(pose.translation.norm() < 1e-15);
}

fn osim_err(xml: &str) -> RmpError {
    Model::from_osim_str(xml).unwrap_err()
}

#[test]
fn bad_documents_get_typed_errors_naming_the_element() {
    let parse = |xml: String, needle: &str| {
        let e = osim_err(&xml);
        assert!(
            matches!(&e, RmpError::OsimParse(m) if m.contains(needle)),
            "want '{needle}', got {e}"
        );
    };
    let invalid = |xml: String, needle: &str| {
        let e = osim_err(&xml);
        assert!(
            matches!(&e, RmpError::InvalidModel(m) if m.contains(needle)),
            "want '{needle}', got {e}"
        );
    };
    parse(
        "<OpenSimDocument Version=\"40000\"><Model>".into(),
        "OpenSim model text",
    );
    parse(leg().replace("<mass>3</mass>", "<mass>NaN</mass>"), "<mass>");
    parse(leg().replace("0 -0.4 0", "0 x 0"), "'x' is not a number");
    parse(
        leg().replace("SimmSpline>", "StepFunction>"),
        "unknown function type 'StepFunction'",
    );
    parse(
        leg()
            .replace("knee_angle\"", "hip_flexion\"")
            .replace("<coordinates>knee_angle<", "<coordinates>hip_flexion<"),
        "declared twice",
    );
    parse(
        leg().replace("<x>-2 -1 0 1 2</x>", "<x>-2 -1 0 0 2</x>"),
        "strictly increasing",
    );
    parse(
        leg().replace("thigh_offset</socket_parent_frame>", "nowhere</socket_parent_frame>"),
        "no body or frame 'nowhere'",
    );
    invalid(
        leg().replace("Version=\"40000\"", "Version=\"30000\""),
        "OpenSim 3.x document (Version=\"30000\")",
    );
    invalid(
        leg()
            .replace("<PinJoint", "<EllipsoidJoint")
            .replace("</PinJoint>", "</EllipsoidJoint>"),
        "'EllipsoidJoint' is not supported",
    );
    invalid(
        leg().replace("/bodyset/thigh</socket_parent>", "/bodyset/shank</socket_parent>"),
        "does not connect to the ground",
    );
    assert!(matches!(
        osim_err(&leg().replace("<mass>3</mass>", "<mass>-3</mass>")),
        RmpError::NonPhysicalInertia(m) if m.contains("negative")
    ));
}

fn gait2392() -> String {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../rmp-py/tests/data/opensim/subject01_simbody_adjusted.osim"
    );
    std::fs::read_to_string(path).unwrap()
}

#[test]
fn gait2392_loads_with_its_23_coordinates() {
    let m = Model::from_osim_str(&gait2392()).unwrap();
    assert_eq!(m.nq(), 23);
    assert_eq!(
        m.joint_names().take(7).collect::<Vec<_>>(),
        [
            "pelvis_tilt",
            "pelvis_list",
            "pelvis_rotation",
            "pelvis_tx",
            "pelvis_ty",
            "pelvis_tz",
            "hip_flexion_r"
        ]
    );
    // The knees' translations are splines of the knee angles (4 coupled joints).
    assert_eq!(m.coupled_joints().len(), 4);
    assert!(m.warnings().is_empty(), "{:?}", m.warnings());
    // The sum of the file's <mass> entries, found by a plain text scan.
    let text = gait2392();
    let masses: f64 = text
        .split("<mass>")
        .skip(1)
        .map(|rest| rest[..rest.find('<').unwrap()].trim().parse::<f64>().unwrap())
        .sum();
    assert!(
        (m.total_mass() - masses).abs() < 1e-12 * masses,
        "{} vs {masses}",
        m.total_mass()
    );
    assert_eq!(
        m.frame_id("tibia_r").map(|f| m.frames()[f].name.as_str()),
        Ok("tibia_r")
    );
}
