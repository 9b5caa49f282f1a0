//! The mass matrix (CRBA) and the bias forces / inverse dynamics (RNEA)
//! against independent computations: `sum_i J_i^T I_i J_i` from the body
//! Jacobians, the kinetic energy of finite-difference body twists, the
//! Euler-Lagrange (Euler-Poincare for the base) equations by central
//! differences of `M` and of the potential energy, and the rate of the
//! centroidal momentum. Floating and fixed base, the shipped humanoid and a
//! model with mimic joints, seeded random states.

mod common;
use common::*;
use nalgebra::{Cholesky, DMatrix, DVector, Vector3};
use rmp_core::algorithm::{
    bias_forces, center_of_mass, centroidal_momentum_rate, frame_jacobian, inverse_dynamics, mass_matrix,
};
use rmp_core::spatial::{ad, exp_se3, stack};
use rmp_core::{BaseKind, GeneralizedAcceleration, Model, RmpError, RobotState, Se3, Twist, Workspace};

/// Mimic joints: `b` follows `a` in `a`'s subtree (ratio -2, offset 0.3), `e`
/// follows `a` in another branch (ratio 0.5) behind a fixed joint and a
/// prismatic joint; `c` is prismatic along a skew axis.
const MIMIC_URDF: &str = r#"<robot name="mimic">
  <link name="base"><inertial><mass value="2"/><origin xyz="0 0 0.1"/><inertia ixx="0.1" iyy="0.2" izz="0.15" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="a"><inertial><mass value="1"/><origin xyz="0.2 0 0"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><mass value="0.5"/><origin xyz="0 0.1 0.05"/><inertia ixx="0.01" iyy="0.01" izz="0.005" ixy="0.001" ixz="0" iyz="0"/></inertial></link>
  <link name="c"><inertial><mass value="0.7"/><origin xyz="0 0 -0.2"/><inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="d"><inertial><mass value="0.3"/><origin xyz="0.05 0 0"/><inertia ixx="0.003" iyy="0.002" izz="0.002" ixy="0" ixz="0.0005" iyz="0"/></inertial></link>
  <link name="e"><inertial><mass value="0.4"/><origin xyz="0 0 -0.15"/><inertia ixx="0.004" iyy="0.004" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0.1 0 0.2" rpy="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.4 0 0" rpy="0 0.2 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/><mimic joint="ja" multiplier="-2" offset="0.3"/></joint>
  <joint name="jc" type="prismatic"><parent link="base"/><child link="c"/><origin xyz="0 0.1 0"/><axis xyz="0 0.6 0.8"/><limit lower="-0.2" upper="0.2" effort="1" velocity="1"/></joint>
  <joint name="jd" type="fixed"><parent link="c"/><child link="d"/><origin xyz="0 0 -0.3" rpy="0.3 0 0"/></joint>
  <joint name="je" type="revolute"><parent link="d"/><child link="e"/><origin xyz="0.1 0 0"/><axis xyz="0.6 0 0.8"/><limit lower="-2" upper="2" effort="1" velocity="1"/><mimic joint="ja" multiplier="0.5"/></joint>
</robot>"#;

const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

/// OpenSim's gait2392 subject: its knees' translations and the patellae are
/// splines of the knee angles (coupled joints, with `f''` terms).
const GAIT2392: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../rmp-py/tests/data/opensim/subject01_simbody_adjusted.osim"
));

/// The five test models: humanoid and mimic model, floating and fixed base,
/// and gait2392 as OpenSim has it (fixed at the ground, its pelvis moved by
/// six coordinates of `q`: a floating base on top would repeat them).
fn models() -> Vec<Model> {
    let mut out = Vec::new();
    for kind in [BaseKind::Floating, BaseKind::Fixed] {
        out.push(Model::humanoid().with_base_kind(kind));
        out.push(Model::from_urdf_str(MIMIC_URDF, kind).unwrap());
    }
    assert_eq!(out[1].nq(), 2);
    let gait = Model::from_osim_str(GAIT2392).unwrap();
    assert!(!gait.is_floating() && !gait.coupled_joints().is_empty());
    out.push(gait);
    out
}

/// The number of generalized velocities: `6 + nq` floating, `nq` fixed.
fn dim(model: &Model) -> usize {
    if model.is_floating() {
        model.nv()
    } else {
        model.nq()
    }
}

