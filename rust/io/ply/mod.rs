//! Stanford PLY, ascii and binary little-endian. Reads any element layout
//! (unknown elements and properties are skipped) and keeps the vertex
//! element's `x y z`, optional `nx ny nz` and `u v` (or `s t`), and the face
//! element's `vertex_indices` (or `vertex_index`) list, fan-triangulated.

mod read;
mod write;

use crate::error::{Error, Result};
pub use read::parse_ply;
pub use write::write_ply;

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

    fn name(self) -> &'static str {
        match self {
            Scalar::I8 => "char",
            Scalar::U8 => "uchar",
            Scalar::I16 => "short",
            Scalar::U16 => "ushort",
            Scalar::I32 => "int",
            Scalar::U32 => "uint",
            Scalar::F32 => "float",
            Scalar::F64 => "double",
        }
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// Whether an ascii value is one this type can hold: integers in range,
    /// floats within f32 (a larger value would be read as infinity).
    fn holds(self, value: f64) -> bool {
        let (low, high) = match self {
            Scalar::I8 => (i8::MIN as f64, i8::MAX as f64),
            Scalar::U8 => (0.0, u8::MAX as f64),
            Scalar::I16 => (i16::MIN as f64, i16::MAX as f64),
            Scalar::U16 => (0.0, u16::MAX as f64),
            Scalar::I32 => (i32::MIN as f64, i32::MAX as f64),
            Scalar::U32 => (0.0, u32::MAX as f64),
            // The shortest decimal of f32::MAX (3.4028235e38, what writers
            // print) lies above it and rounds back: what matters is the rounding.
            Scalar::F32 => return (value as f32).is_finite(),
            Scalar::F64 => return true,
        };
        value.fract() == 0.0 && (low..=high).contains(&value)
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
                if elements.iter().any(|e| e.name == *element) {
                    return Err(parse_error(
                        name,
                        line,
                        format!("a second {element:?} element"),
                    ));
                }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::MeshData;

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

    const XYZ: &str = "property float x\nproperty float y\nproperty float z\n";

    #[test]
    fn counts_past_what_the_body_holds_are_refused_before_allocating() {
        for count in ["4294967295", "18446744073709551615"] {
            for format in ["ascii", "binary_little_endian"] {
                let text = format!(
                    "ply\nformat {format} 1.0\nelement vertex {count}\n{XYZ}end_header\n0 0 0\n"
                );
                let error = parse_ply(text.as_bytes(), "c.ply").unwrap_err().to_string();
                assert!(error.contains("declares"), "{error}");
            }
        }
        let text = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
                    property float z\nelement empty 1000000000000\nend_header\n0 0 0\n";
        assert!(parse_ply(text.as_bytes(), "e.ply").is_err());
    }

    #[test]
    fn ascii_values_must_fit_their_type_and_binary_normals_be_finite() {
        let text = format!(
            "ply\nformat ascii 1.0\nelement vertex 3\n{XYZ}property uchar red\n\
             element face 1\nproperty list uchar int vertex_indices\nend_header\n\
             0 0 0 75844\n1 0 0 0\n0 1 0 0\n3 0 1 2\n"
        );
        let error = parse_ply(text.as_bytes(), "t.ply").unwrap_err().to_string();
        assert!(
            error.starts_with("t.ply:11:") && error.contains("uchar"),
            "{error}"
        );
        // The extremes of float as a writer prints them round-trip exactly;
        // one step past them does not fit.
        let extremes = format!(
            "ply\nformat ascii 1.0\nelement vertex 1\n{XYZ}end_header\n{} {} {}\n",
            f32::MAX,
            f32::MIN,
            f32::MIN_POSITIVE
        );
        let mesh = parse_ply(extremes.as_bytes(), "x.ply").unwrap();
        assert_eq!(mesh.vertices[0], [f32::MAX, f32::MIN, f32::MIN_POSITIVE]);
        let past = format!("ply\nformat ascii 1.0\nelement vertex 1\n{XYZ}end_header\n1e39 0 0\n");
        let error = parse_ply(past.as_bytes(), "p.ply").unwrap_err().to_string();
        assert!(error.contains("does not fit"), "{error}");
        let mut mesh = sample();
        mesh.normals = Some(vec![[f32::NAN, 0.0, 1.0]; 4]);
        let bytes = write_ply(&mesh, PlyFormat::BinaryLittleEndian);
        let error = parse_ply(&bytes, "n.ply").unwrap_err().to_string();
        assert!(error.contains("normal"), "{error}");
    }

    #[test]
    fn a_byte_order_mark_is_skipped() {
        let mut bytes = b"\xEF\xBB\xBF".to_vec();
        bytes.extend(write_ply(&sample(), PlyFormat::Ascii));
        assert_eq!(parse_ply(&bytes, "b.ply").unwrap(), sample());
    }

    #[test]
    fn reports_bad_input() {
        let truncated = &write_ply(&sample(), PlyFormat::BinaryLittleEndian)[..300];
        assert!(parse_ply(truncated, "t.ply").is_err());
        let text = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n\
                    property float z\nend_header\n0 zero 0\n";
        let error = parse_ply(text.as_bytes(), "b.ply").unwrap_err().to_string();
        assert!(error.starts_with("b.ply:8:"), "{error}");
        let twice = format!(
            "ply\nformat ascii 1.0\nelement vertex 1\n{XYZ}property float nx\n\
             property float ny\nproperty float nz\nelement vertex 1\n{XYZ}end_header\n\
             0 0 0 0 0 1\n1 1 1\n"
        );
        let error = parse_ply(twice.as_bytes(), "d.ply")
            .unwrap_err()
            .to_string();
        assert!(error.contains("a second \"vertex\" element"), "{error}");
        let big_endian = "ply\nformat binary_big_endian 1.0\nend_header\n";
        assert!(parse_ply(big_endian.as_bytes(), "e.ply").is_err());
    }
}
