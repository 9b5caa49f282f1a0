//! Spatial inertia of a rigid body (chapter section 2.2, eqs. 6-11).

use nalgebra::{Matrix3, Matrix6, SymmetricEigen, Vector3};

use super::{angular, linear, skew, stack, Se3, Twist, Wrench};
use crate::{Result, RmpError};

/// Relative tolerance of the physical-consistency checks.
const PHYSICAL_TOLERANCE: f64 = 1e-9;

/// The spatial inertia of eq. 9 about a frame's origin, along its axes:
/// `I = [[Ibar, m S(c)], [-m S(c), m 1]]`, stored as mass `m`, first moment
/// `h = m c` and rotational inertia `Ibar` about the frame origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpatialInertia {
    /// Mass `m`.
    pub mass: f64,
    /// First moment of mass `h = m c` (`c` is the CoM in this frame).
    pub first_moment: Vector3<f64>,
    /// Rotational inertia `Ibar` about the frame origin (not about the CoM).
    pub rotational: Matrix3<f64>,
}

impl Default for SpatialInertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl SpatialInertia {
    /// The inertia of nothing.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            first_moment: Vector3::zeros(),
            rotational: Matrix3::zeros(),
        }
    }

    /// From mass, CoM `c` and rotational inertia `I_com` about the CoM (same axes):
    /// `Ibar = I_com - m S(c)^2` (eq. 9 with `R = 1`).
    pub fn from_com(mass: f64, com: Vector3<f64>, inertia_at_com: Matrix3<f64>) -> Self {
        let s = skew(&com);
        Self {
            mass,
            first_moment: mass * com,
            rotational: inertia_at_com - mass * s * s,
        }
    }

    /// Like [`SpatialInertia::from_com`] but first checks that the parameters are
    /// physical: finite, `m >= 0`, `I_com` symmetric positive semi-definite with
    /// principal moments satisfying the triangle inequality.
    ///
    /// # Errors
    /// [`RmpError::NonPhysicalInertia`] describing the violated condition.
    pub fn from_com_checked(mass: f64, com: Vector3<f64>, inertia_at_com: Matrix3<f64>) -> Result<Self> {
        check_physical(mass, &com, &inertia_at_com)?;
        Ok(Self::from_com(mass, com, inertia_at_com))
    }

    /// The CoM `c = h / m` (the origin when massless).
    pub fn com(&self) -> Vector3<f64> {
        if self.mass > 0.0 {
            self.first_moment / self.mass
        } else {
            Vector3::zeros()
        }
    }

    /// The rotational inertia about the CoM: `Ibar + m S(c)^2`.
    pub fn rotational_at_com(&self) -> Matrix3<f64> {
        if self.mass > 0.0 {
            let s = skew(&self.first_moment);
            self.rotational + s * s / self.mass
        } else {
            self.rotational
        }
    }

    /// The 6x6 matrix of eq. 9.
    pub fn matrix(&self) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        let sh = skew(&self.first_moment);
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotational);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&sh);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-sh));
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(self.mass * Matrix3::identity()));
        m
    }

    /// Expresses this inertia (given in frame `b`) in frame `a`, where
    /// `a_from_b = (R, p)`: `Ad*_{T^-1} I Ad_{T^-1}` of eq. 10, in closed form
    /// `h' = R h + m p`, `Ibar' = R Ibar R^T - S(p) S(R h) - S(R h) S(p) - m S(p)^2`.
    ///
    /// Evaluated as `Ibar' = R Ibar R^T + 2 (p . u) 1 - (p u^T + u p^T)` with
    /// `u = R h + m p / 2` (from `S(a) S(b) = b a^T - (a . b) 1`), on the six
    /// entries of the symmetric result (`Ibar` is symmetric).
    #[inline(always)]
    pub fn transformed(&self, a_from_b: &Se3) -> Self {
        let (r, p, m) = (&a_from_b.rotation, &a_from_b.translation, self.mass);
        let rh = r * self.first_moment;
        let u = rh + p * (0.5 * m);
        let diag = 2.0 * p.dot(&u);
        let ri = r * self.rotational;
        let e = |i: usize, j: usize| {
            ri[(i, 0)] * r[(j, 0)] + ri[(i, 1)] * r[(j, 1)] + ri[(i, 2)] * r[(j, 2)] - (p[i] * u[j] + u[i] * p[j])
        };
        let (xx, yy, zz) = (e(0, 0) + diag, e(1, 1) + diag, e(2, 2) + diag);
        let (xy, xz, yz) = (e(0, 1), e(0, 2), e(1, 2));
        Self {
            mass: m,
            first_moment: rh + p * m,
            rotational: Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz),
        }
    }

    /// The same inertia about `point` (given in this frame), axes unchanged.
    pub fn about_point(&self, point: &Vector3<f64>) -> Self {
        self.transformed(&Se3::from_translation(-point))
    }

    /// Spatial momentum `h = I v` of eq. 11: `[Ibar w + h x v; m v - h x w]`.
    #[inline]
    pub fn momentum(&self, v: &Twist) -> Wrench {
        let (w, lin) = (angular(v), linear(v));
        stack(
            &(self.rotational * w + self.first_moment.cross(&lin)),
            &(self.mass * lin - self.first_moment.cross(&w)),
        )
    }

    /// Kinetic energy `1/2 v^T I v` (eqs. 7-8).
    pub fn kinetic_energy(&self, v: &Twist) -> f64 {
        0.5 * v.dot(&self.momentum(v))
    }

    /// The strung-out 9-vector of eq. 24:
    /// `(Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m cx, m cy, m cz)`.
    pub fn strung_out(&self) -> nalgebra::SVector<f64, 9> {
        let i = &self.rotational;
        let h = &self.first_moment;
        nalgebra::SVector::<f64, 9>::from_column_slice(&[
            i[(0, 0)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 1)],
            i[(1, 2)],
            i[(2, 2)],
            h.x,
            h.y,
            h.z,
        ])
    }
}

