//! The 2D reaction wheel pendulum (chapter section 4.2, eqs. 19-23).
//!
//! # Model
//! Coordinates `x = (theta, alpha, r_l, r)`, forces `(tau_theta, tau, f_l, f)`.
//! The CoP (pivot) is the origin, `y` points up, gravity is `(0, -g)`. With
//! `e(phi) = (cos phi, sin phi)` and `e_perp(phi) = (-sin phi, cos phi)`:
//! a massless leg of length `r_l` at elevation `theta` ends at the CoM
//! `r_G = r_l e(theta)`; two point masses `M/2` sit at `p_± = r_G ± r e(theta + alpha)`
//! on a bar whose angle `alpha` is measured *relative to the leg*.
//! `tau_theta` acts from the ground on the leg, `tau` from the leg on the bar
//! (and `-tau` back on the leg), `f_l` extends the leg, `f` is the generalized
//! force conjugate to `r` (the sum of the outward forces on the two masses).
//!
//! # Derivation
//! `ṗ_± = ṙ_l e(θ) + r_l θ̇ e_perp(θ) ± (ṙ e(θ+α) + r ω e_perp(θ+α))`, `ω = θ̇ + α̇`.
//! The `±` cross terms cancel in `Σ ½ (M/2) |ṗ_±|²`, so
//!
//! `E_k = ½ M (ṙ_l² + ṙ²) + ½ M r_l² θ̇² + ½ M r² (θ̇ + α̇)²`,  `E_p = M g r_l sin θ`.
//!
//! **Typo in the printed eq. 19**: its last term reads `½ M r² (θ̇² + α̇²)`. That
//! drops the cross term `M r² θ̇ α̇` (and is not right for an absolute `α`
//! either, which would give `½ M r² α̇²`). With it, Lagrange's equations would
//! give `τ = M r² α̈ + 2 M r ṙ α̇` and no `α̈` in `τ_θ`, contradicting eqs. 22-23.
//! The corrected `E_k` gives `d/dt ∂L/∂ẋ − ∂L/∂x = forces`, i.e. exactly the
//! printed eqs. 20-23 (which are therefore correct for the relative `α`):
//!
//! - (20) `f_l = M r̈_l − M r_l θ̇² + M g sin θ`
//! - (21) `f = M r̈ − M r ω²`
//! - (22) `τ_θ = M r_l² θ̈ + M r² (θ̈ + α̈) + 2 M r_l ṙ_l θ̇ + 2 M r ṙ ω + M g r_l cos θ`
//! - (23) `τ = M r² (θ̈ + α̈) + 2 M r ṙ ω`
//!
//! so the mass matrix is `M(x) = M [[r_l² + r², r², 0, 0], [r², r², 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]`,
//! with `det = M⁴ r_l² r²`: singular when `r_l = 0` (only `θ + α` is defined)
//! or `r = 0` (the wheel has no inertia, `α` is free).
//!
//! Angular momenta: `k_G = M r² ω` about the CoM, `k_P = k_G + M r_l² θ̇` about
//! the CoP, with `τ = k̇_G` and `τ_θ = k̇_P + M g r_l cos θ`. Ground reaction
//! force `f_r = M (r̈_G − g)`; as the leg is massless it also equals
//! `f_l e(θ) + (τ_θ − τ) / r_l e_perp(θ)`.
//!
//! **Balance torque**: set `τ_θ = 0`, `θ̇ = θ̈ = 0` in (22) and subtract (23):
//! `τ = −M g r_l cos θ_c`. The printed `τ = −M g r cos θ_c` has `r` (the wheel
//! radius) where the leg length `r_l` belongs. The bar then spins up with
//! `θ̈ + α̈ = α̈ = (τ − 2 M r ṙ α̇) / (M r²)`.

use nalgebra::Matrix4;

use super::{check_parameters, integrate, ForceLaw, Trajectory};
use crate::validate::check_finite;
use crate::RmpError;

/// Below this `|r_l|` or `|r|` (m) the mass matrix is treated as singular.
const SINGULAR_LENGTH: f64 = 1e-9;

/// The 2D reaction wheel pendulum (section 4.2): a massless telescopic leg from
/// the CoP to the CoM and a bar of two point masses `M/2` at `±r` about the
/// CoM, so that the rotational inertia about the CoM is `Ī = M r²`.
///
/// State arrays are `x = [theta, alpha, r_l, r]` (`alpha` relative to the
/// leg), `xd`, `xdd` their derivatives; forces are `[tau_theta, tau, f_l, f]`.
/// See the [module docs](crate::pendulum::reaction_wheel) for the derivation and the typos corrected in
/// the printed eq. 19 and balance torque.
///
/// # Example
/// ```
/// use rmp_core::pendulum::ReactionWheelPendulum;
/// let rwp = ReactionWheelPendulum::new(50.0, 9.81).unwrap();
/// // Hold the leg at 80 degrees with the reaction wheel alone (tau_theta = 0).
/// let (theta_c, r_l, r) = (80f64.to_radians(), 0.9, 0.2);
/// let tau = rwp.balance_torque(theta_c, r_l);
/// assert!((tau + 50.0 * 9.81 * 0.9 * theta_c.cos()).abs() < 1e-12);
/// let f_l = 50.0 * 9.81 * theta_c.sin(); // holds r_l (eq. 20)
/// let x = [theta_c, 0.0, r_l, r];
/// let xdd = rwp.forward_dynamics(&x, &[0.0; 4], &[0.0, tau, f_l, 0.0]).unwrap();
/// assert!(xdd[0].abs() < 1e-12 && xdd[2].abs() < 1e-12); // the leg stays put
/// assert!((xdd[1] - tau / (50.0 * r * r)).abs() < 1e-9); // the wheel spins up
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReactionWheelPendulum {
    /// Total mass `M` (kg), split equally between the two point masses.
    pub mass: f64,
    /// Gravitational acceleration `g` (m/s²), positive: gravity is `(0, -g)`.
    pub gravity: f64,
}

