//! Real-time safety: no algorithm allocates on the heap after
//! `Workspace::new` (a counting global allocator proves it).

// A global allocator is an `unsafe impl`: the one place the workspace's
// `unsafe_code = "deny"` gives way, to count allocations in tests.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use rmp_core::algorithm::*;
use rmp_core::{GeneralizedAcceleration, InertiaFrame, Model, RobotState, Se3, Twist, Workspace};

struct CountingAllocator;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.with(|n| n.set(n.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.with(|n| n.set(n.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// Heap allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> usize {
    ALLOCATIONS.with(|n| n.set(0));
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn the_counter_sees_allocations() {
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 64]))) >= 1);
}

#[test]
fn per_configuration_algorithms_do_not_allocate() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q: Vec<f64> = (0..model.nq()).map(|i| 0.1 * (i as f64).sin()).collect();
    let qdot: Vec<f64> = (0..model.nq()).map(|i| 0.2 * (i as f64).cos()).collect();
    let base = rmp_core::spatial::exp_se3(&Twist::new(0.1, 0.2, 0.3, 0.0, 0.1, 0.7));
    let v0 = Twist::new(0.1, -0.1, 0.2, 0.3, 0.0, -0.1);
    let sole = model.frame_id("left_sole").unwrap();
    let mut sink = 0.0;
    let n = allocations(|| {
        forward_kinematics(&model, &mut ws, &q, &base).unwrap();
        sink += frame_pose(&model, &ws, sole).translation.x;
        for frame in [InertiaFrame::World, InertiaFrame::Base, InertiaFrame::Centroidal] {
            sink += crb_inertia(&model, &mut ws, &q, &base, frame).unwrap().mass;
        }
        sink += center_of_mass(&model, &mut ws, &q, &base).unwrap().x;
        sink += frame_jacobian(&model, &mut ws, &q, &base, sole).unwrap()[(0, 0)];
        sink += com_jacobian(&model, &mut ws, &q, &base).unwrap()[(0, 0)];
        sink += centroidal_momentum_matrix(&model, &mut ws, &q, &base).unwrap()[(0, 0)];
        sink += mechanical_connection(&model, &mut ws, &q).unwrap()[(0, 0)];
        sink += spatial_momentum(
            &model,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &qdot,
                v0,
            },
        )
        .unwrap()[0];
        sink += equimomental_ellipsoid(&model, &mut ws, &q, &base).unwrap().semi_axes.x;
    });
    assert_eq!(n, 0, "heap allocations in the hot path");
    assert!(sink.is_finite());
}

#[test]
fn dynamics_do_not_allocate() {
    for kind in [rmp_core::BaseKind::Floating, rmp_core::BaseKind::Fixed] {
        let model = Model::humanoid().with_base_kind(kind);
        let mut ws = Workspace::new(&model);
        let n = model.nq();
        let q: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64).sin()).collect();
        let qdot: Vec<f64> = (0..n).map(|i| 0.2 * (i as f64).cos()).collect();
        let qddot: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 * 0.7).sin()).collect();
        let base = rmp_core::spatial::exp_se3(&Twist::new(0.05, 0.02, 0.3, 0.0, 0.1, 0.7));
        let v0 = Twist::new(0.1, -0.1, 0.2, 0.3, 0.0, -0.1);
        let gravity = nalgebra::Vector3::new(0.0, 0.0, -9.81);
        let state = RobotState {
            q: &q,
            base,
            qdot: &qdot,
            v0,
        };
        let acceleration = GeneralizedAcceleration {
            qddot: &qddot,
            a0: Twist::new(0.2, 0.1, -0.3, 0.1, 0.4, 0.2),
        };
        // The first call allocates the mass matrix (quadratic in n), once.
        let mut sink = mass_matrix(&model, &mut ws, &q, &base).unwrap()[(0, 0)];
        let count = allocations(|| {
            sink += mass_matrix(&model, &mut ws, &q, &base).unwrap()[(0, 0)];
            sink += bias_forces(&model, &mut ws, &state, &gravity).unwrap()[0];
            sink += inverse_dynamics(&model, &mut ws, &state, &acceleration, &gravity).unwrap()[0];
        });
        assert_eq!(count, 0, "heap allocations in the dynamics ({kind:?} base)");
        assert!(sink.is_finite());
    }
}

