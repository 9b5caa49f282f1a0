//! `rmp.Model`: an immutable robot model with its workspace.
//!
//! Every method validates its numpy arguments first (see [`crate::convert`]),
//! then runs the `rmp-core` algorithm with the GIL released, inside
//! [`crate::errors::guard`] so that a Rust panic can never reach Python as a
//! `PanicException`.

use std::path::PathBuf;
use std::sync::{Mutex, TryLockError};

use numpy::{PyArray1, PyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyIsADirectoryError};
use pyo3::prelude::*;
use rmp_core::algorithm::{self, InertiaFrame};
use rmp_core::batch::{self, BatchWorkspace};
use rmp_core::{BaseKind, GeneralizedAcceleration, Model, RmpError, RobotState, Se3, Workspace};

use crate::convert::{pose, pose_to_numpy, to_numpy1, to_numpy2, vector};
use crate::errors::{guard, InputError, ModelError};
use crate::rmp_batch;

/// A robot model loaded from URDF or MJCF: a tree of rigid bodies with a
/// floating (or fixed) base, the joint vector ``q`` of its movable 1-dof joints
/// in :attr:`joint_names` order, and named frames (every URDF link; every MJCF
/// body and named site).
///
/// Conventions: twists and wrenches are angular-first (``[w; v]``, ``[m; f]``);
/// ``base`` is the 4x4 homogeneous transform world-from-base; the base
/// velocity is the body twist ``T0^-1 dT0/dt``; SI units, radians.
///
/// Create one with :meth:`from_urdf`, :meth:`from_urdf_string`,
/// :meth:`from_mjcf`, :meth:`from_mjcf_string` or :meth:`humanoid`. A model is immutable and thread-safe; it owns a
/// workspace, and calls from several threads at once each get their own.
#[pyclass(module = "rmp", name = "Model", frozen)]
pub struct PyModel {
    model: Model,
    ws: Mutex<Workspace>,
    /// What the model was built from (for pickling).
    source: Source,
}

/// The text a model was built from, to rebuild it when unpickled.
enum Source {
    /// The shipped humanoid.
    Humanoid,
    /// URDF text.
    Urdf(String),
    /// MJCF text and the directory of its includes.
    Mjcf(String, PathBuf),
    /// OpenSim model text.
    Osim(String),
}

/// How an MJCF model is loaded.
#[derive(Clone, Copy)]
struct MjcfOptions {
    /// `None`: as the file says; else floating (`true`) or fixed.
    floating_base: Option<bool>,
    /// Refuse what is otherwise a load warning.
    strict: bool,
}

impl PyModel {
    /// The core model.
    pub(crate) fn model(&self) -> &Model {
        &self.model
    }

    fn new(model: Model, urdf: Option<String>) -> Self {
        let ws = Mutex::new(Workspace::new(&model));
        let source = urdf.map_or(Source::Humanoid, Source::Urdf);
        Self { model, ws, source }
    }

    fn with_source(model: Model, source: Source) -> Self {
        let ws = Mutex::new(Workspace::new(&model));
        Self { model, ws, source }
    }

    /// `file`: the file `xml` was read from (messages then name it), else text.
    fn load_mjcf(xml: String, dir: PathBuf, file: Option<PathBuf>, options: MjcfOptions) -> PyResult<Self> {
        let MjcfOptions { floating_base, strict } = options;
        let model = guard(|| {
            let model = match &file {
                Some(path) => Model::from_mjcf_file_with(path, strict)?,
                None => Model::from_mjcf_str_with(&xml, &dir, strict)?,
            };
            Ok(match floating_base {
                Some(true) => model.with_base_kind(BaseKind::Floating),
                Some(false) => model.with_base_kind(BaseKind::Fixed),
                None => model,
            })
        })?;
        let ws = Mutex::new(Workspace::new(&model));
        Ok(Self {
            model,
            ws,
            source: Source::Mjcf(xml, dir),
        })
    }

