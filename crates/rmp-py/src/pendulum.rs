//! `rmp.ReactionWheelPendulum` (2D, eqs. 19-23), `rmp.Rmp3d` (the 3D RMP of
//! Table 1) and the `rmp.Trajectory` their `simulate` returns.

use std::cell::RefCell;

use crate::errors::InputError;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use rmp_core::pendulum::{ReactionWheelPendulum, Rmp3d, Trajectory};
use rmp_core::RmpError;

use crate::convert::{array, to_numpy1, to_numpy2};
use crate::errors::{guard, to_py};

/// A sampled motion returned by ``simulate``: sample ``i`` is the state at
/// time ``t[i]`` (``t[0] = 0`` is the initial state).
///
/// Attributes:
///     t: sample times (s), shape ``(N,)``.
///     x: generalized coordinates, shape ``(N, n)``.
///     xd: generalized velocities, shape ``(N, n)``.
///     energy: mechanical energy ``E_k + E_p`` at each sample, shape ``(N,)``
///         (without the work of the applied forces).
#[pyclass(module = "rmp", name = "Trajectory", frozen, get_all)]
pub struct PyTrajectory {
    /// Sample times (s), shape ``(N,)``.
    t: Py<PyArray1<f64>>,
    /// Generalized coordinates, shape ``(N, n)``.
    x: Py<PyArray2<f64>>,
    /// Generalized velocities, shape ``(N, n)``.
    xd: Py<PyArray2<f64>>,
    /// Mechanical energy at each sample, shape ``(N,)``.
    energy: Py<PyArray1<f64>>,
}

#[pymethods]
impl PyTrajectory {
    fn __len__(&self, py: Python<'_>) -> usize {
        self.t.bind(py).len().unwrap_or(0)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let n = self.__len__(py);
        let x = self.x.bind(py);
        let dim = x.shape_dim(1);
        format!("rmp.Trajectory(samples={n}, coordinates={dim})")
    }
}

trait ShapeDim {
    fn shape_dim(&self, k: usize) -> usize;
}

impl ShapeDim for Bound<'_, PyArray2<f64>> {
    fn shape_dim(&self, k: usize) -> usize {
        use numpy::PyUntypedArrayMethods;
        self.shape()[k]
    }
}

fn states_to_numpy<'py, const N: usize>(py: Python<'py>, rows: &[[f64; N]]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((rows.len(), N), |(i, j)| rows[i][j]).into_pyarray(py)
}

fn trajectory<const N: usize>(py: Python<'_>, traj: Trajectory<N>) -> PyTrajectory {
    PyTrajectory {
        t: traj.t.into_pyarray(py).unbind(),
        x: states_to_numpy(py, &traj.x).unbind(),
        xd: states_to_numpy(py, &traj.xd).unbind(),
        energy: traj.energy.into_pyarray(py).unbind(),
    }
}

/// How `simulate` gets its forces from Python.
enum Forces<const F: usize> {
    /// Passive motion (all zero).
    None,
    /// The same forces at every instant.
    Constant([f64; F]),
    /// A Python callable `forces(t, x, xd)`.
    Callable(Py<PyAny>),
}

fn parse_forces<const F: usize>(forces: Option<&Bound<'_, PyAny>>) -> PyResult<Forces<F>> {
    match forces {
        None => Ok(Forces::None),
        Some(f) if f.is_none() => Ok(Forces::None),
        Some(f) if f.is_callable() => Ok(Forces::Callable(f.clone().unbind())),
        Some(f) => Ok(Forces::Constant(array::<F>(f, "forces")?)),
    }
}

/// Runs a simulation whose force law may call back into Python.
///
/// `sim(law)` runs the core `simulate` with the force law `law` (or `None`).
/// A Python callback keeps the GIL; errors it raises (or a wrong return shape)
/// stop the run by returning NaN forces and are re-raised here.
fn simulate_with<const N: usize, const F: usize>(
    py: Python<'_>,
    forces: Forces<F>,
    sim: impl Fn(Option<&dyn Fn(f64, &[f64; N], &[f64; N]) -> [f64; F]>) -> Result<Trajectory<N>, RmpError> + Send + Sync,
) -> PyResult<PyTrajectory> {
    let traj = match forces {
        Forces::None => py.detach(|| guard(|| sim(None)))?,
        Forces::Constant(u) => py.detach(|| guard(|| sim(Some(&move |_t: f64, _x: &[f64; N], _xd: &[f64; N]| u))))?,
        Forces::Callable(callback) => {
            let failure: RefCell<Option<PyErr>> = RefCell::new(None);
            let law = |t: f64, x: &[f64; N], xd: &[f64; N]| -> [f64; F] {
                if failure.borrow().is_some() {
                    return [f64::NAN; F];
                }
                let result = callback
                    .call1(py, (t, to_numpy1(py, x), to_numpy1(py, xd)))
                    .and_then(|out| array::<F>(out.bind(py), "forces(t, x, xd)"));
                match result {
                    Ok(u) => u,
                    Err(err) => {
                        *failure.borrow_mut() = Some(err);
                        [f64::NAN; F]
                    }
                }
            };
            let out = guard(|| sim(Some(&law)));
            if let Some(err) = failure.into_inner() {
                return Err(err);
            }
            out?
        }
    };
    Ok(trajectory(py, traj))
}

