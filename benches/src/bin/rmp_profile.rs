//! Runs one algorithm many times, for a profiler:
//!
//! ```text
//! valgrind --tool=callgrind target/dist/rmp_profile crb_inertia_jacobian 2000 [urdf]
//! ```
//!
//! Algorithms: `forward_kinematics`, `crb_inertia`, `centroidal_momentum_matrix`,
//! `com_jacobian`, `crb_inertia_jacobian`, `crb_inertia_jacobian_double_support`.
//! Without a URDF, the shipped humanoid.

use std::hint::black_box;
use std::process::ExitCode;

use rmp_benches::Case;
use rmp_core::algorithm::crb_inertia_jacobian::{crb_inertia_jacobian, crb_inertia_jacobian_with_contacts};
use rmp_core::algorithm::{centroidal_momentum_matrix, com_jacobian, crb_inertia, forward_kinematics, InertiaFrame};
use rmp_core::{Model, Workspace};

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
    for i in 0..iters {
        let c = &configs[i % configs.len()];
        let (q, base) = (black_box(&c.q), black_box(&c.base));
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
    }
    ExitCode::SUCCESS
}
