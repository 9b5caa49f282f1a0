//! The swing foot's trajectory and its touchdown.
//!
//! The path is a quintic per axis from the foot's state at the segment's
//! start (position, velocity, acceleration) to the target at the swing's end
//! time, at rest in the plane and coming down at the touchdown speed
//! (vertical velocity `-v_td`, acceleration zero), plus a height bump
//! `h 16 s^2 (1 - s)^2` over the swing's phase `s = t / T` (zero with zero
//! slope at both ends, `h` at mid-swing). From rest this is the
//! minimum-jerk curve `p0 + (10 s^3 - 15 s^4 + 6 s^5)(p1 - p0)` in the plane.
//! After the end time the foot keeps going down at `v_td` until touchdown.
//!
//! A re-target starts a new quintic from the current position, velocity and
//! acceleration of the base curve (the bump is a fixed function of time), so
//! position, velocity and acceleration stay continuous.

use nalgebra::Vector3;

/// A quintic on `[0, d]` per axis: `sum c_k tau^k`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Quintic {
    coefficients: [Vector3<f64>; 6],
    duration: f64,
}

impl Quintic {
    /// The quintic with `p(0) = p0, p'(0) = v0, p''(0) = a0` and
    /// `p(d) = p1, p'(d) = v1, p''(d) = 0`.
    fn new(start: [Vector3<f64>; 3], end: Vector3<f64>, end_velocity: Vector3<f64>, d: f64) -> Self {
        let [p0, v0, a0] = start;
        let (p1, v1) = (end, end_velocity);
        let (d2, d3) = (d * d, d * d * d);
        let c3 = (20.0 * (p1 - p0) - (8.0 * v1 + 12.0 * v0) * d - 3.0 * a0 * d2) / (2.0 * d3);
        let c4 = (30.0 * (p0 - p1) + (14.0 * v1 + 16.0 * v0) * d + 3.0 * a0 * d2) / (2.0 * d3 * d);
        let c5 = (12.0 * (p1 - p0) - 6.0 * (v1 + v0) * d - a0 * d2) / (2.0 * d3 * d2);
        Self {
            coefficients: [p0, v0, 0.5 * a0, c3, c4, c5],
            duration: d,
        }
    }

    /// Position, velocity, acceleration at `tau` (clamped to `[0, d]`).
    fn eval(&self, tau: f64) -> [Vector3<f64>; 3] {
        let t = tau.clamp(0.0, self.duration);
        let c = &self.coefficients;
        let p = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
        let v = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
        let a = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
        [p, v, a]
    }
}

/// The swing's shape: duration, apex height, touchdown speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingShape {
    /// The swing duration `T` (s).
    pub duration: f64,
    /// The bump's height `h` at mid-swing (m).
    pub height: f64,
    /// The downward speed `v_td` at and after the end (m/s).
    pub touchdown_speed: f64,
    /// A re-target's segment lasts at least this long (s), so that a late
    /// re-target does not ask for an unbounded acceleration; it then moves
    /// the end time.
    pub min_segment: f64,
}

/// A swing foot's reference: position, velocity and acceleration at any
/// time since lift-off, re-targetable mid-swing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingTrajectory {
    shape: SwingShape,
    segment: Quintic,
    segment_start: f64,
    target: Vector3<f64>,
}

impl SwingTrajectory {
    /// A swing from `start` (at rest, time 0) to `target`.
    pub fn new(shape: SwingShape, start: Vector3<f64>, target: Vector3<f64>) -> Self {
        Self::with_start_velocity(shape, start, Vector3::zeros(), target)
    }

    /// A swing from `start` leaving at `velocity` (the lift-off velocity).
    pub fn with_start_velocity(
        shape: SwingShape,
        start: Vector3<f64>,
        velocity: Vector3<f64>,
        target: Vector3<f64>,
    ) -> Self {
        let end_velocity = Vector3::new(0.0, 0.0, -shape.touchdown_speed);
        let segment = Quintic::new(
            [start, velocity, Vector3::zeros()],
            target,
            end_velocity,
            shape.duration,
        );
        Self {
            shape,
            segment,
            segment_start: 0.0,
            target,
        }
    }

