//! The step planner: when to step, which foot, where, and closing steps.
//!
//! # The capture point with the body's spin
//! With the CoM at constant height `z` above the floor and the CoP at `p`,
//! the moment balance about the CoP of the whole robot (mass `M`, centroidal
//! angular momentum `k_G`) gives, in the plane,
//!
//! ```text
//! M z c''_x = M g (c_x - p_x) - k'_y,    M z c''_y = M g (c_y - p_y) + k'_x,
//! ```
//!
//! i.e. `c'' = omega0^2 (c - p) - (k' x e_z) / (M z)`, `omega0 = sqrt(g / z)`
//! (the flywheel, or hip-strategy, LIPM). Taking the spin out, `k_G -> 0`,
//! changes the CoM velocity by `-integral (k' x e_z)/(M z) dt = (k_G x
//! e_z)/(M z)`: when it is taken out at once (an impulse through the CoP),
//! the CoM continues as a plain LIPM from `c, v + (k_G x e_z)/(M z)`, whose
//! point of capture (the CoP at which the CoM comes to rest above it) is
//!
//! ```text
//! xi = c + (v + (k_G x e_z) / (M z)) / omega0.
//! ```
//!
//! (With `k_G` taken out at a rate `1/tau` instead, the point is
//! `c + v/omega0 + (k_G x e_z)/(M z omega0 (1 + omega0 tau))`.)
//! `spin_capture` weighs the spin term (1: this point; 0: the LIPM's).
//!
//! # When, which foot, where
//! A step starts when the capture point of the CoM alone (without the spin
//! term: it arrives with a push and would start a step before the push is
//! all there) leaves the hull of the support soles scaled by
//! `first_trigger` (`next_trigger` after a step, not before `dwell` after a
//! landing) about its vertices' centroid. The first step swings the foot on
//! the side of `xi` when `xi` lies more than `side_step` sideways of the CoM
//! (a side step), else the foot away from it (for a push forward or
//! backward, the unloaded one); a later step swings the foot whose sole
//! centre is farther from `xi`. The target is the capture point predicted
//! for touchdown with the CoP at the stance sole's centre `s`, `xi_T = s +
//! (xi - s) exp(omega0 T_left)`, `step_margin` beyond it, clamped in the
//! stance foot's heading frame to `|dx| <= max_reach` ahead or behind and
//! `min_width <= |dy| <= max_width` on the swing foot's own side (the left
//! foot stays left of the right one: the feet never cross), `sink` below
//! the floor. During the first `replan_fraction` of a swing the target is
//! re-planned every tick. On landing, feet more than `close_width` apart
//! sideways bring the other foot in (a closing step, no re-plan) to
//! `close_to` beside the landed foot, shifted at most `close_shift` along,
//! once the capture point is within `close_reach` of the landed foot
//! sideways.
//!
//! "Sideways" is the feet's mean heading's y. Foot 0 is the left foot, 1
//! the right. The foot frame's origin is taken to lie on the sole's plane.
//!
//! Everything lives in fixed-size buffers: [`StepPlanner::update`] does not
//! allocate.

use nalgebra::{Vector2, Vector3};

use crate::config::{ConfigError, StepConfig, StepLimits, MAX_SOLE_VERTICES};
use crate::swing::{FootSignal, SwingShape, SwingTrajectory, TouchdownThresholds};

/// The number of points of a two-foot support.
const MAX_SUPPORT: usize = 2 * MAX_SOLE_VERTICES;

/// The capture point with the body's spin (see the module doc), in the plane:
/// `c + (v + spin (k_G x e_z) / (M z)) / omega0`.
pub fn capture_point(state: &CentroidalState, limits: &StepLimits, spin: f64) -> Vector2<f64> {
    let k = state.angular_momentum;
    let spin_velocity = Vector2::new(k.y, -k.x) * (spin / (limits.mass * limits.leg_length));
    state.com.xy() + (state.com_velocity.xy() + spin_velocity) / limits.omega0
}

/// The measured CoM, its velocity and the centroidal angular momentum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentroidalState {
    /// The CoM `c` (m, world).
    pub com: Vector3<f64>,
    /// Its velocity `v` (m/s).
    pub com_velocity: Vector3<f64>,
    /// The angular momentum about the CoM `k_G` (kg m^2/s).
    pub angular_momentum: Vector3<f64>,
}

