//! The Python binding, `sizer._core`: numpy in, numpy out, the GIL released
//! around every kernel. Shapes are checked here only as far as needed to
//! read buffers; the Python modules over this one give the user-facing
//! messages. Users import `sizer.io` and `sizer.geometry`, never this.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::bvh::{self, ClosestPoints, MeshBvh};
use crate::error::Error;
use crate::gather::{self, GatherShape};
use crate::graph;
use crate::io::{self, MeshData, PlyFormat};
use crate::measures;
use crate::mesh;

fn to_py(error: Error) -> PyErr {
    match error {
        Error::Invalid(_) | Error::Parse { .. } => PyValueError::new_err(error.to_string()),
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

fn batched_rows_to_py<'py, T: numpy::Element>(
    py: Python<'py>,
    flat: Vec<T>,
    batch: usize,
    columns: usize,
) -> Bound<'py, PyArray3<T>> {
    let rows = flat.len() / columns / batch.max(1);
    Array3::from_shape_vec((batch, rows, columns), flat)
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

type MeshTuple<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray2<i32>>,
    Option<Bound<'py, PyArray2<f32>>>,
    Option<Bound<'py, PyArray2<f32>>>,
    Option<Bound<'py, PyArray2<i32>>>,
);

/// `(vertices, faces, normals, uvs, uv_faces)` of an OBJ or PLY file.
#[pyfunction]
fn load_mesh(py: Python<'_>, path: PathBuf) -> PyResult<MeshTuple<'_>> {
    let mesh = run(py, || io::load_mesh(&path))?;
    Ok((
        rows_to_py(py, mesh.vertices),
        faces_to_py(py, mesh.faces),
        mesh.normals.map(|n| rows_to_py(py, n)),
        mesh.uvs.map(|t| rows_to_py(py, t)),
        mesh.uv_faces.map(|f| faces_to_py(py, f)),
    ))
}

#[pyfunction]
#[pyo3(signature = (path, vertices, faces, normals=None, uvs=None, uv_faces=None, binary=true))]
#[allow(clippy::too_many_arguments)]
fn save_mesh(
    py: Python<'_>,
    path: PathBuf,
    vertices: PyReadonlyArray2<'_, f32>,
    faces: PyReadonlyArray2<'_, i32>,
    normals: Option<PyReadonlyArray2<'_, f32>>,
    uvs: Option<PyReadonlyArray2<'_, f32>>,
    uv_faces: Option<PyReadonlyArray2<'_, i32>>,
    binary: bool,
) -> PyResult<()> {
    require_columns(vertices.shape(), 3, "vertices")?;
    require_columns(faces.shape(), 3, "faces")?;
    let vertex_rows = mesh::points(slice(&vertices, "vertices")?, "vertices").map_err(to_py)?;
    let face_rows = mesh::triangles(slice(&faces, "faces")?, vertex_rows.len()).map_err(to_py)?;
    let normal_rows = match &normals {
        Some(n) => {
            require_columns(n.shape(), 3, "normals")?;
            Some(
                mesh::points(slice(n, "normals")?, "normals")
                    .map_err(to_py)?
                    .to_vec(),
            )
        }
        None => None,
    };
    let (uv_rows, uv_face_rows) = match (&uvs, &uv_faces) {
        (Some(t), Some(f)) => {
            require_columns(t.shape(), 2, "uvs")?;
            require_columns(f.shape(), 3, "uv_faces")?;
            let t_flat = slice(t, "uvs")?;
            if let Some(bad) = t_flat.iter().position(|x| !x.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "uvs: row {} is not finite",
                    bad / 2
                )));
            }
            let rows: Vec<[f32; 2]> = mesh::as_rows(t_flat).to_vec();
            let f_rows = mesh::triangles(slice(f, "uv_faces")?, rows.len()).map_err(to_py)?;
            (Some(rows), Some(f_rows.to_vec()))
        }
        (None, None) => (None, None),
        _ => {
            return Err(PyValueError::new_err(
                "uvs and uv_faces must be given together",
            ));
        }
    };
    let data = MeshData {
        vertices: vertex_rows.to_vec(),
        faces: face_rows.to_vec(),
        normals: normal_rows,
        uvs: uv_rows,
        uv_faces: uv_face_rows,
    };
    let format = if binary {
        PlyFormat::BinaryLittleEndian
    } else {
        PlyFormat::Ascii
    };
    run(py, || io::save_mesh(&path, &data, format))
}

