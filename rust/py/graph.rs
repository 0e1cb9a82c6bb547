//! Mesh edges and geodesics.

use ndarray::{Array1, Array2};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use super::{Neighbours, require_columns, run, slice};
use crate::graph;
use crate::mesh;

/// Unique undirected edges `(E, 2)`, `i < j`, sorted.
#[pyfunction]
pub(super) fn mesh_edges<'py>(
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
pub(super) fn geodesic_distances<'py>(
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
pub(super) fn geodesic_knn<'py>(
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
