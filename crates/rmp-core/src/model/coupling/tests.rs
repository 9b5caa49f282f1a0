//! Algorithms on a model with spline-coupled joints, against central finite
//! differences of the quantities they differentiate.

use nalgebra::{Matrix3, Vector3, Vector6};

use super::*;
use crate::algorithm::crb_inertia_jacobian::crb_inertia_jacobian;
use crate::algorithm::{
    center_of_mass, centroidal_momentum, centroidal_momentum_matrix, centroidal_momentum_rate, com_jacobian,
    crb_inertia, forward_kinematics, frame_jacobian, frame_pose,
};
use crate::model::{BaseKind, Body, Frame, Joint, JointCoordinate, Model};
use crate::spatial::{exp_se3, log_se3, Se3, SpatialInertia, Twist};
use crate::{GeneralizedAcceleration, InertiaFrame, RobotState, Workspace};

fn knee_spline() -> Function {
    // gait2392's tibial translation along x (m) as a spline of the knee angle.
    #[allow(clippy::approx_constant)] // the knots of the file, not pi/3
    let x = [
        -2.0944, -1.74533, -1.39626, -1.0472, -0.698132, -0.349066, -0.174533, 0.197344, 0.337395, 0.490178, 1.52146,
        2.0944,
    ];
    let y = [
        -0.0032, 0.00179, 0.00411, 0.0041, 0.00212, -0.001, -0.0031, -0.005227, -0.005435, -0.005574, -0.005435,
        -0.00525,
    ];
    Function::Spline(SimmSpline::new(x.to_vec(), y.to_vec()).unwrap())
}

fn body(name: &str, parent: usize, h: Se3, screw: [f64; 6], prismatic: bool, mass: f64, com: [f64; 3]) -> Body {
    let s = Twist::from_column_slice(&screw);
    Body {
        name: name.into(),
        parent: Some(parent),
        joint_name: format!("{name}_joint"),
        parent_from_joint: h,
        screw: s / if prismatic {
            s.fixed_rows::<3>(3).norm()
        } else {
            s.fixed_rows::<3>(0).norm()
        },
        coordinate: JointCoordinate::Root, // set below
        prismatic,
        inertia: SpatialInertia::from_com(
            mass,
            Vector3::from(com),
            Matrix3::new(0.02, 0.001, 0.0, 0.001, 0.03, -0.002, 0.0, -0.002, 0.025) * mass,
        ),
    }
}

