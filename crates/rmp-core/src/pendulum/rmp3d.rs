//! The 3D Reaction Mass Pendulum as a mechanical model (chapter section 4.1,
//! Table 1, Fig. 5 left): its own Lagrangian dynamics.
//!
//! # Model
//! Coordinates (Table 1 order), and their generalized forces:
//!
//! | index | coordinate | force | meaning |
//! |---|---|---|---|
//! | 0, 1, 2 | `r_1, r_2, r_3` | `f_1, f_2, f_3` | half-distances of the three point-mass pairs |
//! | 3, 4, 5 | `α, β, γ` | `τ_1, τ_2, τ_3` | Z-Y-X Euler angles of the ellipsoid body, `R = R_z(α) R_y(β) R_x(γ)` |
//! | 6 | `r_l` | `f_l` | leg length, CoP to CoM |
//! | 7, 8 | `θ, φ` | `τ_θ, τ_φ` | leg elevation above the ground, azimuth from world `x` about `z` |
//! | 9, 10 | `x_CoP, y_CoP` | `R_x, R_y` | CoP on the ground (`z_CoP = 0`), horizontal ground reaction |
//!
//! World `z` is up, gravity is `(0, 0, −g)`. The leg is massless; the CoM is
//! `r_G = p + r_l u`, `p = (x_CoP, y_CoP, 0)`, `u = (cos θ cos φ, cos θ sin φ, sin θ)`.
//! Six point masses `m = M/6` sit at `r_G ± d_k`, `d_k = r_k a_k`, where
//! `a_k = R e_k` is the body's `k`-th principal axis. The body's centroidal
//! inertia is `Ī = (M/3) Σ_k r_k² (1 − a_k a_kᵀ)`, i.e. principal moments
//! `(M/3)(r_2² + r_3²)`, `(M/3)(r_1² + r_3²)`, `(M/3)(r_1² + r_2²)`.
//! The forces are generalized forces: `τ_j = E_jᵀ n` for a world torque `n` on
//! the body, `E = [z, R_z(α) y, R_z(α) R_y(β) x]` being the Euler-rate map
//! `ω = E (α̇, β̇, γ̇)`; `f_k` is the sum of the outward forces on pair `k`.
//!
//! # Derivation
//! The `±` terms cancel pairwise, so `E_k = ½ M |ṙ_G|² + ½ (M/3) Σ_k |ḋ_k|²`
//! and `E_p = M g r_l sin θ`. Writing `r̈_G = J_G ẍ + b_G` and
//! `d̈_k = J_k ẍ + b_k` (Jacobians `J = ∂/∂x`), Lagrange's equations for this
//! system of particles are d'Alembert's principle
//!
//! `forces = M J_Gᵀ (r̈_G + g e_z) + (M/3) Σ_k J_kᵀ d̈_k = M(x) ẍ + b(x, ẋ)`,
//!
//! with `M(x) = M J_Gᵀ J_G + (M/3) Σ J_kᵀ J_k`. Analytically:
//! `J_G = [.. u | r_l ∂u/∂θ | r_l ∂u/∂φ | e_x | e_y]` (columns 6-10),
//! `b_G = 2 ṙ_l u̇ + r_l (∂²u/∂θ² θ̇² + 2 ∂²u/∂θ∂φ θ̇ φ̇ + ∂²u/∂φ² φ̇²)`;
//! `J_k` has `a_k` in column `k` and `r_k E_j × a_k` in columns `3 + j`,
//! `b_k = 2 ṙ_k ω × a_k + r_k (Ė η̇ × a_k + ω × (ω × a_k))`, with
//! `Ė η̇ = α̇ β̇ e_z × E_2 + γ̇ (α̇ e_z + β̇ E_2) × E_3`.
//!
//! # Singularities and the CoP
//! The leg is massless, so the five leg and CoP coordinates move only three
//! masses' worth of CoM: `M(x)` has rank 9, never 11. The CoP is therefore a
//! kinematic input: [`Rmp3d::forward_dynamics`] takes the nine actuator forces
//! and the CoP's acceleration and returns all eleven accelerations; the ground
//! reaction `(R_x, R_y)` then follows from [`Rmp3d::inverse_dynamics`] (and
//! equals the horizontal part of [`Rmp3d::ground_reaction_force`]).
//! The remaining 9×9 block is singular when `r_l = 0`, when the leg is
//! vertical (`cos θ = 0`: `φ` is undefined, which includes the upright
//! posture), at the Euler gimbal lock `cos β = 0`, and when two of the radii
//! vanish (the body inertia loses rank). These are singularities of the
//! chart, not of the pendulum: [`Rmp3d::simulate`] integrates in coordinates
//! without them (Cartesian leg vector, quaternion) and converts back.

use nalgebra::{Cholesky, Matrix3, Rotation3, SMatrix, SVector, UnitQuaternion, Vector2, Vector3};

use super::{check_parameters, step_plan, ForceLaw, Trajectory};
use crate::validate::check_finite;
use crate::RmpError;
use std::f64::consts::{PI, TAU};

/// An 11×11 matrix (mass matrix of [`Rmp3d`]).
pub type Matrix11 = SMatrix<f64, 11, 11>;

/// A 3×11 Jacobian of a point with respect to the 11 coordinates.
type Jacobian = SMatrix<f64, 3, 11>;

/// Below this (m, or dimensionless for `cos β`) a configuration is singular.
const SINGULAR_TOL: f64 = 1e-9;

const R_L: usize = 6;
const THETA: usize = 7;
const PHI: usize = 8;
const X_COP: usize = 9;
const Y_COP: usize = 10;

/// `r̈_G = jc ẍ + bc` and `d̈_k = jd[k] ẍ + bd[k]` at one state.
struct Kinematics {
    jc: Jacobian,
    bc: Vector3<f64>,
    jd: [Jacobian; 3],
    bd: [Vector3<f64>; 3],
}

/// `R = R_z(α) R_y(β) R_x(γ)`.
fn rotation(alpha: f64, beta: f64, gamma: f64) -> Matrix3<f64> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (sg, cg) = gamma.sin_cos();
    #[rustfmt::skip]
    let r = Matrix3::new(
        ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg,
        sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg,
        -sb,     cb * sg,                cb * cg,
    );
    r
}

/// The 3D RMP (Table 1): a massless telescopic leg from the CoP on the ground
/// to the CoM, and an ellipsoid body made of three pairs of point masses
/// `M/6` at `±r_k` along its principal axes.
///
/// States are 11-arrays in Table 1 order `[r_1, r_2, r_3, α, β, γ, r_l, θ, φ,
/// x_CoP, y_CoP]`; forces `[f_1, f_2, f_3, τ_1, τ_2, τ_3, f_l, τ_θ, τ_φ, R_x, R_y]`.
/// See the [module docs](crate::pendulum::rmp3d) for the derivation, the
/// force conventions and the singular configurations.
///
/// # Example
/// ```
/// use rmp_core::pendulum::Rmp3d;
/// let rmp = Rmp3d::new(60.0, 9.81).unwrap();
/// // Leg at 60° elevation, body tilted; at rest.
/// let x = [0.2, 0.3, 0.5, 0.1, 0.2, 0.3, 0.9, 1.05, 0.4, 0.0, 0.0];
/// let xd = [0.0; 11];
/// // The forces that hold it still: gravity only, carried by the leg.
/// let f = rmp.inverse_dynamics(&x, &xd, &[0.0; 11]);
/// assert!((f[6] - 60.0 * 9.81 * 1.05f64.sin()).abs() < 1e-9); // f_l
/// assert!((f[7] - 60.0 * 9.81 * 0.9 * 1.05f64.cos()).abs() < 1e-9); // τ_θ
/// assert!(f[0..6].iter().chain(&f[8..]).all(|v| v.abs() < 1e-9));
/// // Forward dynamics with those forces and a fixed CoP: no motion.
/// let mut u = [0.0; 9];
/// u.copy_from_slice(&f[..9]);
/// let xdd = rmp.forward_dynamics(&x, &xd, &u, &[0.0, 0.0]).unwrap();
/// assert!(xdd.iter().all(|a| a.abs() < 1e-9));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rmp3d {
    /// Total mass `M` (kg), `M/6` per point mass.
    pub mass: f64,
    /// Gravitational acceleration `g` (m/s²), positive: gravity is `(0, 0, −g)`.
    pub gravity: f64,
}

impl Rmp3d {
    /// An RMP of total mass `M = mass` under gravity `g = gravity`.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] unless `mass` is finite and `> 0` and
    /// `gravity` is finite.
    pub fn new(mass: f64, gravity: f64) -> Result<Self, RmpError> {
        check_parameters(mass, gravity)?;
        Ok(Self { mass, gravity })
    }

    /// Orientation of the ellipsoid body, `R = R_z(α) R_y(β) R_x(γ)`: its
    /// columns are the principal axes `a_k` in world coordinates.
    pub fn body_rotation(&self, x: &[f64; 11]) -> Matrix3<f64> {
        rotation(x[3], x[4], x[5])
    }

