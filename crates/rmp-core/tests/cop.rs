//! CoP and ground reaction (appendix 8.1) in states whose answer is known
//! independently: standing still, pure CoM acceleration (the ZMP formula),
//! a spinning rigid robot, free fall, tilted and offset ground planes, and the
//! moment balance against finite-difference momentum rates.

mod common;
use common::*;
use nalgebra::Vector3;
use rmp_core::algorithm::{
    center_of_mass, center_of_pressure, centroidal_momentum, crb_inertia, ContactWrench, Ground,
};
use rmp_core::spatial::{exp_se3, stack};
use rmp_core::{GeneralizedAcceleration, InertiaFrame, Model, RmpError, RobotState, Se3, Twist, Workspace};

const G: f64 = 9.81;

fn still_cop(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    base: &Se3,
    ground: &Ground,
) -> rmp_core::Result<ContactWrench> {
    let z = vec![0.0; model.nq()];
    let still = RobotState {
        q,
        base: *base,
        qdot: &z,
        v0: Twist::zeros(),
    };
    center_of_pressure(
        model,
        ws,
        &still,
        &GeneralizedAcceleration {
            qddot: &z,
            a0: Twist::zeros(),
        },
        ground,
    )
}

#[test]
fn standing_still_the_cop_is_under_the_com() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(51);
    let m = model.total_mass();
    for height in [0.0, -0.7, 0.25] {
        let (q, base) = (rng.q(&model), rng.base());
        let ground = Ground::flat(height);
        let c = still_cop(&model, &mut ws, &q, &base, &ground).unwrap();
        let com = brute_com(&model, &q, &base);
        assert!(
            (c.force - Vector3::new(0.0, 0.0, m * G)).norm() < 1e-12 * m * G,
            "{}",
            c.force
        );
        assert!(
            (c.cop - Vector3::new(com.x, com.y, height)).norm() < 1e-12,
            "{} vs {com}",
            c.cop
        );
        assert!(c.normal_moment.abs() < 1e-12);
    }
}

#[test]
fn standing_still_on_a_slope_the_cop_is_straight_below_the_com() {
    // Vertical gravity, tilted plane n . x = h: the CoP is where the vertical
    // through the CoM meets the plane, r_G + s g with n . (r_G + s g) = h.
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(52);
    for _ in 0..4 {
        let (q, base) = (rng.q(&model), rng.base());
        let normal = Vector3::new(0.3 * rng.symmetric(), 0.3 * rng.symmetric(), 1.0);
        let ground = Ground {
            normal: normal * 2.5,
            height: 0.4 * rng.symmetric(),
            ..Ground::default()
        };
        let n = normal.normalize();
        let c = still_cop(&model, &mut ws, &q, &base, &ground).unwrap();
        let (com, g) = (brute_com(&model, &q, &base), ground.gravity);
        let expected = com + g * ((ground.height - n.dot(&com)) / n.dot(&g));
        assert!((c.cop - expected).norm() < 1e-12, "{} vs {expected}", c.cop);
        assert!((n.dot(&c.cop) - ground.height).abs() < 1e-12);
        assert!(c.normal_moment.abs() < 1e-10);
    }
    // Gravity along the tilted normal (a rotated world): the CoP is the CoM's
    // orthogonal projection on the plane.
    let (q, base) = (rng.q(&model), rng.base());
    let n = Vector3::new(0.2, -0.4, 1.0).normalize();
    let ground = Ground {
        gravity: -G * n,
        normal: n,
        height: 0.1,
    };
    let c = still_cop(&model, &mut ws, &q, &base, &ground).unwrap();
    let com = brute_com(&model, &q, &base);
    let expected = com - n * (n.dot(&com) - 0.1);
    assert!((c.cop - expected).norm() < 1e-12);
    assert!((c.force - n * (G * model.total_mass())).norm() < 1e-10);
}

#[test]
fn a_translating_rigid_robot_follows_the_zmp_formula() {
    // Joints frozen, base translating (no rotation) with body acceleration
    // a_lin: r_G'' = R0 a_lin and k_G = dk_G = 0, so on the ground z = 0
    // x_P = x_G - z_G x_G'' / (z_G'' + g), y_P likewise, and f_r = M (r_G'' - g).
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(53);
    let z = vec![0.0; model.nq()];
    let m = model.total_mass();
    for _ in 0..5 {
        let q = rng.q(&model);
        let base = Se3::new(
            rng.base().rotation,
            Vector3::new(rng.symmetric(), rng.symmetric(), 0.7 + 0.3 * rng.symmetric()),
        );
        let v_lin = Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric());
        let a_lin = Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * 3.0;
        let (v0, a0) = (stack(&Vector3::zeros(), &v_lin), stack(&Vector3::zeros(), &a_lin));
        let c = center_of_pressure(
            &model,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &z,
                v0,
            },
            &GeneralizedAcceleration { qddot: &z, a0 },
            &Ground::default(),
        )
        .unwrap();
        let com = brute_com(&model, &q, &base);
        let acc = base.rotation * a_lin;
        let x = com.x - com.z * acc.x / (acc.z + G);
        let y = com.y - com.z * acc.y / (acc.z + G);
        assert!(
            (c.cop - Vector3::new(x, y, 0.0)).norm() < 1e-12,
            "{} vs ({x}, {y}, 0)",
            c.cop
        );
        assert!((c.force - m * (acc - Vector3::new(0.0, 0.0, -G))).norm() < 1e-10);
        assert!(c.normal_moment.abs() < 1e-10);
    }
}

