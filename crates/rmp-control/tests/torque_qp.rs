//! The torque-level QP on the shipped humanoid, both feet down, seeded random
//! states: every property is recomputed with rmp-core's dynamics (RNEA, body
//! Jacobians, the frame acceleration bias), not with the QP's own matrices.

mod common;

use common::Rng;
use nalgebra::{DVector, Vector3};
use rmp_control::{
    ContactShape, FrameAccelerationTask, TorqueContact, TorqueQp, TorqueQpError, TorqueQpParams, TorqueState,
    TorqueTargets,
};
use rmp_core::algorithm::{frame_acceleration_from_dynamics, frame_jacobian, inverse_dynamics};
use rmp_core::spatial::exp_se3;
use rmp_core::{GeneralizedAcceleration, Model, RmpError, RobotState, Se3, Twist, Workspace};

const HALF_LENGTH: f64 = 0.1;
const HALF_WIDTH: f64 = 0.05;
const FRICTION: f64 = 0.7;
const MIN_FORCE: f64 = 5.0;

fn feet(model: &Model) -> Vec<TorqueContact> {
    ["left_sole", "right_sole"]
        .iter()
        .map(|name| TorqueContact {
            frame: model.frame_id(name).unwrap(),
            shape: ContactShape::Rectangle {
                half_length: HALF_LENGTH,
                half_width: HALF_WIDTH,
            },
            friction: FRICTION,
            min_normal_force: MIN_FORCE,
        })
        .collect()
}

/// A seeded state near the zero pose: joints within a few tenths of a
/// radian, slow rates, a tilted base.
struct State {
    q: Vec<f64>,
    qdot: Vec<f64>,
    base: Se3,
    v0: Twist,
}

fn random_state(model: &Model, seed: u64) -> State {
    let mut rng = Rng(seed);
    let n = model.nq();
    let q = (0..n)
        .map(|j| {
            let (lo, hi) = model.joint_range(j);
            (0.2 * rng.symmetric()).clamp(lo, hi)
        })
        .collect();
    let qdot = (0..n).map(|_| 0.3 * rng.symmetric()).collect();
    State {
        q,
        qdot,
        base: exp_se3(&rng.twist(0.1)),
        v0: rng.twist(0.1),
    }
}

/// `s` as rmp-core's algorithms take it.
fn robot_state(s: &State) -> RobotState<'_> {
    RobotState {
        q: &s.q,
        base: s.base,
        qdot: &s.qdot,
        v0: s.v0,
    }
}

fn solve_state(qp: &mut TorqueQp, s: &State, com: Vector3<f64>) -> Result<rmp_control::TorqueSolution, TorqueQpError> {
    let state = TorqueState {
        q: &s.q,
        base: &s.base,
        qdot: &s.qdot,
        v0: &s.v0,
    };
    let nominal = vec![0.0; s.q.len()];
    let targets = TorqueTargets {
        com_acceleration: com,
        angular_momentum_rate: Vector3::zeros(),
        nominal_q: &nominal,
        frames: &[],
    };
    qp.solve(&state, &targets).cloned()
}

/// `|ID(q, nu, nu_dot) - ([0; tau] + sum J_c^T w)|` by rmp-core's inverse
/// dynamics and body Jacobians, and `|ID|`.
fn newton_euler_residual(
    model: &Model,
    s: &State,
    contacts: &[TorqueContact],
    sol: &rmp_control::TorqueSolution,
) -> (f64, f64) {
    let mut ws = Workspace::new(model);
    let g = Vector3::new(0.0, 0.0, -9.81);
    let acceleration = GeneralizedAcceleration {
        qddot: &sol.nu_dot.as_slice()[6..],
        a0: Twist::from_column_slice(&sol.nu_dot.as_slice()[..6]),
    };
    let id = inverse_dynamics(model, &mut ws, &robot_state(s), &acceleration, &g)
        .unwrap()
        .clone();
    let mut applied = DVector::zeros(6 + model.nq());
    applied.rows_mut(6, model.nq()).copy_from(&sol.tau);
    for (c, w) in contacts.iter().zip(&sol.wrenches) {
        applied += frame_jacobian(model, &mut ws, &s.q, &s.base, c.frame)
            .unwrap()
            .transpose()
            * w;
    }
    ((&id - &applied).norm(), id.norm())
}

