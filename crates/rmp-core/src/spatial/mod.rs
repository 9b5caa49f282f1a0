//! SE(3) Lie-group algebra (chapter section 2.1, eqs. 1-5) and spatial inertia
//! (section 2.2, eqs. 6-11).
//!
//! Twists and wrenches are **angular-first**: a twist is `v = [omega; v]`, a
//! wrench `f = [m; f]`, as in the chapter.

mod inertia;
mod se3;

pub use inertia::SpatialInertia;
pub(crate) use inertia::{check_finite_mass, rotational_inertia_violation};
pub use se3::{Se3, RIGIDITY_TOLERANCE};

use nalgebra::{Matrix3, Matrix4, Matrix6, Vector3, Vector6};

/// A twist `[omega; v]` in se(3), angular-first.
pub type Twist = Vector6<f64>;
/// A wrench `[m; f]` in se*(3), angular-first.
pub type Wrench = Vector6<f64>;
/// The strung-out 9-vector of eq. 24: `(Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m cx, m cy, m cz)`.
pub type Vector9 = nalgebra::SVector<f64, 9>;
/// A `9 x k` matrix whose columns are strung-out 9-vectors (eq. 24), e.g. the
/// CRB inertia Jacobian.
pub type Matrix9xX = nalgebra::OMatrix<f64, nalgebra::U9, nalgebra::Dyn>;

/// Below this rotation angle (rad) the exp/log maps use Taylor expansions.
const SMALL_ANGLE: f64 = 1e-3;

/// The skew-symmetric matrix `S(w)` of eq. 2, so that `S(w) v = w x v`.
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// let (w, v) = (Vector3::new(1.0, 2.0, 3.0), Vector3::new(-1.0, 0.5, 2.0));
/// assert!((rmp_core::spatial::skew(&w) * v - w.cross(&v)).norm() < 1e-15);
/// ```
#[inline]
pub fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// The vector of a skew-symmetric matrix (inverse of [`skew`]); uses the
/// antisymmetric part, so it is exact for any input's skew component.
#[inline]
pub fn unskew(m: &Matrix3<f64>) -> Vector3<f64> {
    0.5 * Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)])
}

/// The 4x4 matrix form `v^` of a twist (eq. 1): `[[S(omega), v], [0, 0]]`.
pub fn hat(v: &Twist) -> Matrix4<f64> {
    let mut m = Matrix4::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&skew(&v.xyz()));
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&linear(v));
    m
}

/// The twist of a 4x4 se(3) matrix (inverse of [`hat`]).
pub fn vee(m: &Matrix4<f64>) -> Twist {
    let w = unskew(&m.fixed_view::<3, 3>(0, 0).into_owned());
    Twist::new(w.x, w.y, w.z, m[(0, 3)], m[(1, 3)], m[(2, 3)])
}

/// The angular part `omega` of a twist (or the moment `m` of a wrench).
#[inline]
pub fn angular(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[0], v[1], v[2])
}

/// The linear part `v` of a twist (or the force `f` of a wrench).
#[inline]
pub fn linear(v: &Vector6<f64>) -> Vector3<f64> {
    Vector3::new(v[3], v[4], v[5])
}

/// Stacks an angular and a linear part into a 6-vector.
#[inline]
pub fn stack(angular: &Vector3<f64>, linear: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(angular.x, angular.y, angular.z, linear.x, linear.y, linear.z)
}

/// The Lie bracket matrix `ad_v` of eq. 4: `ad_{v1} v2 = [[S(w1), 0], [S(v1), S(w1)]] v2`.
pub fn ad(v: &Twist) -> Matrix6<f64> {
    let sw = skew(&angular(v));
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&sw);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&sw);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(&linear(v)));
    m
}

/// The dual Lie bracket `ad*_v = ad_v^T` of eq. 5, acting on wrenches.
pub fn ad_dual(v: &Twist) -> Matrix6<f64> {
    ad(v).transpose()
}

