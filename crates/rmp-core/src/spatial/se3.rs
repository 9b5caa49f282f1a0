//! Rigid transforms `T = (R, p)` in SE(3) and their adjoint maps (eq. 3).

use nalgebra::{Matrix3, Matrix4, Matrix6, Rotation3, UnitQuaternion, Vector3};

use super::{angular, linear, skew, stack, Twist, Wrench};
use crate::{Result, RmpError};

/// Tolerance on `R^T R = 1` and `det R = 1` when a transform comes from outside.
pub const RIGIDITY_TOLERANCE: f64 = 1e-6;

/// A rigid transform `T = (R, p)` mapping coordinates in a child frame to a
/// parent frame: `x_parent = R x_child + p`. Name values `parent_from_child`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se3 {
    /// Rotation `R` (orthonormal, det +1).
    pub rotation: Matrix3<f64>,
    /// Translation `p`.
    pub translation: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// `T = (R, p)`; the caller guarantees that `R` is a rotation.
    #[inline]
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self { rotation, translation }
    }

    /// The identity transform.
    #[inline]
    pub fn identity() -> Self {
        Self::new(Matrix3::identity(), Vector3::zeros())
    }

    /// A pure translation.
    #[inline]
    pub fn from_translation(p: Vector3<f64>) -> Self {
        Self::new(Matrix3::identity(), p)
    }

    /// URDF `<origin xyz rpy>`: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let r = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        Self::new(*r.matrix(), Vector3::from(xyz))
    }

    /// A transform from a unit quaternion (normalized here) and a translation.
    pub fn from_quaternion(q: &UnitQuaternion<f64>, p: Vector3<f64>) -> Self {
        Self::new(*q.to_rotation_matrix().matrix(), p)
    }

    /// Validates a 4x4 homogeneous matrix from outside: finite, last row
    /// `[0 0 0 1]`, `R^T R = 1` and `det R = +1` within [`RIGIDITY_TOLERANCE`].
    ///
    /// # Errors
    /// [`RmpError::InvalidInput`] naming what is wrong.
    pub fn from_matrix(m: &Matrix4<f64>) -> Result<Self> {
        if m.iter().any(|x| !x.is_finite()) {
            return Err(RmpError::InvalidInput("transform contains NaN or inf".into()));
        }
        let last = m.fixed_view::<1, 4>(3, 0);
        if (last[0].abs() + last[1].abs() + last[2].abs() + (last[3] - 1.0).abs()) > RIGIDITY_TOLERANCE {
            return Err(RmpError::InvalidInput(
                "transform's last row must be [0, 0, 0, 1]".into(),
            ));
        }
        let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
        let orth = (r.transpose() * r - Matrix3::identity()).abs().max();
        if orth > RIGIDITY_TOLERANCE || (r.determinant() - 1.0).abs() > RIGIDITY_TOLERANCE {
            return Err(RmpError::InvalidInput(format!(
                "transform is not rigid: |R^T R - 1| = {orth:.3e}, det R = {:.6}",
                r.determinant()
            )));
        }
        Ok(Self::new(r, m.fixed_view::<3, 1>(0, 3).into_owned()))
    }

    /// The 4x4 homogeneous matrix.
    pub fn to_matrix(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }

    /// `T^-1 = (R^T, -R^T p)`.
    #[inline]
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Self::new(rt, -(rt * self.translation))
    }

    /// Composition `self * other`.
    #[inline]
    pub fn compose(&self, other: &Self) -> Self {
        Self::new(
            self.rotation * other.rotation,
            self.rotation * other.translation + self.translation,
        )
    }

    /// `self^-1 * other` without forming the inverse.
    #[inline]
    pub fn inverse_compose(&self, other: &Self) -> Self {
        let rt = self.rotation.transpose();
        Self::new(rt * other.rotation, rt * (other.translation - self.translation))
    }

    /// Maps a point: `R x + p`.
    #[inline]
    pub fn transform_point(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * x + self.translation
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.rotation
            .iter()
            .chain(self.translation.iter())
            .all(|x| x.is_finite())
    }

    /// The adjoint matrix `Ad_T = [[R, 0], [S(p) R, R]]` of eq. 3.
    pub fn adjoint(&self) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rotation);
        m.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(skew(&self.translation) * self.rotation));
        m
    }

    /// The dual adjoint `Ad*_T = Ad_T^T` of eq. 5.
    pub fn adjoint_dual(&self) -> Matrix6<f64> {
        self.adjoint().transpose()
    }

    /// `Ad_T v` without forming the matrix: `[R w; p x (R w) + R v]`.
    #[inline]
    pub fn act_twist(&self, v: &Twist) -> Twist {
        let rw = self.rotation * angular(v);
        stack(&rw, &(self.translation.cross(&rw) + self.rotation * linear(v)))
    }

    /// `Ad_{T^-1} v`, the twist expressed in the child frame.
    #[inline]
    pub fn inverse_act_twist(&self, v: &Twist) -> Twist {
        let rt = self.rotation.transpose();
        let w = angular(v);
        stack(&(rt * w), &(rt * (linear(v) - self.translation.cross(&w))))
    }

    /// `Ad*_{T^-1} f`: a wrench in the child frame expressed in the parent frame
    /// (footnote 4): `[R m + p x (R f); R f]`.
    #[inline]
    pub fn act_wrench(&self, f: &Wrench) -> Wrench {
        let rf = self.rotation * linear(f);
        stack(&(self.rotation * angular(f) + self.translation.cross(&rf)), &rf)
    }
}

impl std::ops::Mul for Se3 {
    type Output = Se3;
    #[inline]
    fn mul(self, rhs: Se3) -> Se3 {
        self.compose(&rhs)
    }
}
