//! The RMP state: the 11 generalized coordinates of the 3D Reaction Mass
//! Pendulum (section 4.1, Table 1) of a robot at one instant.
//!
//! # The coordinates
//! In Table 1 order, as returned by [`RmpState::coordinates`]
//! (names in [`COORDINATE_NAMES`]):
//!
//! | index | symbol | meaning |
//! |---|---|---|
//! | 0-2 | `r1, r2, r3` | radial distances of the three pairs of point masses `M/6` along the ellipsoid axes `e1, e2, e3` |
//! | 3-5 | `alpha, beta, gamma` | Z-Y-X Euler angles of `R = [e1 e2 e3] = Rz(alpha) Ry(beta) Rx(gamma)` (world axes) |
//! | 6 | `r_l` | leg length `|r_G - r_P|` |
//! | 7 | `theta` | leg elevation above the ground plane |
//! | 8 | `phi` | leg azimuth about the normal, from the ground's `x_g` axis |
//! | 9-10 | `x_cop, y_cop` | the CoP in the ground basis (world x and y on the default ground) |
//!
//! so that, with the ground basis `[x_g, y_g, n]` of [`Ground::basis`] (the
//! world axes on the default ground),
//! `r_G = r_P + r_l (cos(theta) cos(phi) x_g + cos(theta) sin(phi) y_g + sin(theta) n)`
//! and `r_P = h n + x_cop x_g + y_cop y_g`.
//!
//! # Radii
//! A pair of masses `M/6` at `+-r_k e_k` has the rotational inertia
//! `2 (M/6) r_k^2 (1 - e_k e_k^T)` about the center, so the principal moment
//! about `e_i` is `sigma_i = (M/3) (r_j^2 + r_k^2)`. Then
//! `sigma_j + sigma_k - sigma_i = (2M/3) r_i^2`, i.e.
//! `r_i = sqrt(3 (sigma_j + sigma_k - sigma_i) / (2M))`. The equimomental
//! ellipsoid (eq. 18) has `sigma_i = M (a_j^2 + a_k^2) / 5`, the same form, so
//! its semi-axes are `a_i = sqrt(5/3) r_i`.
//!
//! # Ordering, signs and continuity
//! The principal axes come from [`Ellipsoid::from_inertia`]. Any of the 24
//! proper signed permutations of them (columns permuted and negated, det +1,
//! radii and semi-axes permuted along) describes the same RMP. The state uses
//! the one closest to a reference rotation `R_ref` (max `trace(R_ref^T R)`,
//! first in a fixed enumeration on ties):
//!
//! - `R_ref = previous.rotation` when a previous state is given: the axes
//!   then never swap or flip between consecutive samples;
//! - `R_ref = 1` (the world axes) otherwise, so that an upright humanoid gets
//!   `R` near the identity: `alpha` is its heading, `beta` and `gamma` small
//!   tilts, `e3` (and `r3`) its long vertical axis. (The ellipsoid's own order,
//!   longest axis first, would put an upright robot exactly in the Z-Y-X
//!   gimbal lock `beta = -pi/2`.)
//!
//! Euler angles: without a previous state, `alpha, gamma` lie in `(-pi, pi]`
//! and `beta` in `[-pi/2, pi/2]`. With one, of the two Z-Y-X solutions
//! `(alpha, beta, gamma)` and `(alpha + pi, pi - beta, gamma + pi)`, each
//! angle shifted by the multiple of `2 pi` nearest the previous value, the
//! one closest to the previous angles is taken: the angles are continuous
//! (unwrapped, they may leave those ranges). In gimbal lock (`cos beta` below
//! 1e-9) `alpha` keeps its previous value (0 without one).
//!
//! The leg angles follow the same rule: `theta` in `[-pi/2, pi/2]` and `phi` in
//! `(-pi, pi]` without a previous state; with one, the closest of
//! `(theta, phi)` and `(pi - theta, phi + pi)` unwrapped.
//!
//! # Near upright: the tilt chart and the held azimuth
//! A standing humanoid has its CoM almost above its CoP: `theta = pi/2`, the
//! pole of the `(theta, phi)` chart, where `phi` is undefined and turns fast
//! for small horizontal motions. [`RmpState::tilt`] is a chart without that
//! pole: the unit leg vector's components along `x_g` and `y_g`,
//! `tilt = (cos(theta) cos(phi), cos(theta) sin(phi))` (its norm is
//! `|cos(theta)|`), smooth through upright. Use it (with `leg_length`) for
//! anything that must be continuous near upright.
//!
//! `phi` itself is held, with hysteresis: with a previous state, when the tilt
//! norm falls below [`PHI_HOLD_TILT`] (`0.01`: 0.57 degrees, 1 cm on a 1 m
//! leg), `phi` keeps the previous value ([`RmpState::phi_held`] is true) until
//! the tilt norm exceeds [`PHI_RELEASE_TILT`] (`0.02`). (On the shipped demo
//! log, a standing sway with a CoP from noisy accelerations, the unit leg
//! vector moves by up to 8e-3 per sample, and an exact `phi` would jump by
//! more than 0.3 rad at tilts up to 9e-3.) While held, `theta` stays the
//! exact elevation, `sin(theta) = d . n / |d|`, on the side of the held
//! azimuth `u = cos(phi) x_g + sin(phi) y_g`: `theta <= pi/2` when the leg
//! leans towards `u` (`d . u >= 0`), `pi - ` that (past `pi/2`) when it leans
//! away, unwrapped. A sway through the vertical near the held plane keeps
//! `theta` continuous; passing the vertical across it (`d . u` changing sign
//! with the leg off the plane) moves `theta` by `2 asin(|tilt|) < 0.04` rad.
//! The leg's height `r_l sin(theta)` is exact, its horizontal part is off by
//! at most `sqrt(2) r_l |tilt| < 0.03 r_l` (`com`, `cop` and `tilt` stay
//! exact). On release `theta` and `phi` go back to the exact closest branch:
//! `theta` is unchanged and `phi` jumps to the actual azimuth. Without a
//! previous state `phi` is exact (0 for an exactly vertical leg).
//!
//! # Orientation as a quaternion
//! [`RmpState::quaternion`] is `R` as a unit quaternion `(x, y, z, w)`, with its
//! sign continuous along a trajectory: `q . q_previous >= 0` with a previous
//! state, else `w >= 0`. The Euler angles have a gimbal lock; it has none.
//!
//! # Near-equal principal moments
//! When two principal moments are within [`DEGENERATE_MOMENT_GAP`](super::ellipsoid::DEGENERATE_MOMENT_GAP) (relative),
//! their axes are free to rotate in their plane; the state takes, in that
//! plane, the pair closest to the reference's (the previous state's axes, or
//! the world axes), see [`align_degenerate_axes`]: the axes stay continuous
//! through the degeneracy and are deterministic under rounding noise, and the
//! inertia is reproduced to within that gap. [`RmpState::moment_gap`] is the
//! smallest relative gap: when small (say below `1e-3`) the axes turn fast in
//! their plane for small changes of the inertia (physically so: the
//! principal axes of a nearly axisymmetric body are poorly determined).
//!
//! # Flight
//! Without a CoP (the ground does not push: [`rmp_sample`] in flight, or `cop`
//! `None`), the state is the RMP without its leg: [`RmpState::flight`] is
//! true, `cop`, `x_cop`, `y_cop`, `leg_length`, `theta`, `phi` and `tilt` are
//! NaN, and the mass, CoM, ellipsoid, orientation and momentum are as usual. A
//! flight state passed as `previous` keeps the orientation continuous; the leg
//! angles then start afresh.
//!
//! # Angular velocity
//! With velocities ([`rmp_state_with_velocity`], [`rmp_sample`]) the state
//! carries the robot's centroidal angular momentum `k_G` (world axes) and the
//! RMP's angular velocity `omega = I_G^-1 k_G` (world axes): the rotation rate
//! that gives the six point masses (inertia `I_G`) the robot's own angular
//! momentum. It is not `dR/dt` of the principal axes (those also turn when the
//! robot changes shape).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector2, Vector3};