#[test]
fn the_solution_satisfies_newton_euler_contacts_cones_and_limits() {
    let model = Model::humanoid();
    let contacts = feet(&model);
    // Undamped contacts: held soles do not accelerate (the damped case below).
    let params = TorqueQpParams {
        contact_damping: 0.0,
        ..TorqueQpParams::default()
    };
    let mut qp = TorqueQp::new(&model, &contacts, params).unwrap();
    let mut ws = Workspace::new(&model);
    let g = Vector3::new(0.0, 0.0, -9.81);
    for seed in 1..=8 {
        let s = random_state(&model, seed);
        let sol = solve_state(&mut qp, &s, Vector3::new(0.2, -0.1, 0.0)).unwrap();
        // Newton-Euler: ID(q, nu, nu_dot) = [0; tau] + sum J_c^T f.
        let (residual, scale) = newton_euler_residual(&model, &s, &contacts, &sol);
        assert!(
            residual < 1e-9 * (1.0 + scale),
            "seed {seed}: Newton-Euler residual {residual:e}"
        );
        let acceleration = GeneralizedAcceleration {
            qddot: &sol.nu_dot.as_slice()[6..],
            a0: Twist::from_column_slice(&sol.nu_dot.as_slice()[..6]),
        };
        // Contacts held: the soles' body accelerations are zero.
        inverse_dynamics(&model, &mut ws, &robot_state(&s), &acceleration, &g).unwrap();
        for c in &contacts {
            let acc = frame_acceleration_from_dynamics(&model, &ws, c.frame, &g).unwrap();
            assert!(acc.norm() < 1e-9, "seed {seed}: contact acceleration {acc}");
        }
        // Cones: fz >= min, friction (pyramid of mu / sqrt 2 per axis), CoP in
        // the sole, |tz| <= mu (X + Y) fz.
        let tol = 1e-8;
        let mu = FRICTION / std::f64::consts::SQRT_2;
        for (k, w) in sol.wrenches.iter().enumerate() {
            let fz = w[5];
            assert!(fz >= MIN_FORCE - tol, "seed {seed} foot {k}: fz {fz}");
            assert!(
                w[3].abs() <= mu * fz + tol && w[4].abs() <= mu * fz + tol,
                "seed {seed} foot {k}: friction {w}"
            );
            let cop = sol.cop[k].unwrap();
            assert!((cop.x - (-w[1] / fz)).abs() < 1e-12 && (cop.y - w[0] / fz).abs() < 1e-12);
            assert!(
                cop.x.abs() <= HALF_LENGTH + tol && cop.y.abs() <= HALF_WIDTH + tol,
                "seed {seed}: CoP {cop}"
            );
            assert!(
                w[2].abs() <= mu * (HALF_LENGTH + HALF_WIDTH) * fz + tol,
                "seed {seed}: yaw torque {}",
                w[2]
            );
        }
        // Effort limits (from the URDF).
        for (j, joint) in model.joints().iter().enumerate() {
            assert!(joint.effort.is_finite());
            assert!(
                sol.tau[j].abs() <= joint.effort * (1.0 + 1e-9),
                "seed {seed}: {} tau {}",
                joint.name,
                sol.tau[j]
            );
        }
    }
}

