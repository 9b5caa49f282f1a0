//! The 11 RMP coordinates (Table 1): they reconstruct the CoM and the centroidal
//! CRB inertia, agree with the equimomental ellipsoid (eq. 18), and stay
//! continuous along a trajectory when the previous state is passed. (That the
//! reduction does not allocate is proven in `tests/tests/alloc_free.rs`.)

mod common;
use common::*;
use nalgebra::{Matrix3, Vector3};
use rmp_core::algorithm::rmp_state::{COORDINATE_NAMES, PHI_RELEASE_TILT};
use rmp_core::algorithm::{center_of_mass, crb_inertia, equimomental_ellipsoid, rmp_state, Ground, RmpState};
use rmp_core::spatial::exp_se3;
use rmp_core::{GeneralizedAcceleration, InertiaFrame, Model, RmpError, RobotState, Se3, Twist, Workspace};

use std::f64::consts::PI;

/// `Rz(a) Ry(b) Rx(g)` from the elementary rotations.
fn rz_ry_rx(a: f64, b: f64, g: f64) -> Matrix3<f64> {
    let (ca, sa, cb, sb, cg, sg) = (a.cos(), a.sin(), b.cos(), b.sin(), g.cos(), g.sin());
    let rz = Matrix3::new(ca, -sa, 0.0, sa, ca, 0.0, 0.0, 0.0, 1.0);
    let ry = Matrix3::new(cb, 0.0, sb, 0.0, 1.0, 0.0, -sb, 0.0, cb);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cg, -sg, 0.0, sg, cg);
    rz * ry * rx
}

/// The ground basis of the documented rule: x_g = world x projected on the plane.
fn ground_basis(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let x = (Vector3::x() - n * n.x).normalize();
    (x, n.cross(&x))
}

/// Rebuilds CoM, CoP and the centroidal inertia from the 11 coordinates alone.
fn reconstruct(c: &[f64; 11], mass: f64, ground: &Ground) -> (Vector3<f64>, Vector3<f64>, Matrix3<f64>) {
    let [r1, r2, r3, alpha, beta, gamma, rl, theta, phi, x, y] = *c;
    let n = ground.normal.normalize();
    let (xg, yg) = ground_basis(&n);
    let cop = n * ground.height + xg * x + yg * y;
    let com = cop + (xg * (theta.cos() * phi.cos()) + yg * (theta.cos() * phi.sin()) + n * theta.sin()) * rl;
    let rot = rz_ry_rx(alpha, beta, gamma);
    // Three pairs of point masses M/6 at +-r_k e_k.
    let mut inertia = Matrix3::zeros();
    for (k, r) in [r1, r2, r3].into_iter().enumerate() {
        let p = rot.column(k) * r;
        inertia += (Matrix3::identity() * p.norm_squared() - p * p.transpose()) * (2.0 * mass / 6.0);
    }
    (com, cop, inertia)
}

#[test]
fn coordinates_are_in_table_1_order() {
    assert_eq!(
        COORDINATE_NAMES,
        ["r1", "r2", "r3", "alpha", "beta", "gamma", "r_l", "theta", "phi", "x_cop", "y_cop"]
    );
}

#[test]
fn the_coordinates_reconstruct_the_com_and_the_centroidal_inertia() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(61);
    let m = model.total_mass();
    let (mut worst_com, mut worst_inertia): (f64, f64) = (0.0, 0.0);
    for i in 0..20 {
        let (q, base) = (rng.q(&model), rng.base());
        let ground = if i % 2 == 0 {
            Ground::default()
        } else {
            Ground {
                normal: Vector3::new(0.4 * rng.symmetric(), 0.4 * rng.symmetric(), 1.0) * 0.7,
                height: rng.symmetric(),
                ..Ground::default()
            }
        };
        let n = ground.normal.normalize();
        // Any point of the plane will do as the CoP here.
        let (xg, yg) = ground_basis(&n);
        let cop = n * ground.height + xg * rng.symmetric() + yg * rng.symmetric();
        let s = rmp_state(&model, &mut ws, &q, &base, Some(&cop), &ground, None).unwrap();
        let (com, cop_rebuilt, inertia) = reconstruct(&s.coordinates(), m, &ground);
        let com_expected = brute_com(&model, &q, &base);
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
            .unwrap()
            .rotational;
        worst_com = worst_com.max((com - com_expected).norm());
        worst_inertia = worst_inertia.max((inertia - ig).norm() / ig.norm());
        assert!((cop_rebuilt - cop).norm() < 1e-12);
        assert!((s.cop - cop).norm() == 0.0 && (s.com - com_expected).norm() < 1e-12 && (s.mass - m).abs() < 1e-12);
        assert!((rz_ry_rx(s.alpha, s.beta, s.gamma) - s.rotation).norm() < 1e-12);
        assert!((s.rotation.determinant() - 1.0).abs() < 1e-12);
        assert!((s.centroidal_inertia() - ig).norm() < 1e-9 * ig.norm());
        // Default ranges without a previous state.
        assert!(s.alpha.abs() <= PI && s.gamma.abs() <= PI && s.beta.abs() <= PI / 2.0);
        assert!(s.theta.abs() <= PI / 2.0 && s.phi.abs() <= PI);
        assert!((s.leg_length - (com_expected - cop).norm()).abs() < 1e-12);
    }
    println!("reconstruction: CoM {worst_com:.2e} m, inertia {worst_inertia:.2e} relative");
    assert!(worst_com < 1e-9 && worst_inertia < 1e-9);
}

