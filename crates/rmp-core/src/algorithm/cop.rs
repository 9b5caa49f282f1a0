//! The center of pressure (CoP) and the ground reaction (appendix 8.1),
//! generalized to any ground plane `n . x = h` and any gravity vector.
//!
//! With gravity and the ground reaction as the only external forces:
//!
//! - Newton: `f_r = dl/dt - M g = M (r_G'' - g)`;
//! - Euler about the CoM: `dk_G/dt = (r_P - r_G) x f_r + m_r`, with the
//!   reaction moment at the CoP `m_r = mu n` normal to the ground (that is what
//!   makes `r_P` the CoP) and `r_P` on the plane, `n . r_P = h`.
//!
//! Write `r_P = p0 + u` with `p0 = h n` (the plane's point nearest the world
//! origin) and `u . n = 0`, and `d = r_G - p0`. Then
//! `dk_G/dt + d x f_r = u x f_r + mu n`; crossing with `n` on the left kills
//! `mu n` and, by `n x (u x f) = u (n . f) - f (n . u)` with `n . u = 0`,
//!
//! ```text
//! r_P = h n + n x (dk_G/dt + (r_G - h n) x f_r) / (n . f_r)
//! n . m_r = n . (dk_G/dt + (r_G - r_P) x f_r)
//! ```
//!
//! For `h = 0` this is the chapter's formula (which needs neither `n || g`
//! nor anything else from the printed assumptions but the plane through the
//! origin). It requires `n . f_r > 0`: the ground pushes. Otherwise (flight,
//! or a reaction that would have to pull) no CoP exists and
//! [`RmpError::Undefined`] is returned; nothing here returns inf or NaN.

use nalgebra::{Matrix3, Vector3};

use super::centroidal_momentum::centroidal_pass;
use crate::spatial::{angular, linear, Wrench};
use crate::{GeneralizedAcceleration, Model, Result, RmpError, RobotState, Workspace};

/// `n . f_r` must exceed this fraction of `max(M |g|, |f_r|)` for a CoP to exist.
pub const FLIGHT_TOLERANCE: f64 = 1e-9;

/// Standard gravity (m/s^2) of [`Ground::default`].
pub const STANDARD_GRAVITY: f64 = 9.81;

/// The environment of the contact: gravity and the ground plane `n . x = height`
/// (world coordinates).
///
/// `normal` need not be unit length (the algorithms normalize it) but must be
/// finite and non-zero; it points out of the ground, into the half-space of
/// the robot. The default is `gravity = (0, 0, -9.81)`, `normal = z`,
/// `height = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    /// Gravity acceleration `g` (m/s^2), world coordinates.
    pub gravity: Vector3<f64>,
    /// Ground normal `n`, world coordinates (normalized by the algorithms).
    pub normal: Vector3<f64>,
    /// `h` in the plane equation `n . x = h` (m), with `n` normalized: the
    /// signed distance of the plane from the world origin along `n`.
    pub height: f64,
}

impl Default for Ground {
    fn default() -> Self {
        Self {
            gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
            normal: Vector3::z(),
            height: 0.0,
        }
    }
}

impl Ground {
    /// A horizontal ground `z = height` under standard gravity.
    pub fn flat(height: f64) -> Self {
        Self {
            height,
            ..Self::default()
        }
    }

    /// Checks the fields and returns the unit normal.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for non-finite fields or a zero normal.
    pub fn unit_normal(&self) -> Result<Vector3<f64>> {
        if self.gravity.iter().any(|x| !x.is_finite()) {
            return Err(RmpError::InvalidInput("ground: gravity is not finite".into()));
        }
        if !self.height.is_finite() {
            return Err(RmpError::InvalidInput("ground: height is not finite".into()));
        }
        let norm = self.normal.norm();
        if !norm.is_finite() || norm < 1e-12 {
            return Err(RmpError::InvalidInput(format!(
                "ground: the normal must be a finite non-zero vector, got ({}, {}, {})",
                self.normal.x, self.normal.y, self.normal.z
            )));
        }
        Ok(self.normal / norm)
    }

    /// The ground basis `[x_g, y_g, n]` (columns, a rotation): `x_g` is world
    /// x projected on the plane and normalized (world y instead when the normal
    /// is within 1e-6 of +-x), `y_g = n x x_g`. For the default ground it is
    /// the identity. The RMP's `phi`, `x_cop` and `y_cop` are measured in it.
    ///
    /// # Errors
    /// As [`Ground::unit_normal`].
    pub fn basis(&self) -> Result<Matrix3<f64>> {
        let n = self.unit_normal()?;
        let project = |e: Vector3<f64>| e - n * n.dot(&e);
        let mut x = project(Vector3::x());
        if x.norm() < 1e-6 {
            x = project(Vector3::y());
        }
        x /= x.norm();
        Ok(Matrix3::from_columns(&[x, n.cross(&x), n]))
    }
}

