//! The mesh as a graph of its edges: unique edges, multi-source Dijkstra
//! geodesics and the K geodesically nearest vertices of each anchor
//! (ParserNet's neighbourhoods `𝒩_i` and the body loss's geodesic weights).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rayon::prelude::*;

use crate::error::{Error, Result};

/// Unique undirected edges `(i, j)` with `i < j`, sorted; degenerate face
/// corners (`i == j`) produce no edge.
pub fn mesh_edges(faces: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut edges: Vec<[u32; 2]> = faces
        .iter()
        .flat_map(|f| [[f[0], f[1]], [f[1], f[2]], [f[2], f[0]]])
        .filter(|[a, b]| a != b)
        .map(|[a, b]| [a.min(b), a.max(b)])
        .collect();
    edges.par_sort_unstable();
    edges.dedup();
    edges
}

/// Compressed adjacency with Euclidean edge lengths (f64, to match scipy).
pub struct Adjacency {
    offsets: Vec<usize>,
    neighbours: Vec<u32>,
    lengths: Vec<f64>,
}

impl Adjacency {
    pub fn new(vertices: &[[f32; 3]], faces: &[[u32; 3]]) -> Self {
        let edges = mesh_edges(faces);
        let mut degree = vec![0usize; vertices.len() + 1];
        for &[a, b] in &edges {
            degree[a as usize + 1] += 1;
            degree[b as usize + 1] += 1;
        }
        for i in 0..vertices.len() {
            degree[i + 1] += degree[i];
        }
        let offsets = degree;
        let mut fill = offsets.clone();
        let mut neighbours = vec![0u32; 2 * edges.len()];
        let mut lengths = vec![0f64; 2 * edges.len()];
        for &[a, b] in &edges {
            let (pa, pb) = (vertices[a as usize], vertices[b as usize]);
            let length = (0..3)
                .map(|c| (pa[c] as f64 - pb[c] as f64).powi(2))
                .sum::<f64>()
                .sqrt();
            for (from, to) in [(a, b), (b, a)] {
                let slot = &mut fill[from as usize];
                neighbours[*slot] = to;
                lengths[*slot] = length;
                *slot += 1;
            }
        }
        Adjacency {
            offsets,
            neighbours,
            lengths,
        }
    }

    pub fn vertex_count(&self) -> usize {
        self.offsets.len() - 1
    }

    fn neighbours(&self, v: u32) -> impl Iterator<Item = (u32, f64)> + '_ {
        let range = self.offsets[v as usize]..self.offsets[v as usize + 1];
        self.neighbours[range.clone()]
            .iter()
            .copied()
            .zip(self.lengths[range].iter().copied())
    }
}

/// A heap entry ordered so `BinaryHeap` pops the smallest distance first,
/// ties broken by the smaller vertex index (a deterministic order).
#[derive(Clone, Copy, PartialEq)]
struct Candidate {
    distance: f64,
    vertex: u32,
}

impl Eq for Candidate {}

impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .distance
            .total_cmp(&self.distance)
            .then_with(|| other.vertex.cmp(&self.vertex))
    }
}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

fn check_vertex(what: &str, index: i64, vertex_count: usize) -> Result<u32> {
    if index < 0 || index as usize >= vertex_count {
        return Err(Error::invalid(format!(
            "{what}: vertex {index} is not in the mesh (0 <= index < {vertex_count})"
        )));
    }
    Ok(index as u32)
}

/// Distance along mesh edges from every vertex to the nearest source;
/// `f64::INFINITY` where no source is reachable.
pub fn geodesic_distances(graph: &Adjacency, sources: &[i64]) -> Result<Vec<f64>> {
    if sources.is_empty() {
        return Err(Error::invalid("sources: expected at least one vertex"));
    }
    let mut distance = vec![f64::INFINITY; graph.vertex_count()];
    let mut heap = BinaryHeap::new();
    for &s in sources {
        let s = check_vertex("sources", s, graph.vertex_count())?;
        distance[s as usize] = 0.0;
        heap.push(Candidate {
            distance: 0.0,
            vertex: s,
        });
    }
    while let Some(Candidate {
        distance: d,
        vertex,
    }) = heap.pop()
    {
        if d > distance[vertex as usize] {
            continue;
        }
        for (next, length) in graph.neighbours(vertex) {
            let candidate = d + length;
            if candidate < distance[next as usize] {
                distance[next as usize] = candidate;
                heap.push(Candidate {
                    distance: candidate,
                    vertex: next,
                });
            }
        }
    }
    Ok(distance)
}

/// Scratch space for one Dijkstra run, reused across anchors on a thread so
/// each run costs what it visits, not the mesh size.
struct Scratch {
    distance: Vec<f64>,
    settled: Vec<bool>,
    touched: Vec<u32>,
    heap: BinaryHeap<Candidate>,
}

impl Scratch {
    fn new(vertex_count: usize) -> Self {
        Scratch {
            distance: vec![f64::INFINITY; vertex_count],
            settled: vec![false; vertex_count],
            touched: Vec::new(),
            heap: BinaryHeap::new(),
        }
    }

