//! Smooth interpolation of a base-pose stream at the joint-state times.
//!
//! Poses arrive at their own rate and phase. Piecewise-linear interpolation
//! (or SLERP) would make the interpolated trajectory's velocity jump at every
//! pose knot, and the second differences that give accelerations (and so the
//! CoP) would spike there. Cubic Hermite / Catmull-Rom splines remove the
//! velocity jumps but still leave acceleration jumps of order `h * jerk`.
//!
//! So each pose is treated as a 7-vector (position, and the unit-quaternion
//! components made sign-continuous with the previous knot) and interpolated by
//! a **quintic Hermite spline** whose knot velocities and accelerations come
//! from finite differences on the (non-uniform) knot times: the derivatives of
//! the polynomial through the knot and two neighbours on each side (Fornberg's
//! weights; one-sided at the ends and next to gaps). Position,
//! velocity and acceleration are continuous at the knots (C2), and the
//! interpolant reproduces quadratics exactly (quartics at the knots). The quaternion is renormalized
//! after interpolation (a smooth map, so C2 carries over to SO(3)).
//!
//! Samples before the first or after the last pose by at most
//! [`EXTRAPOLATE_PERIODS`] pose periods are extrapolated by the second-order
//! Taylor expansion at the end knot (which joins the spline C2); farther ones
//! are skipped. A segment longer than [`GAP_PERIODS`] pose periods is a gap:
//! samples inside it are skipped, not bridged. The pose period is the median of
//! the last 31 knot intervals.
//!
//! Only the knots that the next pending samples need are kept: the current
//! segment's two and two more on each side.

use std::collections::VecDeque;

use nalgebra::{Quaternion, Rotation3, UnitQuaternion, Vector3};
use rmp_core::Se3;

use crate::diff::{fornberg_weights, RunningMedian, MAX_NODES};
use crate::error::SkipReason;

/// Samples at most this many pose periods outside the pose stream are extrapolated.
pub const EXTRAPOLATE_PERIODS: f64 = 2.0;
/// A knot interval longer than this many pose periods is a gap.
pub const GAP_PERIODS: f64 = 4.0;
/// Knots used on each side of a knot for its derivatives.
const STENCIL: usize = 2;

/// Why a sample got no pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NoPose {
    /// No pose at all in the stream.
    Empty,
    /// Too long before the first pose.
    BeforeFirst,
    /// Too long after the last pose.
    AfterLast,
    /// Inside a gap in the pose stream.
    Gap,
}

impl NoPose {
    /// The skip reason of a sample that got no pose.
    pub fn skip_reason(self) -> SkipReason {
        match self {
            NoPose::Empty => SkipReason::NoBasePose,
            NoPose::BeforeFirst => SkipReason::BeforeFirstPose,
            NoPose::AfterLast => SkipReason::AfterLastPose,
            NoPose::Gap => SkipReason::PoseGap,
        }
    }
}

/// The answer to "what is the pose at time t?".
#[derive(Debug, Clone, PartialEq)]
pub enum Query {
    /// Not known yet: more poses are needed.
    Wait,
    /// The interpolated pose.
    Pose(Se3),
    /// No pose for this time.
    Skip(NoPose),
}

#[derive(Debug, Clone, Copy)]
struct Knot {
    t: i64,
    x: [f64; 7],
}

/// A stream of timed poses, queried in non-decreasing time order.
#[derive(Debug, Clone, Default)]
pub struct PoseTrack {
    knots: VecDeque<Knot>,
    /// The median of the last 31 knot intervals.
    period: RunningMedian,
    finished: bool,
    constant: Option<Se3>,
    /// Poses rejected as not later than the previous one.
    pub non_monotonic: u64,
}

/// Seconds between two nanosecond times.
fn secs(dt: i64) -> f64 {
    dt as f64 * 1e-9
}

impl PoseTrack {
    /// An empty track.
    pub fn new() -> Self {
        Self::default()
    }

    /// Every query answers `pose` (a static transform chain).
    pub fn set_constant(&mut self, pose: Se3) {
        self.constant = Some(pose);
    }

    /// Whether the track is constant.
    pub fn is_constant(&self) -> bool {
        self.constant.is_some()
    }

