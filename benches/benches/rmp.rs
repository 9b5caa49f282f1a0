//! Criterion benchmarks of rmp: a group per algorithm, an id per model
//! (`humanoid`, plus the file stem of every URDF in `RMP_BENCH_URDFS`).
//! Each iteration takes the next of a fixed, seeded set of random
//! configurations (see `rmp_benches::random_configs`).
//!
//! `cargo bench --bench rmp` runs everything; `cargo bench --bench rmp -- crb_inertia/`
//! one group. Measurement and warm-up times are kept short (2 s and 1 s per
//! benchmark) so that the whole run takes a few minutes.

use std::hint::black_box;
use std::time::Duration;

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BenchmarkGroup, Criterion};
use nalgebra::Vector3;
use rmp_benches::{cases, Case};
use rmp_core::algorithm::crb_inertia_jacobian::{crb_inertia_jacobian, crb_inertia_jacobian_with_contacts};
use rmp_core::algorithm::shaping::{InertiaShaper, ShapingOptions, ShapingTarget};
use rmp_core::algorithm::{
    bias_forces, center_of_mass, centroidal_momentum_matrix, com_jacobian, crb_inertia, forward_kinematics,
    mass_matrix, InertiaFrame,
};
use rmp_core::{GeneralizedAcceleration, RobotState, Se3, Workspace};

fn group<'a>(c: &'a mut Criterion, name: &str) -> BenchmarkGroup<'a, WallTime> {
    let mut g = c.benchmark_group(name);
    g.measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_secs(1));
    g
}

/// Benchmarks `f(case, workspace, config index)` for every case in a group.
fn per_config(c: &mut Criterion, cases: &[Case], name: &str, mut f: impl FnMut(&Case, &mut Workspace, usize)) {
    let mut g = group(c, name);
    for case in cases {
        let mut ws = Workspace::new(&case.model);
        let mut i = 0usize;
        g.bench_function(case.id.as_str(), |b| {
            b.iter(|| {
                f(case, &mut ws, i % case.configs.len());
                i += 1;
            })
        });
    }
    g.finish();
}