/// One measured foot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootState {
    /// The foot frame's origin (m, world).
    pub position: Vector3<f64>,
    /// Its heading: the rotation about the vertical (rad).
    pub yaw: f64,
    /// Its vertical velocity (m/s).
    pub vertical_speed: f64,
    /// A contact sensor's reading, if any (else height and speed tell).
    pub contact: Option<bool>,
}

/// The measured state of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredState {
    /// CoM, its velocity, `k_G`.
    pub centroidal: CentroidalState,
    /// The left and right feet.
    pub feet: [FootState; 2],
}

/// What a step is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepKind {
    /// A step to the capture point.
    Capture,
    /// The other foot brought in after a wide step.
    Closing,
}

/// A planned step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedStep {
    /// The swing foot (0 left, 1 right).
    pub foot: usize,
    /// Why.
    pub kind: StepKind,
    /// Where its frame's origin lands (m, world; `sink` below the floor).
    pub target: Vector3<f64>,
}

/// What [`StepPlanner::update`] did this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PlannerEvent {
    /// Nothing new: standing, or swinging on.
    None,
    /// A swing starts: release the foot.
    Started(PlannedStep),
    /// The swing's target moved.
    Replanned(PlannedStep),
    /// The swing foot (index) landed: hold it again.
    Landed(usize),
}

/// The swing in progress.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveSwing {
    /// The step.
    pub step: PlannedStep,
    /// Its reference path.
    pub trajectory: SwingTrajectory,
    /// Time since lift-off (s).
    pub elapsed: f64,
    /// The floor's height at lift-off (m).
    pub floor: f64,
}

/// A sole in its foot frame, in a fixed buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sole {
    vertices: [Vector2<f64>; MAX_SOLE_VERTICES],
    len: usize,
    centroid: Vector2<f64>,
}

/// The step planner's state machine.
#[derive(Debug, Clone)]
pub struct StepPlanner {
    limits: StepLimits,
    soles: [Sole; 2],
    swing: Option<ActiveSwing>,
    steps_taken: usize,
    last_swing: Option<usize>,
    since_landing: f64,
    support: [Vector2<f64>; MAX_SUPPORT],
    hull: [Vector2<f64>; MAX_SUPPORT + 1],
}

impl StepPlanner {
    /// A planner for a validated `config`.
    pub fn new(config: &StepConfig) -> Result<Self, ConfigError> {
        let limits = config.resolve()?;
        let sole = |foot: &crate::config::FootConfig| {
            let mut vertices = [Vector2::zeros(); MAX_SOLE_VERTICES];
            for (slot, v) in vertices.iter_mut().zip(&foot.sole) {
                *slot = Vector2::new(v[0], v[1]);
            }
            let len = foot.sole.len();
            let centroid = vertices[..len].iter().sum::<Vector2<f64>>() / len as f64;
            Sole {
                vertices,
                len,
                centroid,
            }
        };
        Ok(Self {
            limits,
            soles: [sole(&config.left), sole(&config.right)],
            swing: None,
            steps_taken: 0,
            last_swing: None,
            since_landing: f64::INFINITY,
            support: [Vector2::zeros(); MAX_SUPPORT],
            hull: [Vector2::zeros(); MAX_SUPPORT + 1],
        })
    }

    /// The SI parameters.
    pub fn limits(&self) -> &StepLimits {
        &self.limits
    }

    /// The swing in progress, if any.
    pub fn swing(&self) -> Option<&ActiveSwing> {
        self.swing.as_ref()
    }

    /// The number of steps started.
    pub fn steps_taken(&self) -> usize {
        self.steps_taken
    }

