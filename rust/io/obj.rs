//! Wavefront OBJ: `v`, `vn`, `vt` and `f` (`a`, `a/b`, `a//c`, `a/b/c`,
//! negative relative indices, polygons fan-triangulated); every other
//! statement (`o`, `g`, `s`, `usemtl`, `l`, ...) is skipped. The file is cut
//! into line-aligned chunks parsed in parallel, then stitched in order.

use memchr::memchr;
use rayon::prelude::*;

use super::{MeshData, line_of};
use crate::error::{Error, Result};

/// Bytes per parallel chunk; small files parse as one chunk.
const CHUNK_BYTES: usize = 1 << 20;
/// Marks a corner without a texture or normal index.
const ABSENT: i32 = i32::MIN;

/// One parsed chunk. Face corners hold 0-based indices for absolute
/// references and chunk-relative ones for negative references, the latter
/// listed in `relative` (as positions into `corners`) to be shifted by the
/// element counts of the chunks before this one.
#[derive(Default)]
struct Chunk {
    vertices: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    /// Triangles, three corners each, each corner `[v, vt, vn]`.
    corners: Vec<[[i32; 3]; 3]>,
    relative: Vec<u32>,
    /// Scratch for the face being parsed: each corner with a bit per
    /// attribute that is relative.
    polygon: Vec<([i32; 3], u8)>,
    every_face_has_uv: bool,
    every_face_has_normal: bool,
}

/// Element counts of the whole file, when known; the single-chunk slow path
/// uses them to report an out-of-range index at its line.
#[derive(Clone, Copy)]
struct Totals {
    vertices: usize,
    uvs: usize,
    normals: usize,
}

struct ParseError {
    line: usize,
    message: String,
}

fn is_space(byte: u8) -> bool {
    byte == b' ' || byte == b'\t' || byte == b'\r'
}

/// Tokens of one line, separated by runs of spaces, tabs or a CR.
struct Tokens<'a> {
    rest: &'a [u8],
}

impl<'a> Iterator for Tokens<'a> {
    type Item = &'a [u8];

    #[inline]
    fn next(&mut self) -> Option<&'a [u8]> {
        let start = self.rest.iter().position(|&b| !is_space(b))?;
        let rest = &self.rest[start..];
        let length = rest.iter().position(|&b| is_space(b)).unwrap_or(rest.len());
        self.rest = &rest[length..];
        Some(&rest[..length])
    }
}

fn tokens(line: &[u8]) -> Tokens<'_> {
    Tokens { rest: line }
}

fn parse_float(token: &[u8]) -> std::result::Result<f32, String> {
    match fast_float2::parse_partial::<f32, _>(token) {
        Ok((value, used)) if used == token.len() && value.is_finite() => Ok(value),
        Ok((value, used)) if used == token.len() => Err(format!("non-finite coordinate {value}")),
        _ => Err(format!(
            "expected a number, got {:?}",
            String::from_utf8_lossy(token)
        )),
    }
}

fn parse_floats<const N: usize>(
    rest: impl Iterator<Item = impl AsRef<[u8]>>,
    minimum: usize,
    what: &str,
) -> std::result::Result<[f32; N], String> {
    let mut values = [0.0f32; N];
    let mut count = 0;
    // Extra columns (a `w`, or `r g b` vertex colours) are read past.
    for token in rest.take(N) {
        values[count] = parse_float(token.as_ref())?;
        count += 1;
    }
    if count < minimum {
        return Err(format!("{what} needs {minimum} numbers, got {count}"));
    }
    Ok(values)
}

fn parse_index(token: &[u8]) -> std::result::Result<i64, String> {
    let (negative, digits) = match token.first() {
        Some(b'-') => (true, &token[1..]),
        Some(b'+') => (false, &token[1..]),
        _ => (false, token),
    };
    if digits.is_empty() || digits.len() > 10 || !digits.iter().all(u8::is_ascii_digit) {
        return Err(format!(
            "expected a vertex index, got {:?}",
            String::from_utf8_lossy(token)
        ));
    }
    let value = digits
        .iter()
        .fold(0i64, |acc, &d| acc * 10 + (d - b'0') as i64);
    if value == 0 {
        return Err("index 0 is invalid: OBJ indices start at 1".into());
    }
    Ok(if negative { -value } else { value })
}

