//! The RMP as a mechanical model (chapter section 4, Table 1).
//!
//! - [`ReactionWheelPendulum`]: the 2D reaction wheel pendulum of section 4.2,
//!   coordinates `(theta, alpha, r_l, r)`, forces `(tau_theta, tau, f_l, f)`
//!   (eqs. 19-23, with the typos of the printed eq. 19 and of the printed
//!   balance torque corrected; the derivation is in its module docs).
//! - [`Rmp3d`]: the 3D RMP of Table 1 with its own Lagrangian dynamics,
//!   11 coordinates `(r_1, r_2, r_3, α, β, γ, r_l, θ, φ, x_CoP, y_CoP)`; the CoP
//!   is a kinematic input of its forward dynamics (the leg is massless).
//!
//! Every model here has the same API shape: `mass_matrix`, `bias_forces`,
//! `inverse_dynamics`, `forward_dynamics` (which fails instead of dividing by
//! a singular mass matrix), kinetic / potential / total `energy`, and a
//! fixed-step RK4 `simulate` that returns a [`Trajectory`].
//!
//! Conventions: SI units, angles in radians, gravity `g > 0` pulls along
//! world `-y` in 2D (the CoP is the origin) and `-z` in 3D (the CoP is on the
//! ground `z = 0`).

pub mod reaction_wheel;
pub mod rmp3d;

pub use reaction_wheel::ReactionWheelPendulum;
pub use rmp3d::{Matrix11, Rmp3d};

use crate::validate::check_finite;
use crate::RmpError;

/// Largest number of RK4 steps a `simulate` call accepts (`duration / dt`).
///
/// A trajectory of this many samples of the 2D model takes about 80 MB; a
/// larger request is refused with [`RmpError::InvalidInput`] instead of
/// attempting a huge allocation.
pub const MAX_SIMULATION_STEPS: usize = 1_000_000;

/// A time-varying force law `forces(t, x, xd)` for `simulate`: the
/// generalized forces (`F` of them) at time `t` and state `(x, xd)` of a model
/// with `N` coordinates.
pub type ForceLaw<'a, const N: usize, const F: usize = N> = dyn Fn(f64, &[f64; N], &[f64; N]) -> [f64; F] + 'a;

/// A sampled motion of a model with `N` generalized coordinates, as returned
/// by `simulate`. Sample `i` is the state at time `t[i]`; `t[0] = 0` is the
/// initial state, so every vector has `steps + 1` entries.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory<const N: usize = 4> {
    /// Sample times `t_i` (s), from 0 to the requested duration.
    pub t: Vec<f64>,
    /// Generalized coordinates `x(t_i)`.
    pub x: Vec<[f64; N]>,
    /// Generalized velocities `xd(t_i)`.
    pub xd: Vec<[f64; N]>,
    /// Mechanical energy `E_k + E_p` (kinetic plus gravitational) at `t_i`.
    /// It does not include the work done by the applied forces.
    pub energy: Vec<f64>,
}

impl<const N: usize> Trajectory<N> {
    /// Number of samples (`steps + 1`).
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True if the trajectory holds no sample (never the case for one
    /// returned by `simulate`, which always holds the initial state).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// Validates the mass and gravity of a model.
fn check_parameters(mass: f64, gravity: f64) -> Result<(), RmpError> {
    if !(mass.is_finite() && mass > 0.0) {
        return Err(RmpError::InvalidInput(format!("mass = {mass} must be finite and > 0")));
    }
    if !gravity.is_finite() {
        return Err(RmpError::InvalidInput(format!("gravity = {gravity} must be finite")));
    }
    Ok(())
}

/// Number of RK4 steps and the step length for `duration` at nominal `dt`:
/// `n = ceil(duration / dt)` (a ratio within 1e-9 of an integer is rounded to
/// it), `h = duration / n <= dt`, so the last sample lands on `duration`.
fn step_plan(duration: f64, dt: f64) -> Result<(usize, f64), RmpError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(RmpError::InvalidInput(format!("dt = {dt} must be finite and > 0")));
    }
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(RmpError::InvalidInput(format!(
            "duration = {duration} must be finite and >= 0"
        )));
    }
    let ratio = duration / dt;
    let nearest = ratio.round();
    let steps = if (ratio - nearest).abs() <= 1e-9 * nearest.max(1.0) {
        nearest
    } else {
        ratio.ceil()
    };
    if steps > MAX_SIMULATION_STEPS as f64 {
        return Err(RmpError::InvalidInput(format!(
            "duration / dt = {ratio:.3e} steps exceeds the limit of {MAX_SIMULATION_STEPS}"
        )));
    }
    let steps = steps as usize;
    let h = if steps == 0 { 0.0 } else { duration / steps as f64 };
    Ok((steps, h))
}

/// `a + s * b`, entry-wise.
fn axpy<const N: usize>(a: &[f64; N], s: f64, b: &[f64; N]) -> [f64; N] {
    std::array::from_fn(|i| a[i] + s * b[i])
}

