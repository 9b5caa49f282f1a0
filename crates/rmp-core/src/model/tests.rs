//! Model building from URDF: structure, merging, mimic joints and every error.

use super::*;
use crate::RmpError;

const TWO_LINKS: &str = r#"<robot name="r">
  <link name="a"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><origin xyz="0 0 0.5"/><mass value="2"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 2"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

fn err(xml: &str) -> RmpError {
    Model::from_urdf_str(xml, BaseKind::Floating).unwrap_err()
}

#[test]
fn humanoid_structure() {
    let m = Model::humanoid();
    assert_eq!(m.nq(), 28);
    assert_eq!(m.nv(), 34);
    assert!((m.total_mass() - 49.3).abs() < 1e-9, "{}", m.total_mass());
    for f in [
        "left_sole",
        "right_sole",
        "left_hand",
        "right_hand",
        "chest_battery",
        "head_camera_link",
        "pelvis",
    ] {
        assert!(m.frame_id(f).is_ok(), "{f}");
    }
    // Welded links are frames, not bodies.
    assert!(!m.link_names().any(|l| l == "left_sole"));
    assert_eq!(m.link_names().count(), 29);
    assert_eq!(m.joint_names().next(), Some("left_hip_yaw"));
    // Parents come before children.
    for (i, b) in m.bodies().iter().enumerate().skip(1) {
        assert!(b.parent.unwrap() < i);
    }
}

