//! Procedural meshes and thread count.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::{MeshArrays, faces_to_py, rows_to_py, to_py};

/// A closed UV sphere: `(vertices (V, 3), faces (F, 3))`.
#[pyfunction]
pub(super) fn uv_sphere(
    py: Python<'_>,
    rings: usize,
    segments: usize,
    radius: f32,
) -> PyResult<MeshArrays<'_>> {
    if rings < 1 || segments < 3 || !(radius.is_finite() && radius > 0.0) {
        return Err(PyValueError::new_err(format!(
            "uv_sphere needs rings >= 1, segments >= 3 and a positive radius, \
             got {rings}, {segments}, {radius}"
        )));
    }
    let (vertices, faces) = crate::shapes::uv_sphere(rings, segments, radius).map_err(to_py)?;
    Ok((rows_to_py(py, vertices), faces_to_py(py, faces)))
}

/// The benchmark body surrogate: `(vertices (V, 3), faces (F, 3))`.
#[pyfunction]
pub(super) fn body_like(
    py: Python<'_>,
    rings: usize,
    segments: usize,
    seed: u64,
) -> PyResult<MeshArrays<'_>> {
    if rings < 1 || segments < 3 {
        return Err(PyValueError::new_err(format!(
            "body_like needs rings >= 1 and segments >= 3, got {rings}, {segments}"
        )));
    }
    let (vertices, faces) = crate::shapes::body_like(rings, segments, seed).map_err(to_py)?;
    Ok((rows_to_py(py, vertices), faces_to_py(py, faces)))
}

/// Number of threads the kernels run on.
#[pyfunction]
pub(super) fn num_threads() -> usize {
    rayon::current_num_threads()
}