#[test]
fn a_spinning_rigid_robot_shifts_the_cop_by_its_angular_momentum_rate() {
    // Joints frozen, rotating about its fixed CoM: f_r = M g_up, and
    // dk_G = I_G w_dot + omega x I_G omega = (r_P - r_G) x f_r + mu z, so
    // x_P = x_G - dk_y / (M g), y_P = y_G + dk_x / (M g), n . m_r = dk_z.
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(54);
    let z = vec![0.0; model.nq()];
    let m = model.total_mass();
    for _ in 0..5 {
        let (q, base) = (rng.q(&model), rng.base());
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
            .unwrap()
            .rotational;
        let com = center_of_mass(&model, &mut ws, &q, &base).unwrap();
        let omega = Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * 2.0;
        let w_dot = Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * 4.0;
        let v0 = base.inverse_act_twist(&stack(&omega, &com.cross(&omega)));
        let a0 = base.inverse_act_twist(&stack(&w_dot, &com.cross(&w_dot)));
        let ground = Ground::flat(-0.3);
        let c = center_of_pressure(
            &model,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &z,
                v0,
            },
            &GeneralizedAcceleration { qddot: &z, a0 },
            &ground,
        )
        .unwrap();
        let dk = ig * w_dot + omega.cross(&(ig * omega));
        let expected = Vector3::new(com.x - dk.y / (m * G), com.y + dk.x / (m * G), -0.3);
        assert!((c.cop - expected).norm() < 1e-12, "{} vs {expected}", c.cop);
        assert!((c.normal_moment - dk.z).abs() < 1e-11 * dk.norm().max(1.0));
        assert!((c.force - Vector3::new(0.0, 0.0, m * G)).norm() < 1e-10);
    }
}

#[test]
fn free_fall_has_no_cop() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(55);
    let z = vec![0.0; model.nq()];
    for _ in 0..3 {
        let (q, base) = (rng.q(&model), rng.base());
        // At rest, the base accelerating with gravity: a0 = [0; R0^T g].
        let g = Ground::default().gravity;
        let a0 = stack(&Vector3::zeros(), &(base.rotation.transpose() * g));
        let at_rest = RobotState {
            q: &q,
            base,
            qdot: &z,
            v0: Twist::zeros(),
        };
        let r = center_of_pressure(
            &model,
            &mut ws,
            &at_rest,
            &GeneralizedAcceleration { qddot: &z, a0 },
            &Ground::default(),
        );
        match r {
            Err(RmpError::Undefined(msg)) => assert!(msg.contains("does not push on the ground"), "{msg}"),
            other => panic!("free fall must have no CoP, got {other:?}"),
        }
        // Accelerating downwards faster than g (pulled), or on a plane whose normal
        // points away from the support (upside down): no CoP either.
        let a0 = stack(&Vector3::zeros(), &(base.rotation.transpose() * (1.5 * g)));
        assert!(matches!(
            center_of_pressure(
                &model,
                &mut ws,
                &at_rest,
                &GeneralizedAcceleration { qddot: &z, a0 },
                &Ground::default()
            ),
            Err(RmpError::Undefined(_))
        ));
        let ceiling = Ground {
            normal: -Vector3::z(),
            ..Ground::default()
        };
        assert!(matches!(
            still_cop(&model, &mut ws, &q, &base, &ceiling),
            Err(RmpError::Undefined(_))
        ));
    }
}

