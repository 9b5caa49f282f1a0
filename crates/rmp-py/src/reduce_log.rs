//! `rmp.reduce_log`: a ROS 2 log (MCAP, `.db3`, bag directory) to an RMP trajectory, through the same
//! Rust pipeline as `rmp-cli reduce` (`rmp_reduce::reduce_to_records`).

use std::path::PathBuf;

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::IntoPyArray;
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rmp_reduce::fields::{Shape, FIELDS, MAX_COMPONENTS};
use rmp_reduce::input::motion::AngleUnit;
use rmp_reduce::output::mcap::McapOptions;
use rmp_reduce::output::parquet::{Label, ParquetSink};
use rmp_reduce::record::COORDINATE_NAMES;
use rmp_reduce::{reduce_to_records, Collected, FileSink, OutputFormat, ReduceOptions, ReduceSummary, RmpRecord};

use crate::errors::{reduce_to_py, InputError};

fn shape_bug(e: numpy::ndarray::ShapeError) -> PyErr {
    PyRuntimeError::new_err(format!("internal error in rmp (please report it): {e}"))
}

fn matrices(records: &[RmpRecord], f: impl Fn(&RmpRecord) -> nalgebra::Matrix3<f64>) -> Array3<f64> {
    Array3::from_shape_fn((records.len(), 3, 3), |(i, r, c)| f(&records[i])[(r, c)])
}