    /// CoM position `r_G = p_CoP + r_l (cos θ cos φ, cos θ sin φ, sin θ)`.
    pub fn com_position(&self, x: &[f64; 11]) -> [f64; 3] {
        let (st, ct) = x[THETA].sin_cos();
        let (sp, cp) = x[PHI].sin_cos();
        let r_l = x[R_L];
        [x[X_COP] + r_l * ct * cp, x[Y_COP] + r_l * ct * sp, r_l * st]
    }

    /// CoM velocity `ṙ_G = J_G ẋ`.
    pub fn com_velocity(&self, x: &[f64; 11], xd: &[f64; 11]) -> [f64; 3] {
        let k = self.kinematics(x, &[0.0; 11]);
        (k.jc * SVector::from(*xd)).into()
    }

    /// CoM acceleration `r̈_G = J_G ẍ + b_G`.
    pub fn com_acceleration(&self, x: &[f64; 11], xd: &[f64; 11], xdd: &[f64; 11]) -> [f64; 3] {
        let k = self.kinematics(x, xd);
        (k.jc * SVector::from(*xdd) + k.bc).into()
    }

    /// The six point masses `r_G ± r_k a_k`, ordered `[+1, −1, +2, −2, +3, −3]`.
    pub fn point_mass_positions(&self, x: &[f64; 11]) -> [[f64; 3]; 6] {
        let c = Vector3::from(self.com_position(x));
        let rot = self.body_rotation(x);
        std::array::from_fn(|i| {
            let d = x[i / 2] * rot.column(i / 2);
            if i % 2 == 0 { c + d } else { c - d }.into()
        })
    }

    /// Centroidal rotational inertia `Ī = (M/3) Σ_k r_k² (1 − a_k a_kᵀ)`
    /// (world axes, about the CoM): the inertia whose equimomental ellipsoid
    /// (eq. 18) this body realizes.
    pub fn centroidal_inertia(&self, x: &[f64; 11]) -> Matrix3<f64> {
        let rot = self.body_rotation(x);
        let mut inertia = Matrix3::zeros();
        for (r_k, a) in x[..3].iter().zip(rot.column_iter()) {
            inertia += r_k * r_k * (Matrix3::identity() - a * a.transpose());
        }
        inertia * (self.mass / 3.0)
    }

    /// Angular momentum about the CoM, `k_G = (M/3) Σ_k d_k × ḋ_k` (world axes).
    pub fn centroidal_angular_momentum(&self, x: &[f64; 11], xd: &[f64; 11]) -> [f64; 3] {
        let k = self.kinematics(x, &[0.0; 11]);
        let rot = self.body_rotation(x);
        let qd = SVector::from(*xd);
        let mut h = Vector3::zeros();
        for (i, jd) in k.jd.iter().enumerate() {
            h += (x[i] * rot.column(i)).cross(&(jd * qd));
        }
        (h * (self.mass / 3.0)).into()
    }

    /// Angular momentum about the CoP, `k_P = k_G + (r_G − p_CoP) × M ṙ_G`.
    pub fn cop_angular_momentum(&self, x: &[f64; 11], xd: &[f64; 11]) -> [f64; 3] {
        let c = Vector3::from(self.com_position(x)) - Vector3::new(x[X_COP], x[Y_COP], 0.0);
        let v = Vector3::from(self.com_velocity(x, xd));
        (Vector3::from(self.centroidal_angular_momentum(x, xd)) + c.cross(&(self.mass * v))).into()
    }

    /// Ground reaction force on the RMP, `f_r = M (r̈_G − g)` with
    /// `g = (0, 0, −g)`, for the accelerations `xdd`.
    pub fn ground_reaction_force(&self, x: &[f64; 11], xd: &[f64; 11], xdd: &[f64; 11]) -> [f64; 3] {
        let [a_x, a_y, a_z] = self.com_acceleration(x, xd, xdd);
        let m = self.mass;
        [m * a_x, m * a_y, m * (a_z + self.gravity)]
    }

    /// Jacobians and velocity-product accelerations of `r_G` and of the `d_k`.
    fn kinematics(&self, x: &[f64; 11], xd: &[f64; 11]) -> Kinematics {
        let [r1, r2, r3, alpha, beta, gamma, r_l, theta, phi, _, _] = *x;
        let [r1_d, r2_d, r3_d, alpha_d, beta_d, gamma_d, r_l_d, theta_d, phi_d, _, _] = *xd;

        // Leg: r_G = p + r_l u(θ, φ).
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        let u = Vector3::new(ct * cp, ct * sp, st);
        let u_t = Vector3::new(-st * cp, -st * sp, ct); // ∂u/∂θ
        let u_p = Vector3::new(-ct * sp, ct * cp, 0.0); // ∂u/∂φ
        let u_tp = Vector3::new(st * sp, -st * cp, 0.0); // ∂²u/∂θ∂φ
        let u_pp = Vector3::new(-ct * cp, -ct * sp, 0.0); // ∂²u/∂φ²  (∂²u/∂θ² = −u)
        let mut jc = Jacobian::zeros();
        jc.set_column(R_L, &u);
        jc.set_column(THETA, &(r_l * u_t));
        jc.set_column(PHI, &(r_l * u_p));
        jc[(0, X_COP)] = 1.0;
        jc[(1, Y_COP)] = 1.0;
        let u_d = u_t * theta_d + u_p * phi_d;
        let bc = 2.0 * r_l_d * u_d
            + r_l * (-u * (theta_d * theta_d) + u_tp * (2.0 * theta_d * phi_d) + u_pp * (phi_d * phi_d));

        // Body: d_k = r_k a_k, ω = E η̇.
        let rot = rotation(alpha, beta, gamma);
        let (sa, ca) = alpha.sin_cos();
        let (sb, cb) = beta.sin_cos();
        let e = [
            Vector3::z(),
            Vector3::new(-sa, ca, 0.0),
            Vector3::new(ca * cb, sa * cb, -sb),
        ];
        let omega = e[0] * alpha_d + e[1] * beta_d + e[2] * gamma_d;
        let omega_zy = e[0] * alpha_d + e[1] * beta_d;
        let e_dot_eta = e[0].cross(&e[1]) * (alpha_d * beta_d) + omega_zy.cross(&e[2]) * gamma_d;
        let (r, r_d) = ([r1, r2, r3], [r1_d, r2_d, r3_d]);
        let mut jd = [Jacobian::zeros(); 3];
        let mut bd = [Vector3::zeros(); 3];
        for k in 0..3 {
            let a: Vector3<f64> = rot.column(k).into_owned();
            jd[k].set_column(k, &a);
            for (j, e_j) in e.iter().enumerate() {
                jd[k].set_column(3 + j, &(r[k] * e_j.cross(&a)));
            }
            let w_a = omega.cross(&a);
            bd[k] = 2.0 * r_d[k] * w_a + r[k] * (e_dot_eta.cross(&a) + omega.cross(&w_a));
        }
        Kinematics { jc, bc, jd, bd }
    }

    /// Mass matrix `M(x) = M J_Gᵀ J_G + (M/3) Σ_k J_kᵀ J_k` (rank 9: see the
    /// module docs).
    pub fn mass_matrix(&self, x: &[f64; 11]) -> Matrix11 {
        let k = self.kinematics(x, &[0.0; 11]);
        let mut mm = self.mass * k.jc.transpose() * k.jc;
        for jd in &k.jd {
            mm += (self.mass / 3.0) * jd.transpose() * jd;
        }
        mm
    }

    /// Generalized forces for accelerations `xdd` as an `SVector`.
    fn generalized_forces(&self, x: &[f64; 11], xd: &[f64; 11], xdd: &[f64; 11]) -> SVector<f64, 11> {
        let k = self.kinematics(x, xd);
        let qdd = SVector::from(*xdd);
        let gravity = Vector3::new(0.0, 0.0, self.gravity);
        let mut q = self.mass * k.jc.transpose() * (k.jc * qdd + k.bc + gravity);
        for (jd, bd) in k.jd.iter().zip(&k.bd) {
            q += (self.mass / 3.0) * jd.transpose() * (jd * qdd + bd);
        }
        q
    }

    /// Bias forces `b(x, ẋ)` (Coriolis, centrifugal, gravity): forces
    /// `= M(x) ẍ + b(x, ẋ)`.
    pub fn bias_forces(&self, x: &[f64; 11], xd: &[f64; 11]) -> [f64; 11] {
        self.generalized_forces(x, xd, &[0.0; 11]).into()
    }

    /// Inverse dynamics: the 11 generalized forces `[f_1, f_2, f_3, τ_1, τ_2,
    /// τ_3, f_l, τ_θ, τ_φ, R_x, R_y]` that produce `xdd` at `(x, xd)`.
    /// `R_x, R_y` are the horizontal ground reaction force. Non-finite input
    /// gives non-finite output (no panic).
    pub fn inverse_dynamics(&self, x: &[f64; 11], xd: &[f64; 11], xdd: &[f64; 11]) -> [f64; 11] {
        self.generalized_forces(x, xd, xdd).into()
    }