    fn reset(&mut self) {
        for &v in &self.touched {
            self.distance[v as usize] = f64::INFINITY;
            self.settled[v as usize] = false;
        }
        self.touched.clear();
        self.heap.clear();
    }
}

/// The `k` vertices geodesically nearest to one anchor, nearest first (the
/// anchor itself, at distance 0, leads); ties go to the smaller index.
fn nearest_from(
    graph: &Adjacency,
    anchor: u32,
    k: usize,
    scratch: &mut Scratch,
    out_indices: &mut [i64],
    out_distances: &mut [f64],
) -> Result<()> {
    scratch.reset();
    scratch.distance[anchor as usize] = 0.0;
    scratch.touched.push(anchor);
    scratch.heap.push(Candidate {
        distance: 0.0,
        vertex: anchor,
    });
    let mut found = 0;
    while let Some(Candidate {
        distance: d,
        vertex,
    }) = scratch.heap.pop()
    {
        if scratch.settled[vertex as usize] {
            continue;
        }
        scratch.settled[vertex as usize] = true;
        out_indices[found] = vertex as i64;
        out_distances[found] = d;
        found += 1;
        if found == k {
            return Ok(());
        }
        for (next, length) in graph.neighbours(vertex) {
            let candidate = d + length;
            let slot = &mut scratch.distance[next as usize];
            if candidate < *slot {
                if slot.is_infinite() {
                    scratch.touched.push(next);
                }
                *slot = candidate;
                scratch.heap.push(Candidate {
                    distance: candidate,
                    vertex: next,
                });
            }
        }
    }
    Err(Error::invalid(format!(
        "k = {k}: anchor {anchor} reaches only {found} vertices along mesh edges"
    )))
}

/// For each anchor, its `k` geodesically nearest vertices and their distances,
/// row-major `(anchors, k)`.
pub fn geodesic_knn(graph: &Adjacency, anchors: &[i64], k: usize) -> Result<(Vec<i64>, Vec<f64>)> {
    let vertex_count = graph.vertex_count();
    if k == 0 {
        return Err(Error::invalid("k: expected at least 1"));
    }
    if k > vertex_count {
        return Err(Error::invalid(format!(
            "k = {k} is larger than the mesh ({vertex_count} vertices)"
        )));
    }
    let anchors: Vec<u32> = anchors
        .iter()
        .map(|&a| check_vertex("anchors", a, vertex_count))
        .collect::<Result<_>>()?;
    let count = crate::error::product(anchors.len(), k, "geodesic_knn")?;
    let mut indices = crate::error::filled(count, 0i64, "geodesic_knn indices")?;
    let mut distances = crate::error::filled(count, 0f64, "geodesic_knn distances")?;
    indices
        .par_chunks_mut(k)
        .zip(distances.par_chunks_mut(k))
        .zip(anchors.par_iter())
        .try_for_each_init(
            || Scratch::new(vertex_count),
            |scratch, ((row_indices, row_distances), &anchor)| {
                nearest_from(graph, anchor, k, scratch, row_indices, row_distances)
            },
        )?;
    Ok((indices, distances))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3x3 grid of unit squares' corners, split into triangles.
    fn grid() -> (Vec<[f32; 3]>, Vec<[u32; 3]>) {
        let vertices = (0..9)
            .map(|i| [(i % 3) as f32, (i / 3) as f32, 0.0])
            .collect();
        let mut faces = Vec::new();
        for y in 0..2u32 {
            for x in 0..2u32 {
                let a = y * 3 + x;
                faces.push([a, a + 1, a + 4]);
                faces.push([a, a + 4, a + 3]);
            }
        }
        (vertices, faces)
    }

    #[test]
    fn edges_are_unique_and_sorted() {
        let edges = mesh_edges(&[[0, 1, 2], [2, 1, 3], [3, 3, 1]]);
        assert_eq!(edges, vec![[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]]);
    }

    #[test]
    fn dijkstra_on_a_grid() {
        let (vertices, faces) = grid();
        let graph = Adjacency::new(&vertices, &faces);
        let distance = geodesic_distances(&graph, &[0]).unwrap();
        assert_eq!(distance[2], 2.0);
        assert!((distance[8] - 2.0 * 2f64.sqrt()).abs() < 1e-12);
        let (nearest, d) = geodesic_knn(&graph, &[4], 5).unwrap();
        assert_eq!(nearest[0], 4);
        assert_eq!(&nearest[1..], &[1, 3, 5, 7]);
        assert_eq!(d[1], 1.0);
    }

    #[test]
    fn knn_refuses_more_than_the_component() {
        let (vertices, faces) = grid();
        let graph = Adjacency::new(&vertices, &faces[..1]);
        assert!(geodesic_knn(&graph, &[0], 4).is_err());
        assert!(geodesic_knn(&graph, &[0], 10).is_err());
    }
}
