//! numpy <-> Rust at the boundary: every argument is validated here (dtype,
//! shape, finiteness, rigidity) before any work, with messages that name the
//! argument, e.g. `q must have shape (28,), got (3,)`.

use nalgebra::{Dim, Matrix, Matrix4, RawStorage, Vector3};
use numpy::ndarray::Array2;
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayLikeDyn, PyArrayMethods,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use rmp_core::Se3;

use crate::errors::InputError;

/// Formats a shape the way numpy prints it: `(3,)`, `(4, 4)`, `()`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")
        ),
    }
}

/// Any array-like of real numbers as a float64 array (a copy only when needed).
///
/// Rejects `None`, complex / string / object arrays and ragged sequences with a
/// `ValueError` naming `name`.
pub fn float_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<PyArrayLikeDyn<'py, f64, AllowTypeChange>> {
    if obj.is_none() {
        return Err(InputError::new_err(format!(
            "{name} must be an array of floats, got None"
        )));
    }
    let converted;
    let arr = match obj.cast::<PyUntypedArray>() {
        Ok(arr) => arr,
        Err(_) => {
            // a list or scalar: what numpy makes of it, for the dtype check
            converted = obj
                .py()
                .import("numpy")
                .and_then(|np| np.call_method1("asarray", (obj,)))
                .map_err(|e| InputError::new_err(format!("{name} must be an array of floats: {e}")))?;
            converted
                .cast::<PyUntypedArray>()
                .map_err(|_| InputError::new_err(format!("{name} must be an array of floats")))?
        }
    };
    {
        let dtype = arr.dtype();
        // i/u: integers, f: floats. Booleans are refused (True is not a number
        // of radians); everything else would need a lossy cast.
        if !matches!(dtype.kind(), b'i' | b'u' | b'f') {
            return Err(InputError::new_err(format!(
                "{name} must hold real numbers, got an array of dtype {}",
                dtype.str().map(|s| s.to_string()).unwrap_or_else(|_| "?".into())
            )));
        }
    }
    match obj.extract::<PyArrayLikeDyn<'py, f64, AllowTypeChange>>() {
        Ok(arr) => Ok(arr),
        Err(err) => Err(InputError::new_err(format!("{name} must be an array of floats: {err}"))),
    }
}

fn not_finite(name: &str, index: &str, value: f64) -> PyErr {
    InputError::new_err(format!("{name}{index} is not finite ({value})"))
}

/// A 1-d float vector of length `len`, finite.
pub fn vector(obj: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<Vec<f64>> {
    // Fast path: already a float64 vector (the common case; no conversion,
    // and no borrow bookkeeping: the data is copied out at once).
    if let Ok(arr) = obj.cast::<PyArray1<f64>>() {
        let n = arr.len();
        if n != len {
            return Err(InputError::new_err(format!(
                "{name} must have shape ({len},), got ({n},)"
            )));
        }
        let out = if arr.is_c_contiguous() { arr.to_vec().ok() } else { None }
            .unwrap_or_else(|| arr.to_owned_array().to_vec());
        if let Some(i) = out.iter().position(|x| !x.is_finite()) {
            return Err(not_finite(name, &format!("[{i}]"), out[i]));
        }
        return Ok(out);
    }
    let arr = float_array(obj, name)?;
    let shape = arr.shape();
    if shape != [len] {
        return Err(InputError::new_err(format!(
            "{name} must have shape ({len},), got {}",
            shape_str(shape)
        )));
    }
    let view = arr.as_array();
    let out: Vec<f64> = view.iter().copied().collect();
    if let Some(i) = out.iter().position(|x| !x.is_finite()) {
        return Err(not_finite(name, &format!("[{i}]"), out[i]));
    }
    Ok(out)
}

/// A fixed-size float vector (`[f64; N]`), finite.
pub fn array<const N: usize>(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; N]> {
    let v = vector(obj, name, N)?;
    let mut out = [0.0; N];
    out.copy_from_slice(&v);
    Ok(out)
}

/// A `rows x cols` float matrix, finite, row-major.
pub fn matrix(obj: &Bound<'_, PyAny>, name: &str, rows: usize, cols: usize) -> PyResult<Vec<f64>> {
    if let Ok(arr) = obj.cast::<PyArray2<f64>>() {
        let shape = arr.shape();
        if shape != [rows, cols] {
            return Err(InputError::new_err(format!(
                "{name} must have shape ({rows}, {cols}), got {}",
                shape_str(shape)
            )));
        }
        let values = if arr.is_c_contiguous() { arr.to_vec().ok() } else { None }
            .unwrap_or_else(|| arr.to_owned_array().iter().copied().collect());
        return finite_row_major(values.iter(), name, rows, cols);
    }
    let arr = float_array(obj, name)?;
    let shape = arr.shape();
    if shape != [rows, cols] {
        return Err(InputError::new_err(format!(
            "{name} must have shape ({rows}, {cols}), got {}",
            shape_str(shape)
        )));
    }
    let view = arr.as_array();
    finite_row_major(view.iter(), name, rows, cols)
}

/// Collects a row-major iteration, rejecting NaN / inf with its index.
fn finite_row_major<'a>(
    values: impl Iterator<Item = &'a f64>,
    name: &str,
    rows: usize,
    cols: usize,
) -> PyResult<Vec<f64>> {
    let mut out = Vec::with_capacity(rows * cols);
    for (k, x) in values.enumerate() {
        if !x.is_finite() {
            return Err(not_finite(name, &format!("[{}, {}]", k / cols, k % cols), *x));
        }
        out.push(*x);
    }
    Ok(out)
}