impl ReactionWheelPendulum {
    /// A pendulum of total mass `M = mass` under gravity `g = gravity`.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] unless `mass` is finite and `> 0` and
    /// `gravity` is finite.
    pub fn new(mass: f64, gravity: f64) -> Result<Self, RmpError> {
        check_parameters(mass, gravity)?;
        Ok(Self { mass, gravity })
    }

    /// CoM position `r_G = r_l (cos θ, sin θ)` relative to the CoP.
    pub fn com_position(&self, x: &[f64; 4]) -> [f64; 2] {
        let [theta, _, r_l, _] = *x;
        [r_l * theta.cos(), r_l * theta.sin()]
    }

    /// CoM velocity `ṙ_G = ṙ_l e(θ) + r_l θ̇ e_perp(θ)`.
    pub fn com_velocity(&self, x: &[f64; 4], xd: &[f64; 4]) -> [f64; 2] {
        let [theta, _, r_l, _] = *x;
        let [theta_d, _, r_l_d, _] = *xd;
        let (s, c) = theta.sin_cos();
        let v_perp = r_l * theta_d;
        [r_l_d * c - v_perp * s, r_l_d * s + v_perp * c]
    }

    /// CoM acceleration `r̈_G = (r̈_l − r_l θ̇²) e(θ) + (r_l θ̈ + 2 ṙ_l θ̇) e_perp(θ)`.
    pub fn com_acceleration(&self, x: &[f64; 4], xd: &[f64; 4], xdd: &[f64; 4]) -> [f64; 2] {
        let [theta, _, r_l, _] = *x;
        let [theta_d, _, r_l_d, _] = *xd;
        let [theta_dd, _, r_l_dd, _] = *xdd;
        let (s, c) = theta.sin_cos();
        let a_rad = r_l_dd - r_l * theta_d * theta_d;
        let a_perp = r_l * theta_dd + 2.0 * r_l_d * theta_d;
        [a_rad * c - a_perp * s, a_rad * s + a_perp * c]
    }

    /// Positions of the two point masses `p_± = r_G ± r e(θ + α)`, `[p_+, p_-]`.
    pub fn point_mass_positions(&self, x: &[f64; 4]) -> [[f64; 2]; 2] {
        let [g_x, g_y] = self.com_position(x);
        let [theta, alpha, _, r] = *x;
        let (s, c) = (theta + alpha).sin_cos();
        [[g_x + r * c, g_y + r * s], [g_x - r * c, g_y - r * s]]
    }

    /// Angular momentum about the CoM, `k_G = Ī (θ̇ + α̇) = M r² (θ̇ + α̇)`
    /// (counter-clockwise positive); `τ = k̇_G`.
    pub fn centroidal_angular_momentum(&self, x: &[f64; 4], xd: &[f64; 4]) -> f64 {
        let r = x[3];
        self.mass * r * r * (xd[0] + xd[1])
    }

    /// Angular momentum about the CoP, `k_P = k_G + M r_l² θ̇`;
    /// `τ_θ = k̇_P + M g r_l cos θ`.
    pub fn cop_angular_momentum(&self, x: &[f64; 4], xd: &[f64; 4]) -> f64 {
        let r_l = x[2];
        self.centroidal_angular_momentum(x, xd) + self.mass * r_l * r_l * xd[0]
    }

    /// Ground reaction force on the pendulum, `f_r = M (r̈_G − g)` with
    /// `g = (0, −g)`, for the accelerations `xdd`.
    pub fn ground_reaction_force(&self, x: &[f64; 4], xd: &[f64; 4], xdd: &[f64; 4]) -> [f64; 2] {
        let [a_x, a_y] = self.com_acceleration(x, xd, xdd);
        [self.mass * a_x, self.mass * (a_y + self.gravity)]
    }

    /// Mass matrix `M(x)` of eqs. 20-23 (rows/columns `theta, alpha, r_l, r`).
    pub fn mass_matrix(&self, x: &[f64; 4]) -> Matrix4<f64> {
        let m = self.mass;
        let (r_l, r) = (x[2], x[3]);
        let (i_leg, i_bar) = (m * r_l * r_l, m * r * r);
        #[rustfmt::skip]
        let mm = Matrix4::new(
            i_leg + i_bar, i_bar, 0.0, 0.0,
            i_bar,         i_bar, 0.0, 0.0,
            0.0,           0.0,   m,   0.0,
            0.0,           0.0,   0.0, m,
        );
        mm
    }

