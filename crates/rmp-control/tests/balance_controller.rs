//! The balance controller and regulator (rmp-control): contacts held, strict
//! priorities, joint limits, and the regulator in a kinematic closed loop.
//! Every check recomputes what it asserts with rmp's kinematics (frame and CoM
//! Jacobians, momentum matrix, FK), not with the controller's own numbers.

mod common;

use common::Rng;
use nalgebra::{Matrix3, Vector3};
use rmp_control::{
    BalanceController, BalanceRegulator, Contact, ControllerConfig, DesiredMotion, FrameMotion, LevelStatus,
    RegulatorGains, TickOutput, MAX_FRAME_MOTIONS,
};
use rmp_core::algorithm::{
    center_of_mass, centroidal_momentum_matrix, com_jacobian, crb_inertia, forward_kinematics, frame_jacobian,
    frame_pose, InertiaFrame,
};
use rmp_core::spatial::exp_se3;
use rmp_core::{BaseKind, Model, RmpError, Se3, Twist, Workspace};

const DT: f64 = 0.002;
/// clarabel's tolerance (1e-9) on rows of order 1, with margin for the conditioning.
const SOLVER_TOL: f64 = 1e-7;

/// What a lower level may cost a frozen one (an equality of the levels
/// below): the solver's feasibility tolerance (1e-9, relative to the data's
/// norms, of order 10 here) on each of its `rows` (weighted) rows.
fn frozen_tolerance(rows: usize) -> f64 {
    (rows as f64).sqrt() * 1e-7
}

/// `M L`, the controller's scale of the angular momentum rows: `L` the RMS
/// radius about the CoM at the zero pose (clamped into the limits).
fn moment_scale(model: &Model) -> f64 {
    let q: Vec<f64> = (0..model.nq())
        .map(|j| 0.0f64.clamp(model.joint_range(j).0, model.joint_range(j).1))
        .collect();
    let mut ws = Workspace::new(model);
    let ig = crb_inertia(model, &mut ws, &q, &Se3::identity(), InertiaFrame::Centroidal).unwrap();
    let m = model.total_mass();
    m * (ig.rotational.trace() / (2.0 * m)).sqrt()
}

fn feet(model: &Model) -> [Contact; 2] {
    [
        Contact::surface(model, "left_sole").unwrap(),
        Contact::surface(model, "right_sole").unwrap(),
    ]
}

/// Knees bent, arms a little out: a standing posture away from the limits.
fn standing(model: &Model) -> Vec<f64> {
    let mut q = vec![0.0; model.nq()];
    for (name, value) in [
        ("left_hip_pitch", -0.3f64),
        ("right_hip_pitch", -0.3),
        ("left_knee", 0.6),
        ("right_knee", 0.6),
        ("left_ankle_pitch", -0.3),
        ("right_ankle_pitch", -0.3),
        ("left_shoulder_roll", 0.2),
        ("right_shoulder_roll", -0.2),
        ("left_elbow", 0.4),
        ("right_elbow", 0.4),
    ] {
        if let Ok(j) = model.joint_id(name) {
            q[j] = value.clamp(model.joint_range(j).0, model.joint_range(j).1);
        }
    }
    q
}

/// `[v0; qd]` of a tick's output.
fn velocity(out: &TickOutput) -> Vec<f64> {
    out.base_twist
        .iter()
        .copied()
        .chain(out.joint_velocities.iter().copied())
        .collect()
}

fn times(m: &nalgebra::DMatrix<f64>, rows: std::ops::Range<usize>, v: &[f64]) -> Vec<f64> {
    rows.map(|r| (0..v.len()).map(|j| m[(r, j)] * v[j]).sum()).collect()
}

/// `max |J_c v|` over both soles' body Jacobians.
fn contact_residual(model: &Model, q: &[f64], base: &Se3, v: &[f64]) -> f64 {
    let mut ws = Workspace::new(model);
    let mut worst: f64 = 0.0;
    for c in feet(model) {
        let j = nalgebra::DMatrix::from_column_slice(
            6,
            model.nv(),
            frame_jacobian(model, &mut ws, q, base, c.frame).unwrap().as_slice(),
        );
        for x in times(&j, 0..6, v) {
            worst = worst.max(x.abs());
        }
    }
    worst
}

