//! `rmp.control.StepPlanner` and its states and events, and
//! `rmp.control.capture_point`: the step planner of `rmp_control::planner`.

use nalgebra::Vector2;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use rmp_control::planner::{
    capture_point, convex_hull, inside_convex, ActiveSwing, CentroidalState, FootState, MeasuredState, PlannedStep,
    PlannerEvent, StepKind, StepPlanner,
};

use crate::control_config::{config_to_py, PyStepConfig, PyStepLimits};
use crate::control_swing::PySwingTrajectory;
use crate::convert::{array, finite_scalar, points2, reshape2, to_numpy1, vector3};
use crate::errors::{no_panic, InputError};

fn vector2(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector2<f64>> {
    Ok(Vector2::from(array::<2>(obj, name)?))
}

fn foot_index(foot: usize) -> PyResult<usize> {
    if foot < 2 {
        Ok(foot)
    } else {
        Err(InputError::new_err(format!(
            "foot must be 0 (left) or 1 (right), got {foot}"
        )))
    }
}

/// The measured CoM, its velocity and the centroidal angular momentum.
///
/// Args:
///     com: the CoM ``c`` (m, world), shape ``(3,)``.
///     com_velocity: its velocity (m/s), shape ``(3,)``.
///     angular_momentum: ``k_G`` about the CoM (kg m^2/s), shape ``(3,)``.
#[pyclass(module = "rmp.control", name = "CentroidalState", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyCentroidalState {
    pub inner: CentroidalState,
}

#[pymethods]
impl PyCentroidalState {
    #[new]
    fn new(
        com: &Bound<'_, PyAny>,
        com_velocity: &Bound<'_, PyAny>,
        angular_momentum: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: CentroidalState {
                com: vector3(com, "com")?,
                com_velocity: vector3(com_velocity, "com_velocity")?,
                angular_momentum: vector3(angular_momentum, "angular_momentum")?,
            },
        })
    }

    /// The CoM (m), shape ``(3,)``.
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.com.as_slice())
    }

    /// The CoM velocity (m/s), shape ``(3,)``.
    #[getter]
    fn com_velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.com_velocity.as_slice())
    }

    /// ``k_G`` (kg m^2/s), shape ``(3,)``.
    #[getter]
    fn angular_momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.angular_momentum.as_slice())
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "rmp.control.CentroidalState(com={:?}, com_velocity={:?}, angular_momentum={:?})",
            s.com.as_slice(),
            s.com_velocity.as_slice(),
            s.angular_momentum.as_slice()
        )
    }
}

/// One measured foot.
///
/// Args:
///     position: the foot frame's origin (m, world), shape ``(3,)``.
///     yaw: its heading, the rotation about the vertical (rad).
///     vertical_speed: its vertical velocity (m/s).
///     contact: a contact sensor's reading, or ``None``.
#[pyclass(module = "rmp.control", name = "FootState", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyFootState {
    pub inner: FootState,
}

#[pymethods]
impl PyFootState {
    #[new]
    #[pyo3(signature = (position, yaw, vertical_speed, contact = None))]
    fn new(position: &Bound<'_, PyAny>, yaw: f64, vertical_speed: f64, contact: Option<bool>) -> PyResult<Self> {
        Ok(Self {
            inner: FootState {
                position: vector3(position, "position")?,
                yaw: finite_scalar(yaw, "yaw")?,
                vertical_speed: finite_scalar(vertical_speed, "vertical_speed")?,
                contact,
            },
        })
    }

    /// The foot frame's origin (m), shape ``(3,)``.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.position.as_slice())
    }

    /// The heading (rad).
    #[getter]
    fn yaw(&self) -> f64 {
        self.inner.yaw
    }

    /// The vertical velocity (m/s).
    #[getter]
    fn vertical_speed(&self) -> f64 {
        self.inner.vertical_speed
    }

    /// The contact sensor's reading, or ``None``.
    #[getter]
    fn contact(&self) -> Option<bool> {
        self.inner.contact
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "rmp.control.FootState(position={:?}, yaw={}, vertical_speed={}, contact={:?})",
            s.position.as_slice(),
            s.yaw,
            s.vertical_speed,
            s.contact
        )
    }
}

/// The measured state of one tick: the centroidal state and the two feet
/// ``(left, right)``.
#[pyclass(module = "rmp.control", name = "MeasuredState", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyMeasuredState {
    pub inner: MeasuredState,
}

#[pymethods]
impl PyMeasuredState {
    #[new]
    fn new(centroidal: &PyCentroidalState, feet: (PyRef<'_, PyFootState>, PyRef<'_, PyFootState>)) -> Self {
        Self {
            inner: MeasuredState {
                centroidal: centroidal.inner,
                feet: [feet.0.inner, feet.1.inner],
            },
        }
    }

