//! Areas, normals, vertex error.

use ndarray::Array1;
use numpy::{
    IntoPyArray, PyArray1, PyArray3, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::{MeshRows, batched_rows_to_py, require_columns, run, slice};
use crate::measures;
use crate::mesh;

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
pub(super) fn surface_area<'py>(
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
pub(super) fn face_normals<'py>(
    py: Python<'py>,
    vertices: PyReadonlyArray3<'_, f32>,
    faces: PyReadonlyArray2<'_, i32>,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let meshes = MeshBatch::new(&vertices, &faces)?;
    let (batch, face_count) = (meshes.batch, meshes.faces.len() / 3);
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
    Ok(batched_rows_to_py(
        py,
        normals.into_flattened(),
        batch,
        face_count,
    ))
}

/// Area-weighted unit vertex normals `(B, V, 3)` of a `(B, V, 3)` batch.
#[pyfunction]
pub(super) fn vertex_normals<'py>(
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
    Ok(batched_rows_to_py(
        py,
        normals.into_flattened(),
        batch,
        meshes.vertex_count,
    ))
}

/// Mean Euclidean distance between corresponding vertices, per mesh `(B,)`.
#[pyfunction]
pub(super) fn vertex_error<'py>(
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