    /// Forward dynamics with the CoP as a kinematic input: the accelerations
    /// of all 11 coordinates under the actuator forces `forces = [f_1, f_2,
    /// f_3, τ_1, τ_2, τ_3, f_l, τ_θ, τ_φ]`, the CoP accelerating on the ground
    /// at `cop_acceleration = (ẍ_CoP, ÿ_CoP)` (returned as entries 9, 10).
    /// Solves the 9×9 block of `M(x) ẍ = forces − b` by Cholesky.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for non-finite input or parameters, or a
    /// singular configuration (`r_l = 0`, vertical leg `cos θ = 0`, gimbal
    /// lock `cos β = 0`, two radii zero; tolerance 1e-9).
    pub fn forward_dynamics(
        &self,
        x: &[f64; 11],
        xd: &[f64; 11],
        forces: &[f64; 9],
        cop_acceleration: &[f64; 2],
    ) -> Result<[f64; 11], RmpError> {
        check_parameters(self.mass, self.gravity)?;
        check_finite("x", x)?;
        check_finite("xd", xd)?;
        check_finite("forces", forces)?;
        check_finite("cop_acceleration", cop_acceleration)?;
        let singular = |why: &str| Err(RmpError::InvalidInput(format!("singular mass matrix: {why}")));
        let r_l = x[R_L];
        if r_l.abs() < SINGULAR_TOL {
            return singular(&format!("leg length r_l = {r_l}"));
        }
        if (r_l * x[THETA].cos()).abs() < SINGULAR_TOL {
            return singular(&format!("vertical leg (theta = {}), azimuth phi undefined", x[THETA]));
        }
        if x[4].cos().abs() < SINGULAR_TOL {
            return singular(&format!("Euler gimbal lock (beta = {})", x[4]));
        }
        if x[..3].iter().filter(|r| r.abs() < SINGULAR_TOL).count() >= 2 {
            return singular(&format!("two radii are zero (r = {:?})", &x[..3]));
        }
        let mm = self.mass_matrix(x);
        let bias = SVector::<f64, 11>::from(self.bias_forces(x, xd));
        let a = Vector2::from(*cop_acceleration);
        let rhs = SVector::<f64, 9>::from(*forces) - bias.fixed_rows::<9>(0) - mm.fixed_view::<9, 2>(0, X_COP) * a;
        let Some(chol) = Cholesky::new(mm.fixed_view::<9, 9>(0, 0).into_owned()) else {
            return singular("not positive definite");
        };
        let qdd9 = chol.solve(&rhs);
        let mut xdd = [0.0; 11];
        xdd[..9].copy_from_slice(qdd9.as_slice());
        xdd[X_COP] = a[0];
        xdd[Y_COP] = a[1];
        check_finite("xdd (overflow)", &xdd)?;
        Ok(xdd)
    }

    /// Kinetic energy `E_k = ½ M |ṙ_G|² + ½ (M/3) Σ_k |ḋ_k|² = ½ ẋᵀ M(x) ẋ`.
    pub fn kinetic_energy(&self, x: &[f64; 11], xd: &[f64; 11]) -> f64 {
        let k = self.kinematics(x, &[0.0; 11]);
        let qd = SVector::from(*xd);
        let mut e = self.mass * (k.jc * qd).norm_squared();
        for jd in &k.jd {
            e += self.mass / 3.0 * (jd * qd).norm_squared();
        }
        0.5 * e
    }

    /// Potential energy `E_p = M g r_l sin θ` (zero at ground level).
    pub fn potential_energy(&self, x: &[f64; 11]) -> f64 {
        self.mass * self.gravity * x[R_L] * x[THETA].sin()
    }

    /// Mechanical energy `E_k + E_p`.
    pub fn energy(&self, x: &[f64; 11], xd: &[f64; 11]) -> f64 {
        self.kinetic_energy(x, xd) + self.potential_energy(x)
    }

    /// Simulates `duration` seconds with fixed-step RK4 from `(x0, xd0)`
    /// (Table 1 coordinates), in a chart without singularities, so that it
    /// runs from and through the upright posture (`θ = π/2`) and the Euler
    /// gimbal lock.
    ///
    /// # The integration chart
    /// The state integrated is the CoP `p`, the leg vector `s = r_G − p =
    /// r_l u` in world Cartesian coordinates (`s = r_l (tilt, sin θ)` with
    /// the tilt chart of [`RmpState::tilt`](crate::algorithm::RmpState::tilt);
    /// no pole), the radii `r`, the body orientation as a unit quaternion and
    /// its body angular velocity `Ω`. The kinetic energy separates,
    /// `E_k = ½ M |ṗ + ṡ|² + ½ (M/3) |ṙ|² + ½ Ωᵀ diag(σ) Ω`, so the equations
    /// are Newton's for the CoM, `M s̈ = F − M g e_z` (CoP acceleration zero),
    /// the radial ones `(M/3)(r̈_k − r_k |Ω × e_k|²) = f_k`, and Euler's with
    /// a varying inertia, `σ ⊙ Ω̇ + σ̇ ⊙ Ω + Ω × (σ ⊙ Ω) = Rᵀ n`,
    /// `σ_1 = (M/3)(r_2² + r_3²)` and so on. They are Lagrange's equations of
    /// the module docs in other coordinates; the tests check both against
    /// each other away from the singularities.
    ///
    /// # Forces and the returned coordinates
    /// `forces(t, x, xd)` returns the nine Table 1 actuator forces `[f_1, f_2,
    /// f_3, τ_1, τ_2, τ_3, f_l, τ_θ, τ_φ]` at the Table 1 state; they are
    /// converted to the leg force `F = f_l u + (τ_θ / r_l) ∂u/∂θ + τ_φ /
    /// (r_l cos²θ) ∂u/∂φ` and the world torque `n = E^-T τ`. A nonzero `τ_φ`
    /// with a vertical leg, or nonzero Euler torques in gimbal lock, are
    /// undefined there (an error). `None` means all zero (passive: the CoM
    /// falls ballistically, the body tumbles torque-free). The CoP moves with
    /// zero acceleration.
    ///
    /// The trajectory is reported in Table 1 coordinates: `θ, φ` from `s`
    /// with `φ` held (and `φ̇ = 0`) while the leg is vertical (`|s_xy| <=
    /// 1e-12 r_l`), Euler angles unwrapped to stay continuous; a rate that is
    /// undefined at a sample (`φ̇` of a vertical leg moving sideways, Euler
    /// rates in gimbal lock) is NaN there. The energy is computed in the
    /// chart. Steps as in
    /// [`ReactionWheelPendulum::simulate`](super::ReactionWheelPendulum::simulate).
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for a non-finite state, `dt <= 0`,
    /// `duration < 0`, too many steps, a force undefined at the state (see
    /// above), or a non-finite state reached during the motion (the message
    /// gives the time).
    ///
    /// # Example
    /// ```
    /// use rmp_core::pendulum::Rmp3d;
    /// let rmp = Rmp3d::new(60.0, 9.81).unwrap();
    /// // Upright (θ = π/2), the body spinning and the leg tipping.
    /// let x = [0.2, 0.3, 0.5, 0.0, 0.0, 0.0, 0.9, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0];
    /// let xd = [0.0, 0.0, 0.0, 1.0, 0.5, -0.3, 0.0, 0.2, 0.0, 0.0, 0.0];
    /// let traj = rmp.simulate(&x, &xd, 1.0, 1e-3, None).unwrap();
    /// let e0 = traj.energy[0];
    /// assert!(traj.energy.iter().all(|e| (e - e0).abs() < 1e-6 * e0.abs()));
    /// ```
    pub fn simulate(
        &self,
        x0: &[f64; 11],
        xd0: &[f64; 11],
        duration: f64,
        dt: f64,
        forces: Option<&ForceLaw<'_, 11, 9>>,
    ) -> Result<Trajectory<11>, RmpError> {
        check_parameters(self.mass, self.gravity)?;
        check_finite("x0", x0)?;
        check_finite("xd0", xd0)?;
        let (steps, h) = step_plan(duration, dt)?;
        let mut y = ChartState::from_table1(x0, xd0);
        let mut traj = Trajectory {
            t: Vec::with_capacity(steps + 1),
            x: Vec::with_capacity(steps + 1),
            xd: Vec::with_capacity(steps + 1),
            energy: Vec::with_capacity(steps + 1),
        };
        let (mut x, mut xd) = (*x0, *xd0);
        traj.t.push(0.0);
        traj.x.push(x);
        traj.xd.push(xd);
        traj.energy.push(self.chart_energy(&y));
        for i in 0..steps {
            let t = i as f64 * h;
            let at = |e: RmpError| match e {
                RmpError::InvalidInput(m) => RmpError::InvalidInput(format!("at t = {t:.6} s: {m}")),
                other => other,
            };
            // Table 1 state at each stage, continuous with the last sample.
            let deriv = |tt: f64, state: &ChartState| -> Result<ChartState, RmpError> {
                let (u, angles) = match forces {
                    None => ([0.0; 9], [0.0; 3]),
                    Some(f) => {
                        let (xs, xds) = state.table1(&x);
                        (f(tt, &xs, &xds), [xs[THETA], xs[PHI], xs[4]])
                    }
                };
                check_finite("forces", &u)?;
                self.chart_derivative(state, &u, &angles)
            };
            let k1 = deriv(t, &y).map_err(at)?;
            let k2 = deriv(t + 0.5 * h, &y.plus(0.5 * h, &k1)).map_err(at)?;
            let k3 = deriv(t + 0.5 * h, &y.plus(0.5 * h, &k2)).map_err(at)?;
            let k4 = deriv(t + h, &y.plus(h, &k3)).map_err(at)?;
            let mut next = y.0;
            for (k, n) in next.iter_mut().enumerate() {
                *n += h / 6.0 * (k1.0[k] + 2.0 * k2.0[k] + 2.0 * k3.0[k] + k4.0[k]);
            }
            y = ChartState(next);
            y.normalize();
            check_finite("state", &y.0).map_err(at)?;
            (x, xd) = y.table1(&x);
            traj.t.push(if i + 1 == steps { duration } else { (i + 1) as f64 * h });
            traj.x.push(x);
            traj.xd.push(xd);
            traj.energy.push(self.chart_energy(&y));
        }
        Ok(traj)
    }

