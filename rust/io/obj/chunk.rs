//! One line-aligned piece of an OBJ file, parsed on its own: elements in
//! file order, face corners resolved as far as the piece alone allows.

use memchr::memchr;

/// Bytes per parallel chunk; small files parse as one chunk.
const CHUNK_BYTES: usize = 1 << 20;
/// Marks a corner without a texture or normal index.
const ABSENT: i32 = i32::MIN;

/// One parsed chunk. Face corners hold 0-based indices for absolute
/// references and chunk-relative ones for negative references, the latter
/// listed in `relative` (as positions into `corners`) to be shifted by the
/// element counts of the chunks before this one.
#[derive(Default)]
pub(super) struct Chunk {
    pub vertices: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub uvs: Vec<[f32; 2]>,
    /// Triangles, three corners each, each corner `[v, vt, vn]`.
    pub corners: Vec<[[i32; 3]; 3]>,
    pub relative: Vec<u32>,
    /// Scratch for the face being parsed: each corner with a bit per
    /// attribute that is relative.
    pub polygon: Vec<([i32; 3], u8)>,
    pub every_face_has_uv: bool,
    pub every_face_has_normal: bool,
}

/// Element counts of the whole file, when known; the single-chunk slow path
/// uses them to report an out-of-range index at its line.
#[derive(Clone, Copy)]
pub(super) struct Totals {
    pub vertices: usize,
    pub uvs: usize,
    pub normals: usize,
}

pub(super) struct ParseError {
    pub line: usize,
    pub message: String,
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

pub(super) fn parse_chunk(
    bytes: &[u8],
    totals: Option<Totals>,
) -> std::result::Result<Chunk, ParseError> {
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
pub(super) fn split_lines(bytes: &[u8]) -> Vec<&[u8]> {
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