/// `nu` as the `6 + nq` direction of [`common::moved`] (zero base twist if fixed).
fn full_direction(model: &Model, nu: &DVector<f64>) -> DVector<f64> {
    let mut full = DVector::zeros(model.nv());
    let offset = model.nv() - nu.len();
    full.rows_mut(offset, nu.len()).copy_from(nu);
    full
}

fn random_velocity(rng: &mut Rng, model: &Model) -> DVector<f64> {
    DVector::from_fn(dim(model), |_, _| 1.5 * rng.symmetric())
}

fn rel(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).norm() / b.norm().max(1.0)
}

#[test]
fn mass_matrix_is_the_sum_of_body_jacobian_quadratic_forms() {
    for model in models() {
        let mut ws = Workspace::new(&model);
        let mut rng = Rng(7);
        let n = dim(&model);
        let skip = model.nv() - n;
        for _ in 0..3 {
            let (q, base) = (rng.q(&model), rng.base());
            let m = mass_matrix(&model, &mut ws, &q, &base).unwrap().clone();
            let mut expected = DMatrix::<f64>::zeros(n, n);
            for body in model.bodies() {
                let frame = model.frame_id(&body.name).unwrap();
                assert_eq!(model.frames()[frame].body_from_frame.translation.norm(), 0.0);
                let j = frame_jacobian(&model, &mut ws, &q, &base, frame)
                    .unwrap()
                    .columns(skip, n)
                    .into_owned();
                expected += j.transpose() * body.inertia.matrix() * j;
            }
            let err = (&m - &expected).norm() / expected.norm();
            assert!(err < 1e-12, "{}: |M - sum J^T I J| / |M| = {err:e}", model.name());
            assert_eq!(m, m.transpose(), "{}: M is not symmetric", model.name());
            let eigen = m.clone().symmetric_eigen().eigenvalues;
            assert!(
                eigen.min() > 0.0,
                "{}: smallest eigenvalue {}",
                model.name(),
                eigen.min()
            );
            assert!(Cholesky::new(m).is_some());
        }
    }
}

#[test]
fn kinetic_energy_is_the_sum_of_body_energies_from_fd_twists() {
    for model in models() {
        let mut ws = Workspace::new(&model);
        let mut rng = Rng(11);
        for _ in 0..3 {
            let (q, base, nu) = (rng.q(&model), rng.base(), random_velocity(&mut rng, &model));
            let m = mass_matrix(&model, &mut ws, &q, &base).unwrap();
            let energy = 0.5 * nu.dot(&(m * &nu));
            let twists = fd_body_twists(&model, &q, &base, &full_direction(&model, &nu));
            let expected: f64 = model
                .bodies()
                .iter()
                .zip(&twists)
                .map(|(b, v)| b.inertia.kinetic_energy(v))
                .sum();
            assert!(
                close(energy, expected, 1e-8),
                "{}: {energy} vs {expected}",
                model.name()
            );
        }
    }
}

#[test]
fn mass_matrix_does_not_depend_on_the_base_pose() {
    for model in models() {
        let mut ws = Workspace::new(&model);
        let mut rng = Rng(13);
        let q = rng.q(&model);
        let a = mass_matrix(&model, &mut ws, &q, &rng.base()).unwrap().clone();
        let b = mass_matrix(&model, &mut ws, &q, &rng.base()).unwrap();
        assert!((&a - b).norm() < 1e-12 * a.norm());
    }
}