    /// The centroidal state.
    #[getter]
    fn centroidal(&self) -> PyCentroidalState {
        PyCentroidalState {
            inner: self.inner.centroidal,
        }
    }

    /// ``(left, right)``.
    #[getter]
    fn feet(&self) -> (PyFootState, PyFootState) {
        let [l, r] = self.inner.feet;
        (PyFootState { inner: l }, PyFootState { inner: r })
    }
}

/// What a step is for: ``Capture`` (to the capture point) or ``Closing``
/// (the other foot brought in after a wide step).
#[pyclass(module = "rmp.control", name = "StepKind", frozen, eq, eq_int)]
#[derive(Clone, Copy, PartialEq)]
pub enum PyStepKind {
    /// A step to the capture point.
    Capture,
    /// The other foot brought in after a wide step.
    Closing,
}

impl From<StepKind> for PyStepKind {
    fn from(k: StepKind) -> Self {
        match k {
            StepKind::Capture => Self::Capture,
            StepKind::Closing => Self::Closing,
        }
    }
}

/// A planned step: the swing ``foot`` (0 left, 1 right), its ``kind`` and
/// ``target`` (where its frame's origin lands, m, world).
#[pyclass(module = "rmp.control", name = "PlannedStep", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyPlannedStep {
    pub inner: PlannedStep,
}

#[pymethods]
impl PyPlannedStep {
    /// The swing foot (0 left, 1 right).
    #[getter]
    fn foot(&self) -> usize {
        self.inner.foot
    }

    /// Why.
    #[getter]
    fn kind(&self) -> PyStepKind {
        self.inner.kind.into()
    }

    /// Where the foot frame's origin lands (m), shape ``(3,)``.
    #[getter]
    fn target<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.target.as_slice())
    }

    fn __repr__(&self) -> String {
        let t = self.inner.target;
        format!(
            "rmp.control.PlannedStep(foot={}, kind={:?}, target=[{:.4}, {:.4}, {:.4}])",
            self.inner.foot, self.inner.kind, t.x, t.y, t.z
        )
    }
}

/// What :meth:`StepPlanner.update` did this tick. ``kind`` is ``"none"``
/// (standing, or swinging on), ``"started"`` (a swing starts: release the
/// foot), ``"replanned"`` (the swing's target moved) or ``"landed"`` (the
/// swing foot landed: hold it again); ``step`` is the step of ``"started"``
/// and ``"replanned"``, ``foot`` the foot of all but ``"none"``.
#[pyclass(module = "rmp.control", name = "PlannerEvent", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyPlannerEvent {
    pub inner: PlannerEvent,
}

#[pymethods]
impl PyPlannerEvent {
    /// ``"none"``, ``"started"``, ``"replanned"`` or ``"landed"``.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.inner {
            PlannerEvent::None => "none",
            PlannerEvent::Started(_) => "started",
            PlannerEvent::Replanned(_) => "replanned",
            PlannerEvent::Landed(_) => "landed",
        }
    }

    /// The step started or re-planned, else ``None``.
    #[getter]
    fn step(&self) -> Option<PyPlannedStep> {
        match self.inner {
            PlannerEvent::Started(s) | PlannerEvent::Replanned(s) => Some(PyPlannedStep { inner: s }),
            _ => None,
        }
    }

    /// The foot that starts, re-plans or lands, else ``None``.
    #[getter]
    fn foot(&self) -> Option<usize> {
        match self.inner {
            PlannerEvent::Started(s) | PlannerEvent::Replanned(s) => Some(s.foot),
            PlannerEvent::Landed(f) => Some(f),
            PlannerEvent::None => None,
        }
    }

    fn __repr__(&self) -> String {
        format!("rmp.control.PlannerEvent({:?})", self.inner)
    }
}

/// The swing in progress: its ``step``, reference ``trajectory``, the time
/// since lift-off ``elapsed`` (s) and the ``floor`` height at lift-off (m).
#[pyclass(module = "rmp.control", name = "ActiveSwing", frozen)]
pub struct PyActiveSwing {
    pub inner: ActiveSwing,
}

#[pymethods]
impl PyActiveSwing {
    /// The step.
    #[getter]
    fn step(&self) -> PyPlannedStep {
        PyPlannedStep { inner: self.inner.step }
    }

    /// Its reference path (a copy).
    #[getter]
    fn trajectory(&self) -> PySwingTrajectory {
        PySwingTrajectory {
            inner: self.inner.trajectory,
        }
    }

    /// Time since lift-off (s).
    #[getter]
    fn elapsed(&self) -> f64 {
        self.inner.elapsed
    }

    /// The floor's height at lift-off (m).
    #[getter]
    fn floor(&self) -> f64 {
        self.inner.floor
    }