/// Classic fixed-step RK4 for `xdd = accel(t, x, xd)`, recording the state
/// and `energy(x, xd)` at every step. Fails (with the time of failure) as soon
/// as `accel` fails or the state stops being finite.
fn integrate<const N: usize>(
    x0: &[f64; N],
    xd0: &[f64; N],
    duration: f64,
    dt: f64,
    mut accel: impl FnMut(f64, &[f64; N], &[f64; N]) -> Result<[f64; N], RmpError>,
    energy: impl Fn(&[f64; N], &[f64; N]) -> f64,
) -> Result<Trajectory<N>, RmpError> {
    check_finite("x0", x0)?;
    check_finite("xd0", xd0)?;
    let (steps, h) = step_plan(duration, dt)?;
    let mut traj = Trajectory {
        t: Vec::with_capacity(steps + 1),
        x: Vec::with_capacity(steps + 1),
        xd: Vec::with_capacity(steps + 1),
        energy: Vec::with_capacity(steps + 1),
    };
    let (mut x, mut v) = (*x0, *xd0);
    traj.t.push(0.0);
    traj.x.push(x);
    traj.xd.push(v);
    traj.energy.push(energy(&x, &v));
    for i in 0..steps {
        let t = i as f64 * h;
        let at = |e: RmpError| match e {
            RmpError::InvalidInput(m) => RmpError::InvalidInput(format!("at t = {t:.6} s: {m}")),
            other => other,
        };
        let a1 = accel(t, &x, &v).map_err(at)?;
        let (x2, v2) = (axpy(&x, 0.5 * h, &v), axpy(&v, 0.5 * h, &a1));
        let a2 = accel(t + 0.5 * h, &x2, &v2).map_err(at)?;
        let (x3, v3) = (axpy(&x, 0.5 * h, &v2), axpy(&v, 0.5 * h, &a2));
        let a3 = accel(t + 0.5 * h, &x3, &v3).map_err(at)?;
        let (x4, v4) = (axpy(&x, h, &v3), axpy(&v, h, &a3));
        let a4 = accel(t + h, &x4, &v4).map_err(at)?;
        for k in 0..N {
            x[k] += h / 6.0 * (v[k] + 2.0 * v2[k] + 2.0 * v3[k] + v4[k]);
            v[k] += h / 6.0 * (a1[k] + 2.0 * a2[k] + 2.0 * a3[k] + a4[k]);
        }
        check_finite("x", &x).map_err(at)?;
        check_finite("xd", &v).map_err(at)?;
        traj.t.push(if i + 1 == steps { duration } else { (i + 1) as f64 * h });
        traj.x.push(x);
        traj.xd.push(v);
        traj.energy.push(energy(&x, &v));
    }
    Ok(traj)
}

/// Helpers shared by the tests of the pendulum models.
#[cfg(test)]
mod test_util {
    /// SplitMix64, for seeded random states without a dependency.
    pub(super) struct Rng(pub(super) u64);

    impl Rng {
        /// Uniform in `[lo, hi)`.
        pub(super) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            lo + (hi - lo) * (z >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// `|a - b| <= tol (1 + max(|a|, |b|))`.
    pub(super) fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
    }

    /// f'(0) by central differences with one Richardson step (error O(h⁴)).
    pub(super) fn d1(f: impl Fn(f64) -> f64, h: f64) -> f64 {
        let c = |h: f64| (f(h) - f(-h)) / (2.0 * h);
        (4.0 * c(0.5 * h) - c(h)) / 3.0
    }

    /// f''(0) by central differences with one Richardson step (error O(h⁴)).
    pub(super) fn d2(f: impl Fn(f64) -> f64, h: f64) -> f64 {
        let f0 = f(0.0);
        let c = |h: f64| (f(h) - 2.0 * f0 + f(-h)) / (h * h);
        (4.0 * c(0.5 * h) - c(h)) / 3.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_plan_lands_on_duration_and_rejects_bad_input() {
        assert_eq!(step_plan(2.0, 1e-3).unwrap().0, 2000);
        let (n, h) = step_plan(1.0, 0.3).unwrap();
        assert_eq!(n, 4);
        assert!((h - 0.25).abs() < 1e-15);
        assert_eq!(step_plan(0.0, 0.1).unwrap(), (0, 0.0));
        for (d, dt) in [
            (1.0, 0.0),
            (1.0, -1e-3),
            (1.0, f64::NAN),
            (1.0, f64::INFINITY),
            (-1.0, 1e-3),
            (f64::NAN, 1e-3),
            (f64::INFINITY, 1e-3),
            (1e9, 1e-3),
            (1.0, 1e-300),
        ] {
            assert!(
                matches!(step_plan(d, dt), Err(RmpError::InvalidInput(_))),
                "duration {d}, dt {dt}"
            );
        }
    }

    #[test]
    fn rk4_is_fourth_order_on_harmonic_oscillator() {
        // xdd = -x, x(0) = 1: x(t) = cos t. RK4 global error ~ C h^4.
        let err = |dt: f64| {
            let tr = integrate(&[1.0], &[0.0], 1.0, dt, |_, x, _| Ok([-x[0]]), |_, _| 0.0).unwrap();
            (tr.x.last().unwrap()[0] - 1f64.cos()).abs()
        };
        let (e1, e2) = (err(0.1), err(0.05));
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.2, "order {order}");
        assert!(e2 < 1e-6);
    }
}