/// Three revolute joints, as a chain (`star = false`) or each on the base.
fn three_joints(star: bool) -> Model {
    let link = |name: &str| {
        format!(
            r#"<link name="{name}"><inertial><mass value="1"/><origin xyz="0.1 0.05 0"/><inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial></link>"#
        )
    };
    let joint = |name: &str, parent: &str, child: &str| {
        format!(
            r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><origin xyz="0.2 0 0"/><axis xyz="0 0.6 0.8"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>"#
        )
    };
    let parents = if star {
        ["base", "base", "base"]
    } else {
        ["base", "a", "b"]
    };
    let links: String = ["base", "a", "b", "c"].iter().map(|l| link(l)).collect();
    let joints: String = ["a", "b", "c"]
        .iter()
        .zip(parents)
        .map(|(child, parent)| joint(&format!("j{child}"), parent, child))
        .collect();
    Model::from_urdf_str(
        &format!(r#"<robot name="three">{links}{joints}</robot>"#),
        BaseKind::Floating,
    )
    .unwrap()
}

#[test]
fn mass_matrix_of_a_workspace_reused_on_another_tree_of_the_same_size() {
    // The entries of bodies off each other's path are zero in the star, not
    // in the chain: none of the chain's may be left in the star's matrix.
    let (chain, star) = (three_joints(false), three_joints(true));
    let q = [0.3, -0.4, 0.5];
    let mut reused = Workspace::new(&chain);
    let chain_m = mass_matrix(&chain, &mut reused, &q, &Se3::identity()).unwrap().clone();
    assert!(
        chain_m[(6, 8)].abs() > 1e-3,
        "the chain couples its first and last joints"
    );
    let star_m = mass_matrix(&star, &mut reused, &q, &Se3::identity()).unwrap().clone();
    let fresh = mass_matrix(&star, &mut Workspace::new(&star), &q, &Se3::identity())
        .unwrap()
        .clone();
    assert_eq!(star_m, fresh);
    assert_eq!(star_m[(6, 8)], 0.0);
}

/// The potential energy `V = -M g . r_G`, from the CoM.
fn potential(model: &Model, ws: &mut Workspace, q: &[f64], base: &Se3) -> f64 {
    -model.total_mass() * GRAVITY.dot(&center_of_mass(model, ws, q, base).unwrap())
}

/// `h` from the Lagrangian `L = 1/2 nu^T M(q) nu - V(T0, q)` by central
/// differences, coordinate by coordinate. Joint rows are Lagrange's equations
/// at zero acceleration, `h_j = (dM/dt nu)_j - dT/dq_j + dV/dq_j`. Base rows are
/// the Euler-Poincare equations of the base body twist:
/// `h_b = (dM/dt nu)_b - ad_{v0}^T p_b + dV(T0 exp(eps e_b))/d eps`, with
/// `p_b = (M nu)_b` the momentum in the base frame (`M` does not depend on `T0`).
fn lagrangian_bias(model: &Model, ws: &mut Workspace, q: &[f64], base: &Se3, nu: &DVector<f64>) -> DVector<f64> {
    let n = dim(model);
    let offset = n - model.nq();
    let eps = 1e-5;
    let shifted =
        |dq: &DVector<f64>, t: f64| -> Vec<f64> { q.iter().enumerate().map(|(j, x)| x + t * dq[j]).collect() };
    let qdot = nu.rows(offset, model.nq()).into_owned();
    let m_plus = mass_matrix(model, ws, &shifted(&qdot, eps), base).unwrap().clone();
    let m_minus = mass_matrix(model, ws, &shifted(&qdot, -eps), base).unwrap().clone();
    let mut h = (m_plus - m_minus) / (2.0 * eps) * nu;
    for j in 0..model.nq() {
        let e = DVector::from_fn(model.nq(), |i, _| if i == j { 1.0 } else { 0.0 });
        let (qp, qm) = (shifted(&e, eps), shifted(&e, -eps));
        let energy = |ws: &mut Workspace, q: &[f64]| {
            let m = mass_matrix(model, ws, q, base).unwrap();
            0.5 * nu.dot(&(m * nu)) - potential(model, ws, q, base)
        };
        h[offset + j] -= (energy(ws, &qp) - energy(ws, &qm)) / (2.0 * eps);
    }
    if model.is_floating() {
        let m = mass_matrix(model, ws, q, base).unwrap();
        let p = (m * nu).fixed_rows::<6>(0).into_owned();
        let v0 = Twist::from_fn(|i, _| nu[i]);
        let mut base_rows = -ad(&v0).transpose() * p;
        for b in 0..6 {
            let e = Twist::from_fn(|i, _| if i == b { eps } else { 0.0 });
            let (vp, vm) = (
                potential(model, ws, q, &(*base * exp_se3(&e))),
                potential(model, ws, q, &(*base * exp_se3(&-e))),
            );
            base_rows[b] += (vp - vm) / (2.0 * eps);
        }
        let mut top = h.fixed_rows_mut::<6>(0);
        top += base_rows;
    }
    h
}

#[test]
fn bias_forces_satisfy_the_lagrangian_equations() {
    for model in models() {
        let mut ws = Workspace::new(&model);
        let mut rng = Rng(17);
        let offset = dim(&model) - model.nq();
        let mut worst: f64 = 0.0;
        for _ in 0..3 {
            let (q, base, nu) = (rng.q(&model), rng.base(), random_velocity(&mut rng, &model));
            let qdot: Vec<f64> = nu.rows(offset, model.nq()).iter().copied().collect();
            // A fixed base ignores v0: pass a non-zero one to check that.
            let v0 = if model.is_floating() {
                Twist::from_fn(|i, _| nu[i])
            } else {
                rng.twist(1.0)
            };
            let h = bias_forces(
                &model,
                &mut ws,
                &RobotState {
                    q: &q,
                    base,
                    qdot: &qdot,
                    v0,
                },
                &GRAVITY,
            )
            .unwrap()
            .clone();
            let expected = lagrangian_bias(&model, &mut ws, &q, &base, &nu);
            worst = worst.max(rel(&h, &expected));
        }
        println!("{}: h vs Lagrangian FD, worst relative error {worst:.2e}", model.name());
        assert!(worst < 1e-8, "{}: {worst:e}", model.name());
    }
}

#[test]
fn inverse_dynamics_is_mass_matrix_times_acceleration_plus_bias() {
    for model in models() {
        let mut ws = Workspace::new(&model);
        let mut rng = Rng(19);
        let offset = dim(&model) - model.nq();
        for _ in 0..3 {
            let (q, base) = (rng.q(&model), rng.base());
            let (nu, accel) = (random_velocity(&mut rng, &model), random_velocity(&mut rng, &model));
            let joints = |x: &DVector<f64>| -> Vec<f64> { x.rows(offset, model.nq()).iter().copied().collect() };
            let base_part = |x: &DVector<f64>| {
                if model.is_floating() {
                    Twist::from_fn(|i, _| x[i])
                } else {
                    Twist::zeros()
                }
            };
            let (qdot, qddot) = (joints(&nu), joints(&accel));
            let state = RobotState {
                q: &q,
                base,
                qdot: &qdot,
                v0: base_part(&nu),
            };
            let acceleration = GeneralizedAcceleration {
                qddot: &qddot,
                a0: base_part(&accel),
            };
            let tau = inverse_dynamics(&model, &mut ws, &state, &acceleration, &GRAVITY)
                .unwrap()
                .clone();
            let m = mass_matrix(&model, &mut ws, &q, &base).unwrap().clone();
            let h = bias_forces(&model, &mut ws, &state, &GRAVITY).unwrap();
            let expected = m * accel + h;
            assert!(
                rel(&tau, &expected) < 1e-12,
                "{}: {:e}",
                model.name(),
                rel(&tau, &expected)
            );
        }
    }
}

/// Newton-Euler for the whole robot: the base rows of `tau` are the external
/// wrench the motion needs, i.e. `dh_G/dt - [0; M g]` moved from the base
/// frame to the CoM with world axes.
#[test]
fn floating_base_rows_are_the_momentum_rate_minus_gravity() {
    for model in models().into_iter().filter(Model::is_floating) {
        let mut ws = Workspace::new(&model);
        let mut rng = Rng(23);
        for _ in 0..3 {
            let (q, base) = (rng.q(&model), rng.base());
            let qdot: Vec<f64> = (0..model.nq()).map(|_| rng.symmetric()).collect();
            let qddot: Vec<f64> = (0..model.nq()).map(|_| 2.0 * rng.symmetric()).collect();
            let (v0, a0) = (rng.twist(1.0), rng.twist(2.0));
            let state = RobotState {
                q: &q,
                base,
                qdot: &qdot,
                v0,
            };
            let acceleration = GeneralizedAcceleration { qddot: &qddot, a0 };
            let tau = inverse_dynamics(&model, &mut ws, &state, &acceleration, &GRAVITY).unwrap();
            let wrench = base.act_wrench(&tau.fixed_rows::<6>(0).into_owned());
            let com = center_of_mass(&model, &mut ws, &q, &base).unwrap();
            let force = Vector3::new(wrench[3], wrench[4], wrench[5]);
            let about_com = stack(
                &(Vector3::new(wrench[0], wrench[1], wrench[2]) - com.cross(&force)),
                &force,
            );
            let rate = centroidal_momentum_rate(&model, &mut ws, &state, &acceleration).unwrap();
            let expected = rate - stack(&Vector3::zeros(), &(GRAVITY * model.total_mass()));
            assert!((about_com - expected).norm() < 1e-10 * expected.norm().max(1.0));
        }
    }
}

#[test]
fn bad_inputs_are_errors() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let n = model.nq();
    let (q, ok, base, v0) = (vec![0.0; n], vec![0.0; n], Se3::identity(), Twist::zeros());
    let mut nan = ok.clone();
    nan[2] = f64::NAN;
    assert!(matches!(
        mass_matrix(&model, &mut ws, &nan, &base),
        Err(RmpError::InvalidInput(_))
    ));
    assert!(matches!(
        mass_matrix(&model, &mut ws, &q[1..], &base),
        Err(RmpError::Shape(_))
    ));
    assert!(matches!(
        bias_forces(
            &model,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &nan,
                v0
            },
            &GRAVITY
        ),
        Err(RmpError::InvalidInput(_))
    ));
    assert!(matches!(
        bias_forces(
            &model,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &ok[1..],
                v0
            },
            &GRAVITY
        ),
        Err(RmpError::Shape(_))
    ));
    let bad_twist = Twist::new(0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0);
    assert!(matches!(
        bias_forces(
            &model,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &ok,
                v0: bad_twist
            },
            &GRAVITY
        ),
        Err(RmpError::InvalidInput(_))
    ));
    assert!(matches!(
        bias_forces(
            &model,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &ok,
                v0
            },
            &Vector3::new(0.0, f64::NAN, 0.0)
        ),
        Err(RmpError::InvalidInput(_))
    ));
    let state = RobotState {
        q: &q,
        base,
        qdot: &ok,
        v0,
    };
    let nan_qddot = GeneralizedAcceleration {
        qddot: &nan,
        a0: Twist::zeros(),
    };
    assert!(matches!(
        inverse_dynamics(&model, &mut ws, &state, &nan_qddot, &GRAVITY),
        Err(RmpError::InvalidInput(_))
    ));
    let bad_a0 = GeneralizedAcceleration {
        qddot: &ok,
        a0: bad_twist,
    };
    assert!(matches!(
        inverse_dynamics(&model, &mut ws, &state, &bad_a0, &GRAVITY),
        Err(RmpError::InvalidInput(_))
    ));
    // A workspace made for the floating-base model has the wrong sizes for the fixed one.
    let fixed = model.clone().with_base_kind(BaseKind::Fixed);
    let err = mass_matrix(&fixed, &mut ws, &q, &base).unwrap_err();
    assert!(matches!(err, RmpError::Shape(_)), "{err}");
    assert!(matches!(
        bias_forces(
            &fixed,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &ok,
                v0
            },
            &GRAVITY
        ),
        Err(RmpError::Shape(_))
    ));
}