/// `T0(t) = T0 exp(t v0 + t^2/2 a0)`, `q(t) = q + t qdot + t^2/2 qddot` (see tests/centroidal_momentum.rs).
#[test]
fn the_cop_balances_the_fd_momentum_rate_on_a_tilted_offset_plane() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(56);
    let n_q = model.nq();
    let m = model.total_mass();
    let (mut worst, mut checked): (f64, usize) = (0.0, 0);
    for _ in 0..6 {
        let (q, base) = (rng.q(&model), rng.base());
        let qdot: Vec<f64> = (0..n_q).map(|_| rng.symmetric()).collect();
        let qddot: Vec<f64> = (0..n_q).map(|_| rng.symmetric()).collect();
        let (v0, a0) = (rng.twist(0.5), rng.twist(0.5));
        let ground = Ground {
            gravity: Vector3::new(0.3, -0.2, -G),
            normal: Vector3::new(0.2 * rng.symmetric(), 0.2 * rng.symmetric(), 1.0),
            height: 0.5 * rng.symmetric(),
        };
        let n = ground.normal.normalize();
        let robot = RobotState {
            q: &q,
            base,
            qdot: &qdot,
            v0,
        };
        let c = match center_of_pressure(
            &model,
            &mut ws,
            &robot,
            &GeneralizedAcceleration { qddot: &qddot, a0 },
            &ground,
        ) {
            Ok(c) => c,
            Err(RmpError::Undefined(_)) => continue, // a random state may not push
            Err(e) => panic!("{e}"),
        };
        // dh_G/dt by central differences of h_G; r_G'' from the CoM.
        let mut h_at = |t: f64| {
            let qt: Vec<f64> = (0..n_q).map(|j| q[j] + t * qdot[j] + 0.5 * t * t * qddot[j]).collect();
            let qdt: Vec<f64> = (0..n_q).map(|j| qdot[j] + t * qddot[j]).collect();
            let bt = base * exp_se3(&(v0 * t + a0 * (0.5 * t * t)));
            (
                centroidal_momentum(
                    &model,
                    &mut ws,
                    &RobotState {
                        q: &qt,
                        base: bt,
                        qdot: &qdt,
                        v0: v0 + a0 * t,
                    },
                )
                .unwrap(),
                brute_com(&model, &qt, &bt),
            )
        };
        let tau = 1e-3;
        let ((hp, cp), (hm, cm), (_, c0)) = (h_at(tau), h_at(-tau), h_at(0.0));
        let ((hp2, _), (hm2, _)) = (h_at(2.0 * tau), h_at(-2.0 * tau));
        // Richardson extrapolation of central differences with steps tau and 2 tau.
        let dh = (8.0 * (hp - hm) - (hp2 - hm2)) / (12.0 * tau);
        let com_acc = (cp - 2.0 * c0 + cm) / (tau * tau);
        let (dk, dl) = (Vector3::new(dh[0], dh[1], dh[2]), Vector3::new(dh[3], dh[4], dh[5]));
        assert!((n.dot(&c.cop) - ground.height).abs() < 1e-12);
        assert!((c.force - m * (com_acc - ground.gravity)).norm() < 1e-4 * c.force.norm());
        assert!((c.force - (dl - m * ground.gravity)).norm() < 1e-6 * c.force.norm());
        let moment = (c.cop - c0).cross(&c.force) + n * c.normal_moment;
        worst = worst.max((moment - dk).norm() / dk.norm().max(1.0));
        checked += 1;
    }
    println!("moment balance vs FD dk_G: worst relative error {worst:.2e} over {checked} states");
    assert!(checked >= 4 && worst < 1e-8);
}

#[test]
fn bad_inputs_are_errors() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let z = vec![0.0; model.nq()];
    let base = Se3::identity();
    let v = Twist::zeros();
    for ground in [
        Ground {
            normal: Vector3::zeros(),
            ..Ground::default()
        },
        Ground {
            normal: Vector3::new(0.0, f64::NAN, 1.0),
            ..Ground::default()
        },
        Ground {
            gravity: Vector3::new(0.0, 0.0, f64::NEG_INFINITY),
            ..Ground::default()
        },
        Ground {
            height: f64::INFINITY,
            ..Ground::default()
        },
    ] {
        assert!(
            matches!(
                still_cop(&model, &mut ws, &z, &base, &ground),
                Err(RmpError::InvalidInput(_))
            ),
            "{ground:?}"
        );
    }
    let g = Ground::default();
    let short = vec![0.0; model.nq() - 1];
    let mut nan = z.clone();
    nan[0] = f64::NAN;
    assert!(matches!(
        center_of_pressure(
            &model,
            &mut ws,
            &RobotState {
                q: &z,
                base,
                qdot: &z,
                v0: v
            },
            &GeneralizedAcceleration { qddot: &short, a0: v },
            &g
        ),
        Err(RmpError::Shape(_))
    ));
    assert!(matches!(
        center_of_pressure(
            &model,
            &mut ws,
            &RobotState {
                q: &z,
                base,
                qdot: &nan,
                v0: v
            },
            &GeneralizedAcceleration { qddot: &z, a0: v },
            &g
        ),
        Err(RmpError::InvalidInput(_))
    ));
    assert!(matches!(
        center_of_pressure(
            &model,
            &mut ws,
            &RobotState {
                q: &short,
                base,
                qdot: &z,
                v0: v
            },
            &GeneralizedAcceleration { qddot: &z, a0: v },
            &g
        ),
        Err(RmpError::Shape(_))
    ));
    let bad_a = Twist::new(f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0);
    assert!(matches!(
        center_of_pressure(
            &model,
            &mut ws,
            &RobotState {
                q: &z,
                base,
                qdot: &z,
                v0: v
            },
            &GeneralizedAcceleration { qddot: &z, a0: bad_a },
            &g
        ),
        Err(RmpError::InvalidInput(_))
    ));
}