#[test]
fn semi_axes_agree_with_the_radii_and_the_ellipsoid() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(62);
    for _ in 0..10 {
        let (q, base) = (rng.q(&model), rng.base());
        let com = center_of_mass(&model, &mut ws, &q, &base).unwrap();
        let cop = Vector3::new(com.x + 0.1, com.y, 0.0);
        let s = rmp_state(&model, &mut ws, &q, &base, Some(&cop), &Ground::default(), None).unwrap();
        let e = equimomental_ellipsoid(&model, &mut ws, &q, &base).unwrap();
        assert!((s.semi_axes - s.radii * (5.0f64 / 3.0).sqrt()).norm() < 1e-14);
        // Same axes up to order and sign, each with the ellipsoid's semi-axis.
        for k in 0..3 {
            let j = (0..3).max_by(|&a, &b| {
                s.rotation
                    .column(k)
                    .dot(&e.rotation.column(a))
                    .abs()
                    .total_cmp(&s.rotation.column(k).dot(&e.rotation.column(b)).abs())
            });
            let j = j.unwrap();
            assert!(s.rotation.column(k).dot(&e.rotation.column(j)).abs() > 1.0 - 1e-12);
            assert!(
                (s.semi_axes[k] - e.semi_axes[j]).abs() < 1e-12,
                "{} vs {}",
                s.semi_axes,
                e.semi_axes
            );
        }
    }
}

#[test]
fn a_solid_ellipsoid_gets_its_radii_from_the_point_mass_formula() {
    // Mass 5, semi-axes (3, 2, 1): sigma = (5, 10, 13). r_i^2 = 3 (sigma_j + sigma_k - sigma_i) / (2M):
    // (3/10)(23 - 5) = 5.4, (3/10)(18 - 10) = 2.4, (3/10)(15 - 13) = 0.6.
    let (a, b, g) = (0.3, 0.2, -0.1);
    let rot = rz_ry_rx(a, b, g);
    let inertia = rot * Matrix3::from_diagonal(&Vector3::new(5.0, 10.0, 13.0)) * rot.transpose();
    let com = Vector3::new(1.0, 2.0, 1.5);
    let cop = Vector3::new(1.5, 2.0, 0.0);
    let s = RmpState::from_centroidal(5.0, &com, &inertia, None, Some(&cop), &Ground::default(), None).unwrap();
    assert!(
        (s.radii - Vector3::new(5.4f64.sqrt(), 2.4f64.sqrt(), 0.6f64.sqrt())).norm() < 1e-12,
        "{}",
        s.radii
    );
    assert!((s.semi_axes - Vector3::new(3.0, 2.0, 1.0)).norm() < 1e-12);
    assert!((s.alpha - a).abs() < 1e-12 && (s.beta - b).abs() < 1e-12 && (s.gamma - g).abs() < 1e-12);
    // Leg: 0.5 m back along -x, 1.5 m up.
    assert!((s.leg_length - (0.25f64 + 2.25).sqrt()).abs() < 1e-12);
    assert!((s.theta - 1.5f64.atan2(0.5)).abs() < 1e-12 && (s.phi - PI).abs() < 1e-12);
    assert!(s.x_cop == 1.5 && s.y_cop == 2.0);
}

/// A smooth motion of the humanoid: every joint oscillating around a random
/// pose, the base turning `turns` times about z with a small wobble, and the
/// CoP circling 0.15 m around the CoM's ground projection.
struct Motion {
    q0: Vec<f64>,
    amplitude: Vec<f64>,
    frequency: Vec<f64>,
    phase: Vec<f64>,
    turns: f64,
}

