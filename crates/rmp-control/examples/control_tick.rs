//! A 1 kHz control tick: forward kinematics once, then every quantity a
//! centroidal controller reads, with no heap allocation after set-up.
//!
//! `cargo run --release -p rmp-control --example control_tick`

use std::time::{Duration, Instant};

use rmp_core::algorithm::{
    centroidal_momentum_matrix_from_kinematics, com_jacobian_from_kinematics, crb_inertia_from_kinematics,
    forward_kinematics, frame_jacobian_from_kinematics, frame_pose,
};
use rmp_core::{InertiaFrame, Model, Se3, Workspace};

fn main() -> rmp_core::Result<()> {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model); // every buffer, once
    let (left, right) = (model.frame_id("left_sole")?, model.frame_id("right_sole")?);
    let mut q = vec![0.0; model.nq()];
    let base = Se3::from_translation(nalgebra::Vector3::new(0.0, 0.0, 0.68));
    let period = Duration::from_millis(1);
    let (mut worst, mut total) = (Duration::ZERO, Duration::ZERO);
    let ticks = 2000;
    let mut next = Instant::now();
    for tick in 0..ticks {
        // the measured state would arrive here; a slow sway stands in for it
        let t = tick as f64 * 1e-3;
        q.iter_mut()
            .enumerate()
            .for_each(|(i, qi)| *qi = 0.05 * (t + i as f64).sin());

        let start = Instant::now();
        forward_kinematics(&model, &mut ws, &q, &base)?; // once per tick
        let ig = crb_inertia_from_kinematics(&model, &ws, InertiaFrame::Centroidal)?;
        let com = crb_inertia_from_kinematics(&model, &ws, InertiaFrame::World)?.com();
        let a_g = centroidal_momentum_matrix_from_kinematics(&model, &mut ws)?[(5, 0)];
        let j_com = com_jacobian_from_kinematics(&model, &mut ws)?[(2, 8)];
        let j_left = frame_jacobian_from_kinematics(&model, &mut ws, left)?[(0, 6)];
        let right_sole = frame_pose(&model, &ws, right);
        let elapsed = start.elapsed();
        std::hint::black_box((ig, com, a_g, j_com, j_left, right_sole));

        worst = worst.max(elapsed);
        total += elapsed;
        next += period;
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
    }
    println!(
        "{ticks} ticks at 1 kHz: FK once, then CoM, centroidal and world CRB inertia, A_G, CoM Jacobian, a sole Jacobian and pose; mean {:.1} us, worst {:.1} us",
        total.as_secs_f64() * 1e6 / ticks as f64,
        worst.as_secs_f64() * 1e6
    );
    Ok(())
}
