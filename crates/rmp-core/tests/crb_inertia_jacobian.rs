//! The CRB inertia Jacobian (eqs. 24-37) against central differences of the
//! CRB inertia itself, in every frame and contact case.

mod common;
use common::*;
use nalgebra::{DVector, SVector};
use rmp_core::algorithm::crb_inertia_jacobian::*;
use rmp_core::algorithm::{com_jacobian, crb_inertia, forward_kinematics, frame_pose};
use rmp_core::spatial::exp_se3;
use rmp_core::{InertiaFrame, Model, Se3, Twist, Workspace};

const FRAMES: [InertiaFrame; 3] = [InertiaFrame::World, InertiaFrame::Centroidal, InertiaFrame::Base];

fn strung(model: &Model, q: &[f64], base: &Se3, frame: InertiaFrame) -> SVector<f64, 9> {
    let mut ws = Workspace::new(model);
    let mut s = crb_inertia(model, &mut ws, q, base, frame).unwrap().strung_out();
    if frame == InertiaFrame::Centroidal {
        // The last rows stay m c in world (the centroidal first moment is 0).
        let world = crb_inertia(model, &mut ws, q, base, InertiaFrame::World).unwrap();
        s.fixed_rows_mut::<3>(6).copy_from(&world.first_moment);
    }
    s
}

/// The base that keeps `contact` at `target` for joint vector `q`.
fn base_holding(model: &Model, q: &[f64], contact: usize, target: &Se3) -> Se3 {
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, q, &Se3::identity()).unwrap();
    *target * frame_pose(model, &ws, contact).inverse()
}

#[test]
fn free_floating_columns_match_finite_differences_in_every_frame() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(101);
    let h = 1e-6;
    for frame in FRAMES {
        let (q, base) = (rng.q(&model), rng.base());
        let jac = crb_inertia_jacobian(&model, &mut ws, &q, &base, frame)
            .unwrap()
            .clone_owned();
        for col in 0..model.nv() {
            let mut dir = DVector::zeros(model.nv());
            dir[col] = 1.0;
            let (qp, bp) = moved(&q, &base, &dir, h);
            let (qm, bm) = moved(&q, &base, &dir, -h);
            let fd = (strung(&model, &qp, &bp, frame) - strung(&model, &qm, &bm, frame)) / (2.0 * h);
            let err = (jac.column(col) - fd).norm();
            assert!(err < 1e-6 * (1.0 + fd.norm()), "{frame:?} column {col}: {err}");
        }
        if frame == InertiaFrame::Base {
            assert_eq!(jac.columns(0, 6).norm(), 0.0);
        }
    }
}

#[test]
fn bottom_rows_are_mass_times_the_com_jacobian_eq_28() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(5);
    let (q, base) = (rng.q(&model), rng.base());
    for frame in [InertiaFrame::World, InertiaFrame::Centroidal] {
        let jg = crb_inertia_jacobian(&model, &mut ws, &q, &base, frame)
            .unwrap()
            .rows(6, 3)
            .clone_owned();
        let jc = com_jacobian(&model, &mut ws, &q, &base).unwrap() * model.total_mass();
        assert!((jg - jc).norm() < 1e-10);
    }
}

#[test]
fn rate_along_a_trajectory_integrates_to_the_inertia_change() {
    // dI/dt = J_I dTheta/dt along Theta(t) = (T0 exp(t v0), q + t qdot): the
    // trapezoid integral of J_I dTheta matches I(1) - I(0).
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(77);
    let (q, base) = (rng.q(&model), rng.base());
    let dir = direction(&mut rng, &model) * 0.3;
    let steps = 400;
    let mut integral = SVector::<f64, 9>::zeros();
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let (qt, bt) = moved(&q, &base, &dir, t);
        let w = if s == 0 || s == steps { 0.5 } else { 1.0 } / steps as f64;
        integral += crb_inertia_jacobian(&model, &mut ws, &qt, &bt, InertiaFrame::World).unwrap() * &dir * w;
    }
    let (q1, b1) = moved(&q, &base, &dir, 1.0);
    let change = strung(&model, &q1, &b1, InertiaFrame::World) - strung(&model, &q, &base, InertiaFrame::World);
    assert!(
        (integral - change).norm() < 1e-4 * change.norm(),
        "{} vs {}",
        integral,
        change
    );
}

