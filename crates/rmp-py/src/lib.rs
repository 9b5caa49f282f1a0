//! Python bindings of `rmp-core`: the compiled module `rmp._rmp`, re-exported
//! by the `rmp` package (`python/rmp/__init__.py`, typed in `__init__.pyi`).
//!
//! numpy in, numpy out. Arguments are validated before any work (shape,
//! dtype, finiteness, rigidity of poses); Rust errors become the exceptions
//! of `rmp/_errors.py` (all `rmp.Error` and `ValueError`: `InputError`,
//! `ModelError`, `UndefinedError`, `LogError`), or the `OSError` family for
//! files, carrying the core's message; panics are caught at the boundary and surface as
//! `RuntimeError`, never `PanicException`; the algorithms run with the GIL
//! released, batch variants in parallel (rayon).
//!
//! `rmp.control` binds `rmp-control`: `control` (the velocity-level
//! controller and regulator), `control_config`, `control_flywheel`, `control_planner`,
//! `control_swing`, `control_torque`, `control_torque_balance` (the stems of
//! rmp-control's modules).
//!
//! Modules follow the algorithm stems of `rmp-core`: `model` (`rmp.Model`
//! and its methods, one section per algorithm), `kinematics` (`rmp.Kinematics`:
//! the kinematics once, several quantities), `shaping`, `rmp_state`,
//! `pendulum`, `reduce_log` (through `rmp-reduce`), with
//! `convert` and `errors` at the boundary.
#![warn(missing_docs)]

mod control;
mod control_config;
mod control_flywheel;
mod control_planner;
mod control_swing;
mod control_torque;
mod control_torque_balance;
mod convert;
mod errors;
mod kinematics;
mod load_warnings;
mod model;
mod pendulum;
mod reduce_log;
mod rmp_batch;
mod rmp_state;
mod shaping;

use pyo3::prelude::*;

/// The compiled core of the `rmp` package (import `rmp`, not this).
#[pymodule]
fn _rmp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<kinematics::PyKinematics>()?;
    m.add_class::<control::PyBalanceController>()?;
    m.add_class::<control::PyBalanceRegulator>()?;
    m.add_class::<control::PyDesiredMotion>()?;
    m.add_class::<control_config::PyFootConfig>()?;
    m.add_class::<control_config::PyStepParams>()?;
    m.add_class::<control_config::PyStepLimits>()?;
    m.add_class::<control_config::PyStepConfig>()?;
    m.add_class::<control_flywheel::PyLipm>()?;
    m.add_class::<control_flywheel::PyReactionMass>()?;
    m.add_class::<control_swing::PySwingShape>()?;
    m.add_class::<control_swing::PySwingTrajectory>()?;
    m.add_class::<control_swing::PyFootSignal>()?;
    m.add_class::<control_swing::PyTouchdownThresholds>()?;
    m.add_class::<control_planner::PyCentroidalState>()?;
    m.add_class::<control_planner::PyFootState>()?;
    m.add_class::<control_planner::PyMeasuredState>()?;
    m.add_class::<control_planner::PyStepKind>()?;
    m.add_class::<control_planner::PyPlannedStep>()?;
    m.add_class::<control_planner::PyPlannerEvent>()?;
    m.add_class::<control_planner::PyActiveSwing>()?;
    m.add_class::<control_planner::PyStepPlanner>()?;
    m.add_function(wrap_pyfunction!(control_planner::py_capture_point, m)?)?;
    m.add_function(wrap_pyfunction!(control_planner::py_convex_hull, m)?)?;
    m.add_function(wrap_pyfunction!(control_planner::py_inside_convex, m)?)?;
    m.add_class::<control_torque::PyContactShape>()?;
    m.add_class::<control_torque::PyTorqueContact>()?;
    m.add_class::<control_torque::PyTorqueQpParams>()?;
    m.add_class::<control_torque::PyTorqueState>()?;
    m.add_class::<control_torque::PyFrameAccelerationTask>()?;
    m.add_class::<control_torque::PyTorqueTargets>()?;
    m.add_class::<control_torque::PyTorqueSolution>()?;
    m.add_class::<control_torque::PyTorqueQp>()?;
    m.add_class::<control_torque_balance::PyTorqueBalanceController>()?;
    m.add_class::<pendulum::PyReactionWheelPendulum>()?;
    m.add_class::<pendulum::PyRmp3d>()?;
    m.add_class::<pendulum::PyTrajectory>()?;
    m.add_class::<shaping::PyShapingResult>()?;
    m.add_class::<rmp_state::PyRmpState>()?;
    m.add_function(wrap_pyfunction!(reduce_log::reduce_log, m)?)?;
    Ok(())
}