    /// `E_k + E_p` in the integration chart (see [`Rmp3d::simulate`]).
    fn chart_energy(&self, y: &ChartState) -> f64 {
        let m = self.mass;
        let (pd, sd, r, rd, w) = (
            y.cop_velocity(),
            y.leg_velocity(),
            y.radii(),
            y.radii_velocity(),
            y.body_rate(),
        );
        let sigma = principal_moments(m, &r);
        let com_velocity = sd + Vector3::new(pd.x, pd.y, 0.0);
        0.5 * m * com_velocity.norm_squared()
            + 0.5 * (m / 3.0) * rd.norm_squared()
            + 0.5 * w.dot(&sigma.component_mul(&w))
            + m * self.gravity * y.leg().z
    }

    /// The time derivative of the chart state under the Table 1 actuator
    /// forces `u` (converted as in [`Rmp3d::simulate`]) given at the Table 1
    /// angles `[θ, φ, β]` (their branch fixes the signs of `∂u/∂θ`, `∂u/∂φ`).
    fn chart_derivative(&self, y: &ChartState, u: &[f64; 9], angles: &[f64; 3]) -> Result<ChartState, RmpError> {
        let m = self.mass;
        let (s, sd, r, rd, w) = (y.leg(), y.leg_velocity(), y.radii(), y.radii_velocity(), y.body_rate());
        let quat = y.quaternion();
        let rot = quat.to_rotation_matrix().into_inner();
        // Leg force from (f_l, τ_θ, τ_φ).
        let r_l = s.norm();
        let mut force = Vector3::zeros();
        if u[6] != 0.0 || u[7] != 0.0 || u[8] != 0.0 {
            if r_l < SINGULAR_TOL {
                return Err(RmpError::InvalidInput(format!(
                    "leg forces with a zero leg length r_l = {r_l}"
                )));
            }
            let (st, ct) = angles[0].sin_cos();
            let (sp, cp) = angles[1].sin_cos();
            let unit = s / r_l; // = (cos θ cos φ, cos θ sin φ, sin θ)
            let u_theta = Vector3::new(-st * cp, -st * sp, ct);
            force += unit * u[6] + u_theta * (u[7] / r_l);
            if u[8] != 0.0 {
                if ct.abs() < SINGULAR_TOL {
                    return Err(RmpError::InvalidInput(format!(
                        "tau_phi = {} with a vertical leg: the azimuth torque is undefined there",
                        u[8]
                    )));
                }
                // ∂u/∂φ / |∂u/∂φ|^2 = (-sin φ, cos φ, 0) / cos θ.
                force += Vector3::new(-sp, cp, 0.0) * (u[8] / (r_l * ct));
            }
        }
        // World torque from the Euler generalized torques, tau = E^T n.
        let mut torque = Vector3::zeros();
        if u[3] != 0.0 || u[4] != 0.0 || u[5] != 0.0 {
            // E depends on alpha only through R_z(alpha): take it from R.
            let pitch = angles[2];
            let (_, _, yaw) = Rotation3::from_matrix_unchecked(rot).euler_angles();
            let yaw = if (pitch - (-rot[(2, 0)]).asin()).abs() < 1e-6 {
                yaw
            } else {
                yaw + PI
            };
            let (sa, ca) = yaw.sin_cos();
            let (sb, cb) = pitch.sin_cos();
            let e = Matrix3::from_columns(&[
                Vector3::z(),
                Vector3::new(-sa, ca, 0.0),
                Vector3::new(ca * cb, sa * cb, -sb),
            ]);
            let Some(inv) = e.transpose().try_inverse().filter(|_| cb.abs() >= SINGULAR_TOL) else {
                return Err(RmpError::InvalidInput(format!(
                    "Euler torques in gimbal lock (beta = {pitch})"
                )));
            };
            torque = inv * Vector3::new(u[3], u[4], u[5]);
        }
        let sigma = principal_moments(m, &r);
        let sigma_rate = Vector3::new(
            r.y * rd.y + r.z * rd.z,
            r.x * rd.x + r.z * rd.z,
            r.x * rd.x + r.y * rd.y,
        ) * (2.0 * m / 3.0);
        if sigma.min() < SINGULAR_TOL * m {
            return Err(RmpError::InvalidInput(format!(
                "two radii are zero (r = {:?})",
                r.as_slice()
            )));
        }
        let n_body = rot.transpose() * torque;
        let w_dot = (n_body - sigma_rate.component_mul(&w) - w.cross(&sigma.component_mul(&w))).component_div(&sigma);
        // |Ω × e_k|² = Ω_i² + Ω_j².
        let spin2 = Vector3::new(w.y * w.y + w.z * w.z, w.x * w.x + w.z * w.z, w.x * w.x + w.y * w.y);
        let r_dd = r.component_mul(&spin2) + Vector3::new(u[0], u[1], u[2]) * (3.0 / m);
        let s_dd = force / m - Vector3::new(0.0, 0.0, self.gravity);
        // q̇ = ½ q ⊗ (0, Ω).
        let q_dot = quat.into_inner() * nalgebra::Quaternion::from_imag(w) * 0.5;
        let mut d = [0.0; CHART_DIM];
        // positions' rates
        d[CHART_COP..CHART_COP + 2].copy_from_slice(y.cop_velocity().as_slice());
        d[CHART_LEG..CHART_LEG + 3].copy_from_slice(sd.as_slice());
        d[CHART_RADII..CHART_RADII + 3].copy_from_slice(rd.as_slice());
        d[CHART_QUAT..CHART_QUAT + 4].copy_from_slice(q_dot.coords.as_slice());
        // velocities' rates (the CoP does not accelerate)
        d[CHART_LEG_RATE..CHART_LEG_RATE + 3].copy_from_slice(s_dd.as_slice());
        d[CHART_RADII_RATE..CHART_RADII_RATE + 3].copy_from_slice(r_dd.as_slice());
        d[CHART_BODY_RATE..CHART_BODY_RATE + 3].copy_from_slice(w_dot.as_slice());
        Ok(ChartState(d))
    }
}

/// `σ = (M/3)(r_2² + r_3², r_1² + r_3², r_1² + r_2²)`.
fn principal_moments(mass: f64, r: &Vector3<f64>) -> Vector3<f64> {
    let r2 = r.component_mul(r);
    Vector3::new(r2.y + r2.z, r2.x + r2.z, r2.x + r2.y) * (mass / 3.0)
}

const CHART_COP: usize = 0;
const CHART_LEG: usize = 2;
const CHART_RADII: usize = 5;
const CHART_QUAT: usize = 8;
const CHART_COP_RATE: usize = 12;
const CHART_LEG_RATE: usize = 14;
const CHART_RADII_RATE: usize = 17;
const CHART_BODY_RATE: usize = 20;
const CHART_DIM: usize = 23;

/// The singularity-free state of [`Rmp3d::simulate`]: `[p (2), s (3), r (3),
/// quaternion (x, y, z, w), ṗ (2), ṡ (3), ṙ (3), Ω (3)]`.
#[derive(Debug, Clone, Copy)]
struct ChartState([f64; CHART_DIM]);

