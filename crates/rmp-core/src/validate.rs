//! Argument checks shared by the algorithms: every public function checks its
//! inputs up front with these and returns [`RmpError`] naming the argument,
//! never panics.

use crate::model::Model;
use crate::{Result, RmpError, Workspace};

/// `values` has length `len` and is finite (`RmpError::Shape` /
/// `RmpError::InvalidInput` naming `name` and the first bad index).
pub fn check_vector(name: &str, values: &[f64], len: usize) -> Result<()> {
    if values.len() != len {
        return Err(RmpError::Shape(format!(
            "{name} must have length {len}, got {}",
            values.len()
        )));
    }
    check_finite(name, values)
}

/// Every entry of `values` is finite (`RmpError::InvalidInput` naming `name`,
/// the first bad index and its value).
pub fn check_finite(name: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(RmpError::InvalidInput(format!(
            "{name}[{i}] = {} is not finite",
            values[i]
        ))),
    }
}

/// `ws` was made for `model` (`RmpError::Shape` otherwise).
pub fn check_workspace(model: &Model, ws: &Workspace) -> Result<()> {
    if ws.world_from_body.len() != model.bodies().len()
        || ws.connection.ncols() != model.nqdot()
        || ws.q.len() != model.nq()
    {
        return Err(RmpError::Shape("the workspace was created for another model".into()));
    }
    Ok(())
}

/// `ws` holds the dynamics buffers of `model`: `6 + nqdot` rows with a floating
/// base, `nqdot` with a fixed one (`RmpError::Shape` otherwise, e.g. for a
/// workspace made before [`Model::with_base_kind`]). Returns that size.
pub(crate) fn check_dynamics_workspace(model: &Model, ws: &Workspace) -> Result<usize> {
    check_workspace(model, ws)?;
    let dim = crate::workspace::dynamics_dim(model);
    if ws.generalized_force.len() != dim {
        return Err(RmpError::Shape(format!(
            "the workspace's dynamics buffers are for {} velocities, the model has {dim} (a workspace made for the other base kind?)",
            ws.generalized_force.len()
        )));
    }
    Ok(dim)
}