/// `(J_com v - cd*, A_G,k v - k*)` norms: the level-2 errors, recomputed.
fn level2_errors(model: &Model, q: &[f64], base: &Se3, v: &[f64], desired: &DesiredMotion) -> (f64, f64) {
    let mut ws = Workspace::new(model);
    let jc =
        nalgebra::DMatrix::from_column_slice(3, model.nv(), com_jacobian(model, &mut ws, q, base).unwrap().as_slice());
    let ag = nalgebra::DMatrix::from_column_slice(
        6,
        model.nv(),
        centroidal_momentum_matrix(model, &mut ws, q, base).unwrap().as_slice(),
    );
    let cd = Vector3::from_vec(times(&jc, 0..3, v));
    let k = Vector3::from_vec(times(&ag, 0..3, v));
    (
        (cd - desired.com_velocity).norm(),
        (k - desired.angular_momentum).norm(),
    )
}

fn random_standing(model: &Model, rng: &mut Rng) -> (Vec<f64>, Se3) {
    let mut q = standing(model);
    for (j, x) in q.iter_mut().enumerate() {
        let (lo, hi) = model.joint_range(j);
        *x = (*x + 0.1 * rng.symmetric()).clamp(lo + 0.05, hi - 0.05);
    }
    (q, exp_se3(&rng.twist(0.3)))
}

#[test]
fn contacts_are_held_to_1e_9_every_tick() {
    let model = Model::humanoid();
    let mut rng = Rng(0x00C0_FFEE);
    let mut controller = BalanceController::new(&model, &feet(&model), DT, ControllerConfig::default()).unwrap();
    for _ in 0..20 {
        let (q, base) = random_standing(&model, &mut rng);
        let mut ws = Workspace::new(&model);
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
            .unwrap()
            .rotational;
        let desired = DesiredMotion {
            com: Vector3::zeros(),
            com_velocity: Vector3::new(0.1 * rng.symmetric(), 0.1 * rng.symmetric(), 0.05 * rng.symmetric()),
            angular_momentum: Vector3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()),
            crb_inertia: Some(ig * 1.05),
            frame_motions: [None; MAX_FRAME_MOTIONS],
        };
        let qd: Vec<f64> = (0..model.nq()).map(|_| rng.symmetric()).collect();
        let out = controller.tick(&q, &base, &qd, &rng.twist(0.5), &desired).unwrap();
        assert_eq!(out.levels, [LevelStatus::Solved; 3]);
        let v = velocity(out);
        let residual = contact_residual(&model, &q, &base, &v);
        assert!(residual < 1e-9, "contact residual {residual:e}");
        assert!(out.contact_residual < 1e-9);
        // Some motion was asked for and made.
        assert!(out.joint_velocities.iter().any(|x| x.abs() > 1e-3));
    }
}

#[test]
fn a_reachable_level_2_task_is_met_and_lower_levels_do_not_degrade_it() {
    let model = Model::humanoid();
    let mut rng = Rng(0xBA1A_11CE);
    let configs = |last_level| ControllerConfig {
        last_level,
        ..ControllerConfig::default()
    };
    let mut only2 = BalanceController::new(&model, &feet(&model), DT, configs(2)).unwrap();
    let mut all = BalanceController::new(&model, &feet(&model), DT, configs(4)).unwrap();
    for _ in 0..10 {
        let (q, base) = random_standing(&model, &mut rng);
        let mut ws = Workspace::new(&model);
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
            .unwrap()
            .rotational;
        let small = DesiredMotion {
            com: Vector3::zeros(),
            com_velocity: Vector3::new(0.05, -0.03, 0.02),
            angular_momentum: Vector3::new(0.2, -0.1, 0.3),
            crb_inertia: Some(ig * 0.9),
            frame_motions: [None; MAX_FRAME_MOTIONS],
        };
        let qd = vec![0.0; model.nq()];
        let v2 = velocity(only2.tick(&q, &base, &qd, &Twist::zeros(), &small).unwrap());
        let out = all.tick(&q, &base, &qd, &Twist::zeros(), &small).unwrap();
        assert_eq!(out.levels, [LevelStatus::Solved; 3]);
        let v4 = velocity(out);
        let (c2, k2) = level2_errors(&model, &q, &base, &v2, &small);
        let (c4, k4) = level2_errors(&model, &q, &base, &v4, &small);
        // Reachable within the bounds: met by level 2 alone to the solver's
        // tolerance, and kept by levels 3-4 (frozen as an equality).
        let m_l = moment_scale(&model); // the k_G rows are weighted 1/(M L)
        assert!(c2 < SOLVER_TOL && k2 < SOLVER_TOL * m_l, "level 2 alone: {c2:e} {k2:e}");
        let err4 = (c4 * c4 + (k4 / m_l).powi(2)).sqrt();
        assert!(err4 < frozen_tolerance(6), "levels 2-4: {c4:e} {k4:e}");
        // Levels 3 and 4 changed the motion (they had something to do).
        let diff: f64 = v2.iter().zip(&v4).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(diff > 1e-3, "levels 3-4 did not change the motion");
    }
}