impl ChartState {
    fn v3(&self, at: usize) -> Vector3<f64> {
        Vector3::new(self.0[at], self.0[at + 1], self.0[at + 2])
    }
    fn leg(&self) -> Vector3<f64> {
        self.v3(CHART_LEG)
    }
    fn radii(&self) -> Vector3<f64> {
        self.v3(CHART_RADII)
    }
    fn cop_velocity(&self) -> Vector2<f64> {
        Vector2::new(self.0[CHART_COP_RATE], self.0[CHART_COP_RATE + 1])
    }
    fn leg_velocity(&self) -> Vector3<f64> {
        self.v3(CHART_LEG_RATE)
    }
    fn radii_velocity(&self) -> Vector3<f64> {
        self.v3(CHART_RADII_RATE)
    }
    fn body_rate(&self) -> Vector3<f64> {
        self.v3(CHART_BODY_RATE)
    }
    fn quaternion(&self) -> UnitQuaternion<f64> {
        let c = &self.0[CHART_QUAT..CHART_QUAT + 4];
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(c[3], c[0], c[1], c[2]))
    }
    fn normalize(&mut self) {
        let q = self.quaternion();
        self.0[CHART_QUAT..CHART_QUAT + 4].copy_from_slice(q.coords.as_slice());
    }
    fn plus(&self, h: f64, d: &ChartState) -> ChartState {
        ChartState(std::array::from_fn(|i| self.0[i] + h * d.0[i]))
    }

    /// From Table 1 coordinates and rates (regular everywhere: the map from
    /// `(r_l, θ, φ)` to `s` has no singularity in this direction).
    fn from_table1(x: &[f64; 11], xd: &[f64; 11]) -> Self {
        let (st, ct) = x[THETA].sin_cos();
        let (sp, cp) = x[PHI].sin_cos();
        let r_l = x[R_L];
        let u = Vector3::new(ct * cp, ct * sp, st);
        let u_t = Vector3::new(-st * cp, -st * sp, ct);
        let u_p = Vector3::new(-ct * sp, ct * cp, 0.0);
        let s = u * r_l;
        let sd = u * xd[R_L] + (u_t * xd[THETA] + u_p * xd[PHI]) * r_l;
        let rot = rotation(x[3], x[4], x[5]);
        let (sa, ca) = x[3].sin_cos();
        let (sb, cb) = x[4].sin_cos();
        let omega =
            Vector3::z() * xd[3] + Vector3::new(-sa, ca, 0.0) * xd[4] + Vector3::new(ca * cb, sa * cb, -sb) * xd[5];
        let quat = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
        let body = rot.transpose() * omega;
        let mut y = [0.0; CHART_DIM];
        y[CHART_COP] = x[X_COP];
        y[CHART_COP + 1] = x[Y_COP];
        y[CHART_LEG..CHART_LEG + 3].copy_from_slice(s.as_slice());
        y[CHART_RADII..CHART_RADII + 3].copy_from_slice(&x[..3]);
        y[CHART_QUAT..CHART_QUAT + 4].copy_from_slice(quat.coords.as_slice());
        y[CHART_COP_RATE] = xd[X_COP];
        y[CHART_COP_RATE + 1] = xd[Y_COP];
        y[CHART_LEG_RATE..CHART_LEG_RATE + 3].copy_from_slice(sd.as_slice());
        y[CHART_RADII_RATE..CHART_RADII_RATE + 3].copy_from_slice(&xd[..3]);
        y[CHART_BODY_RATE..CHART_BODY_RATE + 3].copy_from_slice(body.as_slice());
        ChartState(y)
    }

    /// To Table 1 coordinates and rates, angles continuous with `previous`.
    fn table1(&self, previous: &[f64; 11]) -> ([f64; 11], [f64; 11]) {
        let mut x = [0.0; 11];
        let mut xd = [0.0; 11];
        let (s, sd) = (self.leg(), self.leg_velocity());
        let r_l = s.norm();
        let horizontal = s.x.hypot(s.y);
        let vertical = horizontal <= 1e-12 * r_l;
        let phi = if vertical {
            previous[PHI]
        } else {
            unwrap_near(s.y.atan2(s.x), previous[PHI])
        };
        // θ in the branch closest to the previous one: θ or π − θ (with φ + π).
        let mut theta = s.z.atan2(horizontal);
        let mut phi = phi;
        if !vertical {
            let alt = (PI - theta, unwrap_near(phi + PI, previous[PHI]));
            let d0 = (theta - previous[THETA]).powi(2) + (phi - previous[PHI]).powi(2);
            let d1 = (alt.0 - previous[THETA]).powi(2) + (alt.1 - previous[PHI]).powi(2);
            if d1 < d0 {
                (theta, phi) = alt;
            }
        } else {
            theta = unwrap_near(s.z.signum() * PI / 2.0, previous[THETA]);
        }
        let (st, ct) = theta.sin_cos();
        let (sp, cp) = phi.sin_cos();
        let u = Vector3::new(ct * cp, ct * sp, st);
        let u_t = Vector3::new(-st * cp, -st * sp, ct);
        let u_p = Vector3::new(-ct * sp, ct * cp, 0.0);
        x[R_L] = r_l;
        x[THETA] = theta;
        x[PHI] = phi;
        xd[R_L] = u.dot(&sd);
        xd[THETA] = if r_l > 0.0 { u_t.dot(&sd) / r_l } else { f64::NAN };
        let sideways = u_p.dot(&sd);
        xd[PHI] = if vertical {
            // Held azimuth: defined only if the leg does not move sideways.
            if Vector2::new(-sp, cp).dot(&sd.xy()) == 0.0 {
                0.0
            } else {
                f64::NAN
            }
        } else {
            sideways / (r_l * ct * ct)
        };
        x[X_COP] = self.0[CHART_COP];
        x[Y_COP] = self.0[CHART_COP + 1];
        xd[X_COP] = self.0[CHART_COP_RATE];
        xd[Y_COP] = self.0[CHART_COP_RATE + 1];
        x[..3].copy_from_slice(self.radii().as_slice());
        xd[..3].copy_from_slice(self.radii_velocity().as_slice());
        // Euler angles (Z-Y-X), the branch and unwrapping closest to the previous ones.
        let rot = self.quaternion().to_rotation_matrix();
        let (roll, pitch, yaw) = rot.euler_angles();
        let candidates = [[yaw, pitch, roll], [yaw + PI, PI - pitch, roll + PI]];
        let mut best = (f64::INFINITY, candidates[0]);
        for c in candidates {
            let u3: [f64; 3] = std::array::from_fn(|i| unwrap_near(c[i], previous[3 + i]));
            let d: f64 = (0..3).map(|i| (u3[i] - previous[3 + i]).powi(2)).sum();
            if d < best.0 {
                best = (d, u3);
            }
        }
        let [alpha, beta, gamma] = best.1;
        x[3] = alpha;
        x[4] = beta;
        x[5] = gamma;
        let omega = rot * self.body_rate();
        let (sa, ca) = alpha.sin_cos();
        let (sb, cb) = beta.sin_cos();
        let e = Matrix3::from_columns(&[
            Vector3::z(),
            Vector3::new(-sa, ca, 0.0),
            Vector3::new(ca * cb, sa * cb, -sb),
        ]);
        let rates = if cb.abs() >= SINGULAR_TOL {
            e.try_inverse().map(|inv| inv * omega)
        } else {
            None
        };
        let rates = rates.unwrap_or_else(|| Vector3::repeat(f64::NAN));
        xd[3..6].copy_from_slice(rates.as_slice());
        (x, xd)
    }
}