fn benches(c: &mut Criterion) {
    let cases = cases();

    per_config(c, &cases, "forward_kinematics", |case, ws, i| {
        let cfg = &case.configs[i];
        forward_kinematics(&case.model, ws, black_box(&cfg.q), black_box(&cfg.base)).unwrap();
        black_box(&ws.world_from_body);
    });

    // The sines and cosines of all joint angles: one libm call per joint
    // against the batch kernel (`rmp_core::trig`).
    let mut g = group(c, "sin_cos");
    for case in &cases {
        let (mut s, mut co) = (vec![0.0; case.model.nq()], vec![0.0; case.model.nq()]);
        let mut i = 0usize;
        g.bench_function(format!("{}/libm", case.id), |b| {
            b.iter(|| {
                for (k, x) in black_box(&case.configs[i % case.configs.len()].q).iter().enumerate() {
                    (s[k], co[k]) = x.sin_cos();
                }
                i += 1;
                black_box((&s, &co));
            })
        });
        g.bench_function(format!("{}/batch", case.id), |b| {
            b.iter(|| {
                rmp_core::trig::sin_cos(black_box(&case.configs[i % case.configs.len()].q), &mut s, &mut co);
                i += 1;
                black_box((&s, &co));
            })
        });
    }
    g.finish();

    // FK + centroidal CRB inertia + CoM: the centroidal inertia is computed
    // from the world inertia, so one call yields both (the CoM is the world
    // inertia's first moment over the mass; `center_of_mass` alone is below).
    per_config(c, &cases, "crb_inertia", |case, ws, i| {
        let cfg = &case.configs[i];
        let ig = crb_inertia(
            &case.model,
            ws,
            black_box(&cfg.q),
            black_box(&cfg.base),
            InertiaFrame::Centroidal,
        )
        .unwrap();
        black_box(ig);
    });

    batch_groups(c, &cases);

    per_config(c, &cases, "center_of_mass", |case, ws, i| {
        let cfg = &case.configs[i];
        black_box(center_of_mass(&case.model, ws, black_box(&cfg.q), black_box(&cfg.base)).unwrap());
    });

    per_config(c, &cases, "centroidal_momentum_matrix", |case, ws, i| {
        let cfg = &case.configs[i];
        black_box(centroidal_momentum_matrix(&case.model, ws, black_box(&cfg.q), black_box(&cfg.base)).unwrap());
    });

    per_config(c, &cases, "com_jacobian", |case, ws, i| {
        let cfg = &case.configs[i];
        black_box(com_jacobian(&case.model, ws, black_box(&cfg.q), black_box(&cfg.base)).unwrap());
    });

    per_config(c, &cases, "mass_matrix", |case, ws, i| {
        let cfg = &case.configs[i];
        black_box(mass_matrix(&case.model, ws, black_box(&cfg.q), black_box(&cfg.base)).unwrap());
    });

    // Joint rates: the next configuration's joint vector (any finite values do).
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let v0 = rmp_core::Twist::new(0.1, -0.2, 0.3, 0.4, -0.1, 0.2);
    per_config(c, &cases, "bias_forces", |case, ws, i| {
        let cfg = &case.configs[i];
        let qdot = &case.configs[(i + 1) % case.configs.len()].q;
        black_box(
            bias_forces(
                &case.model,
                ws,
                &RobotState {
                    q: black_box(&cfg.q),
                    base: black_box(cfg.base),
                    qdot: black_box(qdot),
                    v0,
                },
                &gravity,
            )
            .unwrap(),
        );
    });

    per_config(c, &cases, "crb_inertia_jacobian", |case, ws, i| {
        let cfg = &case.configs[i];
        black_box(
            crb_inertia_jacobian(
                &case.model,
                ws,
                black_box(&cfg.q),
                black_box(&cfg.base),
                InertiaFrame::World,
            )
            .unwrap(),
        );
    });

    let with_soles: Vec<&Case> = cases.iter().filter(|c| c.soles.is_some()).collect();
    for case in cases.iter().filter(|c| c.soles.is_none()) {
        eprintln!(
            "rmp benches: {} has no recognizable sole frames; skipping the contact groups",
            case.id
        );
    }

    {
        let mut g = group(c, "crb_inertia_jacobian_double_support");
        for case in &with_soles {
            let soles = case.soles.unwrap_or_default();
            let mut ws = Workspace::new(&case.model);
            let mut i = 0usize;
            g.bench_function(case.id.as_str(), |b| {
                b.iter(|| {
                    let cfg = &case.configs[i % case.configs.len()];
                    i += 1;
                    let j = crb_inertia_jacobian_with_contacts(
                        &case.model,
                        &mut ws,
                        black_box(&cfg.q),
                        black_box(&cfg.base),
                        InertiaFrame::World,
                        &soles,
                    );
                    black_box(j.unwrap());
                })
            });
        }
        g.finish();
    }

    {
        // One damped least-squares iteration of inertia shaping with both soles
        // held, towards a CoM 2 cm forward and 3 cm lower; `start` runs once,
        // every iteration steps from the same started state.
        let mut g = group(c, "shaping_step");
        for case in &with_soles {
            let soles = case.soles.unwrap_or_default();
            let model = &case.model;
            let mut q0: Vec<f64> = model.joints().iter().map(|j| 0.0f64.clamp(j.lower, j.upper)).collect();
            let mut base0 = Se3::identity();
            let mut ws = Workspace::new(model);
            let com = center_of_mass(model, &mut ws, &q0, &base0).unwrap();
            let target = ShapingTarget {
                inertia: None,
                com: Some(com + Vector3::new(0.02, 0.0, -0.03)),
                frame: InertiaFrame::Centroidal,
                weights: None,
            };
            let options = ShapingOptions {
                contacts: soles.to_vec(),
                ..ShapingOptions::default()
            };
            let mut shaper = InertiaShaper::new(model, &target, options).unwrap();
            shaper.start(model, &mut q0, &mut base0).unwrap();
            let (mut q, mut base) = (q0.clone(), base0);
            g.bench_function(case.id.as_str(), |b| {
                b.iter(|| {
                    q.copy_from_slice(&q0);
                    base = base0;
                    black_box(shaper.step(model, &mut q, &mut base).unwrap());
                })
            });
        }
        g.finish();
    }

    balance_tick(c, &with_soles);
    balance_tick_swing(c, &with_soles);
    balance_tick_torque(c, &with_soles);
    reduce_mcap(c);
}