impl std::ops::Add for SpatialInertia {
    type Output = SpatialInertia;
    fn add(self, rhs: Self) -> Self {
        Self {
            mass: self.mass + rhs.mass,
            first_moment: self.first_moment + rhs.first_moment,
            rotational: self.rotational + rhs.rotational,
        }
    }
}

impl std::ops::AddAssign for SpatialInertia {
    fn add_assign(&mut self, rhs: Self) {
        self.mass += rhs.mass;
        self.first_moment += rhs.first_moment;
        self.rotational += rhs.rotational;
    }
}

/// Checks that `(m, c, I_com)` describe a physical rigid body.
fn check_physical(mass: f64, com: &Vector3<f64>, i: &Matrix3<f64>) -> Result<()> {
    check_finite_mass(mass, com, i)?;
    let scale = i.abs().max().max(f64::MIN_POSITIVE);
    if (i - i.transpose()).abs().max() > PHYSICAL_TOLERANCE * scale {
        return Err(RmpError::NonPhysicalInertia("inertia matrix is not symmetric".into()));
    }
    match rotational_inertia_violation(i) {
        Some(msg) => Err(RmpError::NonPhysicalInertia(msg)),
        None => Ok(()),
    }
}

/// The conditions no rigid-body computation can do without: finite numbers and
/// `m >= 0`.
///
/// # Errors
/// [`RmpError::NonPhysicalInertia`] naming the violated condition.
pub(crate) fn check_finite_mass(mass: f64, com: &Vector3<f64>, i: &Matrix3<f64>) -> Result<()> {
    let bad = |msg: String| Err(RmpError::NonPhysicalInertia(msg));
    if !mass.is_finite() || com.iter().any(|x| !x.is_finite()) || i.iter().any(|x| !x.is_finite()) {
        return bad("mass, center of mass and inertia must be finite numbers".into());
    }
    if mass < 0.0 {
        return bad(format!("mass {mass} is negative"));
    }
    Ok(())
}

/// Why a symmetric rotational inertia about the CoM is not that of a rigid
/// body, if it is not: its principal moments `sigma_1 <= sigma_2 <= sigma_3`
/// must be `>= 0` (positive semi-definite) and satisfy the triangle inequality
/// `sigma_1 + sigma_2 >= sigma_3` (each `sigma_k = sum m (r_i^2 + r_j^2)`),
/// both to a relative tolerance of 1e-9 of the largest entry.
pub(crate) fn rotational_inertia_violation(i: &Matrix3<f64>) -> Option<String> {
    let scale = i.abs().max().max(f64::MIN_POSITIVE);
    let mut sigma = SymmetricEigen::new(*i).eigenvalues;
    sigma.as_mut_slice().sort_by(f64::total_cmp);
    let tol = PHYSICAL_TOLERANCE * scale;
    if sigma[0] < -tol {
        return Some(format!(
            "inertia matrix is not positive semi-definite (principal moments {:.6e}, {:.6e}, {:.6e})",
            sigma[0], sigma[1], sigma[2]
        ));
    }
    if sigma[0] + sigma[1] < sigma[2] - tol {
        return Some(format!(
            "principal moments {:.6e}, {:.6e}, {:.6e} violate the triangle inequality",
            sigma[0], sigma[1], sigma[2]
        ));
    }
    None
}
