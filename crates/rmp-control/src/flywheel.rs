//! The reaction mass as a flywheel: how far beyond the support its turning
//! lets the capture point lie.
//!
//! # The model
//! In the vertical plane of a horizontal direction `u` (the axis `a = e_z x
//! u`), with the CoM at constant height `z` and the CoP at `p`, the moment
//! balance of the whole robot (the planner's module doc) reads
//!
//! ```text
//! x'' = omega0^2 (x - p) - L' / (M z),    L = k_G . a,    omega0^2 = g / z,
//! ```
//!
//! so the LIPM's capture point `xi = x + x' / omega0` moves as
//!
//! ```text
//! xi' = omega0 (xi - p - L' / (M g)):
//! ```
//!
//! the rate of the centroidal angular momentum acts as a shift of the CoP by
//! `L' / (M g)`. Holding the CoP at the support's edge `p_e`,
//! `xi(t) - p_e = e^(omega0 t) (xi_0 - p_e - B(t))` with
//! `B(t) = (omega0 / (M g)) int_0^t e^(-omega0 s) L'(s) ds`, and the CoM is
//! captured (its capture point stays bounded) iff `xi_0 - p_e <= B(inf)`:
//! the **reach** `B` of the reaction mass.
//!
//! The reaction mass turns: the locked body's mean angular velocity is
//! `I_G^-1 k_G` (the RMP's rotational state, chapter section 4), and over a
//! recovery with the shape held the angle it turns through about `a` is
//! `Theta / I`, `Theta = int L dt`. What bounds it is the joints: the upper
//! body can take an angular displacement `Theta` of at most `H` (its inertia
//! about the hips times the angle its joints allow, kg m^2 rad), and the
//! joints can make `|L'| <= tau`. Integrating `B(inf)` by parts twice (with
//! `L` and `Theta` bounded),
//!
//! ```text
//! B = (omega0 / (M g)) (-L_0 - omega0 Theta_0 + omega0^2 int_0^inf e^(-omega0 s) Theta(s) ds),
//! ```
//!
//! so the best torque history is the one whose `Theta` is largest at every
//! instant: the full torque `tau` until the last moment from which the full
//! reverse torque stops the reaction mass exactly at `Theta = H` (any
//! admissible history stays below this one pointwise, by integrating
//! `Theta'' <= tau` twice before the switch and the stopping distance
//! `L^2 / (2 tau)` after it). With `w = sqrt(tau (H - Theta_0) + L_0^2 / 2)`
//! the two phases last `t1 = (w - L_0) / tau` and `t2 = w / tau`, and
//!
//! ```text
//! B = (tau / (M g)) (1 - 2 e^(-omega0 t1) + e^(-omega0 (t1 + t2))),
//! ```
//!
//! which for `L_0 = Theta_0 = 0` is the flywheel capture point of Pratt et
//! al. (2006), `(tau / (M g)) (1 - e^(-omega0 sqrt(H / tau)))^2`, and for an
//! unbounded torque tends to `(omega0 / (M g)) (omega0 (H - Theta_0) - L_0)`.
//! `B` falls strictly as `L_0` grows: a push above the CoM, which spins the
//! body toward the fall (`L_0 = h J` for an impulse `J` at the height `h`
//! above the CoM), uses up part of the reach. The history is feasible iff
//! `L_0^2 / (2 tau) <= H - Theta_0` (the spin can be stopped within the
//! budget) and, for a spin away from the fall, `Theta_0 - L_0^2 / (2 tau) >=
//! -H`; otherwise the reaction mass cannot keep the robot within its joints'
//! limits and [`ReactionMass::reach`] returns `None`.
//!
//! Assumed: the CoM height and the body's shape (its CRB inertia) held over
//! the recovery, the CoP at the edge from the instant of the push, one
//! horizontal direction.

use crate::config::{non_negative, positive, ConfigError};

/// The LIPM of a standing robot: mass, CoM height through `omega0`, gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lipm {
    /// The robot's mass `M` (kg).
    pub mass: f64,
    /// `omega0 = sqrt(g / z)` (1/s), `z` the CoM height above the CoP.
    pub omega0: f64,
    /// Gravity `g` (m/s^2).
    pub gravity: f64,
}