impl Motion {
    fn new(rng: &mut Rng, model: &Model, turns: f64) -> Self {
        let n = model.nq();
        let q0: Vec<f64> = model
            .joints()
            .iter()
            .map(|j| {
                if j.lower.is_finite() {
                    0.5 * (j.lower + j.upper)
                } else {
                    0.0
                }
            })
            .collect();
        Self {
            q0: q0.iter().map(|x| x + 0.2 * rng.symmetric()).collect(),
            amplitude: (0..n).map(|_| 0.4 * rng.uniform()).collect(),
            frequency: (0..n).map(|_| 0.5 + rng.uniform()).collect(),
            phase: (0..n).map(|_| 2.0 * PI * rng.uniform()).collect(),
            turns,
        }
    }
    /// `(q, base, yaw)` at `t` in [0, 1].
    fn at(&self, t: f64) -> (Vec<f64>, Se3, f64) {
        let q = (0..self.q0.len())
            .map(|j| self.q0[j] + self.amplitude[j] * (2.0 * PI * self.frequency[j] * t + self.phase[j]).sin())
            .collect();
        let yaw = 2.0 * PI * self.turns * t;
        let tilt = Twist::new(0.1 * (3.0 * t).sin(), 0.1 * (5.0 * t).cos(), 0.0, 0.0, 0.0, 0.0);
        let base = Se3::new(rz_ry_rx(yaw, 0.0, 0.0), Vector3::new(0.3 * t, -0.2 * t, 0.68)) * exp_se3(&tilt);
        (q, base, yaw)
    }
}

/// The RMP states along `motion` at `samples` instants, chained or not.
fn sweep(model: &Model, motion: &Motion, samples: usize, chained: bool) -> Vec<(RmpState, f64)> {
    let mut ws = Workspace::new(model);
    let ground = Ground::default();
    let mut out: Vec<(RmpState, f64)> = Vec::with_capacity(samples);
    for i in 0..samples {
        let t = i as f64 / (samples - 1) as f64;
        let (q, base, yaw) = motion.at(t);
        let com = center_of_mass(model, &mut ws, &q, &base).unwrap();
        let cop = Vector3::new(
            com.x + 0.15 * (2.0 * PI * t).cos(),
            com.y + 0.15 * (2.0 * PI * t).sin(),
            0.0,
        );
        let previous = if chained { out.last().map(|(s, _)| s) } else { None };
        let s = rmp_state(model, &mut ws, &q, &base, Some(&cop), &ground, previous).unwrap();
        out.push((s, yaw));
    }
    out
}

/// The largest change of each coordinate between consecutive samples, and
/// the smallest `trace(R_prev^T R)`.
fn largest_steps(states: &[(RmpState, f64)]) -> ([f64; 11], f64) {
    let mut steps = [0.0f64; 11];
    let mut min_trace = 3.0f64;
    for w in states.windows(2) {
        let (a, b) = (w[0].0.coordinates(), w[1].0.coordinates());
        for k in 0..11 {
            steps[k] = steps[k].max((b[k] - a[k]).abs());
        }
        min_trace = min_trace.min((w[0].0.rotation.transpose() * w[1].0.rotation).trace());
    }
    (steps, min_trace)
}

#[test]
fn with_the_previous_state_the_coordinates_are_continuous() {
    let model = Model::humanoid();
    let mut rng = Rng(63);
    let motion = Motion::new(&mut rng, &model, 1.25);
    let samples = 1000;
    let chained = sweep(&model, &motion, samples, true);
    let (steps, min_trace) = largest_steps(&chained);
    println!("largest steps with previous: {steps:.4?}, min trace {min_trace:.6}");
    // Time step 1e-3: the joints move at most ~2.5e-3 rad, the base yaw 7.9e-3 rad per step.
    for (k, name) in COORDINATE_NAMES.iter().enumerate() {
        assert!(steps[k] < 0.02, "{name} jumps by {}", steps[k]);
    }
    assert!(min_trace > 3.0 - 1e-3);
    // Over 1.25 turns alpha unwraps beyond pi and follows the base heading.
    let (first, last) = (&chained[0], &chained[samples - 1]);
    let turned = last.0.alpha - first.0.alpha;
    assert!(
        (turned - (last.1 - first.1)).abs() < 0.5,
        "alpha turned {turned}, base {}",
        last.1 - first.1
    );
    // Every chained state still reconstructs the robot (same physics, other labels).
    let mut ws = Workspace::new(&model);
    for (i, (s, _)) in chained.iter().enumerate().step_by(97) {
        let (q, base, _) = motion.at(i as f64 / (samples - 1) as f64);
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
            .unwrap()
            .rotational;
        let (com, _, inertia) = reconstruct(&s.coordinates(), s.mass, &Ground::default());
        assert!((inertia - ig).norm() < 1e-9 * ig.norm() && (com - s.com).norm() < 1e-9);
    }
}