#[test]
fn an_unreachable_level_2_task_keeps_its_optimum_below() {
    // 3 m/s of CoM velocity is past the velocity limits: level 2 is not met;
    // its optimum (the least error within the bounds) must not be traded
    // for the inertia or posture tasks.
    let model = Model::humanoid();
    let q = standing(&model);
    let base = Se3::identity();
    let mut ws = Workspace::new(&model);
    let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
        .unwrap()
        .rotational;
    let far = DesiredMotion {
        com: Vector3::zeros(),
        com_velocity: Vector3::new(3.0, 1.0, 0.0),
        angular_momentum: Vector3::new(0.0, 5.0, 0.0),
        crb_inertia: Some(ig * 1.2),
        frame_motions: [None; MAX_FRAME_MOTIONS],
    };
    let qd = vec![0.0; model.nq()];
    let errors = |last_level| {
        let config = ControllerConfig {
            last_level,
            ..ControllerConfig::default()
        };
        let mut c = BalanceController::new(&model, &feet(&model), DT, config).unwrap();
        let out = c.tick(&q, &base, &qd, &Twist::zeros(), &far).unwrap();
        let v = velocity(out);
        let (ec, ek) = level2_errors(&model, &q, &base, &v, &far);
        (ec * ec + (ek / moment_scale(&model)).powi(2)).sqrt()
    };
    let (e2, e3, e4) = (errors(2), errors(3), errors(4));
    assert!(e2 > 0.1, "the task should be out of reach, error {e2}");
    // The level-2 residual (weighted as the controller weighs it) is kept
    // to the solver's tolerance (its 6 rows frozen).
    let tol = frozen_tolerance(6);
    assert!((e3 - e2).abs() < tol && (e4 - e2).abs() < tol, "{e2} {e3} {e4}");
}

#[test]
fn joint_position_and_velocity_limits_hold() {
    let model = Model::humanoid();
    let config = ControllerConfig {
        velocity_limit: 1.5,
        ..ControllerConfig::default()
    };
    let margin = config.position_margin;
    let mut controller = BalanceController::new(&model, &feet(&model), DT, config).unwrap();
    // The left knee just inside its lower limit (less than the margin from
    // it), asked to lower the CoM and push it sideways fast.
    let mut q = standing(&model);
    let knee = model.joint_id("left_knee").unwrap();
    let (lower, _) = model.joint_range(knee);
    q[knee] = lower + 0.3 * margin;
    let base = Se3::identity();
    let desired = DesiredMotion {
        com: Vector3::zeros(),
        com_velocity: Vector3::new(0.8, 0.8, 0.6),
        angular_momentum: Vector3::new(0.0, 0.0, 3.0),
        crb_inertia: None,
        frame_motions: [None; MAX_FRAME_MOTIONS],
    };
    let out = controller
        .tick(&q, &base, &vec![0.0; model.nq()], &Twist::zeros(), &desired)
        .unwrap();
    let qd = out.joint_velocities.clone();
    // Within the margin: the knee may not move further toward its lower limit.
    assert!(qd[knee] >= -1e-7, "knee rate {}", qd[knee]);
    for (j, &v) in qd.iter().enumerate() {
        assert!(v.abs() <= 1.5 + 1e-7, "joint {j} rate {v}");
        let (lo, hi) = model.joint_range(j);
        let next = q[j] + DT * v;
        if q[j] >= lo + margin && q[j] <= hi - margin {
            assert!(
                next >= lo + margin - 1e-9 && next <= hi - margin + 1e-9,
                "joint {j} leaves its range"
            );
        }
    }
    // Some joints are at their velocity bound: the limits did bind.
    assert!(qd.iter().any(|v| v.abs() > 1.5 - 1e-3));
    let residual = contact_residual(&model, &q, &base, &velocity(out));
    assert!(residual < 1e-9);
}

