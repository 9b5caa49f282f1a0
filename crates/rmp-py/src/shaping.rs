//! `rmp.ShapingResult`, the outcome of `Model.shape_inertia` (eq. 38).

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use rmp_core::algorithm::shaping::{ShapingResult, Termination};

use crate::convert::{pose_to_numpy, to_numpy1};

/// The outcome of :meth:`Model.shape_inertia`.
///
/// Attributes:
///     q: final joint vector, shape ``(nq,)`` (within the URDF limits).
///     base: final base pose, 4x4 (contacts, if any, held in place).
///     converged: the cost reached ``tol``.
///     termination: ``"converged"``, ``"stalled"`` (no step lowers the cost: a
///         local minimum or an unreachable target), ``"iteration_limit"`` or
///         ``"contacts_not_held"`` (the contacts could not be held to 1e-12:
///         at the start, or by any step tried since the last accepted one).
///     iterations: number of accepted iterations.
///     cost: the relative cost (the weighted Frobenius norm of the inertia
///         error over ``(M L^2)^2`` plus the weighted CoM error over
///         ``(M L)^2``, ``L`` the robot's RMS radius) before the first
///         iteration and after each accepted one, shape ``(iterations + 1,)``.
///     contact_residual: the largest contact pose error at the result, the
///         largest of position (m) and rotation angle (rad) errors; at most
///         ``1e-12`` unless ``termination == "contacts_not_held"``.
#[pyclass(module = "rmp", name = "ShapingResult", frozen, get_all)]
pub struct PyShapingResult {
    /// Final joint vector.
    q: Py<PyArray1<f64>>,
    /// Final base pose (4x4).
    base: Py<PyArray2<f64>>,
    /// Whether the cost reached `tol`.
    converged: bool,
    /// `"converged"`, `"stalled"`, `"iteration_limit"` or `"contacts_not_held"`.
    termination: &'static str,
    /// Accepted iterations.
    iterations: usize,
    /// Cost history.
    cost: Py<PyArray1<f64>>,
    /// Largest contact pose error (m and rad).
    contact_residual: f64,
}

impl PyShapingResult {
    pub fn new(py: Python<'_>, r: &ShapingResult) -> Self {
        Self {
            q: to_numpy1(py, &r.q).unbind(),
            base: pose_to_numpy(py, &r.base).unbind(),
            converged: r.converged(),
            termination: match r.termination {
                Termination::Converged => "converged",
                Termination::Stalled => "stalled",
                Termination::IterationLimit => "iteration_limit",
                Termination::ContactsNotHeld => "contacts_not_held",
            },
            iterations: r.iterations,
            cost: to_numpy1(py, &r.cost).unbind(),
            contact_residual: r.contact_residual,
        }
    }
}

#[pymethods]
impl PyShapingResult {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let cost = self.cost.bind(py);
        let last: f64 = cost.get_item(cost.len()? - 1)?.extract()?;
        Ok(format!(
            "rmp.ShapingResult(termination='{}', iterations={}, cost={:.3e}, contact_residual={:.1e})",
            self.termination, self.iterations, last, self.contact_residual
        ))
    }
}