#[test]
fn the_rmp_reduction_does_not_allocate() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let n = model.nq();
    let q: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64).sin()).collect();
    let qdot: Vec<f64> = (0..n).map(|i| 0.2 * (i as f64).cos()).collect();
    let qddot: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 * 0.7).sin()).collect();
    let base = rmp_core::spatial::exp_se3(&Twist::new(0.05, 0.02, 0.3, 0.0, 0.1, 0.7));
    let (v0, a0) = (
        Twist::new(0.1, -0.1, 0.2, 0.3, 0.0, -0.1),
        Twist::new(0.2, 0.1, -0.3, 0.1, 0.4, 0.2),
    );
    let ground = Ground::default();
    let previous = rmp_state(
        &model,
        &mut ws,
        &q,
        &base,
        Some(&nalgebra::Vector3::zeros()),
        &ground,
        None,
    )
    .unwrap();
    let state = RobotState {
        q: &q,
        base,
        qdot: &qdot,
        v0,
    };
    let acceleration = GeneralizedAcceleration { qddot: &qddot, a0 };
    // Pulled down at 3 g: flight.
    let falling = GeneralizedAcceleration {
        qddot: &qddot,
        a0: Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, -30.0),
    };
    let mut sink = 0.0;
    let count = allocations(|| {
        sink += centroidal_momentum(&model, &mut ws, &state).unwrap()[0];
        sink += centroidal_momentum_rate(&model, &mut ws, &state, &acceleration).unwrap()[0];
        let c = center_of_pressure(&model, &mut ws, &state, &acceleration, &ground).unwrap();
        let s = rmp_state(&model, &mut ws, &q, &base, Some(&c.cop), &ground, Some(&previous)).unwrap();
        sink += s.coordinates().iter().sum::<f64>();
        sink += rmp_sample(&model, &mut ws, &state, &acceleration, &ground, Some(&previous))
            .unwrap()
            .state
            .theta;
        let s = rmp_state_with_velocity(&model, &mut ws, &state, Some(&c.cop), &ground, Some(&previous)).unwrap();
        sink += s.angular_velocity.unwrap().x + s.tilt.x + s.quaternion.w;
        // Flight is a state, not an error: no allocation either.
        let f = rmp_sample(&model, &mut ws, &state, &falling, &ground, Some(&previous)).unwrap();
        assert!(f.state.flight && f.contact.is_none());
        sink += f.state.quaternion.w;
        // Errors carry messages (allocated): only the success path is real-time.
    });
    assert_eq!(count, 0, "heap allocations in the RMP reduction");
    assert!(sink.is_finite());
}

#[test]
fn crb_inertia_jacobians_and_one_shaping_iteration_do_not_allocate() {
    use rmp_core::algorithm::crb_inertia_jacobian::*;
    use rmp_core::algorithm::shaping::*;
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut q = vec![0.0; model.nq()];
    for (joint, value) in [
        ("left_knee", 0.8),
        ("right_knee", 0.8),
        ("left_hip_pitch", -0.4),
        ("right_hip_pitch", -0.4),
    ] {
        q[model.joint_id(joint).unwrap()] = value;
    }
    let mut base = Se3::from_translation(nalgebra::Vector3::new(0.0, 0.0, 0.6));
    let contacts = [
        model.frame_id("left_sole").unwrap(),
        model.frame_id("right_sole").unwrap(),
    ];
    let target = ShapingTarget {
        inertia: None,
        com: Some(nalgebra::Vector3::new(-0.02, 0.0, 0.5)),
        frame: InertiaFrame::World,
        weights: None,
    };
    let mut shaper = InertiaShaper::new(
        &model,
        &target,
        ShapingOptions {
            contacts: contacts.to_vec(),
            ..Default::default()
        },
    )
    .unwrap();
    shaper.start(&model, &mut q, &mut base).unwrap();
    let mut sink = 0.0;
    let n = allocations(|| {
        for frame in [InertiaFrame::World, InertiaFrame::Centroidal, InertiaFrame::Base] {
            sink += crb_inertia_jacobian(&model, &mut ws, &q, &base, frame).unwrap()[(0, 0)];
            sink += crb_inertia_jacobian_with_contacts(&model, &mut ws, &q, &base, frame, &contacts).unwrap()[(0, 0)];
        }
        sink += contact_constraint(&model, &mut ws, &q, &base, &contacts).unwrap()[(0, 0)];
        sink += shaper.step(&model, &mut q, &mut base).unwrap().unwrap_or(0.0);
    });
    assert_eq!(n, 0, "heap allocations in the CRB inertia Jacobian or a shaping step");
    assert!(sink.is_finite());
}