/// A 4x4 homogeneous transform (world from frame): finite, last row
/// `[0, 0, 0, 1]`, rotation block orthonormal with det +1.
pub fn pose(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Se3> {
    let m = matrix(obj, name, 4, 4)?;
    let m = Matrix4::from_row_slice(&m);
    Se3::from_matrix(&m).map_err(|e| InputError::new_err(format!("{name} is not a rigid transform: {e}")))
}

/// A rigid transform from 16 finite row-major values.
pub fn se3_from_row_major(values: &[f64], name: &str) -> PyResult<Se3> {
    if let Some(k) = values.iter().position(|x| !x.is_finite()) {
        return Err(not_finite(name, &format!("[{}, {}]", k / 4, k % 4), values[k]));
    }
    Se3::from_matrix(&Matrix4::from_row_slice(values))
        .map_err(|e| InputError::new_err(format!("{name} is not a rigid transform: {e}")))
}

/// [`se3_from_row_major`] without a label, for batches: `None` unless the
/// values are a finite rigid transform (then call it again for the message).
pub fn se3_if_valid(values: &[f64]) -> Option<Se3> {
    if values.iter().all(|x| x.is_finite()) {
        Se3::from_matrix(&Matrix4::from_row_slice(values)).ok()
    } else {
        None
    }
}

/// Writes a matrix into `out` in row-major order.
pub fn write_row_major<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(m: &Matrix<f64, R, C, S>, out: &mut [f64]) {
    let cols = m.ncols();
    for i in 0..m.nrows() {
        for j in 0..cols {
            out[i * cols + j] = m[(i, j)];
        }
    }
}

/// A flat row-major buffer as an `(n, a)` array (no copy).
pub fn reshape2(py: Python<'_>, data: Vec<f64>, n: usize, a: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let arr =
        Array2::from_shape_vec((n, a), data).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(arr.into_pyarray(py))
}

/// A flat row-major buffer as an `(n, a, b)` array (no copy).
pub fn reshape3(
    py: Python<'_>,
    data: Vec<f64>,
    n: usize,
    a: usize,
    b: usize,
) -> PyResult<Bound<'_, numpy::PyArray3<f64>>> {
    let arr = numpy::ndarray::Array3::from_shape_vec((n, a, b), data)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(arr.into_pyarray(py))
}

/// A 3x3 matrix, finite.
pub fn matrix3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<nalgebra::Matrix3<f64>> {
    let m = matrix(obj, name, 3, 3)?;
    Ok(nalgebra::Matrix3::from_row_slice(&m))
}

/// A 3-vector, finite.
pub fn vector3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector3<f64>> {
    Ok(Vector3::from(array::<3>(obj, name)?))
}

/// Any nalgebra matrix as a new 2-d numpy array (C order).
pub fn to_numpy2<'py, R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
    py: Python<'py>,
    m: &Matrix<f64, R, C, S>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A slice as a new 1-d numpy array.
pub fn to_numpy1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// The 4x4 matrix of a transform.
pub fn pose_to_numpy<'py>(py: Python<'py>, t: &Se3) -> Bound<'py, PyArray2<f64>> {
    to_numpy2(py, &t.to_matrix())
}

/// An `(n, 2)` float array of finite points (e.g. a sole polygon's vertices).
pub fn points2(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<[f64; 2]>> {
    let arr = float_array(obj, name)?;
    let shape = arr.shape().to_vec();
    if shape.len() != 2 || shape[1] != 2 {
        return Err(InputError::new_err(format!(
            "{name} must have shape (n, 2), got {}",
            shape_str(&shape)
        )));
    }
    let view = arr.as_array();
    let values = finite_row_major(view.iter(), name, shape[0], 2)?;
    Ok(values.chunks(2).map(|p| [p[0], p[1]]).collect())
}

/// A float scalar, finite.
pub fn finite_scalar(value: f64, name: &str) -> PyResult<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(not_finite(name, "", value))
    }
}
