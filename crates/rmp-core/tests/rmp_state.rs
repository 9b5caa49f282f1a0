//! The 11 RMP coordinates (Table 1): they reconstruct the CoM and the centroidal
//! CRB inertia, agree with the equimomental ellipsoid (eq. 18), and stay
//! continuous along a trajectory when the previous state is passed. (That the
//! reduction does not allocate is proven in `tests/tests/alloc_free.rs`.)

mod common;
use common::*;
use nalgebra::{Matrix3, Vector3};
use rmp_core::algorithm::rmp_state::COORDINATE_NAMES;
use rmp_core::algorithm::{
    center_of_mass, crb_inertia, equimomental_ellipsoid,
    rmp_state, Ground, RmpState,
};
use rmp_core::spatial::exp_se3;
use rmp_core::{InertiaFrame, Model, RmpError, Se3, Twist, Workspace};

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
    assert_eq!(COORDINATE_NAMES, ["r1", "r2", "r3", "alpha", "beta", "gamma", "r_l", "theta", "phi", "x_cop", "y_cop"]);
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
        let s = rmp_state(&model, &mut ws, &q, &base, &cop, &ground, None).unwrap();
        let (com, cop_rebuilt, inertia) = reconstruct(&s.coordinates(), m, &ground);
        let com_expected = brute_com(&model, &q, &base);
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal).unwrap().rotational;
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
        let s = rmp_state(&model, &mut ws, &q, &base, &cop, &Ground::default(), None).unwrap();
        let e = equimomental_ellipsoid(&model, &mut ws, &q, &base).unwrap();
        assert!((s.semi_axes - s.radii * (5.0f64 / 3.0).sqrt()).norm() < 1e-14);
        // Same axes up to order and sign, each with the ellipsoid's semi-axis.
        for k in 0..3 {
            let j = (0..3).max_by(|&a, &b| {
                s.rotation.column(k).dot(&e.rotation.column(a)).abs().total_cmp(&s.rotation.column(k).dot(&e.rotation.column(b)).abs())
            });
            let j = j.unwrap();
            assert!(s.rotation.column(k).dot(&e.rotation.column(j)).abs() > 1.0 - 1e-12);
            assert!((s.semi_axes[k] - e.semi_axes[j]).abs() < 1e-12, "{} vs {}", s.semi_axes, e.semi_axes);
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
    let s = RmpState::from_centroidal(5.0, &com, &inertia, &cop, &Ground::default(), None).unwrap();
    assert!((s.radii - Vector3::new(5.4f64.sqrt(), 2.4f64.sqrt(), 0.6f64.sqrt())).norm() < 1e-12, "{}", s.radii);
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
        let q0: Vec<f64> = model.joints().iter().map(|j| if j.lower.is_finite() { 0.5 * (j.lower + j.upper) } else { 0.0 }).collect();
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
        let q = (0..self.q0.len()).map(|j| self.q0[j] + self.amplitude[j] * (2.0 * PI * self.frequency[j] * t + self.phase[j]).sin()).collect();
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
        let cop = Vector3::new(com.x + 0.15 * (2.0 * PI * t).cos(), com.y + 0.15 * (2.0 * PI * t).sin(), 0.0);
        let previous = if chained { out.last().map(|(s, _)| s) } else { None };
        let s = rmp_state(model, &mut ws, &q, &base, &cop, &ground, previous).unwrap();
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
    assert!((turned - (last.1 - first.1)).abs() < 0.5, "alpha turned {turned}, base {}", last.1 - first.1);
    // Every chained state still reconstructs the robot (same physics, other labels).
    let mut ws = Workspace::new(&model);
    for (i, (s, _)) in chained.iter().enumerate().step_by(97) {
        let (q, base, _) = motion.at(i as f64 / (samples - 1) as f64);
        let ig = crb_inertia(&model, &mut ws, &q, &base, InertiaFrame::Centroidal).unwrap().rotational;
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
        let s = rmp_state(&model, &mut ws, &q, &base, &cop, &Ground::default(), previous.as_ref()).unwrap();
        if let Some(p) = &previous {
            assert!((s.theta - p.theta).abs() < 0.01, "theta {} after {}", s.theta, p.theta);
        }
        assert!(s.phi.abs() < 1e-12, "phi {}", s.phi);
        alone_phis.push(rmp_state(&model, &mut ws, &q, &base, &cop, &Ground::default(), None).unwrap().phi);
        previous = Some(s);
    }
    assert!(previous.unwrap().theta > PI / 2.0);
    assert!(alone_phis[0].abs() < 1e-12 && (alone_phis[40] - PI).abs() < 1e-12, "{alone_phis:?}");
}

#[test]
fn bad_inputs_are_errors() {
    let model = Model::humanoid();
    let mut ws = Workspace::new(&model);
    let q = vec![0.0; model.nq()];
    let base = Se3::identity();
    let g = Ground::default();
    let cop = Vector3::new(0.0, 0.0, 0.0);
    let ok = rmp_state(&model, &mut ws, &q, &base, &cop, &g, None).unwrap();
    let mut nan_q = q.clone();
    nan_q[2] = f64::NAN;
    assert!(matches!(rmp_state(&model, &mut ws, &nan_q, &base, &cop, &g, None), Err(RmpError::InvalidInput(_))));
    assert!(matches!(rmp_state(&model, &mut ws, &q[1..], &base, &cop, &g, None), Err(RmpError::Shape(_))));
    let nan_cop = Vector3::new(0.0, f64::NAN, 0.0);
    assert!(matches!(rmp_state(&model, &mut ws, &q, &base, &nan_cop, &g, None), Err(RmpError::InvalidInput(_))));
    let off_plane = Vector3::new(0.0, 0.0, 0.05);
    match rmp_state(&model, &mut ws, &q, &base, &off_plane, &g, None) {
        Err(RmpError::InvalidInput(msg)) => assert!(msg.contains("off the ground plane"), "{msg}"),
        other => panic!("{other:?}"),
    }
    let flat = Ground { normal: Vector3::zeros(), ..g };
    assert!(matches!(rmp_state(&model, &mut ws, &q, &base, &cop, &flat, None), Err(RmpError::InvalidInput(_))));
    let mut bad_prev = ok;
    bad_prev.rotation[(0, 1)] = f64::INFINITY;
    assert!(matches!(rmp_state(&model, &mut ws, &q, &base, &cop, &g, Some(&bad_prev)), Err(RmpError::InvalidInput(_))));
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
        let sample = rmp_sample(&model, &mut ws, &q, &base, &qd, &v0, &qdd, &a0, &ground, previous.as_ref()).unwrap();
        let contact = center_of_pressure(&model, &mut ws, &q, &base, &qd, &v0, &qdd, &a0, &ground).unwrap();
        let state = rmp_state(&model, &mut ws, &q, &base, &contact.cop, &ground, previous.as_ref()).unwrap();
        let h = centroidal_momentum(&model, &mut ws, &q, &base, &qd, &v0).unwrap();
        let dh = centroidal_momentum_rate(&model, &mut ws, &q, &base, &qd, &v0, &qdd, &a0).unwrap();
        assert!((sample.contact.cop - contact.cop).norm() < 1e-12);
        assert!((sample.contact.force - contact.force).norm() < 1e-9);
        assert!((sample.momentum - h).norm() < 1e-12 && (sample.momentum_rate - dh).norm() < 1e-9);
        for (a, b) in sample.state.coordinates().iter().zip(state.coordinates()) {
            assert!((a - b).abs() < 1e-10, "{a} vs {b}");
        }
        previous = Some(sample.state);
    }
}