#[test]
fn without_the_previous_state_axes_swap_and_angles_wrap() {
    // The same motion, each sample on its own: the heading crosses 45 degrees
    // (x and y axes swap to stay nearest the world axes) and pi (alpha wraps).
    let model = Model::humanoid();
    let mut rng = Rng(63);
    let motion = Motion::new(&mut rng, &model, 1.25);
    let alone = sweep(&model, &motion, 1000, false);
    let (steps, min_trace) = largest_steps(&alone);
    println!("largest steps without previous: {steps:.4?}, min trace {min_trace:.6}");
    assert!(min_trace < 1.5, "expected an axis swap, min trace {min_trace}");
    assert!(steps[3] > 1.0, "expected alpha to jump");
}

#[test]
fn a_leg_passing_over_the_vertical_stays_continuous() {
    // Standing still while the CoP sweeps under the CoM along x: the leg tips
    // over the vertical in the x-z plane. With the previous state theta goes on
    // past pi/2 and phi stays 0; sample by sample, phi jumps from 0 to pi.
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q = vec![0.0; model.nq()];
    let base = Se3::from_translation(Vector3::new(0.0, 0.0, 0.68));
    let com = center_of_mass(&model, &mut ws, &q, &base).unwrap();
    let mut previous: Option<RmpState> = None;
    let mut alone_phis = Vec::new();
    for i in 0..=40 {
        let dx = 0.02 * (i as f64 - 20.3) / 20.0;
        let cop = Vector3::new(com.x + dx, com.y, 0.0);
        let s = rmp_state(
            &model,
            &mut ws,
            &q,
            &base,
            Some(&cop),
            &Ground::default(),
            previous.as_ref(),
        )
        .unwrap();
        if let Some(p) = &previous {
            assert!((s.theta - p.theta).abs() < 0.01, "theta {} after {}", s.theta, p.theta);
        }
        assert!(s.phi.abs() < 1e-12, "phi {}", s.phi);
        alone_phis.push(
            rmp_state(&model, &mut ws, &q, &base, Some(&cop), &Ground::default(), None)
                .unwrap()
                .phi,
        );
        previous = Some(s);
    }
    assert!(previous.unwrap().theta > PI / 2.0);
    assert!(
        alone_phis[0].abs() < 1e-12 && (alone_phis[40] - PI).abs() < 1e-12,
        "{alone_phis:?}"
    );
}

#[test]
fn bad_inputs_are_errors() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q = vec![0.0; model.nq()];
    let base = Se3::identity();
    let g = Ground::default();
    let cop = Vector3::new(0.0, 0.0, 0.0);
    let ok = rmp_state(&model, &mut ws, &q, &base, Some(&cop), &g, None).unwrap();
    let mut nan_q = q.clone();
    nan_q[2] = f64::NAN;
    assert!(matches!(
        rmp_state(&model, &mut ws, &nan_q, &base, Some(&cop), &g, None),
        Err(RmpError::InvalidInput(_))
    ));
    assert!(matches!(
        rmp_state(&model, &mut ws, &q[1..], &base, Some(&cop), &g, None),
        Err(RmpError::Shape(_))
    ));
    let nan_cop = Vector3::new(0.0, f64::NAN, 0.0);
    assert!(matches!(
        rmp_state(&model, &mut ws, &q, &base, Some(&nan_cop), &g, None),
        Err(RmpError::InvalidInput(_))
    ));
    let off_plane = Vector3::new(0.0, 0.0, 0.05);
    match rmp_state(&model, &mut ws, &q, &base, Some(&off_plane), &g, None) {
        Err(RmpError::InvalidInput(msg)) => assert!(msg.contains("off the ground plane"), "{msg}"),
        other => panic!("{other:?}"),
    }
    let flat = Ground {
        normal: Vector3::zeros(),
        ..g
    };
    assert!(matches!(
        rmp_state(&model, &mut ws, &q, &base, Some(&cop), &flat, None),
        Err(RmpError::InvalidInput(_))
    ));
    let mut bad_prev = ok;
    bad_prev.rotation[(0, 1)] = f64::INFINITY;
    assert!(matches!(
        rmp_state(&model, &mut ws, &q, &base, Some(&cop), &g, Some(&bad_prev)),
        Err(RmpError::InvalidInput(_))
    ));
}