type ClosestTuple<'py, A> = (
    Bound<'py, A>,
    Bound<'py, <A as WithRank>::Lower>,
    Bound<'py, <A as WithRank>::LowerInt>,
    Bound<'py, A>,
);

/// Ties a float array type to the arrays of one rank less that go with it.
trait WithRank {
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
struct PyMeshBvh {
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

type MeshArrays<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<i32>>);
type Neighbours<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<f64>>);

type MeshRows<'a> = (&'a [[f32; 3]], &'a [[u32; 3]]);
type QueryRows<'a> = (&'a [[f32; 3]], &'a [[u32; 3]], &'a [[f32; 3]]);

/// The flat buffers of a batched query: `(B, V, 3)` vertices, `(F, 3)`
/// faces shared by the batch, `(B, P, 3)` points.
struct BatchedQuery<'a> {
    vertices: &'a [f32],
    faces: &'a [i32],
    points: &'a [f32],
    batch: usize,
    vertex_count: usize,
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
fn closest_points_batched<'py>(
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
    let count = result.distances.len() / batch.max(1);
    Ok((
        batched_rows_to_py(py, result.points.into_flattened(), batch, 3),
        Array2::from_shape_vec((batch, count), result.distances)
            .expect("one distance per query")
            .into_pyarray(py),
        Array2::from_shape_vec(
            (batch, count),
            result.face_ids.into_iter().map(i64::from).collect(),
        )
        .expect("one face per query")
        .into_pyarray(py),
        batched_rows_to_py(py, result.barycentric.into_flattened(), batch, 3),
    ))
}

#[pyfunction]
fn signed_distances_batched<'py>(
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
    let count = result.len() / batch.max(1);
    Ok(Array2::from_shape_vec((batch, count), result)
        .expect("one distance per query")
        .into_pyarray(py))
}

/// A `(B, V, 3)` batch of vertices (a single mesh is passed as B = 1) and
/// the faces they share.
struct MeshBatch<'a> {
    vertices: &'a [f32],
    faces: &'a [i32],
    batch: usize,
    vertex_count: usize,
}

impl<'a> MeshBatch<'a> {
    fn new(
        vertices: &'a PyReadonlyArray3<'_, f32>,
        faces: &'a PyReadonlyArray2<'_, i32>,
    ) -> PyResult<Self> {
        require_columns(vertices.shape(), 3, "vertices")?;
        require_columns(faces.shape(), 3, "faces")?;
        let shape = vertices.shape();
        Ok(MeshBatch {
            vertices: slice(vertices, "vertices")?,
            faces: slice(faces, "faces")?,
            batch: shape[0],
            vertex_count: shape[1],
        })
    }

    /// Checked vertex rows and faces (run without the GIL).
    fn rows(&self) -> crate::Result<MeshRows<'a>> {
        Ok((
            mesh::points(self.vertices, "vertices")?,
            mesh::triangles(self.faces, self.vertex_count)?,
        ))
    }
}

/// Surface area of each mesh in a `(B, V, 3)` batch, as `(B,)` float64.
#[pyfunction]
fn surface_area<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray3<'_, f32>,
    faces: PyReadonlyArray2<'_, i32>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let meshes = MeshBatch::new(&vertices, &faces)?;
    let batch = meshes.batch;
    let areas = run(py, || {
        let (v, faces) = meshes.rows()?;
        if batch == 1 {
            Ok(vec![measures::surface_area(v, faces)])
        } else {
            measures::surface_area_batched(v, faces, batch)
        }
    })?;
    Ok(Array1::from_vec(areas).into_pyarray(py))
}