    /// Runs `f` on the model and a workspace with the GIL released; panics and
    /// core errors become Python exceptions.
    fn run<R, F>(&self, py: Python<'_>, f: F) -> PyResult<R>
    where
        R: Send,
        F: FnOnce(&Model, &mut Workspace) -> Result<R, RmpError> + Send,
    {
        let (model, ws) = (&self.model, &self.ws);
        py.detach(|| {
            guard(|| match ws.try_lock() {
                Ok(mut guard) => f(model, &mut guard),
                // A previous call panicked mid-way: every algorithm overwrites
                // what it reads, so the workspace is still usable.
                Err(TryLockError::Poisoned(poisoned)) => {
                    ws.clear_poison();
                    f(model, &mut poisoned.into_inner())
                }
                // Another thread is using it: this call gets its own.
                Err(TryLockError::WouldBlock) => f(model, &mut Workspace::new(model)),
            })
        })
    }

    /// Frame indices of `contacts`, checked (known, distinct).
    fn contact_ids(&self, contacts: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<usize>> {
        let names = contact_names(contacts)?;
        let mut ids = Vec::with_capacity(names.len());
        for name in &names {
            let id = self.model.frame_id(name).map_err(crate::errors::to_py)?;
            if ids.contains(&id) {
                return Err(InputError::new_err(format!("contact '{name}' is listed twice")));
            }
            ids.push(id);
        }
        Ok(ids)
    }

    /// `(Q, bases)` of a batch call: `Q` is `(N, nq)`; `bases` is `(N, 4, 4)`
    /// or one `(4, 4)` for every sample. Everything is validated up front.
    fn batch_inputs(&self, qs: &Bound<'_, PyAny>, bases: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Vec<Se3>)> {
        let nq = self.model.nq();
        let q_arr = crate::convert::float_array(qs, "Q")?;
        let shape = q_arr.shape().to_vec();
        if shape.len() != 2 || shape[1] != nq {
            return Err(InputError::new_err(format!(
                "Q must have shape (N, {nq}), got {}",
                crate::convert::shape_str(&shape)
            )));
        }
        let n = shape[0];
        let q: Vec<f64> = q_arr.as_array().iter().copied().collect();
        if let Some(k) = q.iter().position(|x| !x.is_finite()) {
            return Err(InputError::new_err(format!(
                "Q[{}, {}] is not finite ({})",
                k / nq.max(1),
                k % nq.max(1),
                q[k]
            )));
        }
        let b_arr = crate::convert::float_array(bases, "bases")?;
        let b_shape = b_arr.shape().to_vec();
        let view = b_arr.as_array();
        let values: Vec<f64> = view.iter().copied().collect();
        let poses: Vec<Se3> = match b_shape.as_slice() {
            [4, 4] => vec![crate::convert::se3_from_row_major(&values, "bases")?; n],
            [m, 4, 4] if *m == n => values
                .chunks_exact(16)
                .enumerate()
                .map(|(i, chunk)| match crate::convert::se3_if_valid(chunk) {
                    Some(pose) => Ok(pose),
                    None => crate::convert::se3_from_row_major(chunk, &format!("bases[{i}]")),
                })
                .collect::<PyResult<_>>()?,
            _ => {
                return Err(InputError::new_err(format!(
                    "bases must have shape ({n}, 4, 4) or (4, 4), got {}",
                    crate::convert::shape_str(&b_shape)
                )))
            }
        };
        Ok((q, poses))
    }

    /// Runs `f(model, ws, q_i, base_i, out_i)` for every sample in parallel
    /// (rayon, one workspace per worker) with the GIL released; `out_i` is
    /// the sample's `width` outputs. The first failing sample's error is raised.
    fn run_batch<F>(&self, py: Python<'_>, q: &[f64], bases: &[Se3], width: usize, f: F) -> PyResult<Vec<f64>>
    where
        F: Fn(&Model, &mut Workspace, &[f64], &Se3, &mut [f64]) -> Result<(), RmpError> + Sync + Send,
    {
        use rayon::prelude::*;
        let (model, nq, n) = (&self.model, self.model.nq(), bases.len());
        let mut out = vec![0.0; n * width];
        let failed = py.detach(|| {
            guard(|| {
                // One thread (or little work): a plain loop, without waking the pool.
                if rayon::current_num_threads() == 1 || n < 64 {
                    let mut ws = Workspace::new(model);
                    for (i, (o, base)) in out.chunks_mut(width.max(1)).zip(bases).enumerate() {
                        let qi = if nq == 0 { &[][..] } else { &q[i * nq..(i + 1) * nq] };
                        if let Err(e) = f(model, &mut ws, qi, base, o) {
                            return Ok(Some((i, e)));
                        }
                    }
                    return Ok(None);
                }
                let rows = q.par_chunks(nq.max(1)).take(n);
                let result = out
                    .par_chunks_mut(width.max(1))
                    .zip(rows)
                    .zip(bases.par_iter())
                    .enumerate()
                    .try_for_each_init(
                        || Workspace::new(model),
                        |ws, (i, ((o, qi), base))| {
                            f(model, ws, if nq == 0 { &[] } else { qi }, base, o).map_err(|e| (i, e))
                        },
                    );
                Ok(result.err())
            })
        })?;
        if let Some((i, e)) = failed {
            return Err(sample_error(py, i, e));
        }
        Ok(out)
    }

    /// Runs `f(model, batch workspace, qs, bases, out)` on chunks of up to
    /// [`BATCH_CHUNK`] configurations (`rmp_core::batch`: the configurations
    /// of a chunk side by side in vector lanes), the chunks in parallel
    /// (rayon, one batch workspace per worker) with the GIL released; `out`
    /// is the chunk's `width` outputs per configuration. The results are the
    /// single calls' to the bit. When a chunk fails, its configurations are
    /// rerun one at a time with `single`, so that the error raised names the
    /// first failing sample, as [`PyModel::run_batch`]'s does.
    fn run_chunked<F, G>(
        &self,
        py: Python<'_>,
        q: &[f64],
        bases: &[Se3],
        width: usize,
        f: F,
        single: G,
    ) -> PyResult<Vec<f64>>
    where
        F: Fn(&Model, &mut BatchWorkspace, &[f64], &[Se3], &mut [f64]) -> Result<(), RmpError> + Sync + Send,
        G: Fn(&Model, &mut Workspace, &[f64], &Se3, &mut [f64]) -> Result<(), RmpError> + Sync + Send,
    {
        use rayon::prelude::*;
        let (model, nq, n) = (&self.model, self.model.nq(), bases.len());
        let rows = |range: std::ops::Range<usize>| {
            if nq == 0 {
                &[][..]
            } else {
                &q[range.start * nq..range.end * nq]
            }
        };
        let chunk = |c: usize| c * BATCH_CHUNK..(c * BATCH_CHUNK + BATCH_CHUNK).min(n);
        let mut out = vec![0.0; n * width];
        let run = |ws: &mut BatchWorkspace, c: usize, o: &mut [f64]| {
            let range = chunk(c);
            f(model, ws, rows(range.clone()), &bases[range], o).map_err(|e| (c, e))
        };
        let failed = py.detach(|| {
            guard(|| {
                let chunk_out = (BATCH_CHUNK * width).max(1);
                // One thread (or one chunk): a plain loop, without waking the pool.
                let result = if rayon::current_num_threads() == 1 || n <= BATCH_CHUNK {
                    let mut ws = BatchWorkspace::new(model, BATCH_CHUNK.min(n));
                    out.chunks_mut(chunk_out)
                        .enumerate()
                        .try_for_each(|(c, o)| run(&mut ws, c, o))
                } else {
                    out.par_chunks_mut(chunk_out)
                        .enumerate()
                        .try_for_each_init(|| BatchWorkspace::new(model, BATCH_CHUNK), |ws, (c, o)| run(ws, c, o))
                };
                let Err((c, batch_error)) = result else { return Ok(None) };
                let mut ws = Workspace::new(model);
                let mut scratch = vec![0.0; width];
                for k in chunk(c) {
                    if let Err(e) = single(model, &mut ws, rows(k..k + 1), &bases[k], &mut scratch) {
                        return Ok(Some((k, e)));
                    }
                }
                Ok(Some((chunk(c).start, batch_error)))
            })
        })?;
        match failed {
            Some((i, e)) => Err(sample_error(py, i, e)),
            None => Ok(out),
        }
    }

    fn q(&self, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vector(obj, "q", self.model.nq()).map_err(|e| self.with_lengths(e))
    }

    /// A velocity-like vector (`qd`, `qdd`): length `nqdot`.
    fn qdot(&self, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
        vector(obj, name, self.model.nqdot()).map_err(|e| self.with_lengths(e))
    }

    /// A length error, with what `nq` and `nqdot` are when they differ (ball joints).
    fn with_lengths(&self, e: PyErr) -> PyErr {
        let m = &self.model;
        if m.nq() == m.nqdot() {
            return e;
        }
        Python::attach(|py| {
            if !e.is_instance_of::<InputError>(py) || !e.value(py).to_string().contains("must have shape") {
                return e;
            }
            InputError::new_err(format!(
                "{} (nq = {} positions, a ball joint's quaternion 4 of them; nqdot = {} velocities)",
                e.value(py),
                m.nq(),
                m.nqdot()
            ))
        })
    }

    /// `file`: the file `xml` was read from (messages then name it), else text.
    fn load(xml: &str, floating_base: bool, strict: bool, file: Option<&std::path::Path>) -> PyResult<Self> {
        let base_kind = if floating_base {
            BaseKind::Floating
        } else {
            BaseKind::Fixed
        };
        let options = rmp_core::LoadOptions { base_kind, strict };
        guard(|| {
            Model::from_urdf_str_with(xml, &options).map_err(|e| match file {
                Some(path) => e.in_file(path),
                None => e,
            })
        })
        .map(|m| Self::new(m, Some(xml.to_owned())))
    }
}

/// Reads a URDF file with the size bound of `rmp_core::model::MAX_URDF_BYTES`
/// (so that `/dev/zero` or a huge file cannot exhaust memory).
pub(crate) fn read_urdf_file(path: &std::path::Path) -> PyResult<String> {
    read_robot_file(path, "URDF")
}

/// Reads a robot file (`what`: "URDF" or "MJCF", for the messages) like [`read_urdf_file`].
fn read_robot_file(path: &std::path::Path, what: &str) -> PyResult<String> {
    use std::io::Read;
    let limit = rmp_core::model::MAX_URDF_BYTES;
    let shown = path.display();
    let meta = std::fs::metadata(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(format!("{what} file not found: '{shown}'")),
        std::io::ErrorKind::PermissionDenied => {
            pyo3::exceptions::PyPermissionError::new_err(format!("cannot read {what} '{shown}': {e}"))
        }
        _ => pyo3::exceptions::PyOSError::new_err(format!("cannot read {what} '{shown}': {e}")),
    })?;
    if meta.is_dir() {
        return Err(PyIsADirectoryError::new_err(format!(
            "'{shown}' is a directory, not a {what} file"
        )));
    }
    if !meta.is_file() {
        return Err(InputError::new_err(format!("'{shown}' is not a regular file")));
    }
    if meta.len() > limit as u64 {
        return Err(InputError::new_err(format!(
            "{what} file '{shown}' is {} bytes, more than the {} MiB accepted",
            meta.len(),
            limit >> 20
        )));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)
        .and_then(|f| f.take(limit as u64 + 1).read_to_end(&mut bytes))
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("cannot read {what} '{shown}': {e}")))?;
    if bytes.len() > limit {
        return Err(InputError::new_err(format!(
            "{what} file '{shown}' is more than the {} MiB accepted",
            limit >> 20
        )));
    }
    String::from_utf8(bytes)
        .map_err(|e| ModelError::new_err(format!("malformed {what}: '{shown}' is not UTF-8 text ({e})")))
}

/// `None` for a missing or `None` optional argument.
fn given<'a, 'py>(o: Option<&'a Bound<'py, PyAny>>) -> Option<&'a Bound<'py, PyAny>> {
    o.filter(|x| !x.is_none())
}

/// `contacts`: `None`, one frame name, or a sequence of frame names.
fn contact_names(contacts: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(obj) = contacts else {
        return Ok(Vec::new());
    };
    if obj.is_none() {
        return Ok(Vec::new());
    }
    if let Ok(name) = obj.extract::<String>() {
        return Ok(vec![name]);
    }
    obj.extract::<Vec<String>>()
        .map_err(|_| InputError::new_err("contacts must be a list of link or frame names"))
}

/// `gravity` as a world vector, `(0, 0, -9.81)` when not given.
fn gravity_or_standard(gravity: Option<&Bound<'_, PyAny>>) -> PyResult<nalgebra::Vector3<f64>> {
    match given(gravity) {
        Some(v) => crate::convert::vector3(v, "gravity"),
        None => Ok(algorithm::Ground::default().gravity),
    }
}