    /// The target (m).
    pub fn target(&self) -> Vector3<f64> {
        self.target
    }

    /// The time at which the foot reaches the target (s since lift-off).
    pub fn end_time(&self) -> f64 {
        self.segment_start + self.segment.duration
    }

    /// The shape.
    pub fn shape(&self) -> &SwingShape {
        &self.shape
    }

    /// Position, velocity and acceleration at `t` s after lift-off (at a
    /// time before the last re-target: the state at the re-target).
    pub fn sample(&self, t: f64) -> [Vector3<f64>; 3] {
        let [mut p, mut v, mut a] = self.segment.eval(t - self.segment_start);
        let late = t - self.end_time();
        if late > 0.0 {
            p.z -= self.shape.touchdown_speed * late;
        }
        let [b, bd, bdd] = self.bump(t);
        p.z += b;
        v.z += bd;
        a.z += bdd;
        [p, v, a]
    }

    /// Moves the target at time `t` (s since lift-off): a new segment from
    /// the base curve's state at `t` to `target`, ending at the current end
    /// time or `min_segment` after `t`, whichever is later.
    pub fn retarget(&mut self, t: f64, target: Vector3<f64>) {
        let [mut p, v, a] = self.segment.eval(t - self.segment_start);
        let late = t - self.end_time();
        let (v, a) = if late > 0.0 {
            p.z -= self.shape.touchdown_speed * late;
            (v, Vector3::zeros())
        } else {
            (v, a)
        };
        let duration = (self.end_time() - t).max(self.shape.min_segment);
        let end_velocity = Vector3::new(0.0, 0.0, -self.shape.touchdown_speed);
        self.segment = Quintic::new([p, v, a], target, end_velocity, duration);
        self.segment_start = t;
        self.target = target;
    }

    /// The bump `h 16 s^2 (1 - s)^2`, `s = t / T` on `[0, 1]`, and its
    /// first two time derivatives.
    fn bump(&self, t: f64) -> [f64; 3] {
        let (big_t, h) = (self.shape.duration, self.shape.height);
        let s = t / big_t;
        if !(0.0..=1.0).contains(&s) {
            return [0.0; 3];
        }
        let value = 16.0 * h * s * s * (1.0 - s) * (1.0 - s);
        let rate = 32.0 * h * s * (1.0 - s) * (1.0 - 2.0 * s) / big_t;
        let curvature = 32.0 * h * (1.0 - 6.0 * s + 6.0 * s * s) / (big_t * big_t);
        [value, rate, curvature]
    }
}

/// The thresholds that tell contact release and touchdown.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TouchdownThresholds {
    /// No touchdown before this time since lift-off (s).
    pub earliest: f64,
    /// Sole height above the floor under which the foot may touch (m).
    pub height: f64,
    /// Downward speed under which such a foot has landed (m/s).
    pub rest_speed: f64,
}

/// What is measured of the swing foot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootSignal {
    /// A contact sensor's reading, if the robot has one.
    pub contact: Option<bool>,
    /// The sole's height above the floor (m).
    pub height: f64,
    /// The foot's vertical velocity (m/s, up positive).
    pub vertical_speed: f64,
}

impl TouchdownThresholds {
    /// Whether the foot is on the ground: the contact signal where there is
    /// one, else the sole within `height` of the floor and moving down
    /// slower than `rest_speed` (or up).
    pub fn touching(&self, foot: &FootSignal) -> bool {
        match foot.contact {
            Some(contact) => contact,
            None => foot.height <= self.height && foot.vertical_speed >= -self.rest_speed,
        }
    }

    /// Whether the swing foot has landed `t` s after lift-off.
    pub fn landed(&self, t: f64, foot: &FootSignal) -> bool {
        t >= self.earliest && self.touching(foot)
    }

    /// Whether a foot commanded off the ground has left it (the contact is
    /// released).
    pub fn released(&self, foot: &FootSignal) -> bool {
        !self.touching(foot)
    }
}