#[test]
fn one_pass_sample_equals_the_separate_algorithms() {
    use rmp_core::algorithm::{center_of_pressure, centroidal_momentum, centroidal_momentum_rate, rmp_sample};
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(606);
    let ground = Ground::default();
    let mut previous = None;
    for _ in 0..5 {
        let (q, base) = (rng.q(&model), Se3::from_translation(Vector3::new(0.0, 0.0, 0.7)));
        let small = |rng: &mut Rng| (0..model.nq()).map(|_| 0.3 * rng.symmetric()).collect::<Vec<f64>>();
        let (qd, qdd) = (small(&mut rng), small(&mut rng));
        let (v0, a0) = (rng.twist(0.2), rng.twist(0.2));
        let robot = RobotState {
            q: &q,
            base,
            qdot: &qd,
            v0,
        };
        let acceleration = GeneralizedAcceleration { qddot: &qdd, a0 };
        let sample = rmp_sample(&model, &mut ws, &robot, &acceleration, &ground, previous.as_ref()).unwrap();
        let contact = center_of_pressure(&model, &mut ws, &robot, &acceleration, &ground).unwrap();
        let state = rmp_state(
            &model,
            &mut ws,
            &q,
            &base,
            Some(&contact.cop),
            &ground,
            previous.as_ref(),
        )
        .unwrap();
        let h = centroidal_momentum(&model, &mut ws, &robot).unwrap();
        let dh = centroidal_momentum_rate(&model, &mut ws, &robot, &acceleration).unwrap();
        assert!((sample.contact.unwrap().cop - contact.cop).norm() < 1e-12);
        assert!((sample.contact.unwrap().force - contact.force).norm() < 1e-9);
        assert!((sample.momentum - h).norm() < 1e-12 && (sample.momentum_rate - dh).norm() < 1e-9);
        for (a, b) in sample.state.coordinates().iter().zip(state.coordinates()) {
            assert!((a - b).abs() < 1e-10, "{a} vs {b}");
        }
        previous = Some(sample.state);
    }
}

/// The humanoid standing still, swaying as a rigid body about its ankle
/// point `pivot` (on the ground, under the CoM at rest) in a figure-eight of
/// amplitude `amp` rad: the CoM passes over the CoP, which stays at `pivot`.
/// Returns `(base, pivot, world angular velocity)` at `t`.
fn sway(base0: &Se3, pivot: &Vector3<f64>, amp: f64, t: f64) -> (Se3, Vector3<f64>) {
    let w = 2.0 * PI * 0.5;
    let angles = Vector3::new(
        amp * (w * t).sin(),
        amp * (2.0 * w * t + 0.3).sin() - amp * 0.3f64.sin(),
        0.0,
    );
    let rates = Vector3::new(amp * w * (w * t).cos(), 2.0 * amp * w * (2.0 * w * t + 0.3).cos(), 0.0);
    // Rotation exp(angles) about the pivot: T = [E, pivot - E pivot] T0.
    let e = rmp_core::spatial::exp_so3(&angles);
    let pose = Se3::new(e, pivot - e * pivot) * *base0;
    // The world angular velocity of exp(angles(t)) (right Jacobian form, numerically).
    let h = 1e-6;
    let ep = rmp_core::spatial::exp_so3(&(angles + rates * h));
    let em = rmp_core::spatial::exp_so3(&(angles - rates * h));
    let wx = (ep - em) / (2.0 * h) * e.transpose();
    (pose, Vector3::new(wx[(2, 1)], wx[(0, 2)], wx[(1, 0)]))
}

