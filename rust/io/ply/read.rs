//! Reading a PLY body (ascii or binary little-endian) element by element,
//! with in-place fast paths for the usual binary layouts.

use super::{Element, Header, Property, Scalar, parse_error, parse_header};
use crate::error::Result;
use crate::io::{MeshData, without_bom};

/// Reads values one at a time from either encoding.
enum Cursor<'a> {
    Binary {
        bytes: &'a [u8],
        offset: usize,
    },
    Ascii {
        bytes: &'a [u8],
        offset: usize,
        line: usize,
    },
}

impl Cursor<'_> {
    fn next(&mut self, kind: Scalar, name: &str) -> Result<f64> {
        match self {
            Cursor::Binary { bytes, offset } => {
                let size = kind.size();
                if *offset + size > bytes.len() {
                    return Err(parse_error(
                        name,
                        0,
                        "binary body ends early (truncated file?)",
                    ));
                }
                let value = kind.read(&bytes[*offset..]);
                *offset += size;
                Ok(value)
            }
            Cursor::Ascii {
                bytes,
                offset,
                line,
            } => {
                while *offset < bytes.len() && bytes[*offset].is_ascii_whitespace() {
                    if bytes[*offset] == b'\n' {
                        *line += 1;
                    }
                    *offset += 1;
                }
                let start = *offset;
                while *offset < bytes.len() && !bytes[*offset].is_ascii_whitespace() {
                    *offset += 1;
                }
                let token = &bytes[start..*offset];
                if token.is_empty() {
                    return Err(parse_error(name, *line, "body ends early"));
                }
                match fast_float2::parse::<f64, _>(token) {
                    Ok(value) if value.is_finite() && kind.holds(value) => Ok(value),
                    Ok(value) if value.is_finite() => Err(parse_error(
                        name,
                        *line,
                        format!("{value} does not fit the declared type {}", kind.name()),
                    )),
                    _ => Err(parse_error(
                        name,
                        *line,
                        format!(
                            "expected a number, got {:?}",
                            String::from_utf8_lossy(token)
                        ),
                    )),
                }
            }
        }
    }

    fn line(&self) -> usize {
        match self {
            Cursor::Binary { .. } => 0,
            Cursor::Ascii { line, .. } => *line,
        }
    }
}

/// Refuse element counts the body cannot hold before anything is reserved
/// for them: every value takes at least its size in binary and one
/// character in ascii, and an element without properties cannot be read.
fn check_counts(header: &Header, body_bytes: usize, name: &str) -> Result<()> {
    let mut needed: u128 = 0;
    for element in &header.elements {
        if element.count > 0 && element.properties.is_empty() {
            return Err(parse_error(
                name,
                0,
                format!("element {} has no properties", element.name),
            ));
        }
        let row: u128 = element
            .properties
            .iter()
            .map(|property| {
                let first = match property {
                    Property::Scalar { kind, .. } | Property::List { count: kind, .. } => *kind,
                };
                if header.binary {
                    first.size() as u128
                } else {
                    1
                }
            })
            .sum();
        needed += row * element.count as u128;
    }
    if needed > body_bytes as u128 {
        return Err(parse_error(
            name,
            0,
            format!(
                "the header declares elements that need at least {needed} bytes, \
                 but the body holds {body_bytes} (truncated file or a bad count?)"
            ),
        ));
    }
    Ok(())
}

fn list_length(value: f64, name: &str, line: usize) -> Result<usize> {
    if value < 0.0 || value.fract() != 0.0 {
        return Err(parse_error(name, line, format!("bad list length {value}")));
    }
    Ok(value as usize)
}

pub fn parse_ply(bytes: &[u8], name: &str) -> Result<MeshData> {
    let bytes = without_bom(bytes);
    let header = parse_header(bytes, name)?;
    let body = &bytes[header.body_start..];
    check_counts(&header, body.len(), name)?;
    let mut cursor = if header.binary {
        Cursor::Binary {
            bytes: body,
            offset: 0,
        }
    } else {
        Cursor::Ascii {
            bytes: body,
            offset: 0,
            line: header.lines + 1,
        }
    };
    let mut mesh = MeshData::default();
    let mut per_vertex_uvs: Option<Vec<[f32; 2]>> = None;
    let mut saw_vertices = false;
    for element in &header.elements {
        match element.name.as_str() {
            "vertex" => {
                saw_vertices = true;
                read_vertices(element, &mut cursor, name, &mut mesh, &mut per_vertex_uvs)?
            }
            "face" => read_faces(element, &mut cursor, name, &mut mesh.faces)?,
            _ => skip_element(element, &mut cursor, name)?,
        }
    }
    if !saw_vertices || mesh.vertices.is_empty() {
        return Err(parse_error(name, 0, "no vertices"));
    }
    if let Some(row) = mesh
        .faces
        .iter()
        .position(|f| f.iter().any(|&i| i as usize >= mesh.vertices.len()))
    {
        return Err(parse_error(
            name,
            0,
            format!(
                "face {row} indexes past the {} vertices",
                mesh.vertices.len()
            ),
        ));
    }
    if let Some(uvs) = per_vertex_uvs {
        mesh.uv_faces = Some(mesh.faces.clone());
        mesh.uvs = Some(uvs);
    }
    // What a writer and the Python Mesh rely on, with the file's name.
    mesh.validate()
        .map_err(|error| parse_error(name, 0, error.to_string()))?;
    Ok(mesh)
}

