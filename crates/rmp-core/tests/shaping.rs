//! Inertia shaping (eq. 38): targets reached, contacts held, limits kept.

mod common;
use common::*;
use nalgebra::{Matrix3, Vector3};
use rmp_core::algorithm::shaping::*;
use rmp_core::algorithm::{center_of_mass, crb_inertia, forward_kinematics, frame_pose};
use rmp_core::{InertiaFrame, Model, RmpError, Se3, Workspace};

const LEGS: [&str; 12] = [
    "left_hip_yaw",
    "left_hip_roll",
    "left_hip_pitch",
    "left_knee",
    "left_ankle_pitch",
    "left_ankle_roll",
    "right_hip_yaw",
    "right_hip_roll",
    "right_hip_pitch",
    "right_knee",
    "right_ankle_pitch",
    "right_ankle_roll",
];

/// Knees bent by 0.8 rad with flat feet, pelvis placed so the left sole sits at the origin of the ground.
fn crouch(model: &Model) -> (Vec<f64>, Se3) {
    let mut q = vec![0.0; model.nq()];
    for side in ["left", "right"] {
        q[model.joint_id(&format!("{side}_hip_pitch")).unwrap()] = -0.4;
        q[model.joint_id(&format!("{side}_knee")).unwrap()] = 0.8;
        q[model.joint_id(&format!("{side}_ankle_pitch")).unwrap()] = -0.4;
    }
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, &q, &Se3::identity()).unwrap();
    let sole = frame_pose(model, &ws, model.frame_id("left_sole").unwrap());
    let ground = Se3::from_translation(Vector3::new(0.0, sole.translation.y, 0.0));
    (q, ground * sole.inverse())
}

fn leg_indices(model: &Model) -> Vec<usize> {
    LEGS.iter().map(|j| model.joint_id(j).unwrap()).collect()
}

fn assert_within_limits(model: &Model, q: &[f64]) {
    for (x, j) in q.iter().zip(model.joints()) {
        assert!(
            *x >= j.lower && *x <= j.upper,
            "{} = {x} outside [{}, {}]",
            j.name,
            j.lower,
            j.upper
        );
    }
}

#[test]
fn reachable_base_frame_inertia_is_reached_free_floating() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(8);
    let q_goal = rng.q(&model);
    let goal = crb_inertia(&model, &mut ws, &q_goal, &Se3::identity(), InertiaFrame::Base)
        .unwrap()
        .rotational;
    let q0: Vec<f64> = q_goal.iter().map(|x| x * 0.5).collect();
    let target = ShapingTarget {
        inertia: Some(goal),
        com: None,
        frame: InertiaFrame::Base,
        weights: None,
    };
    let mut shaper = InertiaShaper::new(&model, &target, ShapingOptions::default()).unwrap();
    let res = shaper.solve(&model, &q0, &rng.base()).unwrap();
    assert!(
        res.converged(),
        "{:?} after {} iterations, cost {:?}",
        res.termination,
        res.iterations,
        res.cost.last()
    );
    let got = crb_inertia(&model, &mut ws, &res.q, &res.base, InertiaFrame::Base)
        .unwrap()
        .rotational;
    assert!(
        (got - goal).norm() < 1e-6 * goal.norm(),
        "{}",
        (got - goal).norm() / goal.norm()
    );
    assert_within_limits(&model, &res.q);
    assert!(
        res.cost.windows(2).all(|w| w[1] < w[0]),
        "the cost must fall at every accepted iteration"
    );
}

