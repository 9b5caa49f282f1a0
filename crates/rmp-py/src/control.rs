//! `rmp.control.BalanceController`, `BalanceRegulator` and `DesiredMotion`:
//! the balance controller of `rmp_control`.

use std::collections::HashMap;
use std::sync::{Mutex, MutexGuard};

use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use rmp_control::{
    BalanceController, BalanceRegulator, Contact, ContactKind, ControllerConfig, DesiredMotion, FrameMotion,
    LevelStatus, RegulatorGains, TickOutput, MAX_FRAME_MOTIONS,
};
use rmp_core::{Model, Se3, Twist};

use crate::convert::{matrix3, pose, to_numpy1, to_numpy2, vector, vector3};
use crate::errors::{guard, InputError};
use crate::model::PyModel;

/// A desired RMP motion, the input of :meth:`BalanceController.tick`.
///
/// Args:
///     com: CoM position reference (m, world), fed back with the
///         controller's ``com_gain`` (0 by default).
///     com_velocity: CoM velocity (m/s, world).
///     angular_momentum: centroidal angular momentum ``k_G`` (kg m^2/s,
///         about the CoM, world axes).
///     crb_inertia: target centroidal rotational CRB inertia (3x3, kg m^2),
///         approached at the controller's ``inertia_gain``; ``None`` skips
///         level 3.
#[pyclass(module = "rmp.control", name = "DesiredMotion", frozen)]
pub struct PyDesiredMotion {
    pub inner: DesiredMotion,
}

#[pymethods]
impl PyDesiredMotion {
    #[new]
    #[pyo3(signature = (com, com_velocity, angular_momentum, crb_inertia = None))]
    fn new(
        com: &Bound<'_, PyAny>,
        com_velocity: &Bound<'_, PyAny>,
        angular_momentum: &Bound<'_, PyAny>,
        crb_inertia: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let inner = DesiredMotion {
            com: vector3(com, "com")?,
            com_velocity: vector3(com_velocity, "com_velocity")?,
            angular_momentum: vector3(angular_momentum, "angular_momentum")?,
            crb_inertia: match crb_inertia.filter(|o| !o.is_none()) {
                Some(o) => Some(matrix3(o, "crb_inertia")?),
                None => None,
            },
            frame_motions: [None; MAX_FRAME_MOTIONS],
        };
        guard(|| inner.check())?;
        Ok(Self { inner })
    }

    /// CoM position reference (m), shape ``(3,)``.
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.com.as_slice())
    }

    /// CoM velocity (m/s), shape ``(3,)``.
    #[getter]
    fn com_velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.com_velocity.as_slice())
    }

    /// Centroidal angular momentum (kg m^2/s), shape ``(3,)``.
    #[getter]
    fn angular_momentum<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, self.inner.angular_momentum.as_slice())
    }

    /// Target centroidal rotational CRB inertia (3x3), or ``None``.
    #[getter]
    fn crb_inertia<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        self.inner.crb_inertia.as_ref().map(|m| to_numpy2(py, m))
    }

    fn __repr__(&self) -> String {
        let v = |x: &Vector3<f64>| format!("[{:.4}, {:.4}, {:.4}]", x.x, x.y, x.z);
        format!(
            "rmp.control.DesiredMotion(com={}, com_velocity={}, angular_momentum={}, crb_inertia={})",
            v(&self.inner.com),
            v(&self.inner.com_velocity),
            v(&self.inner.angular_momentum),
            if self.inner.crb_inertia.is_some() {
                "array"
            } else {
                "None"
            }
        )
    }
}