#[test]
fn single_support_matches_finite_differences_with_the_base_following_the_foot() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(202);
    let left = model.frame_id("left_sole").unwrap();
    let h = 1e-6;
    for frame in [InertiaFrame::World, InertiaFrame::Centroidal] {
        let (q, base) = (rng.q(&model), rng.base());
        forward_kinematics(&model, &mut ws, &q, &base).unwrap();
        let target = frame_pose(&model, &ws, left);
        let jac = crb_inertia_jacobian_with_contacts(&model, &mut ws, &q, &base, frame, &[left])
            .unwrap()
            .clone_owned();
        for col in 0..model.nq() {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[col] += h;
            qm[col] -= h;
            let (bp, bm) = (
                base_holding(&model, &qp, left, &target),
                base_holding(&model, &qm, left, &target),
            );
            let fd = (strung(&model, &qp, &bp, frame) - strung(&model, &qm, &bm, frame)) / (2.0 * h);
            assert!(
                (jac.column(col) - fd).norm() < 1e-6 * (1.0 + fd.norm()),
                "{frame:?} column {col}"
            );
        }
    }
}

#[test]
fn double_support_along_feasible_motions_matches_finite_differences() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(303);
    let (left, right) = (
        model.frame_id("left_sole").unwrap(),
        model.frame_id("right_sole").unwrap(),
    );
    let h = 1e-5;
    for frame in [InertiaFrame::World, InertiaFrame::Centroidal] {
        let (q, base) = (rng.q(&model), rng.base());
        forward_kinematics(&model, &mut ws, &q, &base).unwrap();
        let (target_l, target_r) = (frame_pose(&model, &ws, left), frame_pose(&model, &ws, right));
        let n = contact_nullspace(&model, &mut ws, &q, &base, &[left, right]).unwrap();
        assert_eq!(n.ncols(), model.nq() - 6);
        assert!((n.transpose() * &n - nalgebra::DMatrix::identity(n.ncols(), n.ncols())).norm() < 1e-10);
        let jac = crb_inertia_jacobian_with_contacts(&model, &mut ws, &q, &base, frame, &[left, right])
            .unwrap()
            .clone_owned();
        for _ in 0..5 {
            let dq = &n * DVector::from_fn(n.ncols(), |_, _| rng.symmetric());
            let at = |t: f64| {
                let qt: Vec<f64> = q.iter().zip(dq.iter()).map(|(a, b)| a + t * b).collect();
                let bt = base_holding(&model, &qt, left, &target_l);
                (qt, bt)
            };
            let ((qp, bp), (qm, bm)) = (at(h), at(-h));
            let fd = (strung(&model, &qp, &bp, frame) - strung(&model, &qm, &bm, frame)) / (2.0 * h);
            let analytic = &jac * &dq;
            assert!((analytic - fd).norm() < 1e-6 * (1.0 + fd.norm()), "{frame:?}");
            // The right sole moves only to second order.
            let mut w2 = Workspace::new(&model);
            forward_kinematics(&model, &mut w2, &qp, &bp).unwrap();
            let drift = (frame_pose(&model, &w2, right).translation - target_r.translation).norm();
            assert!(drift < 1e-8, "{drift}");
        }
    }
}

#[test]
fn nullspace_survives_straight_knees() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let (left, right) = (
        model.frame_id("left_sole").unwrap(),
        model.frame_id("right_sole").unwrap(),
    );
    let q = vec![0.0; model.nq()]; // both legs straight: a kinematic singularity
    let n = contact_nullspace(&model, &mut ws, &q, &Se3::identity(), &[left, right]).unwrap();
    let c = contact_constraint(&model, &mut ws, &q, &Se3::identity(), &[left, right])
        .unwrap()
        .clone_owned();
    assert!((&c * &n).norm() < 1e-10);
    assert!(n.ncols() >= model.nq() - 6);
}

