//! Closest point and signed distance on a triangle mesh, over an `obvhs` BVH.
//!
//! obvhs 0.3 only ships ray and box traversals, so the nearest-point query is
//! written here over `Bvh2::nodes`: descend into the nearer child first and
//! skip every node whose box is farther than the best hit so far.

mod build;
mod pseudo_normals;
mod wide;

use std::sync::OnceLock;
use std::time::Duration;

use glam::Vec3A;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::triangle::Triangle;
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::mesh;
use crate::triangle::{Feature, closest_point};
use build::{LeafTriangle, SPLIT_BUILD_FACES, build_params, split_in_two};
use pseudo_normals::PseudoNormals;
use wide::{Child, Leaf, WideBvh};

/// Queries per rayon task: large enough to amortise scheduling, small enough
/// to balance two cores on a few thousand points.
const QUERY_CHUNK: usize = 256;

#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub point: Vec3A,
    pub distance_squared: f32,
    pub face: u32,
    pub barycentric: [f32; 3],
    pub feature: Feature,
}

/// Results of many queries, one row per query point.
#[derive(Clone, Debug, Default)]
pub struct ClosestPoints {
    pub points: Vec<[f32; 3]>,
    pub distances: Vec<f32>,
    pub face_ids: Vec<i32>,
    pub barycentric: Vec<[f32; 3]>,
}

impl ClosestPoints {
    pub fn zeroed(count: usize) -> Self {
        ClosestPoints {
            points: vec![[0.0; 3]; count],
            distances: vec![0.0; count],
            face_ids: vec![0; count],
            barycentric: vec![[0.0; 3]; count],
        }
    }
}

pub struct MeshBvh {
    wide: WideBvh,
    /// Original face index of each triangle in leaf order.
    face_of_slot: Vec<u32>,
    /// Triangles in BVH leaf order, so a leaf reads one contiguous run.
    triangles: Vec<LeafTriangle>,
    vertices: Vec<Vec3A>,
    faces: Vec<[u32; 3]>,
    pseudo_normals: OnceLock<PseudoNormals>,
}