#[test]
fn a_joint_near_its_upper_limit_stops_at_it_over_the_tick() {
    // q 0.02 rad below the upper limit with a 0.01 margin: at most
    // 0.01 / dt = 5 rad/s toward it; ask for motion that wants more.
    let model = Model::humanoid();
    let config = ControllerConfig {
        velocity_limit: 20.0,
        last_level: 4,
        posture_gain: 0.0,
        ..ControllerConfig::default()
    };
    let mut q = standing(&model);
    let j = model.joint_id("left_hip_pitch").unwrap();
    let (_, upper) = model.joint_range(j);
    q[j] = upper - 0.02;
    let mut nominal = q.clone();
    nominal[j] = upper; // posture pulls it into the limit too
    let config = ControllerConfig {
        nominal_q: Some(nominal),
        posture_gain: 1000.0,
        ..config
    };
    let mut controller = BalanceController::new(&model, &feet(&model), DT, config).unwrap();
    let desired = DesiredMotion::at_rest(controller.com_at(&q, &Se3::identity()).unwrap());
    let out = controller
        .tick(&q, &Se3::identity(), &vec![0.0; model.nq()], &Twist::zeros(), &desired)
        .unwrap();
    let bound = (upper - 0.01 - q[j]) / DT;
    assert!(
        out.joint_velocities[j] <= bound + 1e-6,
        "{} > {bound}",
        out.joint_velocities[j]
    );
    assert!(
        out.joint_velocities[j] > 0.5 * bound,
        "the posture task should push it to the bound"
    );
}

#[test]
fn bad_inputs_are_errors() {
    let model = Model::humanoid();
    let f = feet(&model);
    assert!(matches!(
        BalanceController::new(&model, &f, 0.0, ControllerConfig::default()),
        Err(RmpError::InvalidInput(_))
    ));
    assert!(matches!(
        BalanceController::new(&model, &[f[0], f[0]], DT, ControllerConfig::default()),
        Err(RmpError::InvalidInput(_))
    ));
    let c = ControllerConfig {
        velocity_limits: Some(vec![1.0; 3]),
        ..ControllerConfig::default()
    };
    assert!(matches!(
        BalanceController::new(&model, &f, DT, c),
        Err(RmpError::Shape(_))
    ));
    let mut controller = BalanceController::new(&model, &f, DT, ControllerConfig::default()).unwrap();
    let q = standing(&model);
    let mut desired = DesiredMotion::at_rest(Vector3::zeros());
    desired.com_velocity.x = f64::NAN;
    let z = vec![0.0; model.nq()];
    assert!(matches!(
        controller.tick(&q, &Se3::identity(), &z, &Twist::zeros(), &desired),
        Err(RmpError::InvalidInput(_))
    ));
    let desired = DesiredMotion::at_rest(Vector3::zeros());
    assert!(matches!(
        controller.tick(&q, &Se3::identity(), &z[1..], &Twist::zeros(), &desired),
        Err(RmpError::Shape(_))
    ));
    assert!(matches!(
        BalanceRegulator::new(&model, &[], RegulatorGains::default()),
        Err(RmpError::InvalidInput(_))
    ));
}