#[test]
fn com_targets_in_double_support_with_the_legs_only() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let (q0, base0) = crouch(&model);
    let (left, right) = (
        model.frame_id("left_sole").unwrap(),
        model.frame_id("right_sole").unwrap(),
    );
    forward_kinematics(&model, &mut ws, &q0, &base0).unwrap();
    let (sole_l, sole_r) = (frame_pose(&model, &ws, left), frame_pose(&model, &ws, right));
    let com0 = center_of_mass(&model, &mut ws, &q0, &base0).unwrap();
    let legs = leg_indices(&model);
    for offset in [
        Vector3::new(-0.03, 0.0, 0.0),
        Vector3::new(0.03, 0.0, 0.0),
        Vector3::new(0.0, 0.03, 0.0),
        Vector3::new(0.0, 0.0, -0.04),
    ] {
        let target = ShapingTarget {
            inertia: None,
            com: Some(com0 + offset),
            frame: InertiaFrame::World,
            weights: None,
        };
        let options = ShapingOptions {
            contacts: vec![left, right],
            active_joints: Some(legs.clone()),
            ..Default::default()
        };
        let res = InertiaShaper::new(&model, &target, options)
            .unwrap()
            .solve(&model, &q0, &base0)
            .unwrap();
        assert!(
            res.converged(),
            "{offset}: {:?} cost {:?}",
            res.termination,
            res.cost.last()
        );
        let com = center_of_mass(&model, &mut ws, &res.q, &res.base).unwrap();
        assert!(
            (com - (com0 + offset)).norm() < 1e-5,
            "{offset}: {}",
            (com - com0 - offset).norm()
        );
        for (frame, start) in [(left, sole_l), (right, sole_r)] {
            let pose = frame_pose(&model, &ws, frame);
            assert!((pose.translation - start.translation).norm() < 1e-6);
            assert!(rmp_core::spatial::log_so3(&(start.rotation.transpose() * pose.rotation)).norm() < 1e-6);
        }
        for (j, (moved, start)) in res.q.iter().zip(&q0).enumerate() {
            if !legs.contains(&j) {
                assert_eq!(moved, start, "inactive joint {} moved", model.joints()[j].name);
            }
        }
        assert_within_limits(&model, &res.q);
    }
}

#[test]
fn single_support_com_target() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let (q0, base0) = crouch(&model);
    let left = model.frame_id("left_sole").unwrap();
    forward_kinematics(&model, &mut ws, &q0, &base0).unwrap();
    let sole = frame_pose(&model, &ws, left);
    let com0 = center_of_mass(&model, &mut ws, &q0, &base0).unwrap();
    let goal = com0 + Vector3::new(0.0, 0.03, -0.02);
    let target = ShapingTarget {
        inertia: None,
        com: Some(goal),
        frame: InertiaFrame::World,
        weights: None,
    };
    let options = ShapingOptions {
        contacts: vec![left],
        ..Default::default()
    };
    let res = InertiaShaper::new(&model, &target, options)
        .unwrap()
        .solve(&model, &q0, &base0)
        .unwrap();
    assert!(res.converged());
    assert!((center_of_mass(&model, &mut ws, &res.q, &res.base).unwrap() - goal).norm() < 1e-5);
    let pose = frame_pose(&model, &ws, left);
    assert!((pose.translation - sole.translation).norm() < 1e-9);
    assert_within_limits(&model, &res.q);
}

#[test]
fn diagonal_only_targets_ignore_the_off_diagonal_terms() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(99);
    let q_goal = rng.q(&model);
    let q0: Vec<f64> = q_goal.iter().map(|x| x * 0.7).collect();
    let reachable = crb_inertia(&model, &mut ws, &q_goal, &Se3::identity(), InertiaFrame::Base)
        .unwrap()
        .rotational;
    let goal = Matrix3::from_diagonal(&reachable.diagonal());
    let weights = Some([1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    let target = ShapingTarget {
        inertia: Some(goal),
        com: None,
        frame: InertiaFrame::Base,
        weights,
    };
    let res = InertiaShaper::new(&model, &target, ShapingOptions::default())
        .unwrap()
        .solve(&model, &q0, &Se3::identity())
        .unwrap();
    let got = crb_inertia(&model, &mut ws, &res.q, &res.base, InertiaFrame::Base)
        .unwrap()
        .rotational;
    assert!(res.converged(), "{:?}", res.termination);
    assert!((got.diagonal() - goal.diagonal()).norm() < 1e-5 * goal.norm());
}

#[test]
fn unreachable_targets_return_the_best_effort() {
    let model = Model::humanoid();
    let q0 = vec![0.0; model.nq()];
    let huge = Matrix3::from_diagonal(&Vector3::new(100.0, 100.0, 100.0));
    let target = ShapingTarget {
        inertia: Some(huge),
        com: None,
        frame: InertiaFrame::Base,
        weights: None,
    };
    let options = ShapingOptions {
        max_iters: 60,
        ..Default::default()
    };
    let res = InertiaShaper::new(&model, &target, options)
        .unwrap()
        .solve(&model, &q0, &Se3::identity())
        .unwrap();
    assert!(!res.converged());
    assert!(res.cost.last().unwrap() < &res.cost[0]);
    assert_within_limits(&model, &res.q);
}

#[test]
fn non_physical_or_missing_targets_are_rejected() {
    let model = Model::humanoid();
    let make = |inertia: Option<Matrix3<f64>>, com: Option<Vector3<f64>>| {
        InertiaShaper::new(
            &model,
            &ShapingTarget {
                inertia,
                com,
                frame: InertiaFrame::Centroidal,
                weights: None,
            },
            ShapingOptions::default(),
        )
        .map(|_| ())
        .unwrap_err()
    };
    let msg = |e: RmpError| e.to_string();
    assert!(msg(make(Some(Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 3.0))), None)).contains("triangle"));
    assert!(msg(make(Some(Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, 1.0))), None)).contains("positive definite"));
    assert!(msg(make(Some(Matrix3::identity() * f64::NAN), None)).contains("NaN"));
    assert!(msg(make(None, Some(Vector3::new(0.0, f64::NAN, 0.0)))).contains("not finite"));
    assert!(msg(make(None, None)).contains("target"));
}