#[test]
fn explicit_double_support_form_agrees_with_the_nullspace_form() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(404);
    let (left, right) = (
        model.frame_id("left_sole").unwrap(),
        model.frame_id("right_sole").unwrap(),
    );
    let right_leg: Vec<usize> = [
        "right_hip_yaw",
        "right_hip_roll",
        "right_hip_pitch",
        "right_knee",
        "right_ankle_pitch",
        "right_ankle_roll",
    ]
    .iter()
    .map(|j| model.joint_id(j).unwrap())
    .collect();
    let mut q = rng.q(&model);
    for j in ["left_knee", "right_knee"] {
        q[model.joint_id(j).unwrap()] = 0.8; // bent knees: J_r* invertible
    }
    let base = rng.base();
    let support = DoubleSupport {
        left,
        right,
        dependent_leg: &right_leg,
    };
    let form = crb_inertia_jacobian_double_support_explicit(&model, &mut ws, &q, &base, InertiaFrame::World, &support)
        .unwrap();
    assert_eq!(form.form, DoubleSupportForm::Explicit);
    let explicit = form.jacobian;
    let general = crb_inertia_jacobian_with_contacts(&model, &mut ws, &q, &base, InertiaFrame::World, &[left, right])
        .unwrap()
        .clone_owned();
    let c = contact_constraint(&model, &mut ws, &q, &base, &[left, right])
        .unwrap()
        .clone_owned();
    // A feasible motion from the independent coordinates: solve C dq = 0 for the right leg.
    let independent: Vec<usize> = (0..model.nq()).filter(|j| !right_leg.contains(j)).collect();
    let dq_ind = DVector::from_fn(independent.len(), |_, _| rng.symmetric());
    let mut dq = DVector::zeros(model.nq());
    for (k, &j) in independent.iter().enumerate() {
        dq[j] = dq_ind[k];
    }
    let c_r = nalgebra::DMatrix::from_fn(6, 6, |i, k| c[(i, right_leg[k])]);
    let dq_r = c_r.lu().solve(&(-(&c * &dq))).unwrap();
    for (k, &j) in right_leg.iter().enumerate() {
        dq[j] = dq_r[k];
    }
    assert!((&c * &dq).norm() < 1e-10);
    // The form's own motion map gives the same joint motion.
    assert!((&form.motion * &dq_ind - &dq).norm() < 1e-9 * (1.0 + dq.norm()));
    let a = &explicit * &dq_ind;
    let b = &general * &dq;
    assert!((a.clone() - b).norm() < 1e-9 * (1.0 + b.norm()), "{a} vs {b}");
}

#[test]
fn bad_contacts_are_errors() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q = vec![0.0; model.nq()];
    let left = model.frame_id("left_sole").unwrap();
    let base = exp_se3(&Twist::zeros());
    assert!(
        crb_inertia_jacobian_with_contacts(&model, &mut ws, &q, &base, InertiaFrame::World, &[left, left]).is_err()
    );
    assert!(crb_inertia_jacobian_with_contacts(&model, &mut ws, &q, &base, InertiaFrame::World, &[9999]).is_err());
    assert!(crb_inertia_jacobian_with_contacts(
        &model,
        &mut ws,
        &q,
        &base,
        InertiaFrame::World,
        &[0, 1, 2, 3, 4, 5, 6, 7, 8]
    )
    .is_err());
    // Eight contacts are fine.
    assert_eq!(
        contact_constraint(&model, &mut ws, &q, &base, &[0, 1, 2, 3, 4, 5, 6, 7])
            .unwrap()
            .nrows(),
        42
    );
}