#[test]
fn axis_is_normalized_and_limits_kept() {
    let m = Model::from_urdf_str(TWO_LINKS, BaseKind::Floating).unwrap();
    let b = &m.bodies()[1];
    assert_eq!(b.screw.as_slice(), &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    assert_eq!((m.joints()[0].lower, m.joints()[0].upper), (-1.0, 1.0));
    assert_eq!((m.joints()[0].effort, m.joints()[0].velocity), (1.0, 1.0));
    assert_eq!(m.total_mass(), 3.0);
    // A velocity limit as written; missing, zero or not a number: unknown.
    for (limit, expected) in [
        (r#"velocity="3.5""#, 3.5),
        ("", f64::INFINITY),
        (r#"velocity="0""#, f64::INFINITY),
        (r#"velocity="fast""#, f64::INFINITY),
    ] {
        let xml = TWO_LINKS.replace(r#"velocity="1""#, limit);
        let m = Model::from_urdf_str(&xml, BaseKind::Floating).unwrap();
        assert_eq!(m.joints()[0].velocity, expected, "{limit}");
    }
}

#[test]
fn fixed_links_merge_their_inertia_into_the_parent_body() {
    let xml = TWO_LINKS.replace("</robot>", r#"
      <link name="c"><inertial><mass value="4"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
      <joint name="weld" type="fixed"><parent link="b"/><child link="c"/><origin xyz="1 0 0"/></joint></robot>"#);
    let m = Model::from_urdf_str(&xml, BaseKind::Floating).unwrap();
    assert_eq!(m.bodies().len(), 2);
    let b = &m.bodies()[1].inertia;
    assert_eq!(b.mass, 6.0);
    // First moment: 2 kg at z = 0.5 plus 4 kg at x = 1.
    assert!((b.first_moment - nalgebra::Vector3::new(4.0, 0.0, 1.0)).norm() < 1e-15);
    let c = &m.frames()[m.frame_id("c").unwrap()];
    assert_eq!((c.body, c.body_from_frame.translation.x), (1, 1.0));
}

#[test]
fn mimic_joints_follow_their_leader_and_are_not_in_q() {
    let xml = TWO_LINKS.replace("</robot>", r#"
      <link name="c"/>
      <joint name="m" type="revolute"><parent link="b"/><child link="c"/><mimic joint="j" multiplier="-2" offset="0.1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#);
    let m = Model::from_urdf_str(&xml, BaseKind::Floating).unwrap();
    assert_eq!(m.nq(), 1);
    assert!((m.body_joint_value(2, &[0.3]) - (-0.6 + 0.1)).abs() < 1e-15);
    assert_eq!(m.body_column(2, &[0.3]), Some((0, -2.0)));
}

#[test]
fn bad_urdfs_get_errors_that_name_the_problem() {
    assert!(matches!(err("<robot"), RmpError::UrdfParse(_)));
    let e = err(&TWO_LINKS.replace("revolute", "wobbly")).to_string();
    assert!(e.contains("wobbly"), "{e}");
    let e = err(&TWO_LINKS.replace(r#"<child link="b"/>"#, r#"<child link="zzz"/>"#)).to_string();
    assert!(e.contains("child link 'zzz'"), "{e}");
    let e = err(&TWO_LINKS.replace(r#"<parent link="a"/>"#, r#"<parent link="nope"/>"#)).to_string();
    assert!(e.contains("parent link 'nope'"), "{e}");
    let cycle = TWO_LINKS.replace(
        "</robot>",
        r#"<joint name="back" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
    );
    assert!(err(&cycle).to_string().contains("cycle"));
    let two_roots = TWO_LINKS.replace("</robot>", r#"<link name="lonely"/></robot>"#);
    let e = err(&two_roots).to_string();
    assert!(e.contains("several root links") && e.contains("lonely"), "{e}");
    let dup = TWO_LINKS.replace(r#"<link name="b">"#, r#"<link name="a">"#);
    assert!(err(&dup).to_string().contains("duplicate link name 'a'"));
    let dup_joint = TWO_LINKS.replace(
        "</robot>",
        r#"<link name="c"/><joint name="j" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#,
    );
    assert!(err(&dup_joint).to_string().contains("duplicate joint name 'j'"));
    let e = err(&TWO_LINKS.replace(r#"<mass value="2"/>"#, r#"<mass value="-2"/>"#)).to_string();
    assert!(e.contains("link 'b'") && e.contains("negative"), "{e}");
    let e = err(&TWO_LINKS.replace(r#"<mass value="2"/>"#, r#"<mass value="NaN"/>"#)).to_string();
    assert!(e.contains("link 'b'") && e.contains("finite"), "{e}");
    // Non-physical inertias are warnings (crates/rmp-core/tests/load_warnings.rs), errors when strict.
    let strict = LoadOptions {
        strict: true,
        ..LoadOptions::default()
    };
    let e = Model::from_urdf_str_with(&TWO_LINKS.replace(r#"ixx="0.1""#, r#"ixx="-0.1""#), &strict)
        .unwrap_err()
        .to_string();
    assert!(e.contains("link 'b'") && e.contains("positive semi-definite"), "{e}");
    let e = Model::from_urdf_str_with(&TWO_LINKS.replace(r#"ixx="0.1""#, r#"ixx="0.5""#), &strict)
        .unwrap_err()
        .to_string();
    assert!(e.contains("link 'b'") && e.contains("triangle inequality"), "{e}");
    let e = err(&TWO_LINKS.replace(r#"xyz="0 0 2""#, r#"xyz="0 0 0""#)).to_string();
    assert!(e.contains("joint 'j'") && e.contains("zero"), "{e}");
    let e = err(&TWO_LINKS.replace("revolute", "floating")).to_string();
    assert!(e.contains("Floating") && e.contains("supported"), "{e}");
}

#[test]
fn a_deep_chain_builds_without_recursion() {
    let n = 20_000;
    let mut xml = String::from(r#"<robot name="chain"><link name="l0"/>"#);
    for i in 1..=n {
        xml += &format!(
            r#"<link name="l{i}"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
            <joint name="j{i}" type="continuous"><parent link="l{}"/><child link="l{i}"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/></joint>"#,
            i - 1
        );
    }
    xml += "</robot>";
    let m = Model::from_urdf_str(&xml, BaseKind::Fixed).unwrap();
    assert_eq!(m.nq(), n);
    let mut ws = crate::Workspace::new(&m);
    let com = crate::algorithm::center_of_mass(&m, &mut ws, &vec![0.0; n], &crate::Se3::identity()).unwrap();
    assert!((com.z - 0.1 * (n as f64 + 1.0) / 2.0).abs() < 1e-6);
}

#[test]
fn urdf_files_are_read_with_bounds() {
    let e = Model::from_urdf_file("/dev/zero", BaseKind::Floating)
        .unwrap_err()
        .to_string();
    assert!(e.contains("/dev/zero") && e.contains("not a regular file"), "{e}");
    let e = Model::from_urdf_file("/no/such/robot.urdf", BaseKind::Floating).unwrap_err();
    assert!(matches!(e, RmpError::Io { .. }) && e.to_string().contains("robot.urdf"));
    let dir = std::env::temp_dir().join(format!("rmp-urdf-test-{}", std::process::id()));
    std::fs::write(&dir, TWO_LINKS).unwrap();
    assert_eq!(Model::from_urdf_file(&dir, BaseKind::Floating).unwrap().nq(), 1);
    std::fs::remove_file(&dir).unwrap();
}