    /// No more poses will come.
    pub fn finish(&mut self) {
        self.finished = true;
    }

    /// Knots currently held (for the memory bound).
    pub fn len(&self) -> usize {
        self.knots.len()
    }

    /// Whether no knot is held.
    pub fn is_empty(&self) -> bool {
        self.knots.is_empty()
    }

    /// Appends a pose at time `t` (ns). Returns false (and counts it) if `t`
    /// is not later than the last pose's time.
    pub fn push(&mut self, t: i64, pose: &Se3) -> bool {
        // closed form (Shepperd): the rotation is orthonormal to rounding
        let uq = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(pose.rotation));
        let mut q = [uq.i, uq.j, uq.k, uq.w];
        if let Some(last) = self.knots.back() {
            if t <= last.t {
                self.non_monotonic += 1;
                return false;
            }
            let dot: f64 = (0..4).map(|k| q[k] * last.x[3 + k]).sum();
            if dot < 0.0 {
                q = q.map(|c| -c);
            }
            self.period.push(t - last.t);
        }
        let p = pose.translation;
        self.knots.push_back(Knot {
            t,
            x: [p.x, p.y, p.z, q[0], q[1], q[2], q[3]],
        });
        true
    }

    fn period_ns(&self) -> Option<f64> {
        self.period.value
    }

    fn is_gap(&self, dt: i64) -> bool {
        self.period_ns().is_some_and(|p| dt as f64 > GAP_PERIODS * p)
    }

    /// Velocity and acceleration of the 7-vector at knot `i`: derivatives of
    /// the polynomial through up to [`STENCIL`] knots on each side (not across
    /// gaps), fourth-order accurate in the velocity when both sides are there.
    fn knot_derivatives(&self, i: usize) -> ([f64; 7], [f64; 7]) {
        let k = &self.knots;
        let n = k.len();
        let mut lo = i;
        while lo > 0 && i - lo < STENCIL && !self.is_gap(k[lo].t - k[lo - 1].t) {
            lo -= 1;
        }
        let mut hi = i;
        while hi + 1 < n && hi - i < STENCIL && !self.is_gap(k[hi + 1].t - k[hi].t) {
            hi += 1;
        }
        // one-sided at the ends: use up to 3 knots on the one side there is
        if i == lo {
            hi = hi.min(i + 2);
        }
        if i == hi {
            lo = lo.max(i.saturating_sub(2));
        }
        if hi == lo {
            return ([0.0; 7], [0.0; 7]);
        }
        let t0 = k[i].t;
        let mut ts = [0.0; MAX_NODES];
        let m = hi - lo + 1;
        for (j, slot) in ts.iter_mut().enumerate().take(m) {
            *slot = secs(k[lo + j].t - t0);
        }
        let w = fornberg_weights(0.0, &ts[..m]);
        let mut v = [0.0; 7];
        let mut a = [0.0; 7];
        for c in 0..7 {
            for j in 0..m {
                v[c] += w[1][j] * k[lo + j].x[c];
                a[c] += w[2][j] * k[lo + j].x[c];
            }
        }
        (v, a)
    }

    /// The pose at time `t` (ns), or why not, or `Wait` until more poses came.
    pub fn query(&self, t: i64) -> Query {
        if let Some(c) = &self.constant {
            return Query::Pose(*c);
        }
        let n = self.knots.len();
        let idx = self.knots.partition_point(|k| k.t <= t); // knots at or before t
        if !self.finished && n < idx + 1 + STENCIL {
            return Query::Wait;
        }
        if n == 0 {
            return Query::Skip(NoPose::Empty);
        }
        let tol = self.period_ns().map_or(0.0, |p| EXTRAPOLATE_PERIODS * p);
        if idx == 0 {
            let first = &self.knots[0];
            if (first.t - t) as f64 > tol {
                return Query::Skip(NoPose::BeforeFirst);
            }
            return Query::Pose(self.taylor(0, t));
        }
        if idx == n {
            let last = &self.knots[n - 1];
            if (t - last.t) as f64 > tol {
                return Query::Skip(NoPose::AfterLast);
            }
            return Query::Pose(self.taylor(n - 1, t));
        }
        let (i0, i1) = (idx - 1, idx);
        let (k0, k1) = (&self.knots[i0], &self.knots[i1]);
        if self.is_gap(k1.t - k0.t) {
            return Query::Skip(NoPose::Gap);
        }
        let h = secs(k1.t - k0.t);
        let s = secs(t - k0.t) / h;
        let (v0, a0) = self.knot_derivatives(i0);
        let (v1, a1) = self.knot_derivatives(i1);
        let b = quintic_basis(s);
        let mut x = [0.0; 7];
        for c in 0..7 {
            x[c] = b[0] * k0.x[c]
                + b[1] * h * v0[c]
                + b[2] * h * h * a0[c]
                + b[3] * k1.x[c]
                + b[4] * h * v1[c]
                + b[5] * h * h * a1[c];
        }
        Query::Pose(to_se3(&x))
    }

    fn taylor(&self, i: usize, t: i64) -> Se3 {
        let k = &self.knots[i];
        let (v, a) = self.knot_derivatives(i);
        let dt = secs(t - k.t);
        let mut x = k.x;
        for c in 0..7 {
            x[c] += v[c] * dt + 0.5 * a[c] * dt * dt;
        }
        to_se3(&x)
    }

    /// Drops the knots that no query at a time `>= t` needs.
    pub fn discard_before(&mut self, t: i64) {
        let idx = self.knots.partition_point(|k| k.t <= t);
        // keep the knot before the segment's start (for its derivative) and the start
        let keep_from = idx.saturating_sub(2 + STENCIL);
        for _ in 0..keep_from {
            self.knots.pop_front();
        }
    }
}