/// The batch calls (`rmp_core::batch`): each iteration evaluates the case's
/// 64 configurations, by one batch call (id `<model>`) and by the single
/// call in a loop (id `loop/<model>`), so that the ratio of the two is
/// measured in one run; throughput in configurations.
fn batch_groups(c: &mut Criterion, cases: &[Case]) {
    use rmp_core::algorithm::{rmp_sample, Ground};
    use rmp_core::batch::{
        crb_inertia_batch, forward_kinematics_batch, rmp_sample_batch, BatchMotion, BatchWorkspace, Continuity,
    };
    use rmp_core::Twist;
    for name in ["forward_kinematics_batch", "crb_inertia_batch", "rmp_sample_batch"] {
        let mut g = group(c, name);
        for case in cases {
            let (model, n) = (&case.model, case.configs.len());
            g.throughput(criterion::Throughput::Elements(n as u64));
            let qs: Vec<f64> = case.configs.iter().flat_map(|cfg| cfg.q.iter().copied()).collect();
            let bases: Vec<Se3> = case.configs.iter().map(|cfg| cfg.base).collect();
            // The rates of `reduce_mcap`'s `rmp_sample` benchmark.
            let (qd, qdd) = (vec![0.1; n * model.nqdot()], vec![0.2; n * model.nqdot()]);
            let twists = vec![Twist::new(0.01, -0.02, 0.03, 0.1, 0.0, 0.05); n];
            let ground = Ground::flat(-1.0);
            let motion = BatchMotion {
                q: &qs,
                bases: &bases,
                qdot: &qd,
                v0: &twists,
                qddot: &qdd,
                a0: &twists,
            };
            let mut batch = BatchWorkspace::new(model, n);
            let mut ws = Workspace::new(model);
            g.bench_function(case.id.as_str(), |b| {
                b.iter(|| match name {
                    "forward_kinematics_batch" => {
                        forward_kinematics_batch(model, &mut batch, black_box(&qs), black_box(&bases)).unwrap();
                        black_box(&batch);
                    }
                    "crb_inertia_batch" => {
                        let frame = InertiaFrame::Centroidal;
                        black_box(crb_inertia_batch(model, &mut batch, black_box(&qs), &bases, frame).unwrap());
                    }
                    _ => {
                        let motion = black_box(&motion);
                        black_box(
                            rmp_sample_batch(model, &mut batch, motion, &ground, Continuity::Independent).unwrap(),
                        );
                    }
                })
            });
            g.bench_function(format!("loop/{}", case.id), |b| {
                b.iter(|| {
                    for (k, cfg) in case.configs.iter().enumerate() {
                        let (q, base) = (black_box(&cfg.q), black_box(&cfg.base));
                        match name {
                            "forward_kinematics_batch" => {
                                forward_kinematics(model, &mut ws, q, base).unwrap();
                                black_box(&ws.world_from_body);
                            }
                            "crb_inertia_batch" => {
                                black_box(crb_inertia(model, &mut ws, q, base, InertiaFrame::Centroidal).unwrap());
                            }
                            _ => {
                                let rates = k * model.nqdot()..(k + 1) * model.nqdot();
                                let state = RobotState {
                                    q,
                                    base: *base,
                                    qdot: &qd[rates.clone()],
                                    v0: twists[k],
                                };
                                let acceleration = GeneralizedAcceleration {
                                    qddot: &qdd[rates],
                                    a0: twists[k],
                                };
                                black_box(rmp_sample(model, &mut ws, &state, &acceleration, &ground, None).unwrap());
                            }
                        }
                    }
                })
            });
        }
        g.finish();
    }
}

