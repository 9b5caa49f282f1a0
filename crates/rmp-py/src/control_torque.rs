//! `rmp.control.TorqueQp` and its inputs and outputs: the torque-level
//! whole-body QP of `rmp_control::torque`.

use nalgebra::{Vector3, Vector6};
use numpy::{PyArray1, PyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rmp_control::{
    ContactShape, FrameAccelerationTask, TorqueContact, TorqueQp, TorqueQpError, TorqueQpParams, TorqueSolution,
    TorqueState, TorqueTargets,
};
use rmp_core::{Model, Se3, Twist};

use crate::convert::{array, finite_scalar, pose, pose_to_numpy, reshape2, to_numpy1, vector3};
use crate::errors::{guard, no_panic, to_py, InputError, UndefinedError};
use crate::model::PyModel;

/// A torque QP error as its Python exception: bad input as rmp-core's
/// (`rmp.InputError` naming the argument), dependent contact equalities
/// (e.g. two contacts on one frame) as `rmp.InputError`, no solution at this
/// state (infeasible, or not converged) as `rmp.UndefinedError`.
pub(crate) fn torque_to_py(err: TorqueQpError) -> PyErr {
    match err {
        TorqueQpError::Input(e) => to_py(e),
        TorqueQpError::DependentConstraints => InputError::new_err(err.to_string()),
        TorqueQpError::Infeasible | TorqueQpError::NotConverged => UndefinedError::new_err(err.to_string()),
    }
}

/// The shape of a contact's support, which sets its wrench cone:
/// ``ContactShape.Point(edges)``, a 3D force in a friction pyramid of
/// ``edges`` faces inscribed in the Coulomb cone; or
/// ``ContactShape.Rectangle(half_length, half_width)``, a flat sole centred
/// on the frame's origin (m, along its x and y), the contact wrench cone of
/// Caron, Pham and Nakamura (friction, the CoP in the rectangle, the yaw
/// torque bounds).
#[pyclass(module = "rmp.control", name = "ContactShape", frozen, eq)]
#[derive(Clone, Copy, PartialEq)]
pub enum PyContactShape {
    /// A point contact.
    Point {
        /// Number of the pyramid's faces (>= 3).
        edges: usize,
    },
    /// A flat rectangular sole.
    Rectangle {
        /// Half the sole's extent along the frame's x (m).
        half_length: f64,
        /// Half the sole's extent along the frame's y (m).
        half_width: f64,
    },
}

impl From<PyContactShape> for ContactShape {
    fn from(s: PyContactShape) -> Self {
        match s {
            PyContactShape::Point { edges } => ContactShape::Point { edges },
            PyContactShape::Rectangle {
                half_length,
                half_width,
            } => ContactShape::Rectangle {
                half_length,
                half_width,
            },
        }
    }
}

/// A contact of the QP: a frame whose z axis is the surface normal
/// (pointing into the robot) and whose origin is the contact point or the
/// sole's centre.
///
/// Args:
///     frame: the contact frame's name.
///     shape: its :class:`ContactShape`.
///     friction: Coulomb friction coefficient ``mu`` (> 0).
///     min_normal_force: least normal force (N, >= 0).
#[pyclass(module = "rmp.control", name = "TorqueContact", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyTorqueContact {
    frame: String,
    shape: PyContactShape,
    friction: f64,
    min_normal_force: f64,
}

#[pymethods]
impl PyTorqueContact {
    #[new]
    #[pyo3(signature = (frame, shape, friction, min_normal_force = 0.0))]
    fn new(frame: String, shape: &Bound<'_, PyContactShape>, friction: f64, min_normal_force: f64) -> Self {
        Self {
            frame,
            shape: *shape.get(),
            friction,
            min_normal_force,
        }
    }

    /// The contact frame's name.
    #[getter]
    fn frame(&self) -> String {
        self.frame.clone()
    }

    /// Its support and cone.
    #[getter]
    fn shape(&self) -> PyContactShape {
        self.shape
    }

    /// ``mu``.
    #[getter]
    fn friction(&self) -> f64 {
        self.friction
    }

    /// The least normal force (N).
    #[getter]
    fn min_normal_force(&self) -> f64 {
        self.min_normal_force
    }

