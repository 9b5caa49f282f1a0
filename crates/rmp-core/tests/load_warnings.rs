//! Loading real-world URDFs: what urdfdom and Pinocchio load, rmp
//! loads; non-physical link inertias and other doubtful input are warnings,
//! and strict mode refuses each of them. Also the limits as URDF means them and
//! inertia shaping honouring mimic joints' limits.

use nalgebra::{Matrix3, Vector3};
use rmp_core::algorithm::shaping::{InertiaShaper, ShapingOptions, ShapingTarget};
use rmp_core::algorithm::{center_of_mass, crb_inertia, equimomental_ellipsoid};
use rmp_core::{BaseKind, InertiaFrame, LoadOptions, Model, RmpError, Se3, Workspace};

const STRICT: LoadOptions = LoadOptions {
    base_kind: BaseKind::Floating,
    strict: true,
};

/// A base link `a` (1 kg) and a child `b` on revolute joint `j`; `{b_inertia}`
/// is b's `<inertia .../>` attributes, `{extra}` more elements.
fn robot(b_inertia: &str, extra: &str) -> String {
    format!(
        r#"<robot name="r">
  <link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.1 0.2 0.3"/><mass value="2"/><inertia {b_inertia}/></inertial></link>
  <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  {extra}
</robot>"#
    )
}

const GOOD: &str = r#"ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0""#;

fn load(xml: &str) -> Model {
    Model::from_urdf_str(xml, BaseKind::Floating).unwrap_or_else(|e| panic!("{e}\n{xml}"))
}

fn strict_err(xml: &str) -> String {
    Model::from_urdf_str_with(xml, &STRICT)
        .map(|_| ())
        .unwrap_err()
        .to_string()
}

/// b's rotational inertia about its CoM, read back from the model: body 1 is b
/// alone (about its frame), so `I_com = Ibar + m S(c)^2` with `c = h / m`.
fn b_inertia_at_com(model: &Model) -> Matrix3<f64> {
    model.bodies()[1].inertia.rotational_at_com()
}

#[test]
fn a_triangle_inequality_violation_is_a_warning_and_the_inertia_is_used_as_given() {
    // diag(1, 1, 3): 1 + 1 < 3 (the allegro hands, pr2's sensor mount).
    let xml = robot(r#"ixx="1" iyy="1" izz="3" ixy="0" ixz="0" iyz="0""#, "");
    let model = load(&xml);
    assert_eq!(model.warnings().len(), 1);
    let w = &model.warnings()[0];
    assert_eq!(w.link, "b");
    assert_eq!(
        w.message,
        "principal moments 1.000000e0, 1.000000e0, 3.000000e0 violate the triangle inequality"
    );
    assert_eq!(w.to_string(), format!("link 'b': {}", w.message));
    // Used as given: the CoM inertia read back is diag(1, 1, 3).
    let i = b_inertia_at_com(&model);
    assert!(
        (i - Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0))).norm() < 1e-12,
        "{i}"
    );
    // The total: a (1 kg, diag(1,1,1) at the origin) + b (2 kg at (0.1, 0.2, 0.3)),
    // about the world origin at q = 0: I_b + m (|c|^2 1 - c c^T) by the parallel-axis theorem.
    let mut ws = Workspace::new(&model);
    let world = crb_inertia(&model, &mut ws, &[0.0], &Se3::identity(), InertiaFrame::World).unwrap();
    let c = Vector3::new(0.1, 0.2, 0.3);
    let expected: Matrix3<f64> = Matrix3::identity()
        + Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0))
        + 2.0 * (c.norm_squared() * Matrix3::identity() - c * c.transpose());
    assert!((world.rotational - expected).norm() < 1e-12);
    // Strict: today's refusal, naming the link and the violation.
    let e = strict_err(&xml);
    assert_eq!(e, format!("non-physical inertia: link 'b': {}", w.message));
}