#[test]
fn a_standing_sway_is_smooth_in_tilt_quaternion_and_euler_angles() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q = vec![0.0; model.nq()];
    let base0 = Se3::from_translation(Vector3::new(0.0, 0.0, 0.68));
    let com0 = center_of_mass(&model, &mut ws, &q, &base0).unwrap();
    let pivot = Vector3::new(com0.x, com0.y, 0.0);
    let (dt, amp) = (2e-3, 0.03);
    let mut previous: Option<RmpState> = None;
    let (mut held, mut released, mut min_tilt) = (0, 0, f64::INFINITY);
    for i in 0..=2000 {
        let t = i as f64 * dt;
        let (base, omega) = sway(&base0, &pivot, amp, t);
        let s = rmp_state(
            &model,
            &mut ws,
            &q,
            &base,
            Some(&pivot),
            &Ground::default(),
            previous.as_ref(),
        )
        .unwrap();
        let d = s.com - s.cop;
        // The tilt chart is exact: the unit leg vector's horizontal components.
        assert!((s.tilt - d.xy() / d.norm()).norm() < 1e-15);
        min_tilt = min_tilt.min(s.tilt.norm());
        // The quaternion is the rotation.
        assert!((s.quaternion.to_rotation_matrix().into_inner() - s.rotation).norm() < 1e-12);
        if let Some(p) = &previous {
            // Bounds from the motion's own speed: the CoM moves by at most
            // |omega| |r_G - pivot| dt, so the unit leg vector (hence the tilt)
            // by at most |omega| dt; the axes turn with the rigid body by
            // |omega| dt, the quaternion (chordal) by |omega| dt / 2, the Z-Y-X
            // angles by (1 + 1/cos(beta)) |omega| dt. 10% slack for the change
            // of omega within the step.
            let turn = 1.1 * omega.norm().max(sway(&base0, &pivot, amp, t - dt).1.norm()) * dt;
            assert!(
                (s.tilt - p.tilt).norm() <= turn,
                "tilt step {} > {turn}",
                (s.tilt - p.tilt).norm()
            );
            let dq = (s.quaternion.coords - p.quaternion.coords).norm();
            assert!(dq <= turn / 2.0, "quaternion step {dq} > {}", turn / 2.0);
            let euler = (1.0 + 1.0 / s.beta.cos()) * turn;
            for (a, b) in [(s.alpha, p.alpha), (s.beta, p.beta), (s.gamma, p.gamma)] {
                assert!((a - b).abs() <= euler, "Euler step {} > {euler}", (a - b).abs());
            }
            if s.phi_held && !p.phi_held {
                held += 1;
            }
            if !s.phi_held && p.phi_held {
                released += 1;
            }
            // theta stays continuous, held or not (within the release jump).
            assert!(
                (s.theta - p.theta).abs() < turn + 2.0 * PHI_RELEASE_TILT.asin(),
                "theta {} after {}",
                s.theta,
                p.theta
            );
        }
        previous = Some(s);
    }
    // The sway really passes over the vertical and through the hold band.
    assert!(min_tilt < 1e-4, "min tilt {min_tilt}");
    assert!(held >= 2 && released >= 2, "held {held}, released {released}");
}

#[test]
fn phi_hold_keeps_the_coordinates_honest() {
    // While held, (r_l, theta, phi) give the leg's height exactly and miss its
    // horizontal part by at most sqrt(2) r_l |tilt|; theta is the exact elevation.
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q = vec![0.0; model.nq()];
    let base = Se3::from_translation(Vector3::new(0.0, 0.0, 0.68));
    let com = center_of_mass(&model, &mut ws, &q, &base).unwrap();
    let g = Ground::default();
    let far = Vector3::new(com.x - 0.01, com.y, 0.0);
    let mut previous = rmp_state(&model, &mut ws, &q, &base, Some(&far), &g, None).unwrap();
    for k in 0..50 {
        // The CoP circles 0.5 mm around the CoM's projection.
        let a = 0.3 * k as f64;
        let cop = Vector3::new(com.x + 5e-4 * a.cos(), com.y + 5e-4 * a.sin(), 0.0);
        let s = rmp_state(&model, &mut ws, &q, &base, Some(&cop), &g, Some(&previous)).unwrap();
        if k > 0 {
            assert!(s.phi_held && s.phi == previous.phi);
        }
        let (rebuilt, _, _) = reconstruct(&s.coordinates(), s.mass, &g);
        assert!((rebuilt - s.com).norm() <= std::f64::consts::SQRT_2 * s.leg_length * s.tilt.norm() + 1e-12);
        assert!((rebuilt.z - s.com.z).abs() < 1e-12);
        let d = s.com - s.cop;
        assert!((s.theta.sin() - d.z / d.norm()).abs() < 1e-12);
        previous = s;
    }
}