/// The largest position (m) / rotation (rad) error of `frames` from `poses`.
fn contact_error(model: &Model, q: &[f64], base: &Se3, frames: &[usize], poses: &[Se3]) -> f64 {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, q, base).unwrap();
    frames.iter().zip(poses).fold(0.0f64, |worst, (&f, p)| {
        let pose = frame_pose(model, &ws, f);
        let angle = rmp_core::spatial::log_so3(&(p.rotation.transpose() * pose.rotation)).norm();
        worst.max((pose.translation - p.translation).norm()).max(angle)
    })
}

#[test]
fn every_accepted_step_holds_the_contacts_to_1e_12() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let (q0, base0) = crouch(&model);
    let (left, right) = (
        model.frame_id("left_sole").unwrap(),
        model.frame_id("right_sole").unwrap(),
    );
    forward_kinematics(&model, &mut ws, &q0, &base0).unwrap();
    let held = [frame_pose(&model, &ws, left), frame_pose(&model, &ws, right)];
    let com0 = center_of_mass(&model, &mut ws, &q0, &base0).unwrap();
    // A far CoM target: large steps, each corrected back onto the contacts.
    let target = ShapingTarget {
        inertia: None,
        com: Some(com0 + Vector3::new(0.05, 0.04, -0.08)),
        frame: InertiaFrame::World,
        weights: None,
    };
    let options = ShapingOptions {
        contacts: vec![left, right],
        ..Default::default()
    };
    let mut shaper = InertiaShaper::new(&model, &target, options.clone()).unwrap();
    let (mut q, mut base) = (q0.clone(), base0);
    assert!(shaper.start(&model, &mut q, &mut base).unwrap() <= CONTACT_TOLERANCE);
    let mut accepted = 0;
    for _ in 0..40 {
        if shaper.step(&model, &mut q, &mut base).unwrap().is_some() {
            accepted += 1;
        }
        let err = contact_error(&model, &q, &base, &[left, right], &held);
        assert!(err <= 1e-12, "contacts off by {err} after a step");
        assert!((shaper.contact_residual(&model, &q, &base).unwrap() - err).abs() < 1e-15);
    }
    assert!(accepted > 5);
    let res = InertiaShaper::new(&model, &target, options)
        .unwrap()
        .solve(&model, &q0, &base0)
        .unwrap();
    println!(
        "{:?} after {} iterations, cost {:?}",
        res.termination,
        res.iterations,
        res.cost.last()
    );
    assert!(
        res.termination != Termination::ContactsNotHeld && res.contact_residual <= 1e-12,
        "{:?} {}",
        res.termination,
        res.contact_residual
    );
    assert!(contact_error(&model, &res.q, &res.base, &[left, right], &held) <= 1e-12);
}

#[test]
fn contacts_that_cannot_be_restored_are_reported() {
    // The start clamps a knee past its limit back in; with only the arms free
    // the feet cannot be brought back together: no silent "converged".
    let model = Model::humanoid();
    let (mut q0, base0) = crouch(&model);
    let knee = model.joint_id("right_knee").unwrap();
    q0[knee] = model.joints()[knee].upper + 0.05;
    let (left, right) = (
        model.frame_id("left_sole").unwrap(),
        model.frame_id("right_sole").unwrap(),
    );
    let arms: Vec<usize> = (0..model.nq())
        .filter(|j| model.joints()[*j].name.contains("shoulder"))
        .collect();
    assert!(!arms.is_empty());
    let mut ws = Workspace::new(&model);
    let com = center_of_mass(&model, &mut ws, &q0, &base0).unwrap();
    let target = ShapingTarget {
        inertia: None,
        com: Some(com),
        frame: InertiaFrame::World,
        weights: None,
    };
    let options = ShapingOptions {
        contacts: vec![left, right],
        active_joints: Some(arms),
        ..Default::default()
    };
    let res = InertiaShaper::new(&model, &target, options)
        .unwrap()
        .solve(&model, &q0, &base0)
        .unwrap();
    assert_eq!(res.termination, Termination::ContactsNotHeld);
    assert!(
        !res.converged() && res.contact_residual > 1e-6,
        "{}",
        res.contact_residual
    );
}