/// Kinematics once, then every query of a control tick: none allocates.
#[test]
fn kinematics_once_queries_do_not_allocate() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q: Vec<f64> = (0..model.nq()).map(|i| 0.1 * (i as f64).sin()).collect();
    let base = rmp_core::spatial::exp_se3(&Twist::new(0.1, 0.2, 0.3, 0.0, 0.1, 0.7));
    let sole = model.frame_id("left_sole").unwrap();
    let tick = |ws: &mut Workspace| {
        forward_kinematics(&model, ws, &q, &base).unwrap();
        std::hint::black_box(center_of_mass_from_kinematics(&model, ws).unwrap());
        for frame in [InertiaFrame::World, InertiaFrame::Base, InertiaFrame::Centroidal] {
            std::hint::black_box(crb_inertia_from_kinematics(&model, ws, frame).unwrap());
        }
        std::hint::black_box(centroidal_momentum_matrix_from_kinematics(&model, ws).unwrap());
        std::hint::black_box(com_jacobian_from_kinematics(&model, ws).unwrap());
        std::hint::black_box(frame_jacobian_from_kinematics(&model, ws, sole).unwrap());
        std::hint::black_box(frame_pose(&model, ws, sole));
    };
    tick(&mut ws); // warm
    assert_eq!(allocations(|| tick(&mut ws)), 0);
}

/// The balance controller after its first tick. rmp's own part
/// (kinematics, Jacobians, QP data, bounds, the exact active-set solve of
/// each level, contact projection) and the regulator allocate nothing: this
/// tick's levels are all certified by the exact solve, so it allocates
/// nothing at all (a level that falls back to clarabel allocates inside
/// clarabel's `solve`, a few times per QP).
#[test]
fn balance_tick_does_not_allocate() {
    use rmp_control::{BalanceController, BalanceRegulator, Contact, ControllerConfig, RegulatorGains};
    let model = Model::humanoid();
    let feet = [
        Contact::surface(&model, "left_sole").unwrap(),
        Contact::surface(&model, "right_sole").unwrap(),
    ];
    let soles = [feet[0].frame, feet[1].frame];
    let q = vec![0.0; model.nq()];
    let qd = vec![0.0; model.nq()];
    let base = Se3::identity();
    let push = Twist::new(0.0, 0.0, 0.0, 0.3, 0.0, 0.0);
    let mut regulator = BalanceRegulator::new(&model, &soles, RegulatorGains::default()).unwrap();
    regulator.desired(&q, &base, &qd, &Twist::zeros()).unwrap();
    let desired = *regulator.desired(&q, &base, &qd, &push).unwrap();
    let n = allocations(|| {
        std::hint::black_box(regulator.desired(&q, &base, &qd, &push).unwrap());
    });
    assert_eq!(n, 0, "the regulator allocated");
    let per_tick = |last_level: usize| {
        let config = ControllerConfig {
            last_level,
            ..ControllerConfig::default()
        };
        let mut controller = BalanceController::new(&model, &feet, 0.002, config).unwrap();
        controller.tick(&q, &base, &qd, &push, &desired).unwrap();
        let counts: Vec<usize> = (0..5)
            .map(|_| {
                allocations(|| {
                    let out = controller.tick(&q, &base, &qd, &push, &desired).unwrap();
                    assert!(out.levels.iter().all(|l| *l != rmp_control::LevelStatus::Failed));
                })
            })
            .collect();
        assert!(counts.iter().all(|&c| c == counts[0]), "allocations vary: {counts:?}");
        counts[0]
    };
    let (one, two, three) = (per_tick(2), per_tick(3), per_tick(4));
    eprintln!("balance tick heap allocations: {one} (1 QP), {two} (2 QPs), {three} (3 QPs)");
    assert_eq!((one, two, three), (0, 0, 0));
}

/// A step's tick: one sole released, its twist and the torso's orientation
/// as frame motions at level 2. Also allocation-free after the first tick.
#[test]
fn balance_tick_with_a_swing_foot_does_not_allocate() {
    use nalgebra::Vector3;
    use rmp_control::{BalanceController, Contact, ControllerConfig, DesiredMotion, FrameMotion};
    let model = Model::humanoid();
    let feet = [
        Contact::surface(&model, "left_sole").unwrap(),
        Contact::surface(&model, "right_sole").unwrap(),
    ];
    let (q, qd, base) = (vec![0.0; model.nq()], vec![0.0; model.nq()], Se3::identity());
    let mut controller = BalanceController::new(&model, &feet, 0.002, ControllerConfig::default()).unwrap();
    controller.set_contact_active(1, false).unwrap();
    let mut desired = DesiredMotion::at_rest(controller.com_at(&q, &base).unwrap());
    desired.frame_motions = [
        Some(FrameMotion {
            frame: feet[1].frame,
            angular_velocity: Some(Vector3::zeros()),
            linear_velocity: Some(Vector3::new(0.2, 0.0, 0.1)),
        }),
        Some(FrameMotion {
            frame: model.frame_id("torso").unwrap(),
            angular_velocity: Some(Vector3::new(0.0, -0.1, 0.0)),
            linear_velocity: None,
        }),
    ];
    controller.tick(&q, &base, &qd, &Twist::zeros(), &desired).unwrap();
    let n = allocations(|| {
        let out = controller.tick(&q, &base, &qd, &Twist::zeros(), &desired).unwrap();
        assert!(out.levels.iter().all(|l| *l != rmp_control::LevelStatus::Failed));
    });
    assert_eq!(n, 0, "a swing tick allocated");
}

