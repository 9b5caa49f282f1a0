//! `rmp.RmpState`: the 11 RMP coordinates of Table 1 at one instant.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use rmp_core::algorithm::rmp_state::{RmpState, COORDINATE_NAMES};

use crate::convert::{to_numpy1, to_numpy2};

/// The RMP of a robot at one instant (Table 1, 3D), from :meth:`Model.rmp_state`.
///
/// ``CoM = CoP + leg_length (cos(theta) cos(phi), cos(theta) sin(phi), sin(theta))``
/// in the ground basis (world axes on the default ground), and the centroidal
/// inertia is that of three pairs of point masses ``M/6`` at ``+-r_k`` along
/// the columns of ``rotation = Rz(alpha) Ry(beta) Rx(gamma)``:
/// ``sigma_i = (M/3)(r_j^2 + r_k^2)``. The equimomental ellipsoid's semi-axes
/// are ``sqrt(5/3) radii``.
///
/// Axis order and signs: the signed permutation of the principal axes closest
/// to the previous state's rotation (pass ``previous``: no flips or swaps
/// along a trajectory), else closest to the world axes (an upright robot gets
/// ``rotation`` near the identity, ``r3`` along its vertical). Angles are
/// unwrapped to stay continuous with ``previous``; the quaternion keeps its
/// sign. With two principal moments within ``1e-9`` (relative, see
/// :attr:`moment_gap`) their axes are taken, in their plane, closest to the
/// previous ones.
///
/// Near upright (``theta = pi/2``, where ``phi`` is undefined) use
/// :attr:`tilt`, smooth there; ``phi`` is held at its previous value while the
/// tilt norm is below ``0.01`` (released above ``0.02``; :attr:`phi_held`),
/// and ``theta`` stays the exact elevation, past ``pi/2`` when the leg leans
/// away from the held azimuth.
///
/// In flight (no CoP), :attr:`flight` is true and the CoP and leg fields are
/// NaN.
#[pyclass(module = "rmp", name = "RmpState", frozen)]
pub struct PyRmpState {
    pub inner: RmpState,
}

#[pymethods]
impl PyRmpState {
    /// Names of :attr:`coordinates`, in Table 1 order.
    #[classattr]
    fn coordinate_names() -> Vec<&'static str> {
        COORDINATE_NAMES.to_vec()
    }

    /// The 11 generalized coordinates of Table 1, shape ``(11,)``:
    /// ``(r1, r2, r3, alpha, beta, gamma, r_l, theta, phi, x_cop, y_cop)``.
    #[getter]
    fn coordinates<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, &self.inner.coordinates())
    }
    /// Total mass ``M`` (kg).
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass
    }
    /// CoM, world coordinates, shape ``(3,)``.
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.com.as_slice())
    }
    /// CoP on the ground, world coordinates, shape ``(3,)``.
    #[getter]
    fn cop<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.cop.as_slice())
    }
    /// ``(r1, r2, r3)``: radial distances of the point-mass pairs along the columns of :attr:`rotation`.
    #[getter]
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.radii.as_slice())
    }
    /// Equimomental ellipsoid semi-axes along the columns of :attr:`rotation`, ``sqrt(5/3) radii`` (eq. 18).
    #[getter]
    fn semi_axes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.semi_axes.as_slice())
    }
    /// The principal axes as columns of a rotation, world coordinates, 3x3.
    #[getter]
    fn rotation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy2(py, &self.inner.rotation)
    }
    /// Z-Y-X Euler angle about world z (rad).
    #[getter]
    fn alpha(&self) -> f64 {
        self.inner.alpha
    }
    /// Z-Y-X Euler angle about the intermediate y (rad).
    #[getter]
    fn beta(&self) -> f64 {
        self.inner.beta
    }
    /// Z-Y-X Euler angle about the body x (rad).
    #[getter]
    fn gamma(&self) -> f64 {
        self.inner.gamma
    }
    /// Leg length ``|CoM - CoP|`` (m); NaN in flight.
    #[getter]
    fn leg_length(&self) -> f64 {
        self.inner.leg_length
    }
    /// Leg elevation above the ground plane (rad).
    #[getter]
    fn theta(&self) -> f64 {
        self.inner.theta
    }
    /// Leg azimuth about the ground normal, from the ground's x axis (rad).
    #[getter]
    fn phi(&self) -> f64 {
        self.inner.phi
    }
    /// CoP along the ground's x axis (m).
    #[getter]
    fn x_cop(&self) -> f64 {
        self.inner.x_cop
    }
    /// CoP along the ground's y axis (m).
    #[getter]
    fn y_cop(&self) -> f64 {
        self.inner.y_cop
    }
    /// The principal axes as a unit quaternion ``(x, y, z, w)``, shape ``(4,)``;
    /// its sign is continuous with ``previous`` (else ``w >= 0``).
    #[getter]
    fn quaternion<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.quaternion.coords.as_slice())
    }
    /// The tilt chart: the unit leg vector's components along the ground's x
    /// and y axes, ``(cos(theta) cos(phi), cos(theta) sin(phi))``, shape
    /// ``(2,)``; exact and smooth through upright (NaN in flight).
    #[getter]
    fn tilt<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.tilt.as_slice())
    }
    /// Whether ``phi`` is held at the previous value (the leg near the normal).
    #[getter]
    fn phi_held(&self) -> bool {
        self.inner.phi_held
    }
    /// The smallest relative gap between the principal moments,
    /// ``min |sigma_i - sigma_j| / max sigma``: when small the axes are poorly
    /// determined in the plane of the close pair.
    #[getter]
    fn moment_gap(&self) -> f64 {
        self.inner.moment_gap
    }
    /// No CoP (flight): the CoP and leg fields are NaN.
    #[getter]
    fn flight(&self) -> bool {
        self.inner.flight
    }
    /// Centroidal angular momentum ``k_G`` (world axes), shape ``(3,)``, when
    /// ``qd`` was given, else ``None``.
    #[getter]
    fn angular_momentum<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.angular_momentum.map(|k| to_numpy1(py, k.as_slice()))
    }
    /// ``omega = I_G^-1 k_G`` (world axes, rad/s), shape ``(3,)``: the angular
    /// velocity giving the RMP the robot's angular momentum, when ``qd`` was
    /// given, else ``None``.
    #[getter]
    fn angular_velocity<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.inner.angular_velocity.map(|w| to_numpy1(py, w.as_slice()))
    }
    /// The ground basis ``[x_g, y_g, n]`` (columns) of the leg angles and CoP coordinates.
    #[getter]
    fn ground_basis<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy2(py, &self.inner.ground_basis)
    }
    /// The centroidal rotational inertia of the six point masses (equal to the robot's), 3x3.
    fn centroidal_inertia<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        to_numpy2(py, &self.inner.centroidal_inertia())
    }

    fn __repr__(&self) -> String {
        let c = self.inner.coordinates();
        let body = COORDINATE_NAMES
            .iter()
            .zip(c.iter())
            .map(|(n, v)| format!("{n}={v:.4}"))
            .collect::<Vec<_>>()
            .join(", ");
        if self.inner.flight {
            format!("rmp.RmpState(flight, {body})")
        } else {
            format!("rmp.RmpState({body})")
        }
    }
}