#[test]
fn a_fixed_base_arm_task_works_without_contacts() {
    // Fixed base, no contacts: the base twist is zero and the tasks still run.
    let model = Model::humanoid().with_base_kind(BaseKind::Fixed);
    let mut controller = BalanceController::new(&model, &[], DT, ControllerConfig::default()).unwrap();
    let q = standing(&model);
    let mut desired = DesiredMotion::at_rest(Vector3::zeros());
    desired.com_velocity = Vector3::new(0.01, 0.0, 0.0);
    let out = controller
        .tick(&q, &Se3::identity(), &vec![0.0; model.nq()], &Twist::zeros(), &desired)
        .unwrap();
    assert_eq!(out.base_twist, Twist::zeros());
    let v = velocity(out);
    let mut full = vec![0.0; 6];
    full.extend_from_slice(&v[6..]);
    let (ec, ek) = level2_errors(&model, &q, &Se3::identity(), &full, &desired);
    let err = (ec * ec + (ek / moment_scale(&model)).powi(2)).sqrt();
    assert!(err < frozen_tolerance(6), "{ec} {ek}");
}

/// Euler step of the kinematic model: `q += dt qd`, `T0 <- T0 exp(dt v0)`.
fn integrate(q: &mut [f64], base: &mut Se3, out: &TickOutput) {
    for (x, v) in q.iter_mut().zip(&out.joint_velocities) {
        *x += DT * v;
    }
    *base = *base * exp_se3(&(out.base_twist * DT));
}

#[test]
fn the_regulator_returns_a_displaced_com() {
    let model = Model::humanoid();
    let f = feet(&model);
    let soles = [f[0].frame, f[1].frame];
    let mut q = standing(&model);
    let mut base = Se3::identity();
    let mut ws = Workspace::new(&model);
    let c0 = center_of_mass(&model, &mut ws, &q, &base).unwrap();
    let mut regulator = BalanceRegulator::new(&model, &soles, RegulatorGains::default()).unwrap();
    let zero = vec![0.0; model.nq()];
    let nominal = *regulator.desired(&q, &base, &zero, &Twist::zeros()).unwrap();
    assert!((nominal.com - c0).norm() < 1e-12, "the nominal is the start");
    assert!(nominal.com_velocity.norm() < 1e-12);

    // Move the CoM 3 cm forward and 2 cm left with the controller (feet held).
    let mut controller = BalanceController::new(&model, &f, DT, ControllerConfig::default()).unwrap();
    let shift = DesiredMotion {
        com: c0,
        com_velocity: Vector3::new(0.15, 0.1, 0.0),
        angular_momentum: Vector3::zeros(),
        crb_inertia: None,
        frame_motions: [None; MAX_FRAME_MOTIONS],
    };
    for _ in 0..100 {
        let out = controller.tick(&q, &base, &zero, &Twist::zeros(), &shift).unwrap();
        integrate(&mut q, &mut base, out);
    }
    let c1 = center_of_mass(&model, &mut ws, &q, &base).unwrap();
    assert!((c1 - c0 - Vector3::new(0.03, 0.02, 0.0)).norm() < 2e-3, "{}", c1 - c0);

    // The regulator asks the CoM back (at rest, displaced: velocity toward c0).
    let d = *regulator.desired(&q, &base, &zero, &Twist::zeros()).unwrap();
    let back = (c0 - c1).xy();
    assert!(d.com_velocity.xy().dot(&back) > 0.0, "command {}", d.com_velocity);

    // Closed loop on the kinematic model: the commanded velocities are the
    // measured ones of the next tick.
    let (mut qd, mut v0) = (zero.clone(), Twist::zeros());
    let steps = 1500; // 3 s
    let mut worst_contact: f64 = 0.0;
    let feet0: Vec<Se3> = {
        forward_kinematics(&model, &mut ws, &q, &base).unwrap();
        soles.iter().map(|&s| frame_pose(&model, &ws, s)).collect()
    };
    for _ in 0..steps {
        let desired = *regulator.desired(&q, &base, &qd, &v0).unwrap();
        let out = controller.tick(&q, &base, &qd, &v0, &desired).unwrap();
        qd.copy_from_slice(&out.joint_velocities);
        v0 = out.base_twist;
        integrate(&mut q, &mut base, out);
        forward_kinematics(&model, &mut ws, &q, &base).unwrap();
        for (k, &s) in soles.iter().enumerate() {
            worst_contact = worst_contact.max((frame_pose(&model, &ws, s).translation - feet0[k].translation).norm());
        }
    }
    let c2 = center_of_mass(&model, &mut ws, &q, &base).unwrap();
    // (s + omega0)(s + k_xi): after 3 s the 3.6 cm offset has decayed below 1 mm.
    assert!((c2 - c0).norm() < 1e-3, "CoM off by {} after 3 s", (c2 - c0).norm());
    // Euler integration drifts the feet by O(dt^2) per tick only.
    assert!(worst_contact < 1e-3, "feet drifted {worst_contact}");
    let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
        .unwrap()
        .rotational;
    let ig0 = nominal.crb_inertia.unwrap_or_else(Matrix3::zeros);
    assert!((ig - ig0).norm() < 0.05 * ig0.norm(), "inertia returned toward nominal");
}

