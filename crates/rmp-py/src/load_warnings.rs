//! `rmp.PhysicsWarning`: what a robot file held that rmp loads as given but
//! flags (e.g. a non-physical link inertia), raised through Python's
//! `warnings` machinery so that filters (`"error"`, `"ignore"`) apply.

use std::ffi::CString;

use pyo3::prelude::*;
use rmp_core::Model;

use crate::errors::PhysicsWarning;

/// Emits each of the model's load warnings once, as `warnings.warn(text,
/// rmp.PhysicsWarning)` pointing at the caller's line.
///
/// # Errors
/// The warning as an exception when a filter turns warnings into errors.
pub fn emit(py: Python<'_>, model: &Model) -> PyResult<()> {
    let category = py.get_type::<PhysicsWarning>();
    for w in model.warnings() {
        // Interior NULs cannot come from a parsed XML name; replace them defensively.
        let text = CString::new(w.to_string().replace('\0', "?")).unwrap_or_default();
        PyErr::warn(py, category.as_any(), &text, 1)?;
    }
    Ok(())
}
