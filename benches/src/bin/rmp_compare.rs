//! Our half of the side-by-side comparison with Pinocchio (`benches/compare/`).
//!
//! ```text
//! rmp_compare configs <urdf> <out.csv>     write the seeded configurations
//! rmp_compare time <urdf> <configs.csv>    time our algorithms on them
//! ```
//!
//! `time` prints `CHECK` lines (values at configuration 0, which the
//! comparison script matches against Pinocchio's to prove both sides run the
//! same robot in the same configurations) and one `RESULT` line per
//! algorithm: `RESULT rmp <model> <algo> <median ns> <min ns> <batches>
//! <calls per batch>`, with the same timing loop as `compare/harness.cpp`
//! ([`rmp_benches::time_per_call`]); then, ours only, the double-support CRB
//! inertia Jacobian and one shaping step (as the criterion groups of those
//! names). `RMP_COMPARE_MEASURE_MS` overrides the
//! measurement time per algorithm (default 1000).

use std::hint::black_box;
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use nalgebra::Vector3;
use rmp_benches::{
    configs_csv, random_configs, read_configs_csv, result_line, time_per_call, Case, TimingBudget, CONFIGS, SEED,
};
use rmp_core::algorithm::crb_inertia_jacobian::{crb_inertia_jacobian, crb_inertia_jacobian_with_contacts};
use rmp_core::algorithm::shaping::{InertiaShaper, ShapingOptions, ShapingTarget};
use rmp_core::algorithm::{
    bias_forces, center_of_mass, centroidal_momentum_matrix, com_jacobian, crb_inertia, forward_kinematics,
    mass_matrix, InertiaFrame,
};
use rmp_core::{BaseKind, Model, RobotState, Se3, Twist, Workspace};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["configs", urdf, out] => write_configs(Path::new(urdf), Path::new(out)),
        ["time", urdf, configs] => time(Path::new(urdf), Path::new(configs)),
        _ => Err("usage: rmp_compare configs <urdf> <out.csv> | rmp_compare time <urdf> <configs.csv>".into()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rmp_compare: {e}");
            ExitCode::FAILURE
        }
    }
}

fn load(urdf: &Path) -> Result<Model, String> {
    Model::from_urdf_file(urdf, BaseKind::Floating).map_err(|e| e.to_string())
}

fn write_configs(urdf: &Path, out: &Path) -> Result<(), String> {
    let model = load(urdf)?;
    let configs = random_configs(&model, CONFIGS, SEED);
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(out, configs_csv(&model, &configs)).map_err(|e| format!("{}: {e}", out.display()))
}