#[test]
fn an_indefinite_inertia_is_a_warning() {
    // tiago's antenna: one negative principal moment.
    let xml = robot(r#"ixx="-0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0""#, "");
    let model = load(&xml);
    let msgs: Vec<String> = model.warnings().iter().map(ToString::to_string).collect();
    assert_eq!(
        msgs,
        ["link 'b': inertia matrix is not positive semi-definite (principal moments -1.000000e-1, 1.000000e-1, 1.000000e-1)"]
    );
    assert!((b_inertia_at_com(&model)[(0, 0)] + 0.1).abs() < 1e-12);
    let e = strict_err(&xml);
    assert!(
        e.contains("link 'b'") && e.contains("not positive semi-definite"),
        "{e}"
    );
}

#[test]
fn rounding_noise_below_zero_is_a_warning_not_an_error() {
    // The bases of anymal, b1, go1, hyq: a principal moment of -2.2e-22 next to 0 and 3e-6.
    let xml = robot(r#"ixx="-2.220446e-22" iyy="0" izz="3e-6" ixy="0" ixz="0" iyz="0""#, "");
    let model = load(&xml);
    assert_eq!(model.warnings().len(), 1);
    assert!(
        model.warnings()[0].message.contains("triangle inequality"),
        "{:?}",
        model.warnings()
    );
    assert!(strict_err(&xml).contains("link 'b'"));
}

#[test]
fn a_clean_robot_has_no_warnings_and_strict_loads_it() {
    assert!(load(&robot(GOOD, "")).warnings().is_empty());
    assert!(Model::from_urdf_str_with(&robot(GOOD, ""), &STRICT).is_ok());
    assert!(Model::humanoid().warnings().is_empty());
}

#[test]
fn what_no_computation_can_use_is_still_an_error() {
    for (inertia, mass, what) in [
        (GOOD, "NaN", "finite"),
        (GOOD, "inf", "finite"),
        (
            r#"ixx="NaN" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0""#,
            "2",
            "finite",
        ),
        (GOOD, "-2", "negative"),
    ] {
        let xml = robot(inertia, "").replace(r#"<mass value="2"/>"#, &format!(r#"<mass value="{mass}"/>"#));
        for options in [LoadOptions::default(), STRICT] {
            let e = Model::from_urdf_str_with(&xml, &options).unwrap_err();
            assert!(matches!(e, RmpError::NonPhysicalInertia(_)), "{e}");
            assert!(
                e.to_string().contains("link 'b'") && e.to_string().contains(what),
                "{e}"
            );
        }
    }
}

#[test]
fn the_ellipsoid_of_a_non_physical_whole_body_is_a_clear_error_at_that_call() {
    // One link only, violating the triangle inequality: the robot's own centroidal
    // inertia is diag(1, 1, 3), which no ellipsoid has.
    let xml = r#"<robot name="r"><link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="3" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"#;
    let model = load(xml);
    assert_eq!(model.warnings().len(), 1);
    let mut ws = Workspace::new(&model);
    let e = equimomental_ellipsoid(&model, &mut ws, &[], &Se3::identity()).unwrap_err();
    assert!(matches!(e, RmpError::Undefined(_)), "{e}");
    assert!(e.to_string().contains("centroidal inertia is not physical"), "{e}");
    // Whole-body quantities that exist are computed from the inertia as given.
    assert_eq!(
        center_of_mass(&model, &mut ws, &[], &Se3::identity()).unwrap(),
        Vector3::zeros()
    );
}

#[test]
fn an_inverted_joint_range_is_a_warning_and_unlimited() {
    let xml = robot(GOOD, "").replace(r#"lower="-1" upper="1""#, r#"lower="1" upper="-1""#);
    let model = load(&xml);
    assert_eq!(
        (model.joints()[0].lower, model.joints()[0].upper),
        (f64::NEG_INFINITY, f64::INFINITY)
    );
    assert_eq!(model.warnings().len(), 1);
    assert_eq!(model.warnings()[0].link, "b");
    assert!(model.warnings()[0]
        .message
        .contains("joint 'j': its lower limit 1 is above its upper limit -1"));
    assert!(strict_err(&xml).contains("lower limit 1 is above its upper limit -1"));
}

#[test]
fn a_mimic_joint_without_a_movable_leader_is_a_warning_and_a_joint_of_q() {
    // alex_psyonic_hands: `<mimic joint="index_q1">` where the joint is `Left_index_q1`.
    let extra = r#"<link name="c"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="m" type="revolute"><parent link="b"/><child link="c"/><mimic joint="nope"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>"#;
    let xml = robot(GOOD, extra);
    let model = load(&xml);
    assert_eq!(model.joint_names().collect::<Vec<_>>(), ["j", "m"]);
    assert!(model.mimic_joints().is_empty());
    assert_eq!((model.joints()[1].lower, model.joints()[1].upper), (-2.0, 2.0));
    assert_eq!(model.warnings().len(), 1);
    assert_eq!(
        model.warnings()[0].to_string(),
        "link 'c': joint 'm' mimics 'nope', which does not exist; it is loaded as an independent joint of q"
    );
    assert!(strict_err(&xml).contains("joint 'm' mimics 'nope', which does not exist"));
    // A cycle of mimic joints, and a mimic of a fixed joint, likewise.
    let cycle = robot(GOOD, &extra.replace(r#"joint="nope""#, r#"joint="m""#));
    assert!(load(&cycle).warnings()[0].message.contains("cycle"));
    let fixed = robot(
        GOOD,
        &format!(
            r#"{}<link name="d"/><joint name="w" type="fixed"><parent link="a"/><child link="d"/></joint>"#,
            extra.replace(r#"joint="nope""#, r#"joint="w""#)
        ),
    );
    assert!(load(&fixed).warnings()[0]
        .message
        .contains("which is not a movable joint"));
}

#[test]
fn chains_of_mimic_joints_compose() {
    // n mimics m (x3, +0.1), m mimics j (x-2, +0.5): n = 3 (-2 q + 0.5) + 0.1.
    let extra = r#"<link name="c"/><link name="d"/>
      <joint name="m" type="continuous"><parent link="b"/><child link="c"/><mimic joint="j" multiplier="-2" offset="0.5"/></joint>
      <joint name="n" type="continuous"><parent link="c"/><child link="d"/><mimic joint="m" multiplier="3" offset="0.1"/></joint>"#;
    let model = load(&robot(GOOD, extra));
    assert!(model.warnings().is_empty());
    assert_eq!(model.nq(), 1);
    let n = model.mimic_joints().iter().find(|m| m.name == "n").unwrap();
    let q = 0.3;
    assert!((model.body_joint_value(n.body, &[q]) - (3.0 * (-2.0 * q + 0.5) + 0.1)).abs() < 1e-15);
}

#[test]
fn a_mimic_joint_whose_limits_its_leader_cannot_meet_is_a_warning() {
    // follower = q + 5 in [-1, 1] needs q in [-6, -4]; the leader has [-1, 1].
    let extra = r#"<link name="c"/>
      <joint name="m" type="revolute"><parent link="b"/><child link="c"/><mimic joint="j" offset="5"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;
    let xml = robot(GOOD, extra);
    let model = load(&xml);
    assert_eq!(model.joint_range(0), (-1.0, 1.0));
    assert_eq!(model.warnings().len(), 1);
    assert!(
        model.warnings()[0].message.contains("mimic joint 'm'"),
        "{:?}",
        model.warnings()
    );
    assert!(strict_err(&xml).contains("mimic joint 'm'"));
}

#[test]
fn joint_limits_as_urdf_means_them() {
    let limits = |limit: &str, kind: &str| {
        let xml = robot(GOOD, "")
            .replace(r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#, limit)
            .replace(r#"type="revolute""#, &format!(r#"type="{kind}""#));
        let m = load(&xml);
        (m.joints()[0].lower, m.joints()[0].upper)
    };
    let inf = f64::INFINITY;
    // lower == upper: a locked range, not "unlimited".
    assert_eq!(
        limits(
            r#"<limit lower="0.5" upper="0.5" effort="1" velocity="1"/>"#,
            "revolute"
        ),
        (0.5, 0.5)
    );
    assert_eq!(
        limits(r#"<limit lower="0" upper="0" effort="1" velocity="1"/>"#, "prismatic"),
        (0.0, 0.0)
    );
    // Missing attributes: urdfdom's default of 0 (so <limit effort velocity/> locks the joint at 0).
    assert_eq!(limits(r#"<limit effort="1" velocity="1"/>"#, "revolute"), (0.0, 0.0));
    assert_eq!(
        limits(r#"<limit upper="2" effort="1" velocity="1"/>"#, "revolute"),
        (0.0, 2.0)
    );
    // No <limit> at all (urdfdom refuses the joint): unlimited.
    assert_eq!(limits("", "revolute"), (-inf, inf));
    assert_eq!(limits("", "prismatic"), (-inf, inf));
    // Continuous joints ignore any limit.
    assert_eq!(
        limits(r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#, "continuous"),
        (-inf, inf)
    );
    // velocity is not read (urdfdom and urdf-rs require it): any text loads.
    // effort is read (the torque QP's limits), absent meaning unlimited.
    assert_eq!(limits(r#"<limit lower="-1" upper="1"/>"#, "revolute"), (-1.0, 1.0));
    assert_eq!(
        limits(r#"<limit lower="-1" upper="1" effort="1" velocity="NaN"/>"#, "revolute"),
        (-1.0, 1.0)
    );
    // A non-numeric effort is a malformed file, as urdfdom has it.
    let bad = robot(GOOD, "").replace(
        r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#,
        r#"<limit lower="-1" upper="1" effort="x" velocity="1"/>"#,
    );
    let err = Model::from_urdf_str(&bad, BaseKind::Floating).unwrap_err().to_string();
    assert!(err.contains("invalid float literal"), "{err}");
}

#[test]
fn inertia_shaping_keeps_mimic_followers_within_their_limits() {
    // Leader j in [-1, 1]; follower m = 2 j + 0.1 in [-0.5, 0.5] bounds j to [-0.3, 0.2].
    // The follower's link c carries 5 kg 1 m off its axis, so the CoM moves with m.
    let extra = r#"<link name="c"><inertial><origin xyz="1 0 0"/><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="m" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 0 1"/><mimic joint="j" multiplier="2" offset="0.1"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>"#;
    let model = Model::from_urdf_str(&robot(GOOD, extra), BaseKind::Fixed).unwrap();
    assert!(model.warnings().is_empty());
    let (lo, hi) = model.joint_range(0);
    assert!((lo + 0.3).abs() < 1e-15 && (hi - 0.2).abs() < 1e-15, "{lo} {hi}");
    // The CoM at j = 0.6 (follower 1.3, past its limit) as the target: the solver
    // must stop with the follower at its upper limit 0.5 (j = 0.2).
    let mut ws = Workspace::new(&model);
    let target_com = center_of_mass(&model, &mut ws, &[0.6], &Se3::identity()).unwrap();
    let target = ShapingTarget {
        inertia: None,
        com: Some(target_com),
        frame: InertiaFrame::World,
        weights: None,
    };
    let mut shaper = InertiaShaper::new(&model, &target, ShapingOptions::default()).unwrap();
    let res = shaper.solve(&model, &[0.0], &Se3::identity()).unwrap();
    let follower = model.mimic_joints()[0].body;
    let m = model.body_joint_value(follower, &res.q);
    assert!(m <= 0.5 + 1e-12, "follower at {m}, past its limit 0.5");
    assert!(
        (res.q[0] - 0.2).abs() < 1e-9,
        "leader at {}, expected to stop at 0.2",
        res.q[0]
    );
}

#[test]
fn what_urdfdom_accepts_for_kinematics_and_inertia_is_accepted() {
    // Each of these urdf-rs refuses on its own; urdfdom loads them (visual and
    // collision failures do not fail a link there) and none matters for kinematics
    // or inertia.
    let link_extras = [
        // icub, romeo_laas_small: <texture/> without a filename.
        r#"<visual><geometry><box size="1 1 1"/></geometry><material name="m"><texture/></material></visual>"#,
        r#"<visual><geometry><box size="1 1 1"/></geometry><material name="m"/></visual>"#,
        "<visual/>",
        "<collision/>",
        r#"<visual><geometry/></visual>"#,
        r#"<collision><geometry><mesh/></geometry></collision>"#,
        r#"<collision><geometry><capsule radius="1"/></geometry></collision>"#,
        r#"<visual><geometry><cone radius="1"/></geometry></visual>"#,
        r#"<visual><origin xyz="1 2"/><geometry><sphere/></geometry></visual>"#,
        // A second <inertial> is ignored (urdfdom reads the first).
        r#"<inertial><mass value="100"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>"#,
        r#"<sensor name="s"/>"#,
    ];
    let joint_extras = [
        r#"<dynamics/>"#,
        r#"<dynamics damping="x"/>"#,
        r#"<calibration rising="x"/>"#,
        r#"<safety_controller soft_lower_limit="1"/>"#,
    ];
    let top_extras = [
        r#"<material name="t"><texture/></material>"#,
        r#"<material name="u"/>"#,
        r#"<gazebo reference="b"><material>Gazebo/Grey</material></gazebo>"#,
        r#"<transmission name="t"><type>x</type><joint name="j"/></transmission>"#,
    ];
    let reference = load(&robot(GOOD, ""));
    let check = |xml: String| {
        assert_ne!(xml, robot(GOOD, ""), "the extra element was not inserted");
        let m = load(&xml);
        assert!(m.warnings().is_empty(), "{:?}", m.warnings());
        assert_eq!(m.total_mass(), reference.total_mass(), "{xml}");
        assert_eq!(m.bodies()[1].inertia, reference.bodies()[1].inertia, "{xml}");
        assert_eq!(
            m.bodies()[1].parent_from_joint.translation,
            reference.bodies()[1].parent_from_joint.translation
        );
        assert_eq!((m.joints()[0].lower, m.joints()[0].upper), (-1.0, 1.0));
    };
    for extra in link_extras {
        check(robot(GOOD, "").replace(
            r#"</inertial></link>
  <joint"#,
            &format!("</inertial>{extra}</link>\n  <joint"),
        ));
    }
    for extra in joint_extras {
        check(robot(GOOD, "").replace(
            r#"velocity="1"/></joint>"#,
            &format!(r#"velocity="1"/>{extra}</joint>"#),
        ));
    }
    for extra in top_extras {
        check(robot(GOOD, extra));
    }
    // Namespace prefixes nobody declared (tinyxml2, beneath urdfdom, ignores
    // namespaces; RustyXML, beneath urdf-rs, refused them), in tags and
    // attributes, at the top and inside links and joints.
    check(robot(
        GOOD,
        r#"<gazebo:plugin name="p"><sensor:camera/></gazebo:plugin>"#,
    ));
    check(robot(GOOD, "").replace(r#"<link name="b">"#, r#"<link name="b" xacro:hint="1">"#));
    check(robot(GOOD, "").replace(
        "</inertial></link>\n  <joint",
        "</inertial><visual><foo:bar x:y='>'/></visual></link>\n  <joint",
    ));
    check(robot(GOOD, "").replace(
        r#"velocity="1"/></joint>"#,
        r#"velocity="1"/><hw:transmission/></joint>"#,
    ));
    // A prefixed element is not a URDF element, declared or not.
    check(robot(GOOD, r#"<ext:link name="zz"/>"#));
    check(format!(
        r#"<robot xmlns:ext="urn:x" {}"#,
        &robot(GOOD, r#"<ext:link name="zz"/>"#)["<robot ".len()..]
    ));
    // Joint defaults as urdfdom's: no <origin> is the identity, no <axis> is x.
    let m = load(&robot(GOOD, "").replace(r#"<axis xyz="0 0 1"/>"#, ""));
    assert_eq!(m.bodies()[1].screw.as_slice(), &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(m.bodies()[1].parent_from_joint.translation, Vector3::zeros());
    // <axis/> without xyz is urdfdom's zero axis, which no joint can turn about.
    let e = Model::from_urdf_str(
        &robot(GOOD, "").replace(r#"<axis xyz="0 0 1"/>"#, "<axis/>"),
        BaseKind::Floating,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("joint 'j' has a zero or non-finite axis"), "{e}");
    // Malformed kinematics stay errors: a joint origin of two numbers.
    let e = Model::from_urdf_str(
        &robot(GOOD, "").replace(r#"<axis xyz="0 0 1"/>"#, r#"<origin xyz="1 2"/>"#),
        BaseKind::Floating,
    )
    .unwrap_err();
    assert!(matches!(e, RmpError::UrdfParse(_)), "{e}");
    // A document that is not a URDF (an SDF, an MJCF) is named as such.
    let e = Model::from_urdf_str(r#"<mujoco model="m"><worldbody/></mujoco>"#, BaseKind::Floating)
        .unwrap_err()
        .to_string();
    assert!(e.contains("root element is <mujoco>, not <robot>"), "{e}");
    // And an empty robot (ur3.urdf) stays a clear error.
    let e = Model::from_urdf_str(r#"<robot name="ur3"></robot>"#, BaseKind::Floating)
        .unwrap_err()
        .to_string();
    assert!(e.contains("the URDF has no links"), "{e}");
}

#[test]
fn an_incomplete_inertial_is_read_as_urdfdom_reads_it_with_a_warning() {
    // urdfdom parses <mass>, then <inertia> and its six attributes, stopping at
    // the first missing or non-numeric one, and keeps the link (Pinocchio 4.1
    // loads such a link with mass 0, or with the mass and a zero inertia).
    let cases = [
        (
            r#"<mass value="2"/>"#,
            "",
            0.0,
            "no <mass> with a numeric value; the link is massless",
        ),
        (
            r#"<mass value="2"/>"#,
            r#"<mass value="abc"/>"#,
            0.0,
            "no <mass> with a numeric value",
        ),
        (
            r#"<mass value="2"/>"#,
            r#"<mass/>"#,
            0.0,
            "no <mass> with a numeric value",
        ),
        (
            GOOD,
            "",
            2.0,
            "has no <inertia>; loaded as a point mass of 2 kg at the inertial origin",
        ),
        (
            r#"izz="0.1""#,
            "",
            2.0,
            "has no numeric 'izz' in its <inertia>; loaded as a point mass of 2 kg",
        ),
        (r#"ixy="0""#, r#"ixy="x""#, 2.0, "has no numeric 'ixy' in its <inertia>"),
    ];
    for (from, to, mass, message) in cases {
        let xml = robot(GOOD, "");
        let xml = if from == GOOD {
            xml.replace(&format!("<inertia {GOOD}/>"), "")
        } else {
            // Only b's inertial: it comes after a's in the text.
            let at = xml.find(r#"<link name="b">"#).unwrap();
            format!("{}{}", &xml[..at], xml[at..].replacen(from, to, 1))
        };
        let model = load(&xml);
        assert_eq!(model.warnings().len(), 1, "{xml}");
        let w = &model.warnings()[0];
        assert_eq!(w.link, "b");
        assert!(w.message.contains(message), "{}", w.message);
        let b = &model.bodies()[1].inertia;
        assert_eq!(b.mass, mass);
        if mass > 0.0 {
            // A point mass at the inertial origin (0.1, 0.2, 0.3): zero inertia about its CoM.
            assert!((b.com() - Vector3::new(0.1, 0.2, 0.3)).norm() < 1e-15);
            assert!(b.rotational_at_com().norm() < 1e-15);
        }
        let e = strict_err(&xml);
        assert!(e.contains("link 'b'") && e.contains(message), "{e}");
    }
}

#[test]
fn a_floating_joint_from_a_massless_world_link_is_the_floating_base() {
    // `world --floating--> a`: the same robot as without the world link (the
    // floating joint's origin is absorbed by the base pose T0).
    let plain = load(&robot(GOOD, ""));
    let xml = robot(
        GOOD,
        r#"<link name="world"/><joint name="float" type="floating"><origin xyz="1 2 3" rpy="0.1 0 0"/><parent link="world"/><child link="a"/></joint>"#,
    );
    for kind in [BaseKind::Floating, BaseKind::Fixed] {
        let m = Model::from_urdf_str(&xml, kind).unwrap();
        assert!(m.warnings().is_empty());
        assert_eq!(m.joint_names().collect::<Vec<_>>(), ["j"]);
        assert_eq!(m.link_names().collect::<Vec<_>>(), ["a", "b"]);
        assert!(m.frame_id("world").is_err(), "the world is not a frame of the robot");
        assert_eq!(m.bodies()[0].inertia, plain.bodies()[0].inertia);
        assert_eq!(m.bodies()[1].inertia, plain.bodies()[1].inertia);
        assert_eq!(
            m.bodies()[1].parent_from_joint.translation,
            plain.bodies()[1].parent_from_joint.translation
        );
    }
    // Anywhere else, or below a root with mass, a floating joint is refused by name.
    let heavy = xml.replace(
        r#"<link name="world"/>"#,
        &format!(r#"<link name="world"><inertial><mass value="1"/><inertia {GOOD}/></inertial></link>"#),
    );
    let e = Model::from_urdf_str(&heavy, BaseKind::Floating)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("joint 'float' has type Floating") && e.contains("massless root link"),
        "{e}"
    );
    // A planar joint there is three coordinates of q (tests/planar.rs), the world a body.
    let planar = xml.replace(r#"type="floating""#, r#"type="planar""#);
    let m = Model::from_urdf_str(&planar, BaseKind::Floating).unwrap();
    assert_eq!(
        m.joint_names().collect::<Vec<_>>(),
        ["float_x", "float_y", "float_yaw", "j"]
    );
}
