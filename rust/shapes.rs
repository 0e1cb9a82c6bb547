//! Procedural meshes for tests, benchmarks and the kernel showcase.

use crate::error::{Error, Result, product, with_capacity};

/// Vertices and triangles.
pub type Mesh = (Vec<[f32; 3]>, Vec<[u32; 3]>);

/// A closed, outward-oriented UV sphere: `rings` latitude rings between the
/// poles, `segments` vertices per ring. `rings * segments + 2` vertices and
/// `2 * rings * segments` triangles; rings = 84, segments = 82 gives SMPL's
/// 6,890 vertices and 13,776 faces. Counts past what int32 face indices
/// address are `Invalid`, more than memory holds `TooLarge`.
pub fn uv_sphere(rings: usize, segments: usize, radius: f32) -> Result<Mesh> {
    if rings < 1 || segments < 3 {
        return Err(Error::invalid(format!(
            "uv_sphere needs rings >= 1 and segments >= 3, got {rings}, {segments}"
        )));
    }
    let ring_vertices = product(rings, segments, "uv_sphere")?;
    if ring_vertices > i32::MAX as usize - 2 {
        return Err(Error::invalid(format!(
            "uv_sphere: {rings} x {segments} rings of vertices is more than int32 face indices \
             address ({} vertices at most)",
            i32::MAX
        )));
    }
    let mut vertices = with_capacity(ring_vertices + 2, "uv_sphere vertices")?;
    vertices.push([0.0, 0.0, radius]);
    for i in 0..rings {
        let polar = std::f64::consts::PI * (i + 1) as f64 / (rings + 1) as f64;
        for j in 0..segments {
            let azimuth = std::f64::consts::TAU * j as f64 / segments as f64;
            vertices.push([
                (radius as f64 * polar.sin() * azimuth.cos()) as f32,
                (radius as f64 * polar.sin() * azimuth.sin()) as f32,
                (radius as f64 * polar.cos()) as f32,
            ]);
        }
    }
    let south = vertices.len() as u32;
    vertices.push([0.0, 0.0, -radius]);
    let ring_vertex = |i: usize, j: usize| (1 + i * segments + j % segments) as u32;
    let mut faces = with_capacity(2 * ring_vertices, "uv_sphere faces")?;
    for j in 0..segments {
        faces.push([0, ring_vertex(0, j), ring_vertex(0, j + 1)]);
    }
    for i in 0..rings - 1 {
        for j in 0..segments {
            let (a, b) = (ring_vertex(i, j), ring_vertex(i + 1, j));
            let (c, d) = (ring_vertex(i + 1, j + 1), ring_vertex(i, j + 1));
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
    }
    for j in 0..segments {
        faces.push([
            south,
            ring_vertex(rings - 1, j + 1),
            ring_vertex(rings - 1, j),
        ]);
    }
    Ok((vertices, faces))
}

/// SplitMix64: a tiny, well-mixed generator so shapes are reproducible
/// without a random-number dependency.
struct SplitMix(u64);

impl SplitMix {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A closed, body-sized surface for benchmarks: a UV sphere stretched to
/// 1.7 m tall and 0.36 x 0.24 m across, with twelve smooth random bumps (from
/// `seed`) so the BVH is not trivially regular. Same counts as `uv_sphere`.
pub fn body_like(rings: usize, segments: usize, seed: u64) -> Result<Mesh> {
    let (mut vertices, faces) = uv_sphere(rings, segments, 1.0)?;
    let mut random = SplitMix(seed);
    let bumps: Vec<([f64; 3], f64)> = (0..12)
        .map(|_| {
            // A uniformly random direction and a height in [-0.08, 0.15].
            let z = 2.0 * random.next_f64() - 1.0;
            let azimuth = std::f64::consts::TAU * random.next_f64();
            let r = (1.0 - z * z).sqrt();
            let height = -0.08 + 0.23 * random.next_f64();
            ([r * azimuth.cos(), r * azimuth.sin(), z], height)
        })
        .collect();
    for v in &mut vertices {
        let p = v.map(f64::from);
        let length = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
        let direction = p.map(|x| x / length);
        let bump: f64 = bumps
            .iter()
            .map(|(centre, height)| {
                let d2: f64 = (0..3).map(|c| (direction[c] - centre[c]).powi(2)).sum();
                height * (-8.0 * d2).exp()
            })
            .sum();
        let scale = [0.18, 0.12, 0.85];
        *v = [0, 1, 2].map(|c| (p[c] * (1.0 + bump) * scale[c]) as f32);
    }
    Ok((vertices, faces))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smpl_sized_sphere_has_smpl_counts() {
        let (vertices, faces) = uv_sphere(84, 82, 1.0).unwrap();
        assert_eq!((vertices.len(), faces.len()), (6890, 13776));
    }

    #[test]
    fn sizes_past_int32_or_memory_are_errors() {
        assert!(matches!(
            uv_sphere(100_000, 100_000, 1.0),
            Err(Error::Invalid(_))
        ));
        assert!(matches!(
            uv_sphere(1 << 40, 1 << 40, 1.0),
            Err(Error::TooLarge(_))
        ));
        assert!(matches!(
            body_like(1 << 40, 1 << 40, 0),
            Err(Error::TooLarge(_))
        ));
        assert!(uv_sphere(0, 8, 1.0).is_err());
    }
}
