//! Finite differences on non-uniform grids, and the [`Differentiator`] that
//! gives each joint-state sample its velocities and accelerations.
//!
//! The derivatives of the quadratic through three points `(t0, f0), (t1, f1), (t2, f2)`.
//!
//! With `h1 = t1 - t0`, `h2 = t2 - t1`:
//! - `f'(t1) = -h2/(h1(h1+h2)) f0 + (h2-h1)/(h1 h2) f1 + h1/(h2(h1+h2)) f2`
//!   (central, second-order accurate),
//! - `f'(t0)` and `f'(t2)`: one-sided, second-order accurate,
//! - `f'' = 2 (f0/(h1(h1+h2)) - f1/(h1 h2) + f2/(h2(h1+h2)))` (the same at
//!   every point of the parabola: second-order accurate at `t1` on a uniform
//!   grid, first-order at the ends).

use std::collections::VecDeque;

use rmp_core::spatial::{log_se3, Twist};
use rmp_core::Se3;

use crate::input::joints::JointSample;
use crate::record::KinematicSample;

/// Weights `w` with `f'(t_at) = sum_k w[k] f_k` for the quadratic through
/// `t[0] < t[1] < t[2]`.
pub fn first_derivative_weights(t: [f64; 3], at: usize) -> [f64; 3] {
    let h1 = t[1] - t[0];
    let h2 = t[2] - t[1];
    let s = h1 + h2;
    match at {
        0 => [-(2.0 * h1 + h2) / (h1 * s), s / (h1 * h2), -h1 / (h2 * s)],
        1 => [-h2 / (h1 * s), (h2 - h1) / (h1 * h2), h1 / (h2 * s)],
        _ => [h2 / (h1 * s), -s / (h1 * h2), (h1 + 2.0 * h2) / (h2 * s)],
    }
}

/// Weights `w` with `f'' = sum_k w[k] f_k` for the quadratic through `t`.
pub fn second_derivative_weights(t: [f64; 3]) -> [f64; 3] {
    let h1 = t[1] - t[0];
    let h2 = t[2] - t[1];
    let s = h1 + h2;
    [2.0 / (h1 * s), -2.0 / (h1 * h2), 2.0 / (h2 * s)]
}

/// `sum_k w[k] f_k` over equally long slices, written into `out`.
pub fn combine(w: [f64; 3], f: [&[f64]; 3], out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate() {
        *o = w[0] * f[0][i] + w[1] * f[1][i] + w[2] * f[2][i];
    }
}

/// Fornberg's algorithm: weights `w[m][k]` such that the `m`-th derivative
/// (`m = 0, 1, 2`) at `x0` of the polynomial through `(x[k], f_k)` is
/// `sum_k w[m][k] f_k`. Up to [`MAX_NODES`] distinct nodes, in any order.
pub fn fornberg_weights(x0: f64, x: &[f64]) -> [[f64; MAX_NODES]; 3] {
    let n = x.len().min(MAX_NODES);
    let mut c = [[0.0; MAX_NODES]; 3];
    if n == 0 {
        return c;
    }
    c[0][0] = 1.0;
    let mut c1 = 1.0;
    let mut c4 = x[0] - x0;
    for i in 1..n {
        let mn = i.min(2);
        let mut c2 = 1.0;
        let c5 = c4;
        c4 = x[i] - x0;
        for j in 0..i {
            let c3 = x[i] - x[j];
            c2 *= c3;
            if j == i - 1 {
                for k in (1..=mn).rev() {
                    c[k][i] = c1 * (k as f64 * c[k - 1][i - 1] - c5 * c[k][i - 1]) / c2;
                }
                c[0][i] = -c1 * c5 * c[0][i - 1] / c2;
            }
            for k in (1..=mn).rev() {
                c[k][j] = (c4 * c[k][j] - k as f64 * c[k - 1][j]) / c3;
            }
            c[0][j] = c4 * c[0][j] / c3;
        }
        c1 = c2;
    }
    c
}

/// Most nodes [`fornberg_weights`] takes.
pub const MAX_NODES: usize = 5;

/// A joint-state interval longer than this many median periods breaks the
/// finite-difference window (one-sided differences on both sides).
pub const JOINT_GAP_PERIODS: f64 = 5.0;

/// A joint sample with its base pose.
#[derive(Debug, Clone)]
struct PosedSample {
    /// The joint sample.
    js: JointSample,
    /// World from base at its time.
    base: Se3,
}

