//! Point sets: nearest neighbours over a k-d tree, and connected components
//! of a mesh (shared vertices) or of a point cloud (occupied grid cells that
//! touch). These are what a raw scan needs before it can be registered:
//! point clouds have no faces to take closest points on, and scans carry
//! floating debris to be dropped.

use rayon::prelude::*;

use crate::error::{Error, Result, filled, product};

/// Points per leaf: small enough to prune well, large enough that the
/// tree stays shallow.
const LEAF: usize = 16;
const LEAF_AXIS: u8 = 3;

#[derive(Clone, Copy)]
struct Node {
    /// Range of `points` under this node.
    start: u32,
    end: u32,
    /// 0..3 split axis, or `LEAF_AXIS`.
    axis: u8,
    split: f32,
    left: u32,
    right: u32,
}

/// A k-d tree over a point set, built once and queried many times.
pub struct PointTree {
    /// The points, reordered so that every node holds a contiguous range.
    points: Vec<[f32; 3]>,
    /// The caller's index of each reordered point.
    order: Vec<u32>,
    nodes: Vec<Node>,
}

/// The `k` nearest points of each query, nearest first: indices into the
/// tree's points and Euclidean distances, both `(P * k)` row-major.
pub struct Neighbours {
    pub indices: Vec<u32>,
    pub distances: Vec<f32>,
}