#[test]
fn the_regulator_damps_angular_momentum_and_holds_height() {
    let model = Model::humanoid();
    let f = feet(&model);
    let soles = [f[0].frame, f[1].frame];
    let q = standing(&model);
    let base = Se3::identity();
    let gains = RegulatorGains::default();
    let mut regulator = BalanceRegulator::new(&model, &soles, gains.clone()).unwrap();
    let zero = vec![0.0; model.nq()];
    regulator.desired(&q, &base, &zero, &Twist::zeros()).unwrap();
    // A base rotating about z at 0.5 rad/s with the joints still: k_G about z
    // > 0; the command shrinks it by D_k h.
    let spin = Twist::new(0.0, 0.0, 0.5, 0.0, 0.0, 0.0);
    let d = *regulator.desired(&q, &base, &zero, &spin).unwrap();
    let mut ws = Workspace::new(&model);
    let ag = centroidal_momentum_matrix(&model, &mut ws, &q, &base).unwrap();
    let kz: f64 = (0..6).map(|j| ag[(2, j)] * spin[j]).sum();
    assert!(kz > 0.0);
    let expected = kz * (1.0 - gains.angular_momentum_damping * gains.horizon);
    assert!(
        (d.angular_momentum.z - expected).abs() < 1e-9 * kz,
        "{} vs {expected}",
        d.angular_momentum.z
    );
    // The base 1 cm lower: the CoM must rise (K_z dz h).
    let lower = Se3::from_translation(Vector3::new(0.0, 0.0, -0.01));
    let mut reg = BalanceRegulator::new(&model, &soles, gains.clone()).unwrap();
    reg.desired(&q, &base, &zero, &Twist::zeros()).unwrap();
    // Move the feet down with the base: the soles stay the support, the CoM height over them is unchanged...
    let same = reg.desired(&q, &lower, &zero, &Twist::zeros()).unwrap();
    assert!(same.com_velocity.z.abs() < 1e-12);
    // ... but with the legs more bent (the CoM lower over the soles), it rises.
    let mut bent = q.clone();
    for name in ["left_knee", "right_knee"] {
        bent[model.joint_id(name).unwrap()] += 0.1;
    }
    let d = reg.desired(&bent, &base, &zero, &Twist::zeros()).unwrap();
    assert!(d.com_velocity.z > 0.0, "{}", d.com_velocity.z);
}

