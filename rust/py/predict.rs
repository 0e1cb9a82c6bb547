//! The mesh prediction of dataset packs.

use ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::{require_columns, run, slice};
use crate::predict;

/// The values `(n, 3)` int64 whose parallelogram residuals are `residuals`
/// under `rule` (both `(n, 3)` int64).
#[pyfunction]
pub(super) fn parallelogram_undo<'py>(
    py: Python<'py>,
    residuals: PyReadonlyArray2<'_, i64>,
    rule: PyReadonlyArray2<'_, i64>,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    require_columns(residuals.shape(), 3, "residuals")?;
    require_columns(rule.shape(), 3, "rule")?;
    let (r, p) = (slice(&residuals, "residuals")?, slice(&rule, "rule")?);
    let values = run(py, || {
        predict::parallelogram_undo(r.as_chunks::<3>().0, p.as_chunks::<3>().0)
    })?;
    let count = values.len();
    Ok(Array2::from_shape_vec((count, 3), values.into_flattened())
        .expect("rows have 3 columns")
        .into_pyarray(py))
}