    fn __repr__(&self) -> String {
        format!(
            "rmp.control.ActiveSwing(foot={}, elapsed={:.4}, floor={:.4})",
            self.inner.step.foot, self.inner.elapsed, self.inner.floor
        )
    }
}

/// The step planner: when to step, which foot, where, and closing steps,
/// from the capture point with the body's spin (rmp-control's ``planner``
/// module docs). Foot 0 is the left foot, 1 the right.
///
/// Args:
///     config: the :class:`StepConfig`.
#[pyclass(module = "rmp.control", name = "StepPlanner")]
pub struct PyStepPlanner {
    pub(crate) inner: StepPlanner,
}

#[pymethods]
impl PyStepPlanner {
    #[new]
    fn new(config: &PyStepConfig) -> PyResult<Self> {
        Ok(Self {
            inner: no_panic(|| StepPlanner::new(&config.inner).map_err(config_to_py))?,
        })
    }

    /// One tick of ``dt`` s (> 0): lands the swing foot or re-plans its
    /// target; standing, starts a closing step or a step when due.
    fn update(&mut self, state: &PyMeasuredState, dt: f64) -> PyResult<PyPlannerEvent> {
        let dt = finite_scalar(dt, "dt")?;
        if dt <= 0.0 {
            return Err(InputError::new_err(format!("dt must be positive, got {dt}")));
        }
        Ok(PyPlannerEvent {
            inner: no_panic(|| Ok(self.inner.update(&state.inner, dt)))?,
        })
    }

    /// The SI parameters.
    #[getter]
    fn limits(&self) -> PyStepLimits {
        PyStepLimits {
            inner: *self.inner.limits(),
        }
    }

    /// The swing in progress, or ``None``.
    #[getter]
    fn swing(&self) -> Option<PyActiveSwing> {
        self.inner.swing().map(|s| PyActiveSwing { inner: *s })
    }

    /// The number of steps started.
    #[getter]
    fn steps_taken(&self) -> usize {
        self.inner.steps_taken()
    }

    /// Whether ``point`` (xy, shape ``(2,)``) lies in the hull of both soles'
    /// vertices scaled by ``scale`` about their centroid.
    fn inside_support(&mut self, state: &PyMeasuredState, point: &Bound<'_, PyAny>, scale: f64) -> PyResult<bool> {
        let point = vector2(point, "point")?;
        let scale = finite_scalar(scale, "scale")?;
        no_panic(|| Ok(self.inner.inside_support(&state.inner, point, scale)))
    }

    /// ``origin`` (xy) clamped into the region reachable from ``stance`` by
    /// ``foot``, shape ``(2,)``.
    fn clamp_to_reach<'py>(
        &self,
        py: Python<'py>,
        stance: &PyFootState,
        foot: usize,
        origin: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let origin = vector2(origin, "origin")?;
        let out = self.inner.clamp_to_reach(&stance.inner, foot_index(foot)?, origin);
        Ok(to_numpy1(py, out.as_slice()))
    }
}

/// The capture point with the body's spin (m, xy), shape ``(2,)``:
/// ``c + (v + spin (k_G x e_z) / (M l)) / omega0``.
#[pyfunction(name = "capture_point")]
pub fn py_capture_point<'py>(
    py: Python<'py>,
    state: &PyCentroidalState,
    limits: &PyStepLimits,
    spin: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let spin = finite_scalar(spin, "spin")?;
    Ok(to_numpy1(
        py,
        capture_point(&state.inner, &limits.inner, spin).as_slice(),
    ))
}

/// The convex hull of ``points`` (shape ``(n, 2)``), counter-clockwise,
/// collinear points dropped, shape ``(m, 2)``.
#[pyfunction(name = "convex_hull")]
pub fn py_convex_hull<'py>(py: Python<'py>, points: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let mut pts: Vec<Vector2<f64>> = points2(points, "points")?
        .iter()
        .map(|p| Vector2::new(p[0], p[1]))
        .collect();
    let mut hull = vec![Vector2::zeros(); pts.len() + 1];
    let m = no_panic(|| Ok(convex_hull(&mut pts, &mut hull)))?;
    let flat = hull[..m].iter().flat_map(|p| [p.x, p.y]).collect();
    reshape2(py, flat, m, 2)
}

/// Whether ``point`` (shape ``(2,)``) is inside or on the
/// counter-clockwise convex polygon ``hull`` (shape ``(n, 2)``).
#[pyfunction(name = "inside_convex")]
pub fn py_inside_convex(hull: &Bound<'_, PyAny>, point: &Bound<'_, PyAny>) -> PyResult<bool> {
    let hull: Vec<Vector2<f64>> = points2(hull, "hull")?
        .iter()
        .map(|p| Vector2::new(p[0], p[1]))
        .collect();
    Ok(inside_convex(&hull, vector2(point, "point")?))
}
