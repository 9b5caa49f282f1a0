//! The `*_from_kinematics` queries after one `forward_kinematics` equal the
//! algorithms that run it themselves, at random configurations and bases.

use rmp_core::algorithm::*;
use rmp_core::spatial::exp_se3;
use rmp_core::{InertiaFrame, Model, Twist, Workspace};

#[test]
fn queries_equal_the_self_contained_algorithms() {
    let model = Model::humanoid();
    let (mut ws, mut reference) = (Workspace::new(&model), Workspace::new(&model));
    let sole = model.frame_id("right_sole").unwrap();
    for k in 0..5 {
        let s = k as f64;
        let q: Vec<f64> = (0..model.nq()).map(|i| 0.3 * (i as f64 * 0.7 + s).sin()).collect();
        let base = exp_se3(&Twist::new(0.2 * s, -0.1, 0.3, 0.05 * s, 0.1, 0.7));
        forward_kinematics(&model, &mut ws, &q, &base).unwrap();

        let com = center_of_mass_from_kinematics(&model, &ws).unwrap();
        assert_eq!(com, center_of_mass(&model, &mut reference, &q, &base).unwrap());
        for frame in [InertiaFrame::World, InertiaFrame::Base, InertiaFrame::Centroidal] {
            let a = crb_inertia_from_kinematics(&model, &ws, frame).unwrap();
            let b = crb_inertia(&model, &mut reference, &q, &base, frame).unwrap();
            assert_eq!(a.matrix(), b.matrix(), "{frame:?}");
        }
        let a = centroidal_momentum_matrix_from_kinematics(&model, &mut ws)
            .unwrap()
            .clone();
        assert_eq!(
            &a,
            centroidal_momentum_matrix(&model, &mut reference, &q, &base).unwrap()
        );
        let a = com_jacobian_from_kinematics(&model, &mut ws).unwrap().clone();
        assert_eq!(&a, com_jacobian(&model, &mut reference, &q, &base).unwrap());
        let a = frame_jacobian_from_kinematics(&model, &mut ws, sole).unwrap().clone();
        assert_eq!(&a, frame_jacobian(&model, &mut reference, &q, &base, sole).unwrap());
        // one query does not disturb the next: the CoM again, after the Jacobians
        assert_eq!(center_of_mass_from_kinematics(&model, &ws).unwrap(), com);
    }
}
