//! The whole torque-level loop's inputs: a missing foot frame, a non-convex
//! sole, negative gains, a NaN state and a stale state each give a typed
//! error naming the problem (never a panic, never a NaN torque), and the
//! controller ticks on afterwards.

use nalgebra::Vector3;
use rmp_control::config::{ConfigError, FootConfig, StepConfig, StepParams};
use rmp_control::{
    TorqueBalanceController, TorqueBalanceError, TorqueBalanceSettings, TorqueQpError, TorqueState, UprightTask,
};
use rmp_core::algorithm::{forward_kinematics, frame_jacobian, frame_pose};
use rmp_core::spatial::log_so3;
use rmp_core::{Model, Se3, Twist, Workspace};

fn sole() -> Vec<[f64; 2]> {
    vec![[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]]
}

fn foot(frame: &str) -> FootConfig {
    FootConfig {
        frame: frame.into(),
        sole: sole(),
    }
}

fn config(model: &Model) -> StepConfig {
    let q = vec![0.0; model.nq()];
    StepConfig::from_model(
        model,
        &q,
        &Se3::identity(),
        foot("left_sole"),
        foot("right_sole"),
        StepParams::default(),
    )
    .unwrap()
}

fn controller(model: &Model) -> TorqueBalanceController {
    TorqueBalanceController::new(model, &config(model), TorqueBalanceSettings::default()).unwrap()
}

#[test]
fn a_missing_foot_frame_is_named() {
    let model = Model::humanoid();
    let mut config = config(&model);
    config.right.frame = "right_toe".into();
    let err = TorqueBalanceController::new(&model, &config, TorqueBalanceSettings::default())
        .err()
        .unwrap();
    assert_eq!(
        err,
        TorqueBalanceError::Config(ConfigError::MissingFrame("right_toe".into()))
    );
    assert!(err.to_string().contains("right_toe"), "{err}");
}

#[test]
fn a_non_convex_or_off_centre_sole_is_an_error() {
    let model = Model::humanoid();
    let mut config = config(&model);
    config.left.sole = vec![[0.1, 0.05], [0.0, 0.0], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]];
    let err = TorqueBalanceController::new(&model, &config, TorqueBalanceSettings::default())
        .err()
        .unwrap();
    assert_eq!(
        err,
        TorqueBalanceError::Config(ConfigError::NonConvexSole("left_sole".into()))
    );
    // A convex sole that does not contain the foot frame's origin.
    config.left.sole = vec![[0.2, 0.05], [0.1, 0.05], [0.1, -0.05], [0.2, -0.05]];
    let err = TorqueBalanceController::new(&model, &config, TorqueBalanceSettings::default())
        .err()
        .unwrap();
    assert!(
        matches!(err, TorqueBalanceError::Setting(ref m) if m.contains("left_sole") && m.contains("origin")),
        "{err}"
    );
}

#[test]
fn negative_gains_are_named_wherever_they_are() {
    let model = Model::humanoid();
    let base = TorqueBalanceSettings::default();
    let cases: Vec<(TorqueBalanceSettings, &str)> = vec![
        (
            TorqueBalanceSettings {
                hierarchy: rmp_control::ControllerConfig {
                    inertia_gain: -2.0,
                    ..base.hierarchy.clone()
                },
                ..base.clone()
            },
            "inertia_gain",
        ),
        (
            TorqueBalanceSettings {
                regulator: rmp_control::RegulatorGains {
                    capture_point_gain: -3.0,
                    ..base.regulator.clone()
                },
                ..base.clone()
            },
            "capture_point_gain",
        ),
        (
            TorqueBalanceSettings {
                qp: rmp_control::TorqueQpParams {
                    posture_stiffness: -100.0,
                    ..base.qp.clone()
                },
                ..base.clone()
            },
            "posture_stiffness",
        ),
        (
            TorqueBalanceSettings {
                swing_weight: -1.0,
                ..base.clone()
            },
            "swing_weight",
        ),
        (
            TorqueBalanceSettings {
                dt: -0.001,
                ..base.clone()
            },
            "dt",
        ),
    ];
    for (settings, name) in cases {
        let err = TorqueBalanceController::new(&model, &config(&model), settings)
            .err()
            .unwrap();
        assert!(err.to_string().contains(name), "{name}: {err}");
    }
    // A stepping gain, in the configuration.
    let mut config = config(&model);
    config.params.swing_kp = -1.0;
    let err = TorqueBalanceController::new(&model, &config, base).err().unwrap();
    assert!(
        matches!(err, TorqueBalanceError::Config(ConfigError::OutOfRange { ref name, .. }) if name == "swing_kp"),
        "{err}"
    );
}

