//! The Python binding, `sizer._core`: numpy in, numpy out, the GIL released
//! around every kernel. Shapes are checked here only as far as needed to
//! read buffers; the Python modules over this one give the user-facing
//! messages. Users import `sizer.io` and `sizer.geometry`, never this.

mod bvh;
mod gather;
mod graph;
mod io;
mod measures;
mod points;
mod predict;
mod shapes;

use std::panic::{AssertUnwindSafe, catch_unwind};

use ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::exceptions::{
    PyFileNotFoundError, PyMemoryError, PyOSError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;

use crate::error::Error;

fn to_py(error: Error) -> PyErr {
    match error {
        Error::Invalid(_) | Error::Parse { .. } => PyValueError::new_err(error.to_string()),
        Error::TooLarge(_) => PyMemoryError::new_err(error.to_string()),
        Error::NotFound(path) => PyFileNotFoundError::new_err(format!("no such file: {path}")),
        Error::Io { .. } => PyOSError::new_err(error.to_string()),
    }
}

/// Run a kernel without the GIL; a panic (a bug: every precondition is
/// checked) becomes a `RuntimeError` instead of unwinding into Python.
fn run<T: Send>(py: Python<'_>, kernel: impl FnOnce() -> crate::Result<T> + Send) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(kernel)))
        .map_err(|panic| {
            let message = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            PyRuntimeError::new_err(format!("internal error in sizer._core: {message}"))
        })?
        .map_err(to_py)
}

fn slice<'a, T: numpy::Element, D: ndarray::Dimension>(
    array: &'a numpy::PyReadonlyArray<'_, T, D>,
    what: &str,
) -> PyResult<&'a [T]> {
    array
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{what}: expected a C-contiguous array")))
}

fn require_columns(shape: &[usize], columns: usize, what: &str) -> PyResult<()> {
    if shape.last() != Some(&columns) {
        return Err(PyValueError::new_err(format!(
            "{what}: expected shape (..., {columns}), got {shape:?}"
        )));
    }
    Ok(())
}

fn rows_to_py<'py, const N: usize>(
    py: Python<'py>,
    rows: Vec<[f32; N]>,
) -> Bound<'py, PyArray2<f32>> {
    let count = rows.len();
    Array2::from_shape_vec((count, N), rows.into_flattened())
        .expect("rows have N columns")
        .into_pyarray(py)
}

/// `(batch, rows, 3)` from a flat buffer. `rows` is given, not derived from
/// the length: an empty batch still has its shape.
fn batched_rows_to_py<'py, T: numpy::Element>(
    py: Python<'py>,
    flat: Vec<T>,
    batch: usize,
    rows: usize,
) -> Bound<'py, PyArray3<T>> {
    Array3::from_shape_vec((batch, rows, 3), flat)
        .expect("batched rows divide evenly")
        .into_pyarray(py)
}

fn faces_to_py<'py>(py: Python<'py>, faces: Vec<[u32; 3]>) -> Bound<'py, PyArray2<i32>> {
    let count = faces.len();
    let flat: Vec<i32> = faces
        .into_flattened()
        .into_iter()
        .map(|i| i as i32)
        .collect();
    Array2::from_shape_vec((count, 3), flat)
        .expect("faces have 3 columns")
        .into_pyarray(py)
}

type MeshArrays<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<i32>>);
type Neighbours<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<f64>>);

type MeshRows<'a> = (&'a [[f32; 3]], &'a [[u32; 3]]);
type QueryRows<'a> = (&'a [[f32; 3]], &'a [[u32; 3]], &'a [[f32; 3]]);

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<bvh::PyMeshBvh>()?;
    m.add_class::<points::PyPointTree>()?;
    m.add_function(wrap_pyfunction!(points::mesh_components, m)?)?;
    m.add_function(wrap_pyfunction!(points::cloud_components, m)?)?;
    m.add_function(wrap_pyfunction!(io::load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(io::save_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(bvh::closest_points_batched, m)?)?;
    m.add_function(wrap_pyfunction!(bvh::signed_distances_batched, m)?)?;
    m.add_function(wrap_pyfunction!(measures::surface_area, m)?)?;
    m.add_function(wrap_pyfunction!(measures::face_normals, m)?)?;
    m.add_function(wrap_pyfunction!(measures::vertex_normals, m)?)?;
    m.add_function(wrap_pyfunction!(measures::vertex_error, m)?)?;
    m.add_function(wrap_pyfunction!(gather::gather_sum, m)?)?;
    m.add_function(wrap_pyfunction!(gather::gather_sum_backward, m)?)?;
    m.add_function(wrap_pyfunction!(graph::mesh_edges, m)?)?;
    m.add_function(wrap_pyfunction!(graph::geodesic_distances, m)?)?;
    m.add_function(wrap_pyfunction!(graph::geodesic_knn, m)?)?;
    m.add_function(wrap_pyfunction!(predict::parallelogram_undo, m)?)?;
    m.add_function(wrap_pyfunction!(shapes::uv_sphere, m)?)?;
    m.add_function(wrap_pyfunction!(shapes::body_like, m)?)?;
    m.add_function(wrap_pyfunction!(shapes::num_threads, m)?)?;
    Ok(())
}