/// Unit face normals `(B, F, 3)` of a `(B, V, 3)` batch.
#[pyfunction]
fn face_normals<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray3<'_, f32>,
    faces: PyReadonlyArray2<'_, i32>,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let meshes = MeshBatch::new(&vertices, &faces)?;
    let batch = meshes.batch;
    let normals = run(py, || {
        let (v, faces) = meshes.rows()?;
        if batch == 1 {
            let mut out = vec![[0.0; 3]; faces.len()];
            measures::face_normals(v, faces, &mut out);
            Ok(out)
        } else {
            measures::face_normals_batched(v, faces, batch)
        }
    })?;
    Ok(batched_rows_to_py(py, normals.into_flattened(), batch, 3))
}

/// Area-weighted unit vertex normals `(B, V, 3)` of a `(B, V, 3)` batch.
#[pyfunction]
fn vertex_normals<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray3<'_, f32>,
    faces: PyReadonlyArray2<'_, i32>,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let meshes = MeshBatch::new(&vertices, &faces)?;
    let batch = meshes.batch;
    let normals = run(py, || {
        let (v, faces) = meshes.rows()?;
        measures::vertex_normals_batched(v, faces, batch)
    })?;
    Ok(batched_rows_to_py(py, normals.into_flattened(), batch, 3))
}

/// Mean Euclidean distance between corresponding vertices, per mesh `(B,)`.
#[pyfunction]
fn vertex_error<'py>(
    py: Python<'py>,
    predicted: PyReadonlyArray3<'_, f32>,
    target: PyReadonlyArray3<'_, f32>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    require_columns(predicted.shape(), 3, "predicted")?;
    require_columns(target.shape(), 3, "target")?;
    if predicted.shape() != target.shape() {
        return Err(PyValueError::new_err(format!(
            "predicted {:?} and target {:?} differ in shape",
            predicted.shape(),
            target.shape()
        )));
    }
    let batch = predicted.shape()[0];
    let (a, b) = (slice(&predicted, "predicted")?, slice(&target, "target")?);
    let errors = run(py, || {
        measures::vertex_error_batched(
            mesh::points(a, "predicted")?,
            mesh::points(b, "target")?,
            batch,
        )
    })?;
    Ok(Array1::from_vec(errors).into_pyarray(py))
}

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
    Ok(batched_rows_to_py(py, out.into_flattened(), shape.batch, 3))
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
        batched_rows_to_py(py, grad_sources.into_flattened(), shape.batch, 3),
    ))
}

fn is_float64(array: &Bound<'_, PyAny>) -> bool {
    array.extract::<PyReadonlyArray3<'_, f64>>().is_ok()
}

/// `out[b, i] = sum_k weights[b, i, k] * sources[b, indices[i, k]]`, in the
/// float type of `weights` and `sources` (both float32 or both float64).
#[pyfunction]
fn gather_sum<'py>(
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
fn gather_sum_backward<'py>(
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

/// Unique undirected edges `(E, 2)`, `i < j`, sorted.
#[pyfunction]
fn mesh_edges<'py>(
    py: Python<'py>,
    faces: PyReadonlyArray2<'_, i32>,
    num_vertices: usize,
) -> PyResult<Bound<'py, PyArray2<i64>>> {
    require_columns(faces.shape(), 3, "faces")?;
    let f = slice(&faces, "faces")?;
    let edges = run(py, || {
        Ok(graph::mesh_edges(mesh::triangles(f, num_vertices)?))
    })?;
    let count = edges.len();
    let flat: Vec<i64> = edges.into_flattened().into_iter().map(i64::from).collect();
    Ok(Array2::from_shape_vec((count, 2), flat)
        .expect("edges have 2 columns")
        .into_pyarray(py))
}

fn adjacency(vertices: &[f32], faces: &[i32]) -> crate::Result<graph::Adjacency> {
    let vertices = mesh::points(vertices, "vertices")?;
    Ok(graph::Adjacency::new(
        vertices,
        mesh::triangles(faces, vertices.len())?,
    ))
}