#[test]
fn the_cost_is_the_relative_weighted_frobenius_norm() {
    // Independent evaluation: ||W (I* - I)||_F^2 / (M L^2)^2 + ||W M (c* - c)||^2 / (M L)^2,
    // L^2 = trace(I_G) / (2 M) at the zero pose.
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let m = model.total_mass();
    let zero = vec![0.0; model.nq()];
    let ig0 = crb_inertia(&model, &mut ws, &zero, &Se3::identity(), InertiaFrame::Centroidal)
        .unwrap()
        .rotational;
    let l2 = ig0.trace() / (2.0 * m);
    let mut rng = Rng(4);
    let (q, base) = (rng.q(&model), rng.base());
    let here = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal).unwrap();
    let com = center_of_mass(&model, &mut ws, &q, &base).unwrap();
    let goal_i = here.rotational + Matrix3::new(0.3, 0.1, -0.2, 0.1, 0.2, 0.05, -0.2, 0.05, 0.4);
    let goal_c = com + Vector3::new(0.01, -0.02, 0.03);
    let w = [1.0, 2.0, 0.5, 1.5, 1.0, 0.7, 2.0, 1.0, 0.3];
    let target = ShapingTarget {
        inertia: Some(goal_i),
        com: Some(goal_c),
        frame: InertiaFrame::Centroidal,
        weights: Some(w),
    };
    let mut shaper = InertiaShaper::new(&model, &target, ShapingOptions::default()).unwrap();
    let wm = Matrix3::new(w[0], w[1], w[2], w[1], w[3], w[4], w[2], w[4], w[5]);
    let di = (goal_i - here.rotational).component_mul(&wm);
    let dc = (goal_c - com).component_mul(&Vector3::new(w[6], w[7], w[8])) * m;
    let expected = di.norm_squared() / (m * l2).powi(2) + dc.norm_squared() / (m * m * l2);
    let got = shaper.cost(&model, &q, &base).unwrap();
    assert!((got - expected).abs() < 1e-12 * expected, "{got} vs {expected}");
}

#[test]
fn three_contacts_both_feet_and_a_hand_are_held() {
    // Feet on the ground and the left hand on a support: the hand's and the
    // feet's chains share only the base, the two arms the waist.
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let (mut q0, base0) = crouch(&model);
    q0[model.joint_id("left_elbow").unwrap()] = 0.8;
    q0[model.joint_id("right_elbow").unwrap()] = 0.8;
    let id = |n: &str| model.frame_id(n).unwrap();
    for contacts in [
        vec![id("left_sole"), id("right_sole"), id("left_hand")],
        vec![id("left_sole"), id("right_sole"), id("left_hand"), id("right_hand")],
    ] {
        forward_kinematics(&model, &mut ws, &q0, &base0).unwrap();
        let held: Vec<Se3> = contacts.iter().map(|&c| frame_pose(&model, &ws, c)).collect();
        let com0 = center_of_mass(&model, &mut ws, &q0, &base0).unwrap();
        let goal = com0 + Vector3::new(0.01, 0.0, -0.01);
        let target = ShapingTarget {
            inertia: None,
            com: Some(goal),
            frame: InertiaFrame::World,
            weights: None,
        };
        let options = ShapingOptions {
            contacts: contacts.clone(),
            ..Default::default()
        };
        let res = InertiaShaper::new(&model, &target, options)
            .unwrap()
            .solve(&model, &q0, &base0)
            .unwrap();
        println!(
            "{} contacts: {:?} after {} iterations, cost {:?}",
            contacts.len(),
            res.termination,
            res.iterations,
            res.cost.last()
        );
        assert!(
            res.converged(),
            "{} contacts: {:?} cost {:?}",
            contacts.len(),
            res.termination,
            res.cost.last()
        );
        assert!((center_of_mass(&model, &mut ws, &res.q, &res.base).unwrap() - goal).norm() < 1e-5);
        assert!(contact_error(&model, &res.q, &res.base, &contacts, &held) <= 1e-12 && res.contact_residual <= 1e-12);
        assert_within_limits(&model, &res.q);
    }
}
