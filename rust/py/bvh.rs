//! Closest points and signed distances.

use ndarray::{Array1, Array2};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::{QueryRows, batched_rows_to_py, require_columns, rows_to_py, run, slice};
use crate::bvh::{self, ClosestPoints, MeshBvh};
use crate::mesh;

pub(super) type ClosestTuple<'py, A> = (
    Bound<'py, A>,
    Bound<'py, <A as WithRank>::Lower>,
    Bound<'py, <A as WithRank>::LowerInt>,
    Bound<'py, A>,
);

/// Ties a float array type to the arrays of one rank less that go with it.
pub(super) trait WithRank {
    type Lower;
    type LowerInt;
}
impl WithRank for PyArray2<f32> {
    type Lower = PyArray1<f32>;
    type LowerInt = PyArray1<i64>;
}
impl WithRank for PyArray3<f32> {
    type Lower = PyArray2<f32>;
    type LowerInt = PyArray2<i64>;
}

fn closest_to_py(py: Python<'_>, result: ClosestPoints) -> ClosestTuple<'_, PyArray2<f32>> {
    (
        rows_to_py(py, result.points),
        Array1::from_vec(result.distances).into_pyarray(py),
        Array1::from_iter(result.face_ids.into_iter().map(i64::from)).into_pyarray(py),
        rows_to_py(py, result.barycentric),
    )
}

/// A BVH over one triangle mesh, for closest-point and signed-distance
/// queries. Immutable; safe to share between threads.
#[pyclass(frozen, name = "MeshBVH", module = "sizer._core")]
pub(super) struct PyMeshBvh {
    inner: MeshBvh,
}

#[pymethods]
impl PyMeshBvh {
    #[new]
    fn new(
        py: Python<'_>,
        vertices: PyReadonlyArray2<'_, f32>,
        faces: PyReadonlyArray2<'_, i32>,
    ) -> PyResult<Self> {
        require_columns(vertices.shape(), 3, "vertices")?;
        require_columns(faces.shape(), 3, "faces")?;
        let vertices = slice(&vertices, "vertices")?;
        let faces = slice(&faces, "faces")?;
        let inner = run(py, || {
            let vertices = mesh::points(vertices, "vertices")?;
            MeshBvh::new(vertices, mesh::triangles(faces, vertices.len())?)
        })?;
        Ok(PyMeshBvh { inner })
    }

    #[getter]
    fn num_vertices(&self) -> usize {
        self.inner.vertex_count()
    }

    #[getter]
    fn num_faces(&self) -> usize {
        self.inner.face_count()
    }

    /// `(points, distances, face_ids, barycentric)` for query points `(P, 3)`.
    fn closest_points<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'_, f32>,
    ) -> PyResult<ClosestTuple<'py, PyArray2<f32>>> {
        require_columns(points.shape(), 3, "points")?;
        let points = slice(&points, "points")?;
        let result = run(py, || {
            Ok(self.inner.closest_points(mesh::points(points, "points")?))
        })?;
        Ok(closest_to_py(py, result))
    }

    /// Signed distance of each query point, negative inside.
    fn signed_distances<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'_, f32>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        require_columns(points.shape(), 3, "points")?;
        let points = slice(&points, "points")?;
        let result = run(py, || {
            Ok(self.inner.signed_distances(mesh::points(points, "points")?))
        })?;
        Ok(Array1::from_vec(result).into_pyarray(py))
    }
}

/// The flat buffers of a batched query: `(B, V, 3)` vertices, `(F, 3)`
/// faces shared by the batch, `(B, P, 3)` points.
struct BatchedQuery<'a> {
    vertices: &'a [f32],
    faces: &'a [i32],
    points: &'a [f32],
    batch: usize,
    vertex_count: usize,
    /// Query points per set (kept for the output shape of an empty batch).
    count: usize,
}

impl<'a> BatchedQuery<'a> {
    fn new(
        vertices: &'a PyReadonlyArray3<'_, f32>,
        faces: &'a PyReadonlyArray2<'_, i32>,
        points: &'a PyReadonlyArray3<'_, f32>,
    ) -> PyResult<Self> {
        let (vs, ps) = (vertices.shape(), points.shape());
        require_columns(vs, 3, "vertices")?;
        require_columns(faces.shape(), 3, "faces")?;
        require_columns(ps, 3, "points")?;
        if vs[0] != ps[0] {
            return Err(PyValueError::new_err(format!(
                "vertices hold {} meshes but points hold {} query sets",
                vs[0], ps[0]
            )));
        }
        Ok(BatchedQuery {
            vertices: slice(vertices, "vertices")?,
            faces: slice(faces, "faces")?,
            points: slice(points, "points")?,
            batch: vs[0],
            vertex_count: vs[1],
            count: ps[1],
        })
    }

    /// Rows of vertices, faces and points, each checked (run without the GIL).
    fn rows(&self) -> crate::Result<QueryRows<'a>> {
        Ok((
            mesh::points(self.vertices, "vertices")?,
            mesh::triangles(self.faces, self.vertex_count)?,
            mesh::points(self.points, "points")?,
        ))
    }
}

#[pyfunction]
pub(super) fn closest_points_batched<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray3<'_, f32>,
    faces: PyReadonlyArray2<'_, i32>,
    points: PyReadonlyArray3<'_, f32>,
) -> PyResult<ClosestTuple<'py, PyArray3<f32>>> {
    let query = BatchedQuery::new(&vertices, &faces, &points)?;
    let batch = query.batch;
    let result = run(py, || {
        let (v, f, p) = query.rows()?;
        bvh::closest_points_batched(v, f, p, batch)
    })?;
    let count = query.count;
    Ok((
        batched_rows_to_py(py, result.points.into_flattened(), batch, count),
        Array2::from_shape_vec((batch, count), result.distances)
            .expect("one distance per query")
            .into_pyarray(py),
        Array2::from_shape_vec(
            (batch, count),
            result.face_ids.into_iter().map(i64::from).collect(),
        )
        .expect("one face per query")
        .into_pyarray(py),
        batched_rows_to_py(py, result.barycentric.into_flattened(), batch, count),
    ))
}

#[pyfunction]
pub(super) fn signed_distances_batched<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray3<'_, f32>,
    faces: PyReadonlyArray2<'_, i32>,
    points: PyReadonlyArray3<'_, f32>,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let query = BatchedQuery::new(&vertices, &faces, &points)?;
    let batch = query.batch;
    let result = run(py, || {
        let (v, f, p) = query.rows()?;
        bvh::signed_distances_batched(v, f, p, batch)
    })?;
    Ok(Array2::from_shape_vec((batch, query.count), result)
        .expect("one distance per query")
        .into_pyarray(py))
}
