//! Link and CoM Jacobians against central differences of forward kinematics.

mod common;
use common::*;
use rmp_core::algorithm::{com_jacobian, forward_kinematics, frame_jacobian, frame_pose};
use rmp_core::spatial::log_se3;
use rmp_core::{Model, Workspace};

#[test]
fn frame_jacobians_match_finite_differences_for_every_frame() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(42);
    for _ in 0..3 {
        let (q, base) = (rng.q(&model), rng.base());
        let dir = direction(&mut rng, &model);
        let h = 1e-6;
        let (qp, bp) = moved(&q, &base, &dir, h);
        let (qm, bm) = moved(&q, &base, &dir, -h);
        for f in 0..model.frames().len() {
            forward_kinematics(&model, &mut ws, &qp, &bp).unwrap();
            let plus = frame_pose(&model, &ws, f);
            forward_kinematics(&model, &mut ws, &qm, &bm).unwrap();
            let minus = frame_pose(&model, &ws, f);
            let fd = log_se3(&minus.inverse_compose(&plus)) / (2.0 * h);
            let analytic = frame_jacobian(&model, &mut ws, &q, &base, f).unwrap() * &dir;
            assert!(
                (analytic - fd).norm() < 1e-7 * (1.0 + analytic.norm()),
                "{}",
                model.frames()[f].name
            );
        }
    }
}

#[test]
fn com_jacobian_matches_finite_differences() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(7);
    for _ in 0..5 {
        let (q, base) = (rng.q(&model), rng.base());
        let dir = direction(&mut rng, &model);
        let h = 1e-6;
        let (qp, bp) = moved(&q, &base, &dir, h);
        let (qm, bm) = moved(&q, &base, &dir, -h);
        let fd = (brute_com(&model, &qp, &bp) - brute_com(&model, &qm, &bm)) / (2.0 * h);
        let analytic = com_jacobian(&model, &mut ws, &q, &base).unwrap() * &dir;
        assert!((analytic - fd).norm() < 1e-8, "{}", (analytic - fd).norm());
    }
}

#[test]
fn fixed_base_jacobians_have_zero_base_columns() {
    let model = Model::from_urdf_str(rmp_core::model::HUMANOID_URDF, rmp_core::BaseKind::Fixed).unwrap();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(3);
    let (q, base) = (rng.q(&model), rng.base());
    let j = com_jacobian(&model, &mut ws, &q, &base).unwrap();
    assert_eq!(j.columns(0, 6).norm(), 0.0);
    assert!(j.columns(6, model.nq()).norm() > 0.1);
}
