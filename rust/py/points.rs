//! Nearest neighbours among points and connected components.

use ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::{require_columns, run, slice};
use crate::mesh;
use crate::points::{self, PointTree};

/// A k-d tree over a point set, for nearest-neighbour queries. Immutable;
/// safe to share between threads.
#[pyclass(frozen, name = "PointTree", module = "sizer._core")]
pub(super) struct PyPointTree {
    inner: PointTree,
}

type NeighbourArrays<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<f32>>);

#[pymethods]
impl PyPointTree {
    #[new]
    fn new(py: Python<'_>, points: PyReadonlyArray2<'_, f32>) -> PyResult<Self> {
        require_columns(points.shape(), 3, "points")?;
        let points = slice(&points, "points")?;
        let inner = run(py, || PointTree::new(mesh::points(points, "points")?))?;
        Ok(PyPointTree { inner })
    }

    #[getter]
    fn num_points(&self) -> usize {
        self.inner.len()
    }

    /// `(indices (P, k), distances (P, k))` of the `k` nearest points of
    /// each query, nearest first (`k` capped at the number of points).
    fn nearest<'py>(
        &self,
        py: Python<'py>,
        queries: PyReadonlyArray2<'_, f32>,
        k: usize,
    ) -> PyResult<NeighbourArrays<'py>> {
        require_columns(queries.shape(), 3, "queries")?;
        let queries = slice(&queries, "queries")?;
        let found = run(py, || {
            self.inner.nearest(mesh::points(queries, "queries")?, k)
        })?;
        let rows = queries.len() / 3;
        let columns = k.min(self.inner.len());
        let indices: Vec<i64> = found.indices.into_iter().map(i64::from).collect();
        Ok((
            Array2::from_shape_vec((rows, columns), indices)
                .expect("k indices per query")
                .into_pyarray(py),
            Array2::from_shape_vec((rows, columns), found.distances)
                .expect("k distances per query")
                .into_pyarray(py),
        ))
    }
}

/// Component label (V,) of every vertex of a mesh.
#[pyfunction]
pub(super) fn mesh_components<'py>(
    py: Python<'py>,
    faces: PyReadonlyArray2<'_, i32>,
    vertex_count: usize,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    require_columns(faces.shape(), 3, "faces")?;
    let faces = slice(&faces, "faces")?;
    let labels = run(py, || {
        Ok(points::mesh_components(
            mesh::triangles(faces, vertex_count)?,
            vertex_count,
        ))
    })?;
    Ok(Array1::from_iter(labels.into_iter().map(i64::from)).into_pyarray(py))
}

/// Component label (P,) of every point of a cloud, cells of side `cell`.
#[pyfunction]
pub(super) fn cloud_components<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'_, f32>,
    cell: f32,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    require_columns(points.shape(), 3, "points")?;
    let points = slice(&points, "points")?;
    let labels = run(py, || {
        points::cloud_components(mesh::points(points, "points")?, cell)
    })?;
    Ok(Array1::from_iter(labels.into_iter().map(i64::from)).into_pyarray(py))
}