/// What the reaction mass can do about one horizontal axis (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReactionMass {
    /// The largest rate of the centroidal angular momentum about the axis,
    /// `tau` (N m): e.g. the hips' effort limits.
    pub max_torque: f64,
    /// The largest angular displacement `H = max int k_G . a dt` the body
    /// can take before its joints' limits (kg m^2 rad): e.g. the upper
    /// body's inertia about the hips times its hip-joint range.
    pub angular_budget: f64,
}

/// The torque history of the largest reach: `+tau` for `accelerate`, then
/// `-tau` for `brake` (s), then none.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BangBang {
    /// The time at the full torque toward the fall's side (s).
    pub accelerate: f64,
    /// The time at the full reverse torque that follows (s).
    pub brake: f64,
}

impl Lipm {
    /// Checks that every field is finite and positive.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("mass", self.mass)?;
        positive("omega0", self.omega0)?;
        positive("gravity", self.gravity)
    }
}

impl ReactionMass {
    /// Checks that the torque is finite and positive and the budget finite
    /// and not negative.
    pub fn validate(&self) -> Result<(), ConfigError> {
        positive("max_torque", self.max_torque)?;
        non_negative("angular_budget", self.angular_budget)
    }

    /// The torque history of the largest reach from the angular momentum
    /// `momentum` (`L_0`, N m s, positive toward the fall) and the
    /// displacement already taken `displacement` (`Theta_0`, kg m^2 rad), or
    /// `None` when no history keeps `|Theta| <= H` (module doc).
    pub fn profile(&self, momentum: f64, displacement: f64) -> Option<BangBang> {
        let tau = self.max_torque;
        let room = self.angular_budget - displacement;
        let stop = momentum * momentum / (2.0 * tau);
        // false for a NaN state too
        let within_budget = room >= stop && (momentum >= 0.0 || displacement - stop >= -self.angular_budget);
        if !within_budget {
            return None;
        }
        let w = (tau * room + 0.5 * momentum * momentum).sqrt();
        Some(BangBang {
            accelerate: ((w - momentum) / tau).max(0.0),
            brake: w / tau,
        })
    }

    /// The reach `B` (m): how far beyond the CoP's bound the LIPM's capture
    /// point `x + x'/omega0` may lie for the reaction mass to capture the
    /// CoM, with the angular momentum `momentum` (`L_0`, N m s, positive
    /// toward the fall) and the displacement `displacement` (`Theta_0`) at
    /// the start; `None` when the spin cannot be kept within the budget.
    pub fn reach(&self, lipm: &Lipm, momentum: f64, displacement: f64) -> Option<f64> {
        let BangBang { accelerate, brake } = self.profile(momentum, displacement)?;
        let e1 = (-lipm.omega0 * accelerate).exp();
        let e2 = (-lipm.omega0 * (accelerate + brake)).exp();
        Some(self.max_torque / (lipm.mass * lipm.gravity) * (1.0 - 2.0 * e1 + e2))
    }

