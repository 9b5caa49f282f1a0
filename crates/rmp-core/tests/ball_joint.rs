//! Ball joints (MJCF `type="ball"`): a unit quaternion `(w, x, y, z)` in `q`,
//! the child-frame angular velocity in `qdot`. Every derivative is checked
//! against central differences on the sphere: the configuration moves as
//! `q (+) t qdot` (the quaternion turned by `exp(t w)` about the child frame),
//! never by differencing quaternion components. MuJoCo and Pinocchio are the
//! oracles of `test_ball_joint.py`.

mod common;
use common::*;
use nalgebra::{DVector, Matrix3, SVector, Vector3};
use rmp_core::algorithm::crb_inertia_jacobian::{crb_inertia_jacobian, crb_inertia_jacobian_with_contacts};
use rmp_core::algorithm::shaping::{InertiaShaper, ShapingOptions, ShapingTarget};
use rmp_core::algorithm::{
    bias_forces, center_of_mass, centroidal_momentum_matrix, centroidal_momentum_rate, com_jacobian, crb_inertia,
    forward_kinematics, frame_jacobian, frame_pose, inverse_dynamics, mass_matrix, spatial_momentum,
};
use rmp_core::spatial::{exp_se3, log_se3, Twist};
use rmp_core::{BaseKind, GeneralizedAcceleration, InertiaFrame, Model, RmpError, RobotState, Se3, Workspace};

const WALKER: &str = include_str!("data/ball_walker.xml");

fn walker() -> Model {
    Model::from_mjcf_str(WALKER, ".").unwrap()
}