/// The ground of `center_of_pressure` / `rmp_state`, validated.
fn ground(
    gravity: Option<&Bound<'_, PyAny>>,
    normal: Option<&Bound<'_, PyAny>>,
    height: f64,
) -> PyResult<algorithm::Ground> {
    let mut g = algorithm::Ground::default();
    if let Some(v) = given(gravity) {
        g.gravity = crate::convert::vector3(v, "gravity")?;
    }
    if let Some(v) = given(normal) {
        g.normal = crate::convert::vector3(v, "normal")?;
    }
    if !height.is_finite() {
        return Err(InputError::new_err(format!(
            "ground_height must be finite, got {height}"
        )));
    }
    g.height = height;
    g.unit_normal().map_err(crate::errors::to_py)?;
    Ok(g)
}

/// Configurations per call of `rmp_core::batch` in the batch methods (the
/// share of a parallel worker).
pub(crate) const BATCH_CHUNK: usize = 64;

/// The error of sample `i` of a batch call: `UndefinedError` or `ValueError`
/// with the message `sample i: ...`.
fn sample_error(py: Python<'_>, i: usize, e: RmpError) -> PyErr {
    let err = crate::errors::to_py(e);
    let msg = format!("sample {i}: {}", err.value(py));
    if err.is_instance_of::<crate::errors::UndefinedError>(py) {
        crate::errors::UndefinedError::new_err(msg)
    } else {
        InputError::new_err(msg)
    }
}

pub(crate) fn parse_frame(frame: &str) -> PyResult<InertiaFrame> {
    frame
        .parse::<InertiaFrame>()
        .map_err(|e| InputError::new_err(e.to_string()))
}

#[pymethods]
impl PyModel {
    // ---- construction --------------------------------------------------

    /// Loads a robot from a URDF file.
    ///
    /// Args:
    ///     path: the URDF file (``str`` or ``os.PathLike``).
    ///     floating_base: a free-floating base (default) or one fixed in the world.
    ///     strict: refuse (``ValueError``) what is otherwise a
    ///         :class:`PhysicsWarning`.
    ///
    /// Returns:
    ///     Model: the robot.
    ///
    /// Warns:
    ///     PhysicsWarning: once per link whose inertia is not physical (not
    ///         positive semi-definite, or violating the triangle inequality; used
    ///         as given, as Pinocchio does), per inverted joint range and per
    ///         mimic joint without a movable leader.
    ///
    /// Raises:
    ///     FileNotFoundError: the file does not exist.
    ///     ValueError: the URDF is malformed or not a robot tree, a mass is
    ///         negative or a number NaN/inf; the message names the link,
    ///         joint or value at fault.
    #[staticmethod]
    #[pyo3(signature = (path, floating_base = true, *, strict = false))]
    fn from_urdf(py: Python<'_>, path: PathBuf, floating_base: bool, strict: bool) -> PyResult<Self> {
        let xml = read_urdf_file(&path)?;
        let model = py.detach(move || Self::load(&xml, floating_base, strict, Some(&path)))?;
        crate::load_warnings::emit(py, &model.model)?;
        Ok(model)
    }

    /// Builds a robot from URDF text.
    ///
    /// Args:
    ///     xml: the URDF document.
    ///     floating_base: a free-floating base (default) or one fixed in the world.
    ///     strict: refuse (``ValueError``) what is otherwise a
    ///         :class:`PhysicsWarning`.
    ///
    /// Warns:
    ///     PhysicsWarning: as :meth:`from_urdf`.
    ///
    /// Raises:
    ///     ValueError: malformed XML, unknown joint type, missing parent or child
    ///         link, a cycle, several roots, duplicate names, negative or NaN
    ///         mass, a total mass that is not positive, a zero joint axis, and
    ///         (strict) what :class:`PhysicsWarning` reports; the message names it.
    #[staticmethod]
    #[pyo3(signature = (xml, floating_base = true, *, strict = false))]
    fn from_urdf_string(py: Python<'_>, xml: &str, floating_base: bool, strict: bool) -> PyResult<Self> {
        let xml = xml.to_owned();
        let model = py.detach(move || Self::load(&xml, floating_base, strict, None))?;
        crate::load_warnings::emit(py, &model.model)?;
        Ok(model)
    }

    /// Loads a robot from an MJCF (MuJoCo XML) file, e.g. a MuJoCo Menagerie
    /// or gymnasium model; ``<include>`` files are read relative to the
    /// including file.
    ///
    /// Conventions: ``q`` is MuJoCo's ``qpos - qpos0`` of the hinge and slide
    /// joints in :attr:`joint_names` order (MuJoCo's ``qpos`` order without
    /// the free joint); the base is the top-level body's frame (for a free
    /// joint, ``qpos[:3]`` and the ``w x y z`` quaternion ``qpos[3:7]``); every
    /// body and named site is a frame (a site named like a body is ``site:<name>``).
    ///
    /// Beside other free top-level bodies (props such as a ball), the robot is
    /// the free body with the most bodies; the others are left out.
    ///
    /// Args:
    ///     path: the MJCF file (``str`` or ``os.PathLike``).
    ///     floating_base: ``None`` (default): floating when the top-level body
    ///         has a free joint, else fixed; ``True`` / ``False`` override.
    ///     strict: refuse (``ValueError``) what is otherwise a
    ///         :class:`PhysicsWarning`.
    ///
    /// Warns:
    ///     PhysicsWarning: once per free top-level body left out (not the robot's).
    ///
    /// Raises:
    ///     FileNotFoundError: the file does not exist.
    ///     OSError: an included file or a mesh file cannot be read.
    ///     ValueError: malformed MJCF, a mesh MuJoCo refuses, an hfield or SDF
    ///         geom whose inertia is needed, an inertia MuJoCo rejects, and
    ///         (strict) what :class:`PhysicsWarning` reports; the message names it.
    #[staticmethod]
    #[pyo3(signature = (path, floating_base = None, *, strict = false))]
    fn from_mjcf(py: Python<'_>, path: PathBuf, floating_base: Option<bool>, strict: bool) -> PyResult<Self> {
        let xml = read_robot_file(&path, "MJCF")?;
        let dir = path
            .parent()
            .map_or_else(|| PathBuf::from("."), std::path::Path::to_path_buf);
        let options = MjcfOptions { floating_base, strict };
        let model = py.detach(move || Self::load_mjcf(xml, dir, Some(path), options))?;
        crate::load_warnings::emit(py, &model.model)?;
        Ok(model)
    }

    /// Builds a robot from MJCF text, its ``<include>`` files read relative
    /// to ``base_dir`` (default: the current directory).
    ///
    /// Args:
    ///     xml: the MJCF document.
    ///     base_dir: the directory of included files.
    ///     floating_base: as for :meth:`from_mjcf`.
    ///     strict: as for :meth:`from_mjcf`.
    ///
    /// Warns:
    ///     PhysicsWarning: as :meth:`from_mjcf`.
    ///
    /// Raises:
    ///     ValueError: as for :meth:`from_mjcf`.
    #[staticmethod]
    #[pyo3(signature = (xml, base_dir = None, floating_base = None, *, strict = false))]
    fn from_mjcf_string(
        py: Python<'_>,
        xml: &str,
        base_dir: Option<PathBuf>,
        floating_base: Option<bool>,
        strict: bool,
    ) -> PyResult<Self> {
        let (xml, dir) = (xml.to_owned(), base_dir.unwrap_or_else(|| PathBuf::from(".")));
        let options = MjcfOptions { floating_base, strict };
        let model = py.detach(move || Self::load_mjcf(xml, dir, None, options))?;
        crate::load_warnings::emit(py, &model.model)?;
        Ok(model)
    }

    /// Loads an OpenSim model (``.osim``, OpenSim 4.x). The base is the
    /// ground, fixed at the world origin: the world is OpenSim's ground frame
    /// (Y up, :attr:`gravity`) and the root joint's coordinates (``pelvis_tx``,
    /// ``pelvis_tilt``, ...) are in ``q``, in radians and meters. ``q`` holds
    /// the coordinates that are neither locked (they stay at their default)
    /// nor the dependent ones of a coordinate coupler (they follow); every
    /// body is a frame.
    ///
    /// Args:
    ///     path: the ``.osim`` file (``str`` or ``os.PathLike``).
    ///
    /// Raises:
    ///     FileNotFoundError: the file does not exist.
    ///     ValueError: malformed XML, an OpenSim 3.x document, an unknown
    ///         function or joint type (``BallJoint`` is not supported), a
    ///         coordinate declared twice, a non-finite number; the message
    ///         names the element and its line.
    #[staticmethod]
    fn from_osim(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let xml = read_robot_file(&path, "OpenSim model")?;
        py.detach(move || {
            let model = guard(|| Model::from_osim_file(&path))?;
            Ok(Self::with_source(model, Source::Osim(xml)))
        })
    }

