//! The swing trajectory: endpoints, the minimum-jerk curve, finite
//! differences, continuity at a re-target, touchdown detection.

mod step_common;

use nalgebra::Vector3;
use rmp_control::swing::{FootSignal, SwingShape, SwingTrajectory, TouchdownThresholds};
use step_common::Rng;

const SHAPE: SwingShape = SwingShape {
    duration: 0.15,
    height: 0.04,
    touchdown_speed: 0.2,
    min_segment: 0.075,
};

fn close(a: Vector3<f64>, b: Vector3<f64>, tol: f64) -> bool {
    (a - b).amax() <= tol
}

#[test]
fn endpoints_and_mid_swing_height() {
    let start = Vector3::new(0.0, -0.1, 0.0);
    let target = Vector3::new(0.3, -0.25, -0.01);
    let s = SwingTrajectory::new(SHAPE, start, target);
    let [p0, v0, a0] = s.sample(0.0);
    assert!(close(p0, start, 1e-15) && close(v0, Vector3::zeros(), 1e-15));
    // At rest in the plane; the bump starts with the curvature 32 h / T^2.
    assert!(
        close(a0, Vector3::new(0.0, 0.0, 32.0 * 0.04 / (0.15 * 0.15)), 1e-9),
        "{a0}"
    );
    let [p1, v1, a1] = s.sample(0.15);
    assert!(close(p1, target, 1e-12), "{p1}");
    assert!(close(v1, Vector3::new(0.0, 0.0, -0.2), 1e-12), "{v1}");
    assert!(close(a1.xy().push(0.0), Vector3::zeros(), 1e-9));
    // In the plane, from rest: the minimum-jerk curve 10 s^3 - 15 s^4 + 6 s^5.
    for k in 0..=10 {
        let s_ = k as f64 / 10.0;
        let blend = 10.0 * s_.powi(3) - 15.0 * s_.powi(4) + 6.0 * s_.powi(5);
        let p = s.sample(0.15 * s_)[0];
        assert!(((p - start).xy() - blend * (target - start).xy()).amax() < 1e-12);
    }
    // Level start and end, no touchdown speed: the apex is the height at mid-swing.
    let flat = SwingShape {
        touchdown_speed: 0.0,
        ..SHAPE
    };
    let level = SwingTrajectory::new(flat, start, Vector3::new(0.3, -0.25, 0.0));
    assert!((level.sample(0.075)[0].z - 0.04).abs() < 1e-15);
    // After the end: straight down at the touchdown speed.
    let late = s.sample(0.25)[0];
    assert!(close(late, target - Vector3::new(0.0, 0.0, 0.2 * 0.1), 1e-12));
}

#[test]
fn finite_differences_match_velocity_and_acceleration() {
    let fresh = SwingTrajectory::new(SHAPE, Vector3::new(0.1, 0.2, 0.0), Vector3::new(-0.2, 0.4, 0.02));
    let mut moved = fresh;
    moved.retarget(0.05, Vector3::new(0.0, 0.5, -0.01));
    let h = 1e-6;
    let times = (1..40)
        .map(|k| (fresh, 0.005 * k as f64))
        .chain((11..40).map(|k| (moved, 0.005 * k as f64 + 1e-4)));
    for (s, t) in times {
        if (t - s.end_time()).abs() < 2.0 * h || (t - SHAPE.duration).abs() < 2.0 * h {
            continue;
        }
        let [_, v, a] = s.sample(t);
        let (plus, minus) = (s.sample(t + h), s.sample(t - h));
        let (fv, fa) = ((plus[0] - minus[0]) / (2.0 * h), (plus[1] - minus[1]) / (2.0 * h));
        assert!(close(fv, v, 1e-6), "t {t}: {fv} vs {v}");
        assert!(close(fa, a, 1e-4), "t {t}: {fa} vs {a}");
    }
}

#[test]
fn a_retarget_keeps_position_velocity_and_acceleration_continuous() {
    let mut rng = Rng(7);
    for _ in 0..200 {
        let r = |rng: &mut Rng| Vector3::new(rng.symmetric(0.4), rng.symmetric(0.4), rng.symmetric(0.02));
        let mut s = SwingTrajectory::new(SHAPE, r(&mut rng), r(&mut rng));
        let t = rng.uniform() * 0.2;
        let before = s.sample(t);
        let end = s.end_time();
        let new_target = r(&mut rng);
        s.retarget(t, new_target);
        let after = s.sample(t);
        for i in 0..3 {
            assert!(
                close(before[i], after[i], 1e-9),
                "derivative {i} at {t}: {} vs {}",
                before[i],
                after[i]
            );
        }
        // Just after the re-target, the finite difference of position is the velocity.
        let h = 1e-6;
        let fd = (s.sample(t + h)[0] - s.sample(t)[0]) / h;
        assert!(close(fd, after[1], 1e-3), "{fd} vs {}", after[1]);
        assert!((s.end_time() - end.max(t + SHAPE.min_segment)).abs() < 1e-15);
        let arrive = s.sample(s.end_time());
        let bump_gone = s.end_time() >= SHAPE.duration;
        if bump_gone {
            assert!(close(arrive[0], new_target, 1e-9));
            assert!(close(arrive[1], Vector3::new(0.0, 0.0, -0.2), 1e-9));
        }
    }
}

#[test]
fn touchdown_from_the_sensor_or_the_height_and_speed() {
    let t = TouchdownThresholds {
        earliest: 0.075,
        height: 0.005,
        rest_speed: 0.05,
    };
    let signal = |contact, height, vertical_speed| FootSignal {
        contact,
        height,
        vertical_speed,
    };
    assert!(!t.landed(0.05, &signal(Some(true), 0.0, 0.0)), "too early");
    assert!(t.landed(0.08, &signal(Some(true), 0.03, -1.0)), "the sensor decides");
    assert!(!t.landed(0.08, &signal(Some(false), 0.0, 0.0)), "the sensor decides");
    assert!(t.landed(0.08, &signal(None, 0.004, -0.01)));
    assert!(!t.landed(0.08, &signal(None, 0.004, -0.2)), "still coming down");
    assert!(!t.landed(0.08, &signal(None, 0.01, 0.0)), "too high");
    assert!(t.released(&signal(None, 0.01, 0.1)));
    assert!(!t.released(&signal(Some(true), 0.01, 0.1)));
}