/// Reduces a ROS 2 log (``sensor_msgs/JointState`` plus a base pose from
/// ``/tf``, ``PoseStamped`` or ``Odometry``) to the RMP at every joint-state
/// sample, with the same code as ``rmp-cli reduce`` and the GIL released.
///
/// Args:
///     path: the log: a ``.mcap`` file, a ``.db3`` file (rosbag2 sqlite3) or a
///         rosbag2 bag directory (``metadata.yaml`` and its split files).
///     urdf: a robot file, URDF or MJCF (told apart by the root element);
///         ``None``: the log's ``/robot_description``.
///     joints_topic: a ``JointState`` topic or a list of them, merged by time
///         (a joint missing from one message takes its latest value);
///         ``None``: every ``sensor_msgs/msg/JointState`` topic of the log.
///     base_topic: a ``PoseStamped`` / ``Odometry`` topic; ``None``: ``/tf``.
///     base_frame: the base link's tf frame (default: the URDF root link).
///     world_frame: the world frame (default: the tf root).
///     fixed_base: the base is fixed: no pose needed.
///     ground_height: height of the ground plane ``z = h`` (m).
///     start, end: log-time window (ns, inclusive).
///     strict: refuse a robot model with load warnings (a non-physical link
///         inertia, ...); by default they are in ``warnings``.
///
/// Returns:
///     ReduceResult: attributes (also items, ``result["com"]``), numpy
///     arrays with one row per sample: ``log_time``, ``stamp`` (ns,
///     uint64), ``time`` (s since the first sample), ``mass``, ``com`` (N, 3),
///     ``cop`` (N, 3), ``inertia`` (N, 3, 3; centroidal, world axes),
///     ``semi_axes`` (N, 3), ``rotation`` (N, 3, 3; principal axes as
///     columns), ``orientation`` (N, 4; quaternion x, y, z, w), ``leg_length``,
///     ``theta``, ``phi`` (held near upright), ``tilt`` (N, 2; the leg's
///     ground-plane components, smooth through upright), ``moment_gap``,
///     ``coordinates`` (N, 11), ``angular_momentum`` (N, 3; ``k_G``),
///     ``angular_velocity`` (N, 3; ``I_G^-1 k_G``), ``measured_cop`` and
///     ``measured_force`` (N, 3; the force plates', NaN without them), ``flight`` (bool; the CoP
///     and leg are NaN in flight); and ``coordinate_names``, ``frame`` (world frame),
///     ``info`` (provenance, samples, ``skipped`` counts by reason key such
///     as ``"pose_gap"``, damage) and
///     ``warnings`` (list of str). A log truncated partway is reduced as far
///     as it reads, with ``info["damage"]`` set and a warning.
///
/// Raises:
///     FileNotFoundError: the log or the URDF does not exist (and the rest of
///         the ``OSError`` family for files that cannot be read).
///     rmp.LogError: not a ROS 2 log, no joint states, joints missing from the
///         log, no sample reduced; a malformed motion table (naming its file
///         and line), a column that is no coordinate of the model.
///     rmp.ModelError: an unusable URDF.
///     rmp.InputError: bad arguments (``start`` after ``end``, ...).
#[pyfunction]
#[pyo3(signature = (path, urdf = None, joints_topics = Vec::new(), base_topic = None, base_frame = None, world_frame = None, fixed_base = false, ground_height = 0.0, start = None, end = None, strict = false, output = None, log_column = None, model = None, grf = None, speeds = None, angles = None))]
#[allow(clippy::too_many_arguments)]
pub fn reduce_log<'py>(
    py: Python<'py>,
    path: PathBuf,
    urdf: Option<PathBuf>,
    joints_topics: Vec<String>,
    base_topic: Option<String>,
    base_frame: Option<String>,
    world_frame: Option<String>,
    fixed_base: bool,
    ground_height: f64,
    start: Option<u64>,
    end: Option<u64>,
    strict: bool,
    output: Option<PathBuf>,
    log_column: Option<String>,
    model: Option<PathBuf>,
    grf: Option<PathBuf>,
    speeds: Option<PathBuf>,
    angles: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    if urdf.is_some() && model.is_some() {
        return Err(InputError::new_err("pass the robot file as urdf= or model=, not both"));
    }
    let urdf = urdf.or(model);
    let angles = angles
        .map(|a| a.parse::<AngleUnit>())
        .transpose()
        .map_err(InputError::new_err)?;
    for (what, p) in [("force plates", &grf), ("speeds", &speeds)] {
        if let Some(p) = p.as_ref().filter(|p| !p.exists()) {
            return Err(PyFileNotFoundError::new_err(format!(
                "{what} not found: '{}'",
                p.display()
            )));
        }
    }
    let format = output.as_deref().map(OutputFormat::of_path);
    if log_column.is_some() && format != Some(OutputFormat::Parquet) {
        return Err(InputError::new_err(
            "log_column needs a Parquet output (an output path ending in .parquet)",
        ));
    }
    if !path.exists() {
        return Err(PyFileNotFoundError::new_err(format!(
            "log not found: '{}'",
            path.display()
        )));
    }
    if let Some(u) = &urdf {
        // Validated (regular file, bounded size, UTF-8) before the pipeline reads it.
        crate::model::read_urdf_file(u)?;
    }
    if !ground_height.is_finite() {
        return Err(InputError::new_err(format!(
            "ground_height must be finite, got {ground_height}"
        )));
    }
    if let (Some(s), Some(e)) = (start, end) {
        if s > e {
            return Err(InputError::new_err(format!("start ({s}) is after end ({e})")));
        }
    }
    let mut opts = ReduceOptions::new(path);
    opts.model = urdf;
    opts.joints_topics = joints_topics;
    opts.base_topic = base_topic;
    opts.base_frame = base_frame;
    opts.world_frame = world_frame;
    opts.fixed_base = fixed_base;
    opts.strict = strict;
    opts.ground_height = ground_height;
    opts.start = start;
    opts.end = end;
    opts.tool = format!("rmp (Python) {}", env!("CARGO_PKG_VERSION"));
    opts.grf = grf;
    opts.speeds = speeds;
    opts.angles = angles;

    let outcome = py.detach(move || {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let mut warnings = Vec::new();
            let mut warn = |w| warnings.push(w);
            // into a file (streaming, bounded memory), or into memory
            let result = match &output {
                Some(dest) => {
                    let make_sink = || match &log_column {
                        Some(name) => {
                            let label = Label {
                                column: "log".into(),
                                value: name.clone(),
                            };
                            ParquetSink::create_labelled(dest, Some(label)).map(|s| FileSink::Parquet(Box::new(s)))
                        }
                        None => FileSink::create(dest, OutputFormat::of_path(dest), &McapOptions::default()),
                    };
                    rmp_reduce::reduce_log(&opts, make_sink, &mut |_, _| {}, &mut warn)
                        .map(|((), summary)| (None, summary))
                }
                None => reduce_to_records(&opts, &mut warn).map(|(c, summary)| (Some(c), summary)),
            };
            (result, warnings)
        }))
    });
    let (result, warnings) = outcome
        .map_err(|_| PyRuntimeError::new_err("internal error in rmp (please report it): reduce_log panicked"))?;
    let (collected, summary) = result.map_err(reduce_to_py)?;
    let out = PyDict::new(py);
    if let Some(collected) = collected {
        record_arrays(&out, &collected)?;
    }
    out.set_item("info", info_dict(py, &summary)?)?;
    out.set_item("warnings", warnings)?;

    // A truncated log is not an error (its readable part is reduced) but says so.
    if let Some(damage) = &summary.damage {
        let warnings_mod = py.import("warnings")?;
        warnings_mod.call_method1(
            "warn",
            (format!("rmp.reduce_log: the log is truncated or damaged: {damage}"),),
        )?;
    }
    Ok(out)
}