/// Central differences of the strung-out inertia along the joint motion `dq`
/// (base re-derived from the first contact), and the largest drift of the
/// other contacts (second order in `h`).
fn fd_along(
    model: &Model,
    q: &[f64],
    base: &Se3,
    frame: InertiaFrame,
    contacts: &[usize],
    dq: &DVector<f64>,
) -> (SVector<f64, 9>, f64) {
    let h = 1e-5;
    let mut ws = Workspace::new(model);
    forward_kinematics(model, &mut ws, q, base).unwrap();
    let targets: Vec<Se3> = contacts.iter().map(|&c| frame_pose(model, &ws, c)).collect();
    let at = |t: f64| {
        let qt: Vec<f64> = q.iter().zip(dq.iter()).map(|(a, b)| a + t * b).collect();
        let bt = base_holding(model, &qt, contacts[0], &targets[0]);
        (qt, bt)
    };
    let ((qp, bp), (qm, bm)) = (at(h), at(-h));
    let fd = (strung(model, &qp, &bp, frame) - strung(model, &qm, &bm, frame)) / (2.0 * h);
    forward_kinematics(model, &mut ws, &qp, &bp).unwrap();
    let drift = contacts
        .iter()
        .zip(&targets)
        .map(|(&c, t)| (frame_pose(model, &ws, c).translation - t.translation).norm())
        .fold(0.0, f64::max);
    (fd, drift)
}

#[test]
fn two_hands_sharing_the_waist_fall_back_to_the_nullspace_form() {
    // Both hands on a table: their chains share the waist joints, so eqs.
    // 36-37 (disjoint chains) do not apply; the result is the null-space form.
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(505);
    let (left, right) = (
        model.frame_id("left_hand").unwrap(),
        model.frame_id("right_hand").unwrap(),
    );
    let right_arm: Vec<usize> = [
        "right_shoulder_pitch",
        "right_shoulder_roll",
        "right_shoulder_yaw",
        "right_elbow",
        "right_wrist_yaw",
        "right_wrist_pitch",
    ]
    .iter()
    .map(|j| model.joint_id(j).unwrap())
    .collect();
    let mut q = rng.q(&model);
    q[model.joint_id("right_elbow").unwrap()] = 1.0;
    let base = rng.base();
    let support = DoubleSupport {
        left,
        right,
        dependent_leg: &right_arm,
    };
    for frame in [InertiaFrame::World, InertiaFrame::Centroidal] {
        let r = crb_inertia_jacobian_double_support_explicit(&model, &mut ws, &q, &base, frame, &support).unwrap();
        assert_eq!(r.form, DoubleSupportForm::NullSpace);
        let c = contact_constraint(&model, &mut ws, &q, &base, &[left, right])
            .unwrap()
            .clone_owned();
        assert!((&c * &r.motion).norm() < 1e-10);
        assert_eq!(r.motion.ncols(), model.nq() - 6);
        for k in 0..3 {
            let dq = r.motion.column(k).into_owned();
            let (fd, drift) = fd_along(&model, &q, &base, frame, &[left, right], &dq);
            let analytic = r.jacobian.column(k).into_owned();
            assert!((analytic - fd).norm() < 1e-6 * (1.0 + fd.norm()), "{frame:?}");
            assert!(drift < 1e-8, "{drift}");
        }
    }
}