/// The frame acceleration bias `dJ/dt nu` against a central difference of the
/// body twist `J(q(t)) nu` along the motion with constant `nu`
/// (`q(t) = q + t qdot`, `T0(t) = T0 exp(t v0)`).
#[test]
fn frame_acceleration_bias_matches_finite_differences_of_the_body_twist() {
    use rmp_core::algorithm::{frame_acceleration_from_dynamics, frame_jacobian};
    use rmp_core::spatial::exp_se3;
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let n = model.nq();
    let q: Vec<f64> = (0..n).map(|i| 0.3 * (1.7 * i as f64).sin()).collect();
    let qdot: Vec<f64> = (0..n).map(|i| 0.8 * (0.9 * i as f64).cos()).collect();
    let base = exp_se3(&Twist::new(0.2, -0.1, 0.4, 0.1, 0.3, 0.8));
    let v0 = Twist::new(0.3, -0.5, 0.2, 0.4, -0.2, 0.1);
    let gravity = nalgebra::Vector3::new(0.0, 0.0, -9.81);
    let mut nu = nalgebra::DVector::zeros(6 + n);
    nu.fixed_rows_mut::<6>(0).copy_from(&v0);
    nu.rows_mut(6, n).copy_from_slice(&qdot);
    for name in ["left_sole", "right_hand", "head"] {
        let frame = model.frame_id(name).unwrap();
        bias_forces(
            &model,
            &mut ws,
            &RobotState {
                q: &q,
                base,
                qdot: &qdot,
                v0,
            },
            &gravity,
        )
        .unwrap();
        let bias = frame_acceleration_from_dynamics(&model, &ws, frame, &gravity).unwrap();
        let mut twist_at = |t: f64| {
            let qt: Vec<f64> = q.iter().zip(&qdot).map(|(a, b)| a + t * b).collect();
            let bt = base * exp_se3(&(v0 * t));
            frame_jacobian(&model, &mut ws, &qt, &bt, frame).unwrap() * &nu
        };
        let h = 1e-5;
        let fd = (twist_at(h) - twist_at(-h)) / (2.0 * h);
        let err = (fd - nalgebra::DVector::from_column_slice(bias.as_slice())).norm();
        assert!(
            err < 1e-7 * (1.0 + bias.norm()),
            "{name}: |FD - bias| = {err:e}, |bias| = {}",
            bias.norm()
        );
    }
}