/// Quintic Hermite basis on `[0, 1]`: weights of `p0, h v0, h^2 a0, p1, h v1, h^2 a1`.
pub fn quintic_basis(s: f64) -> [f64; 6] {
    let s2 = s * s;
    let s3 = s2 * s;
    let s4 = s3 * s;
    let s5 = s4 * s;
    [
        1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5,
        s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5,
        0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5,
        10.0 * s3 - 15.0 * s4 + 6.0 * s5,
        -4.0 * s3 + 7.0 * s4 - 3.0 * s5,
        0.5 * s3 - s4 + 0.5 * s5,
    ]
}

fn to_se3(x: &[f64; 7]) -> Se3 {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(x[6], x[3], x[4], x[5]));
    Se3::from_quaternion(&q, Vector3::new(x[0], x[1], x[2]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rmp_core::spatial::{exp_so3, log_so3};

    fn pose_at(t: f64) -> Se3 {
        let p = Vector3::new(
            0.1 * t * t - 0.2 * t,
            0.05 * (3.0 * t).sin(),
            0.7 + 0.02 * (2.0 * t).cos(),
        );
        let w = Vector3::new(0.2 * (1.5 * t).sin(), 0.1 * t, 0.3 * (0.7 * t).cos());
        Se3::new(exp_so3(&w), p)
    }

    fn ns(t: f64) -> i64 {
        (t * 1e9).round() as i64
    }

    /// Reproduces a quadratic position track exactly (3-point FD derivatives
    /// are exact on quadratics, and the quintic Hermite reproduces them).
    #[test]
    fn reproduces_quadratics() {
        let mut track = PoseTrack::new();
        let f = |t: f64| Vector3::new(1.0 + 2.0 * t - 3.0 * t * t, -t * t, 0.5 * t);
        let mut t = 0.0;
        let mut k = 0;
        while t < 1.0 {
            track.push(ns(t), &Se3::from_translation(f(t)));
            k += 1;
            t += if k % 2 == 0 { 0.013 } else { 0.021 }; // uneven knots
        }
        track.finish();
        for i in 0..90 {
            let t = 0.005 + i as f64 * 0.0101;
            let Query::Pose(p) = track.query(ns(t)) else {
                panic!("no pose at {t}")
            };
            assert!(
                (p.translation - f(t)).norm() < 1e-9,
                "t {t}: {:?}",
                p.translation - f(t)
            );
        }
    }

    /// The acceptance-relevant property: accelerations of the interpolated
    /// trajectory, taken by second differences at another rate and phase, stay
    /// close to the true ones (no spikes at the knots), for position and
    /// rotation alike.
    #[test]
    fn second_differences_do_not_spike() {
        let mut track = PoseTrack::new();
        let knot_dt = 1.0 / 60.0;
        for i in 0..130 {
            let t = 0.0031 + i as f64 * knot_dt;
            track.push(ns(t), &pose_at(t));
        }
        track.finish();
        let h = 0.01;
        let mut worst_pos: f64 = 0.0;
        let mut worst_rot: f64 = 0.0;
        for i in 5..180 {
            let t = i as f64 * h;
            let get = |t: f64| match track.query(ns(t)) {
                Query::Pose(p) => p,
                other => panic!("{other:?} at {t}"),
            };
            let (a, b, c) = (get(t - h), get(t), get(t + h));
            let acc = (a.translation - 2.0 * b.translation + c.translation) / (h * h);
            let (ta, tb, tc) = (pose_at(t - h), pose_at(t), pose_at(t + h));
            let acc_true = (ta.translation - 2.0 * tb.translation + tc.translation) / (h * h);
            worst_pos = worst_pos.max((acc - acc_true).norm());
            // angular: second difference of the body-frame rotation vector around b
            let r = |x: &Se3, y: &Se3| log_so3(&(y.rotation.transpose() * x.rotation));
            let alpha = (r(&a, &b) + r(&c, &b)) / (h * h);
            let alpha_true = (r(&ta, &tb) + r(&tc, &tb)) / (h * h);
            worst_rot = worst_rot.max((alpha - alpha_true).norm());
        }
        // piecewise-linear interpolation of this track gives errors of ~1 m/s^2 here
        assert!(worst_pos < 2e-3, "position acceleration error {worst_pos}");
        assert!(worst_rot < 5e-3, "angular acceleration error {worst_rot}");
    }

    #[test]
    fn waits_extrapolates_a_little_and_skips_gaps() {
        let mut track = PoseTrack::new();
        assert_eq!(track.query(0), Query::Wait);
        for i in 0..10 {
            track.push(ns(1.0 + 0.1 * i as f64), &pose_at(0.1 * i as f64));
        }
        // 2.5 s lies after a gap of 2 s
        track.push(ns(3.0), &pose_at(2.0));
        track.push(ns(3.1), &pose_at(2.1));
        track.push(ns(3.2), &pose_at(2.2));
        assert!(matches!(track.query(ns(0.95)), Query::Pose(_))); // 0.5 period early
        assert_eq!(track.query(ns(0.7)), Query::Skip(NoPose::BeforeFirst)); // 3 periods early
        assert!(matches!(track.query(ns(1.45)), Query::Pose(_)));
        assert_eq!(track.query(ns(2.5)), Query::Skip(NoPose::Gap));
        assert_eq!(track.query(ns(3.15)), Query::Wait); // needs more knots after
        track.finish();
        assert!(matches!(track.query(ns(3.15)), Query::Pose(_)));
        assert!(matches!(track.query(ns(3.35)), Query::Pose(_)));
        assert_eq!(track.query(ns(3.5)), Query::Skip(NoPose::AfterLast));
        assert!(!track.push(ns(3.2), &pose_at(0.0)));
        assert_eq!(track.non_monotonic, 1);
        track.discard_before(ns(3.15));
        assert!(track.len() <= 2 + 2 * STENCIL);
    }

    #[test]
    fn rotation_interpolation_is_accurate_through_large_turns() {
        // a fast spin (more than pi over the track): quaternion signs must be made continuous
        let spin = |t: f64| Se3::new(exp_so3(&Vector3::new(0.3, -0.2, 1.0).scale(4.0 * t)), Vector3::zeros());
        let mut track = PoseTrack::new();
        for i in 0..20 {
            let t = i as f64 * 0.02;
            track.push(ns(t), &spin(t));
        }
        track.finish();
        for i in 1..35 {
            let t = i as f64 * 0.011;
            let Query::Pose(p) = track.query(ns(t)) else { panic!() };
            let err = log_so3(&(p.rotation.transpose() * spin(t).rotation)).norm();
            assert!(err < 1e-5, "t {t}: {err}");
        }
    }
}
