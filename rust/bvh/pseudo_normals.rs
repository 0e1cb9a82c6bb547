//! Angle-weighted pseudo-normals for inside/outside tests on the closest
//! feature of a triangle mesh.

use glam::Vec3A;

/// Angle-weighted pseudo-normals (Bærentzen & Aanæs 2005): the sign of
/// `(p - q) · n` is the inside/outside test for the closest point `q` whatever
/// feature (face, edge or corner) `q` lies on, for a closed manifold mesh.
pub(super) struct PseudoNormals {
    pub face: Vec<Vec3A>,
    /// Indexed by `3 * face + edge`, edge `e` joining corners `e` and `e + 1`.
    pub edge: Vec<Vec3A>,
    pub vertex: Vec<Vec3A>,
}

pub(super) fn compute(vertices: &[Vec3A], faces: &[[u32; 3]]) -> PseudoNormals {
    let corner = |f: &[u32; 3], i: usize| vertices[f[i] as usize];
    let face: Vec<Vec3A> = faces
        .iter()
        .map(|f| {
            (corner(f, 1) - corner(f, 0))
                .cross(corner(f, 2) - corner(f, 0))
                .normalize_or_zero()
        })
        .collect();
    let mut vertex = vec![Vec3A::ZERO; vertices.len()];
    for (f, n) in faces.iter().zip(&face) {
        for i in 0..3 {
            let here = corner(f, i);
            let to_next = (corner(f, (i + 1) % 3) - here).normalize_or_zero();
            let to_previous = (corner(f, (i + 2) % 3) - here).normalize_or_zero();
            let angle = to_next.dot(to_previous).clamp(-1.0, 1.0).acos();
            vertex[f[i] as usize] += *n * angle;
        }
    }
    // Sum the normals of all faces that share an undirected edge by sorting
    // (edge key, slot) pairs; a hash map would be slower at these sizes.
    let mut keyed: Vec<(u64, u32)> = Vec::with_capacity(3 * faces.len());
    for (fi, f) in faces.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (f[e], f[(e + 1) % 3]);
            let key = ((a.min(b) as u64) << 32) | a.max(b) as u64;
            keyed.push((key, (3 * fi + e) as u32));
        }
    }
    keyed.sort_unstable();
    let mut edge = vec![Vec3A::ZERO; 3 * faces.len()];
    for group in keyed.chunk_by(|x, y| x.0 == y.0) {
        let sum: Vec3A = group.iter().map(|&(_, slot)| face[slot as usize / 3]).sum();
        for &(_, slot) in group {
            edge[slot as usize] = sum;
        }
    }
    PseudoNormals { face, edge, vertex }
}