/// With `contact_damping` `K_c`, a held sole's body acceleration (rmp-core's
/// inverse dynamics at the QP's `nu_dot`) is `-K_c` times its body velocity
/// (its body Jacobian times `nu`), at random states where the soles move;
/// Newton-Euler still holds.
#[test]
fn damped_contacts_decelerate_at_their_rate() {
    let model = Model::humanoid();
    let contacts = feet(&model);
    let damping = 20.0;
    let params = TorqueQpParams {
        contact_damping: damping,
        ..TorqueQpParams::default()
    };
    let mut qp = TorqueQp::new(&model, &contacts, params).unwrap();
    let mut ws = Workspace::new(&model);
    let g = Vector3::new(0.0, 0.0, -9.81);
    for seed in 1..=6 {
        let s = random_state(&model, seed);
        let sol = solve_state(&mut qp, &s, Vector3::zeros()).unwrap();
        let (residual, scale) = newton_euler_residual(&model, &s, &contacts, &sol);
        assert!(
            residual < 1e-9 * (1.0 + scale),
            "seed {seed}: Newton-Euler {residual:e}"
        );
        let acceleration = GeneralizedAcceleration {
            qddot: &sol.nu_dot.as_slice()[6..],
            a0: Twist::from_column_slice(&sol.nu_dot.as_slice()[..6]),
        };
        let nu = DVector::from_iterator(6 + s.qdot.len(), s.v0.iter().chain(&s.qdot).copied());
        for c in &contacts {
            let velocity = frame_jacobian(&model, &mut ws, &s.q, &s.base, c.frame).unwrap() * &nu;
            assert!(velocity.norm() > 0.05, "seed {seed}: the sole hardly moves");
            inverse_dynamics(&model, &mut ws, &robot_state(&s), &acceleration, &g).unwrap();
            let acc = frame_acceleration_from_dynamics(&model, &ws, c.frame, &g).unwrap();
            let expected = -damping * velocity;
            assert!(
                (acc - expected).norm() < 1e-9 * (1.0 + expected.norm()),
                "seed {seed}: contact acceleration {acc} against {expected}"
            );
        }
    }
}

#[test]
fn the_com_task_is_met_when_it_is_feasible() {
    // A small CoM acceleration, the only task (no posture, no k_G): the net
    // contact force gives the CoM acceleration M (c_dd - g) = sum f; it is the
    // target up to the regularizations' pull (1e-9 here).
    let model = Model::humanoid();
    let contacts = feet(&model);
    let params = TorqueQpParams {
        posture_weight: 0.0,
        angular_momentum_weight: 0.0,
        acceleration_regularization: 1e-9,
        force_regularization: 1e-9,
        ..TorqueQpParams::default()
    };
    let mut qp = TorqueQp::new(&model, &contacts, params).unwrap();
    let s = random_state(&model, 3);
    let target = Vector3::new(0.3, 0.1, -0.2);
    let sol = solve_state(&mut qp, &s, target).unwrap();
    // Net external force = M (c_dd - g): the contact forces in world axes.
    let mut ws = Workspace::new(&model);
    let mut force = Vector3::zeros();
    for (c, w) in contacts.iter().zip(&sol.wrenches) {
        rmp_core::algorithm::forward_kinematics(&model, &mut ws, &s.q, &s.base).unwrap();
        let pose = rmp_core::algorithm::frame_pose(&model, &ws, c.frame);
        force += pose.rotation * Vector3::new(w[3], w[4], w[5]);
    }
    let com_acc = force / model.total_mass() + Vector3::new(0.0, 0.0, -9.81);
    assert!(
        (com_acc - target).norm() < 1e-4,
        "CoM acceleration {com_acc} vs {target}"
    );
}

#[test]
fn an_impossible_minimum_force_is_infeasible() {
    let model = Model::humanoid();
    let mut contacts = feet(&model);
    for c in &mut contacts {
        c.min_normal_force = 1e5;
    }
    let mut qp = TorqueQp::new(&model, &contacts, TorqueQpParams::default()).unwrap();
    let s = random_state(&model, 2);
    assert_eq!(
        solve_state(&mut qp, &s, Vector3::zeros()).unwrap_err(),
        TorqueQpError::Infeasible
    );
}

/// The same overload with `relax_effort_limits`: solved without the effort
/// limits and marked so; some torque is beyond its limit, and the solution
/// still meets Newton-Euler (rmp-core's inverse dynamics), the held soles
/// and their cones. A feasible tick is solved with the limits, unmarked.
#[test]
fn relaxed_effort_limits_solve_an_overload_and_say_so() {
    let model = Model::humanoid();
    let mut contacts = feet(&model);
    for c in &mut contacts {
        c.min_normal_force = 1e5;
    }
    let params = TorqueQpParams {
        relax_effort_limits: true,
        ..TorqueQpParams::default()
    };
    let mut qp = TorqueQp::new(&model, &contacts, params.clone()).unwrap();
    let s = random_state(&model, 2);
    let sol = solve_state(&mut qp, &s, Vector3::zeros()).unwrap();
    assert!(sol.effort_limits_relaxed);
    let over = model
        .joints()
        .iter()
        .zip(sol.tau.iter())
        .any(|(j, t)| t.abs() > j.effort);
    assert!(over, "an overload solved within the limits: {}", sol.tau);
    for w in &sol.wrenches {
        assert!(w[5] >= 1e5 * (1.0 - 1e-9), "normal force {}", w[5]);
    }
    let (residual, scale) = newton_euler_residual(&model, &s, &contacts, &sol);
    assert!(residual < 1e-9 * (1.0 + scale), "Newton-Euler residual {residual:e}");

    let mut feasible = TorqueQp::new(&model, &feet(&model), params).unwrap();
    let sol = solve_state(&mut feasible, &s, Vector3::zeros()).unwrap();
    assert!(!sol.effort_limits_relaxed);
    assert!(model
        .joints()
        .iter()
        .zip(sol.tau.iter())
        .all(|(j, t)| t.abs() <= j.effort * (1.0 + 1e-9)));
}