    /// One tick of `dt` s: lands the swing foot or re-plans its target;
    /// standing, starts a closing step or a step when due.
    pub fn update(&mut self, state: &MeasuredState, dt: f64) -> PlannerEvent {
        if let Some(mut swing) = self.swing {
            swing.elapsed += dt;
            let foot = &state.feet[swing.step.foot];
            let signal = FootSignal {
                contact: foot.contact,
                height: foot.position.z - swing.floor,
                vertical_speed: foot.vertical_speed,
            };
            if self.thresholds().landed(swing.elapsed, &signal) {
                self.swing = None;
                self.since_landing = 0.0;
                return PlannerEvent::Landed(swing.step.foot);
            }
            let mut event = PlannerEvent::None;
            if swing.step.kind == StepKind::Capture
                && swing.elapsed <= self.limits.replan_fraction * self.limits.swing_time
            {
                let left = (self.limits.swing_time - swing.elapsed).max(0.0);
                let target = self.target(state, swing.step.foot, left, swing.floor);
                swing.trajectory.retarget(swing.elapsed, target);
                swing.step.target = target;
                event = PlannerEvent::Replanned(swing.step);
            }
            self.swing = Some(swing);
            return event;
        }
        self.since_landing += dt;
        let plain = capture_point(&state.centroidal, &self.limits, 0.0);
        if let Some(landed) = self.last_swing {
            let other = 1 - landed;
            let heading = mean_heading(&state.feet);
            let width = lateral(
                heading,
                state.feet[other].position.xy() - state.feet[landed].position.xy(),
            );
            let reach = lateral(heading, plain - state.feet[landed].position.xy());
            if width.abs() > self.limits.close_width && reach.abs() < self.limits.close_reach {
                let step = self.closing_step(state, other);
                return self.start(state, step);
            }
        }
        let scale = if self.steps_taken == 0 {
            self.limits.first_trigger
        } else {
            self.limits.next_trigger
        };
        if self.since_landing > self.limits.dwell && !self.inside_support(state, plain, scale) {
            let foot = self.choose_foot(state);
            let floor = floor(state);
            let step = PlannedStep {
                foot,
                kind: StepKind::Capture,
                target: self.target(state, foot, self.limits.swing_time, floor),
            };
            return self.start(state, step);
        }
        PlannerEvent::None
    }

    /// Whether `point` lies in the hull of both soles' vertices scaled by
    /// `scale` about their centroid.
    pub fn inside_support(&mut self, state: &MeasuredState, point: Vector2<f64>, scale: f64) -> bool {
        let mut n = 0;
        for (k, foot) in state.feet.iter().enumerate() {
            let sole = &self.soles[k];
            for v in &sole.vertices[..sole.len] {
                self.support[n] = foot.position.xy() + rotate(foot.yaw, *v);
                n += 1;
            }
        }
        let centre = self.support[..n].iter().sum::<Vector2<f64>>() / n as f64;
        for p in &mut self.support[..n] {
            *p = centre + scale * (*p - centre);
        }
        let m = convex_hull(&mut self.support[..n], &mut self.hull);
        inside_convex(&self.hull[..m], point)
    }

    fn thresholds(&self) -> TouchdownThresholds {
        TouchdownThresholds {
            earliest: self.limits.min_swing_fraction * self.limits.swing_time,
            height: self.limits.touchdown_height,
            rest_speed: self.limits.touchdown_rest_speed,
        }
    }

    fn start(&mut self, state: &MeasuredState, step: PlannedStep) -> PlannerEvent {
        let shape = SwingShape {
            duration: self.limits.swing_time,
            height: self.limits.swing_height,
            touchdown_speed: self.limits.touchdown_speed,
            min_segment: (1.0 - self.limits.replan_fraction) * self.limits.swing_time,
        };
        let start = state.feet[step.foot].position;
        self.swing = Some(ActiveSwing {
            step,
            trajectory: SwingTrajectory::new(shape, start, step.target),
            elapsed: 0.0,
            floor: floor(state),
        });
        self.steps_taken += 1;
        self.last_swing = Some(step.foot);
        PlannerEvent::Started(step)
    }

    /// The first step: the foot on the capture point's side for a side step,
    /// else the one away from it; later: the foot whose sole centre is
    /// farther from the capture point.
    fn choose_foot(&self, state: &MeasuredState) -> usize {
        let xi = capture_point(&state.centroidal, &self.limits, self.limits.spin_capture);
        if self.steps_taken == 0 {
            let side = lateral(mean_heading(&state.feet), xi - state.centroidal.com.xy());
            let toward = if side >= 0.0 { 0 } else { 1 };
            if side.abs() > self.limits.side_step {
                toward
            } else {
                1 - toward
            }
        } else {
            let distance = |k: usize| (self.sole_centre(state, k) - xi).norm();
            if distance(0) >= distance(1) {
                0
            } else {
                1
            }
        }
    }

    /// The landing point of `foot` with `time_left` s of swing (module doc).
    fn target(&self, state: &MeasuredState, foot: usize, time_left: f64, floor: f64) -> Vector3<f64> {
        let stance = 1 - foot;
        let xi = capture_point(&state.centroidal, &self.limits, self.limits.spin_capture);
        let centre = self.sole_centre(state, stance);
        let predicted = centre + (xi - centre) * (self.limits.omega0 * time_left).exp();
        let offset = predicted - centre;
        let away = offset / (offset.norm() + 1e-9);
        let sole_centre = predicted + self.limits.step_margin * away;
        // The origin of the swing foot frame, its heading kept.
        let origin = sole_centre - rotate(state.feet[foot].yaw, self.soles[foot].centroid);
        let planar = self.clamp_to_reach(&state.feet[stance], foot, origin);
        Vector3::new(planar.x, planar.y, floor - self.limits.sink)
    }