#[test]
fn a_nan_or_short_state_is_an_error_naming_it_and_the_next_tick_is_fine() {
    let model = Model::humanoid();
    let mut controller = controller(&model);
    let n = model.nq();
    let (q, qd, base, v0) = (vec![0.0; n], vec![0.0; n], Se3::identity(), Twist::zeros());
    let mut time = 0.0;
    let mut bad_q = q.clone();
    bad_q[3] = f64::NAN;
    let mut bad_qd = qd.clone();
    bad_qd[7] = f64::NAN;
    let bad_v0 = Twist::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0);
    let bad_base = Se3::from_translation(nalgebra::Vector3::new(0.0, f64::INFINITY, 0.0));
    let short = vec![0.0; n - 1];
    let cases: [(TorqueState<'_>, &str); 5] = [
        (
            TorqueState {
                q: &bad_q,
                base: &base,
                qdot: &qd,
                v0: &v0,
            },
            "q",
        ),
        (
            TorqueState {
                q: &q,
                base: &base,
                qdot: &bad_qd,
                v0: &v0,
            },
            "qdot",
        ),
        (
            TorqueState {
                q: &q,
                base: &base,
                qdot: &qd,
                v0: &bad_v0,
            },
            "v0",
        ),
        (
            TorqueState {
                q: &q,
                base: &bad_base,
                qdot: &qd,
                v0: &v0,
            },
            "base",
        ),
        (
            TorqueState {
                q: &short,
                base: &base,
                qdot: &qd,
                v0: &v0,
            },
            "q",
        ),
    ];
    for (state, name) in cases {
        let err = controller.tick(time, &state).err().unwrap();
        assert!(matches!(err, TorqueBalanceError::Rmp(_)), "{name}: {err}");
        assert!(err.to_string().contains(name), "{name}: {err}");
        time += 0.001;
    }
    let state = TorqueState {
        q: &q,
        base: &base,
        qdot: &qd,
        v0: &v0,
    };
    let tau = controller.tick(time, &state).unwrap().tau.clone();
    assert!(tau.iter().all(|t| t.is_finite()));
}

#[test]
fn a_stale_state_is_refused() {
    let model = Model::humanoid();
    let mut controller = controller(&model);
    let n = model.nq();
    let (q, qd, base, v0) = (vec![0.0; n], vec![0.0; n], Se3::identity(), Twist::zeros());
    let state = TorqueState {
        q: &q,
        base: &base,
        qdot: &qd,
        v0: &v0,
    };
    controller.tick(1.0, &state).unwrap();
    for time in [1.0, 0.999, f64::NAN] {
        let err = controller.tick(time, &state).err().unwrap();
        assert!(
            matches!(err, TorqueBalanceError::StaleState { previous, .. } if previous == 1.0),
            "{err}"
        );
        assert!(err.to_string().contains("stale"), "{err}");
    }
    let tau = controller.tick(1.001, &state).unwrap().tau.clone();
    assert!(tau.iter().all(|t| t.is_finite()));
}

#[test]
fn an_impossible_load_is_a_qp_error_not_a_nan_torque() {
    let model = Model::humanoid();
    let settings = TorqueBalanceSettings {
        min_normal_force: 1e5, // more than the robot weighs on each foot
        ..TorqueBalanceSettings::default()
    };
    let mut controller = TorqueBalanceController::new(&model, &config(&model), settings).unwrap();
    let n = model.nq();
    let (q, qd, base, v0) = (vec![0.0; n], vec![0.0; n], Se3::identity(), Twist::zeros());
    let state = TorqueState {
        q: &q,
        base: &base,
        qdot: &qd,
        v0: &v0,
    };
    let err = controller.tick(0.0, &state).err().unwrap();
    assert_eq!(err, TorqueBalanceError::Qp(TorqueQpError::Infeasible), "{err}");
}