impl Default for PosedSample {
    fn default() -> Self {
        Self {
            js: JointSample::default(),
            base: Se3::identity(),
        }
    }
}

/// Intervals a [`RunningMedian`] holds.
const MEDIAN_WINDOW: usize = 31;

/// Running median of the last [`MEDIAN_WINDOW`] intervals (ns), in fixed
/// storage: pushing allocates nothing.
#[derive(Debug, Clone, Default)]
pub(crate) struct RunningMedian {
    /// The intervals, oldest at `next` once full.
    intervals: [i64; MEDIAN_WINDOW],
    len: usize,
    next: usize,
    /// The median of the intervals held (the upper one of an even count).
    pub(crate) value: Option<f64>,
}

impl RunningMedian {
    /// Adds an interval, forgetting the oldest once full.
    pub(crate) fn push(&mut self, dt: i64) {
        self.intervals[self.next] = dt;
        self.next = (self.next + 1) % MEDIAN_WINDOW;
        self.len = (self.len + 1).min(MEDIAN_WINDOW);
        let mut sorted = [0; MEDIAN_WINDOW];
        let sorted = &mut sorted[..self.len];
        sorted.copy_from_slice(&self.intervals[..self.len]);
        sorted.sort_unstable();
        self.value = Some(sorted[self.len / 2] as f64);
    }
}

/// Kinematic samples ready for the reduction, in storage that is reused:
/// once it has grown to the most samples ever ready at once (two), nothing
/// is allocated.
#[derive(Debug, Default)]
struct ReadySamples {
    slots: Vec<KinematicSample>,
    len: usize,
}

impl ReadySamples {
    /// The next slot to fill, appended to the ready ones.
    fn next_slot(&mut self) -> &mut KinematicSample {
        if self.len == self.slots.len() {
            self.slots.push(KinematicSample::default());
        }
        self.len += 1;
        &mut self.slots[self.len - 1]
    }
}

/// Velocities and accelerations by finite differences over a sliding window
/// of three samples (one-sided at the ends of a run of samples, and next to
/// gaps of more than [`JOINT_GAP_PERIODS`] periods).
///
/// A ball joint's quaternion is differentiated on the sphere, as the base
/// pose is: in the chart `log(R_here^T R_k)` at the sample, whose first and
/// second derivatives there are the child-frame angular velocity and
/// acceleration (never by differencing quaternion components).
///
/// Samples are copied into storage the differentiator keeps (three window
/// slots and the one before), and the results are written into reused
/// [`KinematicSample`]s: after the first few samples it allocates nothing.
#[derive(Debug, Default)]
pub struct Differentiator {
    window: VecDeque<PosedSample>,
    prev: Option<PosedSample>,
    /// Slots no longer in the window, for the next samples.
    spare: Vec<PosedSample>,
    first_done: bool,
    period: RunningMedian,
    layout: VelocityLayout,
    out: ReadySamples,
}

/// Where each entry of `q` goes in `qdot`, and which entries are ball joint
/// quaternions; the identity (`qdot` as long as `q`) by default.
#[derive(Debug, Default, Clone)]
struct VelocityLayout {
    /// Per entry of `q`: its column of `qdot`, or `None` for a quaternion entry.
    column: Vec<Option<usize>>,
    /// Per ball joint: the index in `q` of its quaternion's `w`, its first column.
    balls: Vec<(usize, usize)>,
    /// The length of `qdot`.
    nqdot: usize,
}

impl Differentiator {
    /// A differentiator for `model`'s joint vector: its ball joints'
    /// quaternions (`q`, length `nq`) become angular velocities (`qdot`,
    /// length `nqdot`). [`Differentiator::default`] treats every entry of
    /// `q` as a coordinate.
    pub fn for_model(model: &rmp_core::Model) -> Self {
        let column = (0..model.nq())
            .map(|j| (!model.is_ball_coordinate(j)).then(|| model.velocity_index(j)))
            .collect();
        let balls = model.ball_joints().iter().map(|b| (b.quaternion, b.velocity)).collect();
        Self {
            layout: VelocityLayout {
                column,
                balls,
                nqdot: model.nqdot(),
            },
            ..Self::default()
        }
    }

