//! Rust errors and panics to precise Python exceptions.

use std::any::Any;
use std::panic::{catch_unwind, AssertUnwindSafe};

use std::io::ErrorKind;

use pyo3::exceptions::{PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError, PyRuntimeError};
use pyo3::{PyErr, PyResult};
use rmp_core::RmpError;
use rmp_reduce::ReduceError;

// The classes live in `rmp/_errors.py` (multiple bases: `rmp.Error` and
// `ValueError`), and are looked up when an error is raised.
pyo3::import_exception!(rmp._errors, InputError);
pyo3::import_exception!(rmp._errors, ModelError);
pyo3::import_exception!(rmp._errors, UndefinedError);
pyo3::import_exception!(rmp._errors, LogError);
pyo3::import_exception!(rmp._errors, PhysicsWarning);

/// An I/O error of `kind` as Python's own `OSError` subclass for it.
pub fn io_to_py(kind: ErrorKind, message: String) -> PyErr {
    match kind {
        ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
        ErrorKind::IsADirectory => PyIsADirectoryError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}

/// Maps an [`RmpError`] to the Python exception that users catch: the
/// `OSError` family for I/O, `rmp.UndefinedError` for an undefined quantity,
/// `rmp.ModelError` for a robot file, else `rmp.InputError` (all `rmp.Error`
/// and `ValueError`); the message is the error's own, which names the problem.
pub fn to_py(err: RmpError) -> PyErr {
    match err {
        RmpError::Io { kind, message } => io_to_py(kind, message),
        RmpError::Undefined(_) => UndefinedError::new_err(err.to_string()),
        RmpError::UrdfParse(_)
        | RmpError::MjcfParse(_)
        | RmpError::OsimParse(_)
        | RmpError::InvalidModel(_)
        | RmpError::NonPhysicalInertia(_) => ModelError::new_err(err.to_string()),
        other => InputError::new_err(other.to_string()),
    }
}

/// Maps a [`ReduceError`]: I/O to the `OSError` family, a bad robot model to
/// `rmp.ModelError`, bad options to `rmp.InputError`, the rest (a malformed
/// log, missing data, an output encoder failure) to `rmp.LogError`.
pub fn reduce_to_py(err: ReduceError) -> PyErr {
    let message = err.to_string();
    match err {
        ReduceError::Io { error, .. } => io_to_py(error.kind(), message),
        ReduceError::Model { .. } => ModelError::new_err(message),
        ReduceError::InvalidOptions(_) => InputError::new_err(message),
        ReduceError::MalformedLog(_) | ReduceError::MissingData(_) | ReduceError::Output(_) => {
            LogError::new_err(message)
        }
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
    no_panic(|| f().map_err(to_py))
}

/// Runs `f`, turning a Rust panic into a `RuntimeError` (never a
/// `PanicException`); its own errors pass through.
pub fn no_panic<R>(f: impl FnOnce() -> PyResult<R>) -> PyResult<R> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => Err(PyRuntimeError::new_err(format!(
            "internal error in rmp (please report it): {}",
            panic_message(payload.as_ref())
        ))),
    }
}
