//! `rmp.control.Lipm` and `ReactionMass`: the reaction mass as a flywheel
//! of `rmp_control::flywheel` (how far beyond the support its turning lets
//! the capture point lie).

use pyo3::prelude::*;
use rmp_control::flywheel::{Lipm, ReactionMass};

use crate::control_config::config_to_py;
use crate::convert::finite_scalar;

/// The LIPM of a standing robot.
///
/// Args:
///     mass: the robot's mass ``M`` (kg, > 0).
///     omega0: ``sqrt(g / z)`` (1/s, > 0), ``z`` the CoM height above the CoP.
///     gravity: ``g`` (m/s^2, > 0).
#[pyclass(module = "rmp.control", name = "Lipm", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyLipm {
    pub inner: Lipm,
}

#[pymethods]
impl PyLipm {
    #[new]
    #[pyo3(signature = (mass, omega0, gravity = 9.81))]
    fn new(mass: f64, omega0: f64, gravity: f64) -> PyResult<Self> {
        let inner = Lipm { mass, omega0, gravity };
        inner.validate().map_err(config_to_py)?;
        Ok(Self { inner })
    }

    /// ``M`` (kg).
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass
    }

    /// ``omega0`` (1/s).
    #[getter]
    fn omega0(&self) -> f64 {
        self.inner.omega0
    }

    /// ``g`` (m/s^2).
    #[getter]
    fn gravity(&self) -> f64 {
        self.inner.gravity
    }

    fn __repr__(&self) -> String {
        let Lipm { mass, omega0, gravity } = self.inner;
        format!("Lipm(mass={mass}, omega0={omega0}, gravity={gravity})")
    }
}

/// What the reaction mass can do about one horizontal axis: the flywheel
/// LIPM ``xi' = omega0 (xi - p - L' / (M g))``, ``L = k_G . a``, with
/// ``|L'| <= max_torque`` and ``|int L dt| <= angular_budget``.
///
/// Args:
///     max_torque: the largest rate of ``k_G . a``, ``tau`` (N m, > 0),
///         e.g. the hips' effort limits.
///     angular_budget: the largest angular displacement ``H = int k_G . a
///         dt`` before the joints' limits (kg m^2 rad, >= 0), e.g. the upper
///         body's inertia about the hips times its hip range.
#[pyclass(module = "rmp.control", name = "ReactionMass", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyReactionMass {
    pub inner: ReactionMass,
}

#[pymethods]
impl PyReactionMass {
    #[new]
    fn new(max_torque: f64, angular_budget: f64) -> PyResult<Self> {
        let inner = ReactionMass {
            max_torque,
            angular_budget,
        };
        inner.validate().map_err(config_to_py)?;
        Ok(Self { inner })
    }

    /// ``tau`` (N m).
    #[getter]
    fn max_torque(&self) -> f64 {
        self.inner.max_torque
    }

    /// ``H`` (kg m^2 rad).
    #[getter]
    fn angular_budget(&self) -> f64 {
        self.inner.angular_budget
    }

    /// The torque history of the largest reach, ``(accelerate, brake)``
    /// (s): ``+tau`` then ``-tau``; ``None`` when the spin cannot be kept
    /// within the budget.
    ///
    /// Args:
    ///     momentum: ``L_0 = k_G . a`` at the start (N m s, positive toward
    ///         the fall).
    ///     displacement: ``Theta_0``, the displacement already taken.
    #[pyo3(signature = (momentum = 0.0, displacement = 0.0))]
    fn profile(&self, momentum: f64, displacement: f64) -> PyResult<Option<(f64, f64)>> {
        let momentum = finite_scalar(momentum, "momentum")?;
        let displacement = finite_scalar(displacement, "displacement")?;
        Ok(self
            .inner
            .profile(momentum, displacement)
            .map(|p| (p.accelerate, p.brake)))
    }

    /// The reach ``B`` (m): how far beyond the CoP's bound the LIPM's
    /// capture point may lie for the reaction mass to capture the CoM;
    /// ``None`` when the spin cannot be kept within the budget.
    #[pyo3(signature = (lipm, momentum = 0.0, displacement = 0.0))]
    fn reach(&self, lipm: &PyLipm, momentum: f64, displacement: f64) -> PyResult<Option<f64>> {
        let momentum = finite_scalar(momentum, "momentum")?;
        let displacement = finite_scalar(displacement, "displacement")?;
        Ok(self.inner.reach(&lipm.inner, momentum, displacement))
    }

    /// The largest horizontal impulse (N s) through a point ``height`` (m)
    /// above the CoM that the reaction mass and a CoP at ``distance`` (m)
    /// ahead of the CoM capture, the robot at rest before.
    fn capture_impulse(&self, lipm: &PyLipm, distance: f64, height: f64) -> PyResult<f64> {
        let distance = finite_scalar(distance, "distance")?;
        let height = finite_scalar(height, "height")?;
        Ok(self.inner.capture_impulse(&lipm.inner, distance, height))
    }

    fn __repr__(&self) -> String {
        let ReactionMass {
            max_torque,
            angular_budget,
        } = self.inner;
        format!("ReactionMass(max_torque={max_torque}, angular_budget={angular_budget})")
    }
}