/// A `DesiredMotion` or a mapping with its keys.
fn desired_motion(obj: &Bound<'_, PyAny>) -> PyResult<DesiredMotion> {
    if let Ok(d) = obj.cast::<PyDesiredMotion>() {
        return Ok(d.get().inner);
    }
    let Ok(dict) = obj.cast::<PyDict>() else {
        return Err(InputError::new_err(
            "desired must be an rmp.DesiredMotion or a dict with keys com, com_velocity, angular_momentum \
             (and optionally crb_inertia)",
        ));
    };
    let get = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        dict.get_item(key)?
            .ok_or_else(|| InputError::new_err(format!("desired has no key '{key}'")))
    };
    let inertia = dict.get_item("crb_inertia")?;
    let d = DesiredMotion {
        com: vector3(&get("com")?, "desired['com']")?,
        com_velocity: vector3(&get("com_velocity")?, "desired['com_velocity']")?,
        angular_momentum: vector3(&get("angular_momentum")?, "desired['angular_momentum']")?,
        crb_inertia: match inertia.filter(|o| !o.is_none()) {
            Some(o) => Some(matrix3(&o, "desired['crb_inertia']")?),
            None => None,
        },
        frame_motions: [None; MAX_FRAME_MOTIONS],
    };
    guard(|| d.check())?;
    Ok(d)
}

/// The lock of `what` (the controller or the regulator); a lock poisoned by
/// a panic in another thread is an error, not a panic here.
fn locked<'a, T>(inner: &'a Mutex<T>, what: &str) -> PyResult<MutexGuard<'a, T>> {
    inner
        .lock()
        .map_err(|_| InputError::new_err(format!("the {what} failed in another thread")))
}

/// `(frame name, angular velocity (3,) or None, linear velocity (3,) or None)`,
/// or a sequence of up to [`MAX_FRAME_MOTIONS`] of them, as frame motions.
fn parse_frame_motions(model: &Model, obj: &Bound<'_, PyAny>) -> PyResult<[Option<FrameMotion>; MAX_FRAME_MOTIONS]> {
    let shape = || {
        InputError::new_err(format!(
            "frame_motion must be (frame name, angular_velocity (3,) or None, linear_velocity (3,) or None), \
             or a list of up to {MAX_FRAME_MOTIONS} of them"
        ))
    };
    let one = obj.extract::<(String, Bound<'_, PyAny>, Bound<'_, PyAny>)>();
    let list = match one {
        Ok(m) => vec![m],
        Err(_) => obj
            .extract::<Vec<(String, Bound<'_, PyAny>, Bound<'_, PyAny>)>>()
            .map_err(|_| shape())?,
    };
    if list.len() > MAX_FRAME_MOTIONS {
        return Err(shape());
    }
    let part = |o: &Bound<'_, PyAny>, what: &str| -> PyResult<Option<Vector3<f64>>> {
        if o.is_none() {
            Ok(None)
        } else {
            vector3(o, what).map(Some)
        }
    };
    let mut out = [None; MAX_FRAME_MOTIONS];
    for (slot, (frame, angular, linear)) in out.iter_mut().zip(&list) {
        *slot = Some(FrameMotion {
            frame: guard(|| model.frame_id(frame))?,
            angular_velocity: part(angular, "frame_motion angular_velocity")?,
            linear_velocity: part(linear, "frame_motion linear_velocity")?,
        });
    }
    Ok(out)
}

/// `[(frame name, (x, y, z)), ...]` as frame indices and points.
fn support_points_of(model: &Model, points: &Bound<'_, PyAny>) -> PyResult<Vec<(usize, Vector3<f64>)>> {
    let points: Vec<(String, [f64; 3])> = points
        .extract()
        .map_err(|_| InputError::new_err("support_points must be a sequence of (frame name, (x, y, z)) pairs"))?;
    points
        .iter()
        .map(|(name, p)| Ok((guard(|| model.frame_id(name))?, Vector3::from(*p))))
        .collect()
}

/// The measured state `(q, base, qd, base_twist)` of a robot with `n`
/// joints, validated.
fn state(
    n: usize,
    q: &Bound<'_, PyAny>,
    base: &Bound<'_, PyAny>,
    qd: &Bound<'_, PyAny>,
    base_twist: &Bound<'_, PyAny>,
) -> PyResult<(Vec<f64>, Se3, Vec<f64>, Twist)> {
    Ok((
        vector(q, "q", n)?,
        pose(base, "base")?,
        vector(qd, "qd", n)?,
        Twist::from_column_slice(&vector(base_twist, "base_twist", 6)?),
    ))
}