fn time(urdf: &Path, configs_path: &Path) -> Result<(), String> {
    let case = Case::from_urdf(urdf)?;
    let text = std::fs::read_to_string(configs_path).map_err(|e| format!("{}: {e}", configs_path.display()))?;
    let configs = read_configs_csv(&case.model, &text)?;
    if configs.is_empty() {
        return Err("no configurations".into());
    }
    let (model, id) = (&case.model, case.id.as_str());
    let mut ws = Workspace::new(model);
    let nc = configs.len();

    // Checks at configuration 0.
    let c0 = &configs[0];
    let ig = crb_inertia(model, &mut ws, &c0.q, &c0.base, InertiaFrame::Centroidal).map_err(|e| e.to_string())?;
    let world = crb_inertia(model, &mut ws, &c0.q, &c0.base, InertiaFrame::World).map_err(|e| e.to_string())?;
    let com = world.com();
    println!("CHECK rmp {id} nv {}", model.nv());
    println!("CHECK rmp {id} mass {:.12e}", ig.mass);
    println!("CHECK rmp {id} com {:.12e} {:.12e} {:.12e}", com.x, com.y, com.z);
    let r = &ig.rotational;
    println!(
        "CHECK rmp {id} Ig {:.12e} {:.12e} {:.12e} {:.12e} {:.12e} {:.12e}",
        r[(0, 0)],
        r[(0, 1)],
        r[(0, 2)],
        r[(1, 1)],
        r[(1, 2)],
        r[(2, 2)]
    );
    let jc =
        crb_inertia_jacobian(model, &mut ws, &c0.q, &c0.base, InertiaFrame::Centroidal).map_err(|e| e.to_string())?;
    println!("CHECK rmp {id} dIg_norm {:.12e}", jc.norm());
    let cmm = centroidal_momentum_matrix(model, &mut ws, &c0.q, &c0.base).map_err(|e| e.to_string())?;
    println!("CHECK rmp {id} Ag_norm {:.12e}", cmm.norm());
    let jcom = com_jacobian(model, &mut ws, &c0.q, &c0.base).map_err(|e| e.to_string())?;
    println!("CHECK rmp {id} Jcom_norm {:.12e}", jcom.norm());
    let mass = mass_matrix(model, &mut ws, &c0.q, &c0.base).map_err(|e| e.to_string())?;
    println!("CHECK rmp {id} M_norm {:.12e}", mass.norm());
    let gravity = Vector3::new(0.0, 0.0, -9.81);
    let rest = vec![0.0; model.nq()];
    let at_rest = RobotState {
        q: &c0.q,
        base: c0.base,
        qdot: &rest,
        v0: Twist::zeros(),
    };
    let g = bias_forces(model, &mut ws, &at_rest, &gravity).map_err(|e| e.to_string())?;
    println!("CHECK rmp {id} g_norm {:.12e}", g.norm());

    let budget = TimingBudget {
        measure: Duration::from_millis(
            std::env::var("RMP_COMPARE_MEASURE_MS")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(1000),
        ),
        ..TimingBudget::default()
    };
    let report = |algo: &str, t| println!("{}", result_line("rmp", id, algo, &t));

    report(
        "fk",
        time_per_call(&budget, |i| {
            let c = &configs[i % nc];
            forward_kinematics(model, &mut ws, black_box(&c.q), black_box(&c.base)).unwrap();
            black_box(&ws.world_from_body);
        }),
    );
    report(
        "crb_com",
        time_per_call(&budget, |i| {
            let c = &configs[i % nc];
            let ig = crb_inertia(
                model,
                &mut ws,
                black_box(&c.q),
                black_box(&c.base),
                InertiaFrame::Centroidal,
            )
            .unwrap();
            black_box(ig);
        }),
    );
    report(
        "cmm",
        time_per_call(&budget, |i| {
            let c = &configs[i % nc];
            black_box(centroidal_momentum_matrix(model, &mut ws, black_box(&c.q), black_box(&c.base)).unwrap());
        }),
    );
    report(
        "com_jac",
        time_per_call(&budget, |i| {
            let c = &configs[i % nc];
            black_box(com_jacobian(model, &mut ws, black_box(&c.q), black_box(&c.base)).unwrap());
        }),
    );
    report(
        "crb_jac",
        time_per_call(&budget, |i| {
            let c = &configs[i % nc];
            black_box(
                crb_inertia_jacobian(model, &mut ws, black_box(&c.q), black_box(&c.base), InertiaFrame::World).unwrap(),
            );
        }),
    );
    report(
        "mass_matrix",
        time_per_call(&budget, |i| {
            let c = &configs[i % nc];
            black_box(mass_matrix(model, &mut ws, black_box(&c.q), black_box(&c.base)).unwrap());
        }),
    );
    // The timed velocity (the cost does not depend on its values).
    let qdot: Vec<f64> = (0..model.nq())
        .map(|j| (j as f64 / model.nq() as f64) * 2.0 - 1.0)
        .collect();
    let v0 = Twist::new(-1.0, -0.8, -0.6, -0.4, -0.2, 0.0);
    report(
        "bias_forces",
        time_per_call(&budget, |i| {
            let c = &configs[i % nc];
            let state = RobotState {
                q: black_box(&c.q),
                base: black_box(c.base),
                qdot: &qdot,
                v0,
            };
            let h = bias_forces(model, &mut ws, &state, &gravity);
            black_box(h.unwrap());
        }),
    );
    // Ours only (no Pinocchio counterpart): the same as the criterion groups
    // crb_inertia_jacobian_double_support and shaping_step.
    if let Some(soles) = case.soles {
        report(
            "crb_jac_double_support",
            time_per_call(&budget, |i| {
                let c = &configs[i % nc];
                let j = crb_inertia_jacobian_with_contacts(
                    model,
                    &mut ws,
                    black_box(&c.q),
                    black_box(&c.base),
                    InertiaFrame::World,
                    &soles,
                );
                black_box(j.unwrap());
            }),
        );
        let mut q0: Vec<f64> = model.joints().iter().map(|j| 0.0f64.clamp(j.lower, j.upper)).collect();
        let mut base0 = Se3::identity();
        let com = center_of_mass(model, &mut ws, &q0, &base0).map_err(|e| e.to_string())?;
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
        let mut shaper = InertiaShaper::new(model, &target, options).map_err(|e| e.to_string())?;
        shaper.start(model, &mut q0, &mut base0).map_err(|e| e.to_string())?;
        let (mut q, mut base) = (q0.clone(), base0);
        report(
            "shaping_step",
            time_per_call(&budget, |_| {
                q.copy_from_slice(&q0);
                base = base0;
                black_box(shaper.step(model, &mut q, &mut base).unwrap());
            }),
        );
    }
    Ok(())
}