/// The step planner's ticks (standing, starting a step, re-planning it,
/// landing) and the swing's samples allocate nothing.
#[test]
fn step_planner_ticks_do_not_allocate() {
    use nalgebra::Vector3;
    use rmp_control::config::{FootConfig, StepConfig, StepParams};
    use rmp_control::planner::{CentroidalState, FootState, MeasuredState, StepPlanner};
    let sole = vec![[0.12, 0.03], [-0.05, 0.03], [-0.05, -0.03], [0.12, -0.03]];
    let config = StepConfig {
        left: FootConfig {
            frame: "left_sole".into(),
            sole: sole.clone(),
        },
        right: FootConfig {
            frame: "right_sole".into(),
            sole,
        },
        mass: 35.0,
        leg_length: 0.7,
        gravity: 9.81,
        params: StepParams::default(),
    };
    let mut planner = StepPlanner::new(&config).unwrap();
    let foot = |y: f64| FootState {
        position: Vector3::new(0.0, y, 0.0),
        yaw: 0.0,
        vertical_speed: 0.0,
        contact: None,
    };
    let mut state = MeasuredState {
        centroidal: CentroidalState {
            com: Vector3::new(0.0, 0.0, 0.7),
            com_velocity: Vector3::zeros(),
            angular_momentum: Vector3::new(0.5, -1.0, 0.0),
        },
        feet: [foot(0.12), foot(-0.12)],
    };
    let n = allocations(|| {
        for tick in 0..200 {
            state.centroidal.com_velocity.x = if tick < 10 { 0.0 } else { 0.8 };
            planner.update(&state, 0.002);
            if let Some(swing) = planner.swing() {
                std::hint::black_box(swing.trajectory.sample(swing.elapsed));
            }
        }
    });
    assert!(planner.steps_taken() >= 1);
    assert_eq!(n, 0, "a step planner tick allocated");
}

#[test]
fn torque_qp_solve_does_not_allocate() {
    use nalgebra::Vector3;
    use rmp_control::{ContactShape, TorqueContact, TorqueQp, TorqueQpParams, TorqueState, TorqueTargets};
    let model = Model::humanoid();
    let contacts: Vec<TorqueContact> = ["left_sole", "right_sole"]
        .iter()
        .map(|name| TorqueContact {
            frame: model.frame_id(name).unwrap(),
            shape: ContactShape::Rectangle {
                half_length: 0.1,
                half_width: 0.05,
            },
            friction: 0.7,
            min_normal_force: 5.0,
        })
        .collect();
    let mut qp = TorqueQp::new(&model, &contacts, TorqueQpParams::default()).unwrap();
    let q: Vec<f64> = (0..model.nq()).map(|i| 0.1 * (i as f64).sin()).collect();
    let qdot: Vec<f64> = (0..model.nq()).map(|i| 0.2 * (i as f64).cos()).collect();
    let base = rmp_core::spatial::exp_se3(&Twist::new(0.05, -0.02, 0.1, 0.0, 0.0, 0.7));
    let v0 = Twist::new(0.1, -0.1, 0.2, 0.3, 0.0, -0.1);
    let state = TorqueState {
        q: &q,
        base: &base,
        qdot: &qdot,
        v0: &v0,
    };
    let nominal = vec![0.0; model.nq()];
    let targets = TorqueTargets {
        com_acceleration: Vector3::new(0.5, -0.2, 0.0),
        angular_momentum_rate: Vector3::zeros(),
        nominal_q: &nominal,
        frames: &[],
    };
    qp.solve(&state, &targets).unwrap(); // sizes rmp-core's mass-matrix buffer
    let n = allocations(|| {
        qp.solve(&state, &targets).unwrap();
    });
    assert_eq!(n, 0, "a torque QP solve allocated {n} times");
}