fn frame_ids(model: &Model, names: &[String]) -> PyResult<Vec<usize>> {
    names
        .iter()
        .map(|n| guard(|| model.frame_id(n)))
        .collect::<PyResult<Vec<usize>>>()
}

fn names(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<String>> {
    if obj.extract::<String>().is_ok() {
        return Err(InputError::new_err(format!(
            "{what} must be a sequence of frame names, not one string"
        )));
    }
    obj.extract::<Vec<String>>()
        .map_err(|_| InputError::new_err(format!("{what} must be a sequence of frame names")))
}

fn level_name(s: LevelStatus) -> &'static str {
    match s {
        LevelStatus::Solved => "solved",
        LevelStatus::Skipped => "skipped",
        LevelStatus::Failed => "failed",
    }
}

/// A control-rate balance controller: each tick, joint velocities and the
/// base twist from a hierarchy of QPs (strict priorities, clarabel): 1. the
/// contacts held (6D at ``contacts``, 3D at ``point_contacts``; a contact
/// can be released for a step, :meth:`set_contact_active`); 2. the CoM
/// velocity and the centroidal angular momentum (and a ``frame_motion``);
/// 3. the rate of the centroidal CRB inertia toward a target; 4. posture
/// toward ``nominal_q``.
/// At every level the joints stay within their position limits over the
/// tick (less ``position_margin``) and within their velocity limits.
///
/// Args:
///     model: the robot (floating base for a standing humanoid).
///     contacts: frames of flat (6D) foot contacts.
///     dt: the tick (s).
///     point_contacts: frames of point (3D) contacts.
///     com_weight: weight of the CoM velocity rows (per m/s).
///     frame_weight: weight of a ``frame_motion``'s rows (per m/s, rad/s).
///     angular_momentum_weight: weight of the ``k_G / (M L)`` rows (per m/s;
///         ``M`` the mass, ``L`` the robot's RMS radius).
///     com_gain: CoM position feedback (1/s) on ``desired.com``.
///     inertia_gain: rate (1/s) at which the CRB inertia approaches its target.
///     posture_gain: rate (1/s) at which ``q`` approaches ``nominal_q``.
///     velocity_limit: joint velocity limit (rad/s), one for all joints or
///         one per joint.
///     position_margin: distance (rad) kept from the position limits.
///     inertia_damping: damping of level 3 (see the Rust docs), default 1e-3.
///     nominal_q: posture of level 4; ``None``: the ``q`` of the first tick.
///     last_level: last level solved (2, 3 or 4).
#[pyclass(module = "rmp.control", name = "BalanceController", frozen)]
pub struct PyBalanceController {
    inner: Mutex<BalanceController>,
}

/// The tick's outputs as numpy: `(qd, base_twist)`.
fn outputs<'py>(py: Python<'py>, out: &(Vec<f64>, Twist)) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(
        py,
        [
            to_numpy1(py, &out.0).into_any(),
            to_numpy1(py, out.1.as_slice()).into_any(),
        ],
    )
}