    fn __repr__(&self) -> String {
        format!(
            "rmp.control.TorqueContact(frame={:?}, shape={:?}, friction={}, min_normal_force={})",
            self.frame,
            ContactShape::from(self.shape),
            self.friction,
            self.min_normal_force
        )
    }
}

/// The QP's fixed parameters; weights multiply squared residuals in SI
/// units. Keywords override rmp-control's defaults.
///
/// Args:
///     gravity: gravity in world axes (m/s^2), shape ``(3,)``.
///     com_weight: CoM acceleration task weight, per (m/s^2)^2.
///     angular_momentum_weight: ``dk_G/dt`` task weight, per (N m)^2.
///     posture_weight: posture task weight per joint, per (rad/s^2)^2.
///     posture_stiffness: ``kp`` (1/s^2) of ``qdd* = kp (q_nom - q) - kd qdot``.
///     posture_damping: ``kd`` (1/s).
///     acceleration_regularization: weight of ``|nu_dot|^2`` (> 0).
///     force_regularization: weight of the contact wrenches' squares (> 0).
///     inertia_weight: CRB inertia rate task weight (0: off), with
///         ``inertia_stiffness`` (1/s^2) and ``inertia_damping`` (1/s).
///     contact_damping: ``K_c`` (1/s): a held contact's body acceleration
///         is ``-K_c`` times its body velocity.
///     relax_effort_limits: when the effort limits leave no solution, solve
///         without them (``TorqueSolution.effort_limits_relaxed``; the
///         actuators then clip); default ``False``: ``rmp.UndefinedError``.
#[pyclass(module = "rmp.control", name = "TorqueQpParams", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyTorqueQpParams {
    pub(crate) inner: TorqueQpParams,
}

#[pymethods]
impl PyTorqueQpParams {
    #[new]
    #[pyo3(signature = (**params))]
    fn new(params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut p = TorqueQpParams::default();
        for (key, value) in params.into_iter().flat_map(|d| d.iter()) {
            let name: String = key.extract()?;
            if name == "gravity" {
                p.gravity = vector3(&value, "gravity")?;
                continue;
            }
            if name == "relax_effort_limits" {
                p.relax_effort_limits = value
                    .extract()
                    .map_err(|_| InputError::new_err("parameter `relax_effort_limits` must be a bool"))?;
                continue;
            }
            let slot = match name.as_str() {
                "com_weight" => &mut p.com_weight,
                "angular_momentum_weight" => &mut p.angular_momentum_weight,
                "posture_weight" => &mut p.posture_weight,
                "posture_stiffness" => &mut p.posture_stiffness,
                "posture_damping" => &mut p.posture_damping,
                "acceleration_regularization" => &mut p.acceleration_regularization,
                "force_regularization" => &mut p.force_regularization,
                "inertia_weight" => &mut p.inertia_weight,
                "inertia_stiffness" => &mut p.inertia_stiffness,
                "inertia_damping" => &mut p.inertia_damping,
                "contact_damping" => &mut p.contact_damping,
                _ => {
                    return Err(InputError::new_err(format!(
                        "unknown parameter `{name}` of TorqueQpParams"
                    )))
                }
            };
            *slot = value
                .extract()
                .map_err(|_| InputError::new_err(format!("parameter `{name}` must be a number")))?;
        }
        Ok(Self { inner: p })
    }

    /// Gravity (m/s^2), shape ``(3,)``.
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.gravity.as_slice())
    }

    /// CoM task weight.
    #[getter]
    fn com_weight(&self) -> f64 {
        self.inner.com_weight
    }

    /// ``dk_G/dt`` task weight.
    #[getter]
    fn angular_momentum_weight(&self) -> f64 {
        self.inner.angular_momentum_weight
    }

    /// Posture task weight.
    #[getter]
    fn posture_weight(&self) -> f64 {
        self.inner.posture_weight
    }

    /// Posture stiffness (1/s^2).
    #[getter]
    fn posture_stiffness(&self) -> f64 {
        self.inner.posture_stiffness
    }

    /// Posture damping (1/s).
    #[getter]
    fn posture_damping(&self) -> f64 {
        self.inner.posture_damping
    }

    /// Regularization of ``nu_dot``.
    #[getter]
    fn acceleration_regularization(&self) -> f64 {
        self.inner.acceleration_regularization
    }

    /// Regularization of the contact wrenches.
    #[getter]
    fn force_regularization(&self) -> f64 {
        self.inner.force_regularization
    }

    /// CRB inertia rate task weight (0: off).
    #[getter]
    fn inertia_weight(&self) -> f64 {
        self.inner.inertia_weight
    }

    /// Inertia task stiffness (1/s^2).
    #[getter]
    fn inertia_stiffness(&self) -> f64 {
        self.inner.inertia_stiffness
    }

    /// Inertia task damping (1/s).
    #[getter]
    fn inertia_damping(&self) -> f64 {
        self.inner.inertia_damping
    }

    /// Held contacts' velocity damping ``K_c`` (1/s).
    #[getter]
    fn contact_damping(&self) -> f64 {
        self.inner.contact_damping
    }

    /// Whether a tick the effort limits make infeasible is solved without them.
    #[getter]
    fn relax_effort_limits(&self) -> bool {
        self.inner.relax_effort_limits
    }

    fn __repr__(&self) -> String {
        format!("rmp.control.{:?}", self.inner)
    }
}