#[test]
fn axes_stay_continuous_through_equal_principal_moments() {
    // An axisymmetric body under rounding noise, sample after sample: with the
    // previous state the axes do not wander in the plane of the equal moments.
    let mut rng = Rng(9);
    let g = Ground::default();
    let (com, cop) = (Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.01, 0.0, 0.0));
    let tilted = exp_se3(&Twist::new(0.2, 0.4, -0.3, 0.0, 0.0, 0.0)).rotation;
    let inertia = tilted * Matrix3::from_diagonal(&Vector3::new(4.0, 4.0, 1.5)) * tilted.transpose();
    let noisy = |rng: &mut Rng| {
        let n = Matrix3::from_fn(|_, _| rng.symmetric());
        inertia + (n + n.transpose()) * (1e-12 * inertia.norm())
    };
    let first = RmpState::from_centroidal(10.0, &com, &noisy(&mut rng), None, Some(&cop), &g, None).unwrap();
    assert!(first.moment_gap < 1e-9);
    let mut previous = first;
    for _ in 0..200 {
        let s = RmpState::from_centroidal(10.0, &com, &noisy(&mut rng), None, Some(&cop), &g, Some(&previous)).unwrap();
        assert!(
            (s.rotation - previous.rotation).norm() < 1e-9,
            "axes moved by {}",
            (s.rotation - previous.rotation).norm()
        );
        assert!((s.quaternion.coords - previous.quaternion.coords).norm() < 1e-9);
        for (a, b) in [
            (s.alpha, previous.alpha),
            (s.beta, previous.beta),
            (s.gamma, previous.gamma),
        ] {
            assert!((a - b).abs() < 1e-9);
        }
        assert!((s.centroidal_inertia() - inertia).norm() < 1e-9 * inertia.norm());
        previous = s;
    }
    assert!((previous.rotation - first.rotation).norm() < 1e-8);
}

#[test]
fn the_quaternion_sign_follows_the_previous_state() {
    // A full turn about z: without the previous state w >= 0 flips the sign
    // at half a turn; with it the quaternion is continuous.
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q = vec![0.0; model.nq()];
    let g = Ground::default();
    let mut previous: Option<RmpState> = None;
    for i in 0..=100 {
        let yaw = 2.0 * PI * i as f64 / 100.0;
        let base = Se3::new(rz_ry_rx(yaw, 0.0, 0.0), Vector3::new(0.0, 0.0, 0.68));
        let com = center_of_mass(&model, &mut ws, &q, &base).unwrap();
        let cop = Vector3::new(com.x + 0.02, com.y, 0.0);
        let s = rmp_state(&model, &mut ws, &q, &base, Some(&cop), &g, previous.as_ref()).unwrap();
        let alone = rmp_state(&model, &mut ws, &q, &base, Some(&cop), &g, None).unwrap();
        assert!(alone.quaternion.w >= 0.0);
        if let Some(p) = &previous {
            assert!((s.quaternion.coords - p.quaternion.coords).norm() < 0.05);
        }
        previous = Some(s);
    }
    // After a full turn the continuous quaternion is -(the start).
    assert!(previous.unwrap().quaternion.w < -0.99);
}

#[test]
fn flight_gives_the_rmp_without_its_leg() {
    use rmp_core::algorithm::{center_of_pressure, rmp_sample};
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let z = vec![0.0; model.nq()];
    let base = Se3::from_translation(Vector3::new(0.0, 0.0, 0.68));
    let g = Ground::default();
    let standing = rmp_state(&model, &mut ws, &z, &base, Some(&Vector3::zeros()), &g, None).unwrap();
    // Pulled down at 2 g: the ground would have to pull, no CoP.
    let a0 = Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, -2.0 * 9.81);
    let v0 = Twist::new(0.3, -0.1, 0.2, 0.0, 0.0, -1.0);
    let (robot, falling) = (
        RobotState {
            q: &z,
            base,
            qdot: &z,
            v0,
        },
        GeneralizedAcceleration { qddot: &z, a0 },
    );
    assert!(matches!(
        center_of_pressure(&model, &mut ws, &robot, &falling, &g),
        Err(RmpError::Undefined(_))
    ));
    let sample = rmp_sample(&model, &mut ws, &robot, &falling, &g, Some(&standing)).unwrap();
    let s = sample.state;
    assert!(s.flight && sample.contact.is_none());
    let c = s.coordinates();
    assert!(c[6..].iter().all(|x| x.is_nan()) && c[..6].iter().all(|x| x.is_finite()));
    assert!(s.cop.iter().all(|x| x.is_nan()) && s.tilt.iter().all(|x| x.is_nan()));
    assert!(s.radii == standing.radii && s.rotation == standing.rotation && s.com == standing.com);
    // The rigid robot turns with the base: omega = R0 w0.
    let omega = base.rotation * Vector3::new(0.3, -0.1, 0.2);
    assert!((s.angular_velocity.unwrap() - omega).norm() < 1e-12);
    // The same through rmp_state without a CoP; a flight state is a valid previous.
    let f = rmp_state(&model, &mut ws, &z, &base, None, &g, Some(&s)).unwrap();
    assert!(f.flight && f.quaternion == s.quaternion && f.angular_velocity.is_none());
    let back = rmp_state(&model, &mut ws, &z, &base, Some(&Vector3::zeros()), &g, Some(&f)).unwrap();
    assert!(!back.flight && (back.theta - standing.theta).abs() < 1e-12);
}