/// The ground reaction at the CoP (appendix 8.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactWrench {
    /// The CoP `r_P`, world coordinates, on the ground plane.
    pub cop: Vector3<f64>,
    /// The ground reaction force `f_r = M (r_G'' - g)`, world coordinates.
    pub force: Vector3<f64>,
    /// The normal component `n . m_r` of the reaction moment at the CoP (the
    /// tangential components are zero by definition of the CoP).
    pub normal_moment: f64,
}

impl ContactWrench {
    /// The CoP and reaction from the centroidal quantities: total mass `M`, CoM
    /// `r_G` and momentum rate `dh_G/dt = [dk_G/dt; dl/dt]` (world axes), see
    /// the module docs for the formulas.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for a bad ground or non-finite inputs;
    /// [`RmpError::Undefined`] when `n . f_r <= FLIGHT_TOLERANCE max(M |g|, |f_r|)`.
    ///
    /// # Example
    /// ```
    /// use nalgebra::Vector3;
    /// use rmp_core::algorithm::{ContactWrench, Ground};
    /// use rmp_core::Wrench;
    /// // Standing still: the CoP is under the CoM and the ground carries M g.
    /// let com = Vector3::new(0.1, -0.2, 0.9);
    /// let c = ContactWrench::from_centroidal(50.0, &com, &Wrench::zeros(), &Ground::default()).unwrap();
    /// assert!((c.cop - Vector3::new(0.1, -0.2, 0.0)).norm() < 1e-12);
    /// assert!((c.force.z - 50.0 * 9.81).abs() < 1e-9);
    /// ```
    pub fn from_centroidal(mass: f64, com: &Vector3<f64>, rate: &Wrench, ground: &Ground) -> Result<Self> {
        Self::from_centroidal_or_flight(mass, com, rate, ground)?.ok_or_else(|| {
            let force = linear(rate) - ground.gravity * mass;
            let pushing = ground.normal.normalize().dot(&force);
            RmpError::Undefined(format!(
                "no center of pressure: the normal ground reaction n . f_r = {pushing:.6e} N is not positive, \
                 the robot does not push on the ground (flight)"
            ))
        })
    }

    /// As [`ContactWrench::from_centroidal`], but flight (no CoP: `n . f_r`
    /// not above the tolerance) is `Ok(None)` rather than an error.
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] for a bad ground or non-finite inputs.
    pub fn from_centroidal_or_flight(
        mass: f64,
        com: &Vector3<f64>,
        rate: &Wrench,
        ground: &Ground,
    ) -> Result<Option<Self>> {
        let n = ground.unit_normal()?;
        if !mass.is_finite() || mass <= 0.0 {
            return Err(RmpError::InvalidInput(format!(
                "mass must be positive and finite, got {mass}"
            )));
        }
        if com.iter().chain(rate.iter()).any(|x| !x.is_finite()) {
            return Err(RmpError::InvalidInput("CoM or momentum rate is not finite".into()));
        }
        let (dk, dl) = (angular(rate), linear(rate));
        let force = dl - ground.gravity * mass;
        let pushing = n.dot(&force);
        let tolerance = FLIGHT_TOLERANCE * (mass * ground.gravity.norm()).max(force.norm());
        if pushing.is_nan() || pushing <= tolerance {
            return Ok(None);
        }
        let p0 = n * ground.height;
        let cop = p0 + n.cross(&(dk + (com - p0).cross(&force))) / pushing;
        let normal_moment = n.dot(&(dk + (com - cop).cross(&force)));
        Ok(Some(Self {
            cop,
            force,
            normal_moment,
        }))
    }
}

