//! Borrowed views of flat vertex and face buffers, checked once at the entry of
//! every kernel so the kernels themselves can index without bounds surprises.

use crate::error::{Error, Result};

/// The largest coordinate magnitude the kernels accept: differences of two
/// coordinates then stay below 2e18, and their squares (the distances the
/// kernels compare) below float32's 3.4e38.
pub const COORDINATE_LIMIT: f32 = 1e18;

/// View a flat `(V * 3)` buffer as points for a kernel that measures
/// distances: finite and within `COORDINATE_LIMIT` (reported with the row so
/// a user can find it).
pub fn points<'a>(flat: &'a [f32], what: &str) -> Result<&'a [[f32; 3]]> {
    let rows = finite_points(flat, what)?;
    if let Some(position) = flat.iter().position(|x| x.abs() > COORDINATE_LIMIT) {
        return Err(Error::invalid(format!(
            "{what}: row {} has a coordinate of {:e}, beyond the +-1e18 the kernels \
             measure (squared distances would overflow float32)",
            position / 3,
            flat[position]
        )));
    }
    Ok(rows)
}

/// View a flat `(V * 3)` buffer as points, rejecting a ragged length and any
/// non-finite coordinate (what a file may store).
pub fn finite_points<'a>(flat: &'a [f32], what: &str) -> Result<&'a [[f32; 3]]> {
    if !flat.len().is_multiple_of(3) {
        return Err(Error::invalid(format!(
            "{what}: expected a multiple of 3 coordinates, got {}",
            flat.len()
        )));
    }
    if let Some(position) = flat.iter().position(|x| !x.is_finite()) {
        return Err(Error::invalid(format!(
            "{what}: row {} has a non-finite coordinate ({})",
            position / 3,
            flat[position]
        )));
    }
    Ok(as_rows(flat))
}

/// View a flat `(F * 3)` buffer of vertex indices as triangles, rejecting
/// indices that are negative or not below `vertex_count`.
pub fn triangles(flat: &[i32], vertex_count: usize) -> Result<&[[u32; 3]]> {
    if !flat.len().is_multiple_of(3) {
        return Err(Error::invalid(format!(
            "faces: expected a multiple of 3 indices, got {}",
            flat.len()
        )));
    }
    if let Some(position) = flat
        .iter()
        .position(|&index| index < 0 || index as usize >= vertex_count)
    {
        return Err(Error::invalid(format!(
            "faces: row {} has vertex index {}, expected 0 <= index < {vertex_count}",
            position / 3,
            flat[position]
        )));
    }
    // SAFETY: every element is non-negative, so its bits read the same as u32,
    // and `[u32; 3]` has the size and alignment of three consecutive u32.
    let unsigned = unsafe { std::slice::from_raw_parts(flat.as_ptr().cast::<u32>(), flat.len()) };
    Ok(as_rows(unsigned))
}

/// Reject an empty set of faces for kernels that need a surface.
pub fn require_faces(faces: &[[u32; 3]]) -> Result<()> {
    if faces.is_empty() {
        return Err(Error::invalid("the mesh has no faces"));
    }
    Ok(())
}

/// Reinterpret a flat slice as rows of `N` (the caller checked the length).
pub fn as_rows<T, const N: usize>(flat: &[T]) -> &[[T; N]] {
    debug_assert_eq!(flat.len() % N, 0);
    // SAFETY: `[T; N]` is laid out as N consecutive T with T's alignment.
    unsafe { std::slice::from_raw_parts(flat.as_ptr().cast::<[T; N]>(), flat.len() / N) }
}

/// Flatten rows back into one slice (no copy).
pub fn flatten<T, const N: usize>(rows: &[[T; N]]) -> &[T] {
    // SAFETY: as in `as_rows`, the other way round.
    unsafe { std::slice::from_raw_parts(rows.as_ptr().cast::<T>(), rows.len() * N) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_reject_ragged_and_non_finite() {
        assert!(points(&[0.0, 1.0], "v").is_err());
        let message = points(&[0.0, 1.0, 2.0, 3.0, f32::NAN, 5.0], "v")
            .unwrap_err()
            .to_string();
        assert!(message.contains("row 1"), "{message}");
        assert_eq!(points(&[0.0, 1.0, 2.0], "v").unwrap(), &[[0.0, 1.0, 2.0]]);
        assert!(points(&[0.0, 2e18, 0.0], "v").is_err());
    }

    #[test]
    fn triangles_reject_out_of_range() {
        assert!(triangles(&[0, 1, 3], 3).is_err());
        assert!(triangles(&[0, -1, 2], 3).is_err());
        assert_eq!(triangles(&[0, 1, 2], 3).unwrap(), &[[0, 1, 2]]);
    }
}