impl MeshBvh {
    pub fn new(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Result<Self> {
        mesh::require_faces(faces)?;
        if let Some(row) = faces
            .iter()
            .position(|f| f.iter().any(|&i| i as usize >= vertices.len()))
        {
            return Err(Error::invalid(format!(
                "faces: row {row} indexes past the {} vertices",
                vertices.len()
            )));
        }
        let vertices: Vec<Vec3A> = vertices.iter().map(|&v| Vec3A::from_array(v)).collect();
        let triangle = |f: &[u32; 3]| Triangle {
            v0: vertices[f[0] as usize],
            v1: vertices[f[1] as usize],
            v2: vertices[f[2] as usize],
        };
        // Large meshes are cut in two along the longest axis of the face
        // centroids and the halves built on two cores; the wide root joins
        // them. (obvhs's own parallel build was slower at these sizes.)
        let groups: Vec<Vec<u32>> = if faces.len() >= SPLIT_BUILD_FACES {
            split_in_two(faces, &vertices)
        } else {
            vec![(0..faces.len() as u32).collect()]
        };
        let trees: Vec<(Bvh2, Vec<u32>)> = groups
            .into_par_iter()
            .map(|group| {
                let triangles: Vec<Triangle> = group
                    .iter()
                    .map(|&f| triangle(&faces[f as usize]))
                    .collect();
                let bvh = build_bvh2(&triangles, build_params(), &mut Duration::default());
                // Leaf order of this tree, as original face ids.
                let order = bvh
                    .primitive_indices
                    .iter()
                    .map(|&i| group[i as usize])
                    .collect();
                (bvh, order)
            })
            .collect();
        let mut face_of_slot = Vec::with_capacity(faces.len());
        let mut forest = Vec::with_capacity(trees.len());
        for (bvh, order) in &trees {
            forest.push((bvh, face_of_slot.len() as u32));
            face_of_slot.extend_from_slice(order);
        }
        let wide = WideBvh::from_forest(&forest);
        let triangles = face_of_slot
            .iter()
            .map(|&f| {
                let t = triangle(&faces[f as usize]);
                LeafTriangle::new(t.v0, t.v1, t.v2)
            })
            .collect();
        Ok(MeshBvh {
            wide,
            face_of_slot,
            triangles,
            vertices,
            faces: faces.to_vec(),
            pseudo_normals: OnceLock::new(),
        })
    }

    pub fn face_count(&self) -> usize {
        self.faces.len()
    }

    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    /// The closest point on the mesh to `p`. `stack` is scratch space reused
    /// across queries to keep allocation out of the hot loop.
    pub fn closest(&self, p: Vec3A, stack: &mut Vec<(f32, u32)>) -> Hit {
        let mut best = Hit {
            point: Vec3A::ZERO,
            distance_squared: f32::INFINITY,
            face: 0,
            barycentric: [1.0, 0.0, 0.0],
            feature: Feature::Vertex(0),
        };
        stack.clear();
        let mut children = [(0.0f32, 0u32); 4];
        let mut current = Some(0u32);
        while let Some(node) = current.take() {
            let count = self
                .wide
                .visit(node, p, best.distance_squared, &mut children);
            // Leaves nearest first (each tightens the bound for the rest),
            // then descend into the nearest inner child and stack the others.
            let mut inner = [(0.0f32, 0u32); 4];
            let mut inner_count = 0;
            for &(distance, reference) in &children[..count] {
                if distance >= best.distance_squared {
                    break;
                }
                match self.wide.child(reference) {
                    Child::Leaf(leaf) => self.test_leaf(p, leaf, &mut best),
                    Child::Node(index) => {
                        inner[inner_count] = (distance, index);
                        inner_count += 1;
                    }
                }
            }
            for &entry in inner[..inner_count].iter().skip(1).rev() {
                if entry.0 < best.distance_squared {
                    stack.push(entry);
                }
            }
            if inner_count > 0 && inner[0].0 < best.distance_squared {
                current = Some(inner[0].1);
                continue;
            }
            // Pop the next node that can still beat the best hit.
            while let Some((distance, index)) = stack.pop() {
                if distance < best.distance_squared {
                    current = Some(index);
                    break;
                }
            }
        }
        best
    }

    #[inline(always)]
    fn test_leaf(&self, p: Vec3A, leaf: Leaf, best: &mut Hit) {
        let first = leaf.first as usize;
        for slot in first..first + leaf.count as usize {
            let triangle = &self.triangles[slot];
            let [a, b, c] = triangle.corners;
            // The distance to the triangle's plane bounds the distance to the
            // triangle and costs one dot product.
            let bound =
                (p - a).dot(Vec3A::from(triangle.plane.truncate())).abs() - triangle.plane.w;
            if bound > 0.0 && bound * bound >= best.distance_squared {
                continue;
            }
            let hit = closest_point(p, a, b, c);
            let distance_squared = (p - hit.point).length_squared();
            if distance_squared < best.distance_squared {
                *best = Hit {
                    point: hit.point,
                    distance_squared,
                    face: self.face_of_slot[slot],
                    barycentric: hit.barycentric,
                    feature: hit.feature,
                };
            }
        }
    }

    /// Closest points for many queries, in parallel.
    pub fn closest_points(&self, points: &[[f32; 3]]) -> ClosestPoints {
        let mut out = ClosestPoints::zeroed(points.len());
        self.closest_points_into(points, &mut out.as_slices());
        out
    }

    /// Hits for all `points`, in parallel, in input order.
    fn hits(&self, points: &[[f32; 3]]) -> Vec<Hit> {
        points
            .par_chunks(QUERY_CHUNK)
            .flat_map_iter(|chunk| {
                let mut stack = Vec::with_capacity(64);
                chunk
                    .iter()
                    .map(|q| self.closest(Vec3A::from_array(*q), &mut stack))
                    .collect::<Vec<_>>()
            })
            .collect()
    }

    fn closest_points_into(&self, points: &[[f32; 3]], out: &mut ClosestSlices<'_>) {
        let hits = self.hits(points);
        for (i, hit) in hits.iter().enumerate() {
            out.points[i] = hit.point.to_array();
            out.distances[i] = hit.distance_squared.sqrt();
            out.face_ids[i] = hit.face as i32;
            out.barycentric[i] = hit.barycentric;
        }
    }

    /// Signed distance to the surface: negative inside a closed, consistently
    /// oriented (outward normals) mesh. On an open mesh the sign says which
    /// side of the nearest feature a point is on.
    pub fn signed_distances(&self, points: &[[f32; 3]]) -> Vec<f32> {
        let normals = self
            .pseudo_normals
            .get_or_init(|| pseudo_normals::compute(&self.vertices, &self.faces));
        self.hits(points)
            .iter()
            .zip(points)
            .map(|(hit, q)| {
                let face = hit.face as usize;
                let normal = match hit.feature {
                    Feature::Face => normals.face[face],
                    Feature::Edge(e) => normals.edge[3 * face + e as usize],
                    Feature::Vertex(c) => normals.vertex[self.faces[face][c as usize] as usize],
                };
                let magnitude = hit.distance_squared.sqrt();
                if (Vec3A::from_array(*q) - hit.point).dot(normal) < 0.0 {
                    -magnitude
                } else {
                    magnitude
                }
            })
            .collect()
    }
}

/// Mutable views of a `ClosestPoints`, so batched queries can write each
/// mesh's rows in place.
pub struct ClosestSlices<'a> {
    pub points: &'a mut [[f32; 3]],
    pub distances: &'a mut [f32],
    pub face_ids: &'a mut [i32],
    pub barycentric: &'a mut [[f32; 3]],
}