    /// Bias forces `b(x, ẋ)` (Coriolis, centrifugal and gravity) such that
    /// forces `= M(x) ẍ + b(x, ẋ)` (eqs. 20-23 with `ẍ = 0`).
    pub fn bias_forces(&self, x: &[f64; 4], xd: &[f64; 4]) -> [f64; 4] {
        let (m, g) = (self.mass, self.gravity);
        let [theta, _, r_l, r] = *x;
        let [theta_d, alpha_d, r_l_d, r_d] = *xd;
        let omega = theta_d + alpha_d;
        let (s, c) = theta.sin_cos();
        let wheel = 2.0 * m * r * r_d * omega;
        [
            2.0 * m * r_l * r_l_d * theta_d + wheel + m * g * r_l * c,
            wheel,
            -m * r_l * theta_d * theta_d + m * g * s,
            -m * r * omega * omega,
        ]
    }

    /// Inverse dynamics, eqs. 20-23: the forces `[tau_theta, tau, f_l, f]` that
    /// produce accelerations `xdd` at state `(x, xd)`; `M(x) ẍ + b(x, ẋ)`.
    /// Non-finite input gives non-finite output (no panic).
    pub fn inverse_dynamics(&self, x: &[f64; 4], xd: &[f64; 4], xdd: &[f64; 4]) -> [f64; 4] {
        let m = self.mass;
        let (r_l, r) = (x[2], x[3]);
        let [theta_dd, alpha_dd, r_l_dd, r_dd] = *xdd;
        let b = self.bias_forces(x, xd);
        let wheel = m * r * r * (theta_dd + alpha_dd);
        [
            m * r_l * r_l * theta_dd + wheel + b[0],
            wheel + b[1],
            m * r_l_dd + b[2],
            m * r_dd + b[3],
        ]
    }

    /// Forward dynamics: the accelerations `xdd` under `forces =
    /// [tau_theta, tau, f_l, f]`, solving eqs. 20-23 in closed form:
    /// `θ̈ = (τ_θ − τ − 2 M r_l ṙ_l θ̇ − M g r_l cos θ) / (M r_l²)`,
    /// `θ̈ + α̈ = (τ − 2 M r ṙ ω) / (M r²)`.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] if an input or a model parameter is not
    /// finite / physical, or if the mass matrix is singular
    /// (`|r_l|` or `|r|` below 1e-9 m).
    pub fn forward_dynamics(&self, x: &[f64; 4], xd: &[f64; 4], forces: &[f64; 4]) -> Result<[f64; 4], RmpError> {
        check_parameters(self.mass, self.gravity)?;
        check_finite("x", x)?;
        check_finite("xd", xd)?;
        check_finite("forces", forces)?;
        let (r_l, r) = (x[2], x[3]);
        if r_l.abs() < SINGULAR_LENGTH || r.abs() < SINGULAR_LENGTH {
            return Err(RmpError::InvalidInput(format!(
                "singular mass matrix: leg length r_l = {r_l} and radius r = {r} must be nonzero"
            )));
        }
        let m = self.mass;
        let b = self.bias_forces(x, xd);
        let [tau_theta, tau, f_l, f] = *forces;
        // (23): M r² (θ̈ + α̈) = τ − b_α;  (22) − (23): M r_l² θ̈ = τ_θ − τ − (b_θ − b_α).
        let spin_dd = (tau - b[1]) / (m * r * r);
        let theta_dd = (tau_theta - tau - (b[0] - b[1])) / (m * r_l * r_l);
        let xdd = [theta_dd, spin_dd - theta_dd, (f_l - b[2]) / m, (f - b[3]) / m];
        check_finite("xdd (overflow)", &xdd)?;
        Ok(xdd)
    }

    /// Kinetic energy, corrected eq. 19:
    /// `E_k = ½ M (ṙ_l² + ṙ²) + ½ M r_l² θ̇² + ½ M r² (θ̇ + α̇)²`.
    pub fn kinetic_energy(&self, x: &[f64; 4], xd: &[f64; 4]) -> f64 {
        let (r_l, r) = (x[2], x[3]);
        let [theta_d, alpha_d, r_l_d, r_d] = *xd;
        let omega = theta_d + alpha_d;
        0.5 * self.mass * (r_l_d * r_l_d + r_d * r_d + r_l * r_l * theta_d * theta_d + r * r * omega * omega)
    }

    /// Potential energy `E_p = M g r_l sin θ` (zero at the CoP height).
    pub fn potential_energy(&self, x: &[f64; 4]) -> f64 {
        self.mass * self.gravity * x[2] * x[0].sin()
    }

    /// Mechanical energy `E_k + E_p`.
    pub fn energy(&self, x: &[f64; 4], xd: &[f64; 4]) -> f64 {
        self.kinetic_energy(x, xd) + self.potential_energy(x)
    }

    /// Wheel torque `τ` that keeps the leg stationary at `θ = θ_c` with
    /// `τ_θ = 0` (so `θ̇ = θ̈ = 0`): `τ = −M g r_l cos θ_c`, `r_l = leg_length`
    /// (the printed `−M g r cos θ_c` has a typo). Pass the current leg length
    /// if it varies.
    pub fn balance_torque(&self, theta_c: f64, leg_length: f64) -> f64 {
        -self.mass * self.gravity * leg_length * theta_c.cos()
    }

