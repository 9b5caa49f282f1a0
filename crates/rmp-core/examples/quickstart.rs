//! The RMP of the shipped humanoid from Rust, allocation-free after set-up,
//! and one inertia-shaping solve: `cargo run --release -p rmp-core --example quickstart`.

use nalgebra::Vector3;
use rmp_core::algorithm::shaping::{InertiaShaper, ShapingOptions, ShapingTarget};
use rmp_core::algorithm::{center_of_mass, crb_inertia, equimomental_ellipsoid};
use rmp_core::{InertiaFrame, Model, Se3, Workspace};

fn main() -> Result<(), rmp_core::RmpError> {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model); // every buffer, once
    let q = vec![0.0; model.nq()];
    let base = Se3::from_translation(Vector3::new(0.0, 0.0, 0.68)); // soles on the ground

    // In a control loop, these calls allocate nothing.
    let com = center_of_mass(&model, &mut ws, &q, &base)?;
    let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)?;
    let ellipsoid = equimomental_ellipsoid(&model, &mut ws, &q, &base)?;
    println!("mass {:.2} kg, CoM {:.4?} m", model.total_mass(), com.as_slice());
    println!(
        "centroidal inertia diagonal {:.4?} kg m^2",
        ig.rotational.diagonal().as_slice()
    );
    println!("ellipsoid semi-axes {:.4?} m", ellipsoid.semi_axes.as_slice());

    // Inertia shaping: lower the CoM by 3 cm in double support.
    let mut q0 = q.clone();
    for (joint, angle) in [("hip_pitch", -0.4), ("knee", 0.8), ("ankle_pitch", -0.4)] {
        for side in ["left", "right"] {
            q0[model.joint_id(&format!("{side}_{joint}"))?] = angle;
        }
    }
    let contacts = vec![model.frame_id("left_sole")?, model.frame_id("right_sole")?];
    let start_com = center_of_mass(&model, &mut ws, &q0, &base)?;
    let target = ShapingTarget {
        inertia: None,
        com: Some(start_com - Vector3::new(0.0, 0.0, 0.03)),
        frame: InertiaFrame::World,
        weights: None,
    };
    let mut shaper = InertiaShaper::new(
        &model,
        &target,
        ShapingOptions {
            contacts,
            ..Default::default()
        },
    )?;
    let result = shaper.solve(&model, &q0, &base)?;
    let reached = center_of_mass(&model, &mut ws, &result.q, &result.base)?;
    println!(
        "shaping: {:?} after {} iterations, CoM z {:.4} -> {:.4} m",
        result.termination, result.iterations, start_com.z, reached.z
    );
    Ok(())
}