fn read_vertices(
    element: &Element,
    cursor: &mut Cursor<'_>,
    name: &str,
    mesh: &mut MeshData,
    uvs: &mut Option<Vec<[f32; 2]>>,
) -> Result<()> {
    let slot = |names: &[&str]| {
        element
            .properties
            .iter()
            .position(|p| matches!(p, Property::Scalar { .. }) && names.contains(&p.name()))
    };
    let (Some(x), Some(y), Some(z)) = (slot(&["x"]), slot(&["y"]), slot(&["z"])) else {
        return Err(parse_error(name, 0, "the vertex element lacks x, y or z"));
    };
    let normal = match (slot(&["nx"]), slot(&["ny"]), slot(&["nz"])) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let uv = match (
        slot(&["u", "s", "texture_u", "texture_s"]),
        slot(&["v", "t", "texture_v", "texture_t"]),
    ) {
        (Some(a), Some(b)) => Some([a, b]),
        _ => None,
    };
    let mut normals = normal.map(|_| Vec::with_capacity(element.count));
    let mut coordinates = uv.map(|_| Vec::with_capacity(element.count));
    mesh.vertices.reserve(element.count);
    let mut keep = |values: &dyn Fn(usize) -> f32| {
        mesh.vertices.push([values(x), values(y), values(z)]);
        if let (Some(out), Some([a, b, c])) = (normals.as_mut(), normal) {
            out.push([values(a), values(b), values(c)]);
        }
        if let (Some(out), Some([a, b])) = (coordinates.as_mut(), uv) {
            out.push([values(a), values(b)]);
        }
    };
    if let Some((rows, layout)) = fixed_binary_rows(element, cursor, name)? {
        // Binary rows of scalars only: fixed stride, read in place.
        for row in rows.chunks_exact(layout.stride) {
            keep(&|p| layout.kinds[p].read(&row[layout.offsets[p]..]) as f32);
        }
    } else {
        let mut values = vec![0f64; element.properties.len()];
        for _ in 0..element.count {
            for (value, property) in values.iter_mut().zip(&element.properties) {
                *value = match property {
                    Property::Scalar { kind, .. } => cursor.next(*kind, name)?,
                    Property::List { count, item, .. } => {
                        let line = cursor.line();
                        let length = list_length(cursor.next(*count, name)?, name, line)?;
                        for _ in 0..length {
                            cursor.next(*item, name)?;
                        }
                        0.0
                    }
                };
            }
            keep(&|p| values[p] as f32);
        }
    }
    if let Some(row) = mesh
        .vertices
        .iter()
        .position(|v| !v.iter().all(|c| c.is_finite()))
    {
        return Err(parse_error(
            name,
            0,
            format!("vertex {row} has a non-finite coordinate"),
        ));
    }
    // Binary values are not checked as they are read (ascii ones are): a
    // NaN or a double past f32 must not load as a normal or a texture
    // coordinate either.
    if let Some(row) = normals
        .iter()
        .flatten()
        .position(|n| !n.iter().all(|c| c.is_finite()))
    {
        return Err(parse_error(
            name,
            0,
            format!("vertex {row} has a non-finite normal"),
        ));
    }
    if let Some(row) = coordinates
        .iter()
        .flatten()
        .position(|t| !t.iter().all(|c| c.is_finite()))
    {
        return Err(parse_error(
            name,
            0,
            format!("vertex {row} has a non-finite texture coordinate"),
        ));
    }
    mesh.normals = normals;
    *uvs = coordinates;
    Ok(())
}

/// Byte layout of an element whose properties are all scalars.
struct RowLayout {
    stride: usize,
    offsets: Vec<usize>,
    kinds: Vec<Scalar>,
}

