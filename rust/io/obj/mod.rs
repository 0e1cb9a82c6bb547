//! Wavefront OBJ: `v`, `vn`, `vt` and `f` (`a`, `a/b`, `a//c`, `a/b/c`,
//! negative relative indices, polygons fan-triangulated); every other
//! statement (`o`, `g`, `s`, `usemtl`, `l`, ...) is skipped. The file is cut
//! into line-aligned chunks parsed in parallel, then stitched in order.

mod chunk;
mod write;

use rayon::prelude::*;

use super::{MeshData, line_of, without_bom};
use crate::error::{Error, Result};
use chunk::{Chunk, ParseError, Totals, parse_chunk, split_lines};
pub use write::write_obj;

pub fn parse_obj(bytes: &[u8], name: &str) -> Result<MeshData> {
    let bytes = without_bom(bytes);
    let unified = unified_line_endings(bytes);
    let bytes = unified.as_deref().unwrap_or(bytes);
    let pieces = split_lines(bytes);
    let chunks: Vec<Chunk> = pieces
        .par_iter()
        .map(|piece| parse_chunk(piece, None))
        .collect::<std::result::Result<_, ParseError>>()
        .map_err(|_| {
            // Re-parse sequentially to report the first error at its line.
            sequential_error(bytes, name, None)
        })?;
    let totals = Totals {
        vertices: chunks.iter().map(|c| c.vertices.len()).sum(),
        uvs: chunks.iter().map(|c| c.uvs.len()).sum(),
        normals: chunks.iter().map(|c| c.normals.len()).sum(),
    };
    if totals.vertices == 0 {
        return Err(Error::Parse {
            path: name.to_string(),
            line: 0,
            message: "no vertices".into(),
        });
    }
    let mut vertices = Vec::with_capacity(totals.vertices);
    let mut normals = Vec::with_capacity(totals.normals);
    let mut uvs = Vec::with_capacity(totals.uvs);
    let triangle_count = chunks.iter().map(|c| c.corners.len()).sum();
    let mut corners: Vec<[[i32; 3]; 3]> = Vec::with_capacity(triangle_count);
    let mut every_face_has_uv = true;
    let mut every_face_has_normal = true;
    for chunk in chunks {
        let offsets = [vertices.len(), uvs.len(), normals.len()].map(|x| x as i32);
        let first = corners.len();
        corners.extend_from_slice(&chunk.corners);
        let flat: &mut [i32] = flatten_corners(&mut corners[first..]);
        for &p in &chunk.relative {
            flat[p as usize] += offsets[p as usize % 3];
        }
        vertices.extend_from_slice(&chunk.vertices);
        normals.extend_from_slice(&chunk.normals);
        uvs.extend_from_slice(&chunk.uvs);
        if !chunk.corners.is_empty() {
            every_face_has_uv &= chunk.every_face_has_uv;
            every_face_has_normal &= chunk.every_face_has_normal;
        }
    }
    let limits = [totals.vertices, totals.uvs, totals.normals];
    let in_range = |attribute: usize| {
        corners.par_iter().all(|triangle| {
            triangle
                .iter()
                .all(|c| c[attribute] >= 0 && (c[attribute] as usize) < limits[attribute])
        })
    };
    let uv_wanted = every_face_has_uv && !corners.is_empty();
    let normal_wanted = every_face_has_normal && !corners.is_empty();
    if !in_range(0) || (uv_wanted && !in_range(1)) || (normal_wanted && !in_range(2)) {
        return Err(sequential_error(bytes, name, Some(totals)));
    }
    let faces: Vec<[u32; 3]> = corners
        .iter()
        .map(|t| [t[0][0] as u32, t[1][0] as u32, t[2][0] as u32])
        .collect();
    let uv_faces = uv_wanted.then(|| {
        corners
            .iter()
            .map(|t| [t[0][1] as u32, t[1][1] as u32, t[2][1] as u32])
            .collect()
    });
    let vertex_normals = per_vertex_normals(&vertices, &normals, &corners, normal_wanted);
    let mesh = MeshData {
        vertices,
        faces,
        normals: vertex_normals,
        uvs: uv_faces.is_some().then_some(uvs),
        uv_faces,
    };
    // What a writer and the Python Mesh rely on, with the file's name.
    mesh.validate().map_err(|error| Error::Parse {
        path: name.to_string(),
        line: 0,
        message: error.to_string(),
    })?;
    Ok(mesh)
}