#[test]
fn a_height_drop_lowers_the_com_target_and_commands_the_descent() {
    let model = Model::humanoid();
    let f = feet(&model);
    let q = standing(&model);
    let (base, zero) = (Se3::identity(), vec![0.0; model.nq()]);
    let gains = RegulatorGains::default();
    let mut regulator = BalanceRegulator::new(&model, &[f[0].frame, f[1].frame], gains.clone()).unwrap();
    let standing_target = regulator.desired(&q, &base, &zero, &Twist::zeros()).unwrap().com;
    // Standing still at the nominal height, 6 cm to drop: the target 6 cm
    // lower, the command K_z (-0.06) one horizon ahead.
    regulator.set_height_drop(0.06).unwrap();
    let d = *regulator.desired(&q, &base, &zero, &Twist::zeros()).unwrap();
    assert!((d.com.z - (standing_target.z - 0.06)).abs() < 1e-12);
    let expected = -gains.height_stiffness * 0.06 * gains.horizon;
    assert!(
        (d.com_velocity.z - expected).abs() < 1e-12,
        "{} vs {expected}",
        d.com_velocity.z
    );
    // Back to 0: the nominal height again.
    regulator.set_height_drop(0.0).unwrap();
    let d = regulator.desired(&q, &base, &zero, &Twist::zeros()).unwrap();
    assert!(d.com_velocity.z.abs() < 1e-12 && (d.com.z - standing_target.z).abs() < 1e-12);
    for bad in [-0.01, f64::NAN, f64::INFINITY] {
        let err = regulator.set_height_drop(bad).unwrap_err().to_string();
        assert!(err.contains("height drop"), "{err}");
    }
}

#[test]
fn level_3_drives_the_crb_inertia_at_its_rate() {
    // The inertia rate along the commanded motion, by central differences of
    // the CRB inertia (independent of the CRB inertia Jacobian), is the
    // level-3 task K_I (I* - I_G) (reachable here) when level 3 is the last,
    // and level 4 keeps it (frozen). Undamped, to test the task itself.
    let model = Model::humanoid();
    let mut rng = Rng(0x1A3E_771A);
    let gain = ControllerConfig::default().inertia_gain;
    let controller = |last_level| {
        let config = ControllerConfig {
            last_level,
            inertia_damping: 0.0,
            ..ControllerConfig::default()
        };
        BalanceController::new(&model, &feet(&model), DT, config).unwrap()
    };
    let (mut only3, mut all) = (controller(3), controller(4));
    // Level 3's rows are weighted 1/(M L^2) (Frobenius).
    let inertia_scale = moment_scale(&model).powi(2) / model.total_mass();
    let mut ws = Workspace::new(&model);
    for _ in 0..5 {
        let (q, base) = random_standing(&model, &mut rng);
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
            .unwrap()
            .rotational;
        let goal = ig + Matrix3::new(0.3, 0.05, 0.0, 0.05, -0.2, 0.02, 0.0, 0.02, 0.1) * 0.02 * ig.trace();
        let desired = DesiredMotion {
            com: Vector3::zeros(),
            com_velocity: Vector3::new(0.02, 0.0, 0.0),
            angular_momentum: Vector3::zeros(),
            crb_inertia: Some(goal),
            frame_motions: [None; MAX_FRAME_MOTIONS],
        };
        let target = (goal - ig) * gain;
        assert!(target.norm() / inertia_scale > 0.01, "a task worth testing");
        let mut rate_error = |c: &mut BalanceController| {
            let out = c
                .tick(&q, &base, &vec![0.0; model.nq()], &Twist::zeros(), &desired)
                .unwrap();
            assert!(out.levels[1] == LevelStatus::Solved && out.levels[2] != LevelStatus::Failed);
            let (qd, v0) = (out.joint_velocities.clone(), out.base_twist);
            let h = 1e-6;
            let mut at = |t: f64| {
                let qt: Vec<f64> = q.iter().zip(&qd).map(|(a, b)| a + t * b).collect();
                let bt = base * exp_se3(&(v0 * t));
                crb_inertia(&model, &mut ws, &qt, &bt, InertiaFrame::Centroidal)
                    .unwrap()
                    .rotational
            };
            let rate = (at(h) - at(-h)) / (2.0 * h);
            (rate - target).norm() / inertia_scale
        };
        let (e3, e4) = (rate_error(&mut only3), rate_error(&mut all));
        assert!(e3 < 1e-5, "level 3 alone misses its rate by {e3:e} (of M L^2 per s)");
        assert!(
            (e4 - e3).abs() < frozen_tolerance(6),
            "level 4 cost level 3 {e3:e} -> {e4:e}"
        );
    }
}

