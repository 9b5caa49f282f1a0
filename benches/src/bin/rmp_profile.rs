//! Runs one algorithm many times, for a profiler:
//!
//! ```text
//! valgrind --tool=callgrind target/dist/rmp_profile crb_inertia_jacobian 2000 [urdf]
//! ```
//!
//! Algorithms: `forward_kinematics`, `crb_inertia`, `centroidal_momentum_matrix`,
//! `com_jacobian`, `crb_inertia_jacobian`, `crb_inertia_jacobian_double_support`,
//! `mass_matrix`, `bias_forces`, `rmp_sample` (one configuration per iteration), and the batch calls
//! `forward_kinematics_batch`, `crb_inertia_batch`, `rmp_sample_batch`
//! (one iteration evaluates all 64 configurations at once).
//! Without a URDF, the shipped humanoid.

use std::hint::black_box;
use std::process::ExitCode;

use rmp_benches::Case;
use rmp_core::algorithm::crb_inertia_jacobian::{crb_inertia_jacobian, crb_inertia_jacobian_with_contacts};
use rmp_core::algorithm::{
    bias_forces, centroidal_momentum_matrix, com_jacobian, crb_inertia, forward_kinematics, mass_matrix, InertiaFrame,
};
use rmp_core::algorithm::{rmp_sample, Ground};
use rmp_core::batch::{
    crb_inertia_batch, forward_kinematics_batch, rmp_sample_batch, BatchMotion, BatchWorkspace, Continuity,
};
use rmp_core::nalgebra::Vector3;
use rmp_core::{GeneralizedAcceleration, Model, RobotState, Se3, Twist, Workspace};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(algo), Some(iters)) = (args.first(), args.get(1).and_then(|s| s.parse::<usize>().ok())) else {
        eprintln!("usage: rmp_profile <algorithm> <iterations> [urdf]");
        return ExitCode::FAILURE;
    };
    let case = match args.get(2) {
        Some(path) => match Case::from_urdf(std::path::Path::new(path)) {
            Ok(c) => c,
            Err(e) => {
                eprintln!("rmp_profile: {e}");
                return ExitCode::FAILURE;
            }
        },
        None => Case::new("humanoid", Model::humanoid()),
    };
    let (model, configs) = (&case.model, &case.configs);
    let mut ws = Workspace::new(model);
    let soles = case.soles.unwrap_or_default();
    // The batch inputs: every configuration, with the rates of the `rmp_sample` benchmarks.
    let n = configs.len();
    let qs: Vec<f64> = configs.iter().flat_map(|c| c.q.iter().copied()).collect();
    let bases: Vec<Se3> = configs.iter().map(|c| c.base).collect();
    let (qd, qdd) = (vec![0.1; n * model.nqdot()], vec![0.2; n * model.nqdot()]);
    let twists = vec![Twist::new(0.01, -0.02, 0.03, 0.1, 0.0, 0.05); n];
    let motion = BatchMotion {
        q: &qs,
        bases: &bases,
        qdot: &qd,
        v0: &twists,
        qddot: &qdd,
        a0: &twists,
    };
    let ground = Ground::flat(-1.0);
    let mut batch = BatchWorkspace::new(model, n);
    for i in 0..iters {
        let c = &configs[i % configs.len()];
        let (q, base) = (black_box(&c.q), black_box(&c.base));
        // The state of `rmp_sample` and `bias_forces`: configuration i's pose, lane k's rates.
        let k = i % n;
        let rows = k * model.nqdot()..(k + 1) * model.nqdot();
        let state = RobotState {
            q,
            base: *base,
            qdot: &qd[rows.clone()],
            v0: twists[k],
        };
        let ok = match algo.as_str() {
            "forward_kinematics" => forward_kinematics(model, &mut ws, q, base).is_ok(),
            "crb_inertia" => black_box(crb_inertia(model, &mut ws, q, base, InertiaFrame::Centroidal)).is_ok(),
            "centroidal_momentum_matrix" => black_box(centroidal_momentum_matrix(model, &mut ws, q, base)).is_ok(),
            "com_jacobian" => black_box(com_jacobian(model, &mut ws, q, base)).is_ok(),
            "crb_inertia_jacobian" => {
                black_box(crb_inertia_jacobian(model, &mut ws, q, base, InertiaFrame::World)).is_ok()
            }
            "crb_inertia_jacobian_double_support" => black_box(crb_inertia_jacobian_with_contacts(
                model,
                &mut ws,
                q,
                base,
                InertiaFrame::World,
                &soles,
            ))
            .is_ok(),
            "mass_matrix" => black_box(mass_matrix(model, &mut ws, q, base)).is_ok(),
            "bias_forces" => black_box(bias_forces(model, &mut ws, &state, &Vector3::new(0.0, 0.0, -9.81))).is_ok(),
            "rmp_sample" => {
                let acceleration = GeneralizedAcceleration {
                    qddot: &qdd[rows],
                    a0: twists[k],
                };
                black_box(rmp_sample(model, &mut ws, &state, &acceleration, &ground, None)).is_ok()
            }
            "forward_kinematics_batch" => forward_kinematics_batch(model, &mut batch, black_box(&qs), &bases).is_ok(),
            "crb_inertia_batch" => black_box(crb_inertia_batch(
                model,
                &mut batch,
                black_box(&qs),
                &bases,
                InertiaFrame::Centroidal,
            ))
            .is_ok(),
            "rmp_sample_batch" => black_box(rmp_sample_batch(
                model,
                &mut batch,
                black_box(&motion),
                &ground,
                Continuity::Independent,
            ))
            .is_ok(),
            other => {
                eprintln!("rmp_profile: unknown algorithm '{other}'");
                return ExitCode::FAILURE;
            }
        };
        if !ok {
            eprintln!("rmp_profile: {algo} failed");
            return ExitCode::FAILURE;
        }
        black_box(&ws);
        black_box(&batch);
    }
    ExitCode::SUCCESS
}
