//! Rust errors and panics to precise Python exceptions.

use std::any::Any;
use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::PyErr;
use rmp_core::RmpError;

create_exception!(
    rmp,
    UndefinedError,
    PyValueError,
    "A physical quantity is undefined at this state, e.g. no center of pressure while the robot does not push on the ground (flight), or no CoM for a massless robot. A subclass of ValueError."
);

/// Maps an [`RmpError`] to the Python exception that users catch: `OSError`
/// for I/O (missing files are caught earlier as `FileNotFoundError`),
/// `rmp.UndefinedError` (a `ValueError`) for an undefined quantity, else
/// `ValueError`; the message is the error's own, which names the problem.
pub fn to_py(err: RmpError) -> PyErr {
    match err {
        RmpError::Io(msg) => PyOSError::new_err(msg),
        RmpError::Undefined(_) => UndefinedError::new_err(err.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// Runs `f`, turning a Rust panic into a `RuntimeError` (never a
/// `PanicException`) and an [`RmpError`] into its Python exception.
pub fn guard<R>(f: impl FnOnce() -> Result<R, RmpError>) -> Result<R, PyErr> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(r)) => Ok(r),
        Ok(Err(e)) => Err(to_py(e)),
        Err(payload) => Err(PyRuntimeError::new_err(format!(
            "internal error in rmp (please report it): {}",
            panic_message(payload.as_ref())
        ))),
    }
}
