//! `rmp.control.SwingShape`, `SwingTrajectory`, `TouchdownThresholds`,
//! `FootSignal`: the swing foot's path and touchdown of `rmp_control::swing`.

use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use rmp_control::swing::{FootSignal, SwingShape, SwingTrajectory, TouchdownThresholds};

use crate::convert::{finite_scalar, to_numpy1, vector3};
use crate::errors::InputError;

/// A positive, finite scalar, or an `InputError` naming it.
fn positive(value: f64, name: &str) -> PyResult<f64> {
    let value = finite_scalar(value, name)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(InputError::new_err(format!("{name} must be positive, got {value}")))
    }
}

/// A non-negative, finite scalar, or an `InputError` naming it.
fn non_negative(value: f64, name: &str) -> PyResult<f64> {
    let value = finite_scalar(value, name)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(InputError::new_err(format!("{name} must be >= 0, got {value}")))
    }
}

/// The swing's shape.
///
/// Args:
///     duration: the swing duration ``T`` (s, > 0).
///     height: the bump's height at mid-swing (m).
///     touchdown_speed: the downward speed at and after the end (m/s).
///     min_segment: a re-target's segment lasts at least this long (s, > 0).
#[pyclass(module = "rmp.control", name = "SwingShape", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PySwingShape {
    pub inner: SwingShape,
}

#[pymethods]
impl PySwingShape {
    #[new]
    fn new(duration: f64, height: f64, touchdown_speed: f64, min_segment: f64) -> PyResult<Self> {
        Ok(Self {
            inner: SwingShape {
                duration: positive(duration, "duration")?,
                height: non_negative(height, "height")?,
                touchdown_speed: non_negative(touchdown_speed, "touchdown_speed")?,
                min_segment: positive(min_segment, "min_segment")?,
            },
        })
    }

    /// ``T`` (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    /// The apex height above the straight line (m).
    #[getter]
    fn height(&self) -> f64 {
        self.inner.height
    }

    /// The touchdown speed (m/s).
    #[getter]
    fn touchdown_speed(&self) -> f64 {
        self.inner.touchdown_speed
    }

    /// The shortest re-target segment (s).
    #[getter]
    fn min_segment(&self) -> f64 {
        self.inner.min_segment
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "rmp.control.SwingShape(duration={}, height={}, touchdown_speed={}, min_segment={})",
            s.duration, s.height, s.touchdown_speed, s.min_segment
        )
    }
}

/// A swing foot's reference: a quintic per axis from the start (at rest, or
/// at ``velocity`` with :meth:`with_start_velocity`) to the target, at rest
/// in the plane and coming down at the touchdown speed, plus a height bump;
/// re-targetable mid-swing with position, velocity and acceleration
/// continuous.
///
/// Args:
///     shape: the :class:`SwingShape`.
///     start: the foot's position at lift-off (m, world), shape ``(3,)``.
///     target: where it lands (m, world), shape ``(3,)``.
#[pyclass(module = "rmp.control", name = "SwingTrajectory", eq)]
#[derive(Clone, PartialEq)]
pub struct PySwingTrajectory {
    pub inner: SwingTrajectory,
}

/// Position, velocity and acceleration as a tuple of three `(3,)` arrays.
pub fn sample_tuple<'py>(py: Python<'py>, sample: [Vector3<f64>; 3]) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, sample.iter().map(|v| to_numpy1(py, v.as_slice())))
}

#[pymethods]
impl PySwingTrajectory {
    #[new]
    fn new(shape: &PySwingShape, start: &Bound<'_, PyAny>, target: &Bound<'_, PyAny>) -> PyResult<Self> {
        Ok(Self {
            inner: SwingTrajectory::new(shape.inner, vector3(start, "start")?, vector3(target, "target")?),
        })
    }

    /// A swing from ``start`` leaving at ``velocity`` (m/s, the lift-off velocity).
    #[staticmethod]
    fn with_start_velocity(
        shape: &PySwingShape,
        start: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        Ok(Self {
            inner: SwingTrajectory::with_start_velocity(
                shape.inner,
                vector3(start, "start")?,
                vector3(velocity, "velocity")?,
                vector3(target, "target")?,
            ),
        })
    }