/// `ad_{v1} v2` without forming the matrix: `[w1 x w2; v1 x w2 + w1 x v2]`.
#[inline]
pub fn ad_apply(v1: &Twist, v2: &Twist) -> Twist {
    let (w1, l1, w2, l2) = (angular(v1), linear(v1), angular(v2), linear(v2));
    stack(&w1.cross(&w2), &(l1.cross(&w2) + w1.cross(&l2)))
}

/// The SO(3) exponential (Rodrigues' formula) of a rotation vector `w`.
pub fn exp_so3(w: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = w.norm_squared();
    let theta = theta2.sqrt();
    let (a, b) = if theta < SMALL_ANGLE {
        (1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0)
    } else {
        (theta.sin() / theta, one_minus_cos(theta) / theta2)
    };
    let s = skew(w);
    Matrix3::identity() + a * s + b * s * s
}

/// `1 - cos(theta)` without cancellation: `2 sin^2(theta / 2)`.
#[inline]
fn one_minus_cos(theta: f64) -> f64 {
    let s = (0.5 * theta).sin();
    2.0 * s * s
}

/// The SO(3) logarithm: the rotation vector `w` (|w| in [0, pi]) with
/// `exp_so3(w) = r`. Accurate near the identity and near a rotation of pi.
pub fn log_so3(r: &Matrix3<f64>) -> Vector3<f64> {
    let axis_sin = unskew(r); // sin(theta) * u
    let sin_theta = axis_sin.norm();
    let cos_theta = 0.5 * (r.trace() - 1.0);
    let theta = sin_theta.atan2(cos_theta);
    if theta < SMALL_ANGLE {
        return axis_sin * (1.0 + theta * theta / 6.0);
    }
    if cos_theta > -0.9 {
        return axis_sin * (theta / sin_theta);
    }
    // Near pi: u u^T = (sym(R) - cos I) / (1 - cos); take the best-conditioned column.
    let sym = 0.5 * (r + r.transpose()) - cos_theta * Matrix3::identity();
    let k = (0..3).max_by(|&i, &j| sym[(i, i)].total_cmp(&sym[(j, j)])).unwrap_or(0);
    let mut u = sym.column(k).into_owned();
    u /= u.norm();
    if u.dot(&axis_sin) < 0.0 {
        u = -u;
    }
    u * theta
}

/// `V(w)` such that the translation of `exp([w; v])` is `V v`.
fn left_jacobian_so3(w: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = w.norm_squared();
    let theta = theta2.sqrt();
    let (b, c) = if theta < SMALL_ANGLE {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        (one_minus_cos(theta) / theta2, (theta - theta.sin()) / (theta2 * theta))
    };
    let s = skew(w);
    Matrix3::identity() + b * s + c * s * s
}

/// `V(w)^-1`, the inverse of [`left_jacobian_so3`], in closed form.
fn left_jacobian_so3_inverse(w: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = w.norm_squared();
    let theta = theta2.sqrt();
    let c = if theta < SMALL_ANGLE {
        1.0 / 12.0 + theta2 / 720.0
    } else {
        (1.0 - 0.5 * theta / (0.5 * theta).tan()) / theta2
    };
    let s = skew(w);
    Matrix3::identity() - 0.5 * s + c * s * s
}

/// The SE(3) exponential of a twist `[w; v]` in closed form (Murray, Li & Sastry).
///
/// # Example
/// ```
/// use rmp_core::spatial::{exp_se3, log_se3, Twist};
/// let xi = Twist::new(0.3, -0.2, 3.1, 1.0, 2.0, -0.5);
/// assert!((log_se3(&exp_se3(&xi)) - xi).norm() < 1e-12);
/// ```
pub fn exp_se3(xi: &Twist) -> Se3 {
    let w = angular(xi);
    Se3::new(exp_so3(&w), left_jacobian_so3(&w) * linear(xi))
}

/// The SE(3) logarithm: the twist `[w; v]` with `|w| <= pi` and `exp_se3 = t`.
pub fn log_se3(t: &Se3) -> Twist {
    let w = log_so3(&t.rotation);
    stack(&w, &(left_jacobian_so3_inverse(&w) * t.translation))
}

#[cfg(test)]
mod tests;