fn duration_dt(duration: f64, dt: f64) -> PyResult<()> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(InputError::new_err(format!("dt must be finite and > 0, got {dt}")));
    }
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(InputError::new_err(format!(
            "duration must be finite and >= 0, got {duration}"
        )));
    }
    Ok(())
}

/// The `#[pymethods]` block of a pendulum class: the methods both pendulums
/// have (constructor, `mass`, `gravity`, `__repr__`, the dynamics and energy
/// of the core type, `simulate`), written once with each one's docstring
/// given by the caller, then the pendulum's own methods (`$own`).
macro_rules! pendulum_pymethods {
    (
        $class:ident($core:ident), $repr:literal, coordinates: $n:literal, forces: $f:literal;
        $(#[$inverse_dynamics:meta])* fn inverse_dynamics;
        $(#[$mass_matrix:meta])* fn mass_matrix;
        $(#[$bias_forces:meta])* fn bias_forces;
        $(#[$energy:meta])* fn energy;
        $(#[$kinetic_energy:meta])* fn kinetic_energy;
        $(#[$potential_energy:meta])* fn potential_energy;
        $(#[$com_position:meta])* fn com_position;
        $(#[$point_mass_positions:meta])* fn point_mass_positions;
        $(#[$ground_reaction_force:meta])* fn ground_reaction_force;
        $(#[$simulate:meta])* fn simulate;
        $($own:tt)*
    ) => {
        #[pymethods]
        impl $class {
            #[new]
            #[pyo3(signature = (mass, gravity = 9.81))]
            fn new(mass: f64, gravity: f64) -> PyResult<Self> {
                let inner = $core::new(mass, gravity).map_err(to_py)?;
                Ok(Self { inner })
            }

            /// Total mass ``M`` (kg).
            #[getter]
            fn mass(&self) -> f64 {
                self.inner.mass
            }

            /// Gravity ``g`` (m/s^2).
            #[getter]
            fn gravity(&self) -> f64 {
                self.inner.gravity
            }

            fn __repr__(&self) -> String {
                format!(concat!($repr, "(mass={}, gravity={})"), self.inner.mass, self.inner.gravity)
            }

            $(#[$inverse_dynamics])*
            fn inverse_dynamics<'py>(
                &self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
                xd: &Bound<'py, PyAny>,
                xdd: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let (x, xd, xdd) = (array::<$n>(x, "x")?, array::<$n>(xd, "xd")?, array::<$n>(xdd, "xdd")?);
                Ok(to_numpy1(py, &self.inner.inverse_dynamics(&x, &xd, &xdd)))
            }

            $(#[$mass_matrix])*
            fn mass_matrix<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                let x = array::<$n>(x, "x")?;
                Ok(to_numpy2(py, &self.inner.mass_matrix(&x)))
            }

            $(#[$bias_forces])*
            fn bias_forces<'py>(
                &self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
                xd: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let (x, xd) = (array::<$n>(x, "x")?, array::<$n>(xd, "xd")?);
                Ok(to_numpy1(py, &self.inner.bias_forces(&x, &xd)))
            }

            $(#[$energy])*
            fn energy(&self, x: &Bound<'_, PyAny>, xd: &Bound<'_, PyAny>) -> PyResult<f64> {
                let (x, xd) = (array::<$n>(x, "x")?, array::<$n>(xd, "xd")?);
                Ok(self.inner.energy(&x, &xd))
            }

            $(#[$kinetic_energy])*
            fn kinetic_energy(&self, x: &Bound<'_, PyAny>, xd: &Bound<'_, PyAny>) -> PyResult<f64> {
                let (x, xd) = (array::<$n>(x, "x")?, array::<$n>(xd, "xd")?);
                Ok(self.inner.kinetic_energy(&x, &xd))
            }

            $(#[$potential_energy])*
            fn potential_energy(&self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
                let x = array::<$n>(x, "x")?;
                Ok(self.inner.potential_energy(&x))
            }

            $(#[$com_position])*
            fn com_position<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let x = array::<$n>(x, "x")?;
                Ok(to_numpy1(py, &self.inner.com_position(&x)))
            }

            $(#[$point_mass_positions])*
            fn point_mass_positions<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
                let x = array::<$n>(x, "x")?;
                Ok(states_to_numpy(py, &self.inner.point_mass_positions(&x)))
            }

            $(#[$ground_reaction_force])*
            fn ground_reaction_force<'py>(
                &self,
                py: Python<'py>,
                x: &Bound<'py, PyAny>,
                xd: &Bound<'py, PyAny>,
                xdd: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let (x, xd, xdd) = (array::<$n>(x, "x")?, array::<$n>(xd, "xd")?, array::<$n>(xdd, "xdd")?);
                Ok(to_numpy1(py, &self.inner.ground_reaction_force(&x, &xd, &xdd)))
            }

            $(#[$simulate])*
            #[pyo3(signature = (x0, xd0, duration = 2.0, dt = 1e-3, forces = None))]
            fn simulate(
                &self,
                py: Python<'_>,
                x0: &Bound<'_, PyAny>,
                xd0: &Bound<'_, PyAny>,
                duration: f64,
                dt: f64,
                forces: Option<&Bound<'_, PyAny>>,
            ) -> PyResult<PyTrajectory> {
                let (x0, xd0) = (array::<$n>(x0, "x0")?, array::<$n>(xd0, "xd0")?);
                duration_dt(duration, dt)?;
                let forces = parse_forces::<$f>(forces)?;
                let inner = self.inner;
                simulate_with::<$n, $f>(py, forces, move |law| inner.simulate(&x0, &xd0, duration, dt, law))
            }

            $($own)*
        }
    };
}

// ---------------------------------------------------------------------------
// 2D reaction wheel pendulum
// ---------------------------------------------------------------------------

/// The 2D reaction wheel pendulum of section 4.2 (eqs. 19-23): a massless
/// telescopic leg from the CoP (the origin) to the CoM, and a bar of two
/// point masses ``M/2`` at ``+-r`` about the CoM (rotational inertia ``M r^2``).
///
/// Coordinates ``x = (theta, alpha, r_l, r)``: leg elevation, bar angle
/// relative to the leg, leg length, bar half-length. Forces
/// ``(tau_theta, tau, f_l, f)``: ground torque on the leg, leg torque on the
/// bar, leg extension force, bar extension force. ``y`` is up; gravity
/// ``(0, -g)``.
///
/// The printed eq. 19 and balance torque carry typos; this model uses the
/// corrected kinetic energy
/// ``E_k = M/2 (r_l'^2 + r'^2) + M/2 r_l^2 theta'^2 + M/2 r^2 (theta' + alpha')^2``
/// and ``tau = -M g r_l cos(theta_c)``.
///
/// Args:
///     mass: total mass ``M`` (kg), > 0.
///     gravity: ``g`` (m/s^2).
#[pyclass(module = "rmp", name = "ReactionWheelPendulum", frozen)]
pub struct PyReactionWheelPendulum {
    inner: ReactionWheelPendulum,
}

type V4 = [f64; 4];

pendulum_pymethods! {
    PyReactionWheelPendulum(ReactionWheelPendulum), "rmp.ReactionWheelPendulum", coordinates: 4, forces: 4;
    /// Inverse dynamics (eqs. 20-23): the forces ``(tau_theta, tau, f_l, f)``,
    /// shape ``(4,)``, that give accelerations ``xdd`` at state ``(x, xd)``.
    fn inverse_dynamics;
    /// Mass matrix ``M(x)`` of eqs. 20-23, 4x4 (rows/columns ``theta, alpha, r_l, r``).
    fn mass_matrix;
    /// Bias forces ``b(x, xd)`` (Coriolis, centrifugal, gravity):
    /// ``forces = M(x) xdd + b``.
    fn bias_forces;
    /// Mechanical energy ``E_k + E_p`` (J), ``E_p = M g r_l sin(theta)``.
    fn energy;
    /// Kinetic energy (corrected eq. 19).
    fn kinetic_energy;
    /// Potential energy ``M g r_l sin(theta)`` (zero at the CoP height).
    fn potential_energy;
    /// CoM position ``r_l (cos theta, sin theta)`` relative to the CoP, shape ``(2,)``.
    fn com_position;
    /// Positions of the two point masses ``[p+, p-]``, shape ``(2, 2)``.
    fn point_mass_positions;
    /// Ground reaction force ``f_r = M (r_G'' - g)``, shape ``(2,)``.
    fn ground_reaction_force;
    /// Simulates ``duration`` seconds with fixed-step RK4 from ``(x0, xd0)``.
    ///
    /// Args:
    ///     x0, xd0: initial coordinates and velocities, shape ``(4,)``.
    ///     duration: seconds (>= 0); the last sample lands on it.
    ///     dt: nominal step (s); the step used is ``duration / ceil(duration / dt)``.
    ///     forces: ``None`` (passive), a constant ``(4,)`` array, or a callable
    ///         ``forces(t, x, xd) -> (tau_theta, tau, f_l, f)``.
    ///
    /// Returns:
    ///     Trajectory: ``t``, ``x``, ``xd``, ``energy``.
    ///
    /// Raises:
    ///     ValueError: bad input, or a singular / non-finite state reached
    ///         (the message gives the time). An exception raised by ``forces``
    ///         propagates unchanged.
    fn simulate;

    /// Forward dynamics: the accelerations ``xdd``, shape ``(4,)``, under
    /// ``forces = (tau_theta, tau, f_l, f)``.
    ///
    /// Raises:
    ///     ValueError: non-finite input, or a singular mass matrix (``r_l = 0``
    ///         or ``r = 0``).
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        xd: &Bound<'py, PyAny>,
        forces: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (x, xd, u): (V4, V4, V4) = (array(x, "x")?, array(xd, "xd")?, array(forces, "forces")?);
        let xdd = guard(|| self.inner.forward_dynamics(&x, &xd, &u))?;
        Ok(to_numpy1(py, &xdd))
    }

    /// The wheel torque ``tau = -M g r_l cos(theta_c)`` that holds the leg
    /// still at ``theta = theta_c`` with ``tau_theta = 0``.
    ///
    /// Args:
    ///     theta: the leg angle ``theta_c`` (rad).
    ///     leg_length: ``r_l`` (m).
    #[pyo3(signature = (theta, leg_length))]
    fn balance_torque(&self, theta: f64, leg_length: f64) -> PyResult<f64> {
        if !theta.is_finite() || !leg_length.is_finite() {
            return Err(InputError::new_err(format!(
                "theta ({theta}) and leg_length ({leg_length}) must be finite"
            )));
        }
        Ok(self.inner.balance_torque(theta, leg_length))
    }

    /// Angular momentum about the CoM, ``k_G = M r^2 (theta' + alpha')``.
    fn centroidal_angular_momentum(&self, x: &Bound<'_, PyAny>, xd: &Bound<'_, PyAny>) -> PyResult<f64> {
        let (x, xd): (V4, V4) = (array(x, "x")?, array(xd, "xd")?);
        Ok(self.inner.centroidal_angular_momentum(&x, &xd))
    }
}

// ---------------------------------------------------------------------------
// 3D RMP
// ---------------------------------------------------------------------------

type V11 = [f64; 11];

/// The 3D Reaction Mass Pendulum of Table 1 as a mechanical model with its
/// own Lagrangian dynamics: a massless telescopic leg from the CoP to the CoM
/// and an ellipsoid body of six point masses ``M/6`` at ``+-r_k`` along its
/// principal axes.
///
/// Coordinates ``x`` (11, Table 1 order): ``r1, r2, r3`` (half-distances of the
/// three mass pairs), ``alpha, beta, gamma`` (Z-Y-X Euler angles of the body,
/// ``R = Rz(alpha) Ry(beta) Rx(gamma)``), ``r_l`` (leg length), ``theta, phi``
/// (leg elevation and azimuth), ``x_cop, y_cop``. Forces: the nine actuator
/// forces ``f1, f2, f3, tau1, tau2, tau3, f_l, tau_theta, tau_phi``; the CoP is
/// a kinematic input (its acceleration) since the leg is massless. ``z`` up,
/// gravity ``(0, 0, -g)``.
///
/// Args:
///     mass: total mass ``M`` (kg), > 0.
///     gravity: ``g`` (m/s^2).
#[pyclass(module = "rmp", name = "Rmp3d", frozen)]
pub struct PyRmp3d {
    inner: Rmp3d,
}

pendulum_pymethods! {
    PyRmp3d(Rmp3d), "rmp.Rmp3d", coordinates: 11, forces: 9;
    /// Inverse dynamics: the 11 generalized forces (the nine actuator forces,
    /// then the horizontal ground reaction ``R_x, R_y``) for accelerations ``xdd``.
    fn inverse_dynamics;
    /// Mass matrix ``M(x)``, 11x11 (rank 9: the leg is massless).
    fn mass_matrix;
    /// Bias forces ``b(x, xd)``: ``forces = M(x) xdd + b``.
    fn bias_forces;
    /// Mechanical energy ``E_k + E_p`` (J).
    fn energy;
    /// Kinetic energy ``1/2 xd^T M(x) xd``.
    fn kinetic_energy;
    /// Potential energy ``M g r_l sin(theta)``.
    fn potential_energy;
    /// The CoM ``p_cop + r_l (cos theta cos phi, cos theta sin phi, sin theta)``, shape ``(3,)``.
    fn com_position;
    /// The six point masses, shape ``(6, 3)``.
    fn point_mass_positions;
    /// Ground reaction force ``f_r = M (r_G'' - g)``, shape ``(3,)``.
    fn ground_reaction_force;
    /// Simulates ``duration`` seconds with fixed-step RK4 from ``(x0, xd0)``;
    /// the CoP moves with zero acceleration. The integration runs in a chart
    /// without singularities (the leg vector ``CoM - CoP`` in Cartesian
    /// coordinates, a quaternion and body angular velocity for the
    /// ellipsoid), so it starts from and passes through the upright posture
    /// ``theta = pi/2`` and the Euler gimbal lock; the trajectory is reported
    /// in Table 1 coordinates (``phi`` held while the leg is vertical; a rate
    /// undefined at a sample is NaN there). A nonzero ``tau_phi`` on a
    /// vertical leg, or Euler torques in gimbal lock, raise ``ValueError``.
    ///
    /// Args:
    ///     x0, xd0: initial coordinates and velocities, shape ``(11,)``.
    ///     duration: seconds (>= 0).
    ///     dt: nominal step (s).
    ///     forces: ``None`` (passive), a constant ``(9,)`` array, or a callable
    ///         ``forces(t, x, xd) -> (9,)``.
    ///
    /// Returns:
    ///     Trajectory: ``t``, ``x`` ``(N, 11)``, ``xd``, ``energy``.
    fn simulate;

    /// Forward dynamics: all 11 accelerations under the nine actuator
    /// ``forces`` with the CoP accelerating at ``cop_acceleration``.
    ///
    /// Raises:
    ///     ValueError: non-finite input, or a singular configuration (``r_l = 0``,
    ///         vertical leg, gimbal lock ``cos(beta) = 0``, two radii zero).
    #[pyo3(signature = (x, xd, forces, cop_acceleration = None))]
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        xd: &Bound<'py, PyAny>,
        forces: &Bound<'py, PyAny>,
        cop_acceleration: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (x, xd): (V11, V11) = (array(x, "x")?, array(xd, "xd")?);
        let u: [f64; 9] = array(forces, "forces")?;
        let a: [f64; 2] = match cop_acceleration {
            Some(a) if !a.is_none() => array(a, "cop_acceleration")?,
            _ => [0.0; 2],
        };
        let xdd = guard(|| self.inner.forward_dynamics(&x, &xd, &u, &a))?;
        Ok(to_numpy1(py, &xdd))
    }

    /// The body rotation ``R = Rz(alpha) Ry(beta) Rx(gamma)``, 3x3.
    fn body_rotation<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x: V11 = array(x, "x")?;
        Ok(to_numpy2(py, &self.inner.body_rotation(&x)))
    }

    /// The body's rotational inertia about the CoM (world axes), 3x3:
    /// principal moments ``(M/3)(r_j^2 + r_k^2)``.
    fn centroidal_inertia<'py>(&self, py: Python<'py>, x: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let x: V11 = array(x, "x")?;
        Ok(to_numpy2(py, &self.inner.centroidal_inertia(&x)))
    }

    /// Angular momentum about the CoM, shape ``(3,)``.
    fn centroidal_angular_momentum<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        xd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (x, xd): (V11, V11) = (array(x, "x")?, array(xd, "xd")?);
        Ok(to_numpy1(py, &self.inner.centroidal_angular_momentum(&x, &xd)))
    }
}