use super::centroidal_momentum::{centroidal_pass, Centroidal};
use super::cop::{ContactWrench, Ground};
use super::crb_inertia::{crb_inertia_from_kinematics, InertiaFrame};
use super::ellipsoid::{align_degenerate_axes, moment_gap, Ellipsoid};
use super::kinematics::forward_kinematics;
use crate::spatial::{Se3, Wrench};
use crate::{GeneralizedAcceleration, Model, Result, RmpError, RobotState, Workspace};

use std::f64::consts::{PI, TAU};

/// Names of [`RmpState::coordinates`], in Table 1 order.
pub const COORDINATE_NAMES: [&str; 11] = [
    "r1", "r2", "r3", "alpha", "beta", "gamma", "r_l", "theta", "phi", "x_cop", "y_cop",
];

/// Below this `cos(beta)` the Euler angles are in gimbal lock.
const GIMBAL_TOLERANCE: f64 = 1e-9;

/// With a previous state, `phi` is held when the tilt norm `|cos(theta)|` falls below this.
pub const PHI_HOLD_TILT: f64 = 0.01;

/// A held `phi` is released when the tilt norm exceeds this (hysteresis).
pub const PHI_RELEASE_TILT: f64 = 0.02;

/// `omega = I_G^-1 k_G` needs the smallest principal moment above this
/// fraction of the largest.
const SINGULAR_INERTIA: f64 = 1e-12;

/// The CoP may be this far (relative to `max(1, |r_P|)`, in m) off the ground plane.
const ON_PLANE_TOLERANCE: f64 = 1e-6;