    /// Builds a model from OpenSim model text; as :meth:`from_osim`.
    ///
    /// Raises:
    ///     ValueError: as for :meth:`from_osim`.
    #[staticmethod]
    fn from_osim_string(py: Python<'_>, xml: &str) -> PyResult<Self> {
        let xml = xml.to_owned();
        py.detach(move || {
            let model = guard(|| Model::from_osim_str(&xml))?;
            Ok(Self::with_source(model, Source::Osim(xml)))
        })
    }

    /// The gravity acceleration the robot file states, world coordinates
    /// (``(3,)``): an OpenSim model's ``<gravity>``, ``(0, -9.80665, 0)``
    /// with its Y-up ground; ``None`` for URDF and MJCF (Z up).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Option<Bound<'py, numpy::PyArray1<f64>>> {
        self.model
            .gravity()
            .map(|g| numpy::PyArray1::from_slice(py, g.as_slice()))
    }

    /// The humanoid shipped with rmp (28 joints, floating base, sole frames
    /// ``left_sole`` and ``right_sole``); needs no file or download.
    #[staticmethod]
    fn humanoid() -> PyResult<Self> {
        guard(|| Ok(Model::humanoid())).map(|m| Self::new(m, None))
    }

    // ---- properties ----------------------------------------------------

    /// The URDF robot name.
    #[getter]
    fn name(&self) -> String {
        self.model.name().to_string()
    }

    /// Whether the base floats freely (``from_urdf(..., floating_base=True)``).
    #[getter]
    fn floating_base(&self) -> bool {
        self.model.is_floating()
    }

    /// Names of the entries of ``q``, in order: the movable 1-dof joints
    /// (revolute, continuous, prismatic; not mimic joints), depth-first from
    /// the URDF root; a ball joint ``b`` is its quaternion's four entries
    /// ``b_qw, b_qx, b_qy, b_qz`` (:attr:`velocity_names` names ``qd``).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joint_names().map(str::to_string).collect()
    }

    /// Names of the bodies: the base link, then every link with a movable
    /// parent joint (links welded by fixed joints are merged into their body).
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.model.link_names().map(str::to_string).collect()
    }

    /// Names of every frame :meth:`frame_pose` accepts: every URDF link,
    /// welded ones included (e.g. Talos' ``left_sole_link``).
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frame_names().map(str::to_string).collect()
    }

    /// The length of ``q``: one per 1-dof joint, four per ball joint (its
    /// unit quaternion ``w, x, y, z``, MuJoCo's ``qpos`` order).
    #[getter]
    fn nq(&self) -> usize {
        self.model.nq()
    }

    /// ``6 + nqdot``, the length of a velocity ``[v0; qdot]`` (the Jacobians'
    /// columns; also for a fixed base, whose first six are zero).
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv()
    }

    /// The length of ``qd`` (and ``qdd``): one per 1-dof joint, three per
    /// ball joint (its child-frame angular velocity); ``nq`` without ball joints.
    #[getter]
    fn nqdot(&self) -> usize {
        self.model.nqdot()
    }

    /// Names of the entries of ``qd``, in order: :attr:`joint_names`, but a
    /// ball joint ``b`` is ``b_wx, b_wy, b_wz`` (in :attr:`joint_names`, the
    /// four entries of its quaternion ``b_qw, b_qx, b_qy, b_qz``).
    #[getter]
    fn velocity_names(&self) -> Vec<String> {
        self.model.velocity_names().map(str::to_string).collect()
    }

    /// The names of the ball joints (MJCF ``type="ball"``).
    #[getter]
    fn ball_joints(&self) -> Vec<String> {
        self.model.ball_joints().iter().map(|b| b.name.clone()).collect()
    }

    /// The ball joints' cone limits, shape ``(len(ball_joints),)``, in
    /// :attr:`ball_joints` order: each one's largest rotation angle from the
    /// identity (rad; MJCF ``range="0 angle"``, MuJoCo's ``jnt_range[:, 1]``),
    /// ``inf`` when unlimited.
    #[getter]
    fn ball_joint_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let angles: Vec<f64> = self.model.ball_joints().iter().map(|b| b.max_angle).collect();
        to_numpy1(py, &angles)
    }

    /// The neutral joint vector, shape ``(nq,)``: zeros, and each ball joint's
    /// quaternion the identity ``(1, 0, 0, 0)``. A ball joint's quaternion
    /// must be a unit one (to 1e-6; it is used normalized): any other is an
    /// :class:`InputError` naming the joint.
    fn neutral<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_numpy1(py, &self.model.neutral())
    }

    /// Total mass ``M`` (kg).
    #[getter]
    fn total_mass(&self) -> f64 {
        self.model.total_mass()
    }

    /// Joint limits, shape ``(nq, 2)``: ``[lower, upper]`` per joint of
    /// ``q`` (``-inf, inf`` for continuous joints and a ball joint's
    /// quaternion entries: its cone is :attr:`ball_joint_limits`).
    #[getter]
    fn joint_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let joints = self.model.joints();
        let m = nalgebra::DMatrix::from_fn(
            joints.len(),
            2,
            |i, j| {
                if j == 0 {
                    joints[i].lower
                } else {
                    joints[i].upper
                }
            },
        );
        to_numpy2(py, &m)
    }

    /// Pickling: a model is rebuilt from its URDF, MJCF or OpenSim text (an MJCF
    /// model's includes are read again from their directory).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, pyo3::types::PyTuple>)> {
        let py = slf.py();
        let me = slf.get();
        let cls = slf.get_type();
        match &me.source {
            Source::Urdf(xml) => Ok((
                cls.getattr("from_urdf_string")?,
                (xml.clone(), me.model.is_floating()).into_pyobject(py)?,
            )),
            Source::Mjcf(xml, dir) => Ok((
                cls.getattr("from_mjcf_string")?,
                (xml.clone(), dir.clone(), me.model.is_floating()).into_pyobject(py)?,
            )),
            Source::Osim(xml) => Ok((cls.getattr("from_osim_string")?, (xml.clone(),).into_pyobject(py)?)),
            Source::Humanoid => Ok((cls.getattr("humanoid")?, pyo3::types::PyTuple::empty(py))),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "rmp.Model('{}', nq={}, bodies={}, frames={}, total_mass={:.3}, floating_base={})",
            self.model.name(),
            self.model.nq(),
            self.model.bodies().len(),
            self.model.frames().len(),
            self.model.total_mass(),
            if self.model.is_floating() { "True" } else { "False" }
        )
    }

    // ---- crb_inertia ---------------------------------------------------

    /// The CoM ``r_G`` in world coordinates, shape ``(3,)``.
    ///
    /// Args:
    ///     q: joint vector, shape ``(nq,)``, in :attr:`joint_names` order.
    ///     base: world-from-base 4x4 homogeneous transform.
    fn com<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let c = self.run(py, |m, ws| algorithm::center_of_mass(m, ws, &q, &base))?;
        Ok(to_numpy1(py, c.as_slice()))
    }

    /// The composite-rigid-body inertia (eq. 12), 6x6, angular-first
    /// ``[[I, m S(c)], [-m S(c), m 1]]`` (eq. 9).
    ///
    /// Args:
    ///     q: joint vector, shape ``(nq,)``.
    ///     base: world-from-base 4x4 transform.
    ///     frame: ``"world"`` (about the world origin, world axes), ``"base"``
    ///         (about and along the base frame) or ``"centroidal"`` (about the
    ///         CoM, world axes: block-diagonal ``diag(I_G, M 1)``).
    #[pyo3(signature = (q, base, frame = "world"))]
    fn crb_inertia<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let frame = parse_frame(frame)?;
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let inertia = self.run(py, |m, ws| algorithm::crb_inertia(m, ws, &q, &base, frame))?;
        Ok(to_numpy2(py, &inertia.matrix()))
    }

    // ---- kinematics ----------------------------------------------------

    /// Runs the forward kinematics once at ``(q, base)``, for several
    /// quantities at one configuration: ``k = model.kinematics(q, base)``, then
    /// ``k.com()``, ``k.crb_inertia(frame)``, ``k.frame_jacobian(name)``, ...
    /// (see :class:`Kinematics`), each equal to the one-shot method's result.
    ///
    /// Args:
    ///     q: joint vector, shape ``(nq,)``, in :attr:`joint_names` order.
    ///     base: world-from-base 4x4 homogeneous transform.
    fn kinematics(
        slf: &Bound<'_, Self>,
        q: &Bound<'_, PyAny>,
        base: &Bound<'_, PyAny>,
    ) -> PyResult<crate::kinematics::PyKinematics> {
        let this = slf.get();
        let (q, base) = (this.q(q)?, pose(base, "base")?);
        crate::kinematics::PyKinematics::new(slf.py(), slf.clone().unbind(), q, base)
    }

    /// The world pose (4x4) of a link or frame (any name of
    /// :attr:`frame_names` or :attr:`link_names`).
    ///
    /// Raises:
    ///     ValueError: unknown frame name, or bad ``q`` / ``base``.
    fn frame_pose<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let id = self.model.frame_id(name).map_err(crate::errors::to_py)?;
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let t: Se3 = self.run(py, |m, ws| {
            algorithm::forward_kinematics(m, ws, &q, &base)?;
            Ok(algorithm::frame_pose(m, ws, id))
        })?;
        Ok(pose_to_numpy(py, &t))
    }

    // ---- jacobian ------------------------------------------------------

    /// The body Jacobian of a link or frame, shape ``(6, nv)`` (eqs. 13-16):
    /// its body twist (angular-first) is ``J [v0; qdot]``, ``v0`` the base
    /// body twist (base columns zero for a fixed base).
    ///
    /// Raises:
    ///     InputError: unknown frame name, or bad ``q`` / ``base``.
    fn frame_jacobian<'py>(
        &self,
        py: Python<'py>,
        name: &str,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let id = self.model.frame_id(name).map_err(crate::errors::to_py)?;
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let jac = self.run(py, |m, ws| algorithm::frame_jacobian(m, ws, &q, &base, id).cloned())?;
        Ok(to_numpy2(py, &jac))
    }

    /// The CoM Jacobian, shape ``(3, 6 + nq)``: ``dr_G/dt = J [v0; qdot]``,
    /// columns ``[base body twist (angular-first); qdot]`` (base columns zero
    /// for a fixed base).
    fn com_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let jac = self.run(py, |m, ws| algorithm::com_jacobian(m, ws, &q, &base).cloned())?;
        Ok(to_numpy2(py, &jac))
    }

    // ---- momentum ------------------------------------------------------

    /// The centroidal momentum matrix ``A_G``, shape ``(6, 6 + nq)``:
    /// ``h_G = [k_G; l] = A_G [v0; qdot]``, the momentum about the CoM with
    /// world axes (rows: angular, then linear), ``v0`` the base body twist.
    fn centroidal_momentum_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let a = self.run(py, |m, ws| {
            algorithm::centroidal_momentum_matrix(m, ws, &q, &base).cloned()
        })?;
        Ok(to_numpy2(py, &a))
    }

    /// The mechanical connection ``A(q)``, shape ``(6, nq)``, of eq. 17:
    /// ``0h = 0I (v0 + A qdot)``, with ``0h`` and ``0I`` the momentum and CRB
    /// inertia about and along the base frame. ``-A qdot`` is the base twist
    /// that keeps the total momentum zero. Depends on ``q`` only.
    fn mechanical_connection<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = self.q(q)?;
        let a = self.run(py, |m, ws| algorithm::mechanical_connection(m, ws, &q).cloned())?;
        Ok(to_numpy2(py, &a))
    }

    // ---- ellipsoid -----------------------------------------------------

    /// The equimomental ellipsoid of the centroidal CRB inertia (eq. 18): the
    /// uniform solid ellipsoid of mass ``M`` centred at the CoM with the robot's
    /// rotational inertia, ``sigma_i = M (a_j^2 + a_k^2) / 5``.
    ///
    /// Returns:
    ///     (semi_axes, rotation): ``semi_axes`` shape ``(3,)`` sorted
    ///     decreasing; ``rotation`` 3x3 right-handed, its columns the principal
    ///     axes in world coordinates (each of the first two with its
    ///     largest-magnitude component positive: stable under rounding noise
    ///     for an upright robot; near-equal moments, within ``1e-9``: the pair
    ///     closest to the world axes).
    #[allow(clippy::type_complexity)]
    fn equimomental_ellipsoid<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>)> {
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let e = self.run(py, |m, ws| algorithm::equimomental_ellipsoid(m, ws, &q, &base))?;
        Ok((to_numpy1(py, e.semi_axes.as_slice()), to_numpy2(py, &e.rotation)))
    }

    // ---- crb_inertia_jacobian --------------------------------------------

    /// The CRB inertia Jacobian (eqs. 24-37): the derivative of the
    /// strung-out 9-vector ``(Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m cx, m cy, m cz)``
    /// of the CRB inertia in ``frame``.
    ///
    /// - no contact: shape ``(9, 6 + nq)``, columns ``[base perturbation
    ///   T0^-1 dT0 (angular-first); dq]`` (free floating, eqs. 30-31);
    /// - one contact (single support, eqs. 32-35): ``(9, nq)``, the base moving
    ///   so that the contact stays still;
    /// - two or more: ``(9, nq)`` with the base eliminated through the first
    ///   contact; only joint motions in :meth:`contact_nullspace` keep the
    ///   others still, and ``J @ N`` is the reduced Jacobian.
    ///
    /// Args:
    ///     q: joint vector, shape ``(nq,)``.
    ///     base: world-from-base 4x4 transform.
    ///     contacts: link or frame names held fixed in the world.
    ///     frame: ``"world"`` (about the world origin), ``"centroidal"``
    ///         (rotational inertia about the CoM, world axes; the last three rows
    ///         stay ``m c`` in world, so they are ``M`` times the CoM Jacobian) or
    ///         ``"base"`` (about and along the base; the base columns vanish).
    #[pyo3(signature = (q, base, contacts = None, frame = "world"))]
    fn crb_inertia_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
        contacts: Option<&Bound<'py, PyAny>>,
        frame: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let frame = parse_frame(frame)?;
        let contacts = self.contact_ids(contacts)?;
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let jac = self.run(py, |m, ws| {
            if contacts.is_empty() {
                algorithm::crb_inertia_jacobian::crb_inertia_jacobian(m, ws, &q, &base, frame).cloned()
            } else {
                algorithm::crb_inertia_jacobian::crb_inertia_jacobian_with_contacts(m, ws, &q, &base, frame, &contacts)
                    .cloned()
            }
        })?;
        Ok(to_numpy2(py, &jac))
    }

    /// An orthonormal basis ``N``, shape ``(nq, k)``, of the joint motions that
    /// keep every contact still (the base eliminated through the first
    /// contact), computed by SVD so that it stays right at singular postures
    /// such as straight knees. With one contact (or none) every joint motion is
    /// feasible and ``N`` is the identity.
    ///
    /// Args:
    ///     q: joint vector, shape ``(nq,)``.
    ///     base: world-from-base 4x4 transform.
    ///     contacts: link or frame names held fixed in the world.
    fn contact_nullspace<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
        contacts: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let contacts = self.contact_ids(Some(contacts))?;
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let n = self.run(py, |m, ws| {
            algorithm::crb_inertia_jacobian::contact_nullspace(m, ws, &q, &base, &contacts)
        })?;
        Ok(to_numpy2(py, &n))
    }

    // ---- shaping -------------------------------------------------------

    /// Inertia shaping (section 5.3, eq. 38): joint angles (and, with a free
    /// floating base, a base pose) that give the robot a desired rotational
    /// inertia and/or CoM while the contacts stay put.
    ///
    /// Damped least squares with adaptive damping on the CRB inertia Jacobian
    /// of the contact case; joint limits hold at every iterate; contacts are
    /// re-imposed exactly after every step. An unreachable target gives the
    /// best effort with ``converged = False``, not an exception.
    ///
    /// Args:
    ///     q0: initial joint vector, shape ``(nq,)``.
    ///     base0: initial world-from-base 4x4 transform.
    ///     target_inertia: desired 3x3 rotational inertia in ``frame`` (about the
    ///         world origin, the base frame, or the CoM); ``None``: free.
    ///     target_com: desired CoM, shape ``(3,)``, in ``frame`` coordinates
    ///         (world for ``"world"`` / ``"centroidal"``, base for ``"base"``).
    ///     frame: ``"centroidal"`` (default), ``"world"`` or ``"base"``.
    ///     contacts: link or frame names held fixed in the world.
    ///     active_joints: names of the joints that may move (default all).
    ///     weights: per-component weights, shape ``(9,)``, of the strung-out
    ///         ``(Ixx, Ixy, Ixz, Iyy, Iyz, Izz, m cx, m cy, m cz)``; a zero
    ///         deselects a component (e.g. only the diagonal of the inertia).
    ///     max_iters: iteration limit.
    ///     tol: converged when the relative cost (see :class:`ShapingResult`)
    ///         falls to ``tol``: ``1e-12`` is an error of about ``1e-6`` of the
    ///         robot's scale.
    ///
    /// Returns:
    ///     ShapingResult
    ///
    /// Raises:
    ///     ValueError: a non-physical target inertia (not symmetric positive
    ///         definite, triangle inequality violated), a NaN target, no target
    ///         at all, unknown contacts or joints, bad ``q0`` / ``base0``.
    #[pyo3(signature = (q0, base0, target_inertia = None, target_com = None, frame = "centroidal", contacts = None, active_joints = None, weights = None, max_iters = 200, tol = 1e-12))]
    #[allow(clippy::too_many_arguments)]
    fn shape_inertia<'py>(
        &self,
        py: Python<'py>,
        q0: &Bound<'py, PyAny>,
        base0: &Bound<'py, PyAny>,
        target_inertia: Option<&Bound<'py, PyAny>>,
        target_com: Option<&Bound<'py, PyAny>>,
        frame: &str,
        contacts: Option<&Bound<'py, PyAny>>,
        active_joints: Option<&Bound<'py, PyAny>>,
        weights: Option<&Bound<'py, PyAny>>,
        max_iters: usize,
        tol: f64,
    ) -> PyResult<crate::shaping::PyShapingResult> {
        use rmp_core::algorithm::shaping::{InertiaShaper, ShapingOptions, ShapingTarget};
        let frame = parse_frame(frame)?;
        let (q0, base0) = (
            vector(q0, "q0", self.model.nq()).map_err(|e| self.with_lengths(e))?,
            pose(base0, "base0")?,
        );
        let inertia = given(target_inertia)
            .map(|t| crate::convert::matrix3(t, "target_inertia"))
            .transpose()?;
        let com = given(target_com)
            .map(|t| crate::convert::vector3(t, "target_com"))
            .transpose()?;
        let weights = given(weights)
            .map(|w| crate::convert::array::<9>(w, "weights"))
            .transpose()?;
        let contacts = self.contact_ids(contacts)?;
        let active = match given(active_joints) {
            None => None,
            Some(names) => {
                let names: Vec<String> = if let Ok(one) = names.extract::<String>() {
                    vec![one]
                } else {
                    names
                        .extract()
                        .map_err(|_| InputError::new_err("active_joints must be a list of joint names"))?
                };
                // Columns of qdot: a ball joint (by its name) moves three.
                let mut ids = Vec::with_capacity(names.len());
                for name in &names {
                    match self.model.ball_joints().iter().find(|b| &b.name == name) {
                        Some(ball) => ids.extend(ball.velocity..ball.velocity + 3),
                        None => {
                            let j = self.model.joint_id(name).map_err(crate::errors::to_py)?;
                            ids.push(self.model.velocity_index(j));
                        }
                    }
                }
                Some(ids)
            }
        };
        if !tol.is_finite() || tol < 0.0 {
            return Err(InputError::new_err(format!("tol must be finite and >= 0, got {tol}")));
        }
        let target = ShapingTarget {
            inertia,
            com,
            frame,
            weights,
        };
        let options = ShapingOptions {
            contacts,
            active_joints: active,
            max_iters,
            tol,
        };
        let model = &self.model;
        let result = py.detach(|| {
            guard(|| {
                let mut shaper = InertiaShaper::new(model, &target, options)?;
                shaper.solve(model, &q0, &base0)
            })
        })?;
        Ok(crate::shaping::PyShapingResult::new(py, &result))
    }

    // ---- centroidal_momentum -------------------------------------------

    /// The centroidal momentum ``h_G = [k_G; l]``, shape ``(6,)``: angular
    /// momentum about the CoM and linear momentum, world axes.
    ///
    /// Args:
    ///     q: joint vector ``(nq,)``.
    ///     base: world-from-base 4x4 transform.
    ///     qd: joint rates ``(nq,)``.
    ///     base_twist: base body twist ``T0^-1 dT0/dt``, angular-first ``(6,)``.
    fn centroidal_momentum<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        base_twist: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, base, qd) = (self.q(q)?, pose(base, "base")?, self.qdot(qd, "qd")?);
        let v0 = rmp_core::Twist::from(crate::convert::array::<6>(base_twist, "base_twist")?);
        let state = RobotState {
            q: &q,
            base,
            qdot: &qd,
            v0,
        };
        let h = self.run(py, |m, ws| algorithm::centroidal_momentum(m, ws, &state))?;
        Ok(to_numpy1(py, h.as_slice()))
    }

    /// The analytic rate ``dh_G/dt = [dk_G/dt; dl/dt]``, shape ``(6,)`` (world
    /// axes, about the moving CoM): one recursive pass, no finite differences.
    /// By Newton-Euler it is the total external wrench about the CoM.
    ///
    /// Args:
    ///     q, base, qd, base_twist: as :meth:`centroidal_momentum`.
    ///     qdd: joint accelerations ``(nq,)``.
    ///     base_acc: the time derivative of ``base_twist``, angular-first ``(6,)``.
    #[allow(clippy::too_many_arguments)]
    fn centroidal_momentum_rate<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        base_twist: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        base_acc: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, base, qd, qdd) = (
            self.q(q)?,
            pose(base, "base")?,
            self.qdot(qd, "qd")?,
            self.qdot(qdd, "qdd")?,
        );
        let v0 = rmp_core::Twist::from(crate::convert::array::<6>(base_twist, "base_twist")?);
        let a0 = rmp_core::Twist::from(crate::convert::array::<6>(base_acc, "base_acc")?);
        let state = RobotState {
            q: &q,
            base,
            qdot: &qd,
            v0,
        };
        let acceleration = GeneralizedAcceleration { qddot: &qdd, a0 };
        let dh = self.run(py, |m, ws| {
            algorithm::centroidal_momentum_rate(m, ws, &state, &acceleration)
        })?;
        Ok(to_numpy1(py, dh.as_slice()))
    }

    // ---- mass_matrix / bias_forces -----------------------------------------

    /// The joint-space mass matrix ``M(q)`` (composite-rigid-body algorithm):
    /// the kinetic energy is ``1/2 nu^T M nu``. Shape ``(6 + nq, 6 + nq)`` with
    /// a floating base, ``nu = [v0; qd]`` with ``v0`` the base body twist
    /// (angular-first); ``(nq, nq)`` with a fixed base, ``nu = qd``. Mimic
    /// joints are not in ``nu``: their rates follow their leaders'. ``M`` does
    /// not depend on ``base``.
    ///
    /// Args:
    ///     q: joint vector ``(nq,)``.
    ///     base: world-from-base 4x4 transform.
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let m = self.run(py, |m, ws| algorithm::mass_matrix(m, ws, &q, &base).cloned())?;
        Ok(to_numpy2(py, &m))
    }

    /// The bias forces ``h = C(q, nu) nu + g(q)`` (recursive Newton-Euler with
    /// zero acceleration): the generalized forces that hold the robot at zero
    /// acceleration, so that ``M(q) dnu/dt + h = tau``. Shape ``(6 + nq,)``
    /// with a floating base (first the wrench on the base in the base frame,
    /// ``[moment; force]``, then the joints), ``(nq,)`` with a fixed base.
    ///
    /// Args:
    ///     q: joint vector ``(nq,)``.
    ///     base: world-from-base 4x4 transform.
    ///     qd: joint rates ``(nq,)``.
    ///     base_twist: base body twist ``T0^-1 dT0/dt``, angular-first ``(6,)``
    ///         (checked but unused with a fixed base).
    ///     gravity: gravity acceleration ``(3,)``, world coordinates; default
    ///         ``(0, 0, -9.81)``.
    #[pyo3(signature = (q, base, qd, base_twist, gravity = None))]
    fn bias_forces<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        base_twist: &Bound<'py, PyAny>,
        gravity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, base, qd) = (self.q(q)?, pose(base, "base")?, self.qdot(qd, "qd")?);
        let v0 = rmp_core::Twist::from(crate::convert::array::<6>(base_twist, "base_twist")?);
        let gravity = gravity_or_standard(gravity)?;
        let state = RobotState {
            q: &q,
            base,
            qdot: &qd,
            v0,
        };
        let h = self.run(py, |m, ws| algorithm::bias_forces(m, ws, &state, &gravity).cloned())?;
        Ok(to_numpy1(py, h.as_slice()))
    }

    /// Inverse dynamics ``tau = M(q) dnu/dt + h(q, nu)`` (recursive
    /// Newton-Euler): the generalized forces, ordered as in
    /// :meth:`bias_forces`, that give the robot these accelerations. With a
    /// floating base the first six are the wrench the base needs from outside.
    ///
    /// Args:
    ///     q, base, qd, base_twist, gravity: as :meth:`bias_forces`.
    ///     qdd: joint accelerations ``(nq,)``.
    ///     base_acc: the time derivative of ``base_twist``, angular-first ``(6,)``.
    #[pyo3(signature = (q, base, qd, base_twist, qdd, base_acc, gravity = None))]
    #[allow(clippy::too_many_arguments)]
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        base_twist: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        base_acc: &Bound<'py, PyAny>,
        gravity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (q, base, qd, qdd) = (
            self.q(q)?,
            pose(base, "base")?,
            self.qdot(qd, "qd")?,
            self.qdot(qdd, "qdd")?,
        );
        let v0 = rmp_core::Twist::from(crate::convert::array::<6>(base_twist, "base_twist")?);
        let a0 = rmp_core::Twist::from(crate::convert::array::<6>(base_acc, "base_acc")?);
        let gravity = gravity_or_standard(gravity)?;
        let state = RobotState {
            q: &q,
            base,
            qdot: &qd,
            v0,
        };
        let acceleration = GeneralizedAcceleration { qddot: &qdd, a0 };
        let tau = self.run(py, |m, ws| {
            algorithm::inverse_dynamics(m, ws, &state, &acceleration, &gravity).cloned()
        })?;
        Ok(to_numpy1(py, tau.as_slice()))
    }

    // ---- cop -----------------------------------------------------------

    /// The CoP, the ground reaction force and the normal reaction moment
    /// (appendix 8.1) on the plane ``normal . x = ground_height``:
    /// ``f_r = M (r_G'' - g)``, the CoP ``r_P`` where the tangential reaction
    /// moment vanishes, and ``m_n = normal . m_r`` there.
    ///
    /// Args:
    ///     q, base, qd, base_twist, qdd, base_acc: as :meth:`centroidal_momentum_rate`.
    ///     gravity: gravity acceleration ``(3,)``, world coordinates.
    ///     normal: ground normal ``(3,)`` pointing to the robot (normalized here).
    ///     ground_height: ``h`` in ``normal . x = h`` (with the normal normalized).
    ///
    /// Returns:
    ///     (cop, f_r, m_n): ``cop`` ``(3,)`` on the ground, ``f_r`` ``(3,)``, ``m_n`` float.
    ///
    /// Raises:
    ///     rmp.UndefinedError: ``normal . f_r <= 0``: the robot does not push on
    ///         the ground (flight), so no CoP exists.
    ///     ValueError: bad inputs (shapes, NaN, a zero normal).
    #[pyo3(signature = (q, base, qd, base_twist, qdd, base_acc, gravity = None, normal = None, ground_height = 0.0))]
    #[allow(clippy::too_many_arguments, clippy::type_complexity)]
    fn center_of_pressure<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        base: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        base_twist: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
        base_acc: &Bound<'py, PyAny>,
        gravity: Option<&Bound<'py, PyAny>>,
        normal: Option<&Bound<'py, PyAny>>,
        ground_height: f64,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>, f64)> {
        let (q, base, qd, qdd) = (
            self.q(q)?,
            pose(base, "base")?,
            self.qdot(qd, "qd")?,
            self.qdot(qdd, "qdd")?,
        );
        let v0 = rmp_core::Twist::from(crate::convert::array::<6>(base_twist, "base_twist")?);
        let a0 = rmp_core::Twist::from(crate::convert::array::<6>(base_acc, "base_acc")?);
        let ground = ground(gravity, normal, ground_height)?;
        let state = RobotState {
            q: &q,
            base,
            qdot: &qd,
            v0,
        };
        let acceleration = GeneralizedAcceleration { qddot: &qdd, a0 };
        let c = self.run(py, |m, ws| {
            algorithm::center_of_pressure(m, ws, &state, &acceleration, &ground)
        })?;
        Ok((
            to_numpy1(py, c.cop.as_slice()),
            to_numpy1(py, c.force.as_slice()),
            c.normal_moment,
        ))
    }

    // ---- rmp_state -----------------------------------------------------

    /// The RMP of the robot (Table 1, 3D): its 11 generalized coordinates, the
    /// CoM, the CoP, the principal axes (rotation, Euler angles, quaternion),
    /// the tilt chart and, with velocities, the angular momentum and velocity.
    ///
    /// Args:
    ///     q: joint vector ``(nq,)``.
    ///     base: world-from-base 4x4 transform.
    ///     cop: the CoP ``(3,)`` on the ground plane (e.g. from
    ///         :meth:`center_of_pressure`); ``None`` gives the flight state
    ///         (``flight`` true, CoP and leg coordinates NaN, the rest as usual).
    ///     previous: the state at the previous sample: axes are then kept
    ///         without flips or swaps, the quaternion's sign and the angles
    ///         continuous, and ``phi`` held near upright.
    ///     qd: joint rates ``(nq,)``: gives :attr:`RmpState.angular_momentum`
    ///         ``k_G`` and :attr:`RmpState.angular_velocity` ``I_G^-1 k_G``.
    ///     base_twist: base body twist ``T0^-1 dT0/dt``, angular-first ``(6,)``
    ///         (with ``qd``; default zero).
    ///     normal, ground_height: the ground plane (default ``z = 0``).
    ///
    /// Raises:
    ///     ValueError: bad inputs, a ``cop`` off the ground plane, or
    ///         ``base_twist`` without ``qd``.
    #[pyo3(signature = (q, base, cop = None, previous = None, qd = None, base_twist = None, normal = None, ground_height = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn rmp_state(
        &self,
        py: Python<'_>,
        q: &Bound<'_, PyAny>,
        base: &Bound<'_, PyAny>,
        cop: Option<&Bound<'_, PyAny>>,
        previous: Option<PyRef<'_, crate::rmp_state::PyRmpState>>,
        qd: Option<&Bound<'_, PyAny>>,
        base_twist: Option<&Bound<'_, PyAny>>,
        normal: Option<&Bound<'_, PyAny>>,
        ground_height: f64,
    ) -> PyResult<crate::rmp_state::PyRmpState> {
        let (q, base) = (self.q(q)?, pose(base, "base")?);
        let cop = given(cop).map(|c| crate::convert::vector3(c, "cop")).transpose()?;
        let ground = ground(None, normal, ground_height)?;
        let previous = previous.map(|p| p.inner);
        let velocities = match (given(qd), given(base_twist)) {
            (None, None) => None,
            (None, Some(_)) => return Err(InputError::new_err("base_twist needs qd (the joint rates) too")),
            (Some(qd), twist) => {
                let qd = self.qdot(qd, "qd")?;
                let v0 = match twist {
                    Some(t) => rmp_core::Twist::from(crate::convert::array::<6>(t, "base_twist")?),
                    None => rmp_core::Twist::zeros(),
                };
                Some((qd, v0))
            }
        };
        let s = self.run(py, |m, ws| match &velocities {
            None => algorithm::rmp_state(m, ws, &q, &base, cop.as_ref(), &ground, previous.as_ref()),
            Some((qd, v0)) => {
                let state = RobotState {
                    q: &q,
                    base,
                    qdot: qd,
                    v0: *v0,
                };
                algorithm::rmp_state_with_velocity(m, ws, &state, cop.as_ref(), &ground, previous.as_ref())
            }
        })?;
        Ok(crate::rmp_state::PyRmpState { inner: s })
    }

    // ---- batch ---------------------------------------------------------

    /// :meth:`com` for ``N`` configurations at once, equal to the bit to
    /// :meth:`com` of each: the configurations go through the kinematic tree
    /// side by side in vector lanes (``rmp_core::batch``), in chunks of 64,
    /// the chunks in parallel, with the GIL released.
    ///
    /// Args:
    ///     Q: joint vectors, shape ``(N, nq)``.
    ///     bases: base poses, shape ``(N, 4, 4)``, or one ``(4, 4)`` for all.
    ///
    /// Returns:
    ///     CoMs, shape ``(N, 3)``.
    #[pyo3(name = "com_batch", signature = (Q, bases))]
    #[allow(non_snake_case)]
    fn com_batch<'py>(
        &self,
        py: Python<'py>,
        Q: &Bound<'py, PyAny>,
        bases: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, poses) = self.batch_inputs(Q, bases)?;
        let batch = |m: &Model, ws: &mut BatchWorkspace, qs: &[f64], b: &[Se3], o: &mut [f64]| {
            for (o, com) in o.chunks_exact_mut(3).zip(batch::center_of_mass_batch(m, ws, qs, b)?) {
                o.copy_from_slice(com.as_slice());
            }
            Ok(())
        };
        let out = self.run_chunked(py, &q, &poses, 3, batch, |m, ws, qi, base, o| {
            o.copy_from_slice(algorithm::center_of_mass(m, ws, qi, base)?.as_slice());
            Ok(())
        })?;
        crate::convert::reshape2(py, out, poses.len(), 3)
    }

    /// :meth:`crb_inertia` for ``N`` configurations at once, equal to the
    /// bit to :meth:`crb_inertia` of each (side by side in vector lanes,
    /// chunks of 64 in parallel, GIL released, as :meth:`com_batch`): shape
    /// ``(N, 6, 6)``.
    ///
    /// Args:
    ///     Q: ``(N, nq)``; bases: ``(N, 4, 4)`` or ``(4, 4)``; frame: as :meth:`crb_inertia`.
    #[pyo3(name = "crb_inertia_batch", signature = (Q, bases, frame = "world"))]
    #[allow(non_snake_case)]
    fn crb_inertia_batch<'py>(
        &self,
        py: Python<'py>,
        Q: &Bound<'py, PyAny>,
        bases: &Bound<'py, PyAny>,
        frame: &str,
    ) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let frame = parse_frame(frame)?;
        let (q, poses) = self.batch_inputs(Q, bases)?;
        let batch = |m: &Model, ws: &mut BatchWorkspace, qs: &[f64], b: &[Se3], o: &mut [f64]| {
            for (o, inertia) in o
                .chunks_exact_mut(36)
                .zip(batch::crb_inertia_batch(m, ws, qs, b, frame)?)
            {
                crate::convert::write_row_major(&inertia.matrix(), o);
            }
            Ok(())
        };
        let out = self.run_chunked(py, &q, &poses, 36, batch, |m, ws, qi, base, o| {
            let mat = algorithm::crb_inertia(m, ws, qi, base, frame)?.matrix();
            crate::convert::write_row_major(&mat, o);
            Ok(())
        })?;
        crate::convert::reshape3(py, out, poses.len(), 6, 6)
    }

    /// :meth:`crb_inertia_jacobian` for ``N`` configurations at once
    /// (one :meth:`crb_inertia_jacobian` call per configuration, in
    /// parallel, GIL released): ``(N, 9, 6 + nq)`` without contacts, else
    /// ``(N, 9, nq)``.
    ///
    /// Args:
    ///     Q: ``(N, nq)``; bases: ``(N, 4, 4)`` or ``(4, 4)``; contacts, frame:
    ///     as :meth:`crb_inertia_jacobian`.
    #[pyo3(name = "crb_inertia_jacobian_batch", signature = (Q, bases, contacts = None, frame = "world"))]
    #[allow(non_snake_case)]
    fn crb_inertia_jacobian_batch<'py>(
        &self,
        py: Python<'py>,
        Q: &Bound<'py, PyAny>,
        bases: &Bound<'py, PyAny>,
        contacts: Option<&Bound<'py, PyAny>>,
        frame: &str,
    ) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let frame = parse_frame(frame)?;
        let contacts = self.contact_ids(contacts)?;
        let (q, poses) = self.batch_inputs(Q, bases)?;
        let cols = if contacts.is_empty() {
            self.model.nv()
        } else {
            self.model.nqdot()
        };
        let out = self.run_batch(py, &q, &poses, 9 * cols, |m, ws, qi, base, o| {
            use algorithm::crb_inertia_jacobian as cij;
            if contacts.is_empty() {
                crate::convert::write_row_major(cij::crb_inertia_jacobian(m, ws, qi, base, frame)?, o);
            } else {
                crate::convert::write_row_major(
                    cij::crb_inertia_jacobian_with_contacts(m, ws, qi, base, frame, &contacts)?,
                    o,
                );
            }
            Ok(())
        })?;
        crate::convert::reshape3(py, out, poses.len(), 9, cols)
    }

    /// The RMP sample of ``N`` states at once: for each, what
    /// :meth:`center_of_pressure` and :meth:`rmp_state` (with ``qd``) give,
    /// equal to those calls to rounding (the tests compare them row by row),
    /// from one pass through the kinematic tree per chunk of 64
    /// configurations side by side in vector lanes (``rmp_core::batch``);
    /// one thread, GIL released.
    ///
    /// Args:
    ///     Q: ``(N, nq)``; bases: ``(N, 4, 4)`` or ``(4, 4)``.
    ///     Qd, Qdd: joint rates and accelerations, ``(N, nqdot)``.
    ///     base_twists, base_accs: base body twists (angular-first) and their
    ///         time derivatives, ``(N, 6)``.
    ///     sequence: the rows are consecutive samples of one motion, each
    ///         state continuous with the one before (``previous`` of
    ///         :meth:`rmp_state`); ``False``: every row on its own.
    ///     gravity, normal, ground_height: as :meth:`center_of_pressure`.
    ///
    /// Returns:
    ///     A dict of arrays with one row per sample: ``coordinates``
    ///     ``(N, 11)`` (:attr:`RmpState.coordinate_names`); ``com``, ``cop``,
    ///     ``force`` (the ground reaction), ``semi_axes``,
    ///     ``angular_momentum``, ``angular_velocity`` ``(N, 3)``; ``rotation``
    ///     ``(N, 3, 3)``; ``quaternion`` ``(N, 4)`` (x, y, z, w); ``tilt``
    ///     ``(N, 2)``; ``normal_moment``, ``moment_gap`` ``(N,)``;
    ///     ``momentum`` and ``momentum_rate`` ``(N, 6)`` (``h_G = [k_G; l]``
    ///     and its rate); ``flight`` ``(N,)`` bool. In flight the CoP, the
    ///     force, the normal moment and the leg coordinates are NaN.
    ///
    /// Raises:
    ///     ValueError: bad shapes or non-finite values.
    ///     UndefinedError / ValueError: a sample the RMP is not defined for,
    ///         naming the first one (``sample i: ...``).
    #[pyo3(
        name = "rmp_sample_batch",
        signature = (Q, bases, Qd, base_twists, Qdd, base_accs, sequence = true, gravity = None, normal = None, ground_height = 0.0)
    )]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn rmp_sample_batch<'py>(
        &self,
        py: Python<'py>,
        Q: &Bound<'py, PyAny>,
        bases: &Bound<'py, PyAny>,
        Qd: &Bound<'py, PyAny>,
        base_twists: &Bound<'py, PyAny>,
        Qdd: &Bound<'py, PyAny>,
        base_accs: &Bound<'py, PyAny>,
        sequence: bool,
        gravity: Option<&Bound<'py, PyAny>>,
        normal: Option<&Bound<'py, PyAny>>,
        ground_height: f64,
    ) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let (q, poses) = self.batch_inputs(Q, bases)?;
        let (n, nqdot) = (poses.len(), self.model.nqdot());
        let qd = crate::convert::matrix(Qd, "Qd", n, nqdot)?;
        let qdd = crate::convert::matrix(Qdd, "Qdd", n, nqdot)?;
        let twists = |obj: &Bound<'py, PyAny>, name: &str| -> PyResult<Vec<rmp_core::Twist>> {
            let rows = crate::convert::matrix(obj, name, n, 6)?;
            Ok(rows.chunks_exact(6).map(rmp_core::Twist::from_row_slice).collect())
        };
        let (v0, a0) = (twists(base_twists, "base_twists")?, twists(base_accs, "base_accs")?);
        let ground = ground(gravity, normal, ground_height)?;
        let motion = batch::BatchMotion {
            q: &q,
            bases: &poses,
            qdot: &qd,
            v0: &v0,
            qddot: &qdd,
            a0: &a0,
        };
        let model = &self.model;
        let mut out = vec![0.0; n * rmp_batch::WIDTH];
        let failed = py.detach(|| guard(|| Ok(rmp_batch::run(model, &motion, &ground, sequence, &mut out))))?;
        if let Some((i, e)) = failed {
            return Err(sample_error(py, i, e));
        }
        rmp_batch::to_dict(py, &out, n)
    }
}