/// The chest's world angular acceleration in the QP's solution at `q1`
/// (zero velocity, so `J nu_dot`), after a first tick at `q0` that records
/// the upright task's reference; and the rotation back to that reference.
fn torso_acceleration(
    model: &Model,
    settings: TorqueBalanceSettings,
    q0: &[f64],
    q1: &[f64],
) -> (Vector3<f64>, Vector3<f64>) {
    let (qd, v0, base) = (vec![0.0; model.nq()], Twist::zeros(), Se3::identity());
    let mut c = TorqueBalanceController::new(model, &config(model), settings).unwrap();
    let state = |q| TorqueState {
        q,
        base: &base,
        qdot: &qd,
        v0: &v0,
    };
    c.tick(0.0, &state(q0)).unwrap();
    let nu_dot = c.tick(0.001, &state(q1)).unwrap().nu_dot.clone();
    let chest = model.frame_id("chest").unwrap();
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, q0, &base).unwrap();
    let r0 = frame_pose(model, &ws, chest).rotation;
    let jacobian = frame_jacobian(model, &mut ws, q1, &base, chest).unwrap().clone();
    let r1 = frame_pose(model, &ws, chest).rotation;
    let body = jacobian * nu_dot;
    (r1 * body.fixed_rows::<3>(0), log_so3(&(r0 * r1.transpose())))
}

/// The upright task turns a tilted upper body back toward its first tick's
/// orientation: with the waist pitched 0.15 rad between two ticks (the feet
/// unchanged), the QP's chest angular acceleration points back along the
/// tilt and is closer to the task's law `k_p log(R_0 R^T)` than without the
/// task; a negative stiffness and an unknown frame are named.
#[test]
fn the_upright_task_turns_a_tilted_chest_back() {
    let model = Model::humanoid();
    let q0 = vec![0.0; model.nq()];
    let mut q1 = q0.clone();
    let waist = model.joint_names().position(|n| n == "waist_pitch").unwrap();
    q1[waist] = 0.15;
    let upright = UprightTask::new("chest");
    let with = TorqueBalanceSettings {
        upright: Some(upright.clone()),
        ..TorqueBalanceSettings::default()
    };
    let (with_task, back) = torso_acceleration(&model, with, &q0, &q1);
    let (without_task, _) = torso_acceleration(&model, TorqueBalanceSettings::default(), &q0, &q1);
    let omega0 = config(&model).resolve().unwrap().omega0;
    let law = upright.stiffness * omega0 * omega0 * back;
    assert!(back.norm() > 0.1, "the tilt {back}");
    assert!(with_task.dot(&back) > 0.0, "{with_task} against {back}");
    assert!(
        (with_task - law).norm() < (without_task - law).norm(),
        "with the task {with_task}, without {without_task}, the law {law}"
    );
    for (task, needle) in [
        (
            UprightTask {
                stiffness: -1.0,
                ..upright.clone()
            },
            "upright stiffness = -1",
        ),
        (UprightTask::new("no_such_frame"), "no_such_frame"),
    ] {
        let settings = TorqueBalanceSettings {
            upright: Some(task),
            ..TorqueBalanceSettings::default()
        };
        let err = TorqueBalanceController::new(&model, &config(&model), settings)
            .err()
            .expect("refused");
        assert!(err.to_string().contains(needle), "{err}");
    }
}

/// The settings in TOML: written and read back equal (a hierarchy with
/// per-joint velocity limits and an upright frame included); a partial file
/// takes the defaults for what it leaves out; a misspelt field is refused
/// naming it; a value out of range parses and the controller refuses it.
#[test]
fn settings_read_and_write_toml() {
    let model = Model::humanoid();
    let mut settings = TorqueBalanceSettings {
        upright: Some(UprightTask::new("chest")),
        ..TorqueBalanceSettings::default()
    };
    settings.hierarchy.velocity_limits = Some(vec![4.0; model.nq()]);
    settings.qp.gravity = Vector3::new(0.0, 0.0, -9.80665);
    let text = settings.to_toml().unwrap();
    assert!(
        text.contains("[regulator]") && text.contains("[qp]") && text.contains("[upright]"),
        "{text}"
    );
    assert_eq!(TorqueBalanceSettings::from_toml(&text).unwrap(), settings);

    let partial = "dt = 0.002\nstepping = false\n[regulator]\nhorizon = 0.1\n[upright]\nframe = \"chest\"\n";
    let read = TorqueBalanceSettings::from_toml(partial).unwrap();
    let defaults = TorqueBalanceSettings::default();
    assert_eq!((read.dt, read.stepping, read.regulator.horizon), (0.002, false, 0.1));
    assert_eq!(read.regulator.capture_point_gain, defaults.regulator.capture_point_gain);
    assert_eq!(
        (read.qp.clone(), read.friction),
        (defaults.qp.clone(), defaults.friction)
    );
    assert_eq!(read.upright, Some(UprightTask::new("chest")));

    let err = TorqueBalanceSettings::from_toml("[qp]\ncom_wieght = 1.0\n").unwrap_err();
    assert!(err.to_string().contains("com_wieght"), "{err}");
    let err = TorqueBalanceSettings::from_toml("[upright]\nstiffness = 7.0\n").unwrap_err();
    assert!(err.to_string().contains("frame"), "{err}");

    let negative = TorqueBalanceSettings::from_toml("swing_weight = -1.0\n").unwrap();
    let err = TorqueBalanceController::new(&model, &config(&model), negative)
        .err()
        .unwrap();
    assert!(err.to_string().contains("swing_weight"), "{err}");
}

