//! How the tree is built: the per-triangle record the traversal reads, the
//! obvhs build settings, and the split of large meshes into two halves built
//! in parallel.

use glam::{Vec3A, Vec4};
use obvhs::BvhBuildParams;

/// One triangle as the traversal reads it: 64 bytes, one cache line.
pub(super) struct LeafTriangle {
    pub corners: [Vec3A; 3],
    /// Unit normal and, in `w`, how far the corners stray from the plane
    /// through corner a with that normal (rounding; large for slivers whose
    /// normal is noise), so `|(p - a) · n| - w` is a true lower bound on the
    /// distance from `p` to the triangle.
    pub plane: Vec4,
}

impl LeafTriangle {
    pub fn new(a: Vec3A, b: Vec3A, c: Vec3A) -> Self {
        let normal = (b - a).cross(c - a).normalize_or_zero();
        let slack = if normal == Vec3A::ZERO {
            f32::INFINITY
        } else {
            // Twice the measured stray, for the rounding of the bound itself.
            2.0 * (b - a).dot(normal).abs().max((c - a).dot(normal).abs())
                + 4.0 * f32::EPSILON * (b - a).length().max((c - a).length())
        };
        LeafTriangle {
            corners: [a, b, c],
            plane: normal.extend(slack),
        }
    }
}

/// From this many faces up, the BVH is built as two halves in parallel.
pub(super) const SPLIT_BUILD_FACES: usize = 4096;

/// Face ids cut into two halves at the median face centroid along the axis
/// where the centroids spread widest.
pub(super) fn split_in_two(faces: &[[u32; 3]], vertices: &[Vec3A]) -> Vec<Vec<u32>> {
    let centroids: Vec<Vec3A> = faces
        .iter()
        .map(|f| vertices[f[0] as usize] + vertices[f[1] as usize] + vertices[f[2] as usize])
        .collect();
    let (low, high) = centroids.iter().fold(
        (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY)),
        |(low, high), &c| (low.min(c), high.max(c)),
    );
    let spread = high - low;
    let axis = if spread.x >= spread.y && spread.x >= spread.z {
        0
    } else if spread.y >= spread.z {
        1
    } else {
        2
    };
    let mut ids: Vec<u32> = (0..faces.len() as u32).collect();
    let middle = ids.len() / 2;
    ids.select_nth_unstable_by(middle, |&a, &b| {
        centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
    });
    let upper = ids.split_off(middle);
    vec![ids, upper]
}

/// Build settings, chosen by measurement (benches/kernels.rs) on body-sized
/// meshes where one build serves a few thousand queries: the cheapest PLOC
/// build with leaves of up to four triangles beat the slower, tighter presets
/// on build plus query time, because the wide traversal forgives a looser tree.
pub(super) fn build_params() -> BvhBuildParams {
    BvhBuildParams {
        max_prims_per_leaf: 4,
        collapse_traversal_cost: 1.0,
        ..BvhBuildParams::fastest_build()
    }
}