#[test]
fn angular_velocity_reproduces_the_angular_momentum() {
    use rmp_core::algorithm::{centroidal_momentum, rmp_state_with_velocity};
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let mut rng = Rng(31);
    let g = Ground::default();
    for _ in 0..10 {
        let (q, base) = (rng.q(&model), rng.base());
        let qd: Vec<f64> = (0..model.nq()).map(|_| rng.symmetric()).collect();
        let v0 = rng.twist(1.0);
        let robot = RobotState {
            q: &q,
            base,
            qdot: &qd,
            v0,
        };
        let s = rmp_state_with_velocity(&model, &mut ws, &robot, None, &g, None).unwrap();
        let h = centroidal_momentum(&model, &mut ws, &robot).unwrap();
        let k = Vector3::new(h[0], h[1], h[2]);
        assert!((s.angular_momentum.unwrap() - k).norm() < 1e-12 * k.norm().max(1.0));
        // I_G omega = k_G with I_G from the centroidal CRB inertia.
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal)
            .unwrap()
            .rotational;
        assert!((ig * s.angular_velocity.unwrap() - k).norm() < 1e-10 * k.norm().max(1.0));
    }
    // Joints frozen: omega is the rigid body's, R0 w0.
    let (q, base) = (rng.q(&model), rng.base());
    let v0 = rng.twist(1.0);
    let z = vec![0.0; model.nq()];
    let s = rmp_state_with_velocity(
        &model,
        &mut ws,
        &RobotState {
            q: &q,
            base,
            qdot: &z,
            v0,
        },
        None,
        &g,
        None,
    )
    .unwrap();
    assert!((s.angular_velocity.unwrap() - base.rotation * Vector3::new(v0[0], v0[1], v0[2])).norm() < 1e-10);
}

#[test]
fn axes_follow_the_body_when_two_moments_cross() {
    // I(t) = Rz(w t) diag(a + e t, a - e t, b) Rz(w t)^T: the principal axes
    // turn at w about z while the two horizontal moments pass through
    // equality at t = 0. With the previous state, each step of the axes is
    // within 2 w dt (the degenerate instant keeps the previous axes, the next
    // sample catches up), and the quaternion and Euler angles alike.
    let g = Ground::default();
    let (com, cop) = (Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.05, 0.0, 0.0));
    let (w, e, dt) = (0.5, 0.4, 1e-3);
    let mut previous: Option<RmpState> = None;
    let mut min_gap = f64::INFINITY;
    for i in -200..=200 {
        let t = i as f64 * dt;
        let rz = rz_ry_rx(w * t, 0.0, 0.0);
        let inertia = rz * Matrix3::from_diagonal(&Vector3::new(3.0 + e * t, 3.0 - e * t, 4.5)) * rz.transpose();
        let s = RmpState::from_centroidal(10.0, &com, &inertia, None, Some(&cop), &g, previous.as_ref()).unwrap();
        min_gap = min_gap.min(s.moment_gap);
        assert!((s.centroidal_inertia() - inertia).norm() < 1e-9 * inertia.norm());
        if let Some(p) = &previous {
            let turn = (p.rotation.transpose() * s.rotation).trace();
            let angle = ((turn - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
            assert!(angle <= 2.0 * w * dt * (1.0 + 1e-6), "t = {t}: axes turned by {angle}");
            assert!((s.quaternion.coords - p.quaternion.coords).norm() <= w * dt * (1.0 + 1e-6));
            for (a, b) in [(s.alpha, p.alpha), (s.beta, p.beta), (s.gamma, p.gamma)] {
                assert!((a - b).abs() <= 2.0 * (1.0 + 1.0 / s.beta.cos()) * w * dt, "t = {t}");
            }
        }
        previous = Some(s);
    }
    assert!(min_gap < 1e-9, "the moments do cross: {min_gap}");
}
