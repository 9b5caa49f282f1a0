//! Centroidal momentum `h_G` and its analytic rate `dh_G/dt` against
//! independent computations: the centroidal momentum matrix, link momenta from
//! finite-difference twists, central differences along a trajectory, the CoM's
//! second difference (Newton), and rigid-body mechanics (Euler's equations).

mod common;
use common::*;
use nalgebra::{DVector, Matrix3, Vector3, Vector6};
use rmp_core::algorithm::{
    center_of_mass, centroidal_momentum, centroidal_momentum_matrix, centroidal_momentum_rate, crb_inertia,
};
use rmp_core::spatial::{exp_se3, log_se3, stack};
use rmp_core::{BaseKind, GeneralizedAcceleration, InertiaFrame, Model, RmpError, RobotState, Se3, Twist, Workspace};

/// A state `(q, T0, qdot, v0)` with its accelerations `(qddot, a0)`.
struct State {
    q: Vec<f64>,
    base: Se3,
    qdot: Vec<f64>,
    v0: Twist,
    qddot: Vec<f64>,
    a0: Twist,
}

impl State {
    fn robot(&self) -> RobotState<'_> {
        RobotState {
            q: &self.q,
            base: self.base,
            qdot: &self.qdot,
            v0: self.v0,
        }
    }

    fn acceleration(&self) -> GeneralizedAcceleration<'_> {
        GeneralizedAcceleration {
            qddot: &self.qddot,
            a0: self.a0,
        }
    }
}

fn random_state(rng: &mut Rng, model: &Model, speed: f64, accel: f64) -> State {
    State {
        q: rng.q(model),
        base: rng.base(),
        qdot: (0..model.nq()).map(|_| speed * rng.symmetric()).collect(),
        v0: rng.twist(speed),
        qddot: (0..model.nq()).map(|_| accel * rng.symmetric()).collect(),
        a0: rng.twist(accel),
    }
}

/// The trajectory through `s` at `t = 0`: `T0(t) = T0 exp(t v0 + t^2/2 a0)`,
/// `q(t) = q + t qdot + t^2/2 qddot`, `qdot(t) = qdot + t qddot`. Its base body
/// twist is `v0 + t a0 + O(t^2)`, with an `O(t^2)` term even in `t`, which
/// cancels in central differences (checked in `the_test_trajectory_has_body_twist_v0_and_rate_a0`).
fn along(s: &State, t: f64) -> (Vec<f64>, Se3, Vec<f64>, Twist) {
    let q =
        s.q.iter()
            .zip(&s.qdot)
            .zip(&s.qddot)
            .map(|((q, v), a)| q + t * v + 0.5 * t * t * a)
            .collect();
    let qdot = s.qdot.iter().zip(&s.qddot).map(|(v, a)| v + t * a).collect();
    let base = s.base * exp_se3(&(s.v0 * t + s.a0 * (0.5 * t * t)));
    (q, base, qdot, s.v0 + s.a0 * t)
}

fn body_twist_fd(s: &State, t: f64) -> Twist {
    let eps = 1e-6;
    let (_, plus, _, _) = along(s, t + eps);
    let (_, minus, _, _) = along(s, t - eps);
    log_se3(&minus.inverse_compose(&plus)) / (2.0 * eps)
}

fn rel(a: &Vector6<f64>, b: &Vector6<f64>) -> f64 {
    (a - b).norm() / b.norm().max(1.0)
}

#[test]
fn the_test_trajectory_has_body_twist_v0_and_rate_a0() {
    let model = Model::humanoid();
    let mut rng = Rng(40);
    let s = random_state(&mut rng, &model, 1.0, 2.0);
    let v_at_0 = body_twist_fd(&s, 0.0);
    assert!((v_at_0 - s.v0).norm() < 1e-8, "{v_at_0} vs {}", s.v0);
    let tau = 1e-3;
    let rate = (body_twist_fd(&s, tau) - body_twist_fd(&s, -tau)) / (2.0 * tau);
    assert!((rate - s.a0).norm() < 1e-5, "{rate} vs {}", s.a0);
}