/// One numpy array per output field, and the time columns.
fn record_arrays(out: &Bound<'_, PyDict>, collected: &Collected) -> PyResult<()> {
    let py = out.py();
    let r = &collected.records;
    out.set_item(
        "log_time",
        Array1::from_iter(r.iter().map(|x| x.log_time)).into_pyarray(py),
    )?;
    out.set_item("stamp", Array1::from_iter(r.iter().map(|x| x.stamp)).into_pyarray(py))?;
    let t0 = r.first().map_or(0, |x| x.stamp);
    out.set_item(
        "time",
        // the difference first: exact, where two epoch-scale f64 lose up to 256 ns
        Array1::from_iter(r.iter().map(|x| (i128::from(x.stamp) - i128::from(t0)) as f64 * 1e-9)).into_pyarray(py),
    )?;
    // one array per output field (the same table as /rmp/state and the CSV)
    let mut values = [0.0; MAX_COMPONENTS];
    for f in FIELDS {
        let k = f.shape.count();
        let mut flat = Vec::with_capacity(r.len() * k);
        for rec in r {
            (f.values)(rec, &mut values);
            flat.extend_from_slice(&values[..k]);
        }
        match f.shape {
            Shape::Scalar => out.set_item(f.name, Array1::from_vec(flat).into_pyarray(py))?,
            Shape::Flag => out.set_item(
                f.name,
                Array1::from_iter(flat.iter().map(|&v| v != 0.0)).into_pyarray(py),
            )?,
            Shape::Symmetric3 => {
                // xx xy xz yy yz zz -> the full symmetric matrix
                const AT: [[usize; 3]; 3] = [[0, 1, 2], [1, 3, 4], [2, 4, 5]];
                let full = Array3::from_shape_fn((r.len(), 3, 3), |(i, a, b)| flat[6 * i + AT[a][b]]);
                out.set_item(f.name, full.into_pyarray(py))?
            }
            _ => out.set_item(
                f.name,
                Array2::from_shape_vec((r.len(), k), flat)
                    .map_err(shape_bug)?
                    .into_pyarray(py),
            )?,
        }
    }
    out.set_item("rotation", matrices(r, |x| x.axes).into_pyarray(py))?;
    out.set_item("coordinate_names", COORDINATE_NAMES.to_vec())?;
    out.set_item("frame", collected.frame.clone())?;
    Ok(())
}

/// The run's provenance and counts.
fn info_dict<'py>(py: Python<'py>, summary: &ReduceSummary) -> PyResult<Bound<'py, PyDict>> {
    let info = PyDict::new(py);
    let i = &summary.info;
    info.set_item("tool", &i.tool)?;
    info.set_item("input", &i.input)?;
    info.set_item("urdf_source", &i.urdf_source)?;
    info.set_item("urdf_sha256", &i.urdf_sha256)?;
    info.set_item("robot", &i.robot)?;
    info.set_item("joints_topics", i.joints_topics.clone())?;
    info.set_item("base_source", &i.base_source)?;
    info.set_item("topics", i.topics.clone())?;
    info.set_item("world_frame", &i.world_frame)?;
    info.set_item("base_frame", &i.base_frame)?;
    info.set_item("samples", i.samples)?;
    info.set_item("flight_samples", i.flight_samples)?;
    let skipped = PyDict::new(py);
    for (reason, n) in &summary.skipped {
        skipped.set_item(reason.key(), n)?;
    }
    info.set_item("skipped", skipped)?;
    info.set_item("damage", summary.damage.clone().or_else(|| i.damage.clone()))?;
    info.set_item("messages", summary.messages)?;
    info.set_item("elapsed_s", summary.elapsed.as_secs_f64())?;
    Ok(info)
}