    /// `origin` clamped into the region reachable from `stance` by `foot`:
    /// in the stance heading frame, `|dx| <= max_reach`, and `dy` in
    /// `[min_width, max_width]` for the left foot, its negative for the right.
    pub fn clamp_to_reach(&self, stance: &FootState, foot: usize, origin: Vector2<f64>) -> Vector2<f64> {
        let local = rotate(-stance.yaw, origin - stance.position.xy());
        let side = if foot == 0 { 1.0 } else { -1.0 };
        let x = local.x.clamp(-self.limits.max_reach, self.limits.max_reach);
        let y = side * (side * local.y).clamp(self.limits.min_width, self.limits.max_width);
        stance.position.xy() + rotate(stance.yaw, Vector2::new(x, y))
    }

    /// A closing step of `foot` to `close_to` beside the other foot.
    fn closing_step(&self, state: &MeasuredState, foot: usize) -> PlannedStep {
        let landed = &state.feet[1 - foot];
        let own = rotate(-landed.yaw, state.feet[foot].position.xy() - landed.position.xy());
        let side = if foot == 0 { 1.0 } else { -1.0 };
        let shifted = own.x - own.x.clamp(-self.limits.close_shift, self.limits.close_shift);
        let x = shifted.clamp(-self.limits.max_reach, self.limits.max_reach);
        let local = Vector2::new(x, side * self.limits.close_to.max(self.limits.min_width));
        let planar = landed.position.xy() + rotate(landed.yaw, local);
        PlannedStep {
            foot,
            kind: StepKind::Closing,
            target: Vector3::new(planar.x, planar.y, floor(state) - self.limits.sink),
        }
    }

    fn sole_centre(&self, state: &MeasuredState, k: usize) -> Vector2<f64> {
        state.feet[k].position.xy() + rotate(state.feet[k].yaw, self.soles[k].centroid)
    }
}

/// The lower foot's height: the floor.
fn floor(state: &MeasuredState) -> f64 {
    state.feet[0].position.z.min(state.feet[1].position.z)
}

/// The mean heading of the two feet.
fn mean_heading(feet: &[FootState; 2]) -> f64 {
    let (s, c) = feet
        .iter()
        .fold((0.0, 0.0), |(s, c), f| (s + f.yaw.sin(), c + f.yaw.cos()));
    s.atan2(c)
}

/// The component of `d` along the heading's left.
fn lateral(heading: f64, d: Vector2<f64>) -> f64 {
    -heading.sin() * d.x + heading.cos() * d.y
}

fn rotate(angle: f64, v: Vector2<f64>) -> Vector2<f64> {
    let (s, c) = angle.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

fn cross(o: Vector2<f64>, a: Vector2<f64>, b: Vector2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

/// The convex hull of `points` (sorted in place) into `hull`,
/// counter-clockwise, collinear points dropped (Andrew's monotone chain);
/// returns the number of hull vertices. `hull` needs `points.len() + 1`
/// slots. Allocation-free.
pub fn convex_hull(points: &mut [Vector2<f64>], hull: &mut [Vector2<f64>]) -> usize {
    points.sort_unstable_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let n = points.len();
    if n < 3 {
        hull[..n].copy_from_slice(points);
        return n;
    }
    let mut k = 0;
    for &p in points.iter() {
        while k >= 2 && cross(hull[k - 2], hull[k - 1], p) <= 0.0 {
            k -= 1;
        }
        hull[k] = p;
        k += 1;
    }
    let lower = k + 1;
    for &p in points.iter().rev().skip(1) {
        while k >= lower && cross(hull[k - 2], hull[k - 1], p) <= 0.0 {
            k -= 1;
        }
        hull[k] = p;
        k += 1;
    }
    k - 1
}

/// Whether `point` is inside (or on) the counter-clockwise convex polygon.
pub fn inside_convex(hull: &[Vector2<f64>], point: Vector2<f64>) -> bool {
    let n = hull.len();
    n >= 3 && (0..n).all(|i| cross(hull[i], hull[(i + 1) % n], point) >= 0.0)
}
