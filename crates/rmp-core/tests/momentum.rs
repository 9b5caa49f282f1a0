//! Momentum, mechanical connection and centroidal momentum matrix against
//! momenta summed body by body from finite-difference twists (eqs. 11, 16, 17).

mod common;
use common::*;
use nalgebra::{DVector, Vector6};
use rmp_core::algorithm::{
    center_of_mass, centroidal_momentum_matrix, crb_inertia, mechanical_connection, spatial_momentum,
};
use rmp_core::{InertiaFrame, Model, RobotState, Twist, Workspace};

#[test]
fn centroidal_momentum_matrix_matches_summed_link_momenta() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(11);
    for _ in 0..4 {
        let (q, base) = (rng.q(&model), rng.base());
        let dir = direction(&mut rng, &model);
        let c = center_of_mass(&model, &mut ws, &q, &base).unwrap();
        let expected = fd_momentum_about(&model, &q, &base, &dir, &c);
        let ag = centroidal_momentum_matrix(&model, &mut ws, &q, &base).unwrap();
        let h: Vector6<f64> = (ag * &dir).fixed_rows::<6>(0).into_owned();
        assert!(
            (h - expected).norm() < 1e-7 * (1.0 + expected.norm()),
            "{h} vs {expected}"
        );
    }
}

#[test]
fn mechanical_connection_satisfies_eq_17() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(12);
    for _ in 0..4 {
        let (q, base) = (rng.q(&model), rng.base());
        let dir = direction(&mut rng, &model);
        let v0 = Twist::from_fn(|i, _| dir[i]);
        let qdot: Vec<f64> = dir.iter().skip(6).copied().collect();
        // 0h from the FD link momenta, moved into the base frame.
        let world = fd_momentum_about(&model, &q, &base, &dir, &nalgebra::Vector3::zeros());
        let expected = base.inverse().act_wrench(&world);
        let h0 = spatial_momentum(
            &model,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &qdot,
                v0,
            },
        )
        .unwrap();
        assert!((h0 - expected).norm() < 1e-7 * (1.0 + expected.norm()));
        let i0 = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Base).unwrap();
        let a = mechanical_connection(&model, &mut ws, &q).unwrap();
        let via_a = i0.matrix() * (v0 + (a * DVector::from_vec(qdot)).fixed_rows::<6>(0).into_owned());
        assert!((via_a - expected).norm() < 1e-7 * (1.0 + expected.norm()));
    }
}

#[test]
fn crb_inertia_frames_agree_with_each_other() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(13);
    let (q, base) = (rng.q(&model), rng.base());
    let world = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::World).unwrap();
    let in_base = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Base).unwrap();
    let centroidal = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal).unwrap();
    assert!((in_base.transformed(&base).matrix() - world.matrix()).norm() < 1e-10);
    let c = brute_com(&model, &q, &base);
    assert!((world.com() - c).norm() < 1e-12);
    assert!((center_of_mass(&model, &mut ws, &q, &base).unwrap() - c).norm() < 1e-12);
    assert!(centroidal.first_moment.norm() < 1e-10);
    assert!((centroidal.about_point(&-c).matrix() - world.matrix()).norm() < 1e-10);
    assert!(close(world.mass, model.total_mass(), 1e-14));
}
