//! numpy arrays in a simulation's precision, and checked inputs.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use swarm_core::{N_MOTORS, Precision};

use crate::bad;

/// A float64 or float32 array of `shape` (its size the length of `values`), as `precision`
/// says.
pub(crate) fn floats<'py>(
    py: Python<'py>,
    precision: Precision,
    values: impl Iterator<Item = f64>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    Ok(match precision {
        Precision::F64 => PyArray1::from_iter(py, values).reshape(shape)?.into_any(),
        Precision::F32 => PyArray1::from_iter(py, values.map(|v| v as f32))
            .reshape(shape)?
            .into_any(),
    })
}

/// The rows of an (n, 2) array of drives, checked for shape.
pub(crate) fn drive_rows(
    array: &PyReadonlyArray2<'_, f64>,
    n: usize,
) -> PyResult<Vec<[f64; N_MOTORS]>> {
    let shape = array.shape();
    if shape != [n, N_MOTORS] {
        return Err(bad(format!(
            "drives must have shape ({n}, {N_MOTORS}), one (left, right) row per agent; got {shape:?}"
        )));
    }
    let view = array.as_array();
    Ok(view.rows().into_iter().map(|r| [r[0], r[1]]).collect())
}