fn squared_distance(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// The best `k` candidates so far, sorted by squared distance.
struct Best {
    k: usize,
    entries: Vec<(f32, u32)>,
}

impl Best {
    fn worst(&self) -> f32 {
        if self.entries.len() < self.k {
            f32::INFINITY
        } else {
            self.entries[self.k - 1].0
        }
    }

    fn offer(&mut self, distance: f32, index: u32) {
        if distance >= self.worst() {
            return;
        }
        let at = self.entries.partition_point(|&(d, _)| d <= distance);
        self.entries.insert(at, (distance, index));
        self.entries.truncate(self.k);
    }
}

impl PointTree {
    /// Build the tree; `points` must be non-empty and finite (checked by
    /// `mesh::points` at the binding).
    pub fn new(points: &[[f32; 3]]) -> Result<Self> {
        if points.is_empty() {
            return Err(Error::invalid("points: expected at least one point"));
        }
        if points.len() > u32::MAX as usize {
            return Err(Error::invalid("points: more than 2^32 - 1 points"));
        }
        let mut pairs: Vec<([f32; 3], u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| (*p, i as u32))
            .collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF + 1);
        build(&mut pairs, 0, &mut nodes);
        let (points, order) = pairs.into_iter().unzip();
        Ok(PointTree {
            points,
            order,
            nodes,
        })
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    fn search(&self, node: usize, query: &[f32; 3], best: &mut Best) {
        let node = self.nodes[node];
        if node.axis == LEAF_AXIS {
            for slot in node.start..node.end {
                let distance = squared_distance(query, &self.points[slot as usize]);
                best.offer(distance, slot);
            }
            return;
        }
        let difference = query[node.axis as usize] - node.split;
        let (near, far) = if difference < 0.0 {
            (node.left, node.right)
        } else {
            (node.right, node.left)
        };
        self.search(near as usize, query, best);
        if difference * difference < best.worst() {
            self.search(far as usize, query, best);
        }
    }

    /// The `k` nearest points of every query (in parallel); `k` is capped
    /// at the number of points.
    pub fn nearest(&self, queries: &[[f32; 3]], k: usize) -> Result<Neighbours> {
        if k == 0 {
            return Err(Error::invalid("k: expected at least 1"));
        }
        let k = k.min(self.points.len());
        let count = product(queries.len(), k, "nearest")?;
        let mut indices = filled(count, 0u32, "nearest indices")?;
        let mut distances = filled(count, 0f32, "nearest distances")?;
        indices
            .par_chunks_mut(k)
            .zip(distances.par_chunks_mut(k))
            .zip(queries.par_iter())
            .for_each(|((row_indices, row_distances), query)| {
                let mut best = Best {
                    k,
                    entries: Vec::with_capacity(k + 1),
                };
                self.search(0, query, &mut best);
                for (j, &(distance, slot)) in best.entries.iter().enumerate() {
                    row_indices[j] = self.order[slot as usize];
                    row_distances[j] = distance.sqrt();
                }
            });
        Ok(Neighbours { indices, distances })
    }
}

fn build(pairs: &mut [([f32; 3], u32)], offset: u32, nodes: &mut Vec<Node>) -> u32 {
    let here = nodes.len() as u32;
    let end = offset + pairs.len() as u32;
    nodes.push(Node {
        start: offset,
        end,
        axis: LEAF_AXIS,
        split: 0.0,
        left: 0,
        right: 0,
    });
    if pairs.len() <= LEAF {
        return here;
    }
    let mut lower = [f32::INFINITY; 3];
    let mut upper = [f32::NEG_INFINITY; 3];
    for (point, _) in pairs.iter() {
        for axis in 0..3 {
            lower[axis] = lower[axis].min(point[axis]);
            upper[axis] = upper[axis].max(point[axis]);
        }
    }
    let axis = (0..3)
        .max_by(|&a, &b| (upper[a] - lower[a]).total_cmp(&(upper[b] - lower[b])))
        .expect("three axes");
    if upper[axis] <= lower[axis] {
        return here; // all points coincide: one (large) leaf
    }
    let middle = pairs.len() / 2;
    pairs.select_nth_unstable_by(middle, |a, b| a.0[axis].total_cmp(&b.0[axis]));
    let split = pairs[middle].0[axis];
    let (left_pairs, right_pairs) = pairs.split_at_mut(middle);
    let left = build(left_pairs, offset, nodes);
    let right = build(right_pairs, offset + middle as u32, nodes);
    nodes[here as usize] = Node {
        start: offset,
        end,
        axis: axis as u8,
        split,
        left,
        right,
    };
    here
}

/// Union-find with path halving and union by size.
struct Sets {
    parent: Vec<u32>,
    size: Vec<u32>,
}

impl Sets {
    fn new(count: usize) -> Self {
        Sets {
            parent: (0..count as u32).collect(),
            size: vec![1; count],
        }
    }

    fn find(&mut self, mut item: u32) -> u32 {
        while self.parent[item as usize] != item {
            let grandparent = self.parent[self.parent[item as usize] as usize];
            self.parent[item as usize] = grandparent;
            item = grandparent;
        }
        item
    }

    fn union(&mut self, a: u32, b: u32) {
        let (mut a, mut b) = (self.find(a), self.find(b));
        if a == b {
            return;
        }
        if self.size[a as usize] < self.size[b as usize] {
            std::mem::swap(&mut a, &mut b);
        }
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
    }

    /// Component of every item, numbered 0.. in order of first appearance.
    fn labels(&mut self) -> Vec<u32> {
        let count = self.parent.len();
        let mut number = vec![u32::MAX; count];
        let mut next = 0;
        (0..count as u32)
            .map(|item| {
                let root = self.find(item) as usize;
                if number[root] == u32::MAX {
                    number[root] = next;
                    next += 1;
                }
                number[root]
            })
            .collect()
    }
}

/// Connected components of a mesh: vertices are joined by the faces they
/// share. One label per vertex (an unused vertex is a component of its own).
pub fn mesh_components(faces: &[[u32; 3]], vertex_count: usize) -> Vec<u32> {
    let mut sets = Sets::new(vertex_count);
    for face in faces {
        sets.union(face[0], face[1]);
        sets.union(face[1], face[2]);
    }
    sets.labels()
}

/// Connected components of a point cloud: points fall into cubic cells of
/// side `cell`, and occupied cells that touch (26-neighbourhood) are joined.
/// One label per point.
pub fn cloud_components(points: &[[f32; 3]], cell: f32) -> Result<Vec<u32>> {
    if !(cell.is_finite() && cell > 0.0) {
        return Err(Error::invalid(format!(
            "cell: expected a positive size, got {cell}"
        )));
    }
    let key = |point: &[f32; 3]| -> [i64; 3] {
        [
            (point[0] / cell).floor() as i64,
            (point[1] / cell).floor() as i64,
            (point[2] / cell).floor() as i64,
        ]
    };
    let mut cells: std::collections::HashMap<[i64; 3], u32> = std::collections::HashMap::new();
    let point_cells: Vec<u32> = points
        .iter()
        .map(|point| {
            let next = cells.len() as u32;
            *cells.entry(key(point)).or_insert(next)
        })
        .collect();
    let mut sets = Sets::new(cells.len());
    for (corner, &id) in &cells {
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let neighbour = [corner[0] + dx, corner[1] + dy, corner[2] + dz];
                    if let Some(&other) = cells.get(&neighbour) {
                        sets.union(id, other);
                    }
                }
            }
        }
    }
    let cell_labels = sets.labels();
    // Renumber by first appearance among the points, so labels do not
    // depend on the hash map's iteration order.
    let mut number = vec![u32::MAX; cell_labels.len()];
    let mut next = 0;
    Ok(point_cells
        .iter()
        .map(|&cell_id| {
            let label = cell_labels[cell_id as usize] as usize;
            if number[label] == u32::MAX {
                number[label] = next;
                next += 1;
            }
            number[label]
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scattered(count: usize, seed: u64) -> Vec<[f32; 3]> {
        // A small LCG: deterministic points without a dependency.
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 40) as f32) / (1u64 << 24) as f32
        };
        (0..count).map(|_| [next(), next(), next()]).collect()
    }

    #[test]
    fn nearest_matches_brute_force() {
        let points = scattered(2000, 1);
        let queries = scattered(300, 2);
        let tree = PointTree::new(&points).unwrap();
        let found = tree.nearest(&queries, 5).unwrap();
        for (row, query) in queries.iter().enumerate() {
            let mut all: Vec<(f32, u32)> = points
                .iter()
                .enumerate()
                .map(|(i, p)| (squared_distance(query, p), i as u32))
                .collect();
            all.sort_by(|a, b| a.0.total_cmp(&b.0));
            for (j, (expected, _)) in all.iter().take(5).enumerate() {
                assert!((found.distances[row * 5 + j] - expected.sqrt()).abs() < 1e-6);
            }
            assert_eq!(found.indices[row * 5], all[0].1);
        }
    }

    #[test]
    fn duplicate_points_and_k_above_count() {
        let points = vec![[1.0, 2.0, 3.0]; 40];
        let tree = PointTree::new(&points).unwrap();
        let found = tree.nearest(&[[1.0, 2.0, 4.0]], 50).unwrap();
        assert_eq!(found.indices.len(), 40);
        assert!(found.distances.iter().all(|&d| (d - 1.0).abs() < 1e-6));
        assert!(PointTree::new(&[]).is_err());
        assert!(tree.nearest(&[[0.0; 3]], 0).is_err());
    }

    #[test]
    fn components_of_meshes_and_clouds() {
        let faces = [[0, 1, 2], [2, 3, 0], [4, 5, 6]];
        assert_eq!(mesh_components(&faces, 8), vec![0, 0, 0, 0, 1, 1, 1, 2]);
        let points = [
            [0.0, 0.0, 0.0],
            [0.15, 0.0, 0.0],
            [1.0, 1.0, 1.0],
            [0.25, 0.05, 0.0],
        ];
        assert_eq!(cloud_components(&points, 0.1).unwrap(), vec![0, 0, 1, 0]);
        assert!(cloud_components(&points, 0.0).is_err());
    }
}