/// A copy with every lone CR (classic Mac line endings) turned into LF, or
/// `None` when there is none: read as spaces, such a file would be one long
/// line holding a single vertex.
fn unified_line_endings(bytes: &[u8]) -> Option<Vec<u8>> {
    let lone = |at: usize| bytes.get(at + 1) != Some(&b'\n');
    memchr::memchr_iter(b'\r', bytes).find(|&at| lone(at))?;
    let mut copy = bytes.to_vec();
    for at in memchr::memchr_iter(b'\r', bytes) {
        if lone(at) {
            copy[at] = b'\n';
        }
    }
    Some(copy)
}

fn flatten_corners(corners: &mut [[[i32; 3]; 3]]) -> &mut [i32] {
    // SAFETY: `[[i32; 3]; 3]` is nine consecutive i32.
    unsafe { std::slice::from_raw_parts_mut(corners.as_mut_ptr().cast::<i32>(), corners.len() * 9) }
}

/// Normals are per corner in OBJ; the mesh keeps one per vertex. A vertex
/// whose corners all name the same normal gets it; one whose corners
/// disagree (a hard edge) gets their normalised mean. Files that list exactly
/// one `vn` per `v` without referencing them are read as per-vertex.
fn per_vertex_normals(
    vertices: &[[f32; 3]],
    normals: &[[f32; 3]],
    corners: &[[[i32; 3]; 3]],
    referenced: bool,
) -> Option<Vec<[f32; 3]>> {
    if !referenced {
        return (!normals.is_empty() && normals.len() == vertices.len()).then(|| normals.to_vec());
    }
    let mut chosen: Vec<i32> = vec![-1; vertices.len()];
    let mut conflict = false;
    for corner in corners.iter().flatten() {
        let slot = &mut chosen[corner[0] as usize];
        if *slot < 0 {
            *slot = corner[2];
        } else if *slot != corner[2] {
            conflict = true;
        }
    }
    let unreferenced = |v: usize| {
        if normals.len() == vertices.len() {
            normals[v]
        } else {
            [0.0; 3]
        }
    };
    if !conflict {
        return Some(
            chosen
                .iter()
                .enumerate()
                .map(|(v, &n)| {
                    if n < 0 {
                        unreferenced(v)
                    } else {
                        normals[n as usize]
                    }
                })
                .collect(),
        );
    }
    let mut sums = vec![[0.0f32; 3]; vertices.len()];
    let mut seen = vec![false; vertices.len()];
    let mut counted: std::collections::HashSet<(i32, i32)> = std::collections::HashSet::new();
    for corner in corners.iter().flatten() {
        if counted.insert((corner[0], corner[2])) {
            let n = normals[corner[2] as usize];
            let sum = &mut sums[corner[0] as usize];
            sum.iter_mut().zip(n).for_each(|(s, x)| *s += x);
            seen[corner[0] as usize] = true;
        }
    }
    Some(
        sums.iter()
            .enumerate()
            .map(|(v, s)| {
                if !seen[v] {
                    return unreferenced(v);
                }
                let length = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
                if length > 0.0 {
                    s.map(|x| x / length)
                } else {
                    [0.0; 3]
                }
            })
            .collect(),
    )
}