/// The RMP of a robot at one instant (Table 1, 3D). See the module docs for
/// the definitions, the ordering and the continuity rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RmpState {
    /// Total mass `M`.
    pub mass: f64,
    /// CoM `r_G`, world coordinates.
    pub com: Vector3<f64>,
    /// CoP `r_P`, world coordinates (on the ground plane); NaN in flight.
    pub cop: Vector3<f64>,
    /// `(r1, r2, r3)`: radial distances of the point-mass pairs along the columns of `rotation`.
    pub radii: Vector3<f64>,
    /// Equimomental ellipsoid semi-axes along the columns of `rotation`, `a_k = sqrt(5/3) r_k` (eq. 18).
    pub semi_axes: Vector3<f64>,
    /// `R = [e1 e2 e3] = Rz(alpha) Ry(beta) Rx(gamma)`: the principal axes, world coordinates.
    pub rotation: Matrix3<f64>,
    /// Z-Y-X Euler angle about world z (rad).
    pub alpha: f64,
    /// Z-Y-X Euler angle about the intermediate y (rad).
    pub beta: f64,
    /// Z-Y-X Euler angle about the body x (rad).
    pub gamma: f64,
    /// `R` as a unit quaternion, coordinates `(x, y, z, w)` (`quaternion.coords`),
    /// sign continuous with the previous state (module docs).
    pub quaternion: UnitQuaternion<f64>,
    /// Smallest relative gap between the principal moments,
    /// `min |sigma_i - sigma_j| / max sigma` ([`moment_gap`]).
    pub moment_gap: f64,
    /// Leg length `r_l = |r_G - r_P|` (m); NaN in flight.
    pub leg_length: f64,
    /// Leg elevation above the ground plane (rad); NaN in flight.
    pub theta: f64,
    /// Leg azimuth about the normal from the ground's `x_g` (rad), held near
    /// upright (module docs); NaN in flight.
    pub phi: f64,
    /// Whether `phi` is held at the previous value (the leg within
    /// [`PHI_HOLD_TILT`] / [`PHI_RELEASE_TILT`] of the normal).
    pub phi_held: bool,
    /// The tilt chart: the unit leg vector's components along `x_g` and `y_g`,
    /// `(cos(theta) cos(phi), cos(theta) sin(phi))`, exact and smooth through
    /// upright; NaN in flight.
    pub tilt: Vector2<f64>,
    /// CoP along `x_g` (m); NaN in flight.
    pub x_cop: f64,
    /// CoP along `y_g` (m); NaN in flight.
    pub y_cop: f64,
    /// No CoP (the ground does not push): the leg and CoP fields are NaN.
    pub flight: bool,
    /// Centroidal angular momentum `k_G` (world axes), when velocities were given.
    pub angular_momentum: Option<Vector3<f64>>,
    /// `omega = I_G^-1 k_G` (world axes, rad/s): the RMP's angular velocity
    /// with the robot's angular momentum, when velocities were given.
    pub angular_velocity: Option<Vector3<f64>>,
    /// The ground basis `[x_g, y_g, n]` (columns) the leg angles and CoP coordinates use.
    pub ground_basis: Matrix3<f64>,
}

impl RmpState {
    /// The 11 generalized coordinates of Table 1:
    /// `(r1, r2, r3, alpha, beta, gamma, r_l, theta, phi, x_cop, y_cop)`
    /// (the last five NaN in flight).
    pub fn coordinates(&self) -> [f64; 11] {
        let r = &self.radii;
        [
            r.x,
            r.y,
            r.z,
            self.alpha,
            self.beta,
            self.gamma,
            self.leg_length,
            self.theta,
            self.phi,
            self.x_cop,
            self.y_cop,
        ]
    }

    /// The centroidal rotational inertia of the six point masses:
    /// `sum_k 2 (M/6) r_k^2 (1 - e_k e_k^T)`, equal to the robot's.
    pub fn centroidal_inertia(&self) -> Matrix3<f64> {
        (0..3).fold(Matrix3::zeros(), |acc, k| {
            let e = self.rotation.column(k);
            acc + (Matrix3::identity() - e * e.transpose()) * (self.mass / 3.0 * self.radii[k] * self.radii[k])
        })
    }

