//! Per-mesh measures: surface area, face and vertex normals, per-vertex error.
//! Batched forms take `batch` meshes of equal vertex count stacked in one
//! buffer, sharing one face array, and run one mesh per rayon task.

use glam::{DVec3, Vec3A};
use rayon::prelude::*;

use crate::error::{Error, Result};

/// Faces per rayon task when a single large mesh is split.
const FACE_CHUNK: usize = 4096;

#[inline(always)]
fn corner(vertices: &[[f32; 3]], index: u32) -> Vec3A {
    Vec3A::from_array(vertices[index as usize])
}

/// Twice the area vector of a face: `(b - a) × (c - a)`.
#[inline(always)]
fn doubled_area_vector(vertices: &[[f32; 3]], face: &[u32; 3]) -> Vec3A {
    let a = corner(vertices, face[0]);
    (corner(vertices, face[1]) - a).cross(corner(vertices, face[2]) - a)
}

/// Total area of one mesh, accumulated in f64.
pub fn surface_area(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> f64 {
    let doubled: f64 = if faces.len() > FACE_CHUNK {
        faces
            .par_chunks(FACE_CHUNK)
            .map(|chunk| area_sum(vertices, chunk))
            .sum()
    } else {
        area_sum(vertices, faces)
    };
    0.5 * doubled
}

fn area_sum(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> f64 {
    faces
        .iter()
        .map(|f| doubled_area_vector(vertices, f).length() as f64)
        .sum()
}

pub fn surface_area_batched(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    batch: usize,
) -> Result<Vec<f64>> {
    let vertex_count = per_mesh(vertices.len(), batch)?;
    if vertex_count == 0 {
        return Ok(vec![0.0; batch]); // meshes without vertices have no faces
    }
    Ok(vertices
        .par_chunks(vertex_count)
        .map(|mesh| 0.5 * area_sum(mesh, faces))
        .collect())
}

/// Unit face normals (right-hand rule); zero for zero-area faces.
pub fn face_normals(vertices: &[[f32; 3]], faces: &[[u32; 3]], out: &mut [[f32; 3]]) {
    out.par_chunks_mut(FACE_CHUNK)
        .zip(faces.par_chunks(FACE_CHUNK))
        .for_each(|(normals, chunk)| {
            for (normal, face) in normals.iter_mut().zip(chunk) {
                *normal = doubled_area_vector(vertices, face)
                    .normalize_or_zero()
                    .to_array();
            }
        });
}

/// Area-weighted vertex normals (the normalised sum of the unnormalised
/// normals of the faces around each vertex); zero for vertices no face uses.
pub fn vertex_normals(vertices: &[[f32; 3]], faces: &[[u32; 3]], out: &mut [[f32; 3]]) {
    let mut sums = vec![Vec3A::ZERO; vertices.len()];
    for face in faces {
        let n = doubled_area_vector(vertices, face);
        for &i in face {
            sums[i as usize] += n;
        }
    }
    for (normal, sum) in out.iter_mut().zip(sums) {
        *normal = sum.normalize_or_zero().to_array();
    }
}

pub fn face_normals_batched(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    batch: usize,
) -> Result<Vec<[f32; 3]>> {
    let vertex_count = per_mesh(vertices.len(), batch)?;
    let mut out = vec![[0.0; 3]; batch * faces.len()];
    out.par_chunks_mut(faces.len().max(1))
        .zip(vertices.par_chunks(vertex_count.max(1)))
        .for_each(|(normals, mesh)| {
            for (normal, face) in normals.iter_mut().zip(faces) {
                *normal = doubled_area_vector(mesh, face)
                    .normalize_or_zero()
                    .to_array();
            }
        });
    Ok(out)
}

pub fn vertex_normals_batched(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    batch: usize,
) -> Result<Vec<[f32; 3]>> {
    let vertex_count = per_mesh(vertices.len(), batch)?;
    let mut out = vec![[0.0; 3]; vertices.len()];
    out.par_chunks_mut(vertex_count.max(1))
        .zip(vertices.par_chunks(vertex_count.max(1)))
        .for_each(|(normals, mesh)| vertex_normals(mesh, faces, normals));
    Ok(out)
}

/// Mean Euclidean distance between corresponding rows of `a` and `b`.
pub fn vertex_error(a: &[[f32; 3]], b: &[[f32; 3]]) -> Result<f64> {
    if a.len() != b.len() {
        return Err(Error::invalid(format!(
            "vertex_error: {} vertices against {}",
            a.len(),
            b.len()
        )));
    }
    if a.is_empty() {
        return Err(Error::invalid("vertex_error: the meshes have no vertices"));
    }
    Ok(distance_sum(a, b) / a.len() as f64)
}

fn distance_sum(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            let d = DVec3::from_array(p.map(f64::from)) - DVec3::from_array(q.map(f64::from));
            d.length()
        })
        .sum()
}

/// Per-mesh mean vertex error for `batch` pairs of meshes.
pub fn vertex_error_batched(a: &[[f32; 3]], b: &[[f32; 3]], batch: usize) -> Result<Vec<f64>> {
    if a.len() != b.len() {
        return Err(Error::invalid(format!(
            "vertex_error: {} vertex rows against {}",
            a.len(),
            b.len()
        )));
    }
    let vertex_count = per_mesh(a.len(), batch)?;
    if vertex_count == 0 {
        return Err(Error::invalid("vertex_error: the meshes have no vertices"));
    }
    Ok(a.par_chunks(vertex_count)
        .zip(b.par_chunks(vertex_count))
        .map(|(p, q)| distance_sum(p, q) / vertex_count as f64)
        .collect())
}

fn per_mesh(rows: usize, batch: usize) -> Result<usize> {
    if batch == 0 && rows == 0 {
        return Ok(0);
    }
    if batch == 0 || !rows.is_multiple_of(batch) {
        return Err(Error::invalid(format!(
            "{rows} vertex rows do not split into a batch of {batch}"
        )));
    }
    Ok(rows / batch)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::uv_sphere;

    #[test]
    fn fine_sphere_area_approaches_four_pi() {
        let (vertices, faces) = uv_sphere(200, 400, 1.0).unwrap();
        let area = surface_area(&vertices, &faces);
        assert!((area - 4.0 * std::f64::consts::PI).abs() < 1e-3 * 4.0 * std::f64::consts::PI);
    }

    #[test]
    fn sphere_normals_point_outward() {
        let (vertices, faces) = uv_sphere(10, 12, 2.0).unwrap();
        let mut normals = vec![[0.0; 3]; vertices.len()];
        vertex_normals(&vertices, &faces, &mut normals);
        for (v, n) in vertices.iter().zip(&normals) {
            let radial = Vec3A::from_array(*v).normalize();
            assert!(radial.dot(Vec3A::from_array(*n)) > 0.95);
        }
    }

    #[test]
    fn vertex_error_of_a_shift_is_its_length() {
        let a = [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]];
        let b = [[3.0, 4.0, 0.0], [4.0, 5.0, 1.0]];
        assert!((vertex_error(&a, &b).unwrap() - 5.0).abs() < 1e-12);
        assert!(vertex_error(&a, &b[..1]).is_err());
    }
}