#[test]
fn momentum_equals_the_momentum_matrix_times_the_velocity() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(41);
    let mut worst: f64 = 0.0;
    for _ in 0..10 {
        let s = random_state(&mut rng, &model, 1.5, 0.0);
        let h = centroidal_momentum(&model, &mut ws, &s.robot()).unwrap();
        let velocity = DVector::from_iterator(model.nv(), s.v0.iter().chain(&s.qdot).copied());
        let ag = centroidal_momentum_matrix(&model, &mut ws, &s.q, &s.base).unwrap();
        let expected: Vector6<f64> = (ag * velocity).fixed_rows::<6>(0).into_owned();
        worst = worst.max(rel(&h, &expected));
    }
    println!("h_G vs A_G [v0; qdot]: worst relative error {worst:.2e}");
    assert!(worst < 1e-12);
}

#[test]
fn momentum_equals_the_sum_of_link_momenta_from_fd_twists() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(42);
    let mut worst: f64 = 0.0;
    for _ in 0..5 {
        let s = random_state(&mut rng, &model, 1.5, 0.0);
        let dir = DVector::from_iterator(model.nv(), s.v0.iter().chain(&s.qdot).copied());
        let c = center_of_mass(&model, &mut ws, &s.q, &s.base).unwrap();
        let expected = fd_momentum_about(&model, &s.q, &s.base, &dir, &c);
        let h = centroidal_momentum(&model, &mut ws, &s.robot()).unwrap();
        worst = worst.max(rel(&h, &expected));
    }
    println!("h_G vs FD link momenta: worst relative error {worst:.2e}");
    assert!(worst < 1e-7);
}

/// `dh_G/dt` by central differences of `h_G` along [`along`], step `tau`.
fn fd_rate(model: &Model, ws: &mut Workspace, s: &State, tau: f64) -> Vector6<f64> {
    let (qp, bp, qdp, vp) = along(s, tau);
    let (qm, bm, qdm, vm) = along(s, -tau);
    let hp = centroidal_momentum(
        model,
        ws,
        &RobotState {
            q: &qp,
            base: bp,
            qdot: &qdp,
            v0: vp,
        },
    )
    .unwrap();
    let hm = centroidal_momentum(
        model,
        ws,
        &RobotState {
            q: &qm,
            base: bm,
            qdot: &qdm,
            v0: vm,
        },
    )
    .unwrap();
    (hp - hm) / (2.0 * tau)
}

fn check_rate_against_fd(model: &Model, seed: u64, samples: usize) -> f64 {
    let mut ws = Workspace::new(model);
    let mut rng = Rng(seed);
    let mut worst: f64 = 0.0;
    for _ in 0..samples {
        let s = random_state(&mut rng, model, 1.5, 2.0);
        let rate = centroidal_momentum_rate(model, &mut ws, &s.robot(), &s.acceleration()).unwrap();
        // A fixed base stays at T0 whatever v0 and a0 say (they are ignored).
        let s = if model.is_floating() {
            s
        } else {
            State {
                v0: Twist::zeros(),
                a0: Twist::zeros(),
                ..s
            }
        };
        // Richardson extrapolation of two central differences: O(tau^4).
        let (f1, f2) = (fd_rate(model, &mut ws, &s, 2e-3), fd_rate(model, &mut ws, &s, 1e-3));
        let expected = (4.0 * f2 - f1) / 3.0;
        worst = worst.max(rel(&rate, &expected));
    }
    worst
}

#[test]
fn rate_matches_central_differences_of_the_momentum_floating_base() {
    let worst = check_rate_against_fd(&Model::humanoid(), 43, 10);
    println!("dh_G/dt vs FD (floating): worst relative error {worst:.2e}");
    assert!(worst < 1e-6);
}

#[test]
fn rate_matches_central_differences_of_the_momentum_fixed_base() {
    let model = Model::from_urdf_str(rmp_core::model::HUMANOID_URDF, BaseKind::Fixed).unwrap();
    let worst = check_rate_against_fd(&model, 44, 5);
    println!("dh_G/dt vs FD (fixed): worst relative error {worst:.2e}");
    assert!(worst < 1e-6);
}

/// Two links on revolute joints, the second a mimic of the first (ratio -2, offset 0.3).
const MIMIC_URDF: &str = r#"<robot name="mimic">
  <link name="base"><inertial><mass value="2"/><origin xyz="0 0 0.1"/><inertia ixx="0.1" iyy="0.2" izz="0.15" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="a"><inertial><mass value="1"/><origin xyz="0.2 0 0"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><mass value="0.5"/><origin xyz="0 0.1 0.05"/><inertia ixx="0.01" iyy="0.01" izz="0.005" ixy="0.001" ixz="0" iyz="0"/></inertial></link>
  <link name="c"><inertial><mass value="0.7"/><origin xyz="0 0 -0.2"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0.1 0 0.2" rpy="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.4 0 0" rpy="0 0.2 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/><mimic joint="ja" multiplier="-2" offset="0.3"/></joint>
  <joint name="jc" type="prismatic"><parent link="base"/><child link="c"/><origin xyz="0 0.1 0"/><axis xyz="0 0.6 0.8"/><limit lower="-0.2" upper="0.2" effort="1" velocity="1"/></joint>
