//! Gather-sum and its backward, in float32 or float64.

use ndarray::Array3;
use numpy::{IntoPyArray, PyArray3, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::{batched_rows_to_py, require_columns, run, slice};
use crate::gather::{self, GatherShape};
use crate::mesh;

fn gather_shape(w: &[usize], i: &[usize], s: &[usize]) -> PyResult<GatherShape> {
    require_columns(s, 3, "sources")?;
    if w.len() != 3 || i.len() != 2 || s.len() != 3 || w[0] != s[0] || w[1] != i[0] || w[2] != i[1]
    {
        return Err(PyValueError::new_err(format!(
            "weights {w:?}, indices {i:?} and sources {s:?} do not fit \
             (expected (B, m, K), (m, K), (B, n, 3))"
        )));
    }
    Ok(GatherShape {
        batch: w[0],
        rows: w[1],
        k: w[2],
        sources: s[1],
    })
}

fn gather_forward<'py, T: numpy::Element + gather::Real>(
    py: Python<'py>,
    weights: &Bound<'py, PyAny>,
    indices: &PyReadonlyArray2<'_, i32>,
    sources: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray3<T>>> {
    let weights: PyReadonlyArray3<'_, T> = weights.extract()?;
    let sources: PyReadonlyArray3<'_, T> = sources.extract()?;
    let shape = gather_shape(weights.shape(), indices.shape(), sources.shape())?;
    let (w, i, s) = (
        slice(&weights, "weights")?,
        slice(indices, "indices")?,
        slice(&sources, "sources")?,
    );
    let out = run(py, || {
        let mut out = vec![[T::default(); 3]; shape.batch * shape.rows];
        gather::gather_sum(shape, w, i, mesh::as_rows(s), &mut out)?;
        Ok(out)
    })?;
    Ok(batched_rows_to_py(
        py,
        out.into_flattened(),
        shape.batch,
        shape.rows,
    ))
}

type GatherGradients<'py, T> = (Bound<'py, PyArray3<T>>, Bound<'py, PyArray3<T>>);

fn gather_backward<'py, T: numpy::Element + gather::Real>(
    py: Python<'py>,
    weights: &Bound<'py, PyAny>,
    indices: &PyReadonlyArray2<'_, i32>,
    sources: &Bound<'py, PyAny>,
    grad_out: &Bound<'py, PyAny>,
) -> PyResult<GatherGradients<'py, T>> {
    let weights: PyReadonlyArray3<'_, T> = weights.extract()?;
    let sources: PyReadonlyArray3<'_, T> = sources.extract()?;
    let grad_out: PyReadonlyArray3<'_, T> = grad_out.extract()?;
    let shape = gather_shape(weights.shape(), indices.shape(), sources.shape())?;
    if grad_out.shape() != [shape.batch, shape.rows, 3] {
        return Err(PyValueError::new_err(format!(
            "grad_out: expected shape ({}, {}, 3), got {:?}",
            shape.batch,
            shape.rows,
            grad_out.shape()
        )));
    }
    let (w, i, s, g) = (
        slice(&weights, "weights")?,
        slice(indices, "indices")?,
        slice(&sources, "sources")?,
        slice(&grad_out, "grad_out")?,
    );
    let (grad_weights, grad_sources) = run(py, || {
        let mut grad_weights = vec![T::default(); w.len()];
        let mut grad_sources = vec![[T::default(); 3]; shape.batch * shape.sources];
        gather::gather_sum_backward(
            shape,
            w,
            i,
            mesh::as_rows(s),
            mesh::as_rows(g),
            &mut grad_weights,
            &mut grad_sources,
        )?;
        Ok((grad_weights, grad_sources))
    })?;
    Ok((
        Array3::from_shape_vec((shape.batch, shape.rows, shape.k), grad_weights)
            .expect("one gradient per weight")
            .into_pyarray(py),
        batched_rows_to_py(
            py,
            grad_sources.into_flattened(),
            shape.batch,
            shape.sources,
        ),
    ))
}

fn is_float64(array: &Bound<'_, PyAny>) -> bool {
    array.extract::<PyReadonlyArray3<'_, f64>>().is_ok()
}

/// `out[b, i] = sum_k weights[b, i, k] * sources[b, indices[i, k]]`, in the
/// float type of `weights` and `sources` (both float32 or both float64).
#[pyfunction]
pub(super) fn gather_sum<'py>(
    py: Python<'py>,
    weights: &Bound<'py, PyAny>,
    indices: PyReadonlyArray2<'_, i32>,
    sources: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    if is_float64(weights) {
        Ok(gather_forward::<f64>(py, weights, &indices, sources)?.into_any())
    } else {
        Ok(gather_forward::<f32>(py, weights, &indices, sources)?.into_any())
    }
}

/// `(grad_weights (B, m, K), grad_sources (B, n, 3))` of `gather_sum`.
#[pyfunction]
pub(super) fn gather_sum_backward<'py>(
    py: Python<'py>,
    weights: &Bound<'py, PyAny>,
    indices: PyReadonlyArray2<'_, i32>,
    sources: &Bound<'py, PyAny>,
    grad_out: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    if is_float64(weights) {
        let (a, b) = gather_backward::<f64>(py, weights, &indices, sources, grad_out)?;
        Ok((a.into_any(), b.into_any()))
    } else {
        let (a, b) = gather_backward::<f32>(py, weights, &indices, sources, grad_out)?;
        Ok((a.into_any(), b.into_any()))
    }
}