    /// Adds the next sample (later than the last), posed at `base`.
    pub fn push(&mut self, js: &JointSample, base: Se3) {
        if let Some(last) = self.window.back() {
            let dt = js.t - last.js.t;
            if self.period.value.is_some_and(|p| dt as f64 > JOINT_GAP_PERIODS * p) {
                self.flush();
            } else {
                self.period.push(dt);
            }
        }
        let mut slot = self.spare.pop().unwrap_or_default();
        slot.js.copy_from(js);
        slot.base = base;
        self.window.push_back(slot);
        if self.window.len() == 3 {
            let nodes: [&PosedSample; 3] = [&self.window[0], &self.window[1], &self.window[2]];
            if !self.first_done {
                differentiate(&self.layout, &nodes, 0, self.out.next_slot());
                self.first_done = true;
            }
            differentiate(&self.layout, &nodes, 1, self.out.next_slot());
            let oldest = self.window.pop_front();
            if let Some(old) = std::mem::replace(&mut self.prev, oldest) {
                self.spare.push(old);
            }
        }
    }

    /// Ends the current run: its last samples get one-sided differences.
    pub fn flush(&mut self) {
        let out = &mut self.out;
        match self.window.len() {
            1 if !self.first_done => differentiate(&self.layout, &[&self.window[0]], 0, out.next_slot()),
            2 if !self.first_done => {
                let nodes = [&self.window[0], &self.window[1]];
                differentiate(&self.layout, &nodes, 0, out.next_slot());
                differentiate(&self.layout, &nodes, 1, out.next_slot());
            }
            2 => match &self.prev {
                Some(p) => differentiate(&self.layout, &[p, &self.window[0], &self.window[1]], 2, out.next_slot()),
                None => differentiate(&self.layout, &[&self.window[0], &self.window[1]], 1, out.next_slot()),
            },
            _ => {}
        }
        self.spare.extend(self.window.drain(..).chain(self.prev.take()));
        self.first_done = false;
    }

    /// The samples ready, in time order, until [`Self::clear_ready`].
    pub fn ready(&self) -> &[KinematicSample] {
        &self.out.slots[..self.out.len]
    }

    /// Marks the ready samples as used (their storage is kept for the next).
    pub fn clear_ready(&mut self) {
        self.out.len = 0;
    }
}