/// The case's two soles as surface contacts (the balance benchmarks').
fn balance_contacts(case: &Case) -> [rmp_control::Contact; 2] {
    use rmp_control::{Contact, ContactKind};
    case.soles.unwrap_or_default().map(|frame| Contact {
        frame,
        kind: ContactKind::Surface,
    })
}

/// One tick of the balance controller (`rmp_control`), both soles
/// held, at the zero pose (clamped into the limits) pushed forward at
/// 0.3 m/s: the regulator's desired motion (capture point, `k_G` damping,
/// the nominal CRB inertia, so that all four levels run), then the three
/// QPs. The regulator runs once, outside the timing.
fn balance_tick(c: &mut Criterion, cases: &[&Case]) {
    use rmp_control::{BalanceController, BalanceRegulator, ControllerConfig, RegulatorGains};
    use rmp_core::Twist;
    let mut g = group(c, "balance_tick");
    for case in cases {
        let (model, soles, contacts) = (&case.model, case.soles.unwrap_or_default(), balance_contacts(case));
        let q: Vec<f64> = model.joints().iter().map(|j| 0.0f64.clamp(j.lower, j.upper)).collect();
        let (base, qd) = (Se3::identity(), vec![0.0; model.nq()]);
        let mut regulator = BalanceRegulator::new(model, &soles, RegulatorGains::default()).unwrap();
        regulator.desired(&q, &base, &qd, &Twist::zeros()).unwrap();
        let push = Twist::new(0.0, 0.0, 0.0, 0.3, 0.0, 0.0);
        let desired = *regulator.desired(&q, &base, &qd, &push).unwrap();
        let mut controller = BalanceController::new(model, &contacts, 0.002, ControllerConfig::default()).unwrap();
        controller.tick(&q, &base, &qd, &push, &desired).unwrap();
        g.bench_function(case.id.as_str(), |b| {
            b.iter(|| {
                black_box(
                    controller
                        .tick(black_box(&q), &base, &qd, &push, &desired)
                        .unwrap()
                        .base_twist,
                )
            })
        });
    }
    g.finish();
}

/// The sole polygon of a case's feet in the foot frame (m): the shipped
/// humanoid's 20 x 10 cm box under `left_sole`, the G1's four collision
/// spheres' centres about `*_ankle_roll_link` (12 cm ahead and 3 cm to
/// either side, 5 cm behind and 2.5 cm to either side).
fn bench_sole(case: &Case) -> Vec<[f64; 2]> {
    let frame = &case.model.frames()[case.soles.unwrap_or_default()[0]].name;
    if frame.ends_with("ankle_roll_link") {
        vec![[0.12, 0.03], [-0.05, 0.025], [-0.05, -0.025], [0.12, -0.03]]
    } else {
        vec![[0.1, 0.05], [-0.1, 0.05], [-0.1, -0.05], [0.1, -0.05]]
    }
}

/// Ticks of `balance_tick_torque` per copy of the controller.
const TICKS_PER_COPY: u64 = 50;