impl Chunk {
    /// Resolve one reference: absolute (1-based) or relative to `seen`, the
    /// number of elements of that kind defined so far in this chunk. Returns
    /// the index and whether it still needs the offset of earlier chunks.
    fn resolve(
        raw: i64,
        seen: usize,
        limit: Option<usize>,
    ) -> std::result::Result<(i32, bool), String> {
        let (index, relative) = if raw > 0 {
            (raw - 1, false)
        } else {
            (seen as i64 + raw, limit.is_none())
        };
        if let Some(limit) = limit
            && (index < 0 || index as usize >= limit)
        {
            return Err(format!(
                "index {raw} refers to element {} of {limit}",
                index + 1
            ));
        }
        if index > i32::MAX as i64 || index <= ABSENT as i64 {
            return Err(format!("index {raw} is out of range"));
        }
        Ok((index as i32, relative))
    }

    fn parse_face<'a>(
        &mut self,
        rest: impl Iterator<Item = &'a [u8]>,
        totals: Option<Totals>,
    ) -> std::result::Result<(), String> {
        let mut polygon = std::mem::take(&mut self.polygon);
        polygon.clear();
        let mut has_uv = true;
        let mut has_normal = true;
        for token in rest {
            let mut parts = token.split(|&b| b == b'/');
            let mut corner = [ABSENT; 3];
            let mut relative_mask = 0u8;
            for (attribute, part) in (0..3).zip(parts.by_ref()) {
                if part.is_empty() {
                    if attribute == 0 {
                        return Err("face corner without a vertex index".into());
                    }
                    continue;
                }
                let raw = parse_index(part)?;
                let (seen, limit) = match attribute {
                    0 => (self.vertices.len(), totals.map(|t| t.vertices)),
                    1 => (self.uvs.len(), totals.map(|t| t.uvs)),
                    _ => (self.normals.len(), totals.map(|t| t.normals)),
                };
                let (index, relative) = Self::resolve(raw, seen, limit)?;
                corner[attribute] = index;
                relative_mask |= (relative as u8) << attribute;
            }
            if parts.next().is_some() {
                return Err(format!(
                    "face corner {:?} has more than three parts",
                    String::from_utf8_lossy(token)
                ));
            }
            has_uv &= corner[1] != ABSENT;
            has_normal &= corner[2] != ABSENT;
            polygon.push((corner, relative_mask));
        }
        if polygon.len() < 3 {
            return Err(format!("a face needs 3 corners, got {}", polygon.len()));
        }
        for i in 1..polygon.len() - 1 {
            let triangle = self.corners.len();
            for (slot, &c) in [0, i, i + 1].iter().enumerate() {
                let mask = polygon[c].1;
                for attribute in 0..3 {
                    if mask & (1 << attribute) != 0 {
                        self.relative
                            .push(((triangle * 3 + slot) * 3 + attribute) as u32);
                    }
                }
            }
            self.corners
                .push([polygon[0].0, polygon[i].0, polygon[i + 1].0]);
        }
        self.polygon = polygon;
        self.every_face_has_uv &= has_uv;
        self.every_face_has_normal &= has_normal;
        Ok(())
    }
}

fn parse_chunk(bytes: &[u8], totals: Option<Totals>) -> std::result::Result<Chunk, ParseError> {
    let mut chunk = Chunk {
        every_face_has_uv: true,
        every_face_has_normal: true,
        ..Chunk::default()
    };
    let mut start = 0;
    let mut line_number = 0;
    while start < bytes.len() {
        let end = memchr(b'\n', &bytes[start..]).map_or(bytes.len(), |i| start + i);
        let line = &bytes[start..end];
        start = end + 1;
        line_number += 1;
        let mut words = tokens(line);
        let Some(keyword) = words.next() else {
            continue;
        };
        let outcome = match keyword {
            b"v" => parse_floats::<3>(words, 3, "a vertex").map(|v| chunk.vertices.push(v)),
            b"vn" => parse_floats::<3>(words, 3, "a normal").map(|n| chunk.normals.push(n)),
            b"vt" => parse_floats::<2>(words, 1, "a texture coordinate").map(|t| chunk.uvs.push(t)),
            b"f" => chunk.parse_face(words, totals),
            _ => Ok(()),
        };
        if let Err(message) = outcome {
            return Err(ParseError {
                line: line_number,
                message,
            });
        }
    }
    Ok(chunk)
}