/// The state at `nodes[at]`, written into `out`: derivatives of the
/// polynomial through the nodes.
fn differentiate(layout: &VelocityLayout, nodes: &[&PosedSample], at: usize, out: &mut KinematicSample) {
    let here = nodes[at];
    let m = nodes.len();
    let mut ts = [0.0; 5];
    for (k, n) in nodes.iter().enumerate() {
        ts[k] = (n.js.t - here.js.t) as f64 * 1e-9;
    }
    let w = fornberg_weights(0.0, &ts[..m]);
    let nq = here.js.q.len();
    // Without a model's layout, every entry of q is a coordinate.
    let column = |j: usize| {
        if layout.column.is_empty() {
            Some(j)
        } else {
            layout.column[j]
        }
    };
    let nqdot = if layout.column.is_empty() { nq } else { layout.nqdot };
    let (qd, qdd) = (&mut out.qd, &mut out.qdd);
    qd.clear();
    qd.resize(nqdot, 0.0);
    qdd.clear();
    qdd.resize(nqdot, 0.0);
    let all_measured = m >= 2 && nodes.iter().all(|n| n.js.qd.is_some());
    for j in 0..nq {
        let Some(c) = column(j) else { continue };
        qd[c] = match &here.js.qd {
            Some(v) => v[j],
            None => (0..m).map(|k| w[1][k] * nodes[k].js.q[j]).sum(),
        };
        qdd[c] = if all_measured {
            (0..m)
                .map(|k| w[1][k] * nodes[k].js.qd.as_ref().map_or(0.0, |v| v[j]))
                .sum()
        } else {
            (0..m).map(|k| w[2][k] * nodes[k].js.q[j]).sum()
        };
    }
    // Ball joints: the chart log(R_here^T R_k) at this sample.
    for &(quaternion, c) in &layout.balls {
        let rotation = |n: &PosedSample| rmp_core::model::ball_rotation(&n.js.q[quaternion..quaternion + 4]);
        let inverse = rotation(here).transpose();
        for (k, n) in nodes.iter().enumerate() {
            if k == at {
                continue;
            }
            let xi = rmp_core::spatial::log_so3(&(inverse * rotation(n)));
            for a in 0..3 {
                qd[c + a] += w[1][k] * xi[a];
                qdd[c + a] += w[2][k] * xi[a];
            }
        }
    }
    // base: chart at this sample's pose, xi_k = log(T_here^-1 T_k)
    let inv = here.base.inverse();
    let mut v0 = Twist::zeros();
    let mut a0 = Twist::zeros();
    for (k, n) in nodes.iter().enumerate() {
        if k == at {
            continue;
        }
        let xi = log_se3(&inv.compose(&n.base));
        v0 += xi * w[1][k];
        a0 += xi * w[2][k];
    }
    out.log_time = here.js.log_time;
    out.stamp = u64::try_from(here.js.t).unwrap_or(0);
    out.q.clear();
    out.q.extend_from_slice(&here.js.q);
    out.base = here.base;
    out.v0 = v0;
    out.a0 = a0;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pushes joint positions `q` at `t_s` seconds, the base at `x` along world x.
    fn push(d: &mut Differentiator, t_s: f64, q: Vec<f64>, x: f64) {
        let js = JointSample {
            log_time: 0,
            t: (t_s * 1e9) as i64,
            q,
            qd: None,
        };
        d.push(&js, Se3::from_translation(nalgebra::Vector3::new(x, 0.0, 0.0)));
    }

    /// Quadratic joint and base tracks: the window's derivatives are exact,
    /// at the ends too, and every sample comes out once, in order.
    #[test]
    fn differentiator_is_exact_on_quadratics_and_emits_each_sample_once() {
        let f = |t: f64| 0.5 + 2.0 * t - 3.0 * t * t;
        let mut d = Differentiator::default();
        let times = [0.0, 0.01, 0.021, 0.03, 0.042, 0.05];
        for &t in &times {
            push(&mut d, t, vec![f(t)], 0.2 * t * t);
        }
        d.flush();
        assert_eq!(d.ready().len(), times.len());
        for (ks, &t) in d.ready().iter().zip(&times) {
            assert_eq!(ks.stamp, (t * 1e9) as u64);
            assert!((ks.qd[0] - (2.0 - 6.0 * t)).abs() < 1e-6, "qd at {t}: {}", ks.qd[0]);
            assert!((ks.qdd[0] + 6.0).abs() < 1e-4, "qdd at {t}: {}", ks.qdd[0]);
            assert!((ks.v0[3] - 0.4 * t).abs() < 1e-7, "v0 at {t}");
            assert!((ks.a0[3] - 0.4).abs() < 1e-4, "a0 at {t}");
        }
    }

    /// A ball joint turning as `R(t) = R0 exp(t w + t^2/2 a)` about its child
    /// frame, beside a hinge: its rows of `qd` and `qdd` are the angular
    /// velocity and acceleration `R^T dR/dt` (second-order accurate), not
    /// the rates of the quaternion's components.
    #[test]
    fn ball_joints_are_differentiated_on_the_sphere() {
        let xml = r#"<mujoco><worldbody><body name="b"><freejoint/><geom size="0.1"/>
            <body name="c"><joint name="s" type="ball"/><geom size="0.1"/>
            <body name="d"><joint name="k"/><geom size="0.1"/></body></body></body></worldbody></mujoco>"#;
        let model = rmp_core::Model::from_mjcf_str(xml, ".").unwrap();
        assert_eq!((model.nq(), model.nqdot()), (5, 4));
        let (w, a) = (
            nalgebra::Vector3::new(0.8, -1.5, 2.0),
            nalgebra::Vector3::new(-3.0, 1.0, 4.0),
        );
        let start = nalgebra::UnitQuaternion::from_euler_angles(0.3, -0.7, 1.9);
        let at = |t: f64| {
            let q = start * nalgebra::UnitQuaternion::from_scaled_axis(w * t + a * (0.5 * t * t));
            vec![q.w, q.i, q.j, q.k, 0.5 * t]
        };
        let mut d = Differentiator::for_model(&model);
        let times = [0.0, 0.001, 0.0021, 0.003, 0.0042];
        for &t in &times {
            push(&mut d, t, at(t), 0.0);
        }
        d.flush();
        for (ks, &t) in d.ready().iter().zip(&times).skip(1).take(3) {
            // The body angular velocity of exp(phi(t)) is J_r(phi) phi'(t).
            let phi = w * t + a * (0.5 * t * t);
            let rate = w + a * t;
            let want = right_jacobian(&phi) * rate;
            assert_eq!((ks.qd.len(), ks.qdd.len()), (4, 4));
            let got = nalgebra::Vector3::new(ks.qd[0], ks.qd[1], ks.qd[2]);
            assert!((got - want).norm() < 1e-5, "qd at {t}: {got} vs {want}");
            let got = nalgebra::Vector3::new(ks.qdd[0], ks.qdd[1], ks.qdd[2]);
            assert!((got - a).norm() < 2e-2, "qdd at {t}: {got} vs {a}");
            assert!((ks.qd[3] - 0.5).abs() < 1e-9 && ks.qdd[3].abs() < 1e-6);
        }
    }

    /// `J_r(phi) = 1 - (1 - cos t)/t^2 S(phi) + (t - sin t)/t^3 S(phi)^2`, `t = |phi|`.
    fn right_jacobian(phi: &nalgebra::Vector3<f64>) -> nalgebra::Matrix3<f64> {
        let t = phi.norm();
        let s = rmp_core::spatial::skew(phi);
        nalgebra::Matrix3::identity() - s * ((1.0 - t.cos()) / (t * t)) + s * s * ((t - t.sin()) / (t * t * t))
    }

    #[test]
    fn differentiator_breaks_at_gaps_and_handles_short_runs() {
        let mut d = Differentiator::default();
        for t in [0.0, 0.01, 0.02, 0.03, 1.0, 1.01] {
            push(&mut d, t, vec![t], 0.0);
        }
        d.flush();
        assert_eq!(d.ready().len(), 6);
        // after the gap, a two-sample run: linear, no acceleration
        assert!((d.ready()[4].qd[0] - 1.0).abs() < 1e-9);
        assert_eq!(d.ready()[4].qdd[0], 0.0);
        let mut d = Differentiator::default();
        push(&mut d, 0.0, vec![1.0], 0.0);
        d.flush();
        assert_eq!(d.ready().len(), 1);
        assert_eq!(d.ready()[0].qd[0], 0.0);
    }

    #[test]
    fn fornberg_matches_three_point_and_is_exact_on_quartics() {
        let t = [0.3, 0.41, 0.6];
        for at in 0..3 {
            let w = fornberg_weights(t[at], &t);
            let w3 = first_derivative_weights(t, at);
            for k in 0..3 {
                assert!((w[1][k] - w3[k]).abs() < 1e-9);
                assert!((w[2][k] - second_derivative_weights(t)[k]).abs() < 1e-7);
            }
        }
        let x = [0.0, 0.013, 0.031, 0.04, 0.062];
        let f = |t: f64| 1.0 - 2.0 * t + 3.0 * t * t - 40.0 * t.powi(3) + 500.0 * t.powi(4);
        let d1 = |t: f64| -2.0 + 6.0 * t - 120.0 * t * t + 2000.0 * t.powi(3);
        let d2 = |t: f64| 6.0 - 240.0 * t + 6000.0 * t * t;
        for &x0 in &[0.0, 0.02, 0.04, 0.062] {
            let w = fornberg_weights(x0, &x);
            let v: [f64; 3] = [0, 1, 2].map(|m| (0..5).map(|k| w[m][k] * f(x[k])).sum());
            assert!((v[0] - f(x0)).abs() < 1e-9);
            assert!((v[1] - d1(x0)).abs() < 1e-6, "{} {}", v[1], d1(x0));
            assert!((v[2] - d2(x0)).abs() < 1e-4, "{} {}", v[2], d2(x0));
        }
    }

    /// Exact for any quadratic, on a non-uniform grid, at every point.
    #[test]
    fn exact_on_quadratics() {
        let t = [0.3, 0.41, 0.6];
        let f = |x: f64| 2.0 - 3.0 * x + 5.0 * x * x;
        let df = |x: f64| -3.0 + 10.0 * x;
        let vals = [f(t[0]), f(t[1]), f(t[2])];
        for at in 0..3 {
            let w = first_derivative_weights(t, at);
            let d: f64 = (0..3).map(|k| w[k] * vals[k]).sum();
            assert!((d - df(t[at])).abs() < 1e-9, "at {at}: {d} vs {}", df(t[at]));
        }
        let w = second_derivative_weights(t);
        let d2: f64 = (0..3).map(|k| w[k] * vals[k]).sum();
        assert!((d2 - 10.0).abs() < 1e-9);
    }

    /// Second-order convergence of the central formulas on sin.
    #[test]
    fn converges_on_sine() {
        let err = |h: f64| {
            let t = [1.0 - h, 1.0, 1.0 + 1.3 * h];
            let v = t.map(f64::sin);
            let w = first_derivative_weights(t, 1);
            ((0..3).map(|k| w[k] * v[k]).sum::<f64>() - 1.0f64.cos()).abs()
        };
        let ratio = err(0.02) / err(0.01);
        assert!(ratio > 3.5 && ratio < 4.5, "ratio {ratio}");
    }
}