    /// Simulates `duration` seconds with fixed-step RK4 from `(x0, xd0)`.
    ///
    /// `forces(t, x, xd)` returns `[tau_theta, tau, f_l, f]`; `None` means
    /// passive motion (all forces zero: the CoM then falls ballistically).
    /// The step is `h = duration / n <= dt` with `n = ceil(duration / dt)`, so
    /// the last sample is at `duration`.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for a non-finite state, `dt <= 0`,
    /// `duration < 0`, more than [`MAX_SIMULATION_STEPS`](super::MAX_SIMULATION_STEPS)
    /// steps, or when the motion reaches a singular configuration or
    /// non-finite forces / states (the message gives the time).
    pub fn simulate(
        &self,
        x0: &[f64; 4],
        xd0: &[f64; 4],
        duration: f64,
        dt: f64,
        forces: Option<&ForceLaw<'_, 4>>,
    ) -> Result<Trajectory, RmpError> {
        check_parameters(self.mass, self.gravity)?;
        integrate(
            x0,
            xd0,
            duration,
            dt,
            |t, x, xd| {
                let u = forces.map_or([0.0; 4], |f| f(t, x, xd));
                self.forward_dynamics(x, xd, &u)
            },
            |x, xd| self.energy(x, xd),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{close, d1, d2, Rng};
    use super::*;
    use nalgebra::Vector4;

    const M: f64 = 60.0;
    const G: f64 = 9.81;

    fn rwp() -> ReactionWheelPendulum {
        ReactionWheelPendulum::new(M, G).unwrap()
    }

    /// A random state with r_l in [0.5, 1.2] and r in [0.1, 0.4].
    fn random_state(rng: &mut Rng) -> ([f64; 4], [f64; 4], [f64; 4]) {
        let x = [
            rng.uniform(0.2, 2.9),
            rng.uniform(-3.0, 3.0),
            rng.uniform(0.5, 1.2),
            rng.uniform(0.1, 0.4),
        ];
        let xd = std::array::from_fn(|_| rng.uniform(-2.0, 2.0));
        let xdd = std::array::from_fn(|_| rng.uniform(-5.0, 5.0));
        (x, xd, xdd)
    }

    /// Point masses straight from the geometry of the problem statement (not
    /// from the implementation): CoM at r_l (cos θ, sin θ), masses at
    /// ± r (cos(θ+α), sin(θ+α)) from it.
    fn masses(q: &[f64; 4]) -> [[f64; 2]; 2] {
        let com = [q[2] * q[0].cos(), q[2] * q[0].sin()];
        let bar = [q[3] * (q[0] + q[1]).cos(), q[3] * (q[0] + q[1]).sin()];
        [[com[0] + bar[0], com[1] + bar[1]], [com[0] - bar[0], com[1] - bar[1]]]
    }

    /// q(t) = q0 + qd t + ½ qdd t²: a path through (q0, qd, qdd) at t = 0.
    fn path(q: &[f64; 4], qd: &[f64; 4], qdd: &[f64; 4], t: f64) -> [f64; 4] {
        std::array::from_fn(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t)
    }

    #[test]
    fn inverse_dynamics_matches_newton_on_the_point_masses() {
        // Newton: m a_k = F_k + m g_vec for each point mass; the generalized
        // force is Q_i = Σ_k (m a_k − m g_vec) · ∂p_k/∂q_i (virtual work).
        // Accelerations and Jacobians by central finite differences.
        let mut rng = Rng(1);
        let model = rwp();
        let mut worst = 0.0f64;
        for _ in 0..50 {
            let (q, qd, qdd) = random_state(&mut rng);
            let mut expected = [0.0; 4];
            for (i, e) in expected.iter_mut().enumerate() {
                for k in 0..2 {
                    for d in 0..2 {
                        let acc = d2(|t| masses(&path(&q, &qd, &qdd, t))[k][d], 1e-3);
                        let jac = d1(
                            |s| {
                                let mut qs = q;
                                qs[i] += s;
                                masses(&qs)[k][d]
                            },
                            1e-3,
                        );
                        let gvec = if d == 1 { -G } else { 0.0 };
                        *e += 0.5 * M * (acc - gvec) * jac;
                    }
                }
            }
            let got = model.inverse_dynamics(&q, &qd, &qdd);
            for i in 0..4 {
                worst = worst.max((got[i] - expected[i]).abs());
                assert!(
                    (got[i] - expected[i]).abs() < 1e-6,
                    "{i}: {} vs {}",
                    got[i],
                    expected[i]
                );
            }
        }
        eprintln!("Newton vs inverse dynamics (2D): worst abs error {worst:.1e}");
    }

    /// Lagrangian L(q, q̇) = Σ ½ m |ṗ_k|² − Σ m g y_k, the velocities by the
    /// chain rule on the geometry of `masses`.
    fn lagrangian(q: &[f64; 4], qd: &[f64; 4]) -> f64 {
        let (theta, phi) = (q[0], q[0] + q[1]);
        let omega = qd[0] + qd[1];
        let v_com = [
            qd[2] * theta.cos() - q[2] * qd[0] * theta.sin(),
            qd[2] * theta.sin() + q[2] * qd[0] * theta.cos(),
        ];
        let v_bar = [
            qd[3] * phi.cos() - q[3] * omega * phi.sin(),
            qd[3] * phi.sin() + q[3] * omega * phi.cos(),
        ];
        let mut l = 0.0;
        for (sign, p) in [1.0, -1.0].into_iter().zip(masses(q)) {
            let v = [v_com[0] + sign * v_bar[0], v_com[1] + sign * v_bar[1]];
            l += 0.5 * (M / 2.0) * (v[0] * v[0] + v[1] * v[1]) - (M / 2.0) * G * p[1];
        }
        l
    }

    /// The Euler-Lagrange forces d/dt ∂L/∂q̇ − ∂L/∂q of `lag` along the
    /// path through (q, qd, qdd), by central finite differences. L is quadratic
    /// in q̇, so the q̇-difference is exact for any step: a unit step keeps the
    /// rounding error small.
    fn euler_lagrange(
        lag: impl Fn(&[f64; 4], &[f64; 4]) -> f64,
        q: &[f64; 4],
        qd: &[f64; 4],
        qdd: &[f64; 4],
    ) -> [f64; 4] {
        let momentum = |t: f64, i: usize| {
            let qt = path(q, qd, qdd, t);
            let vt: [f64; 4] = std::array::from_fn(|j| qd[j] + qdd[j] * t);
            let (mut va, mut vb) = (vt, vt);
            va[i] += 1.0;
            vb[i] -= 1.0;
            (lag(&qt, &va) - lag(&qt, &vb)) / 2.0
        };
        std::array::from_fn(|i| {
            let dp_dt = d1(|t| momentum(t, i), 1e-3);
            let dl_dq = d1(
                |s| {
                    let mut qs = *q;
                    qs[i] += s;
                    lag(&qs, qd)
                },
                1e-3,
            );
            dp_dt - dl_dq
        })
    }

    #[test]
    fn inverse_dynamics_matches_lagrangian_finite_differences() {
        let mut rng = Rng(2);
        let model = rwp();
        let mut worst = 0.0f64;
        for _ in 0..50 {
            let (q, qd, qdd) = random_state(&mut rng);
            let expected = euler_lagrange(lagrangian, &q, &qd, &qdd);
            let got = model.inverse_dynamics(&q, &qd, &qdd);
            for i in 0..4 {
                worst = worst.max((got[i] - expected[i]).abs());
                assert!(
                    (got[i] - expected[i]).abs() < 1e-6,
                    "{i}: {} vs {}",
                    got[i],
                    expected[i]
                );
            }
        }
        eprintln!("Euler-Lagrange FD vs inverse dynamics (2D): worst abs error {worst:.1e}");
    }

    #[test]
    fn kinetic_energy_is_the_point_mass_sum_and_printed_eq19_is_not() {
        let mut rng = Rng(3);
        let model = rwp();
        for _ in 0..20 {
            let (q, qd, _) = random_state(&mut rng);
            let pot: f64 = masses(&q).iter().map(|p| (M / 2.0) * G * p[1]).sum();
            let t_cartesian = lagrangian(&q, &qd) + pot;
            assert!(close(model.kinetic_energy(&q, &qd), t_cartesian, 1e-12));
            assert!(close(model.potential_energy(&q), pot, 1e-12));
            // Printed eq. 19: ½M(ṙ_l² + ṙ²) + ½M r_l² θ̇² + ½M r² (θ̇² + α̇²).
            let printed = 0.5 * M * (qd[2] * qd[2] + qd[3] * qd[3])
                + 0.5 * M * q[2] * q[2] * qd[0] * qd[0]
                + 0.5 * M * q[3] * q[3] * (qd[0] * qd[0] + qd[1] * qd[1]);
            // ... misses exactly the cross term M r² θ̇ α̇.
            let cross = M * q[3] * q[3] * qd[0] * qd[1];
            assert!(close(t_cartesian - printed, cross, 1e-10));
            assert!(cross.abs() > 1e-3);
        }
        // The Lagrangian of the printed eq. 19 contradicts the printed eq. 23.
        let printed_lagrangian = |q: &[f64; 4], qd: &[f64; 4]| {
            0.5 * M * (qd[2] * qd[2] + qd[3] * qd[3])
                + 0.5 * M * q[2] * q[2] * qd[0] * qd[0]
                + 0.5 * M * q[3] * q[3] * (qd[0] * qd[0] + qd[1] * qd[1])
                - M * G * q[2] * q[0].sin()
        };
        let (q, qd, qdd) = random_state(&mut rng);
        let from_printed = euler_lagrange(printed_lagrangian, &q, &qd, &qdd);
        let tau_23 = M * q[3] * q[3] * (qdd[0] + qdd[1]) + 2.0 * M * q[3] * qd[3] * (qd[0] + qd[1]);
        assert!((from_printed[1] - tau_23).abs() > 1e-2 * tau_23.abs().max(1.0));
    }

    #[test]
    fn inverse_dynamics_matches_printed_eqs_20_to_23() {
        let mut rng = Rng(4);
        let model = rwp();
        for _ in 0..100 {
            let (x, xd, xdd) = random_state(&mut rng);
            let [theta, _, r_l, r] = x;
            let [theta_d, alpha_d, r_l_d, r_d] = xd;
            let [theta_dd, alpha_dd, r_l_dd, r_dd] = xdd;
            let f_l = M * r_l_dd - M * r_l * theta_d.powi(2) + M * G * theta.sin(); // (20)
            let f = M * r_dd - M * r * (theta_d + alpha_d).powi(2); // (21)
            let tau_theta = M * r_l.powi(2) * theta_dd // (22)
                + M * r.powi(2) * (theta_dd + alpha_dd)
                + 2.0 * M * r_l * r_l_d * theta_d
                + 2.0 * M * r * r_d * (theta_d + alpha_d)
                + M * G * r_l * theta.cos();
            let tau = M * r.powi(2) * (theta_dd + alpha_dd) + 2.0 * M * r * r_d * (theta_d + alpha_d); // (23)
            let got = model.inverse_dynamics(&x, &xd, &xdd);
            for (i, want) in [tau_theta, tau, f_l, f].into_iter().enumerate() {
                assert!(close(got[i], want, 1e-12), "{i}: {} vs {want}", got[i]);
            }
            // M(x) ẍ + b(x, ẋ) is the same thing.
            let mb = model.mass_matrix(&x) * Vector4::from(xdd) + Vector4::from(model.bias_forces(&x, &xd));
            for i in 0..4 {
                assert!(close(mb[i], got[i], 1e-12));
            }
        }
    }

    #[test]
    fn angular_momenta_and_ground_reaction_identities() {
        // τ = k̇_G, τ_θ = k̇_P + M g r_l cos θ (chapter, after eq. 23), and
        // f_r = M(r̈_G − g) equals the massless-leg force f_l e + (τ_θ−τ)/r_l e_perp.
        let mut rng = Rng(5);
        let model = rwp();
        for _ in 0..30 {
            let (q, qd, qdd) = random_state(&mut rng);
            let h = 1e-5;
            let vel = |t: f64| -> [f64; 4] { std::array::from_fn(|i| qd[i] + qdd[i] * t) };
            let k = |t: f64, f: &dyn Fn(&[f64; 4], &[f64; 4]) -> f64| f(&path(&q, &qd, &qdd, t), &vel(t));
            let kg = |a: &[f64; 4], b: &[f64; 4]| model.centroidal_angular_momentum(a, b);
            let kp = |a: &[f64; 4], b: &[f64; 4]| model.cop_angular_momentum(a, b);
            let kg_dot = (k(h, &kg) - k(-h, &kg)) / (2.0 * h);
            let kp_dot = (k(h, &kp) - k(-h, &kp)) / (2.0 * h);
            let [tau_theta, tau, f_l, _] = model.inverse_dynamics(&q, &qd, &qdd);
            assert!(close(tau, kg_dot, 1e-7));
            assert!(close(tau_theta, kp_dot + M * G * q[2] * q[0].cos(), 1e-7));
            // k_P is the moment of the point-mass momenta about the CoP.
            let hd = 1e-6;
            let (pa, pb) = (masses(&path(&q, &qd, &qdd, hd)), masses(&path(&q, &qd, &qdd, -hd)));
            let kp_cart: f64 = (0..2)
                .map(|j| {
                    let p = masses(&q)[j];
                    let v = [(pa[j][0] - pb[j][0]) / (2.0 * hd), (pa[j][1] - pb[j][1]) / (2.0 * hd)];
                    (M / 2.0) * (p[0] * v[1] - p[1] * v[0])
                })
                .sum();
            assert!(close(kp(&q, &qd), kp_cart, 1e-8));
            let fr = model.ground_reaction_force(&q, &qd, &qdd);
            let (s, c) = q[0].sin_cos();
            let f_perp = (tau_theta - tau) / q[2];
            assert!(close(fr[0], f_l * c - f_perp * s, 1e-10));
            assert!(close(fr[1], f_l * s + f_perp * c, 1e-10));
            // CoM is the mean of the point masses.
            let pm = masses(&q);
            let com = model.com_position(&q);
            assert!(close(com[0], 0.5 * (pm[0][0] + pm[1][0]), 1e-14));
            assert!(close(model.point_mass_positions(&q)[1][1], pm[1][1], 1e-14));
        }
    }

    #[test]
    fn forward_dynamics_inverts_inverse_dynamics() {
        let mut rng = Rng(6);
        let model = rwp();
        for _ in 0..200 {
            let (x, xd, xdd) = random_state(&mut rng);
            let forces = model.inverse_dynamics(&x, &xd, &xdd);
            let back = model.forward_dynamics(&x, &xd, &forces).unwrap();
            for i in 0..4 {
                assert!((back[i] - xdd[i]).abs() < 1e-10, "{i}: {} vs {}", back[i], xdd[i]);
            }
            // And against a generic LU solve of M(x) ẍ = forces − b.
            let rhs = Vector4::from(forces) - Vector4::from(model.bias_forces(&x, &xd));
            let lu = model.mass_matrix(&x).lu().solve(&rhs).unwrap();
            for i in 0..4 {
                assert!((lu[i] - xdd[i]).abs() < 1e-10);
            }
        }
    }

    /// Polar leg coordinates of a CoM at `p` with velocity `v`.
    fn leg_from_cartesian(p: [f64; 2], v: [f64; 2]) -> (f64, f64, f64, f64) {
        let r_l = p[0].hypot(p[1]);
        let theta = p[1].atan2(p[0]);
        let r_l_d = (p[0] * v[0] + p[1] * v[1]) / r_l;
        let theta_d = (p[0] * v[1] - p[1] * v[0]) / (r_l * r_l);
        (theta, r_l, theta_d, r_l_d)
    }

    #[test]
    fn passive_motion_conserves_energy_and_is_ballistic() {
        // With all forces zero the massless leg transmits nothing: the CoM is a
        // projectile and the two masses are free particles. Start the CoM at
        // (0.2, 1.0) m with velocity (1, 10) m/s: over 2 s it stays above
        // y = 1 m, so r_l never vanishes; the bar spins at 3 rad/s with
        // ṙ = 0.5 m/s, so r grows (free particles) and never vanishes.
        let model = rwp();
        let (p0, v0) = ([0.2, 1.0], [1.0, 10.0]);
        let (theta, r_l, theta_d, r_l_d) = leg_from_cartesian(p0, v0);
        let (alpha, r, spin, r_d) = (0.3 - theta, 0.25, 3.0, 0.5);
        let x0 = [theta, alpha, r_l, r];
        let xd0 = [theta_d, spin - theta_d, r_l_d, r_d];
        let tr = model.simulate(&x0, &xd0, 2.0, 1e-3, None).unwrap();
        assert_eq!(tr.len(), 2001);
        assert_eq!(*tr.t.last().unwrap(), 2.0);
        let e0 = tr.energy[0];
        let drift = tr.energy.iter().map(|e| ((e - e0) / e0).abs()).fold(0.0, f64::max);
        eprintln!("passive 2D: E0 = {e0:.3} J, max relative energy drift {drift:.2e}");
        assert!(drift < 1e-6, "drift {drift}");
        let (xf, xdf) = (tr.x.last().unwrap(), tr.xd.last().unwrap());
        // CoM: r_G(t) = p0 + v0 t + ½ (0, −g) t².
        let t = 2.0;
        let com = model.com_position(xf);
        let want = [p0[0] + v0[0] * t, p0[1] + v0[1] * t - 0.5 * G * t * t];
        assert!(
            (com[0] - want[0]).abs() < 1e-8 && (com[1] - want[1]).abs() < 1e-8,
            "{com:?} vs {want:?}"
        );
        // Relative to the CoM each mass moves on a straight line:
        // d(t) = d0 + w0 t, with d0 = r e(0.3), w0 = ṙ e(0.3) + r spin e_perp(0.3).
        let (s, c) = 0.3f64.sin_cos();
        let d_want = [
            r * c + (r_d * c - r * spin * s) * t,
            r * s + (r_d * s + r * spin * c) * t,
        ];
        let pm = masses(xf);
        let d = [pm[0][0] - com[0], pm[0][1] - com[1]];
        assert!(
            (d[0] - d_want[0]).abs() < 1e-8 && (d[1] - d_want[1]).abs() < 1e-8,
            "{d:?} vs {d_want:?}"
        );
        // k_G is conserved with τ = 0.
        let kg0 = model.centroidal_angular_momentum(&x0, &xd0);
        assert!(close(model.centroidal_angular_momentum(xf, xdf), kg0, 1e-9));
    }

    #[test]
    fn conservative_spring_field_conserves_total_energy() {
        // Forces −∂V_s/∂x of springs on every coordinate, V_s = Σ ½ k_i (x_i − x0_i)²:
        // E_k + E_p + V_s is conserved; the leg and bar swing, stretch and couple.
        let model = rwp();
        let k = [1500.0, 5.0, 4000.0, 600.0];
        let rest = [1.2, 0.0, 0.9, 0.25];
        let spring =
            |_: f64, x: &[f64; 4], _: &[f64; 4]| -> [f64; 4] { std::array::from_fn(|i| -k[i] * (x[i] - rest[i])) };
        let v_s = |x: &[f64; 4]| (0..4).map(|i| 0.5 * k[i] * (x[i] - rest[i]).powi(2)).sum::<f64>();
        let x0 = [1.0, 0.5, 0.95, 0.3];
        let xd0 = [0.8, -2.0, 0.3, -0.4];
        let tr = model.simulate(&x0, &xd0, 2.0, 1e-3, Some(&spring)).unwrap();
        let total: Vec<f64> = tr.x.iter().zip(&tr.energy).map(|(x, e)| e + v_s(x)).collect();
        let e0 = total[0];
        let drift = total.iter().map(|e| ((e - e0) / e0).abs()).fold(0.0, f64::max);
        let (r_l_min, r_min) =
            tr.x.iter()
                .fold((f64::MAX, f64::MAX), |(a, b), x| (a.min(x[2]), b.min(x[3])));
        let mech_range = tr.energy.iter().fold(0.0f64, |m, e| m.max((e - tr.energy[0]).abs()));
        eprintln!(
            "spring field 2D: E0 = {e0:.3} J, drift {drift:.2e}, min r_l {r_l_min:.3}, min r {r_min:.3}, \
             mechanical energy exchanged {mech_range:.2} J"
        );
        assert!(drift < 1e-6, "drift {drift}");
        assert!(r_l_min > 0.5 && r_min > 0.05);
        assert!(
            mech_range > 1.0,
            "the springs must do work for the test to mean something"
        );
    }

    #[test]
    fn balance_torque_holds_the_leg_while_the_wheel_spins_up() {
        let model = rwp();
        let (theta_c, r_l, r) = (70f64.to_radians(), 0.9, 0.3);
        // τ_θ = 0, τ from balance_torque, f_l and f hold r_l and r (eqs. 20, 21 with r̈_l = r̈ = 0).
        let ctrl = |tau_of: fn(&ReactionWheelPendulum, f64, &[f64; 4]) -> f64| {
            move |_: f64, x: &[f64; 4], xd: &[f64; 4]| -> [f64; 4] {
                let m = rwp();
                [
                    0.0,
                    tau_of(&m, theta_c, x),
                    M * G * x[0].sin() - M * x[2] * xd[0] * xd[0],
                    -M * x[3] * (xd[0] + xd[1]).powi(2),
                ]
            }
        };
        let corrected = ctrl(|m, th, x| m.balance_torque(th, x[2]));
        let x0 = [theta_c, 0.0, r_l, r];
        let tr = model.simulate(&x0, &[0.0; 4], 1.0, 1e-3, Some(&corrected)).unwrap();
        let dev = tr.x.iter().map(|x| (x[0] - theta_c).abs()).fold(0.0, f64::max);
        let (xf, xdf) = (tr.x.last().unwrap(), tr.xd.last().unwrap());
        // α̈ = τ / (M r²) = −g r_l cos θ_c / r², constant.
        let alpha_dd = -G * r_l * theta_c.cos() / (r * r);
        eprintln!(
            "balance: max |θ − θ_c| = {dev:.2e} rad over 1 s, α(1 s) = {:.4} rad",
            xf[1]
        );
        assert!(dev < 1e-9, "theta drifted by {dev}");
        assert!((xf[2] - r_l).abs() < 1e-9 && (xf[3] - r).abs() < 1e-9);
        assert!(close(xf[1], 0.5 * alpha_dd, 1e-9), "{} vs {}", xf[1], 0.5 * alpha_dd);
        assert!(close(xdf[1], alpha_dd, 1e-9));
        assert!(xf[1].abs() > 1.0, "the wheel must visibly spin up");
        // The printed τ = −M g r cos θ_c (r instead of r_l) does not hold it.
        let printed = ctrl(|m, th, x| -m.mass * m.gravity * x[3] * th.cos());
        let tr = model.simulate(&x0, &[0.0; 4], 1.0, 1e-3, Some(&printed)).unwrap();
        let dev_printed = (tr.x.last().unwrap()[0] - theta_c).abs();
        assert!(dev_printed > 0.1, "printed torque deviates only {dev_printed}");
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        for (m, g) in [
            (0.0, G),
            (-1.0, G),
            (f64::NAN, G),
            (f64::INFINITY, G),
            (M, f64::NAN),
            (M, f64::INFINITY),
        ] {
            assert!(
                matches!(ReactionWheelPendulum::new(m, g), Err(RmpError::InvalidInput(_))),
                "{m} {g}"
            );
        }
        assert!(ReactionWheelPendulum::new(M, 0.0).is_ok()); // zero gravity is fine
        let model = rwp();
        let (x, xd) = ([1.0, 0.0, 0.9, 0.2], [0.0; 4]);
        let nan = f64::NAN;
        let bad = |r: Result<[f64; 4], RmpError>| matches!(r, Err(RmpError::InvalidInput(_)));
        assert!(bad(model.forward_dynamics(&[nan, 0.0, 0.9, 0.2], &xd, &[0.0; 4])));
        assert!(bad(model.forward_dynamics(
            &x,
            &[0.0, f64::INFINITY, 0.0, 0.0],
            &[0.0; 4]
        )));
        assert!(bad(model.forward_dynamics(&x, &xd, &[0.0, 0.0, nan, 0.0])));
        assert!(bad(model.forward_dynamics(&[1.0, 0.0, 0.0, 0.2], &xd, &[0.0; 4]))); // r_l = 0
        assert!(bad(model.forward_dynamics(&[1.0, 0.0, 0.9, 0.0], &xd, &[0.0; 4]))); // r = 0
        assert!(bad(model.forward_dynamics(
            &[1.0, 0.0, 0.9, 1e-8],
            &xd,
            &[0.0, 1e300, 0.0, 0.0]
        ))); // overflow
             // A model with bad public fields is caught too.
        let broken = ReactionWheelPendulum { mass: -1.0, gravity: G };
        assert!(bad(broken.forward_dynamics(&x, &xd, &[0.0; 4])));
        assert!(broken.simulate(&x, &xd, 1.0, 1e-3, None).is_err());
        // Simulation arguments.
        for (d, dt) in [
            (1.0, 0.0),
            (1.0, -1e-3),
            (1.0, nan),
            (-1.0, 1e-3),
            (nan, 1e-3),
            (1e6, 1e-6),
        ] {
            assert!(
                matches!(model.simulate(&x, &xd, d, dt, None), Err(RmpError::InvalidInput(_))),
                "{d} {dt}"
            );
        }
        assert!(model.simulate(&[nan, 0.0, 0.9, 0.2], &xd, 1.0, 1e-3, None).is_err());
        // A force callback that returns NaN.
        let nan_forces = |_: f64, _: &[f64; 4], _: &[f64; 4]| [nan; 4];
        assert!(model.simulate(&x, &xd, 1.0, 1e-3, Some(&nan_forces)).is_err());
        // Starting at a singular configuration (r_l = 0): error, with the time.
        let err = model.simulate(&[1.0, 0.0, 0.0, 0.2], &xd, 2.0, 1e-3, None).unwrap_err();
        assert!(
            matches!(&err, RmpError::InvalidInput(m) if m.contains("at t =")),
            "{err}"
        );
        // Duration zero: just the initial state.
        let tr = model.simulate(&x, &xd, 0.0, 1e-3, None).unwrap();
        assert_eq!((tr.len(), tr.energy[0]), (1, model.energy(&x, &xd)));
        // Non-finite inputs to the infallible functions give NaN, not a panic.
        assert!(model.inverse_dynamics(&[nan; 4], &xd, &[0.0; 4])[0].is_nan());
    }
}