/// The measured state: joint positions ``q`` (nq,), the base pose ``base``
/// (4x4, world from base), joint rates ``qdot`` (nq,), and the base body
/// twist ``v0`` (6,), angular-first. Checked finite here (``rmp.InputError``
/// naming the argument), against the model's ``nq`` by :meth:`TorqueQp.solve`.
#[pyclass(module = "rmp.control", name = "TorqueState", frozen)]
pub struct PyTorqueState {
    q: Vec<f64>,
    base: Se3,
    qdot: Vec<f64>,
    v0: Twist,
}

/// A finite 1-d float vector of any length, naming `name` on error.
fn any_vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let arr = crate::convert::float_array(obj, name)?;
    if arr.shape().len() != 1 {
        return Err(InputError::new_err(format!(
            "{name} must be a 1-d array, got shape {}",
            crate::convert::shape_str(arr.shape())
        )));
    }
    let out: Vec<f64> = arr.as_array().iter().copied().collect();
    if let Some(i) = out.iter().position(|x| !x.is_finite()) {
        return Err(InputError::new_err(format!("{name}[{i}] is not finite ({})", out[i])));
    }
    Ok(out)
}

impl PyTorqueState {
    /// The state as rmp-control takes it.
    pub(crate) fn as_state(&self) -> TorqueState<'_> {
        TorqueState {
            q: &self.q,
            base: &self.base,
            qdot: &self.qdot,
            v0: &self.v0,
        }
    }
}

#[pymethods]
impl PyTorqueState {
    #[new]
    fn new(
        q: &Bound<'_, PyAny>,
        base: &Bound<'_, PyAny>,
        qdot: &Bound<'_, PyAny>,
        v0: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        Ok(Self {
            q: any_vector(q, "q")?,
            base: pose(base, "base")?,
            qdot: any_vector(qdot, "qdot")?,
            v0: Twist::from(array::<6>(v0, "v0")?),
        })
    }

    /// Joint positions, shape ``(nq,)``.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, &self.q)
    }

    /// Base pose, 4x4.
    #[getter]
    fn base<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        pose_to_numpy(py, &self.base)
    }

    /// Joint rates, shape ``(nq,)``.
    #[getter]
    fn qdot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, &self.qdot)
    }

    /// Base body twist ``[w; v]``, shape ``(6,)``.
    #[getter]
    fn v0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.v0.as_slice())
    }
}

/// An acceleration task on a frame: its body acceleration
/// ``J nu_dot + dJ/dt nu`` (angular-first, in the frame's axes) toward
/// ``acceleration``.
///
/// Args:
///     frame: the frame's name.
///     acceleration: desired body acceleration ``[alpha; a]`` (rad/s^2,
///         m/s^2), shape ``(6,)``.
///     angular_weight: weight of the angular rows (>= 0).
///     linear_weight: weight of the linear rows (>= 0).
#[pyclass(module = "rmp.control", name = "FrameAccelerationTask", frozen)]
#[derive(Clone)]
pub struct PyFrameAccelerationTask {
    frame: String,
    acceleration: Vector6<f64>,
    angular_weight: f64,
    linear_weight: f64,
}