</robot>"#;

#[test]
fn rate_matches_central_differences_with_mimic_and_prismatic_joints() {
    let model = Model::from_urdf_str(MIMIC_URDF, BaseKind::Floating).unwrap();
    assert_eq!(model.nq(), 2);
    let worst = check_rate_against_fd(&model, 45, 10);
    println!("dh_G/dt vs FD (mimic + prismatic): worst relative error {worst:.2e}");
    assert!(worst < 1e-6);
    // And the momentum itself against FD link momenta.
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(46);
    let s = random_state(&mut rng, &model, 1.5, 0.0);
    let dir = DVector::from_iterator(model.nv(), s.v0.iter().chain(&s.qdot).copied());
    let c = center_of_mass(&model, &mut ws, &s.q, &s.base).unwrap();
    let h = centroidal_momentum(&model, &mut ws, &s.robot()).unwrap();
    assert!(rel(&h, &fd_momentum_about(&model, &s.q, &s.base, &dir, &c)) < 1e-7);
}

#[test]
fn linear_momentum_rate_is_mass_times_the_com_acceleration() {
    // Newton, with r_G'' from the CoM's second central difference (no momentum code).
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(47);
    let mut worst: f64 = 0.0;
    for _ in 0..5 {
        let s = random_state(&mut rng, &model, 1.5, 2.0);
        let tau = 1e-3;
        let mut com = |t: f64| {
            let (q, base, _, _) = along(&s, t);
            center_of_mass(&model, &mut ws, &q, &base).unwrap()
        };
        let accel = (com(tau) - 2.0 * com(0.0) + com(-tau)) / (tau * tau);
        let rate = centroidal_momentum_rate(&model, &mut ws, &s.robot(), &s.acceleration()).unwrap();
        let dl = Vector3::new(rate[3], rate[4], rate[5]);
        let expected = accel * model.total_mass();
        worst = worst.max((dl - expected).norm() / expected.norm().max(1.0));
    }
    println!("dl/dt vs M r_G'' (FD): worst relative error {worst:.2e}");
    assert!(worst < 1e-5);
}

#[test]
fn a_rigid_robot_spinning_about_its_com_obeys_euler_equations() {
    // Joints frozen: the robot is one rigid body with inertia I_G about the CoM.
    // Rotating about the (fixed) CoM c with omega, d omega/dt = w_dot:
    // world twist V = [omega; c x omega], dV/dt = [w_dot; c x w_dot],
    // k_G = I_G omega, dk_G/dt = I_G w_dot + omega x I_G omega, l = dl/dt = 0.
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(48);
    let zeros = vec![0.0; model.nq()];
    for _ in 0..5 {
        let (q, base) = (rng.q(&model), rng.base());
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
            .unwrap()
            .rotational;
        let c = center_of_mass(&model, &mut ws, &q, &base).unwrap();
        let omega = Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * 3.0;
        let w_dot = Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * 5.0;
        let v0 = base.inverse_act_twist(&stack(&omega, &c.cross(&omega)));
        let a0 = base.inverse_act_twist(&stack(&w_dot, &c.cross(&w_dot)));
        let rigid = RobotState {
            q: &q,
            base,
            qdot: &zeros,
            v0,
        };
        let h = centroidal_momentum(&model, &mut ws, &rigid).unwrap();
        let expected_h = stack(&(ig * omega), &Vector3::zeros());
        assert!(rel(&h, &expected_h) < 1e-12, "{h} vs {expected_h}");
        let spin_up = GeneralizedAcceleration { qddot: &zeros, a0 };
        let rate = centroidal_momentum_rate(&model, &mut ws, &rigid, &spin_up).unwrap();
        let expected = stack(&(ig * w_dot + omega.cross(&(ig * omega))), &Vector3::zeros());
        assert!(rel(&rate, &expected) < 1e-12, "{rate} vs {expected}");
    }
}