    /// The RMP state from the centroidal quantities: mass `M`, CoM `r_G`, the
    /// rotational inertia `I_G` about the CoM (world axes), optionally the
    /// angular momentum `k_G` about the CoM (world axes; gives
    /// [`angular_velocity`](Self::angular_velocity)), and the CoP `r_P` on the
    /// `ground` (`None`: the flight state, module docs); `previous` makes it
    /// continuous with an earlier sample.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for non-finite inputs (`previous` included,
    /// but for the NaN leg of a flight state), a bad ground or a CoP off the
    /// ground plane; [`RmpError::Undefined`] for a non-positive mass, a
    /// non-physical inertia, or a singular inertia with `angular_momentum`.
    ///
    /// # Example
    /// ```
    /// use nalgebra::{Matrix3, Vector3};
    /// use rmp_core::algorithm::{Ground, RmpState};
    /// // A solid ellipsoid of mass 5 and semi-axes (3, 2, 1) along (x, y, z), 1 m above the CoP.
    /// let inertia = Matrix3::from_diagonal(&Vector3::new(5.0, 10.0, 13.0));
    /// let com = Vector3::new(0.2, 0.0, 1.0);
    /// let k = Vector3::new(0.0, 0.0, 26.0);
    /// let cop = Vector3::new(0.2, 0.0, 0.0);
    /// let s = RmpState::from_centroidal(5.0, &com, &inertia, Some(&k), Some(&cop), &Ground::default(), None).unwrap();
    /// assert!((s.semi_axes - Vector3::new(3.0, 2.0, 1.0)).norm() < 1e-12);
    /// assert!(s.rotation.is_identity(1e-12) && s.alpha == 0.0);
    /// assert!((s.leg_length - 1.0).abs() < 1e-12 && (s.theta - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    /// assert!(s.tilt.norm() < 1e-12 && !s.flight);
    /// // omega = I_G^-1 k_G: 2 rad/s about z.
    /// assert!((s.angular_velocity.unwrap() - Vector3::new(0.0, 0.0, 2.0)).norm() < 1e-12);
    /// // In flight: no CoP, no leg.
    /// let f = RmpState::from_centroidal(5.0, &com, &inertia, None, None, &Ground::default(), Some(&s)).unwrap();
    /// assert!(f.flight && f.theta.is_nan() && f.rotation == s.rotation);
    /// ```
    pub fn from_centroidal(
        mass: f64,
        com: &Vector3<f64>,
        inertia: &Matrix3<f64>,
        angular_momentum: Option<&Vector3<f64>>,
        cop: Option<&Vector3<f64>>,
        ground: &Ground,
        previous: Option<&RmpState>,
    ) -> Result<Self> {
        let basis = ground.basis()?;
        let n = basis.column(2).into_owned();
        if com.iter().any(|x| !x.is_finite()) {
            return Err(RmpError::InvalidInput("the CoM is not finite".into()));
        }
        if let Some(cop) = cop {
            if cop.iter().any(|x| !x.is_finite()) {
                return Err(RmpError::InvalidInput("the CoP is not finite".into()));
            }
            let off_plane = n.dot(cop) - ground.height;
            if off_plane.abs() > ON_PLANE_TOLERANCE * cop.norm().max(1.0) {
                return Err(RmpError::InvalidInput(format!(
                    "the CoP ({}, {}, {}) is {off_plane:.3e} m off the ground plane n . x = {}",
                    cop.x, cop.y, cop.z, ground.height
                )));
            }
        }
        if angular_momentum.is_some_and(|k| k.iter().any(|x| !x.is_finite())) {
            return Err(RmpError::InvalidInput("the angular momentum is not finite".into()));
        }
        if let Some(p) = previous {
            let leg = [p.leg_length, p.theta, p.phi, p.x_cop, p.y_cop];
            let finite = p
                .radii
                .iter()
                .chain(&[p.alpha, p.beta, p.gamma])
                .chain(p.rotation.iter())
                .all(|x| x.is_finite())
                && p.quaternion.coords.iter().all(|x| x.is_finite())
                && (p.flight || leg.iter().all(|x| x.is_finite()));
            if !finite {
                return Err(RmpError::InvalidInput("the previous RMP state is not finite".into()));
            }
        }

        // Principal axes and moments (sigma ascending, semi-axes descending).
        let ellipsoid = Ellipsoid::from_inertia(mass, *com, inertia)?;
        let sigma = ellipsoid.principal_moments;
        let sum = sigma.sum();
        let radii = Vector3::from_fn(|i, _| (1.5 * (sum - 2.0 * sigma[i]).max(0.0) / mass).sqrt());

        // The signed permutation closest to the reference, then, in a plane of
        // near-equal moments, the axes closest to the reference's.
        let reference = previous.map_or_else(Matrix3::identity, |p| p.rotation);
        let (rotation, p) = closest_signed_permutation(&ellipsoid.rotation, &reference);
        let (radii, sigma) = (permute(&radii, p), permute(&sigma, p));
        let rotation = align_degenerate_axes(&rotation, &sigma, &reference, false);
        let [alpha, beta, gamma] = euler_zyx(&rotation, previous.map(|p| [p.alpha, p.beta, p.gamma]));
        let mut quaternion = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rotation));
        let flip = match previous {
            Some(p) => quaternion.coords.dot(&p.quaternion.coords) < 0.0,
            None => quaternion.w < 0.0,
        };
        if flip {
            quaternion = UnitQuaternion::new_unchecked(-quaternion.into_inner());
        }

        let (angular_momentum, angular_velocity) = match angular_momentum {
            None => (None, None),
            Some(k) => {
                let omega = inertia
                    .cholesky()
                    .map(|c| c.solve(k))
                    .filter(|_| sigma.min() > SINGULAR_INERTIA * sigma.max());
                let Some(omega) = omega else {
                    return Err(RmpError::Undefined(
                        "the centroidal inertia is singular: no angular velocity gives the angular momentum".into(),
                    ));
                };
                (Some(*k), Some(omega))
            }
        };

        let mut state = Self {
            mass,
            com: *com,
            cop: Vector3::repeat(f64::NAN),
            radii,
            semi_axes: radii * (5.0f64 / 3.0).sqrt(),
            rotation,
            alpha,
            beta,
            gamma,
            quaternion,
            moment_gap: moment_gap(&sigma),
            leg_length: f64::NAN,
            theta: f64::NAN,
            phi: f64::NAN,
            phi_held: false,
            tilt: Vector2::repeat(f64::NAN),
            x_cop: f64::NAN,
            y_cop: f64::NAN,
            flight: true,
            angular_momentum,
            angular_velocity,
            ground_basis: basis,
        };
        let Some(cop) = cop else { return Ok(state) };

        // The leg, in the ground basis.
        let d = basis.transpose() * (com - cop);
        let leg_length = d.norm();
        let tilt = if leg_length > 0.0 {
            d.xy() / leg_length
        } else {
            Vector2::zeros()
        };
        let previous_leg = previous.filter(|p| !p.flight).map(|p| (p.theta, p.phi, p.phi_held));
        let (theta, phi, phi_held) = leg_angles(&d, tilt.norm(), previous_leg);
        state.cop = *cop;
        state.leg_length = leg_length;
        state.theta = theta;
        state.phi = phi;
        state.phi_held = phi_held;
        state.tilt = tilt;
        state.x_cop = basis.column(0).dot(cop);
        state.y_cop = basis.column(1).dot(cop);
        state.flight = false;
        Ok(state)
    }
}

/// `v` with its entries permuted: `(v[p0], v[p1], v[p2])`.
fn permute(v: &Vector3<f64>, p: [usize; 3]) -> Vector3<f64> {
    Vector3::new(v[p[0]], v[p[1]], v[p[2]])
}