    /// The largest horizontal impulse `J` (N s) through a point `height`
    /// (m) above the CoM that the reaction mass and a CoP at `distance` (m)
    /// ahead of the CoM capture, the robot at rest before: the least `J`
    /// with `J / (M omega0) - distance > B(height J, 0)`, or no capture.
    /// For `height >= 0` that condition holds for every larger `J` (`B`
    /// falls as `L_0` grows) and the result is its root to 1e-12 relative;
    /// for `height < 0` it is the first failure on a grid of 1e-3 of the
    /// impulse past which nothing is captured, `M omega0 (distance + tau /
    /// (M g))`, refined within its cell. NaN when
    /// `distance` or `height` is not finite.
    pub fn capture_impulse(&self, lipm: &Lipm, distance: f64, height: f64) -> f64 {
        if !(distance.is_finite() && height.is_finite()) {
            return f64::NAN;
        }
        let captured = |j: f64| match self.reach(lipm, height * j, 0.0) {
            Some(b) => j / (lipm.mass * lipm.omega0) - distance <= b,
            None => false,
        };
        let mut lo = 0.0;
        if !captured(lo) {
            return 0.0;
        }
        // the reach never exceeds tau / (M g): past this impulse nothing is
        // captured (not negative, as J = 0 is captured)
        let upper = lipm.mass * lipm.omega0 * (distance + self.max_torque / (lipm.mass * lipm.gravity));
        let mut hi = upper * (1.0 + 1e-9) + f64::MIN_POSITIVE;
        if height < 0.0 {
            let step = 1e-3 * hi;
            while lo + step < hi && captured(lo + step) {
                lo += step;
            }
            hi = (lo + step).min(hi);
        }
        while hi - lo > 1e-12 * hi {
            let mid = 0.5 * (lo + hi);
            if captured(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIPM: Lipm = Lipm {
        mass: 33.3,
        omega0: 4.0,
        gravity: 9.81,
    };
    const WHEEL: ReactionMass = ReactionMass {
        max_torque: 60.0,
        angular_budget: 3.0,
    };

    /// `x'' = omega0^2 (x - p) - L' / (M z)`, `Theta' = L`, `L' = u` by RK4
    /// over `[0, t]` in `n` steps; the state is `[x, x', Theta, L]`.
    fn simulate(s: [f64; 4], p: f64, u: f64, t: f64, n: usize) -> [f64; 4] {
        let z = LIPM.gravity / (LIPM.omega0 * LIPM.omega0);
        let f = |s: [f64; 4]| [s[1], LIPM.omega0.powi(2) * (s[0] - p) - u / (LIPM.mass * z), s[3], u];
        let h = t / n as f64;
        let mut s = s;
        for _ in 0..n {
            let add = |a: [f64; 4], b: [f64; 4], k: f64| std::array::from_fn::<f64, 4, _>(|i| a[i] + k * b[i]);
            let k1 = f(s);
            let k2 = f(add(s, k1, h / 2.0));
            let k3 = f(add(s, k2, h / 2.0));
            let k4 = f(add(s, k3, h));
            s = std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        }
        s
    }

    /// The capture point's distance past the CoP `p` after the bang-bang
    /// history, from a CoM at rest at 0 given the velocity whose capture
    /// point lies `offset` beyond `p`; and the largest `Theta` on the way.
    fn run_bang_bang(momentum: f64, displacement: f64, p: f64, offset: f64) -> (f64, f64, [f64; 4]) {
        let profile = WHEEL.profile(momentum, displacement).unwrap();
        let mut s = [0.0, LIPM.omega0 * (p + offset), displacement, momentum];
        let mut peak = displacement;
        let n = 400;
        for (u, t) in [
            (WHEEL.max_torque, profile.accelerate),
            (-WHEEL.max_torque, profile.brake),
        ] {
            for _ in 0..n {
                s = simulate(s, p, u, t / n as f64, 20);
                peak = peak.max(s[2]);
            }
        }
        (s[0] + s[1] / LIPM.omega0 - p, peak, s)
    }

    #[test]
    fn the_reach_is_where_a_simulated_lipm_with_flywheel_comes_to_rest_over_the_cop() {
        for (momentum, displacement) in [(0.0, 0.0), (4.0, 0.0), (-3.0, 0.5), (2.0, -1.0)] {
            let b = WHEEL.reach(&LIPM, momentum, displacement).unwrap();
            let (rest, peak, end) = run_bang_bang(momentum, displacement, 0.05, b);
            assert!(rest.abs() < 1e-9, "L0 {momentum}: capture point {rest} m past the CoP");
            assert!(peak <= WHEEL.angular_budget + 1e-9 && (end[2] - WHEEL.angular_budget).abs() < 1e-9);
            assert!(end[3].abs() < 1e-9, "the reaction mass still spins: {}", end[3]);
            // a capture point 1 mm farther runs away forward, 1 mm nearer comes back
            assert!(run_bang_bang(momentum, displacement, 0.05, b + 1e-3).0 > 1e-4);
            assert!(run_bang_bang(momentum, displacement, 0.05, b - 1e-3).0 < -1e-4);
        }
    }

    /// The extremes of `Theta` over a step of length `h` at the constant
    /// rate `u` from `(theta, l)`.
    fn extremes(theta: f64, l: f64, u: f64, h: f64) -> (f64, f64) {
        let end = theta + l * h + 0.5 * u * h * h;
        let (mut lo, mut hi) = (theta.min(end), theta.max(end));
        if u != 0.0 && (-l / u) > 0.0 && (-l / u) < h {
            let turn = theta - l * l / (2.0 * u);
            lo = lo.min(turn);
            hi = hi.max(turn);
        }
        (lo, hi)
    }

    /// `(omega0 / (M g)) int e^(-omega0 s) u(s) ds` of a piecewise-constant
    /// history, exactly.
    fn history_reach(steps: &[(f64, f64)]) -> f64 {
        let (w, mut t, mut b) = (LIPM.omega0, 0.0, 0.0);
        for &(u, h) in steps {
            b += u * ((-w * t).exp() - (-w * (t + h)).exp()) / w;
            t += h;
        }
        w / (LIPM.mass * LIPM.gravity) * b
    }

    #[test]
    fn no_admissible_torque_history_reaches_farther() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (tau, budget, h) = (WHEEL.max_torque, WHEEL.angular_budget, 0.002);
        for &(momentum, displacement) in &[(0.0, 0.0), (5.0, 0.0), (-4.0, 1.0)] {
            let best = WHEEL.reach(&LIPM, momentum, displacement).unwrap();
            let mut closest = f64::INFINITY;
            for trial in 0..300 {
                let (mut theta, mut l, mut steps) = (displacement, momentum, Vec::new());
                // full torque whenever safe (the greedy history), mostly full, or uniform
                let full = [1.0, 0.8, 0.0][trial % 3];
                for _ in 0..1500 {
                    let mut u = if uniform() < full {
                        tau
                    } else {
                        tau * (2.0 * uniform() - 1.0)
                    };
                    let safe = |u: f64| {
                        let (lo, hi) = extremes(theta, l, u, h);
                        let (t1, l1) = (theta + l * h + 0.5 * u * h * h, l + u * h);
                        hi <= budget
                            && lo >= -budget
                            && t1 + l1.max(0.0).powi(2) / (2.0 * tau) <= budget
                            && t1 - l1.min(0.0).powi(2) / (2.0 * tau) >= -budget
                    };
                    let brake = if l == 0.0 { 0.0 } else { -tau * l.signum() };
                    if !safe(u) {
                        u = brake; // stopping is always within the budget from a safe state
                    }
                    let (t1, l1) = (theta + l * h + 0.5 * u * h * h, l + u * h);
                    if u == brake && l != 0.0 && l1.signum() != l.signum() {
                        steps.push((u, (l / tau).abs())); // stop exactly at rest
                        theta += l * l.abs() / (2.0 * tau);
                        l = 0.0;
                        continue;
                    }
                    steps.push((u, h));
                    (theta, l) = (t1, l1);
                    assert!(theta.abs() <= budget + 1e-9, "the history left the budget: {theta}");
                }
                if l != 0.0 {
                    steps.push((-tau * l.signum(), (l / tau).abs()));
                }
                let b = history_reach(&steps);
                assert!(b <= best + 1e-12, "a history reaches {b} > {best}");
                closest = closest.min(best - b);
            }
            // the search is sharp enough to come near the optimum
            assert!(closest < 0.01 * best.abs(), "closest {closest} of {best}");
        }
    }

    #[test]
    fn without_spin_the_reach_is_pratts_flywheel_capture_point() {
        for (tau, budget) in [(60.0, 3.0), (10.0, 0.2), (300.0, 20.0)] {
            let wheel = ReactionMass {
                max_torque: tau,
                angular_budget: budget,
            };
            let pratt = tau / (LIPM.mass * LIPM.gravity) * (1.0 - (-LIPM.omega0 * (budget / tau).sqrt()).exp()).powi(2);
            let b = wheel.reach(&LIPM, 0.0, 0.0).unwrap();
            assert!((b - pratt).abs() < 1e-15, "{b} vs Pratt's {pratt}");
        }
    }

    #[test]
    fn an_unbounded_torque_reaches_as_far_as_the_budget_allows_at_once() {
        let wheel = ReactionMass {
            max_torque: 1e12,
            angular_budget: 3.0,
        };
        for (momentum, displacement) in [(0.0, 0.0), (4.0, 1.0), (-2.0, -0.5)] {
            let b = wheel.reach(&LIPM, momentum, displacement).unwrap();
            let limit = LIPM.omega0 / (LIPM.mass * LIPM.gravity)
                * (LIPM.omega0 * (wheel.angular_budget - displacement) - momentum);
            assert!((b - limit).abs() < 1e-5 * limit.abs(), "{b} vs {limit}");
        }
    }

    #[test]
    fn a_spin_toward_the_fall_shortens_the_reach() {
        let mut last = f64::INFINITY;
        for i in -40..=40 {
            let momentum = 0.5 * i as f64;
            let Some(b) = WHEEL.reach(&LIPM, momentum, 0.0) else {
                continue;
            };
            assert!(b < last, "L0 {momentum}: {b} after {last}");
            last = b;
        }
    }

    #[test]
    fn a_spin_the_budget_cannot_stop_has_no_reach() {
        let tau = WHEEL.max_torque;
        let limit = (2.0 * tau * WHEEL.angular_budget).sqrt();
        assert!(WHEEL.reach(&LIPM, 0.999 * limit, 0.0).is_some());
        assert!(WHEEL.reach(&LIPM, 1.001 * limit, 0.0).is_none());
        assert!(WHEEL.reach(&LIPM, -0.999 * limit, 0.0).is_some());
        assert!(WHEEL.reach(&LIPM, -1.001 * limit, 0.0).is_none());
        assert!(WHEEL.reach(&LIPM, 0.0, 1.01 * WHEEL.angular_budget).is_none());
        assert!(WHEEL.reach(&LIPM, f64::NAN, 0.0).is_none() && WHEEL.reach(&LIPM, 0.0, f64::NAN).is_none());
    }

    #[test]
    fn the_capture_impulse_meets_the_reach() {
        let d = 0.06;
        let lipm_bound = LIPM.mass * LIPM.omega0 * d;
        let none = ReactionMass {
            max_torque: 60.0,
            angular_budget: 0.0,
        };
        assert!((none.capture_impulse(&LIPM, d, 0.0) - lipm_bound).abs() < 1e-9 * lipm_bound);
        let at_com = WHEEL.capture_impulse(&LIPM, d, 0.0);
        let b0 = WHEEL.reach(&LIPM, 0.0, 0.0).unwrap();
        assert!((at_com - LIPM.mass * LIPM.omega0 * (d + b0)).abs() < 1e-9 * at_com);
        let above = WHEEL.capture_impulse(&LIPM, d, 0.3);
        let b = WHEEL.reach(&LIPM, 0.3 * above, 0.0).unwrap();
        assert!(
            (above / (LIPM.mass * LIPM.omega0) - d - b).abs() < 1e-9,
            "the root misses the reach"
        );
        assert!(above < at_com, "a push above the CoM spins the body toward the fall");
        let below = WHEEL.capture_impulse(&LIPM, d, -0.2);
        assert!(
            below > at_com,
            "a push below the CoM spins it away: {below} vs {at_com}"
        );
        // a CoM already past the CoP's bound is caught by the reaction mass alone
        let past = WHEEL.capture_impulse(&LIPM, -0.01, 0.0);
        assert!((past - LIPM.mass * LIPM.omega0 * (b0 - 0.01)).abs() < 1e-9 * past);
        assert!(WHEEL.capture_impulse(&LIPM, f64::INFINITY, 0.0).is_nan());
    }

    #[test]
    fn bad_parameters_are_named() {
        let bad = ReactionMass {
            max_torque: -1.0,
            angular_budget: 1.0,
        };
        assert!(matches!(bad.validate(), Err(ConfigError::OutOfRange { name, .. }) if name == "max_torque"));
        let nan = ReactionMass {
            max_torque: 1.0,
            angular_budget: f64::NAN,
        };
        assert!(matches!(nan.validate(), Err(ConfigError::NotFinite(name)) if name == "angular_budget"));
        assert!(Lipm { mass: 0.0, ..LIPM }.validate().is_err());
        assert!(WHEEL.validate().is_ok() && LIPM.validate().is_ok());
    }
}