/// The quaternion's rotation matrix, written out (not nalgebra's).
fn rotation_of(w: f64, x: f64, y: f64, z: f64) -> Matrix3<f64> {
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

fn pose_of(model: &Model, ws: &mut Workspace, q: &[f64], base: &Se3, frame: &str) -> Se3 {
    forward_kinematics(model, ws, q, base).unwrap();
    frame_pose(model, ws, model.frame_id(frame).unwrap())
}

#[test]
fn a_ball_joint_is_four_positions_and_three_velocities() {
    let m = walker();
    // 7 ball joints and 5 hinges / slides: MuJoCo's nq - 7 = 33, nv - 6 = 26.
    assert_eq!((m.nq(), m.nqdot(), m.nv()), (33, 26, 32));
    assert_eq!(m.ball_joints().len(), 7);
    let names: Vec<&str> = m.joint_names().collect();
    assert_eq!(&names[..5], ["waist_qw", "waist_qx", "waist_qy", "waist_qz", "neck_qw"]);
    let velocities: Vec<&str> = m.velocity_names().collect();
    assert_eq!(velocities.len(), 26);
    assert_eq!(&velocities[..4], ["waist_wx", "waist_wy", "waist_wz", "neck_wx"]);
    // The slide of left_arm follows its ball joint in q and in qdot.
    let reach = m.joint_id("left_reach").unwrap();
    assert_eq!((reach, m.velocity_index(reach)), (12, 9));
    assert_eq!(velocities[9], "left_reach");
    // The neutral pose: identity quaternions, zeros elsewhere.
    let q0 = m.neutral();
    for b in m.ball_joints() {
        assert_eq!(&q0[b.quaternion..b.quaternion + 4], [1.0, 0.0, 0.0, 0.0]);
    }
    assert_eq!(q0.iter().sum::<f64>(), 7.0);
    // Three bodies per ball joint, the two extra ones massless.
    let ankle = m.link_names().position(|n| n == "left_foot/left_ankle_wx").unwrap();
    assert_eq!(m.bodies()[ankle].inertia.mass + m.bodies()[ankle + 1].inertia.mass, 0.0);
    assert_eq!(m.link_names().nth(ankle + 2), Some("left_foot"));
    assert!(m.frame_id("site:left_foot").is_ok() && m.frame_id("left_foot").is_ok());
}

/// A ball joint turns its child about the joint anchor by the quaternion's
/// rotation, in closed form: `T_child = T_parent P A R A^-1` with `P` the
/// body's placement and `A` the anchor.
#[test]
fn the_child_turns_by_the_quaternion_about_the_anchor() {
    let m = walker();
    let mut ws = Workspace::new(&m);
    let mut rng = Rng(5);
    let (mut q, base) = (rng.q(&m), rng.base());
    let hip = m
        .ball_joints()
        .iter()
        .find(|b| b.name == "left_hip")
        .unwrap()
        .quaternion;
    let quaternion = [0.5, -0.3, 0.7, 0.2];
    let norm = quaternion.iter().map(|x| x * x).sum::<f64>().sqrt();
    for (k, x) in quaternion.iter().enumerate() {
        q[hip + k] = x / norm;
    }
    let pelvis = pose_of(&m, &mut ws, &q, &base, "pelvis");
    let thigh = pose_of(&m, &mut ws, &q, &base, "left_thigh");
    let r = rotation_of(q[hip], q[hip + 1], q[hip + 2], q[hip + 3]);
    let anchor = Vector3::new(0.0, 0.0, 0.02);
    let want = pelvis * Se3::from_translation(Vector3::new(0.0, 0.1, -0.1)) * Se3::new(r, anchor - r * anchor);
    assert!((thigh.to_matrix() - want.to_matrix()).norm() < 1e-14);
    // q and -q are the same rotation; a norm within 1e-6 of 1 is normalized.
    let mut flipped = q.clone();
    flipped[hip..hip + 4].iter_mut().for_each(|x| *x = -*x);
    let same = pose_of(&m, &mut ws, &flipped, &base, "left_foot");
    let mut stretched = q.clone();
    stretched[hip..hip + 4].iter_mut().for_each(|x| *x *= 1.0 + 9e-7);
    let also = pose_of(&m, &mut ws, &stretched, &base, "left_foot");
    let foot = pose_of(&m, &mut ws, &q, &base, "left_foot");
    assert!((same.to_matrix() - foot.to_matrix()).norm() < 1e-14);
    assert!((also.to_matrix() - foot.to_matrix()).norm() < 1e-14);
}

#[test]
fn a_non_unit_quaternion_and_wrong_lengths_are_refused_by_name() {
    let m = walker();
    let mut ws = Workspace::new(&m);
    let mut q = m.neutral();
    let neck = m.ball_joints()[1].quaternion;
    q[neck] = 0.5;
    match forward_kinematics(&m, &mut ws, &q, &Se3::identity()) {
        Err(RmpError::InvalidInput(msg)) => {
            assert!(msg.contains("ball joint 'neck'") && msg.contains("norm 0.5"), "{msg}")
        }
        other => panic!("{other:?}"),
    }
    q[neck] = 0.0;
    assert!(forward_kinematics(&m, &mut ws, &q, &Se3::identity()).is_err());
    let q = m.neutral();
    match forward_kinematics(&m, &mut ws, &q[..26], &Se3::identity()) {
        Err(RmpError::Shape(msg)) => assert!(
            msg.starts_with("q must have length 33, got 26") && msg.contains("nqdot = 26"),
            "{msg}"
        ),
        other => panic!("{other:?}"),
    }
    let zeros = vec![0.0; 33];
    let state = RobotState {
        q: &q,
        base: Se3::identity(),
        qdot: &zeros,
        v0: Twist::zeros(),
    };
    match spatial_momentum(&m, &mut ws, &state) {
        Err(RmpError::Shape(msg)) => assert!(
            msg.starts_with("qdot must have length 26, got 33") && msg.contains("nq = 33"),
            "{msg}"
        ),
        other => panic!("{other:?}"),
    }
}

#[test]
fn integrate_and_difference_are_inverse_on_the_sphere() {
    let m = walker();
    let mut rng = Rng(11);
    for _ in 0..5 {
        let q = rng.q(&m);
        let v: Vec<f64> = (0..m.nqdot()).map(|_| 2.0 * rng.symmetric()).collect();
        let mut moved = q.clone();
        m.integrate(&mut moved, &v, 0.7);
        for b in m.ball_joints() {
            let norm = moved[b.quaternion..b.quaternion + 4].iter().map(|x| x * x).sum::<f64>();
            assert!((norm - 1.0).abs() < 1e-15);
        }
        let mut back = vec![0.0; m.nqdot()];
        m.difference(&q, &moved, &mut back);
        for (a, b) in back.iter().zip(&v) {
            assert!((a - 0.7 * b).abs() < 1e-12, "{a} vs {}", 0.7 * b);
        }
    }
}

/// Random `(q, base)` and a direction `[v0; qdot]` of the walker.
fn states(seed: u64, count: usize) -> Vec<(Model, Vec<f64>, Se3, DVector<f64>)> {
    let mut rng = Rng(seed);
    let m = walker();
    (0..count)
        .map(|_| {
            let (q, base) = (rng.q(&m), rng.base());
            let dir = direction(&mut rng, &m);
            (m.clone(), q, base, dir)
        })
        .collect()
}

#[test]
fn frame_and_com_jacobians_match_differences_on_the_sphere() {
    let h = 1e-6;
    for (m, q, base, dir) in states(21, 3) {
        let mut ws = Workspace::new(&m);
        let (qp, bp) = moved_on(&m, &q, &base, &dir, h);
        let (qm, bm) = moved_on(&m, &q, &base, &dir, -h);
        for f in 0..m.frames().len() {
            let plus = pose_of_index(&m, &mut ws, &qp, &bp, f);
            let minus = pose_of_index(&m, &mut ws, &qm, &bm, f);
            let fd = log_se3(&minus.inverse_compose(&plus)) / (2.0 * h);
            let analytic = frame_jacobian(&m, &mut ws, &q, &base, f).unwrap() * &dir;
            let scale = 1.0 + analytic.norm();
            let err = (analytic - fd).norm();
            assert!(err < 1e-7 * scale, "{}: {err}", m.frames()[f].name);
        }
        let fd = (brute_com(&m, &qp, &bp) - brute_com(&m, &qm, &bm)) / (2.0 * h);
        let analytic = com_jacobian(&m, &mut ws, &q, &base).unwrap() * &dir;
        assert!((analytic - fd).norm() < 1e-8, "{}", (analytic - fd).norm());
    }
}

fn pose_of_index(m: &Model, ws: &mut Workspace, q: &[f64], base: &Se3, f: usize) -> Se3 {
    forward_kinematics(m, ws, q, base).unwrap();
    frame_pose(m, ws, f)
}

#[test]
fn momentum_and_the_cmm_match_differences_on_the_sphere() {
    for (m, q, base, dir) in states(33, 3) {
        let mut ws = Workspace::new(&m);
        let v0 = Twist::from_fn(|i, _| dir[i]);
        let qdot: Vec<f64> = dir.as_slice()[6..].to_vec();
        // World momentum about the origin, from finite-difference body twists.
        let fd_world = fd_momentum_about(&m, &q, &base, &dir, &Vector3::zeros());
        let state = RobotState {
            q: &q,
            base,
            qdot: &qdot,
            v0,
        };
        let base_frame = spatial_momentum(&m, &mut ws, &state).unwrap();
        let world = base.act_wrench(&base_frame);
        assert!(
            (world - fd_world).norm() < 1e-7 * (1.0 + world.norm()),
            "{}",
            (world - fd_world).norm()
        );
        // The CMM: momentum about the CoM, world axes.
        let com = center_of_mass(&m, &mut ws, &q, &base).unwrap();
        let fd_g = fd_momentum_about(&m, &q, &base, &dir, &com);
        let hg = centroidal_momentum_matrix(&m, &mut ws, &q, &base).unwrap() * &dir;
        let scale = 1.0 + hg.norm();
        let err = (hg - fd_g).norm();
        assert!(err < 1e-7 * scale, "{err}");
    }
}

fn strung(m: &Model, q: &[f64], base: &Se3, frame: InertiaFrame) -> SVector<f64, 9> {
    let mut ws = Workspace::new(m);
    let mut s = crb_inertia(m, &mut ws, q, base, frame).unwrap().strung_out();
    if frame == InertiaFrame::Centroidal {
        let world = crb_inertia(m, &mut ws, q, base, InertiaFrame::World).unwrap();
        s.fixed_rows_mut::<3>(6).copy_from(&world.first_moment);
    }
    s
}

#[test]
fn the_crb_inertia_jacobian_matches_exp_map_differences_in_every_frame() {
    let h = 1e-6;
    for (frame, (m, q, base, _)) in [InertiaFrame::World, InertiaFrame::Centroidal, InertiaFrame::Base]
        .into_iter()
        .zip(states(47, 3))
    {
        let mut ws = Workspace::new(&m);
        let jac = crb_inertia_jacobian(&m, &mut ws, &q, &base, frame)
            .unwrap()
            .clone_owned();
        for col in 0..m.nv() {
            let mut dir = DVector::zeros(m.nv());
            dir[col] = 1.0;
            let (qp, bp) = moved_on(&m, &q, &base, &dir, h);
            let (qm, bm) = moved_on(&m, &q, &base, &dir, -h);
            let fd = (strung(&m, &qp, &bp, frame) - strung(&m, &qm, &bm, frame)) / (2.0 * h);
            let err = (jac.column(col) - fd).norm();
            assert!(err < 1e-6 * (1.0 + fd.norm()), "{frame:?} column {col}: {err}");
        }
    }
}

/// With the left foot held, the reduced Jacobian is the rate of the inertia
/// along joint motions whose base follows to keep the foot still.
#[test]
fn the_crb_inertia_jacobian_with_a_contact_matches_differences() {
    let (m, q, base, dir) = states(59, 1).remove(0);
    let foot = m.frame_id("site:left_foot").unwrap();
    let mut ws = Workspace::new(&m);
    let qdot = DVector::from_column_slice(&dir.as_slice()[6..]);
    let reduced = crb_inertia_jacobian_with_contacts(&m, &mut ws, &q, &base, InertiaFrame::Centroidal, &[foot])
        .unwrap()
        .clone_owned();
    let held = |t: f64| {
        let mut qt = q.clone();
        m.integrate(&mut qt, qdot.as_slice(), t);
        let mut ws = Workspace::new(&m);
        forward_kinematics(&m, &mut ws, &q, &base).unwrap();
        let target = frame_pose(&m, &ws, foot);
        forward_kinematics(&m, &mut ws, &qt, &Se3::identity()).unwrap();
        let bt = target * frame_pose(&m, &ws, foot).inverse();
        strung(&m, &qt, &bt, InertiaFrame::Centroidal)
    };
    let h = 1e-6;
    let fd = (held(h) - held(-h)) / (2.0 * h);
    let analytic = reduced * qdot;
    let scale = 1.0 + fd.norm();
    let err = (analytic - fd).norm();
    assert!(err < 1e-6 * scale, "{err}");
}

/// The kinetic energy of every body, from finite-difference body twists.
fn kinetic_energy(m: &Model, q: &[f64], base: &Se3, dir: &DVector<f64>) -> f64 {
    let twists = fd_body_twists(m, q, base, dir);
    m.bodies()
        .iter()
        .zip(&twists)
        .map(|(b, v)| 0.5 * v.dot(&b.inertia.momentum(v)))
        .sum()
}

#[test]
fn the_mass_matrix_gives_the_kinetic_energy() {
    for (m, q, base, dir) in states(71, 3) {
        let mut ws = Workspace::new(&m);
        let mm = mass_matrix(&m, &mut ws, &q, &base).unwrap().clone_owned();
        let t = 0.5 * dir.dot(&(&mm * &dir));
        let fd = kinetic_energy(&m, &q, &base, &dir);
        assert!((t - fd).abs() < 1e-7 * (1.0 + t), "{t} vs {fd}");
        assert!((&mm - mm.transpose()).norm() < 1e-12 * mm.norm());
    }
}

/// Power balance: `nu . tau = d/dt (T + V)` along the path `T0 exp(t v0 +
/// t^2/2 a0)`, `q (+) (t qdot + t^2/2 qddot)`, whose velocity at 0 is `nu`
/// and acceleration `dnu/dt` (the exp maps' second-order terms vanish
/// there); `tau` from the inverse dynamics, `T` from body twists
/// differenced along the path, `V` from the CoM height.
#[test]
fn inverse_dynamics_balances_the_power_along_a_path() {
    let g = Vector3::new(0.0, 0.0, -9.81);
    let mut rng = Rng(83);
    for (m, q, base, nu) in states(83, 3) {
        let acc = direction(&mut rng, &m);
        let at = |t: f64| {
            let path = &nu * t + &acc * (0.5 * t * t);
            let mut qt = q.clone();
            m.integrate(&mut qt, &path.as_slice()[6..], 1.0);
            (qt, base * exp_se3(&Twist::from_fn(|i, _| path[i])))
        };
        let energy = |t: f64| {
            let eps = 1e-5;
            let ((qp, bp), (qm, bm), (qt, bt)) = (at(t + eps), at(t - eps), at(t));
            let (plus, minus) = (body_poses(&m, &qp, &bp), body_poses(&m, &qm, &bm));
            let kinetic: f64 = m
                .bodies()
                .iter()
                .zip(plus.iter().zip(&minus))
                .map(|(b, (p, n))| {
                    let v = log_se3(&n.inverse_compose(p)) / (2.0 * eps);
                    0.5 * v.dot(&b.inertia.momentum(&v))
                })
                .sum();
            let mut ws = Workspace::new(&m);
            let com = center_of_mass(&m, &mut ws, &qt, &bt).unwrap();
            kinetic - m.total_mass() * g.dot(&com)
        };
        let h = 1e-4;
        let power_fd = (energy(h) - energy(-h)) / (2.0 * h);
        let mut ws = Workspace::new(&m);
        let state = RobotState {
            q: &q,
            base,
            qdot: &nu.as_slice()[6..],
            v0: Twist::from_fn(|i, _| nu[i]),
        };
        let acceleration = GeneralizedAcceleration {
            qddot: &acc.as_slice()[6..],
            a0: Twist::from_fn(|i, _| acc[i]),
        };
        let tau = inverse_dynamics(&m, &mut ws, &state, &acceleration, &g)
            .unwrap()
            .clone_owned();
        let power = nu.dot(&tau);
        assert!(
            (power - power_fd).abs() < 1e-6 * (1.0 + power.abs()),
            "{power} vs {power_fd}"
        );
        // The bias forces are the inverse dynamics at zero acceleration.
        let h_bias = bias_forces(&m, &mut ws, &state, &g).unwrap().clone_owned();
        let mm = mass_matrix(&m, &mut ws, &q, &base).unwrap().clone_owned();
        assert!((&mm * &acc + h_bias - &tau).norm() < 1e-9 * (1.0 + tau.norm()));
    }
}

/// Inertia shaping moves ball joints on the sphere: the quaternions stay unit
/// and the CoM reaches its target.
#[test]
fn shaping_turns_ball_joints_and_keeps_their_quaternions_unit() {
    let m = walker().with_base_kind(BaseKind::Fixed);
    let q0 = m.neutral();
    let mut ws = Workspace::new(&m);
    let com0 = center_of_mass(&m, &mut ws, &q0, &Se3::identity()).unwrap();
    let target = ShapingTarget {
        inertia: None,
        com: Some(com0 + Vector3::new(0.04, -0.03, -0.02)),
        frame: InertiaFrame::World,
        weights: None,
    };
    let mut shaper = InertiaShaper::new(&m, &target, ShapingOptions::default()).unwrap();
    let result = shaper.solve(&m, &q0, &Se3::identity()).unwrap();
    assert!(result.converged(), "{:?}", result.termination);
    for b in m.ball_joints() {
        let norm = result.q[b.quaternion..b.quaternion + 4]
            .iter()
            .map(|x| x * x)
            .sum::<f64>();
        assert!((norm - 1.0).abs() < 1e-12);
    }
    let com = center_of_mass(&m, &mut ws, &result.q, &Se3::identity()).unwrap();
    assert!((com - com0 - Vector3::new(0.04, -0.03, -0.02)).norm() < 1e-4);
}

/// The centroidal momentum rate against differences of `h_G` along the path
/// `T0 exp(t v0 + t^2/2 a0)`, `q (+) (t qdot + t^2/2 qddot)` (velocity `nu`,
/// acceleration `dnu/dt` at 0), `h_G(t)` summed from body twists differenced
/// along the path.
#[test]
fn the_centroidal_momentum_rate_matches_differences_along_a_path() {
    let mut rng = Rng(97);
    for (m, q, base, nu) in states(97, 3) {
        let acc = direction(&mut rng, &m);
        let at = |t: f64| {
            let path = &nu * t + &acc * (0.5 * t * t);
            let mut qt = q.clone();
            m.integrate(&mut qt, &path.as_slice()[6..], 1.0);
            (qt, base * exp_se3(&Twist::from_fn(|i, _| path[i])))
        };
        let momentum = |t: f64| {
            let eps = 1e-5;
            let ((qp, bp), (qm, bm), (qt, bt)) = (at(t + eps), at(t - eps), at(t));
            let (plus, minus, now) = (
                body_poses(&m, &qp, &bp),
                body_poses(&m, &qm, &bm),
                body_poses(&m, &qt, &bt),
            );
            let mut ws = Workspace::new(&m);
            let com = center_of_mass(&m, &mut ws, &qt, &bt).unwrap();
            let mut h = Twist::zeros();
            for (i, b) in m.bodies().iter().enumerate() {
                let v = log_se3(&minus[i].inverse_compose(&plus[i])) / (2.0 * eps);
                let w = now[i].act_wrench(&b.inertia.momentum(&v));
                let l = Vector3::new(w[3], w[4], w[5]);
                let k = Vector3::new(w[0], w[1], w[2]) - com.cross(&l);
                h += Twist::new(k.x, k.y, k.z, l.x, l.y, l.z);
            }
            h
        };
        let h = 1e-4;
        let fd = (momentum(h) - momentum(-h)) / (2.0 * h);
        let state = RobotState {
            q: &q,
            base,
            qdot: &nu.as_slice()[6..],
            v0: Twist::from_fn(|i, _| nu[i]),
        };
        let acceleration = GeneralizedAcceleration {
            qddot: &acc.as_slice()[6..],
            a0: Twist::from_fn(|i, _| acc[i]),
        };
        let mut ws = Workspace::new(&m);
        let rate = centroidal_momentum_rate(&m, &mut ws, &state, &acceleration).unwrap();
        let scale = 1.0 + rate.norm();
        let err = (rate - fd).norm();
        assert!(err < 1e-6 * scale, "{err}: {rate} vs {fd}");
    }
}