/// Among the 24 proper signed permutations `R Q` of the columns of `r`, the
/// one maximizing `trace(reference^T R Q)`, with its permutation `p` (column
/// `k` of the result is `+-` column `p[k]` of `r`).
fn closest_signed_permutation(r: &Matrix3<f64>, reference: &Matrix3<f64>) -> (Matrix3<f64>, [usize; 3]) {
    // Permutations with their parities.
    const PERMUTATIONS: [([usize; 3], f64); 6] = [
        ([0, 1, 2], 1.0),
        ([1, 2, 0], 1.0),
        ([2, 0, 1], 1.0),
        ([0, 2, 1], -1.0),
        ([2, 1, 0], -1.0),
        ([1, 0, 2], -1.0),
    ];
    // dots[(i, j)] = reference column i . r column j.
    let dots = reference.transpose() * r;
    let mut best = (f64::NEG_INFINITY, [0usize, 1, 2], [1.0, 1.0, 1.0]);
    for (p, parity) in PERMUTATIONS {
        for (s0, s1) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            let signs = [s0, s1, parity * s0 * s1]; // det = parity * s0 s1 s2 = +1
            let score: f64 = (0..3).map(|i| signs[i] * dots[(i, p[i])]).sum();
            if score > best.0 {
                best = (score, p, signs);
            }
        }
    }
    let (_, p, s) = best;
    let rotation = Matrix3::from_columns(&[r.column(p[0]) * s[0], r.column(p[1]) * s[1], r.column(p[2]) * s[2]]);
    (rotation, p)
}

/// `x + 2 pi k` nearest to `target`.
#[inline]
fn unwrap_to(x: f64, target: f64) -> f64 {
    x + TAU * ((target - x) / TAU).round()
}

/// Of the candidate angle tuples, each unwrapped towards `previous`, the one
/// closest to it (the first candidate when there is no previous).
fn closest<const N: usize>(candidates: &[[f64; N]], previous: Option<[f64; N]>) -> [f64; N] {
    let Some(prev) = previous else {
        return candidates[0];
    };
    let mut best = (f64::INFINITY, candidates[0]);
    for c in candidates {
        let u: [f64; N] = std::array::from_fn(|i| unwrap_to(c[i], prev[i]));
        let distance: f64 = (0..N).map(|i| (u[i] - prev[i]).powi(2)).sum();
        if distance < best.0 {
            best = (distance, u);
        }
    }
    best.1
}

/// Z-Y-X Euler angles `[alpha, beta, gamma]` with `R = Rz(alpha) Ry(beta) Rx(gamma)`.
fn euler_zyx(r: &Matrix3<f64>, previous: Option<[f64; 3]>) -> [f64; 3] {
    let cos_beta = r[(0, 0)].hypot(r[(1, 0)]);
    if cos_beta > GIMBAL_TOLERANCE {
        let alpha = r[(1, 0)].atan2(r[(0, 0)]);
        let beta = (-r[(2, 0)]).atan2(cos_beta);
        let gamma = r[(2, 1)].atan2(r[(2, 2)]);
        return closest(&[[alpha, beta, gamma], [alpha + PI, PI - beta, gamma + PI]], previous);
    }
    // Gimbal lock: R = Rz(alpha) Ry(+-pi/2) Rx(gamma) only fixes gamma -+ alpha.
    let alpha = previous.map_or(0.0, |p| p[0]);
    let (beta, gamma) = if -r[(2, 0)] > 0.0 {
        // beta = pi/2: R01 = sin(gamma - alpha), R11 = cos(gamma - alpha).
        (PI / 2.0, alpha + r[(0, 1)].atan2(r[(1, 1)]))
    } else {
        // beta = -pi/2: R01 = -sin(alpha + gamma), R11 = cos(alpha + gamma).
        (-PI / 2.0, (-r[(0, 1)]).atan2(r[(1, 1)]) - alpha)
    };
    closest(&[[alpha, beta, gamma]], previous)
}

/// `(theta, phi, phi_held)` of the leg `d` (ground basis, tilt norm `tilt`),
/// from the previous `(theta, phi, phi_held)`, see the module docs.
fn leg_angles(d: &Vector3<f64>, tilt: f64, previous: Option<(f64, f64, bool)>) -> (f64, f64, bool) {
    let Some((theta0, phi0, held0)) = previous else {
        let theta = d.z.atan2(d.x.hypot(d.y));
        let phi = if d.x == 0.0 && d.y == 0.0 { 0.0 } else { d.y.atan2(d.x) };
        return (theta, phi, tilt < PHI_HOLD_TILT);
    };
    let held = tilt < if held0 { PHI_RELEASE_TILT } else { PHI_HOLD_TILT };
    if held || d.norm() == 0.0 {
        // The exact elevation, on the side of the held azimuth phi0.
        let along = d.x * phi0.cos() + d.y * phi0.sin();
        let elevation = d.z.atan2(d.x.hypot(d.y));
        let theta = if d.norm() == 0.0 {
            theta0
        } else if along >= 0.0 {
            unwrap_to(elevation, theta0)
        } else {
            unwrap_to(PI - elevation, theta0)
        };
        return (theta, phi0, true);
    }
    let (theta, phi) = (d.z.atan2(d.x.hypot(d.y)), d.y.atan2(d.x));
    let [theta, phi] = closest(&[[theta, phi], [PI - theta, phi + PI]], Some([theta0, phi0]));
    (theta, phi, false)
}

