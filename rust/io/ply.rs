//! Stanford PLY, ascii and binary little-endian. Reads any element layout
//! (unknown elements and properties are skipped) and keeps the vertex
//! element's `x y z`, optional `nx ny nz` and `u v` (or `s t`), and the face
//! element's `vertex_indices` (or `vertex_index`) list, fan-triangulated.

use super::MeshData;
use crate::error::{Error, Result};

/// How `write_ply` encodes the body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlyFormat {
    Ascii,
    BinaryLittleEndian,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// Decode one little-endian value (the caller checked the length).
    fn read(self, bytes: &[u8]) -> f64 {
        match self {
            Scalar::I8 => bytes[0] as i8 as f64,
            Scalar::U8 => bytes[0] as f64,
            Scalar::I16 => i16::from_le_bytes([bytes[0], bytes[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([bytes[0], bytes[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes(bytes[..4].try_into().unwrap()) as f64,
            Scalar::U32 => u32::from_le_bytes(bytes[..4].try_into().unwrap()) as f64,
            Scalar::F32 => f32::from_le_bytes(bytes[..4].try_into().unwrap()) as f64,
            Scalar::F64 => f64::from_le_bytes(bytes[..8].try_into().unwrap()),
        }
    }
}

#[derive(Debug)]
enum Property {
    Scalar {
        name: String,
        kind: Scalar,
    },
    List {
        name: String,
        count: Scalar,
        item: Scalar,
    },
}

impl Property {
    fn name(&self) -> &str {
        match self {
            Property::Scalar { name, .. } | Property::List { name, .. } => name,
        }
    }
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

struct Header {
    binary: bool,
    elements: Vec<Element>,
    body_start: usize,
    /// Lines in the header, so ascii body errors report file line numbers.
    lines: usize,
}

fn parse_error(name: &str, line: usize, message: impl Into<String>) -> Error {
    Error::Parse {
        path: name.to_string(),
        line,
        message: message.into(),
    }
}

fn parse_header(bytes: &[u8], name: &str) -> Result<Header> {
    let mut offset = 0;
    let mut line_number = 0;
    let mut next_line = |offset: &mut usize| -> Option<String> {
        if *offset >= bytes.len() {
            return None;
        }
        let end = memchr::memchr(b'\n', &bytes[*offset..]).map_or(bytes.len(), |i| *offset + i);
        let line = String::from_utf8_lossy(&bytes[*offset..end])
            .trim_end_matches('\r')
            .to_string();
        *offset = (end + 1).min(bytes.len());
        line_number += 1;
        Some(line)
    };
    if next_line(&mut offset).as_deref() != Some("ply") {
        return Err(parse_error(name, 1, "not a PLY file (expected 'ply')"));
    }
    let mut binary = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut line = 1;
    loop {
        let Some(text) = next_line(&mut offset) else {
            return Err(parse_error(name, line, "header ends without 'end_header'"));
        };
        line += 1;
        let words: Vec<&str> = text.split_whitespace().collect();
        match words.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", "ascii", _] => binary = Some(false),
            ["format", "binary_little_endian", _] => binary = Some(true),
            ["format", other, ..] => {
                return Err(parse_error(
                    name,
                    line,
                    format!(
                        "unsupported PLY format {other:?} (ascii and binary_little_endian are)"
                    ),
                ));
            }
            ["element", element, count] => {
                let count = count
                    .parse()
                    .map_err(|_| parse_error(name, line, format!("bad element count {count:?}")))?;
                elements.push(Element {
                    name: element.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            ["property", "list", count, item, property] => {
                let (Some(count), Some(item)) = (Scalar::parse(count), Scalar::parse(item)) else {
                    return Err(parse_error(
                        name,
                        line,
                        format!("unknown list types in {text:?}"),
                    ));
                };
                let Some(element) = elements.last_mut() else {
                    return Err(parse_error(name, line, "property before any element"));
                };
                element.properties.push(Property::List {
                    name: property.to_string(),
                    count,
                    item,
                });
            }
            ["property", kind, property] => {
                let Some(kind) = Scalar::parse(kind) else {
                    return Err(parse_error(
                        name,
                        line,
                        format!("unknown property type {kind:?}"),
                    ));
                };
                let Some(element) = elements.last_mut() else {
                    return Err(parse_error(name, line, "property before any element"));
                };
                element.properties.push(Property::Scalar {
                    name: property.to_string(),
                    kind,
                });
            }
            ["end_header"] => break,
            _ => {
                return Err(parse_error(
                    name,
                    line,
                    format!("unexpected header line {text:?}"),
                ));
            }
        }
    }
    let Some(binary) = binary else {
        return Err(parse_error(name, line, "header has no 'format' line"));
    };
    Ok(Header {
        binary,
        elements,
        body_start: offset,
        lines: line,
    })
}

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
                    Ok(value) if value.is_finite() => Ok(value),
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

fn list_length(value: f64, name: &str, line: usize) -> Result<usize> {
    if value < 0.0 || value.fract() != 0.0 {
        return Err(parse_error(name, line, format!("bad list length {value}")));
    }
    Ok(value as usize)
}

pub fn parse_ply(bytes: &[u8], name: &str) -> Result<MeshData> {
    let header = parse_header(bytes, name)?;
    let body = &bytes[header.body_start..];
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

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> MeshData {
        MeshData {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.1],
                [5.0, 5.0, 5.0],
            ],
            faces: vec![[0, 1, 2]],
            normals: Some(vec![[0.0, 0.0, 1.0]; 4]),
            uvs: Some(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.5, 0.5]]),
            uv_faces: Some(vec![[0, 1, 2]]),
        }
    }

    #[test]
    fn round_trips_in_both_encodings() {
        for format in [PlyFormat::Ascii, PlyFormat::BinaryLittleEndian] {
            let bytes = write_ply(&sample(), format);
            assert_eq!(parse_ply(&bytes, "t.ply").unwrap(), sample());
        }
    }

    #[test]
    fn reads_quads_extra_elements_and_double_coordinates() {
        let text = "ply\r\nformat ascii 1.0\r\nelement vertex 4\r\nproperty double x\r\n\
                    property double y\r\nproperty double z\r\nproperty uchar red\r\n\
                    element face 1\r\nproperty list uchar uint vertex_index\r\n\
                    element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\nend_header\r\n\
                    0 0 0 255\r\n1 0 0 0\r\n1 1 0 0\r\n0 1 0 0\r\n4 0 1 2 3\r\n0 1\r\n";
        let mesh = parse_ply(text.as_bytes(), "q.ply").unwrap();
        assert_eq!(mesh.faces, vec![[0, 1, 2], [0, 2, 3]]);
        assert!(mesh.normals.is_none());
    }

    #[test]
    fn reports_bad_input() {
        let truncated = &write_ply(&sample(), PlyFormat::BinaryLittleEndian)[..300];
        assert!(parse_ply(truncated, "t.ply").is_err());
        let text = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
                    property float z\nend_header\n0 zero 0\n";
        let error = parse_ply(text.as_bytes(), "b.ply").unwrap_err().to_string();
        assert!(error.starts_with("b.ply:8:"), "{error}");
        let big_endian = "ply\nformat binary_big_endian 1.0\nend_header\n";
        assert!(parse_ply(big_endian.as_bytes(), "e.ply").is_err());
    }
}
