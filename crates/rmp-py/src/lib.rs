//! Python bindings of `rmp-core` (`import rmp`).
use pyo3::prelude::*;

/// The compiled core of the `rmp` Python package.
#[pymodule]
fn _rmp(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