impl ClosestPoints {
    pub fn as_slices(&mut self) -> ClosestSlices<'_> {
        ClosestSlices {
            points: &mut self.points,
            distances: &mut self.distances,
            face_ids: &mut self.face_ids,
            barycentric: &mut self.barycentric,
        }
    }
}

/// Closest points for `batch` meshes that share one face array:
/// `vertices` holds `batch` meshes of equal vertex count, `points` holds
/// `batch` equal-sized query sets, query set `b` against mesh `b`.
pub fn closest_points_batched(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    points: &[[f32; 3]],
    batch: usize,
) -> Result<ClosestPoints> {
    let (vertex_count, point_count) = batch_sizes(vertices.len(), points.len(), batch)?;
    let mut out = ClosestPoints::zeroed(points.len());
    let slices = out.as_slices();
    vertices
        .par_chunks(vertex_count.max(1))
        .zip(points.par_chunks(point_count.max(1)))
        .zip(slices.points.par_chunks_mut(point_count.max(1)))
        .zip(slices.distances.par_chunks_mut(point_count.max(1)))
        .zip(slices.face_ids.par_chunks_mut(point_count.max(1)))
        .zip(slices.barycentric.par_chunks_mut(point_count.max(1)))
        .try_for_each(
            |(((((mesh_vertices, queries), closest), distances), face_ids), barycentric)| {
                let bvh = MeshBvh::new(mesh_vertices, faces)?;
                bvh.closest_points_into(
                    queries,
                    &mut ClosestSlices {
                        points: closest,
                        distances,
                        face_ids,
                        barycentric,
                    },
                );
                Ok(())
            },
        )?;
    Ok(out)
}

/// Signed distances for `batch` meshes sharing one face array (layout as in
/// [`closest_points_batched`]).
pub fn signed_distances_batched(
    vertices: &[[f32; 3]],
    faces: &[[u32; 3]],
    points: &[[f32; 3]],
    batch: usize,
) -> Result<Vec<f32>> {
    let (vertex_count, point_count) = batch_sizes(vertices.len(), points.len(), batch)?;
    let mut out = vec![0.0f32; points.len()];
    vertices
        .par_chunks(vertex_count.max(1))
        .zip(points.par_chunks(point_count.max(1)))
        .zip(out.par_chunks_mut(point_count.max(1)))
        .try_for_each(|((mesh_vertices, queries), distances)| {
            let bvh = MeshBvh::new(mesh_vertices, faces)?;
            distances.copy_from_slice(&bvh.signed_distances(queries));
            Ok(())
        })?;
    Ok(out)
}