/// One tick of the whole torque-level balance loop
/// (`rmp_control::TorqueBalanceController`: step planner, regulator, the
/// velocity hierarchy and the torque QP), at 1 kHz, at the zero pose
/// (clamped into the limits) pushed forward at 0.5 m/s. `stance`: both soles
/// held, stepping off (the planner still runs); `swing`: the push has
/// started a step, the swing sole released, its path a frame motion of the
/// hierarchy and an acceleration task of the QP. The ticks run on a copy
/// of the controller made outside the timing, [`TICKS_PER_COPY`] ticks 1 ms
/// apart per copy (the swing stays in its first 50 ms, re-planned every
/// tick, before any touchdown may count), each tick timed on its own.
fn balance_tick_torque(c: &mut Criterion, cases: &[&Case]) {
    use rmp_control::config::{FootConfig, StepConfig, StepParams};
    use rmp_control::planner::PlannerEvent;
    use rmp_control::{TorqueBalanceController, TorqueBalanceSettings, TorqueState};
    use rmp_core::Twist;
    use std::time::Instant;
    let mut g = group(c, "balance_tick_torque");
    for case in cases {
        let model = &case.model;
        let soles = case.soles.unwrap_or_default();
        let q: Vec<f64> = model.joints().iter().map(|j| 0.0f64.clamp(j.lower, j.upper)).collect();
        let (base, qd) = (Se3::identity(), vec![0.0; model.nq()]);
        let foot = |k: usize| FootConfig {
            frame: model.frames()[soles[k]].name.clone(),
            sole: bench_sole(case),
        };
        let config = StepConfig::from_model(model, &q, &base, foot(0), foot(1), StepParams::default()).unwrap();
        let push = Twist::new(0.0, 0.0, 0.0, 0.5, 0.0, 0.0);
        let state = TorqueState {
            q: &q,
            base: &base,
            qdot: &qd,
            v0: &push,
        };
        for (name, stepping) in [("stance", false), ("swing", true)] {
            let settings = TorqueBalanceSettings {
                stepping,
                ..TorqueBalanceSettings::default()
            };
            let mut controller = TorqueBalanceController::new(model, &config, settings).unwrap();
            let dt = controller.settings().dt;
            controller.tick(0.0, &state).unwrap();
            if stepping {
                assert!(
                    matches!(controller.last_event(), PlannerEvent::Started(_)),
                    "{}: the push starts no step",
                    case.id
                );
            }
            controller.tick(dt, &state).unwrap();
            g.bench_function(format!("{name}/{}", case.id), |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    let mut done = 0;
                    while done < iters {
                        let mut copy = controller.clone();
                        let run = TICKS_PER_COPY.min(iters - done);
                        for k in 0..run {
                            let time = (2 + k) as f64 * dt;
                            let start = Instant::now();
                            black_box(copy.tick(time, black_box(&state)).unwrap().tau[0]);
                            total += start.elapsed();
                        }
                        done += run;
                    }
                    total
                })
            });
        }
    }
    g.finish();
}

/// One tick of a step: the second sole released, its twist and the torso's
/// orientation as the two frame motions of level 2 (where the model has a
/// `torso` or `torso_link` frame), the CoM held, all four levels.
fn balance_tick_swing(c: &mut Criterion, cases: &[&Case]) {
    use nalgebra::Vector3;
    use rmp_control::{BalanceController, ControllerConfig, DesiredMotion, FrameMotion};
    use rmp_core::Twist;
    let mut g = group(c, "balance_tick_swing");
    for case in cases {
        let (model, soles, contacts) = (&case.model, case.soles.unwrap_or_default(), balance_contacts(case));
        let q: Vec<f64> = model.joints().iter().map(|j| 0.0f64.clamp(j.lower, j.upper)).collect();
        let (base, qd) = (Se3::identity(), vec![0.0; model.nq()]);
        let mut controller = BalanceController::new(model, &contacts, 0.002, ControllerConfig::default()).unwrap();
        controller.set_contact_active(1, false).unwrap();
        let mut desired = DesiredMotion::at_rest(controller.com_at(&q, &base).unwrap());
        let torso = model.frame_id("torso").or_else(|_| model.frame_id("torso_link")).ok();
        desired.frame_motions = [
            Some(FrameMotion {
                frame: soles[1],
                angular_velocity: Some(Vector3::zeros()),
                linear_velocity: Some(Vector3::new(0.2, 0.0, 0.1)),
            }),
            torso.map(|frame| FrameMotion {
                frame,
                angular_velocity: Some(Vector3::new(0.0, -0.1, 0.0)),
                linear_velocity: None,
            }),
        ];
        controller.tick(&q, &base, &qd, &Twist::zeros(), &desired).unwrap();
        g.bench_function(case.id.as_str(), |b| {
            b.iter(|| {
                black_box(
                    controller
                        .tick(black_box(&q), &base, &qd, &Twist::zeros(), &desired)
                        .unwrap()
                        .base_twist,
                )
            })
        });
    }
    g.finish();
}