/// For a binary element of scalars only, the bytes of all its rows (the
/// cursor moves past them) and their layout; `None` for ascii or lists.
fn fixed_binary_rows<'a>(
    element: &Element,
    cursor: &mut Cursor<'a>,
    name: &str,
) -> Result<Option<(&'a [u8], RowLayout)>> {
    let Cursor::Binary { bytes, offset } = cursor else {
        return Ok(None);
    };
    let mut layout = RowLayout {
        stride: 0,
        offsets: Vec::new(),
        kinds: Vec::new(),
    };
    for property in &element.properties {
        let Property::Scalar { kind, .. } = property else {
            return Ok(None);
        };
        layout.offsets.push(layout.stride);
        layout.kinds.push(*kind);
        layout.stride += kind.size();
    }
    let length = layout.stride * element.count;
    if layout.stride == 0 || *offset + length > bytes.len() {
        return Err(parse_error(
            name,
            0,
            "binary body ends early (truncated file?)",
        ));
    }
    let rows = &bytes[*offset..*offset + length];
    *offset += length;
    Ok(Some((rows, layout)))
}

fn read_faces(
    element: &Element,
    cursor: &mut Cursor<'_>,
    name: &str,
    faces: &mut Vec<[u32; 3]>,
) -> Result<()> {
    let target = element
        .properties
        .iter()
        .position(|p| {
            matches!(p, Property::List { .. })
                && (p.name() == "vertex_indices" || p.name() == "vertex_index")
        })
        .ok_or_else(|| parse_error(name, 0, "the face element has no vertex_indices list"))?;
    faces.reserve(element.count);
    if let (Cursor::Binary { bytes, offset }, [Property::List { count, item, .. }]) =
        (&mut *cursor, element.properties.as_slice())
        && *count == Scalar::U8
        && matches!(item, Scalar::I32 | Scalar::U32)
    {
        return read_binary_polygons(bytes, offset, element.count, name, faces);
    }
    let mut polygon: Vec<u32> = Vec::with_capacity(4);
    for _ in 0..element.count {
        for (index, property) in element.properties.iter().enumerate() {
            match property {
                Property::Scalar { kind, .. } => {
                    cursor.next(*kind, name)?;
                }
                Property::List { count, item, .. } => {
                    let line = cursor.line();
                    let length = list_length(cursor.next(*count, name)?, name, line)?;
                    polygon.clear();
                    for _ in 0..length {
                        let value = cursor.next(*item, name)?;
                        if index == target {
                            if value < 0.0 || value.fract() != 0.0 || value > u32::MAX as f64 {
                                return Err(parse_error(
                                    name,
                                    cursor.line(),
                                    format!("bad vertex index {value}"),
                                ));
                            }
                            polygon.push(value as u32);
                        }
                    }
                    if index == target {
                        if polygon.len() < 3 {
                            return Err(parse_error(
                                name,
                                line,
                                format!("a face needs 3 corners, got {}", polygon.len()),
                            ));
                        }
                        for i in 1..polygon.len() - 1 {
                            faces.push([polygon[0], polygon[i], polygon[i + 1]]);
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// The common binary face layout, `uchar n` then `n` little-endian 32-bit
/// indices per face (and nothing else), read in one pass and fan-triangulated.
fn read_binary_polygons(
    bytes: &[u8],
    offset: &mut usize,
    count: usize,
    name: &str,
    faces: &mut Vec<[u32; 3]>,
) -> Result<()> {
    const WIDTH: usize = 4;
    let truncated = || parse_error(name, 0, "binary body ends early (truncated file?)");
    let mut at = *offset;
    let mut polygon: Vec<u32> = Vec::with_capacity(4);
    for face in 0..count {
        let corners = *bytes.get(at).ok_or_else(truncated)? as usize;
        at += 1;
        let record = bytes.get(at..at + corners * WIDTH).ok_or_else(truncated)?;
        at += corners * WIDTH;
        if corners < 3 {
            return Err(parse_error(
                name,
                0,
                format!("face {face} needs 3 corners, got {corners}"),
            ));
        }
        polygon.clear();
        for index in record.chunks_exact(WIDTH) {
            let value = i32::from_le_bytes([index[0], index[1], index[2], index[3]]);
            // Both int and uint indices: anything at or above 2^31 is out of
            // range for any mesh this reads, like a negative int.
            if value < 0 {
                return Err(parse_error(
                    name,
                    0,
                    format!("face {face} has a bad vertex index {value}"),
                ));
            }
            polygon.push(value as u32);
        }
        for i in 1..corners - 1 {
            faces.push([polygon[0], polygon[i], polygon[i + 1]]);
        }
    }
    *offset = at;
    Ok(())
}

fn skip_element(element: &Element, cursor: &mut Cursor<'_>, name: &str) -> Result<()> {
    for _ in 0..element.count {
        for property in &element.properties {
            match property {
                Property::Scalar { kind, .. } => {
                    cursor.next(*kind, name)?;
                }
                Property::List { count, item, .. } => {
                    let line = cursor.line();
                    for _ in 0..list_length(cursor.next(*count, name)?, name, line)? {
                        cursor.next(*item, name)?;
                    }
                }
            }
        }
    }
    Ok(())
}