fn batch_sizes(vertex_rows: usize, point_rows: usize, batch: usize) -> Result<(usize, usize)> {
    if batch == 0 {
        return Err(Error::invalid("batch: expected at least one mesh"));
    }
    if !vertex_rows.is_multiple_of(batch) || !point_rows.is_multiple_of(batch) {
        return Err(Error::invalid(format!(
            "batch of {batch}: {vertex_rows} vertex rows and {point_rows} point rows do not split evenly"
        )));
    }
    Ok((vertex_rows / batch, point_rows / batch))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes::uv_sphere;

    fn brute_force(vertices: &[[f32; 3]], faces: &[[u32; 3]], p: Vec3A) -> f32 {
        faces
            .iter()
            .map(|f| {
                let corner = |i: usize| Vec3A::from_array(vertices[f[i] as usize]);
                let hit = closest_point(p, corner(0), corner(1), corner(2));
                (p - hit.point).length()
            })
            .fold(f32::INFINITY, f32::min)
    }

    #[test]
    fn closest_matches_brute_force_on_a_sphere() {
        let (vertices, faces) = uv_sphere(12, 16, 1.0).unwrap();
        let bvh = MeshBvh::new(&vertices, &faces).unwrap();
        let queries: Vec<[f32; 3]> = (0..200)
            .map(|i| {
                let t = i as f32 * 0.37;
                let r = 0.3 + (i % 7) as f32 * 0.25;
                [
                    r * t.cos() * t.sin(),
                    r * t.sin() * 0.8,
                    r * (t * 1.3).cos(),
                ]
            })
            .collect();
        let result = bvh.closest_points(&queries);
        for (i, q) in queries.iter().enumerate() {
            let reference = brute_force(&vertices, &faces, Vec3A::from_array(*q));
            assert!((result.distances[i] - reference).abs() < 1e-5);
        }
    }

    #[test]
    fn signed_distance_is_negative_inside_a_sphere() {
        let (vertices, faces) = uv_sphere(24, 32, 1.0).unwrap();
        let bvh = MeshBvh::new(&vertices, &faces).unwrap();
        let inside = bvh.signed_distances(&[[0.0, 0.0, 0.0], [0.0, 0.0, 0.9], [0.5, 0.0, 0.0]]);
        assert!(inside.iter().all(|&d| d < 0.0), "{inside:?}");
        // Points straight out from a pole hit a vertex feature, the hardest case.
        let outside = bvh.signed_distances(&[[0.0, 0.0, 1.5], [0.0, 0.0, -1.2], [2.0, 0.1, 0.0]]);
        assert!(outside.iter().all(|&d| d > 0.0), "{outside:?}");
    }

    #[test]
    fn slivers_are_never_pruned_by_their_noisy_plane() {
        // Four triangles, one of them collinear (a hypothesis-found case):
        // its normal is rounding noise, so its plane bounds nothing.
        let vertices = [
            [-0.17892869, -0.33157507, -0.51855147],
            [-0.04150634, 0.10349115, 0.14938098],
            [-0.57433176, 0.60286844, -0.39824477],
            [0.72669256, -0.82366025, -0.07602247],
            [-0.40799725, 0.81196225, 0.52828956],
            [-0.7760333, 0.67926633, 0.71292055],
            [0.19733553, 0.52121687, -0.69752055],
            [0.9757788, 0.27835092, -0.08340239],
            [0.55528057, -0.24528664, 0.7377638],
            [-0.6805452, -0.7364938, 0.33170143],
            // The midpoint of the two above, up to rounding.
            [-0.06263232, -0.49089023, 0.53473264],
        ];
        let faces = [[6, 2, 5], [1, 7, 5], [3, 4, 0], [8, 9, 10]];
        let p = Vec3A::new(-1.2808021, -0.884_385_2, 0.8309293);
        let bvh = MeshBvh::new(&vertices, &faces).unwrap();
        let hit = bvh.closest(p, &mut Vec::new());
        assert!((hit.distance_squared.sqrt() - brute_force(&vertices, &faces, p)).abs() < 1e-6);
    }

    #[test]
    fn rejects_empty_meshes() {
        assert!(MeshBvh::new(&[[0.0; 3]], &[]).is_err());
    }
}