/// The whole torque-level loop (planner, regulator, hierarchy, torque QP):
/// standing, then pushed into a step (the start, the swing ticks, a landing).
#[test]
fn torque_balance_ticks_do_not_allocate() {
    use rmp_control::config::{FootConfig, StepConfig, StepParams};
    use rmp_control::planner::PlannerEvent;
    use rmp_control::{TorqueBalanceController, TorqueBalanceSettings, TorqueState, UprightTask};
    let model = Model::humanoid();
    let (q, base, qd) = (vec![0.0; model.nq()], Se3::identity(), vec![0.0; model.nq()]);
    let sole = vec![[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]];
    let foot = |frame: &str| FootConfig {
        frame: frame.into(),
        sole: sole.clone(),
    };
    let config = StepConfig::from_model(
        &model,
        &q,
        &base,
        foot("left_sole"),
        foot("right_sole"),
        StepParams::default(),
    )
    .unwrap();
    // with the upright task on the chest: every task of a tick is counted
    let settings = TorqueBalanceSettings {
        upright: Some(UprightTask::new("chest")),
        ..TorqueBalanceSettings::default()
    };
    let mut controller = TorqueBalanceController::new(&model, &config, settings).unwrap();
    let dt = controller.settings().dt;
    let rest = Twist::zeros();
    let push = Twist::new(0.0, 0.0, 0.0, 0.5, 0.0, 0.0);
    let tick = |c: &mut TorqueBalanceController, k: usize, v0: &Twist| {
        let state = TorqueState {
            q: &q,
            base: &base,
            qdot: &qd,
            v0,
        };
        c.tick(k as f64 * dt, &state).unwrap();
        c.last_event()
    };
    tick(&mut controller, 0, &rest); // the regulator's nominal state, the solvers' first calls
    let mut events = Vec::with_capacity(400);
    let n = allocations(|| {
        for k in 1..400 {
            let v0 = if k < 5 { rest } else { push };
            events.push(tick(&mut controller, k, &v0));
        }
    });
    assert!(
        events.iter().any(|e| matches!(e, PlannerEvent::Started(_))),
        "no step started"
    );
    assert!(
        events.iter().any(|e| matches!(e, PlannerEvent::Landed(_))),
        "no landing"
    );
    assert_eq!(n, 0, "torque balance ticks allocated {n} times");
}

#[test]
fn the_batch_calls_do_not_allocate_after_the_batch_workspace() {
    use rmp_core::batch::*;
    let model = Model::humanoid();
    let (nq, max) = (model.nq(), 64);
    let mut batch = BatchWorkspace::new(&model, max);
    let qs: Vec<f64> = (0..max * nq).map(|i| 0.1 * (i as f64 * 0.37).sin()).collect();
    let rates: Vec<f64> = (0..max * model.nqdot())
        .map(|i| 0.2 * (i as f64 * 0.11).cos())
        .collect();
    let bases: Vec<Se3> = (0..max)
        .map(|k| rmp_core::spatial::exp_se3(&Twist::new(0.05, 0.02, 0.01 * k as f64, 0.0, 0.1, 0.7)))
        .collect();
    let twists = vec![Twist::new(0.1, -0.1, 0.2, 0.3, 0.0, -0.1); max];
    let ground = Ground::default();
    let mut sink = 0.0;
    // Full chunks and a remainder; a sequence and independent samples.
    for n in [max, 13] {
        let (q, b) = (&qs[..n * nq], &bases[..n]);
        let motion = BatchMotion {
            q,
            bases: b,
            qdot: &rates[..n * model.nqdot()],
            v0: &twists[..n],
            qddot: &rates[..n * model.nqdot()],
            a0: &twists[..n],
        };
        let count = allocations(|| {
            forward_kinematics_batch(&model, &mut batch, q, b).unwrap();
            sink += batch.world_from_body(n - 1, 5).translation.x;
            sink += center_of_mass_batch(&model, &mut batch, q, b).unwrap()[n - 1].z;
            for frame in [InertiaFrame::World, InertiaFrame::Base, InertiaFrame::Centroidal] {
                sink += crb_inertia_batch(&model, &mut batch, q, b, frame).unwrap()[0].rotational[(0, 0)];
            }
            for continuity in [Continuity::Independent, Continuity::Sequence(None)] {
                let samples = rmp_sample_batch(&model, &mut batch, &motion, &ground, continuity).unwrap();
                sink += samples[n - 1].state.quaternion.w;
            }
        });
        assert_eq!(count, 0, "heap allocations in the batch calls (N = {n})");
    }
    assert!(sink.is_finite());
}
