//! Writing PLY, ascii or binary little-endian.

use super::PlyFormat;
use crate::io::MeshData;

/// Serialise as PLY. Texture coordinates are written only when they are per
/// vertex (`uv_faces == faces`), since PLY has no per-corner coordinates.
pub fn write_ply(mesh: &MeshData, format: PlyFormat) -> Vec<u8> {
    let uvs = match (&mesh.uvs, &mesh.uv_faces) {
        (Some(uvs), Some(uv_faces))
            if *uv_faces == mesh.faces && uvs.len() == mesh.vertices.len() =>
        {
            Some(uvs)
        }
        _ => None,
    };
    let mut out = Vec::with_capacity(mesh.vertices.len() * 32 + mesh.faces.len() * 13 + 256);
    let encoding = match format {
        PlyFormat::Ascii => "ascii",
        PlyFormat::BinaryLittleEndian => "binary_little_endian",
    };
    let mut header = format!(
        "ply\nformat {encoding} 1.0\ncomment written by sizer\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n",
        mesh.vertices.len()
    );
    if mesh.normals.is_some() {
        header.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    if uvs.is_some() {
        header.push_str("property float u\nproperty float v\n");
    }
    header.push_str(&format!(
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.faces.len()
    ));
    out.extend_from_slice(header.as_bytes());
    let mut float_buffer = ryu::Buffer::new();
    let mut int_buffer = itoa::Buffer::new();
    for (i, v) in mesh.vertices.iter().enumerate() {
        let mut row: Vec<f32> = v.to_vec();
        if let Some(normals) = &mesh.normals {
            row.extend_from_slice(&normals[i]);
        }
        if let Some(uvs) = uvs {
            row.extend_from_slice(&uvs[i]);
        }
        match format {
            PlyFormat::BinaryLittleEndian => {
                for x in row {
                    out.extend_from_slice(&x.to_le_bytes());
                }
            }
            PlyFormat::Ascii => {
                for (j, x) in row.iter().enumerate() {
                    if j > 0 {
                        out.push(b' ');
                    }
                    out.extend_from_slice(float_buffer.format_finite(*x).as_bytes());
                }
                out.push(b'\n');
            }
        }
    }
    for f in &mesh.faces {
        match format {
            PlyFormat::BinaryLittleEndian => {
                out.push(3);
                for &i in f {
                    out.extend_from_slice(&(i as i32).to_le_bytes());
                }
            }
            PlyFormat::Ascii => {
                out.push(b'3');
                for &i in f {
                    out.push(b' ');
                    out.extend_from_slice(int_buffer.format(i).as_bytes());
                }
                out.push(b'\n');
            }
        }
    }
    out
}