#[test]
fn three_and_more_contacts_match_finite_differences() {
    // Both soles and both hands (four contacts, chains sharing the waist), and
    // the soles with the left hand (three).
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(606);
    let id = |n: &str| model.frame_id(n).unwrap();
    for contacts in [
        vec![id("left_sole"), id("right_sole"), id("left_hand")],
        vec![id("left_sole"), id("right_sole"), id("left_hand"), id("right_hand")],
    ] {
        let mut q = rng.q(&model);
        for j in ["left_knee", "right_knee", "left_elbow", "right_elbow"] {
            q[model.joint_id(j).unwrap()] = 0.8;
        }
        let base = rng.base();
        let n = contact_nullspace(&model, &mut ws, &q, &base, &contacts).unwrap();
        assert_eq!(n.ncols(), model.nq() - 6 * (contacts.len() - 1));
        for frame in [InertiaFrame::World, InertiaFrame::Centroidal] {
            let jac = crb_inertia_jacobian_with_contacts(&model, &mut ws, &q, &base, frame, &contacts)
                .unwrap()
                .clone_owned();
            for _ in 0..3 {
                let dq = &n * DVector::from_fn(n.ncols(), |_, _| rng.symmetric());
                let (fd, drift) = fd_along(&model, &q, &base, frame, &contacts, &dq);
                let analytic = &jac * &dq;
                assert!(
                    (analytic - fd).norm() < 1e-6 * (1.0 + fd.norm()),
                    "{} contacts, {frame:?}",
                    contacts.len()
                );
                assert!(drift < 1e-8, "{drift}");
            }
        }
    }
}

/// `d^2/dt^2 I = J_I nu_dot + (dJ_I/dt) nu` against central second
/// differences of the inertia itself along `q(t) = q + t qd + t^2/2 qdd`,
/// `T0(t) = T0 exp(t v0 + t^2/2 a0)` (body twist `v0`, body acceleration
/// `a0` at `t = 0`), Richardson-extrapolated (error O(h^4)), in the world
/// and centroidal frames, at seeded random states; the drift read after
/// `bias_forces` with gravity on (it must not depend on it).
#[test]
fn the_inertia_drift_matches_second_differences_along_trajectories() {
    use rmp_core::algorithm::bias_forces;
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(2024);
    let n = model.nq();
    let mut worst: f64 = 0.0;
    for trial in 0..6 {
        let (q, base) = (rng.q(&model), rng.base());
        let qd: Vec<f64> = (0..n).map(|_| 2.0 * rng.symmetric()).collect();
        let qdd: Vec<f64> = (0..n).map(|_| 5.0 * rng.symmetric()).collect();
        let (v0, a0) = (rng.twist(1.0), rng.twist(3.0));
        let at = |t: f64| {
            let qt: Vec<f64> = (0..n).map(|j| q[j] + t * qd[j] + 0.5 * t * t * qdd[j]).collect();
            (qt, base * exp_se3(&(v0 * t + a0 * (0.5 * t * t))))
        };
        let gravity = nalgebra::Vector3::new(0.3, -0.2, -9.81);
        for frame in [InertiaFrame::World, InertiaFrame::Centroidal] {
            let second = |h: f64| {
                let ((qp, bp), (qm, bm)) = (at(h), at(-h));
                (strung(&model, &qp, &bp, frame) - 2.0 * strung(&model, &q, &base, frame)
                    + strung(&model, &qm, &bm, frame))
                    / (h * h)
            };
            let fd = (4.0 * second(5e-4) - second(1e-3)) / 3.0;
            let nu_dot = DVector::from_iterator(6 + n, a0.iter().chain(&qdd).copied());
            let jac = crb_inertia_jacobian(&model, &mut ws, &q, &base, frame)
                .unwrap()
                .clone_owned();
            let state = rmp_core::RobotState {
                q: &q,
                base,
                qdot: &qd,
                v0,
            };
            bias_forces(&model, &mut ws, &state, &gravity).unwrap();
            let drift = crb_inertia_drift(&model, &ws, &gravity, frame).unwrap();
            let analytic = jac * nu_dot + drift;
            let err = (analytic - fd).norm() / fd.norm();
            assert!(err < 1e-6, "trial {trial} {frame:?}: relative error {err:e}");
            worst = worst.max(err);
        }
    }
    eprintln!("the inertia drift against second differences: worst relative error {worst:e}");
    let err = crb_inertia_drift(&model, &ws, &nalgebra::Vector3::zeros(), InertiaFrame::Base).unwrap_err();
    assert!(err.to_string().contains("world or the centroidal"), "{err}");
}