/// Edge-path distance from every vertex to the nearest source `(V,)`.
#[pyfunction]
fn geodesic_distances<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'_, f32>,
    faces: PyReadonlyArray2<'_, i32>,
    sources: PyReadonlyArray1<'_, i64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    require_columns(vertices.shape(), 3, "vertices")?;
    require_columns(faces.shape(), 3, "faces")?;
    let (v, f, s) = (
        slice(&vertices, "vertices")?,
        slice(&faces, "faces")?,
        slice(&sources, "sources")?,
    );
    let distances = run(py, || graph::geodesic_distances(&adjacency(v, f)?, s))?;
    Ok(Array1::from_vec(distances).into_pyarray(py))
}

/// The `k` geodesically nearest vertices of each anchor and their distances,
/// `(m, k)` each, nearest first.
#[pyfunction]
fn geodesic_knn<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray2<'_, f32>,
    faces: PyReadonlyArray2<'_, i32>,
    anchors: PyReadonlyArray1<'_, i64>,
    k: usize,
) -> PyResult<Neighbours<'py>> {
    require_columns(vertices.shape(), 3, "vertices")?;
    require_columns(faces.shape(), 3, "faces")?;
    let (v, f, a) = (
        slice(&vertices, "vertices")?,
        slice(&faces, "faces")?,
        slice(&anchors, "anchors")?,
    );
    let (indices, distances) = run(py, || graph::geodesic_knn(&adjacency(v, f)?, a, k))?;
    let rows = a.len();
    Ok((
        Array2::from_shape_vec((rows, k), indices)
            .expect("k per anchor")
            .into_pyarray(py),
        Array2::from_shape_vec((rows, k), distances)
            .expect("k per anchor")
            .into_pyarray(py),
    ))
}

/// A closed UV sphere: `(vertices (V, 3), faces (F, 3))`.
#[pyfunction]
fn uv_sphere(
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
    let (vertices, faces) = crate::shapes::uv_sphere(rings, segments, radius);
    Ok((rows_to_py(py, vertices), faces_to_py(py, faces)))
}

/// The benchmark body surrogate: `(vertices (V, 3), faces (F, 3))`.
#[pyfunction]
fn body_like(py: Python<'_>, rings: usize, segments: usize, seed: u64) -> PyResult<MeshArrays<'_>> {
    if rings < 1 || segments < 3 {
        return Err(PyValueError::new_err(format!(
            "body_like needs rings >= 1 and segments >= 3, got {rings}, {segments}"
        )));
    }
    let (vertices, faces) = crate::shapes::body_like(rings, segments, seed);
    Ok((rows_to_py(py, vertices), faces_to_py(py, faces)))
}

/// Number of threads the kernels run on.
#[pyfunction]
fn num_threads() -> usize {
    rayon::current_num_threads()
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyMeshBvh>()?;
    m.add_function(wrap_pyfunction!(load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(save_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(closest_points_batched, m)?)?;
    m.add_function(wrap_pyfunction!(signed_distances_batched, m)?)?;
    m.add_function(wrap_pyfunction!(surface_area, m)?)?;
    m.add_function(wrap_pyfunction!(face_normals, m)?)?;
    m.add_function(wrap_pyfunction!(vertex_normals, m)?)?;
    m.add_function(wrap_pyfunction!(vertex_error, m)?)?;
    m.add_function(wrap_pyfunction!(gather_sum, m)?)?;
    m.add_function(wrap_pyfunction!(gather_sum_backward, m)?)?;
    m.add_function(wrap_pyfunction!(mesh_edges, m)?)?;
    m.add_function(wrap_pyfunction!(geodesic_distances, m)?)?;
    m.add_function(wrap_pyfunction!(geodesic_knn, m)?)?;
    m.add_function(wrap_pyfunction!(uv_sphere, m)?)?;
    m.add_function(wrap_pyfunction!(body_like, m)?)?;
    m.add_function(wrap_pyfunction!(num_threads, m)?)?;
    Ok(())
}