/// The CoP, ground reaction force `f_r = M (r_G'' - g)` and normal reaction
/// moment `n . m_r` (appendix 8.1, on the plane `n . x = h`, see the module
/// docs) at the robot's `state` `(q, T0, qdot, v0)` with `acceleration`
/// `(qddot, a0)`, `a0 = dv0/dt`.
///
/// # Errors
/// As [`centroidal_momentum_rate`](super::centroidal_momentum_rate);
/// [`RmpError::InvalidInput`] for a bad `ground`; [`RmpError::Undefined`]
/// when the robot does not push on the ground (`n . f_r <= 0`, flight).
///
/// # Example
/// ```
/// use rmp_core::algorithm::{center_of_mass, center_of_pressure, Ground};
/// use rmp_core::{GeneralizedAcceleration, Model, RobotState, Se3, Twist, Workspace};
/// let model = Model::humanoid();
/// let mut ws = Workspace::new(&model);
/// let z = vec![0.0; model.nq()];
/// let base = Se3::from_translation(nalgebra::Vector3::new(0.0, 0.0, 0.68));
/// let standing = RobotState { q: &z, base, qdot: &z, v0: Twist::zeros() };
/// let still = GeneralizedAcceleration { qddot: &z, a0: Twist::zeros() };
/// let c = center_of_pressure(&model, &mut ws, &standing, &still, &Ground::default()).unwrap();
/// let com = center_of_mass(&model, &mut ws, &z, &base).unwrap();
/// assert!((c.cop.xy() - com.xy()).norm() < 1e-12 && c.cop.z.abs() < 1e-12);
/// ```
pub fn center_of_pressure(
    model: &Model,
    ws: &mut Workspace,
    state: &RobotState<'_>,
    acceleration: &GeneralizedAcceleration<'_>,
    ground: &Ground,
) -> Result<ContactWrench> {
    ground.unit_normal()?;
    let c = centroidal_pass(model, ws, state, Some(acceleration))?;
    ContactWrench::from_centroidal(c.mass, &c.com, &c.rate, ground)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_ground_basis_is_the_identity() {
        assert_eq!(Ground::default().basis().unwrap(), Matrix3::identity());
    }

    #[test]
    fn a_ground_basis_is_a_rotation_with_the_normal_last() {
        for normal in [
            Vector3::new(0.3, -0.2, 1.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, -2.0, 0.1),
        ] {
            let b = Ground {
                normal,
                ..Ground::default()
            }
            .basis()
            .unwrap();
            assert!((b.transpose() * b - Matrix3::identity()).norm() < 1e-14);
            assert!((b.determinant() - 1.0).abs() < 1e-14);
            assert!((b.column(2) - normal.normalize()).norm() < 1e-15);
        }
        // x_g lies in the plane spanned by world x and n.
        let n = Vector3::new(0.3, -0.2, 1.0).normalize();
        let b = Ground {
            normal: n,
            ..Ground::default()
        }
        .basis()
        .unwrap();
        assert!(b.column(0).dot(&n.cross(&Vector3::x())).abs() < 1e-15);
        assert!(b.column(0).x > 0.0);
    }

    #[test]
    fn bad_grounds_are_rejected() {
        for g in [
            Ground {
                normal: Vector3::zeros(),
                ..Ground::default()
            },
            Ground {
                normal: Vector3::new(f64::NAN, 0.0, 1.0),
                ..Ground::default()
            },
            Ground {
                gravity: Vector3::new(0.0, 0.0, f64::INFINITY),
                ..Ground::default()
            },
            Ground {
                height: f64::NAN,
                ..Ground::default()
            },
        ] {
            assert!(matches!(g.unit_normal(), Err(RmpError::InvalidInput(_))), "{g:?}");
            assert!(matches!(
                ContactWrench::from_centroidal(1.0, &Vector3::zeros(), &Wrench::zeros(), &g),
                Err(RmpError::InvalidInput(_))
            ));
        }
    }

    #[test]
    fn the_cop_solves_the_moment_balance() {
        // dk_G = (r_P - r_G) x f_r + mu n, with r_P on a tilted, offset plane.
        let ground = Ground {
            gravity: Vector3::new(0.5, -0.3, -9.7),
            normal: Vector3::new(0.2, 0.1, 1.0),
            height: 0.3,
        };
        let com = Vector3::new(0.4, -0.7, 1.1);
        let rate = Wrench::new(3.0, -2.0, 1.5, 20.0, -10.0, 40.0);
        let c = ContactWrench::from_centroidal(30.0, &com, &rate, &ground).unwrap();
        let n = ground.normal.normalize();
        assert!((n.dot(&c.cop) - ground.height).abs() < 1e-14);
        assert!((c.force - (linear(&rate) - 30.0 * ground.gravity)).norm() < 1e-12);
        let balance = (c.cop - com).cross(&c.force) + n * c.normal_moment;
        assert!(
            (balance - angular(&rate)).norm() < 1e-11,
            "{balance} vs {}",
            angular(&rate)
        );
    }

    #[test]
    fn no_cop_without_a_push() {
        let g = Ground::default();
        let com = Vector3::new(0.0, 0.0, 1.0);
        let m = 10.0;
        // Free fall (dl = M g), and accelerating downwards faster than g.
        for dl_z in [-9.81 * m, -12.0 * m, -9.81 * m * (1.0 - 1e-12)] {
            let rate = Wrench::new(0.1, 0.0, 0.0, 0.0, 0.0, dl_z);
            match ContactWrench::from_centroidal(m, &com, &rate, &g) {
                Err(RmpError::Undefined(msg)) => {
                    assert!(msg.contains("does not push on the ground"), "{msg}")
                }
                other => panic!("expected Undefined, got {other:?}"),
            }
        }
        assert!(ContactWrench::from_centroidal(m, &com, &Wrench::new(0.0, 0.0, 0.0, 0.0, 0.0, -9.0 * m), &g).is_ok());
    }
}