impl PyBalanceController {
    #[allow(clippy::too_many_arguments)]
    fn run_tick(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        base: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        base_twist: &Bound<'_, PyAny>,
        mut desired: DesiredMotion,
        frame_motion: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<(Vec<f64>, Twist)> {
        let mut controller = locked(&self.inner, "controller")?;
        let (q, base, qd, v0) = state(controller.model().nq(), q, base, qd, base_twist)?;
        if let Some(m) = frame_motion.filter(|o| !o.is_none()) {
            desired.frame_motions = parse_frame_motions(controller.model(), m)?;
            guard(|| desired.check())?;
        }
        let c = &mut *controller;
        py.detach(|| {
            guard(|| {
                let out: &TickOutput = c.tick(&q, &base, &qd, &v0, &desired)?;
                Ok((out.joint_velocities.clone(), out.base_twist))
            })
        })
    }
}

#[pymethods]
impl PyBalanceController {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (
        model, contacts, dt, *, point_contacts = None, com_weight = 1.0, frame_weight = 1.0, angular_momentum_weight = 1.0,
        com_gain = 0.0, inertia_gain = 2.0, posture_gain = 2.0, velocity_limit = None, position_margin = 0.01,
        inertia_damping = 1e-3, nominal_q = None, last_level = 4
    ))]
    fn new(
        model: &Bound<'_, PyModel>,
        contacts: &Bound<'_, PyAny>,
        dt: f64,
        point_contacts: Option<&Bound<'_, PyAny>>,
        com_weight: f64,
        frame_weight: f64,
        angular_momentum_weight: f64,
        com_gain: f64,
        inertia_gain: f64,
        posture_gain: f64,
        velocity_limit: Option<&Bound<'_, PyAny>>,
        position_margin: f64,
        inertia_damping: f64,
        nominal_q: Option<&Bound<'_, PyAny>>,
        last_level: usize,
    ) -> PyResult<Self> {
        let model = model.get().model();
        let mut list = Vec::new();
        for f in frame_ids(model, &names(contacts, "contacts")?)? {
            list.push(Contact {
                frame: f,
                kind: ContactKind::Surface,
            });
        }
        if let Some(p) = point_contacts.filter(|o| !o.is_none()) {
            for f in frame_ids(model, &names(p, "point_contacts")?)? {
                list.push(Contact {
                    frame: f,
                    kind: ContactKind::Point,
                });
            }
        }
        let mut config = ControllerConfig {
            com_weight,
            frame_weight,
            angular_momentum_weight,
            com_gain,
            inertia_gain,
            posture_gain,
            position_margin,
            inertia_damping,
            last_level,
            ..ControllerConfig::default()
        };
        if let Some(v) = velocity_limit.filter(|o| !o.is_none()) {
            match v.extract::<f64>() {
                Ok(x) => config.velocity_limit = x,
                Err(_) => config.velocity_limits = Some(vector(v, "velocity_limit", model.nq())?),
            }
        }
        if let Some(q) = nominal_q.filter(|o| !o.is_none()) {
            config.nominal_q = Some(vector(q, "nominal_q", model.nq())?);
        }
        let controller = guard(|| BalanceController::new(model, &list, dt, config))?;
        Ok(Self {
            inner: Mutex::new(controller),
        })
    }

    /// One tick: from the measured state (``q`` (nq,), ``base`` 4x4,
    /// ``qd`` (nq,), ``base_twist`` (6,) the body twist ``[w; v]``) and the
    /// desired motion (a :class:`DesiredMotion` or a dict with its keys),
    /// the commanded ``(qd, base_twist)``: shapes ``(nq,)`` and ``(6,)``.
    /// ``frame_motion=(frame, angular_velocity, linear_velocity)`` (or a list
    /// of up to two) adds frames' velocities to level 2 (rad/s, and m/s of
    /// the origin, world axes; either may be ``None``, free; weighted by
    /// ``frame_weight``), e.g. a swing foot's and the torso's angular velocity.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (q, base, qd, base_twist, desired, *, frame_motion = None))]
    fn tick<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        base_twist: &Bound<'py, PyAny>,
        desired: &Bound<'py, PyAny>,
        frame_motion: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let desired = desired_motion(desired)?;
        let out = self.run_tick(py, q, base, qd, base_twist, desired, frame_motion)?;
        outputs(py, &out)
    }

    /// ``regulator.desired(...)`` then :meth:`tick`, in one call.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (q, base, qd, base_twist, regulator, *, frame_motion = None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        base_twist: &Bound<'py, PyAny>,
        regulator: &Bound<'py, PyBalanceRegulator>,
        frame_motion: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let desired = regulator.get().run(py, q, base, qd, base_twist)?;
        let out = self.run_tick(py, q, base, qd, base_twist, desired, frame_motion)?;
        outputs(py, &out)
    }

    /// Holds (``True``) or releases (``False``) the contact at ``frame`` from
    /// the next tick on: a released foot can swing, driven by ``frame_motion``
    /// in :meth:`tick`; held again, it is fixed where it then is.
    fn set_contact_active(&self, frame: &str, active: bool) -> PyResult<()> {
        let mut c = locked(&self.inner, "controller")?;
        let id = guard(|| c.model().frame_id(frame))?;
        let Some(index) = c.contacts().iter().position(|k| k.frame == id) else {
            return Err(InputError::new_err(format!(
                "'{frame}' is not one of the controller's contacts"
            )));
        };
        guard(|| c.set_contact_active(index, active))
    }

    /// The contacts and whether each is held: ``{frame name: bool}``.
    #[getter]
    fn contact_active(&self) -> PyResult<HashMap<String, bool>> {
        let c = locked(&self.inner, "controller")?;
        let frames = c.model().frames();
        Ok(c.contacts()
            .iter()
            .zip(c.contact_active())
            .map(|(k, &a)| (frames[k.frame].name.clone(), a))
            .collect())
    }

    /// Diagnostics of the last tick: ``contact_residual`` (max ``|J_c v|``),
    /// ``task_residuals`` (weighted residual norms of levels 2-4),
    /// ``levels`` (``"solved"``, ``"skipped"`` or ``"failed"`` for levels 2-4),
    /// ``iterations`` (clarabel's iterations of levels 2-4; 0 for a level
    /// solved by the exact active-set method), and the
    /// measured ``com``, ``com_velocity``, ``angular_momentum``, ``crb_inertia``.
    fn last_tick<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = locked(&self.inner, "controller")?;
        let out = c.last_output();
        let d = PyDict::new(py);
        d.set_item("contact_residual", out.contact_residual)?;
        d.set_item("task_residuals", to_numpy1(py, &out.task_residuals))?;
        d.set_item("levels", out.levels.map(level_name).to_vec())?;
        d.set_item("iterations", out.iterations.to_vec())?;
        d.set_item("com", to_numpy1(py, out.com.as_slice()))?;
        d.set_item("com_velocity", to_numpy1(py, out.com_velocity.as_slice()))?;
        d.set_item("angular_momentum", to_numpy1(py, out.angular_momentum.as_slice()))?;
        d.set_item("crb_inertia", to_numpy2(py, &out.crb_inertia))?;
        Ok(d)
    }

    /// The nominal posture of level 4, shape ``(nq,)``.
    #[getter]
    fn nominal_q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let c = locked(&self.inner, "controller")?;
        Ok(to_numpy1(py, c.nominal_q()))
    }

    /// Sets the nominal posture of level 4.
    fn set_nominal_q(&self, q: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut c = locked(&self.inner, "controller")?;
        let q = vector(q, "q", c.model().nq())?;
        guard(|| c.set_nominal_q(&q))
    }

    /// The tick (s).
    #[getter]
    fn dt(&self) -> PyResult<f64> {
        let c = locked(&self.inner, "controller")?;
        Ok(c.dt())
    }
}

