//! `rmp.Kinematics`: forward kinematics evaluated once at a configuration,
//! then any number of quantities read from it (Rust's `*_from_kinematics`).

use std::sync::Mutex;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use rmp_core::algorithm::{self, InertiaFrame};
use rmp_core::{Model, RmpError, Se3, Workspace};

use crate::convert::{pose_to_numpy, to_numpy1, to_numpy2};
use crate::errors::{guard, to_py};
use crate::model::{parse_frame, PyModel};

/// The forward kinematics of a model at one configuration, made by
/// :meth:`Model.kinematics`. Every method reads from it without running the
/// kinematics again, and returns exactly (to the bit) what the one-shot
/// method of :class:`Model` returns for the same ``q`` and ``base``: use it
/// when a control tick or an analysis needs several quantities at one
/// configuration.
///
/// It keeps a reference to its model and a copy of ``q`` and ``base``
/// (:attr:`q`, :attr:`base`); it is immutable and thread-safe.
#[pyclass(module = "rmp", name = "Kinematics", frozen)]
pub struct PyKinematics {
    model: Py<PyModel>,
    q: Vec<f64>,
    base: Se3,
    /// The workspace after `forward_kinematics`; the methods write only its
    /// scratch buffers (Jacobians, subtree inertias), never the poses.
    ws: Mutex<Workspace>,
}

impl PyKinematics {
    /// Runs the forward kinematics of `model` at `(q, base)` (inputs checked).
    pub(crate) fn new(py: Python<'_>, model: Py<PyModel>, q: Vec<f64>, base: Se3) -> PyResult<Self> {
        let core = model.get().model();
        let ws = py.detach(|| {
            guard(|| {
                let mut ws = Workspace::new(core);
                algorithm::forward_kinematics(core, &mut ws, &q, &base)?;
                Ok(ws)
            })
        })?;
        Ok(Self {
            model,
            q,
            base,
            ws: Mutex::new(ws),
        })
    }

    /// Runs `f` on the model and the evaluated workspace with the GIL
    /// released; panics and core errors become Python exceptions.
    fn read<R, F>(&self, py: Python<'_>, f: F) -> PyResult<R>
    where
        R: Send,
        F: FnOnce(&Model, &mut Workspace) -> Result<R, RmpError> + Send,
    {
        let model = self.model.get().model();
        let ws = &self.ws;
        py.detach(|| {
            guard(|| {
                // A panic mid-way leaves the poses intact (only scratch
                // buffers are written), so a poisoned lock is still usable.
                let mut ws = ws.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
                f(model, &mut ws)
            })
        })
    }

    fn frame_id(&self, name: &str) -> PyResult<usize> {
        self.model.get().model().frame_id(name).map_err(to_py)
    }
}

#[pymethods]
impl PyKinematics {
    /// The model these kinematics belong to.
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model.clone_ref(py)
    }

    /// The joint vector they were evaluated at (a copy), shape ``(nq,)``.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, &self.q)
    }

    /// The world-from-base 4x4 transform they were evaluated at (a copy).
    #[getter]
    fn base<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        pose_to_numpy(py, &self.base)
    }

    /// The CoM ``r_G`` in world coordinates, shape ``(3,)``: as :meth:`Model.com`.
    fn com<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = self.read(py, |m, ws| algorithm::center_of_mass_from_kinematics(m, ws))?;
        Ok(to_numpy1(py, c.as_slice()))
    }

    /// The CRB inertia (eq. 12), 6x6, angular-first: as :meth:`Model.crb_inertia`.
    ///
    /// Args:
    ///     frame: ``"world"``, ``"base"`` or ``"centroidal"``.
    #[pyo3(signature = (frame = "world"))]
    fn crb_inertia<'py>(&self, py: Python<'py>, frame: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let frame: InertiaFrame = parse_frame(frame)?;
        let inertia = self.read(py, |m, ws| algorithm::crb_inertia_from_kinematics(m, ws, frame))?;
        Ok(to_numpy2(py, &inertia.matrix()))
    }

    /// The world pose (4x4) of a link or frame: as :meth:`Model.frame_pose`.
    fn frame_pose<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let id = self.frame_id(name)?;
        let t = self.read(py, |m, ws| Ok(algorithm::frame_pose(m, ws, id)))?;
        Ok(pose_to_numpy(py, &t))
    }

    /// The body Jacobian of a link or frame, shape ``(6, nv)``: as
    /// :meth:`Model.frame_jacobian`.
    fn frame_jacobian<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let id = self.frame_id(name)?;
        let jac = self.read(py, |m, ws| {
            algorithm::frame_jacobian_from_kinematics(m, ws, id).cloned()
        })?;
        Ok(to_numpy2(py, &jac))
    }

    /// The CoM Jacobian, shape ``(3, nv)``: as :meth:`Model.com_jacobian`.
    fn com_jacobian<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let jac = self.read(py, |m, ws| algorithm::com_jacobian_from_kinematics(m, ws).cloned())?;
        Ok(to_numpy2(py, &jac))
    }

    /// The centroidal momentum matrix ``A_G``, shape ``(6, nv)``: as
    /// :meth:`Model.centroidal_momentum_matrix`.
    fn centroidal_momentum_matrix<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = self.read(py, |m, ws| {
            algorithm::centroidal_momentum_matrix_from_kinematics(m, ws).cloned()
        })?;
        Ok(to_numpy2(py, &a))
    }

    /// The equimomental ellipsoid (eq. 18), ``(semi_axes, rotation)``: as
    /// :meth:`Model.equimomental_ellipsoid`.
    #[allow(clippy::type_complexity)]
    fn equimomental_ellipsoid<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>)> {
        let e = self.read(py, |m, ws| algorithm::equimomental_ellipsoid_from_kinematics(m, ws))?;
        Ok((to_numpy1(py, e.semi_axes.as_slice()), to_numpy2(py, &e.rotation)))
    }

    fn __repr__(&self) -> String {
        format!(
            "rmp.Kinematics(model={:?}, nq={})",
            self.model.get().model().name(),
            self.q.len()
        )
    }
}