#[test]
fn torque_free_tumbling_keeps_the_angular_momentum() {
    // Joints frozen, no external torque: I_G w_dot = -omega x I_G omega gives dk_G = 0,
    // and a CoM accelerating at a: dl/dt = M a. World twist about the origin:
    // V = [omega; c' + c x omega], dV/dt = [w_dot; a + c' x omega + c x w_dot].
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(49);
    let zeros = vec![0.0; model.nq()];
    let (q, base) = (rng.q(&model), rng.base());
    let ig: Matrix3<f64> = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
        .unwrap()
        .rotational;
    let c = center_of_mass(&model, &mut ws, &q, &base).unwrap();
    let omega = Vector3::new(1.0, -2.0, 0.5);
    let w_dot = -ig.try_inverse().unwrap() * omega.cross(&(ig * omega));
    let (c_dot, a) = (Vector3::new(0.3, -0.1, 0.8), Vector3::new(0.0, 0.0, -9.81));
    let v0 = base.inverse_act_twist(&stack(&omega, &(c_dot + c.cross(&omega))));
    let a0 = base.inverse_act_twist(&stack(&w_dot, &(a + c_dot.cross(&omega) + c.cross(&w_dot))));
    let rate = centroidal_momentum_rate(
        &model,
        &mut ws,
        &RobotState {
            q: &q,
            base,
            qdot: &zeros,
            v0,
        },
        &GeneralizedAcceleration { qddot: &zeros, a0 },
    )
    .unwrap();
    let expected = stack(&Vector3::zeros(), &(a * model.total_mass()));
    assert!((rate - expected).norm() < 1e-10 * expected.norm(), "{rate}");
}

#[test]
fn bad_inputs_are_errors() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let n = model.nq();
    let (z, base, v) = (vec![0.0; n], Se3::identity(), Twist::zeros());
    let mut nan = z.clone();
    nan[5] = f64::NAN;
    let short = vec![0.0; n - 1];
    assert!(matches!(
        centroidal_momentum(
            &model,
            &mut ws,
            &RobotState {
                q: &nan,
                base,
                qdot: &z,
                v0: v
            }
        ),
        Err(RmpError::InvalidInput(_))
    ));
    assert!(matches!(
        centroidal_momentum(
            &model,
            &mut ws,
            &RobotState {
                q: &short,
                base,
                qdot: &z,
                v0: v
            }
        ),
        Err(RmpError::Shape(_))
    ));
    assert!(matches!(
        centroidal_momentum(
            &model,
            &mut ws,
            &RobotState {
                q: &z,
                base,
                qdot: &nan,
                v0: v
            }
        ),
        Err(RmpError::InvalidInput(_))
    ));
    assert!(matches!(
        centroidal_momentum(
            &model,
            &mut ws,
            &RobotState {
                q: &z,
                base,
                qdot: &short,
                v0: v
            }
        ),
        Err(RmpError::Shape(_))
    ));
    let bad_v = Twist::new(0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0);
    assert!(matches!(
        centroidal_momentum(
            &model,
            &mut ws,
            &RobotState {
                q: &z,
                base,
                qdot: &z,
                v0: bad_v
            }
        ),
        Err(RmpError::InvalidInput(_))
    ));
    let bad_base = Se3::from_translation(Vector3::new(f64::INFINITY, 0.0, 0.0));
    assert!(matches!(
        centroidal_momentum(
            &model,
            &mut ws,
            &RobotState {
                q: &z,
                base: bad_base,
                qdot: &z,
                v0: v
            }
        ),
        Err(RmpError::InvalidInput(_))
    ));
    let rest = RobotState {
        q: &z,
        base,
        qdot: &z,
        v0: v,
    };
    let rate = |ws: &mut Workspace, qddot: &[f64], a0: &Twist| {
        centroidal_momentum_rate(&model, ws, &rest, &GeneralizedAcceleration { qddot, a0: *a0 })
    };
    assert!(matches!(rate(&mut ws, &nan, &v), Err(RmpError::InvalidInput(_))));
    assert!(matches!(rate(&mut ws, &short, &v), Err(RmpError::Shape(_))));
    assert!(matches!(rate(&mut ws, &z, &bad_v), Err(RmpError::InvalidInput(_))));
    // A workspace of another model.
    let other = Model::from_urdf_str(MIMIC_URDF, BaseKind::Floating).unwrap();
    let mut other_ws = Workspace::new(&other);
    assert!(matches!(
        centroidal_momentum(&model, &mut other_ws, &rest),
        Err(RmpError::Shape(_))
    ));
}