/// `x + 2 π k` nearest to `target`.
fn unwrap_near(x: f64, target: f64) -> f64 {
    x + TAU * ((target - x) / TAU).round()
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{close, d1, d2, Rng};
    use super::*;
    use crate::pendulum::ReactionWheelPendulum;
    use nalgebra::Rotation3;

    const M: f64 = 60.0;
    const G: f64 = 9.81;

    fn rmp() -> Rmp3d {
        Rmp3d::new(M, G).unwrap()
    }

    /// A random regular state: radii in [0.1, 0.5], |β| < 1.2, θ in [0.2, 1.3].
    fn random_state(rng: &mut Rng) -> ([f64; 11], [f64; 11], [f64; 11]) {
        let lo_hi = [
            (0.1, 0.5),
            (0.1, 0.5),
            (0.1, 0.5),
            (-3.0, 3.0),
            (-1.2, 1.2),
            (-3.0, 3.0),
            (0.6, 1.2),
            (0.2, 1.3),
            (-3.0, 3.0),
            (-0.3, 0.3),
            (-0.3, 0.3),
        ];
        let x = std::array::from_fn(|i| rng.uniform(lo_hi[i].0, lo_hi[i].1));
        let xd = std::array::from_fn(|_| rng.uniform(-2.0, 2.0));
        let xdd = std::array::from_fn(|_| rng.uniform(-5.0, 5.0));
        (x, xd, xdd)
    }

    /// The six point masses from the problem statement, with nalgebra's own
    /// Euler angles (`from_euler_angles(roll, pitch, yaw) = R_z(yaw) R_y(pitch)
    /// R_x(roll)`), independent of the implementation.
    fn masses(q: &[f64; 11]) -> [Vector3<f64>; 6] {
        let rot = Rotation3::from_euler_angles(q[5], q[4], q[3]);
        let (th, ph) = (q[7], q[8]);
        let com =
            Vector3::new(q[9], q[10], 0.0) + q[6] * Vector3::new(th.cos() * ph.cos(), th.cos() * ph.sin(), th.sin());
        let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
        std::array::from_fn(|i| {
            let d = q[i / 2] * (rot * axes[i / 2]);
            if i % 2 == 0 {
                com + d
            } else {
                com - d
            }
        })
    }

    fn path(q: &[f64; 11], qd: &[f64; 11], qdd: &[f64; 11], t: f64) -> [f64; 11] {
        std::array::from_fn(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t)
    }

    #[test]
    fn rotation_and_point_masses_match_nalgebra() {
        let mut rng = Rng(11);
        let model = rmp();
        for _ in 0..20 {
            let (q, _, _) = random_state(&mut rng);
            let want = Rotation3::from_euler_angles(q[5], q[4], q[3]);
            assert!((model.body_rotation(&q) - want.matrix()).abs().max() < 1e-14);
            let pm = model.point_mass_positions(&q);
            for (p, w) in pm.iter().zip(masses(&q)) {
                assert!((Vector3::from(*p) - w).abs().max() < 1e-14);
            }
            // Ī = Σ m (|p − r_G|² 1 − (p − r_G)(p − r_G)ᵀ).
            let c = Vector3::from(model.com_position(&q));
            let mut inertia = Matrix3::zeros();
            for p in masses(&q) {
                let d = p - c;
                inertia += (M / 6.0) * (d.norm_squared() * Matrix3::identity() - d * d.transpose());
            }
            assert!((model.centroidal_inertia(&q) - inertia).abs().max() < 1e-12);
        }
    }

    #[test]
    fn inverse_dynamics_matches_newton_on_the_six_point_masses() {
        // Q_i = Σ_k m (p̈_k + g e_z) · ∂p_k/∂q_i, by finite differences on the
        // independent geometry of `masses`.
        let mut rng = Rng(12);
        let model = rmp();
        let mut worst = 0.0f64;
        for _ in 0..20 {
            let (q, qd, qdd) = random_state(&mut rng);
            let acc: [Vector3<f64>; 6] =
                std::array::from_fn(|k| Vector3::from_fn(|d, _| d2(|t| masses(&path(&q, &qd, &qdd, t))[k][d], 1e-3)));
            let got = model.inverse_dynamics(&q, &qd, &qdd);
            for i in 0..11 {
                let mut want = 0.0;
                for (k, a) in acc.iter().enumerate() {
                    let jac = Vector3::from_fn(|d, _| {
                        d1(
                            |s| {
                                let mut qs = q;
                                qs[i] += s;
                                masses(&qs)[k][d]
                            },
                            1e-3,
                        )
                    });
                    want += (M / 6.0) * (a + Vector3::new(0.0, 0.0, G)).dot(&jac);
                }
                worst = worst.max((got[i] - want).abs());
                assert!((got[i] - want).abs() < 1e-6, "{i}: {} vs {want}", got[i]);
            }
        }
        eprintln!("Newton vs inverse dynamics (3D): worst abs error {worst:.1e}");
    }

    #[test]
    fn energy_and_momenta_match_the_point_masses() {
        let mut rng = Rng(13);
        let model = rmp();
        for _ in 0..20 {
            let (q, qd, qdd) = random_state(&mut rng);
            let vel: [Vector3<f64>; 6] =
                std::array::from_fn(|k| Vector3::from_fn(|d, _| d1(|t| masses(&path(&q, &qd, &qdd, t))[k][d], 1e-3)));
            let pos = masses(&q);
            let m = M / 6.0;
            let ek: f64 = vel.iter().map(|v| 0.5 * m * v.norm_squared()).sum();
            let ep: f64 = pos.iter().map(|p| m * G * p.z).sum();
            assert!(close(model.kinetic_energy(&q, &qd), ek, 1e-9));
            assert!(close(model.potential_energy(&q), ep, 1e-12));
            let mm = model.mass_matrix(&q);
            let v = SVector::from(qd);
            assert!(close(0.5 * v.dot(&(mm * v)), ek, 1e-9));
            assert!((mm - mm.transpose()).abs().max() < 1e-12);
            // Momenta about the CoM and about the CoP.
            let c = Vector3::from(model.com_position(&q));
            let p_cop = Vector3::new(q[9], q[10], 0.0);
            let kg: Vector3<f64> = pos.iter().zip(&vel).map(|(p, v)| (p - c).cross(&(m * v))).sum();
            let kp: Vector3<f64> = pos.iter().zip(&vel).map(|(p, v)| (p - p_cop).cross(&(m * v))).sum();
            assert!(
                (Vector3::from(model.centroidal_angular_momentum(&q, &qd)) - kg)
                    .abs()
                    .max()
                    < 1e-8
            );
            assert!((Vector3::from(model.cop_angular_momentum(&q, &qd)) - kp).abs().max() < 1e-8);
            let vc: Vector3<f64> = vel.iter().sum::<Vector3<f64>>() / 6.0;
            assert!((Vector3::from(model.com_velocity(&q, &qd)) - vc).abs().max() < 1e-9);
        }
    }

    #[test]
    fn force_identities_massless_leg_and_torque_free_body() {
        // f_r = M(r̈_G + g e_z) is carried by the massless leg:
        // f_l = f_r·u, τ_θ = r_l f_r·∂u/∂θ, τ_φ = r_l f_r·∂u/∂φ, (R_x, R_y) = f_r,xy;
        // and the body torques are τ_j = E_j · k̇_G.
        let mut rng = Rng(14);
        let model = rmp();
        for _ in 0..20 {
            let (q, qd, qdd) = random_state(&mut rng);
            let f = model.inverse_dynamics(&q, &qd, &qdd);
            let fr = Vector3::from(model.ground_reaction_force(&q, &qd, &qdd));
            let (th, ph, r_l) = (q[7], q[8], q[6]);
            let u = Vector3::new(th.cos() * ph.cos(), th.cos() * ph.sin(), th.sin());
            let u_t = Vector3::new(-th.sin() * ph.cos(), -th.sin() * ph.sin(), th.cos());
            let u_p = Vector3::new(-th.cos() * ph.sin(), th.cos() * ph.cos(), 0.0);
            assert!(close(f[6], fr.dot(&u), 1e-10));
            assert!(close(f[7], r_l * fr.dot(&u_t), 1e-10));
            assert!(close(f[8], r_l * fr.dot(&u_p), 1e-10));
            assert!(close(f[9], fr.x, 1e-10) && close(f[10], fr.y, 1e-10));
            let vel = |t: f64| -> [f64; 11] { std::array::from_fn(|i| qd[i] + qdd[i] * t) };
            let kg_dot = Vector3::from_fn(|d, _| {
                d1(
                    |t| model.centroidal_angular_momentum(&path(&q, &qd, &qdd, t), &vel(t))[d],
                    1e-3,
                )
            });
            let (sa, ca) = q[3].sin_cos();
            let (sb, cb) = q[4].sin_cos();
            let e = [
                Vector3::z(),
                Vector3::new(-sa, ca, 0.0),
                Vector3::new(ca * cb, sa * cb, -sb),
            ];
            for j in 0..3 {
                assert!(
                    close(f[3 + j], e[j].dot(&kg_dot), 1e-8),
                    "τ_{j}: {} vs {}",
                    f[3 + j],
                    e[j].dot(&kg_dot)
                );
            }
        }
    }

    #[test]
    fn planar_motion_reduces_to_the_reaction_wheel_pendulum() {
        // One pair (r_1 = √3 r, r_2 = r_3 = 0) in the x-z plane (φ = 0, α = γ = 0,
        // fixed CoP) has the 2D model's mass M and inertia (M/3) r_1² = M r²; its
        // absolute bar angle is θ + α_2D = −β. The 2D forces are the 3D ones
        // pulled back by q3(q2): τ_θ = τ_θ3 − τ_β, τ = −τ_β, f_l = f_l3, f = √3 f_1.
        let mut rng = Rng(15);
        let (m3, m2) = (rmp(), ReactionWheelPendulum::new(M, G).unwrap());
        let s3 = 3f64.sqrt();
        for _ in 0..30 {
            let q2 = [
                rng.uniform(0.2, 2.9),
                rng.uniform(-3.0, 3.0),
                rng.uniform(0.5, 1.2),
                rng.uniform(0.1, 0.4),
            ];
            let v2: [f64; 4] = std::array::from_fn(|_| rng.uniform(-2.0, 2.0));
            let a2: [f64; 4] = std::array::from_fn(|_| rng.uniform(-5.0, 5.0));
            // q3(q2) is linear, so velocities and accelerations map the same way.
            let lift = |q: &[f64; 4]| {
                let mut q3 = [0.0; 11];
                q3[0] = s3 * q[3];
                q3[4] = -(q[0] + q[1]);
                q3[6] = q[2];
                q3[7] = q[0];
                q3
            };
            let (q3, v3, a3) = (lift(&q2), lift(&v2), lift(&a2));
            let f2 = m2.inverse_dynamics(&q2, &v2, &a2);
            let f3 = m3.inverse_dynamics(&q3, &v3, &a3);
            let pulled = [f3[7] - f3[4], -f3[4], f3[6], s3 * f3[0]];
            for i in 0..4 {
                assert!(close(pulled[i], f2[i], 1e-12), "{i}: {} vs {}", pulled[i], f2[i]);
            }
            assert!(close(m3.energy(&q3, &v3), m2.energy(&q2, &v2), 1e-12));
        }
    }

    #[test]
    fn forward_dynamics_inverts_inverse_dynamics() {
        let mut rng = Rng(16);
        let model = rmp();
        let mut worst = 0.0f64;
        for _ in 0..200 {
            let (x, xd, xdd) = random_state(&mut rng);
            let f = model.inverse_dynamics(&x, &xd, &xdd);
            let mut u = [0.0; 9];
            u.copy_from_slice(&f[..9]);
            let back = model.forward_dynamics(&x, &xd, &u, &[xdd[9], xdd[10]]).unwrap();
            for i in 0..11 {
                worst = worst.max((back[i] - xdd[i]).abs());
                assert!((back[i] - xdd[i]).abs() < 1e-10, "{i}: {} vs {}", back[i], xdd[i]);
            }
            // The ground reaction that comes with it.
            let f_back = model.inverse_dynamics(&x, &xd, &back);
            assert!(close(f_back[9], f[9], 1e-10) && close(f_back[10], f[10], 1e-10));
        }
        eprintln!("3D forward(inverse): worst abs error {worst:.1e}");
    }

    /// Leg coordinates (r_l, θ, φ) and rates of a CoM at `c` with velocity `v`
    /// above a CoP at the origin.
    fn leg_from_cartesian(c: Vector3<f64>, v: Vector3<f64>) -> ([f64; 3], [f64; 3]) {
        let r_l = c.norm();
        let (th, ph) = (c.z.atan2(c.xy().norm()), c.y.atan2(c.x));
        let u = c / r_l;
        let u_t = Vector3::new(-th.sin() * ph.cos(), -th.sin() * ph.sin(), th.cos());
        let u_p = Vector3::new(-th.cos() * ph.sin(), th.cos() * ph.cos(), 0.0);
        (
            [r_l, th, ph],
            [u.dot(&v), u_t.dot(&v) / r_l, u_p.dot(&v) / (r_l * th.cos().powi(2))],
        )
    }

    #[test]
    fn passive_motion_conserves_energy_and_momentum_and_is_ballistic() {
        // Zero forces: the CoM flies ballistically (the massless leg carries
        // nothing) and the body tumbles torque-free (k_G constant) while its
        // point masses slide out. The CoM starts at (0.3, 0.1, 1) m with
        // velocity (0.5, 0.4, 9) m/s, so it stays above z = 1 m and away from
        // the vertical through the CoP.
        let model = rmp();
        let (c0, v0) = (Vector3::new(0.3, 0.1, 1.0), Vector3::new(0.5, 0.4, 9.0));
        let (leg, leg_d) = leg_from_cartesian(c0, v0);
        let eta: [f64; 3] = [0.3, 0.2, -0.4];
        // Body angular velocity ω0 (world), converted to Euler rates: E η̇ = ω0.
        let (sa, ca) = eta[0].sin_cos();
        let (sb, cb) = eta[1].sin_cos();
        let e = Matrix3::from_columns(&[
            Vector3::z(),
            Vector3::new(-sa, ca, 0.0),
            Vector3::new(ca * cb, sa * cb, -sb),
        ]);
        let eta_d = e.lu().solve(&Vector3::new(0.4, -0.3, 0.6)).unwrap();
        let x0 = [
            0.15, 0.25, 0.4, eta[0], eta[1], eta[2], leg[0], leg[1], leg[2], 0.0, 0.0,
        ];
        let xd0 = [
            0.05, -0.1, 0.0, eta_d[0], eta_d[1], eta_d[2], leg_d[0], leg_d[1], leg_d[2], 0.0, 0.0,
        ];
        let tr = model.simulate(&x0, &xd0, 2.0, 1e-3, None).unwrap();
        let e0 = tr.energy[0];
        let drift = tr.energy.iter().map(|e| ((e - e0) / e0).abs()).fold(0.0, f64::max);
        let (xf, xdf) = (tr.x.last().unwrap(), tr.xd.last().unwrap());
        let min_cos_beta = tr.x.iter().map(|x| x[4].cos()).fold(1.0, f64::min);
        eprintln!(
            "passive 3D: E0 = {e0:.3} J, max relative energy drift {drift:.2e}, min cos β {min_cos_beta:.3}, \
             radii at 2 s {:.3?}",
            &xf[..3]
        );
        assert!(drift < 1e-6, "drift {drift}");
        assert!(min_cos_beta > 0.2);
        let t = 2.0;
        let want = c0 + v0 * t - Vector3::new(0.0, 0.0, 0.5 * G * t * t);
        assert!((Vector3::from(model.com_position(xf)) - want).abs().max() < 1e-8);
        let (k0, kf) = (
            model.centroidal_angular_momentum(&x0, &xd0),
            model.centroidal_angular_momentum(xf, xdf),
        );
        assert!((Vector3::from(kf) - Vector3::from(k0)).abs().max() < 1e-9 * Vector3::from(k0).norm());
        assert_eq!((xf[9], xf[10]), (0.0, 0.0)); // the CoP stays put
    }

    #[test]
    fn conservative_spring_field_conserves_total_energy() {
        // Springs on the nine actuated coordinates, forces −∂V_s/∂x:
        // E_k + E_p + V_s is conserved while everything swings and couples.
        let model = rmp();
        let k = [300.0, 300.0, 300.0, 40.0, 40.0, 40.0, 4000.0, 1500.0, 300.0];
        let rest = [0.2, 0.3, 0.4, 0.2, -0.3, 0.4, 0.9, 1.1, 0.3];
        let spring =
            |_: f64, x: &[f64; 11], _: &[f64; 11]| -> [f64; 9] { std::array::from_fn(|i| -k[i] * (x[i] - rest[i])) };
        let v_s = |x: &[f64; 11]| (0..9).map(|i| 0.5 * k[i] * (x[i] - rest[i]).powi(2)).sum::<f64>();
        let x0 = [0.25, 0.25, 0.45, 0.0, 0.0, 0.8, 0.95, 1.0, 0.0, 0.05, -0.05];
        let xd0 = [0.1, -0.2, 0.3, 1.0, -0.8, 1.5, 0.3, -0.5, 0.9, 0.0, 0.0];
        let tr = model.simulate(&x0, &xd0, 2.0, 1e-3, Some(&spring)).unwrap();
        let total: Vec<f64> = tr.x.iter().zip(&tr.energy).map(|(x, e)| e + v_s(x)).collect();
        let e0 = total[0];
        let drift = total.iter().map(|e| ((e - e0) / e0).abs()).fold(0.0, f64::max);
        let min_cos_beta = tr.x.iter().map(|x| x[4].cos()).fold(1.0, f64::min);
        let min_cos_theta = tr.x.iter().map(|x| x[7].cos()).fold(1.0, f64::min);
        let min_r = tr.x.iter().map(|x| x[0].min(x[1]).min(x[2])).fold(1.0, f64::min);
        let exchanged = tr.energy.iter().fold(0.0f64, |m, e| m.max((e - tr.energy[0]).abs()));
        eprintln!(
            "spring field 3D: E0 = {e0:.3} J, drift {drift:.2e}, min cos β {min_cos_beta:.3}, \
             min cos θ {min_cos_theta:.3}, min r_k {min_r:.3}, mechanical energy exchanged {exchanged:.2} J"
        );
        assert!(drift < 1e-6, "drift {drift}");
        assert!(min_cos_beta > 0.2 && min_cos_theta > 0.1 && min_r > 0.05);
        assert!(exchanged > 1.0);
    }

    #[test]
    fn simulation_runs_from_upright_and_conserves_energy() {
        // θ = π/2 exactly (the old Table 1 integration refused it: singular
        // mass matrix), the body spinning, the leg tipping over the vertical
        // and the point masses sliding; passive for 2 s.
        let model = rmp();
        let x0 = [
            0.2,
            0.3,
            0.5,
            0.0,
            0.0,
            0.0,
            0.9,
            std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
            0.0,
        ];
        assert!(model.forward_dynamics(&x0, &[0.0; 11], &[0.0; 9], &[0.0; 2]).is_err());
        let xd0 = [0.05, -0.02, 0.0, 1.0, 0.5, -0.3, 2.0, 0.2, 0.0, 0.0, 0.0];
        let tr = model.simulate(&x0, &xd0, 2.0, 1e-3, None).unwrap();
        let e0 = tr.energy[0];
        let drift = tr.energy.iter().map(|e| (e - e0).abs()).fold(0.0, f64::max) / e0.abs();
        eprintln!("passive 3D from upright: E0 = {e0:.3} J, max relative energy drift {drift:.2e}");
        assert!(drift < 1e-6, "drift {drift}");
        // Independent check: the energy from Table 1 (Lagrangian) where it is regular.
        for (x, xd) in tr.x.iter().zip(&tr.xd).skip(1).step_by(97) {
            assert!(close(model.energy(x, xd), e0, 1e-6));
        }
        // Ballistic CoM: r_G(t) = r_G(0) + v t - g t^2 / 2 (the leg carries nothing).
        let c0 = Vector3::from(model.com_position(&x0));
        let v0 = Vector3::from(model.com_velocity(&x0, &xd0));
        let want = c0 + v0 * 2.0 - Vector3::new(0.0, 0.0, 0.5 * G * 4.0);
        assert!((Vector3::from(model.com_position(tr.x.last().unwrap())) - want).norm() < 1e-9);
        // k_G is conserved (torque-free body) through the whole motion.
        let k0 = Vector3::from(model.centroidal_angular_momentum(&x0, &xd0));
        let (xf, xdf) = (tr.x.last().unwrap(), tr.xd.last().unwrap());
        assert!((Vector3::from(model.centroidal_angular_momentum(xf, xdf)) - k0).norm() < 1e-8 * k0.norm());
        // θ passes continuously through π/2 (the leg tips over the vertical).
        // (The motion stays in the x-z plane: θ changes by the angle the leg turns.)
        for w in tr.x.windows(2) {
            let (a, b) = (
                Vector3::from(model.com_position(&w[0])),
                Vector3::from(model.com_position(&w[1])),
            );
            let angle = a.cross(&b).norm().atan2(a.dot(&b));
            assert!(
                (w[1][7] - w[0][7]).abs() <= angle + 1e-12,
                "theta {} -> {}, angle {angle}",
                w[0][7],
                w[1][7]
            );
            assert!(w[1][8] == 0.0);
        }
    }

    #[test]
    fn springs_from_upright_conserve_total_energy() {
        // Springs on the radii, the Euler angles, r_l and θ (rest π/2: smooth
        // through the vertical), no azimuth torque: conservative.
        let model = rmp();
        let k = [300.0, 300.0, 300.0, 40.0, 40.0, 40.0, 4000.0, 1500.0, 0.0];
        let rest = [0.2, 0.3, 0.4, 0.2, -0.3, 0.4, 0.9, std::f64::consts::FRAC_PI_2, 0.0];
        let spring =
            |_: f64, x: &[f64; 11], _: &[f64; 11]| -> [f64; 9] { std::array::from_fn(|i| -k[i] * (x[i] - rest[i])) };
        let v_s = |x: &[f64; 11]| (0..9).map(|i| 0.5 * k[i] * (x[i] - rest[i]).powi(2)).sum::<f64>();
        let x0 = [
            0.25,
            0.25,
            0.45,
            0.0,
            0.0,
            0.8,
            0.95,
            std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
            0.0,
        ];
        let xd0 = [0.1, -0.2, 0.3, 1.0, -0.8, 1.5, 0.3, -0.5, 0.0, 0.0, 0.0];
        let tr = model.simulate(&x0, &xd0, 2.0, 1e-3, Some(&spring)).unwrap();
        let total: Vec<f64> = tr.x.iter().zip(&tr.energy).map(|(x, e)| e + v_s(x)).collect();
        let drift = total
            .iter()
            .map(|e| ((e - total[0]) / total[0]).abs())
            .fold(0.0, f64::max);
        let crossings =
            tr.x.windows(2)
                .filter(|w| (w[0][7] - std::f64::consts::FRAC_PI_2) * (w[1][7] - std::f64::consts::FRAC_PI_2) < 0.0)
                .count();
        eprintln!("springs from upright: drift {drift:.2e}, {crossings} crossings of the vertical");
        assert!(drift < 1e-6, "drift {drift}");
        assert!(crossings >= 2);
    }

    #[test]
    fn the_chart_integration_agrees_with_the_lagrangian_one() {
        // Away from the singularities the Table 1 forward dynamics (mass
        // matrix of the module docs) integrate the same motion.
        let model = rmp();
        let k = [300.0, 300.0, 300.0, 40.0, 40.0, 40.0, 4000.0, 1500.0, 300.0];
        let rest = [0.2, 0.3, 0.4, 0.2, -0.3, 0.4, 0.9, 1.1, 0.3];
        let spring =
            |_: f64, x: &[f64; 11], _: &[f64; 11]| -> [f64; 9] { std::array::from_fn(|i| -k[i] * (x[i] - rest[i])) };
        let x0 = [0.25, 0.25, 0.45, 0.0, 0.0, 0.8, 0.95, 1.0, 0.0, 0.05, -0.05];
        let xd0 = [0.1, -0.2, 0.3, 1.0, -0.8, 1.5, 0.3, -0.5, 0.9, 0.1, 0.0];
        let chart = model.simulate(&x0, &xd0, 0.5, 1e-3, Some(&spring)).unwrap();
        let lagrange = super::super::integrate(
            &x0,
            &xd0,
            0.5,
            1e-3,
            |t, x, xd| model.forward_dynamics(x, xd, &spring(t, x, xd), &[0.0, 0.0]),
            |x, xd| model.energy(x, xd),
        )
        .unwrap();
        for (a, b) in chart.x.iter().zip(&lagrange.x).chain(chart.xd.iter().zip(&lagrange.xd)) {
            for i in 0..11 {
                assert!(
                    (a[i] - b[i]).abs() < 1e-7 * (1.0 + b[i].abs()),
                    "{i}: {} vs {}",
                    a[i],
                    b[i]
                );
            }
        }
    }

    #[test]
    fn an_azimuth_torque_on_a_vertical_leg_is_an_error() {
        let model = rmp();
        let x0 = [
            0.2,
            0.3,
            0.5,
            0.0,
            0.0,
            0.0,
            0.9,
            std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
            0.0,
        ];
        let push = |_: f64, _: &[f64; 11], _: &[f64; 11]| -> [f64; 9] { [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0] };
        match model.simulate(&x0, &[0.0; 11], 0.1, 1e-3, Some(&push)) {
            Err(RmpError::InvalidInput(m)) => {
                assert!(m.contains("tau_phi") && m.contains("t = 0"), "{m}")
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        for (m, g) in [(0.0, G), (-2.0, G), (f64::NAN, G), (M, f64::INFINITY)] {
            assert!(matches!(Rmp3d::new(m, g), Err(RmpError::InvalidInput(_))));
        }
        let model = rmp();
        let x = [0.2, 0.3, 0.4, 0.1, 0.2, 0.3, 0.9, 1.0, 0.2, 0.0, 0.0];
        let xd = [0.0; 11];
        let bad = |r: Result<[f64; 11], RmpError>| matches!(r, Err(RmpError::InvalidInput(_)));
        let with = |i: usize, v: f64| {
            let mut y = x;
            y[i] = v;
            y
        };
        assert!(bad(model.forward_dynamics(
            &with(0, f64::NAN),
            &xd,
            &[0.0; 9],
            &[0.0; 2]
        )));
        assert!(bad(model.forward_dynamics(
            &x,
            &with(3, f64::INFINITY),
            &[0.0; 9],
            &[0.0; 2]
        )));
        assert!(bad(model.forward_dynamics(&x, &xd, &[f64::NAN; 9], &[0.0; 2])));
        assert!(bad(model.forward_dynamics(&x, &xd, &[0.0; 9], &[f64::NAN, 0.0])));
        assert!(bad(model.forward_dynamics(&with(6, 0.0), &xd, &[0.0; 9], &[0.0; 2]))); // r_l = 0
        assert!(bad(model.forward_dynamics(
            &with(7, std::f64::consts::FRAC_PI_2),
            &xd,
            &[0.0; 9],
            &[0.0; 2]
        ))); // upright
        assert!(bad(model.forward_dynamics(
            &with(4, -std::f64::consts::FRAC_PI_2),
            &xd,
            &[0.0; 9],
            &[0.0; 2]
        ))); // gimbal lock
        let mut two_zero = x;
        two_zero[0] = 0.0;
        two_zero[2] = 0.0;
        assert!(bad(model.forward_dynamics(&two_zero, &xd, &[0.0; 9], &[0.0; 2])));
        // One zero radius is fine (a flat ellipsoid).
        assert!(model.forward_dynamics(&with(1, 0.0), &xd, &[0.0; 9], &[0.0; 2]).is_ok());
        let broken = Rmp3d { mass: 0.0, gravity: G };
        assert!(bad(broken.forward_dynamics(&x, &xd, &[0.0; 9], &[0.0; 2])));
        assert!(broken.simulate(&x, &xd, 1.0, 1e-3, None).is_err());
        for (d, dt) in [
            (1.0, 0.0),
            (1.0, -1.0),
            (1.0, f64::NAN),
            (-1.0, 1e-3),
            (f64::INFINITY, 1e-3),
            (1e3, 1e-6),
        ] {
            assert!(
                matches!(model.simulate(&x, &xd, d, dt, None), Err(RmpError::InvalidInput(_))),
                "{d} {dt}"
            );
        }
        let nan_forces = |_: f64, _: &[f64; 11], _: &[f64; 11]| [f64::NAN; 9];
        assert!(model.simulate(&x, &xd, 1.0, 1e-3, Some(&nan_forces)).is_err());
        assert!(model.inverse_dynamics(&with(7, f64::NAN), &xd, &[0.0; 11])[6].is_nan());
    }
}