/// `rmp-cli reduce` of the shipped demo log (the humanoid, 100 Hz joint
/// states, 60 Hz /tf) into an MCAP file: read, interpolate, differentiate,
/// reduce, write; one iteration is the whole log. Beside it, in the same
/// group and run, the bare per-sample math on the same model (`rmp_sample`,
/// one call per sample, on seeded configurations), so that the overhead of
/// the log handling reads off as a ratio of throughputs: `serial` is the
/// whole reduction on one thread, `threaded` with the output encoded on a
/// writer thread (`ThreadedSink`, as `rmp-cli reduce` runs).
fn reduce_mcap(c: &mut Criterion) {
    use rmp_core::algorithm::{rmp_sample, Ground};
    use rmp_core::{Model, Twist};
    use rmp_reduce::output::mcap::McapSink;
    use rmp_reduce::{reduce_log, ReduceOptions, ThreadedSink};

    let log = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../crates/rmp-cli/data/demo.mcap");
    let dir = tempfile::tempdir().expect("a temporary directory");
    let out = dir.path().join("demo.rmp.mcap");
    let opts = ReduceOptions::new(&log);
    let serial = || {
        reduce_log(&opts, || McapSink::create(&out), &mut |_, _| {}, &mut |_| {})
            .expect("the demo log reduces")
            .1
            .info
            .samples
    };
    let threaded = || {
        let make = || ThreadedSink::spawn(McapSink::create(&out)?);
        reduce_log(&opts, make, &mut |_, _| {}, &mut |_| {})
            .expect("the demo log reduces")
            .1
            .info
            .samples
    };
    // Throughput in joint-state messages (one RMP state each) per second.
    let messages = serial();
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let configs = rmp_benches::random_configs(&model, rmp_benches::CONFIGS, rmp_benches::SEED);
    let (qd, qdd) = (vec![0.1; model.nq()], vec![0.2; model.nq()]);
    let v0 = Twist::new(0.01, -0.02, 0.03, 0.1, 0.0, 0.05);
    let ground = Ground::flat(-1.0);
    let math = |ws: &mut Workspace| {
        for k in 0..messages as usize {
            let c = &configs[k % configs.len()];
            let state = RobotState {
                q: &c.q,
                base: c.base,
                qdot: &qd,
                v0,
            };
            let acceleration = GeneralizedAcceleration { qddot: &qdd, a0: v0 };
            black_box(rmp_sample(&model, ws, &state, &acceleration, &ground, None).expect("rmp_sample"));
        }
    };
    let mut g = c.benchmark_group("reduce_mcap");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    g.throughput(criterion::Throughput::Elements(messages));
    g.bench_function("rmp_sample/humanoid", |b| b.iter(|| math(&mut ws)));
    g.bench_function("serial/humanoid", |b| b.iter(|| black_box(serial())));
    g.bench_function("threaded/humanoid", |b| b.iter(|| black_box(threaded())));
    g.finish();
}

criterion_group!(rmp, benches);
criterion_main!(rmp);