#[pymethods]
impl PyFrameAccelerationTask {
    #[new]
    fn new(frame: String, acceleration: &Bound<'_, PyAny>, angular_weight: f64, linear_weight: f64) -> PyResult<Self> {
        Ok(Self {
            frame,
            acceleration: Vector6::from(array::<6>(acceleration, "acceleration")?),
            angular_weight: finite_scalar(angular_weight, "angular_weight")?,
            linear_weight: finite_scalar(linear_weight, "linear_weight")?,
        })
    }

    /// The frame's name.
    #[getter]
    fn frame(&self) -> String {
        self.frame.clone()
    }

    /// Desired body acceleration, shape ``(6,)``.
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.acceleration.as_slice())
    }

    /// Weight of the angular rows.
    #[getter]
    fn angular_weight(&self) -> f64 {
        self.angular_weight
    }

    /// Weight of the linear rows.
    #[getter]
    fn linear_weight(&self) -> f64 {
        self.linear_weight
    }
}

/// This tick's task targets.
///
/// Args:
///     com_acceleration: desired CoM acceleration (m/s^2, world), shape ``(3,)``.
///     angular_momentum_rate: desired ``dk_G/dt`` (N m), shape ``(3,)``.
///     nominal_q: nominal joint positions of the posture task, shape ``(nq,)``.
///     frames: frame acceleration tasks (a swing foot, the torso).
#[pyclass(module = "rmp.control", name = "TorqueTargets", frozen)]
pub struct PyTorqueTargets {
    com_acceleration: Vector3<f64>,
    angular_momentum_rate: Vector3<f64>,
    nominal_q: Vec<f64>,
    frames: Vec<PyFrameAccelerationTask>,
}

#[pymethods]
impl PyTorqueTargets {
    #[new]
    #[pyo3(signature = (com_acceleration, angular_momentum_rate, nominal_q, frames = Vec::new()))]
    fn new(
        com_acceleration: &Bound<'_, PyAny>,
        angular_momentum_rate: &Bound<'_, PyAny>,
        nominal_q: &Bound<'_, PyAny>,
        frames: Vec<PyRef<'_, PyFrameAccelerationTask>>,
    ) -> PyResult<Self> {
        Ok(Self {
            com_acceleration: vector3(com_acceleration, "com_acceleration")?,
            angular_momentum_rate: vector3(angular_momentum_rate, "angular_momentum_rate")?,
            nominal_q: any_vector(nominal_q, "nominal_q")?,
            frames: frames.iter().map(|f| (**f).clone()).collect(),
        })
    }

    /// Desired CoM acceleration, shape ``(3,)``.
    #[getter]
    fn com_acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.com_acceleration.as_slice())
    }

    /// Desired ``dk_G/dt``, shape ``(3,)``.
    #[getter]
    fn angular_momentum_rate<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.angular_momentum_rate.as_slice())
    }

    /// Nominal joint positions, shape ``(nq,)``.
    #[getter]
    fn nominal_q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, &self.nominal_q)
    }

    /// The frame tasks.
    #[getter]
    fn frames(&self) -> Vec<PyFrameAccelerationTask> {
        self.frames.clone()
    }
}

/// The solution of a tick: joint torques ``tau`` (nq,), the generalized
/// acceleration ``nu_dot`` (nv,) ``[a0; qdd]``, each contact's ``wrenches``
/// ``[tau; f]`` in its frame's axes at its origin (shape ``(contacts, 6)``;
/// zero for an inactive contact, a point contact's torque zero), and each
/// contact's centre of pressure ``cop`` in its frame (xy, m; ``None`` for an
/// inactive contact or zero normal force).
#[pyclass(module = "rmp.control", name = "TorqueSolution", frozen)]
pub struct PyTorqueSolution {
    pub(crate) inner: TorqueSolution,
}

#[pymethods]
impl PyTorqueSolution {
    /// Joint torques (N m or N), shape ``(nq,)``.
    #[getter]
    fn tau<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.tau.as_slice())
    }

    /// Generalized acceleration ``[a0; qdd]``, shape ``(nv,)``.
    #[getter]
    fn nu_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.nu_dot.as_slice())
    }

    /// Contact wrenches ``[tau; f]``, shape ``(contacts, 6)``.
    #[getter]
    fn wrenches<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat = self.inner.wrenches.iter().flat_map(|w| w.iter().copied()).collect();
        reshape2(py, flat, self.inner.wrenches.len(), 6)
    }

    /// Whether the effort limits were left out of this tick (``relax_effort_limits``):
    /// ``tau`` may exceed them.
    #[getter]
    fn effort_limits_relaxed(&self) -> bool {
        self.inner.effort_limits_relaxed
    }

    /// Centres of pressure (xy, m, in each contact's frame) or ``None``.
    #[getter]
    fn cop<'py>(&self, py: Python<'py>) -> Vec<Option<Bound<'py, PyArray1<f64>>>> {
        self.inner
            .cop
            .iter()
            .map(|c| c.map(|c| to_numpy1(py, c.as_slice())))
            .collect()
    }
}