/// The RMP state of the robot at `(q, T0)` with the CoP `cop` (e.g. from
/// [`center_of_pressure`](super::center_of_pressure)) on `ground`, or the
/// flight state for `cop = None`: CoM and centroidal CRB inertia (eq. 12)
/// reduced to the 11 coordinates of Table 1. Pass the previous sample's state
/// as `previous` to keep the principal axes and the angles continuous along a
/// trajectory (module docs).
///
/// # Errors
/// As [`forward_kinematics`] and [`RmpState::from_centroidal`].
///
/// # Example
/// ```
/// use rmp_core::algorithm::{center_of_mass, rmp_state, Ground};
/// use rmp_core::{Model, Se3, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let q = vec![0.0; model.nq()];
/// let base = Se3::from_translation(nalgebra::Vector3::new(0.0, 0.0, 0.68));
/// let com = center_of_mass(&model, &mut ws, &q, &base).unwrap();
/// let cop = nalgebra::Vector3::new(com.x + 0.05, com.y, 0.0);
/// let s = rmp_state(&model, &mut ws, &q, &base, Some(&cop), &Ground::default(), None).unwrap();
/// assert!((s.leg_length - (com - cop).norm()).abs() < 1e-12);
/// // Upright: the axes are near the world's, the vertical radius is the longest.
/// assert!(s.rotation[(2, 2)] > 0.99 && s.radii.z > s.radii.x && s.radii.z > s.radii.y);
/// let next = rmp_state(&model, &mut ws, &q, &base, Some(&cop), &Ground::default(), Some(&s)).unwrap();
/// assert_eq!(next.coordinates(), s.coordinates());
/// ```
pub fn rmp_state(
    model: &Model,
    ws: &mut Workspace,
    q: &[f64],
    base: &Se3,
    cop: Option<&Vector3<f64>>,
    ground: &Ground,
    previous: Option<&RmpState>,
) -> Result<RmpState> {
    forward_kinematics(model, ws, q, base)?;
    let world = crb_inertia_from_kinematics(model, ws, InertiaFrame::World)?;
    if world.mass <= 0.0 {
        return Err(RmpError::Undefined("the robot has no mass, so no RMP".into()));
    }
    let com = world.com();
    RmpState::from_centroidal(
        world.mass,
        &com,
        &world.about_point(&com).rotational,
        None,
        cop,
        ground,
        previous,
    )
}

/// [`rmp_state`] with velocities: the joint rates `qdot` and base body twist
/// `v0` of `state` (as [`centroidal_momentum`](fn@super::centroidal_momentum)) also give
/// [`RmpState::angular_momentum`] `k_G` and [`RmpState::angular_velocity`]
/// `omega = I_G^-1 k_G` (world axes), from the same pass.
///
/// # Errors
/// As [`centroidal_momentum`](fn@super::centroidal_momentum) and
/// [`RmpState::from_centroidal`].
///
/// # Example
/// ```
/// use rmp_core::algorithm::{rmp_state_with_velocity, Ground};
/// use rmp_core::{Model, RobotState, Se3, Twist, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let z = vec![0.0; model.nq()];
/// // The rigid robot spinning at 0.5 rad/s about world z through the base origin:
/// // k_G = I_G omega, so omega comes back.
/// let v0 = Twist::new(0.0, 0.0, 0.5, 0.0, 0.0, 0.0);
/// let spinning = RobotState { q: &z, base: Se3::identity(), qdot: &z, v0 };
/// let s = rmp_state_with_velocity(&model, &mut ws, &spinning, None, &Ground::default(), None).unwrap();
/// assert!((s.angular_velocity.unwrap() - nalgebra::Vector3::new(0.0, 0.0, 0.5)).norm() < 1e-12);
/// assert!(s.flight);
/// ```
pub fn rmp_state_with_velocity(
    model: &Model,
    ws: &mut Workspace,
    state: &RobotState<'_>,
    cop: Option<&Vector3<f64>>,
    ground: &Ground,
    previous: Option<&RmpState>,
) -> Result<RmpState> {
    ground.unit_normal()?;
    let c = centroidal_pass(model, ws, state, None)?;
    let inertia = c.inertia.about_point(&c.com).rotational;
    let k = c.momentum.fixed_rows::<3>(0).into_owned();
    RmpState::from_centroidal(c.mass, &c.com, &inertia, Some(&k), cop, ground, previous)
}

/// Everything the RMP says about one sample of a motion, from one kinematic
/// pass (what `rmp-cli reduce` computes per joint-state message).
#[derive(Debug, Clone, PartialEq)]
pub struct RmpSample {
    /// The 11 RMP coordinates, the ellipsoid (Table 1, eq. 18), the tilt, the
    /// orientation quaternion, `k_G` and `omega`; the flight state
    /// (`state.flight`) when the ground does not push.
    pub state: RmpState,
    /// CoP, ground reaction force and normal moment (appendix 8.1); `None` in
    /// flight (`n . f_r` not positive).
    pub contact: Option<ContactWrench>,
    /// Centroidal momentum `h_G = [k_G; l]`.
    pub momentum: Wrench,
    /// Its rate `dh_G/dt`.
    pub momentum_rate: Wrench,
}

/// The RMP of a humanoid in motion (`state` with `acceleration`): one
/// forward-kinematics and momentum pass gives the CoM, the centroidal
/// inertia, `h_G` and `dh_G/dt`, hence the CoP
/// on `ground` and the RMP state (with continuity from `previous`), including
/// `k_G` and `omega = I_G^-1 k_G`. Equal to
/// [`center_of_pressure`](super::center_of_pressure) followed by
/// [`rmp_state_with_velocity`], at a third of the cost. In flight (the ground
/// does not push, `n . f_r <= 0`) it returns the flight state
/// (`state.flight`, NaN leg and CoP) and `contact = None`, not an error.
///
/// # Errors
/// As [`centroidal_momentum_rate`](super::centroidal_momentum_rate),
/// [`ContactWrench::from_centroidal_or_flight`] and [`RmpState::from_centroidal`].
pub fn rmp_sample(
    model: &Model,
    ws: &mut Workspace,
    state: &RobotState<'_>,
    acceleration: &GeneralizedAcceleration<'_>,
    ground: &Ground,
    previous: Option<&RmpState>,
) -> Result<RmpSample> {
    ground.unit_normal()?;
    let c = centroidal_pass(model, ws, state, Some(acceleration))?;
    RmpSample::from_centroidal(&c, ground, previous)
}