/// A floating torso and a leg: a knee angle `q0` with two spline-coupled
/// translations (one scaled), a second coordinate `q1` about an oblique
/// axis with a joint coupled to it through a polynomial then a spline, and a
/// mimic joint of `q0`.
pub(crate) fn spline_coupled_model() -> Model {
    let root = Body {
        name: "torso".into(),
        parent: None,
        joint_name: String::new(),
        parent_from_joint: Se3::identity(),
        screw: Twist::zeros(),
        coordinate: JointCoordinate::Root,
        prismatic: false,
        inertia: SpatialInertia::from_com(
            5.0,
            Vector3::new(0.0, 0.05, 0.1),
            Matrix3::from_diagonal(&Vector3::new(0.3, 0.2, 0.1)),
        ),
    };
    let mut bodies = vec![
        root,
        body(
            "thigh",
            0,
            Se3::from_xyz_rpy([0.0, -0.1, -0.1], [0.1, 0.0, 0.2]),
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            false,
            3.0,
            [0.0, -0.2, 0.01],
        ),
        body(
            "knee_tx",
            1,
            Se3::from_xyz_rpy([0.0, -0.4, 0.0], [0.0, 0.0, 0.0]),
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
            true,
            0.0,
            [0.0; 3],
        ),
        body(
            "shank",
            2,
            Se3::identity(),
            [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            true,
            2.0,
            [0.01, -0.2, 0.0],
        ),
        body(
            "foot",
            3,
            Se3::from_xyz_rpy([0.0, -0.43, 0.0], [0.0, 0.3, 0.0]),
            [1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            false,
            1.0,
            [0.05, -0.02, 0.0],
        ),
        body(
            "toes",
            4,
            Se3::from_xyz_rpy([0.12, -0.03, 0.0], [0.0, 0.0, 0.1]),
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            false,
            0.3,
            [0.02, 0.0, 0.01],
        ),
        body(
            "arm",
            0,
            Se3::from_xyz_rpy([0.0, 0.3, 0.2], [0.0, 0.0, 0.0]),
            [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
            false,
            1.5,
            [0.0, 0.0, -0.2],
        ),
    ];
    bodies[1].coordinate = JointCoordinate::Active(0);
    bodies[4].coordinate = JointCoordinate::Active(1);
    bodies[6].coordinate = JointCoordinate::Mimic {
        leader: 0,
        multiplier: -0.5,
        offset: 0.1,
    };
    let joints = vec![
        Joint {
            name: "knee".into(),
            body: 1,
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: f64::INFINITY,
            velocity: f64::INFINITY,
        },
        Joint {
            name: "ankle".into(),
            body: 4,
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: f64::INFINITY,
            velocity: f64::INFINITY,
        },
    ];
    let frames = vec![
        Frame {
            name: "torso".into(),
            body: 0,
            body_from_frame: Se3::identity(),
        },
        Frame {
            name: "shank".into(),
            body: 3,
            body_from_frame: Se3::from_xyz_rpy([0.0, 0.1, 0.0], [0.2, 0.0, 0.0]),
        },
        Frame {
            name: "toes_tip".into(),
            body: 5,
            body_from_frame: Se3::from_xyz_rpy([0.08, 0.0, 0.01], [0.0, 0.0, 0.3]),
        },
    ];
    let mut model = Model::assemble("coupled".into(), BaseKind::Floating, bodies, joints, frames);
    let quadratic = Function::Polynomial(vec![0.5, 1.0, 0.0]);
    let toe_spline =
        Function::Spline(SimmSpline::new(vec![-1.0, 0.0, 0.5, 1.2, 2.0], vec![-0.3, 0.0, 0.4, 0.2, 0.5]).unwrap());
    model.set_coupled_joints(vec![
        CoupledJoint {
            name: "knee/tx".into(),
            body: 2,
            leader: 0,
            functions: vec![knee_spline()],
        },
        CoupledJoint {
            name: "knee/ty".into(),
            body: 3,
            leader: 0,
            functions: vec![knee_spline().scaled(-20.0)],
        },
        CoupledJoint {
            name: "toes".into(),
            body: 5,
            leader: 1,
            functions: vec![quadratic, toe_spline],
        },
    ]);
    model
}

const H: f64 = 1e-6;

fn states() -> Vec<([f64; 2], Se3)> {
    vec![
        ([-0.3, 0.2], Se3::from_xyz_rpy([0.1, 0.9, -0.2], [0.2, -0.1, 0.4])),
        ([-1.2, -0.6], Se3::from_xyz_rpy([0.0, 1.0, 0.0], [0.0, 0.0, 0.0])),
        ([0.25, 0.45], Se3::from_xyz_rpy([-0.3, 0.8, 0.1], [-0.3, 0.5, 0.1])),
    ]
}

fn perturbed(q: &[f64; 2], base: &Se3, k: usize, h: f64) -> ([f64; 2], Se3) {
    let mut q = *q;
    let mut b = *base;
    if k < 6 {
        let mut xi = Twist::zeros();
        xi[k] = h;
        b = *base * exp_se3(&xi);
    } else {
        q[k - 6] += h;
    }
    (q, b)
}

#[test]
fn coupled_values_and_rates_follow_the_chain_rule() {
    let m = spline_coupled_model();
    let q = [0.3, 0.4];
    let (u, u1) = (0.5 * 0.16 + 0.4, 0.4 + 1.0);
    let c = &m.coupled_joints()[2];
    let toe = &c.functions[1];
    let (g, g1, g2) = toe.value_d1_d2(u);
    assert!((m.body_joint_value(5, &q) - g).abs() < 1e-15);
    let (col, factor) = m.body_column(5, &q).unwrap();
    assert!(col == 1 && (factor - g1 * u1).abs() < 1e-15);
    let (col, d1, bias) = m.body_column_bias(5, &q, &[0.0, 2.0]).unwrap();
    assert_eq!(col, 1);
    assert!((d1 - g1 * u1).abs() < 1e-15);
    assert!((bias - (g2 * u1 * u1 + g1 * 1.0) * 4.0).abs() < 1e-12);
    assert_eq!(m.body_column_bias(6, &q, &[7.0, 0.0]), Some((0, -0.5, 0.0)));
    assert!((m.body_joint_value(6, &q) - (-0.15 + 0.1)).abs() < 1e-15);
}

#[test]
fn frame_jacobians_match_finite_differences() {
    let m = spline_coupled_model();
    let mut ws = Workspace::new(&m);
    for (q, base) in states() {
        for f in 0..m.frames().len() {
            let jac = frame_jacobian(&m, &mut ws, &q, &base, f).unwrap().clone();
            forward_kinematics(&m, &mut ws, &q, &base).unwrap();
            let t0 = frame_pose(&m, &ws, f);
            for k in 0..m.nv() {
                let pose = |h: f64, ws: &mut Workspace| {
                    let (qk, bk) = perturbed(&q, &base, k, h);
                    forward_kinematics(&m, ws, &qk, &bk).unwrap();
                    log_se3(&t0.inverse_compose(&frame_pose(&m, ws, f)))
                };
                let fd: Vector6<f64> = (pose(H, &mut ws) - pose(-H, &mut ws)) / (2.0 * H);
                let err = (jac.column(k) - fd).norm();
                assert!(err < 1e-7, "frame {f} column {k}: {err}\n{}\n{fd}", jac.column(k));
            }
        }
    }
}

#[test]
fn com_and_crb_inertia_jacobians_match_finite_differences() {
    let m = spline_coupled_model();
    let mut ws = Workspace::new(&m);
    for (q, base) in states() {
        let jc = com_jacobian(&m, &mut ws, &q, &base).unwrap().clone();
        let ji = crb_inertia_jacobian(&m, &mut ws, &q, &base, InertiaFrame::Centroidal)
            .unwrap()
            .clone();
        for k in 0..m.nv() {
            let at = |h: f64, ws: &mut Workspace| {
                let (qk, bk) = perturbed(&q, &base, k, h);
                let c = center_of_mass(&m, ws, &qk, &bk).unwrap();
                let i = crb_inertia(&m, ws, &qk, &bk, InertiaFrame::Centroidal).unwrap();
                let mut strung = i.strung_out();
                // The last three entries of the centroidal 9-vector are m c (world).
                strung.fixed_rows_mut::<3>(6).copy_from(&(c * i.mass));
                (c, strung)
            };
            let ((cp, ip), (cm, im)) = (at(H, &mut ws), at(-H, &mut ws));
            let fd_c = (cp - cm) / (2.0 * H);
            let fd_i = (ip - im) / (2.0 * H);
            assert!((jc.column(k) - fd_c).norm() < 1e-7, "CoM column {k}");
            assert!(
                (ji.column(k) - fd_i).norm() < 1e-6,
                "inertia column {k}: {}\n{fd_i}",
                ji.column(k)
            );
        }
    }
}

#[test]
fn momentum_matrix_and_momentum_rate_match_finite_differences() {
    let m = spline_coupled_model();
    let mut ws = Workspace::new(&m);
    let (qd, qdd) = ([1.3, -0.9], [-2.0, 1.5]);
    let v0 = Twist::new(0.3, -0.2, 0.5, 0.4, 0.1, -0.3);
    for (q, base) in states() {
        let a_g = centroidal_momentum_matrix(&m, &mut ws, &q, &base).unwrap().clone();
        let state = RobotState {
            q: &q,
            base,
            qdot: &qd,
            v0,
        };
        let h = centroidal_momentum(&m, &mut ws, &state).unwrap();
        let mut v = nalgebra::DVector::zeros(m.nv());
        v.rows_mut(0, 6).copy_from(&v0);
        v[6] = qd[0];
        v[7] = qd[1];
        assert!((a_g * &v - h).norm() < 1e-12);
        // Along q(t) = q + qd t + qdd t^2 / 2, qdot(t) = qd + qdd t, T0(t) = T0 exp(v0 t): a0 = 0.
        let acceleration = GeneralizedAcceleration {
            qddot: &qdd,
            a0: Twist::zeros(),
        };
        let rate = centroidal_momentum_rate(&m, &mut ws, &state, &acceleration).unwrap();
        let at = |t: f64, ws: &mut Workspace| {
            let qt = [0, 1].map(|j| q[j] + qd[j] * t + 0.5 * qdd[j] * t * t);
            let qdt = [0, 1].map(|j| qd[j] + qdd[j] * t);
            let state_t = RobotState {
                q: &qt,
                base: base * exp_se3(&(v0 * t)),
                qdot: &qdt,
                v0,
            };
            centroidal_momentum(&m, ws, &state_t).unwrap()
        };
        let dt = 1e-5;
        let fd = (at(dt, &mut ws) - at(-dt, &mut ws)) / (2.0 * dt);
        assert!((rate - fd).norm() < 1e-6 * (1.0 + fd.norm()), "{rate}\n{fd}");
    }
}