/// The desired RMP motion for balance: capture-point feedback for the CoM
/// (``xi = c + cd / omega0``, ``omega0 = sqrt(g / z)``, driven to the support
/// centre plus the CoM's nominal offset), a CoM height hold, damping of the
/// centroidal angular momentum (plus the hip strategy when the CoP would
/// leave the support), and the nominal CRB inertia as the level-3 target.
/// The nominal height, offset and inertia are recorded at the first call.
///
/// Args:
///     model: the robot.
///     contacts: the support frames (their origins span the support).
///     capture_point_gain: ``k_xi`` (1/s), rate of the capture point's return.
///     height_stiffness: ``K_z`` (1/s^2) of the CoM height hold.
///     height_damping: ``D_z`` (1/s) of the CoM height hold.
///     angular_momentum_damping: ``D_k`` (1/s), damping of ``k_G`` toward 0.
///     hip_strategy: share (0 to 1) of the CoP beyond the support that
///         angular momentum makes up.
///     cop_margin: how far (m) the CoP may go beyond the support points' bounding box.
///     support_points: ``[(frame, (x, y, z)), ...]``, points fixed in frames
///         (m, in the frame), e.g. the soles' corners; default: the contacts' origins.
///     gravity: ``g`` (m/s^2).
///     horizon: how far ahead (s) the commands are: the controller's tick.
#[pyclass(module = "rmp.control", name = "BalanceRegulator", frozen)]
pub struct PyBalanceRegulator {
    inner: Mutex<BalanceRegulator>,
    nq: usize,
}

