//! `Model.rmp_sample_batch`: the RMP samples of many states through
//! `rmp_core::batch::rmp_sample_batch`, packed one row per sample and
//! returned as a dict of arrays.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rmp_core::algorithm::{self, Ground, RmpSample, RmpState};
use rmp_core::batch::{self, BatchMotion, BatchWorkspace, Continuity};
use rmp_core::{Model, RmpError, Workspace};

use crate::model::BATCH_CHUNK;

/// The fields of a packed row, in order, with their shapes per sample
/// (`flight` is packed as 0.0 / 1.0 and returned as bools).
const FIELDS: [(&str, &[usize]); 15] = [
    ("com", &[3]),
    ("cop", &[3]),
    ("force", &[3]),
    ("normal_moment", &[]),
    ("coordinates", &[11]),
    ("semi_axes", &[3]),
    ("rotation", &[3, 3]),
    ("quaternion", &[4]),
    ("tilt", &[2]),
    ("moment_gap", &[]),
    ("angular_momentum", &[3]),
    ("angular_velocity", &[3]),
    ("momentum", &[6]),
    ("momentum_rate", &[6]),
    ("flight", &[]),
];

/// Values per packed row: the sum of [`FIELDS`]' sizes.
pub const WIDTH: usize = {
    let (mut width, mut i) = (0, 0);
    while i < FIELDS.len() {
        let (shape, mut size, mut j) = (FIELDS[i].1, 1, 0);
        while j < shape.len() {
            size *= shape[j];
            j += 1;
        }
        width += size;
        i += 1;
    }
    width
};

/// Writes `sample` into `row` in [`FIELDS`] order.
fn pack(sample: &RmpSample, row: &mut [f64]) {
    let s = &sample.state;
    let nan3 = [f64::NAN; 3];
    let (force, normal_moment) = match &sample.contact {
        Some(c) => (c.force.into(), c.normal_moment),
        None => (nan3, f64::NAN),
    };
    let mut rotation = [0.0; 9];
    crate::convert::write_row_major(&s.rotation, &mut rotation);
    let parts: [&[f64]; 15] = [
        s.com.as_slice(),
        s.cop.as_slice(),
        &force,
        &[normal_moment],
        &s.coordinates(),
        s.semi_axes.as_slice(),
        &rotation,
        s.quaternion.coords.as_slice(),
        s.tilt.as_slice(),
        &[s.moment_gap],
        s.angular_momentum.as_ref().map_or(&nan3[..], |k| k.as_slice()),
        s.angular_velocity.as_ref().map_or(&nan3[..], |w| w.as_slice()),
        sample.momentum.as_slice(),
        sample.momentum_rate.as_slice(),
        &[if s.flight { 1.0 } else { 0.0 }],
    ];
    let mut at = 0;
    for part in parts {
        row[at..at + part.len()].copy_from_slice(part);
        at += part.len();
    }
    debug_assert_eq!(at, WIDTH);
}

/// Rows `range` of `motion`.
fn rows<'a>(model: &Model, motion: &BatchMotion<'a>, range: std::ops::Range<usize>) -> BatchMotion<'a> {
    let (nq, nqdot) = (model.nq(), model.nqdot());
    BatchMotion {
        q: &motion.q[range.start * nq..range.end * nq],
        bases: &motion.bases[range.clone()],
        qdot: &motion.qdot[range.start * nqdot..range.end * nqdot],
        v0: &motion.v0[range.clone()],
        qddot: &motion.qddot[range.start * nqdot..range.end * nqdot],
        a0: &motion.a0[range],
    }
}

/// Packs the samples of `motion` into `out` (`WIDTH` per sample), in chunks
/// of [`BATCH_CHUNK`], each chunk continuous with the last state of the one before
/// when `sequence`. On a failing chunk its samples are rerun one at a time,
/// so that the error returned is the first failing sample's, with its index.
pub fn run(
    model: &Model,
    motion: &BatchMotion<'_>,
    ground: &Ground,
    sequence: bool,
    out: &mut [f64],
) -> Option<(usize, RmpError)> {
    let n = motion.bases.len();
    let mut ws = BatchWorkspace::new(model, BATCH_CHUNK.min(n).max(1));
    let mut last: Option<RmpState> = None;
    for start in (0..n).step_by(BATCH_CHUNK) {
        let range = start..(start + BATCH_CHUNK).min(n);
        let chunk = rows(model, motion, range.clone());
        let continuity = if sequence {
            Continuity::Sequence(last.as_ref())
        } else {
            Continuity::Independent
        };
        match batch::rmp_sample_batch(model, &mut ws, &chunk, ground, continuity) {
            Ok(samples) => {
                for (sample, row) in samples.iter().zip(out[start * WIDTH..].chunks_exact_mut(WIDTH)) {
                    pack(sample, row);
                }
                last = samples.last().map(|s| s.state);
            }
            Err(batch_error) => return Some(first_failure(model, &chunk, ground, sequence, last, start, batch_error)),
        }
    }
    None
}

/// The first sample of `chunk` (its rows starting at sample `start`) that
/// the single call refuses, with its error; `batch_error` if none does.
fn first_failure(
    model: &Model,
    chunk: &BatchMotion<'_>,
    ground: &Ground,
    sequence: bool,
    mut previous: Option<RmpState>,
    start: usize,
    batch_error: RmpError,
) -> (usize, RmpError) {
    let mut ws = Workspace::new(model);
    for k in 0..chunk.bases.len() {
        let Some((state, acceleration)) = chunk.get(model, k) else {
            break; // the rows were checked before the batch call
        };
        let prev = if sequence { previous.as_ref() } else { None };
        match algorithm::rmp_sample(model, &mut ws, &state, &acceleration, ground, prev) {
            Ok(sample) => previous = Some(sample.state),
            Err(e) => return (start + k, e),
        }
    }
    (start, batch_error)
}

/// The packed rows as a dict of arrays shaped `(n, *shape)` per [`FIELDS`].
pub fn to_dict<'py>(py: Python<'py>, packed: &[f64], n: usize) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    let mut at = 0;
    for (name, shape) in FIELDS {
        let width: usize = shape.iter().product();
        let column: Vec<f64> = packed
            .chunks_exact(WIDTH)
            .flat_map(|row| row[at..at + width].iter().copied())
            .collect();
        at += width;
        let mut dims = vec![n];
        dims.extend_from_slice(shape);
        if name == "flight" {
            let flags: Vec<bool> = column.iter().map(|&x| x != 0.0).collect();
            dict.set_item(name, PyArray1::from_vec(py, flags))?;
        } else {
            dict.set_item(name, PyArray1::from_vec(py, column).reshape(dims)?)?;
        }
    }
    Ok(dict)
}
