//! Mesh files: OBJ and PLY (ascii and binary little-endian), chosen by suffix.
//!
//! Vertex order and unreferenced vertices are preserved exactly: a
//! registration's per-vertex correspondence is the point of most files this
//! package reads. (tobj and most loaders renumber vertices by first use.)

#[doc(hidden)]
pub mod fuzz;
mod obj;
mod ply;

use std::path::Path;

use crate::error::{Error, Result};

pub use obj::{parse_obj, write_obj};
pub use ply::{PlyFormat, parse_ply, write_ply};

/// A mesh as stored in a file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    pub vertices: Vec<[f32; 3]>,
    pub faces: Vec<[u32; 3]>,
    /// One normal per vertex, when the file has them.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Texture coordinates and, per face corner, the index of each corner's
    /// coordinate: UV seams give one vertex several coordinates, so they
    /// cannot be per vertex in general. Files with per-vertex coordinates
    /// (PLY) get `uv_faces == faces`.
    pub uvs: Option<Vec<[f32; 2]>>,
    pub uv_faces: Option<Vec<[u32; 3]>>,
}

impl MeshData {
    /// Check the invariants a writer relies on.
    pub fn validate(&self) -> Result<()> {
        let vertex_count = self.vertices.len();
        if let Some(row) = self
            .faces
            .iter()
            .position(|f| f.iter().any(|&i| i as usize >= vertex_count))
        {
            return Err(Error::invalid(format!(
                "faces: row {row} indexes past the {vertex_count} vertices"
            )));
        }
        if let Some(normals) = &self.normals
            && normals.len() != vertex_count
        {
            return Err(Error::invalid(format!(
                "normals: expected one per vertex ({vertex_count}), got {}",
                normals.len()
            )));
        }
        match (&self.uvs, &self.uv_faces) {
            (None, None) => {}
            (Some(uvs), Some(uv_faces)) => {
                if uv_faces.len() != self.faces.len() {
                    return Err(Error::invalid(format!(
                        "uv_faces: expected one row per face ({}), got {}",
                        self.faces.len(),
                        uv_faces.len()
                    )));
                }
                if let Some(row) = uv_faces
                    .iter()
                    .position(|f| f.iter().any(|&i| i as usize >= uvs.len()))
                {
                    return Err(Error::invalid(format!(
                        "uv_faces: row {row} indexes past the {} uvs",
                        uvs.len()
                    )));
                }
            }
            _ => return Err(Error::invalid("uvs and uv_faces must be given together")),
        }
        Ok(())
    }
}

fn path_string(path: &Path) -> String {
    path.display().to_string()
}

fn extension(path: &Path) -> Result<String> {
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match extension.as_str() {
        "obj" | "ply" => Ok(extension),
        _ => Err(Error::invalid(format!(
            "{}: unknown mesh format {:?}; expected .obj or .ply",
            path_string(path),
            extension
        ))),
    }
}

/// Read an OBJ or PLY file.
pub fn load_mesh(path: &Path) -> Result<MeshData> {
    let kind = extension(path)?;
    let name = path_string(path);
    let bytes = std::fs::read(path).map_err(|e| Error::io(&name, e))?;
    if kind == "obj" {
        parse_obj(&bytes, &name)
    } else {
        parse_ply(&bytes, &name)
    }
}

/// Write an OBJ or PLY file; `ply_format` picks the PLY encoding. The file is
/// written under a temporary name and renamed, so a reader never sees half a
/// file.
pub fn save_mesh(path: &Path, mesh: &MeshData, ply_format: PlyFormat) -> Result<()> {
    let kind = extension(path)?;
    mesh.validate()?;
    let name = path_string(path);
    let bytes = if kind == "obj" {
        write_obj(mesh)
    } else {
        write_ply(mesh, ply_format)
    };
    let temporary = temporary_path(path);
    std::fs::write(&temporary, &bytes).map_err(|e| Error::io(&name, e))?;
    std::fs::rename(&temporary, path).map_err(|e| {
        let _ = std::fs::remove_file(&temporary);
        Error::io(&name, e)
    })
}

/// A temporary name beside `path`, unique to this process and call: threads
/// (or calls) saving the same path at once each write their own file, and
/// the last rename wins with a whole file.
fn temporary_path(path: &Path) -> std::path::PathBuf {
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.{call}.tmp", std::process::id()))
}

/// The bytes after a UTF-8 byte-order mark, if the file starts with one
/// (editors on Windows write it; left in, it hides the first keyword).
fn without_bom(bytes: &[u8]) -> &[u8] {
    bytes
        .strip_prefix(b"\xEF\xBB\xBF".as_slice())
        .unwrap_or(bytes)
}

/// Where a byte offset falls, as a 1-based line number (for messages only).
fn line_of(bytes: &[u8], offset: usize) -> usize {
    1 + bytes[..offset.min(bytes.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}