/// Cut `bytes` into line-aligned pieces of about `CHUNK_BYTES`.
fn split_lines(bytes: &[u8]) -> Vec<&[u8]> {
    let mut pieces = Vec::new();
    let mut start = 0;
    while start < bytes.len() {
        let mut end = (start + CHUNK_BYTES).min(bytes.len());
        if end < bytes.len() {
            end = memchr(b'\n', &bytes[end..]).map_or(bytes.len(), |i| end + i + 1);
        }
        pieces.push(&bytes[start..end]);
        start = end;
    }
    pieces
}

pub fn parse_obj(bytes: &[u8], name: &str) -> Result<MeshData> {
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
    Ok(MeshData {
        vertices,
        faces,
        normals: vertex_normals,
        uvs: uv_faces.is_some().then_some(uvs),
        uv_faces,
    })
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

/// Serialise as OBJ. Coordinates are printed in the shortest form that reads
/// back to the same f32, so save → load is bit-exact.
pub fn write_obj(mesh: &MeshData) -> Vec<u8> {
    const ROWS: usize = 16384;
    let mut out = Vec::with_capacity(mesh.vertices.len() * 40 + mesh.faces.len() * 24);
    out.extend_from_slice(b"# written by sizer\n");
    let format_rows = |prefix: &'static [u8], rows: &[f32], width: usize| -> Vec<Vec<u8>> {
        rows.par_chunks(ROWS * width)
            .map(|block| {
                let mut text = Vec::with_capacity(block.len() * 13);
                let mut buffer = ryu::Buffer::new();
                for row in block.chunks(width) {
                    text.extend_from_slice(prefix);
                    for &x in row {
                        text.push(b' ');
                        text.extend_from_slice(format_float(&mut buffer, x));
                    }
                    text.push(b'\n');
                }
                text
            })
            .collect()
    };
    let flat3 = |rows: &[[f32; 3]]| crate::mesh::flatten(rows).to_vec();
    for block in format_rows(b"v", &flat3(&mesh.vertices), 3) {
        out.extend_from_slice(&block);
    }
    if let Some(normals) = &mesh.normals {
        for block in format_rows(b"vn", &flat3(normals), 3) {
            out.extend_from_slice(&block);
        }
    }
    if let Some(uvs) = &mesh.uvs {
        for block in format_rows(b"vt", crate::mesh::flatten(uvs), 2) {
            out.extend_from_slice(&block);
        }
    }
    let has_normals = mesh.normals.is_some();
    let uv_faces = mesh.uv_faces.as_deref();
    let blocks: Vec<Vec<u8>> = mesh
        .faces
        .par_chunks(ROWS)
        .enumerate()
        .map(|(block_index, block)| {
            let mut text = Vec::with_capacity(block.len() * 40);
            let mut buffer = itoa::Buffer::new();
            for (offset, face) in block.iter().enumerate() {
                let uv = uv_faces.map(|f| f[block_index * ROWS + offset]);
                text.push(b'f');
                for c in 0..3 {
                    text.push(b' ');
                    text.extend_from_slice(buffer.format(face[c] + 1).as_bytes());
                    match (uv, has_normals) {
                        (Some(uv), true) => {
                            text.push(b'/');
                            text.extend_from_slice(buffer.format(uv[c] + 1).as_bytes());
                            text.push(b'/');
                            text.extend_from_slice(buffer.format(face[c] + 1).as_bytes());
                        }
                        (Some(uv), false) => {
                            text.push(b'/');
                            text.extend_from_slice(buffer.format(uv[c] + 1).as_bytes());
                        }
                        (None, true) => {
                            text.extend_from_slice(b"//");
                            text.extend_from_slice(buffer.format(face[c] + 1).as_bytes());
                        }
                        (None, false) => {}
                    }
                }
                text.push(b'\n');
            }
            text
        })
        .collect();
    for block in blocks {
        out.extend_from_slice(&block);
    }
    out
}

/// ryu prints `1.0` for whole numbers and `1e-7` style exponents; both read
/// back exactly. A trailing `.0` is dropped to keep files small.
fn format_float(buffer: &mut ryu::Buffer, x: f32) -> &[u8] {
    let text = buffer.format_finite(x).as_bytes();
    text.strip_suffix(b".0").unwrap_or(text)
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
    fn agrees_with_tobj_on_a_mesh_in_first_use_order() {
        let (vertices, faces) = crate::shapes::uv_sphere(5, 7, 1.0);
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
        let (vertices, faces) = crate::shapes::uv_sphere(300, 400, 1.0);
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
