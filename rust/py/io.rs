//! Mesh files.

use std::path::PathBuf;

use numpy::{PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::{faces_to_py, require_columns, rows_to_py, run, slice, to_py};
use crate::io::{self, MeshData, PlyFormat};
use crate::mesh;

type MeshTuple<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray2<i32>>,
    Option<Bound<'py, PyArray2<f32>>>,
    Option<Bound<'py, PyArray2<f32>>>,
    Option<Bound<'py, PyArray2<i32>>>,
);

/// `(vertices, faces, normals, uvs, uv_faces)` of an OBJ or PLY file.
#[pyfunction]
pub(super) fn load_mesh(py: Python<'_>, path: PathBuf) -> PyResult<MeshTuple<'_>> {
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
pub(super) fn save_mesh(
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
    let vertex_rows =
        mesh::finite_points(slice(&vertices, "vertices")?, "vertices").map_err(to_py)?;
    let face_rows = mesh::triangles(slice(&faces, "faces")?, vertex_rows.len()).map_err(to_py)?;
    let normal_rows = match &normals {
        Some(n) => {
            require_columns(n.shape(), 3, "normals")?;
            Some(
                mesh::finite_points(slice(n, "normals")?, "normals")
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