impl PyBalanceRegulator {
    fn run(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        base: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        base_twist: &Bound<'_, PyAny>,
    ) -> PyResult<DesiredMotion> {
        let (q, base, qd, v0) = state(self.nq, q, base, qd, base_twist)?;
        let mut r = locked(&self.inner, "regulator")?;
        let r = &mut *r;
        py.detach(|| guard(|| r.desired(&q, &base, &qd, &v0).copied()))
    }
}

#[pymethods]
impl PyBalanceRegulator {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (
        model, contacts, *, capture_point_gain = 3.0, height_stiffness = 100.0, height_damping = 20.0,
        angular_momentum_damping = 5.0, hip_strategy = 1.0, cop_margin = 0.05, gravity = 9.81, horizon = 0.002,
        support_points = None
    ))]
    fn new(
        model: &Bound<'_, PyModel>,
        contacts: &Bound<'_, PyAny>,
        capture_point_gain: f64,
        height_stiffness: f64,
        height_damping: f64,
        angular_momentum_damping: f64,
        hip_strategy: f64,
        cop_margin: f64,
        gravity: f64,
        horizon: f64,
        support_points: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let model = model.get().model();
        let ids = frame_ids(model, &names(contacts, "contacts")?)?;
        let gains = RegulatorGains {
            capture_point_gain,
            height_stiffness,
            height_damping,
            angular_momentum_damping,
            hip_strategy,
            cop_margin,
            gravity,
            horizon,
        };
        let mut r = guard(|| BalanceRegulator::new(model, &ids, gains))?;
        if let Some(points) = support_points {
            let support = support_points_of(model, points)?;
            guard(|| r.set_support_points(&support))?;
        }
        Ok(Self {
            inner: Mutex::new(r),
            nq: model.nq(),
        })
    }

    /// Replaces the support points (``[(frame, (x, y, z)), ...]``), e.g. the
    /// stance foot's alone while the other swings; the nominal height,
    /// offset and inertia are kept.
    fn set_support_points(&self, points: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut r = locked(&self.inner, "regulator")?;
        let support = support_points_of(r.model(), points)?;
        guard(|| r.set_support_points(&support))
    }

    /// The desired motion at the measured state (``q`` (nq,), ``base`` 4x4,
    /// ``qd`` (nq,), ``base_twist`` (6,) the body twist ``[w; v]``).
    fn desired(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        base: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        base_twist: &Bound<'_, PyAny>,
    ) -> PyResult<PyDesiredMotion> {
        Ok(PyDesiredMotion {
            inner: self.run(py, q, base, qd, base_twist)?,
        })
    }

    /// Forgets the nominal state: the next call records it anew.
    fn reset(&self) -> PyResult<()> {
        locked(&self.inner, "regulator")?.reset();
        Ok(())
    }

    /// The capture point of the last call (m, world, at the mean contact height), shape ``(3,)``.
    #[getter]
    fn capture_point<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let r = locked(&self.inner, "regulator")?;
        Ok(to_numpy1(py, r.capture_point().as_slice()))
    }
}