/// The torque-level whole-body QP: joint torques from weighted acceleration
/// tasks (CoM, ``dk_G/dt``, frames, posture) under the floating base's
/// Newton-Euler rows, held contacts, contact wrench cones and the joints'
/// effort limits (the model's ``Joint.effort``, from the URDF), solved
/// exactly by Goldfarb and Idnani's dual active-set method.
///
/// Args:
///     model: the robot.
///     contacts: the :class:`TorqueContact` list (all active at first).
///     params: the :class:`TorqueQpParams` (default: ``TorqueQpParams()``).
#[pyclass(module = "rmp.control", name = "TorqueQp")]
pub struct PyTorqueQp {
    inner: TorqueQp,
    model: Model,
    contacts: Vec<PyTorqueContact>,
    active: Vec<bool>,
}

#[pymethods]
impl PyTorqueQp {
    #[new]
    #[pyo3(signature = (model, contacts, params = None))]
    fn new(
        model: &Bound<'_, PyModel>,
        contacts: Vec<PyRef<'_, PyTorqueContact>>,
        params: Option<&PyTorqueQpParams>,
    ) -> PyResult<Self> {
        let model = model.get().model().clone();
        let mut list = Vec::with_capacity(contacts.len());
        for c in &contacts {
            list.push(TorqueContact {
                frame: guard(|| model.frame_id(&c.frame))?,
                shape: c.shape.into(),
                friction: c.friction,
                min_normal_force: c.min_normal_force,
            });
        }
        let params = params.map(|p| p.inner.clone()).unwrap_or_default();
        let inner = no_panic(|| TorqueQp::new(&model, &list, params).map_err(torque_to_py))?;
        Ok(Self {
            inner,
            model,
            active: vec![true; contacts.len()],
            contacts: contacts.iter().map(|c| (**c).clone()).collect(),
        })
    }

    /// The contacts, as given.
    #[getter]
    fn contacts(&self) -> Vec<PyTorqueContact> {
        self.contacts.clone()
    }

    /// Whether each contact is active, in :attr:`contacts` order.
    #[getter]
    fn contact_active(&self) -> Vec<bool> {
        self.active.clone()
    }

    /// Makes contact ``index`` active (held, its cone) or inactive (its wrench 0).
    fn set_contact_active(&mut self, index: usize, active: bool) -> PyResult<()> {
        self.inner.set_contact_active(index, active).map_err(torque_to_py)?;
        self.active[index] = active;
        Ok(())
    }

    /// Solves one tick (the GIL released). ``rmp.InputError`` for a state
    /// or target of the wrong length (naming it) or an unknown frame;
    /// ``rmp.UndefinedError`` when the QP has no solution at this state.
    fn solve(
        &mut self,
        py: Python<'_>,
        state: &PyTorqueState,
        targets: &PyTorqueTargets,
    ) -> PyResult<PyTorqueSolution> {
        let mut frames = Vec::with_capacity(targets.frames.len());
        for task in &targets.frames {
            frames.push(FrameAccelerationTask {
                frame: guard(|| self.model.frame_id(&task.frame))?,
                acceleration: task.acceleration,
                angular_weight: task.angular_weight,
                linear_weight: task.linear_weight,
            });
        }
        let qp = &mut self.inner;
        let solution = py.detach(|| {
            let state = state.as_state();
            let targets = TorqueTargets {
                com_acceleration: targets.com_acceleration,
                angular_momentum_rate: targets.angular_momentum_rate,
                nominal_q: &targets.nominal_q,
                frames: &frames,
            };
            no_panic(|| qp.solve(&state, &targets).cloned().map_err(torque_to_py))
        });
        Ok(PyTorqueSolution { inner: solution? })
    }
}
