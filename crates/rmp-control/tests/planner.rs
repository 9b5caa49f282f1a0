//! The step planner: the capture point against a flywheel LIPM simulation,
//! planned steps inside the reachable region for random states (the feet
//! never cross), the foot choice, closing steps, the hull, determinism.

mod step_common;

use nalgebra::{Vector2, Vector3};
use rmp_control::planner::{
    capture_point, convex_hull, inside_convex, CentroidalState, MeasuredState, PlannerEvent, StepKind, StepPlanner,
};
use step_common::{config, foot, standing, Rng};

/// The flywheel LIPM `c'' = omega0^2 (c - p) - (k' x e_z) / (M z)` with the
/// spin taken out at the rate `1/tau` (`k' = -k / tau`), CoP fixed at `p`,
/// by RK4; returns the CoM and its velocity at `t_end`.
fn simulate(start: &CentroidalState, p: Vector2<f64>, tau: f64, t_end: f64, dt: f64) -> (Vector2<f64>, Vector2<f64>) {
    let (m, z, g) = (35.0, 0.7, 9.81);
    let w2 = g / z;
    let f = |s: [f64; 6]| {
        let (kx, ky) = (s[4], s[5]);
        let (dkx, dky) = (-kx / tau, -ky / tau);
        [
            s[2],
            s[3],
            w2 * (s[0] - p.x) - dky / (m * z),
            w2 * (s[1] - p.y) + dkx / (m * z),
            dkx,
            dky,
        ]
    };
    let c = start.com;
    let v = start.com_velocity;
    let k = start.angular_momentum;
    let mut s = [c.x, c.y, v.x, v.y, k.x, k.y];
    let add = |a: [f64; 6], b: [f64; 6], h: f64| std::array::from_fn::<f64, 6, _>(|i| a[i] + h * b[i]);
    for _ in 0..(t_end / dt).round() as usize {
        let k1 = f(s);
        let k2 = f(add(s, k1, 0.5 * dt));
        let k3 = f(add(s, k2, 0.5 * dt));
        let k4 = f(add(s, k3, dt));
        s = std::array::from_fn(|i| s[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    (Vector2::new(s[0], s[1]), Vector2::new(s[2], s[3]))
}

#[test]
fn the_com_comes_to_rest_over_the_capture_point_with_the_spin_term() {
    let limits = config().resolve().unwrap();
    let omega = limits.omega0;
    let mut rng = Rng(11);
    for _ in 0..5 {
        let state = CentroidalState {
            com: Vector3::new(rng.symmetric(0.05), rng.symmetric(0.05), 0.7),
            com_velocity: Vector3::new(rng.symmetric(0.5), rng.symmetric(0.5), 0.0),
            angular_momentum: Vector3::new(rng.symmetric(3.0), rng.symmetric(3.0), 0.0),
        };
        // The spin taken out at the rate 1/tau: the point of capture is the
        // spin term weighed by 1 / (1 + omega0 tau) (planner's doc), exact.
        let tau = 0.05;
        let xi = capture_point(&state, &limits, 1.0 / (1.0 + omega * tau));
        // Its divergent component `c + v / omega0 - p` stays zero (to the
        // integration's error, amplified by exp(omega0 t)) and the CoM
        // converges at exp(-omega0 t).
        let (c, v) = simulate(&state, xi, tau, 1.5, 1e-4);
        let divergent = c + v / omega - xi;
        assert!(divergent.norm() < 1e-9, "divergent component {divergent}");
        let start = (state.com.xy() - xi).norm();
        assert!((c - xi).norm() < 2.0 * start * (-omega * 1.5).exp(), "{c} vs {xi}");
        // Without the spin term, the CoM runs away from that CoP.
        let plain = capture_point(&state, &limits, 0.0);
        let (c, _) = simulate(&state, plain, tau, 1.5, 1e-4);
        let spin_shift = (xi - plain).norm();
        assert!((c - plain).norm() > 10.0 * spin_shift, "{c} vs {plain}");
        // An almost instant spin removal: the point of the formula itself.
        let tau = 1e-4;
        let xi = capture_point(&state, &limits, 1.0);
        let (c, v) = simulate(&state, xi, tau, 1.0, 1e-5);
        let divergent = c + v / omega - xi;
        let full_shift = (xi - plain).norm();
        let expected = full_shift * omega * tau / (1.0 + omega * tau) * (omega * 1.0).exp();
        assert!(
            (divergent.norm() - expected).abs() < 1e-3 * expected + 1e-9,
            "{divergent} vs {expected}"
        );
    }
}

#[test]
fn standing_still_takes_no_step_and_a_forward_push_steps_with_the_right_foot() {
    let mut planner = StepPlanner::new(&config()).unwrap();
    for _ in 0..100 {
        assert_eq!(
            planner.update(&standing(0.24, Vector3::zeros()), 0.002),
            PlannerEvent::None
        );
    }
    match planner.update(&standing(0.24, Vector3::new(0.6, 0.0, 0.0)), 0.002) {
        PlannerEvent::Started(step) => {
            assert_eq!((step.foot, step.kind), (1, StepKind::Capture));
            assert!(step.target.x > 0.1, "{}", step.target);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_push_to_the_left_steps_with_the_left_foot_and_the_right_foot_closes_in() {
    let mut planner = StepPlanner::new(&config()).unwrap();
    let mut state = standing(0.24, Vector3::new(0.0, 0.9, 0.0));
    let step = match planner.update(&state, 0.002) {
        PlannerEvent::Started(step) => step,
        other => panic!("{other:?}"),
    };
    assert_eq!(step.foot, 0);
    // Land it wide (at the largest width) and bring the CoM over it.
    state.feet[0] = foot(0.0, state.feet[1].position.y + 0.47, 0.0);
    let mut landed = false;
    for _ in 0..200 {
        if let PlannerEvent::Landed(0) = planner.update(&state, 0.002) {
            landed = true;
            break;
        }
    }
    assert!(landed);
    state.centroidal.com = Vector3::new(0.0, state.feet[0].position.y, 0.7);
    state.centroidal.com_velocity = Vector3::zeros();
    match planner.update(&state, 0.002) {
        PlannerEvent::Started(step) => {
            assert_eq!((step.foot, step.kind), (1, StepKind::Closing));
            assert!(
                (state.feet[0].position.y - step.target.y - 0.24).abs() < 1e-12,
                "{}",
                step.target
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn planned_steps_stay_reachable_and_the_feet_never_cross() {
    let c = config();
    let limits = c.resolve().unwrap();
    let mut rng = Rng(2024);
    let mut started = 0;
    for _ in 0..400 {
        let mut planner = StepPlanner::new(&c).unwrap();
        let yaw = rng.symmetric(0.5);
        let width = 0.15 + 0.4 * rng.uniform();
        let (s, co) = yaw.sin_cos();
        let half = Vector2::new(-s, co) * 0.5 * width + Vector2::new(co, s) * rng.symmetric(0.15);
        let state = MeasuredState {
            centroidal: CentroidalState {
                com: Vector3::new(rng.symmetric(0.1), rng.symmetric(0.1), 0.7),
                com_velocity: Vector3::new(rng.symmetric(2.0), rng.symmetric(2.0), 0.0),
                angular_momentum: Vector3::new(rng.symmetric(5.0), rng.symmetric(5.0), rng.symmetric(1.0)),
            },
            feet: [
                foot(half.x, half.y, yaw + rng.symmetric(0.2)),
                foot(-half.x, -half.y, yaw + rng.symmetric(0.2)),
            ],
        };
        let mut steps = vec![];
        for tick in 0..60 {
            let mut s = state;
            // The swing foot in the air (no touchdown).
            if let Some(swing) = planner.swing() {
                s.feet[swing.step.foot].contact = Some(false);
            }
            s.centroidal.com_velocity.x += 0.01 * tick as f64;
            match planner.update(&s, 0.002) {
                PlannerEvent::Started(step) | PlannerEvent::Replanned(step) => steps.push((step, s)),
                _ => {}
            }
        }
        started += usize::from(!steps.is_empty());
        for (step, s) in steps {
            let stance = &s.feet[1 - step.foot];
            let d = step.target.xy() - stance.position.xy();
            let (sn, cs) = stance.yaw.sin_cos();
            let (ahead, left) = (cs * d.x + sn * d.y, -sn * d.x + cs * d.y);
            let side = if step.foot == 0 { left } else { -left };
            assert!(ahead.abs() <= limits.max_reach + 1e-12, "{ahead}");
            assert!(
                side >= limits.min_width - 1e-12 && side <= limits.max_width + 1e-12,
                "{side}"
            );
            assert!((step.target.z - (-limits.sink)).abs() < 1e-12);
        }
    }
    assert!(started > 100, "only {started} of 400 stepped");
}

#[test]
fn the_planner_is_deterministic() {
    let run = || {
        let mut planner = StepPlanner::new(&config()).unwrap();
        let mut rng = Rng(99);
        (0..300)
            .map(|_| {
                let v = Vector3::new(rng.symmetric(1.5), rng.symmetric(1.5), 0.0);
                planner.update(&standing(0.24, v), 0.002)
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

#[test]
fn the_hull_holds_every_point_and_is_convex() {
    let mut rng = Rng(5);
    for _ in 0..200 {
        let n = 3 + (rng.uniform() * 20.0) as usize;
        let points: Vec<_> = (0..n)
            .map(|_| Vector2::new(rng.symmetric(1.0), rng.symmetric(1.0)))
            .collect();
        let mut sorted = points.clone();
        let mut hull = vec![Vector2::zeros(); n + 1];
        let m = convex_hull(&mut sorted, &mut hull);
        let hull = &hull[..m];
        assert!(m >= 3);
        for p in &points {
            assert!(inside_convex(hull, *p), "{p}");
        }
        for v in hull {
            assert!(points.contains(v));
        }
        // The centroid is inside; far points are not.
        assert!(!inside_convex(hull, Vector2::new(1.5, 0.0)) && !inside_convex(hull, Vector2::new(0.0, -1.5)));
    }
    let mut square = [
        Vector2::new(1.0, 1.0),
        Vector2::new(0.0, 0.0),
        Vector2::new(0.5, 0.5),
        Vector2::new(1.0, 0.0),
        Vector2::new(0.0, 1.0),
        Vector2::new(0.5, 0.0),
    ];
    let mut hull = [Vector2::zeros(); 7];
    let m = convex_hull(&mut square, &mut hull);
    assert_eq!(
        &hull[..m],
        &[
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(1.0, 1.0),
            Vector2::new(0.0, 1.0)
        ]
    );
}