#[test]
fn a_nan_state_is_an_error_naming_it() {
    let model = Model::humanoid();
    let mut qp = TorqueQp::new(&model, &feet(&model), TorqueQpParams::default()).unwrap();
    let mut s = random_state(&model, 4);
    s.qdot[3] = f64::NAN;
    match solve_state(&mut qp, &s, Vector3::zeros()) {
        Err(TorqueQpError::Input(RmpError::InvalidInput(m))) => assert!(m.contains("qdot[3]"), "{m}"),
        other => panic!("expected an input error, got {other:?}"),
    }
    let mut s = random_state(&model, 4);
    s.v0[0] = f64::INFINITY;
    assert!(matches!(
        solve_state(&mut qp, &s, Vector3::zeros()),
        Err(TorqueQpError::Input(_))
    ));
}

#[test]
fn the_same_input_gives_the_same_bits() {
    let model = Model::humanoid();
    let mut qp = TorqueQp::new(&model, &feet(&model), TorqueQpParams::default()).unwrap();
    let mut other = TorqueQp::new(&model, &feet(&model), TorqueQpParams::default()).unwrap();
    let s = random_state(&model, 5);
    let a = solve_state(&mut qp, &s, Vector3::new(0.1, 0.0, 0.0)).unwrap();
    solve_state(&mut qp, &random_state(&model, 6), Vector3::zeros()).unwrap();
    let b = solve_state(&mut qp, &s, Vector3::new(0.1, 0.0, 0.0)).unwrap();
    let c = solve_state(&mut other, &s, Vector3::new(0.1, 0.0, 0.0)).unwrap();
    for x in [&b, &c] {
        assert_eq!(
            a.tau.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            x.tau.as_slice().iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn a_lifted_foot_carries_nothing_and_a_frame_task_moves_it() {
    let model = Model::humanoid();
    let contacts = feet(&model);
    let params = TorqueQpParams {
        posture_weight: 0.0,
        ..TorqueQpParams::default()
    };
    let mut qp = TorqueQp::new(&model, &contacts, params).unwrap();
    qp.set_contact_active(1, false).unwrap();
    let s = random_state(&model, 7);
    let state = TorqueState {
        q: &s.q,
        base: &s.base,
        qdot: &s.qdot,
        v0: &s.v0,
    };
    let nominal = vec![0.0; s.q.len()];
    let up = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let task = FrameAccelerationTask {
        frame: contacts[1].frame,
        acceleration: up,
        angular_weight: 10.0,
        linear_weight: 10.0,
    };
    let targets = TorqueTargets {
        com_acceleration: Vector3::zeros(),
        angular_momentum_rate: Vector3::zeros(),
        nominal_q: &nominal,
        frames: &[task],
    };
    let sol = qp.solve(&state, &targets).unwrap().clone();
    assert_eq!(sol.wrenches[1].norm(), 0.0);
    assert!(sol.cop[1].is_none());
    let mut ws = Workspace::new(&model);
    let g = Vector3::new(0.0, 0.0, -9.81);
    let a0 = Twist::from_column_slice(&sol.nu_dot.as_slice()[..6]);
    let acceleration = GeneralizedAcceleration {
        qddot: &sol.nu_dot.as_slice()[6..],
        a0,
    };
    inverse_dynamics(&model, &mut ws, &robot_state(&s), &acceleration, &g).unwrap();
    let acc = frame_acceleration_from_dynamics(&model, &ws, contacts[1].frame, &g).unwrap();
    assert!((acc - up).norm() < 1e-3, "swing foot acceleration {acc}");
    assert!(qp.set_contact_active(2, true).is_err());
}

/// The centroidal rotational CRB inertia `I_G` (strung out, 6 entries) at
/// `(q, base)`, from rmp-core's CRB inertia.
fn strung_inertia(model: &Model, q: &[f64], base: &Se3) -> nalgebra::SVector<f64, 6> {
    let mut ws = Workspace::new(model);
    let i = rmp_core::algorithm::crb_inertia(model, &mut ws, q, base, rmp_core::InertiaFrame::Centroidal)
        .unwrap()
        .rotational;
    nalgebra::SVector::<f64, 6>::from_column_slice(&[i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)]])
}

/// The CRB inertia rate task moves `I_G`'s second derivative as commanded:
/// along `q + t qd + t^2/2 qdd`, `T0 exp(t v0 + t^2/2 a0)` with the QP's
/// accelerations, central second differences of `I_G` (rmp-core's CRB
/// inertia, not the QP's matrices) meet `K_I (I* - I_G) - D_I dI_G/dt` (its
/// rate by first differences) when the task dominates, and miss it by far
/// with the task off.
#[test]
fn the_inertia_task_sets_the_second_derivative_of_the_crb_inertia() {
    let model = Model::humanoid();
    let s = random_state(&model, 77);
    let n = model.nq();
    let (base, v0) = (s.base, s.v0);
    let i0 = strung_inertia(&model, &s.q, &base);
    // Target: I_G with its xx entry 5 % larger and an xy product.
    let mut target = rmp_core::algorithm::crb_inertia(
        &model,
        &mut Workspace::new(&model),
        &s.q,
        &base,
        rmp_core::InertiaFrame::Centroidal,
    )
    .unwrap()
    .rotational;
    target[(0, 0)] *= 1.05;
    target[(0, 1)] += 0.01;
    target[(1, 0)] += 0.01;
    let path = |t: f64, qdd: &[f64], a0: &Twist| {
        let q: Vec<f64> = (0..n).map(|j| s.q[j] + t * s.qdot[j] + 0.5 * t * t * qdd[j]).collect();
        (
            q.clone(),
            strung_inertia(&model, &q, &(base * exp_se3(&(v0 * t + a0 * (0.5 * t * t))))),
        )
    };
    let mut misses = [0.0; 2];
    for (k, weight) in [1e4, 0.0].into_iter().enumerate() {
        let params = TorqueQpParams {
            inertia_weight: weight,
            ..TorqueQpParams::default()
        };
        let (kp, kd) = (params.inertia_stiffness, params.inertia_damping);
        let mut qp = TorqueQp::new(&model, &feet(&model), params).unwrap();
        qp.set_inertia_target(Some(target)).unwrap();
        let com = Vector3::zeros();
        let solution = solve_state(&mut qp, &s, com).unwrap();
        let a0 = Twist::from_iterator(solution.nu_dot.rows(0, 6).iter().copied());
        let qdd: Vec<f64> = solution.nu_dot.rows(6, n).iter().copied().collect();
        let h = 1e-4;
        let (plus, minus) = (path(h, &qdd, &a0).1, path(-h, &qdd, &a0).1);
        let second = (plus - 2.0 * i0 + minus) / (h * h);
        let rate = (plus - minus) / (2.0 * h);
        let t = [
            target[(0, 0)],
            target[(0, 1)],
            target[(0, 2)],
            target[(1, 1)],
            target[(1, 2)],
            target[(2, 2)],
        ];
        let commanded = (nalgebra::SVector::<f64, 6>::from_column_slice(&t) - i0) * kp - rate * kd;
        misses[k] = (second - commanded).norm() / commanded.norm();
        eprintln!("inertia weight {weight}: relative miss {:.2e}", misses[k]);
    }
    assert!(
        misses[0] < 1e-3,
        "the dominant task misses its command by {:.2e}",
        misses[0]
    );
    assert!(
        misses[1] > 0.1,
        "without the task the command is met anyway ({:.2e})",
        misses[1]
    );
}
