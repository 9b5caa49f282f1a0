//! URDF planar joints: three coordinates `<joint>_x`, `<joint>_y`,
//! `<joint>_yaw` (slides in the plane normal to the axis, then the rotation
//! about it), checked against the closed-form pose and against central
//! differences of the kinematics; the centroidal quantities follow from the
//! 1-dof chain (Pinocchio is their oracle in `test_planar.py`).

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use rmp_core::algorithm::{center_of_mass, com_jacobian, forward_kinematics, frame_jacobian, frame_pose};
use rmp_core::spatial::log_se3;
use rmp_core::{BaseKind, Model, Se3, Workspace};

/// A mobile base moving on a planar joint (axis `axis`), with an arm on it.
fn robot(axis: &str) -> String {
    let inertial = |m: f64, z: f64| {
        format!(
            r#"<inertial><origin xyz="0.02 -0.01 {z}" rpy="0.1 0.2 0.3"/><mass value="{m}"/><inertia ixx="0.3" iyy="0.2" izz="0.25" ixy="0.01" ixz="-0.02" iyz="0.03"/></inertial>"#
        )
    };
    format!(
        r#"<robot name="cart">
  <link name="ground"/>
  <link name="cart">{}</link>
  <link name="arm">{}</link>
  <link name="hand"/>
  <joint name="floor" type="planar"><parent link="ground"/><child link="cart"/>
    <origin xyz="0.3 -0.1 0.05" rpy="0.2 -0.1 0.4"/><axis xyz="{axis}"/></joint>
  <joint name="shoulder" type="revolute"><parent link="cart"/><child link="arm"/>
    <origin xyz="0.1 0 0.3"/><axis xyz="0 1 0"/><limit lower="-2" upper="2"/></joint>
  <joint name="wrist" type="fixed"><parent link="arm"/><child link="hand"/><origin xyz="0 0 0.5"/></joint>
</robot>"#,
        inertial(10.0, 0.1),
        inertial(2.0, 0.25)
    )
}

fn load(axis: &str) -> Model {
    Model::from_urdf_str(&robot(axis), BaseKind::Fixed).unwrap()
}

#[test]
fn a_planar_joint_is_three_coordinates() {
    let m = load("0 0 1");
    assert_eq!(
        m.joint_names().collect::<Vec<_>>(),
        ["floor_x", "floor_y", "floor_yaw", "shoulder"]
    );
    let names: Vec<&str> = m.link_names().collect();
    assert_eq!(names, ["ground", "cart/floor_x", "cart/floor_y", "cart", "arm"]);
    assert_eq!(m.bodies()[1].inertia.mass + m.bodies()[2].inertia.mass, 0.0);
    assert!((m.total_mass() - 12.0).abs() < 1e-12);
    for j in 0..3 {
        assert_eq!(m.joint_range(j), (f64::NEG_INFINITY, f64::INFINITY));
    }
}

#[test]
fn the_pose_is_a_slide_in_the_plane_then_a_turn_about_the_axis() {
    for axis in [[0.0, 0.0, 1.0], [1.0, 2.0, -0.5], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]] {
        let text = format!("{} {} {}", axis[0], axis[1], axis[2]);
        let m = load(&text);
        let a = Vector3::from(axis).normalize();
        let (x, y, yaw) = (0.7, -0.4, 1.3);
        let mut ws = Workspace::new(&m);
        forward_kinematics(&m, &mut ws, &[x, y, yaw, 0.0], &Se3::identity()).unwrap();
        let cart = frame_pose(&m, &ws, m.frame_id("cart").unwrap());
        let h = Se3::from_xyz_rpy([0.3, -0.1, 0.05], [0.2, -0.1, 0.4]);
        // The plane's axes: u, w orthonormal, normal to a, right-handed (u x w = a).
        let local_x = h.rotation.transpose() * (cart.translation - h.translation);
        assert!(local_x.dot(&a).abs() < 1e-14, "the slide leaves the plane: {local_x}");
        assert!((local_x.norm() - (x * x + y * y).sqrt()).abs() < 1e-14);
        let turn = h.rotation.transpose() * cart.rotation;
        let want = Rotation3::from_axis_angle(&Unit::new_normalize(a), yaw);
        assert!((turn - want.matrix()).norm() < 1e-14, "axis {text}");
        // along u: the first slide alone; u x w = a
        forward_kinematics(&m, &mut ws, &[1.0, 0.0, 0.0, 0.0], &Se3::identity()).unwrap();
        let u = h.rotation.transpose() * (frame_pose(&m, &ws, m.frame_id("cart").unwrap()).translation - h.translation);
        forward_kinematics(&m, &mut ws, &[0.0, 1.0, 0.0, 0.0], &Se3::identity()).unwrap();
        let w = h.rotation.transpose() * (frame_pose(&m, &ws, m.frame_id("cart").unwrap()).translation - h.translation);
        assert!(
            (u.cross(&w) - a).norm() < 1e-14 && (u.norm() - 1.0).abs() < 1e-14,
            "axis {text}"
        );
        if axis == [0.0, 0.0, 1.0] {
            // the joint frame's own x and y (Pinocchio's JointModelPlanar)
            assert!((u - Vector3::x()).norm() < 1e-15 && (w - Vector3::y()).norm() < 1e-15);
            let closed = Matrix3::new(yaw.cos(), -yaw.sin(), 0.0, yaw.sin(), yaw.cos(), 0.0, 0.0, 0.0, 1.0);
            assert!((turn - closed).norm() < 1e-14);
        }
    }
}

#[test]
fn jacobians_match_central_differences() {
    let m = load("1 2 -0.5");
    let base = Se3::from_xyz_rpy([0.1, 0.2, 0.3], [0.3, -0.2, 0.1]);
    let q = [0.4, -0.3, 0.9, 0.6];
    let mut ws = Workspace::new(&m);
    let eps = 1e-6;
    for frame in ["cart", "hand"] {
        let f = m.frame_id(frame).unwrap();
        let jac = frame_jacobian(&m, &mut ws, &q, &base, f).unwrap().clone();
        forward_kinematics(&m, &mut ws, &q, &base).unwrap();
        let at = frame_pose(&m, &ws, f);
        for j in 0..4 {
            let mut pose = |d: f64| {
                let mut qd = q;
                qd[j] += d;
                forward_kinematics(&m, &mut ws, &qd, &base).unwrap();
                frame_pose(&m, &ws, f)
            };
            // body twist: log(T^-1 T(q + eps e_j)) / eps, centrally
            let (plus, minus) = (pose(eps), pose(-eps));
            let fd = (log_se3(&at.inverse_compose(&plus)) - log_se3(&at.inverse_compose(&minus))) / (2.0 * eps);
            let col = jac.column(6 + j);
            for k in 0..6 {
                assert!((col[k] - fd[k]).abs() < 1e-8, "{frame} column {j}: {col} vs {fd}");
            }
        }
    }
    let jc = com_jacobian(&m, &mut ws, &q, &base).unwrap().clone();
    for j in 0..4 {
        let mut com = |d: f64| {
            let mut qd = q;
            qd[j] += d;
            center_of_mass(&m, &mut ws, &qd, &base).unwrap()
        };
        let fd = (com(eps) - com(-eps)) / (2.0 * eps);
        assert!((jc.column(6 + j) - fd).norm() < 1e-8, "CoM column {j}");
    }
}
