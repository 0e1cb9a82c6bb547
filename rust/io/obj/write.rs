//! Writing OBJ text, formatted in parallel blocks.

use rayon::prelude::*;

use crate::io::MeshData;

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
