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
//! Modules follow the algorithm stems of `rmp-core`: `model` (`rmp.Model`
//! and its methods, one section per algorithm), `kinematics` (`rmp.Kinematics`:
//! the kinematics once, several quantities), `shaping`, `rmp_state`,
//! `pendulum`, `reduce_log` (through `rmp-reduce`), with
//! `convert` and `errors` at the boundary.
#![warn(missing_docs)]

mod control;
mod convert;
mod errors;
mod kinematics;
mod load_warnings;
mod model;
mod pendulum;
mod reduce_log;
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
    m.add_class::<pendulum::PyReactionWheelPendulum>()?;
    m.add_class::<pendulum::PyRmp3d>()?;
    m.add_class::<pendulum::PyTrajectory>()?;
    m.add_class::<shaping::PyShapingResult>()?;
    m.add_class::<rmp_state::PyRmpState>()?;
    m.add_function(wrap_pyfunction!(reduce_log::reduce_log, m)?)?;
    Ok(())
}