/// The body twist `J v` of `frame`, from its own Jacobian.
fn frame_twist(model: &Model, q: &[f64], base: &Se3, frame: usize, v: &[f64]) -> Vec<f64> {
    let mut ws = Workspace::new(model);
    let j = nalgebra::DMatrix::from_column_slice(
        6,
        model.nv(),
        frame_jacobian(model, &mut ws, q, base, frame).unwrap().as_slice(),
    );
    times(&j, 0..6, v)
}

#[test]
fn a_released_foot_follows_its_frame_motion_while_the_other_is_held() {
    let model = Model::humanoid();
    let [left, right] = feet(&model);
    let mut controller = BalanceController::new(&model, &[left, right], DT, ControllerConfig::default()).unwrap();
    let (q, base) = random_standing(&model, &mut Rng(0x57E9));
    let z = vec![0.0; model.nq()];
    controller.set_contact_active(1, false).unwrap();
    assert_eq!(controller.contact_active(), &[true, false]);
    let mut desired = DesiredMotion::at_rest(controller.com_at(&q, &base).unwrap());
    let (w, v) = (Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.05, 0.02, 0.1));
    let torso = model.frame_id("torso").unwrap();
    let w_torso = Vector3::new(-0.05, 0.08, 0.0);
    desired.frame_motions = [
        Some(FrameMotion {
            frame: right.frame,
            angular_velocity: Some(w),
            linear_velocity: Some(v),
        }),
        Some(FrameMotion {
            frame: torso,
            angular_velocity: Some(w_torso),
            linear_velocity: None,
        }),
    ];
    let out = controller.tick(&q, &base, &z, &Twist::zeros(), &desired).unwrap();
    let x = velocity(out);
    // The held foot does not move; the released one moves as asked (world
    // axes: its body twist is [R^T w; R^T v]), the torso turns as asked, and
    // the CoM stays put.
    let held = frame_twist(&model, &q, &base, left.frame, &x);
    assert!(held.iter().all(|e| e.abs() < 1e-9), "{held:?}");
    let mut ws = Workspace::new(&model);
    forward_kinematics(&model, &mut ws, &q, &base).unwrap();
    let r = frame_pose(&model, &ws, right.frame).rotation;
    let want: Vec<f64> = (r.transpose() * w)
        .iter()
        .chain((r.transpose() * v).iter())
        .copied()
        .collect();
    let got = frame_twist(&model, &q, &base, right.frame, &x);
    for (g, e) in got.iter().zip(&want) {
        assert!((g - e).abs() < SOLVER_TOL, "{got:?} against {want:?}");
    }
    let turn = frame_pose(&model, &ws, torso).rotation
        * Vector3::from_column_slice(&frame_twist(&model, &q, &base, torso, &x)[..3]);
    assert!((turn - w_torso).norm() < SOLVER_TOL, "torso {turn} against {w_torso}");
    let (ec, _) = level2_errors(&model, &q, &base, &x, &desired);
    assert!(ec < SOLVER_TOL, "CoM velocity {ec}");

    // Held again: both feet still, whatever the frame motion says (level 1 first).
    controller.set_contact_active(1, true).unwrap();
    let out = controller.tick(&q, &base, &z, &Twist::zeros(), &desired).unwrap();
    assert!(contact_residual(&model, &q, &base, &velocity(out)) < 1e-9);

    // Bad inputs: a contact out of range, an unknown frame, a NaN.
    assert!(matches!(
        controller.set_contact_active(2, false),
        Err(RmpError::InvalidInput(_))
    ));
    let foot = desired.frame_motions[0].unwrap();
    let mut bad = desired;
    bad.frame_motions[1] = Some(FrameMotion {
        frame: model.frames().len(),
        ..foot
    });
    assert!(matches!(
        controller.tick(&q, &base, &z, &Twist::zeros(), &bad),
        Err(RmpError::UnknownFrame(_))
    ));
    bad.frame_motions[1] = Some(FrameMotion {
        linear_velocity: Some(Vector3::new(0.0, f64::NAN, 0.0)),
        ..foot
    });
    assert!(matches!(
        controller.tick(&q, &base, &z, &Twist::zeros(), &bad),
        Err(RmpError::InvalidInput(_))
    ));
}