impl RmpSample {
    /// The sample from one centroidal pass (with the rate): the contact, the
    /// centroidal inertia `I_G` and the state.
    pub(crate) fn from_centroidal(c: &Centroidal, ground: &Ground, previous: Option<&RmpState>) -> Result<Self> {
        let contact = ContactWrench::from_centroidal_or_flight(c.mass, &c.com, &c.rate, ground)?;
        let inertia = c.inertia.about_point(&c.com).rotational;
        let k = c.momentum.fixed_rows::<3>(0).into_owned();
        let cop = contact.as_ref().map(|w| &w.cop);
        let state = RmpState::from_centroidal(c.mass, &c.com, &inertia, Some(&k), cop, ground, previous)?;
        Ok(Self {
            state,
            contact,
            momentum: c.momentum,
            momentum_rate: c.rate,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rz_ry_rx(a: f64, b: f64, g: f64) -> Matrix3<f64> {
        let (ca, sa, cb, sb, cg, sg) = (a.cos(), a.sin(), b.cos(), b.sin(), g.cos(), g.sin());
        let rz = Matrix3::new(ca, -sa, 0.0, sa, ca, 0.0, 0.0, 0.0, 1.0);
        let ry = Matrix3::new(cb, 0.0, sb, 0.0, 1.0, 0.0, -sb, 0.0, cb);
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cg, -sg, 0.0, sg, cg);
        rz * ry * rx
    }

    #[test]
    fn euler_angles_round_trip_in_range() {
        for &(a, b, g) in &[(0.3, -0.4, 1.2), (-2.9, 1.4, -0.1), (3.0, -1.5, 2.5), (0.0, 0.0, 0.0)] {
            let [a2, b2, g2] = euler_zyx(&rz_ry_rx(a, b, g), None);
            assert!(
                (a2 - a).abs() < 1e-12 && (b2 - b).abs() < 1e-12 && (g2 - g).abs() < 1e-12,
                "{a2} {b2} {g2}"
            );
        }
    }

    #[test]
    fn euler_angles_in_gimbal_lock_reconstruct_the_rotation() {
        for b in [PI / 2.0, -PI / 2.0] {
            let r = rz_ry_rx(0.7, b, -0.4);
            for prev in [None, Some([0.2, b, 0.0]), Some([-3.0, b, 1.0])] {
                let [a2, b2, g2] = euler_zyx(&r, prev);
                assert!((rz_ry_rx(a2, b2, g2) - r).norm() < 1e-12);
                if let Some(p) = prev {
                    assert_eq!(a2, p[0]); // alpha is held
                }
            }
        }
    }

    #[test]
    fn euler_angles_unwrap_and_switch_branch_to_stay_close() {
        // alpha just past pi: unwrapped instead of jumping to -pi.
        let [a, _, _] = euler_zyx(&rz_ry_rx(PI + 0.01, 0.1, 0.2), Some([PI - 0.01, 0.1, 0.2]));
        assert!((a - (PI + 0.01)).abs() < 1e-12);
        // beta past pi/2: the second branch keeps all three angles near the previous ones.
        let [a, b, g] = euler_zyx(
            &rz_ry_rx(0.3, PI / 2.0 + 0.02, -0.5),
            Some([0.3, PI / 2.0 + 0.01, -0.5]),
        );
        assert!(
            (a - 0.3).abs() < 1e-9 && (b - (PI / 2.0 + 0.02)).abs() < 1e-9 && (g + 0.5).abs() < 1e-9,
            "{a} {b} {g}"
        );
    }

    #[test]
    fn the_closest_signed_permutation_is_a_rotation_near_the_reference() {
        let r = rz_ry_rx(0.4, -0.3, 2.0);
        let radii = Vector3::new(3.0, 2.0, 1.0);
        let reference = rz_ry_rx(-1.3, 0.2, 0.1);
        let (best, p) = closest_signed_permutation(&r, &reference);
        let permuted = permute(&radii, p);
        assert!((best.determinant() - 1.0).abs() < 1e-12);
        // Brute force over all 48 signed permutations, proper ones only.
        let mut scores = Vec::new();
        for p in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
            for signs in 0..8 {
                let s = |i: usize| if signs >> i & 1 == 1 { -1.0 } else { 1.0 };
                let q = Matrix3::from_columns(&[r.column(p[0]) * s(0), r.column(p[1]) * s(1), r.column(p[2]) * s(2)]);
                if q.determinant() > 0.0 {
                    scores.push((reference.transpose() * q).trace());
                }
            }
        }
        assert_eq!(scores.len(), 24);
        let max = scores.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        assert!(((reference.transpose() * best).trace() - max).abs() < 1e-12);
        // Radii follow their axes: same inertia.
        let inertia = |rot: &Matrix3<f64>, rad: &Vector3<f64>| {
            (0..3).fold(Matrix3::zeros(), |acc, k| {
                acc + (Matrix3::identity() - rot.column(k) * rot.column(k).transpose()) * rad[k].powi(2)
            })
        };
        assert!((inertia(&best, &permuted) - inertia(&r, &radii)).norm() < 1e-12);
    }

    #[test]
    fn leg_angles_are_continuous_through_the_vertical() {
        // The leg tipping over the vertical in the x-z plane: theta goes past pi/2.
        let tilt = |d: &Vector3<f64>| d.xy().norm() / d.norm();
        let d0 = Vector3::new(0.03, 0.0, 1.0);
        let prev = leg_angles(&d0, tilt(&d0), None);
        assert!(prev.1.abs() < 1e-15 && !prev.2);
        let d = Vector3::new(-0.03, 0.0, 1.0);
        let (t, p, held) = leg_angles(&d, tilt(&d), Some(prev));
        assert!(
            t > PI / 2.0 && (t - (PI / 2.0 + 0.03f64.atan())).abs() < 1e-6 && p.abs() < 1e-12 && !held,
            "{t} {p}"
        );
        let (t0, p0, _) = leg_angles(&d, tilt(&d), None);
        assert!(t0 < PI / 2.0 && (p0 - PI).abs() < 1e-12);
        // Exactly vertical: phi is held.
        let (t, p, held) = leg_angles(&Vector3::new(0.0, 0.0, 2.0), 0.0, Some((1.5, 0.7, false)));
        assert!((t - PI / 2.0).abs() < 1e-15 && p == 0.7 && held);
    }

    #[test]
    fn phi_is_held_with_hysteresis_and_theta_stays_exact() {
        // Azimuth 0.7 held; the leg leans by 1.5e-2 the other way at azimuth 0.7 + pi - 0.3.
        let u = |a: f64, t: f64| Vector3::new(t * a.cos(), t * a.sin(), (1.0 - t * t).sqrt());
        let d = u(0.7 + PI - 0.3, 1.5e-2);
        // Held before: 1.5e-2 is under the release threshold, phi stays, theta passes pi/2.
        let (t, p, held) = leg_angles(&d, 1.5e-2, Some((PI / 2.0 - 1e-4, 0.7, true)));
        // Leaning away from the held azimuth: the exact elevation, past pi/2.
        assert!(held && p == 0.7 && (t - (PI - (1.0 - 1.5e-2f64.powi(2)).sqrt().asin())).abs() < 1e-12);
        // Not held before: 1.5e-2 is over the hold threshold, phi is exact (the branch past pi/2).
        let (t, p, held) = leg_angles(&d, 1.5e-2, Some((PI / 2.0 - 1e-2, 0.7, false)));
        assert!(!held && t > PI / 2.0, "{t}");
        let rebuilt = Vector3::new(t.cos() * p.cos(), t.cos() * p.sin(), t.sin());
        assert!((rebuilt - d).norm() < 1e-12);
        // Below the hold threshold: held.
        let (_, p, held) = leg_angles(&u(2.0, 9e-3), 9e-3, Some((PI / 2.0, 0.7, false)));
        assert!(held && p == 0.7);
    }

    #[test]
    fn bad_inputs_are_rejected() {
        let inertia = Matrix3::from_diagonal(&Vector3::new(5.0, 10.0, 13.0));
        let (com, cop, g) = (Vector3::new(0.0, 0.0, 1.0), Vector3::zeros(), Ground::default());
        let state =
            |m: f64,
             com: &Vector3<f64>,
             i: &Matrix3<f64>,
             k: Option<&Vector3<f64>>,
             cop: &Vector3<f64>,
             prev: Option<&RmpState>| { RmpState::from_centroidal(m, com, i, k, Some(cop), &g, prev) };
        let ok = state(5.0, &com, &inertia, None, &cop, None).unwrap();
        let bad_cop = Vector3::new(0.0, 0.0, 0.01);
        assert!(matches!(
            state(5.0, &com, &inertia, None, &bad_cop, None),
            Err(RmpError::InvalidInput(_))
        ));
        let nan = Vector3::new(f64::NAN, 0.0, 1.0);
        assert!(matches!(
            state(5.0, &nan, &inertia, None, &cop, None),
            Err(RmpError::InvalidInput(_))
        ));
        assert!(matches!(
            state(5.0, &com, &inertia, Some(&nan), &cop, None),
            Err(RmpError::InvalidInput(_))
        ));
        let mut bad_prev = ok;
        bad_prev.alpha = f64::NAN;
        assert!(matches!(
            state(5.0, &com, &inertia, None, &cop, Some(&bad_prev)),
            Err(RmpError::InvalidInput(_))
        ));
        let mut bad_prev = ok;
        bad_prev.theta = f64::NAN; // a NaN leg is only fine in flight
        assert!(matches!(
            state(5.0, &com, &inertia, None, &cop, Some(&bad_prev)),
            Err(RmpError::InvalidInput(_))
        ));
        bad_prev.flight = true;
        assert!(state(5.0, &com, &inertia, None, &cop, Some(&bad_prev)).is_ok());
        assert!(matches!(
            state(0.0, &com, &inertia, None, &cop, None),
            Err(RmpError::Undefined(_))
        ));
        let unphysical = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 13.0));
        assert!(matches!(
            state(5.0, &com, &unphysical, None, &cop, None),
            Err(RmpError::Undefined(_))
        ));
        // A rod: no angular velocity for a momentum about its axis.
        let rod = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0));
        assert!(state(5.0, &com, &rod, None, &cop, None).is_ok());
        assert!(matches!(
            state(5.0, &com, &rod, Some(&Vector3::z()), &cop, None),
            Err(RmpError::Undefined(_))
        ));
    }
}