/// The first error of the file, found by one sequential pass; `totals`
/// checks absolute indices against the final element counts.
fn sequential_error(bytes: &[u8], name: &str, totals: Option<Totals>) -> Error {
    match parse_chunk(bytes, totals) {
        Err(ParseError { line, message }) => Error::Parse {
            path: name.to_string(),
            line,
            message,
        },
        Ok(_) => Error::Parse {
            path: name.to_string(),
            line: line_of(bytes, bytes.len()),
            message: "inconsistent face indices".into(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<MeshData> {
        parse_obj(text.as_bytes(), "test.obj")
    }

    #[test]
    fn keeps_vertex_order_and_unreferenced_vertices() {
        let mesh = parse("v 0 0 0\nv 9 9 9\nv 1 0 0\nv 0 1 0\nf 4 3 1\n").unwrap();
        assert_eq!(mesh.vertices.len(), 4);
        assert_eq!(mesh.vertices[1], [9.0, 9.0, 9.0]);
        assert_eq!(mesh.faces, vec![[3, 2, 0]]);
    }

    #[test]
    fn corner_forms_relative_indices_and_polygons() {
        let text = "# c\r\nv 0 0 0 1 0 0\r\nv 1 0 0\nv 1 1 0\n\tv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
                    vn 0 0 1\nf -4/-4/1 -3/-3/1 -2/-2/1 -1/-1/1\nf 1//1 2//1 3//1";
        let mesh = parse(text).unwrap();
        assert_eq!(mesh.faces, vec![[0, 1, 2], [0, 2, 3], [0, 1, 2]]);
        // The second face has no texture index, so texture data is dropped.
        assert!(mesh.uv_faces.is_none());
        assert_eq!(mesh.normals.unwrap()[3], [0.0, 0.0, 1.0]);
    }

    #[test]
    fn errors_carry_line_numbers() {
        let error = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap_err();
        assert_eq!(
            error.to_string(),
            "test.obj:4: index 7 refers to element 7 of 3"
        );
        let error = parse("v 0 0 0\nv 1 x 0\n").unwrap_err();
        assert!(error.to_string().starts_with("test.obj:2:"), "{error}");
        assert!(parse("# nothing\n").is_err());
        assert!(parse("v 0 0 0\nf 1 0 1\n").is_err());
    }

    #[test]
    fn reads_cr_only_line_endings_and_a_byte_order_mark() {
        let expected = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert_eq!(
            parse("v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r").unwrap(),
            expected
        );
        assert_eq!(
            parse("\u{feff}v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap(),
            expected
        );
        let error = parse("v 0 0 0\rv 1 0 0\rf 1 2 9\r").unwrap_err();
        assert!(error.to_string().starts_with("test.obj:3:"), "{error}");
    }

    #[test]
    fn agrees_with_tobj_on_a_mesh_in_first_use_order() {
        let (vertices, faces) = crate::shapes::uv_sphere(5, 7, 1.0).unwrap();
        let text = write_obj(&MeshData {
            vertices: vertices.clone(),
            faces: faces.clone(),
            ..MeshData::default()
        });
        let ours = parse_obj(&text, "sphere.obj").unwrap();
        let (models, _) = tobj::load_obj_buf(
            &mut std::io::Cursor::new(&text),
            &tobj::LoadOptions {
                triangulate: true,
                ..tobj::LoadOptions::default()
            },
            |_| Err(tobj::LoadError::OpenFileFailed),
        )
        .unwrap();
        let theirs = &models[0].mesh;
        assert_eq!(crate::mesh::flatten(&ours.vertices), &theirs.positions[..]);
        assert_eq!(crate::mesh::flatten(&ours.faces), &theirs.indices[..]);
    }

    #[test]
    fn large_files_parse_in_chunks_identically() {
        let (vertices, faces) = crate::shapes::uv_sphere(300, 400, 1.0).unwrap();
        let mesh = MeshData {
            vertices,
            faces,
            ..MeshData::default()
        };
        let text = write_obj(&mesh);
        assert!(split_lines(&text).len() > 1);
        assert_eq!(parse_obj(&text, "big.obj").unwrap(), mesh);
    }
}
