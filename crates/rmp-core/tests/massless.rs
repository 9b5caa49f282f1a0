//! Robots without mass (a URDF without any `<inertial>`, an MJCF whose geoms
//! are all massless: kinematic stubs, grippers) load; kinematics and frame
//! Jacobians are those of the same robot with mass, and whatever needs mass
//! is an `Undefined` error at that call, naming the missing mass.

use nalgebra::Vector3;
use rmp_core::algorithm::shaping::{InertiaShaper, ShapingOptions, ShapingTarget};
use rmp_core::algorithm::{
    center_of_mass, centroidal_momentum, centroidal_momentum_matrix, com_jacobian, crb_inertia,
    crb_inertia_jacobian::crb_inertia_jacobian, equimomental_ellipsoid, forward_kinematics, frame_jacobian, frame_pose,
    rmp_state, Ground,
};
use rmp_core::{BaseKind, InertiaFrame, Model, RmpError, RobotState, Se3, Twist, Workspace};

/// A two-link arm on a floating base; `inertial` is put in every link.
fn arm(inertial: &str) -> String {
    format!(
        r#"<robot name="arm">
  <link name="base">{inertial}</link><link name="upper">{inertial}</link><link name="lower">{inertial}</link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0.1 0 0.2" rpy="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2"/></joint>
  <joint name="elbow" type="continuous"><parent link="upper"/><child link="lower"/>
    <origin xyz="0 0 0.4"/><axis xyz="1 0 1"/></joint>
  <joint name="tool_mount" type="fixed"><parent link="lower"/><child link="tool"/><origin xyz="0 0.05 0.3" rpy="0 0.2 0"/></joint>
</robot>"#
    )
}

const INERTIAL: &str = r#"<inertial><origin xyz="0 0 0.1"/><mass value="1.5"/><inertia ixx="0.02" iyy="0.03" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>"#;

fn assert_no_mass<T: std::fmt::Debug>(result: rmp_core::Result<T>, what: &str) {
    match result {
        Err(RmpError::Undefined(m)) => assert!(m.contains("no mass"), "{what}: {m}"),
        other => panic!("{what}: want Undefined(no mass), got {other:?}"),
    }
}

#[test]
fn a_urdf_without_inertials_loads_with_kinematics_and_no_mass() {
    let stub = Model::from_urdf_str(&arm(""), BaseKind::Floating).unwrap();
    let massive = Model::from_urdf_str(&arm(INERTIAL), BaseKind::Floating).unwrap();
    assert_eq!(stub.total_mass(), 0.0);
    assert!(stub.warnings().is_empty());
    assert_eq!(stub.joint_names().collect::<Vec<_>>(), ["shoulder", "elbow"]);
    let (q, base) = (
        [0.4, -1.1],
        Se3::new(
            *nalgebra::Rotation3::from_euler_angles(0.1, -0.2, 0.3).matrix(),
            Vector3::new(0.5, -0.2, 1.0),
        ),
    );
    let (mut ws, mut ws_massive) = (Workspace::new(&stub), Workspace::new(&massive));
    forward_kinematics(&stub, &mut ws, &q, &base).unwrap();
    forward_kinematics(&massive, &mut ws_massive, &q, &base).unwrap();
    for name in ["base", "upper", "lower", "tool"] {
        let f = stub.frame_id(name).unwrap();
        let (a, b) = (frame_pose(&stub, &ws, f), frame_pose(&massive, &ws_massive, f));
        assert!((a.translation - b.translation).norm() < 1e-15 && (a.rotation - b.rotation).norm() < 1e-15);
        let ja = frame_jacobian(&stub, &mut ws, &q, &base, f).unwrap().clone();
        let jb = frame_jacobian(&massive, &mut ws_massive, &q, &base, f).unwrap().clone();
        assert!((ja - jb).abs().max() < 1e-15, "{name}");
    }
    // the spatial inertia about a frame is simply zero; what divides by the mass is undefined
    assert_eq!(
        crb_inertia(&stub, &mut ws, &q, &base, InertiaFrame::World)
            .unwrap()
            .mass,
        0.0
    );
    assert_no_mass(
        crb_inertia(&stub, &mut ws, &q, &base, InertiaFrame::Centroidal),
        "centroidal inertia",
    );
    assert_no_mass(center_of_mass(&stub, &mut ws, &q, &base), "CoM");
    assert_no_mass(com_jacobian(&stub, &mut ws, &q, &base).cloned(), "CoM Jacobian");
    assert_no_mass(
        centroidal_momentum(
            &stub,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &[0.3, 0.2],
                v0: Twist::zeros(),
            },
        ),
        "centroidal momentum",
    );
    assert_no_mass(
        centroidal_momentum_matrix(&stub, &mut ws, &q, &base).cloned(),
        "centroidal momentum matrix",
    );
    assert_no_mass(
        crb_inertia_jacobian(&stub, &mut ws, &q, &base, InertiaFrame::Centroidal).cloned(),
        "centroidal inertia Jacobian",
    );
    assert_no_mass(equimomental_ellipsoid(&stub, &mut ws, &q, &base), "ellipsoid");
    assert_no_mass(
        rmp_state(&stub, &mut ws, &q, &base, None, &Ground::flat(0.0), None),
        "RMP state",
    );
    let target = ShapingTarget {
        inertia: None,
        com: Some(Vector3::new(0.0, 0.0, 1.0)),
        frame: InertiaFrame::World,
        weights: None,
    };
    assert_no_mass(InertiaShaper::new(&stub, &target, ShapingOptions::default()), "shaping");
}

#[test]
fn an_mjcf_gripper_without_mass_loads() {
    // Visual geoms only (density 0 by class, mass 0, a mesh never read).
    let xml = r#"<mujoco><default><geom density="0"/></default><worldbody>
      <body name="palm"><geom type="box" size="0.05 0.05 0.02"/>
        <body name="finger" pos="0 0.03 0.05"><joint name="slide" type="slide" axis="0 1 0"/>
          <geom type="mesh" mesh="finger" mass="0"/><site name="tip" pos="0 0 0.04"/></body>
      </body></worldbody></mujoco>"#;
    let m = Model::from_mjcf_str(xml, ".").unwrap();
    assert_eq!((m.total_mass(), m.nq()), (0.0, 1));
    let mut ws = Workspace::new(&m);
    forward_kinematics(&m, &mut ws, &[0.01], &Se3::identity()).unwrap();
    let tip = frame_pose(&m, &ws, m.frame_id("tip").unwrap());
    assert!(
        (tip.translation - Vector3::new(0.0, 0.04, 0.09)).norm() < 1e-15,
        "{:?}",
        tip.translation
    );
    assert_no_mass(center_of_mass(&m, &mut ws, &[0.01], &Se3::identity()), "CoM");
}