    /// The target (m), shape ``(3,)``.
    #[getter]
    fn target<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.target().as_slice())
    }

    /// The time at which the foot reaches the target (s since lift-off).
    #[getter]
    fn end_time(&self) -> f64 {
        self.inner.end_time()
    }

    /// The shape.
    #[getter]
    fn shape(&self) -> PySwingShape {
        PySwingShape {
            inner: *self.inner.shape(),
        }
    }

    /// ``(position, velocity, acceleration)`` at ``t`` s after lift-off,
    /// each shape ``(3,)`` (m, m/s, m/s^2).
    fn sample<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyTuple>> {
        let t = finite_scalar(t, "t")?;
        sample_tuple(py, self.inner.sample(t))
    }

    /// Moves the target at time ``t`` (s since lift-off): a new segment from
    /// the path's state at ``t``, ending at the current end time or
    /// ``min_segment`` after ``t``, whichever is later.
    fn retarget(&mut self, t: f64, target: &Bound<'_, PyAny>) -> PyResult<()> {
        let t = finite_scalar(t, "t")?;
        self.inner.retarget(t, vector3(target, "target")?);
        Ok(())
    }

    fn __repr__(&self) -> String {
        let p = self.inner.target();
        format!(
            "rmp.control.SwingTrajectory(target=[{:.4}, {:.4}, {:.4}], end_time={:.4})",
            p.x,
            p.y,
            p.z,
            self.inner.end_time()
        )
    }
}

/// What is measured of a swing foot.
///
/// Args:
///     contact: a contact sensor's reading, or ``None`` (then the height and
///         speed tell).
///     height: the sole's height above the floor (m).
///     vertical_speed: the foot's vertical velocity (m/s, up positive).
#[pyclass(module = "rmp.control", name = "FootSignal", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyFootSignal {
    pub inner: FootSignal,
}

#[pymethods]
impl PyFootSignal {
    #[new]
    fn new(contact: Option<bool>, height: f64, vertical_speed: f64) -> PyResult<Self> {
        Ok(Self {
            inner: FootSignal {
                contact,
                height: finite_scalar(height, "height")?,
                vertical_speed: finite_scalar(vertical_speed, "vertical_speed")?,
            },
        })
    }

    /// The contact sensor's reading, or ``None``.
    #[getter]
    fn contact(&self) -> Option<bool> {
        self.inner.contact
    }

    /// The sole's height above the floor (m).
    #[getter]
    fn height(&self) -> f64 {
        self.inner.height
    }

    /// The vertical velocity (m/s).
    #[getter]
    fn vertical_speed(&self) -> f64 {
        self.inner.vertical_speed
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "rmp.control.FootSignal(contact={:?}, height={}, vertical_speed={})",
            s.contact, s.height, s.vertical_speed
        )
    }
}

/// The thresholds that tell contact release and touchdown.
///
/// Args:
///     earliest: no touchdown before this time since lift-off (s).
///     height: sole height above the floor under which the foot may touch (m).
///     rest_speed: downward speed under which such a foot has landed (m/s).
#[pyclass(module = "rmp.control", name = "TouchdownThresholds", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyTouchdownThresholds {
    pub inner: TouchdownThresholds,
}

#[pymethods]
impl PyTouchdownThresholds {
    #[new]
    fn new(earliest: f64, height: f64, rest_speed: f64) -> PyResult<Self> {
        Ok(Self {
            inner: TouchdownThresholds {
                earliest: non_negative(earliest, "earliest")?,
                height: non_negative(height, "height")?,
                rest_speed: non_negative(rest_speed, "rest_speed")?,
            },
        })
    }

    /// The earliest touchdown (s).
    #[getter]
    fn earliest(&self) -> f64 {
        self.inner.earliest
    }

    /// The touching height (m).
    #[getter]
    fn height(&self) -> f64 {
        self.inner.height
    }

    /// The resting speed (m/s).
    #[getter]
    fn rest_speed(&self) -> f64 {
        self.inner.rest_speed
    }

    /// Whether the foot is on the ground: the contact signal where there is
    /// one, else the sole within ``height`` of the floor and moving down
    /// slower than ``rest_speed`` (or up).
    fn touching(&self, foot: &PyFootSignal) -> bool {
        self.inner.touching(&foot.inner)
    }

    /// Whether the swing foot has landed ``t`` s after lift-off.
    fn landed(&self, t: f64, foot: &PyFootSignal) -> PyResult<bool> {
        Ok(self.inner.landed(finite_scalar(t, "t")?, &foot.inner))
    }

    /// Whether a foot commanded off the ground has left it.
    fn released(&self, foot: &PyFootSignal) -> bool {
        self.inner.released(&foot.inner)
    }

    fn __repr__(&self) -> String {
        let s = &self.inner;
        format!(
            "rmp.control.TouchdownThresholds(earliest={}, height={}, rest_speed={})",
            s.earliest, s.height, s.rest_speed
        )
    }
}