/// A capture step lowers the CoM by `StepParams::swing_drop` while it
/// swings: at the state whose 0.8 m/s forward CoM starts a capture step, the
/// desired CoM is `drop` lower and its commanded vertical velocity `K_z drop
/// horizon` lower than the same controller's with no drop (the horizontal
/// command the same).
#[test]
fn a_capture_step_lowers_the_com_while_it_swings() {
    use rmp_control::planner::{PlannerEvent, StepKind};
    let model = Model::humanoid();
    let (q, base, qd) = (vec![0.0; model.nq()], Se3::identity(), vec![0.0; model.nq()]);
    let v0 = Twist::new(0.0, 0.0, 0.0, 0.8, 0.0, 0.0);
    let state = TorqueState {
        q: &q,
        base: &base,
        qdot: &qd,
        v0: &v0,
    };
    let mut desired = Vec::new();
    for drop in [StepParams::default().swing_drop, 0.0] {
        let params = StepParams {
            swing_drop: drop,
            ..StepParams::default()
        };
        let config = StepConfig::from_model(&model, &q, &base, foot("left_sole"), foot("right_sole"), params).unwrap();
        let mut controller = TorqueBalanceController::new(&model, &config, TorqueBalanceSettings::default()).unwrap();
        controller.tick(0.0, &state).unwrap();
        assert!(
            matches!(controller.last_event(), PlannerEvent::Started(s) if s.kind == StepKind::Capture),
            "{:?}",
            controller.last_event()
        );
        controller.tick(controller.settings().dt, &state).unwrap();
        assert!(controller.planner().swing().is_some());
        desired.push((*controller.desired(), config.resolve().unwrap().swing_drop));
    }
    let [(with_drop, drop), (without, _)] = desired[..] else {
        unreachable!()
    };
    let gains = TorqueBalanceSettings::default().regulator;
    assert!(drop > 0.03, "the default drop {drop} m");
    assert!((without.com.z - with_drop.com.z - drop).abs() < 1e-12);
    let velocity = without.com_velocity.z - with_drop.com_velocity.z;
    let expected = gains.height_stiffness * drop * gains.horizon;
    assert!((velocity - expected).abs() < 1e-12, "{velocity} vs {expected}");
    assert_eq!(with_drop.com_velocity.xy(), without.com_velocity.xy());
}

/// The velocity hierarchy of the torque-level loop bounds each joint by the
/// robot file's velocity limit (the shipped humanoid's URDF), unless the
/// settings give per-joint limits.
#[test]
fn the_hierarchy_takes_the_files_velocity_limits() {
    let model = Model::humanoid();
    let file: Vec<f64> = model.joints().iter().map(|j| j.velocity).collect();
    assert!(file.iter().all(|v| v.is_finite() && *v > 0.0), "{file:?}");
    let controller = controller(&model);
    assert_eq!(
        controller.hierarchy().config().velocity_limits.as_deref(),
        Some(&file[..])
    );
    let given = vec![2.0; model.nq()];
    let mut settings = TorqueBalanceSettings::default();
    settings.hierarchy.velocity_limits = Some(given.clone());
    let controller = TorqueBalanceController::new(&model, &config(&model), settings).unwrap();
    assert_eq!(
        controller.hierarchy().config().velocity_limits.as_deref(),
        Some(&given[..])
    );
}
