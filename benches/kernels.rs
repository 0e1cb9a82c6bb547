//! Criterion benches for every kernel of the Rust core, on the workloads of
//! the README's benchmark table: an SMPL-sized body surrogate (6,890 v / 13,776 f), 7,000 query
//! points 0-30 mm off it, 64 body/query pairs, gather-sum at m = 7,000,
//! n = 6,890, K = 50, a 300k-vertex OBJ, and a 300k-point cloud (k-d tree,
//! components) queried by 13,348 points, a body's worth.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use sizer::bvh::{MeshBvh, closest_points_batched};
use sizer::gather::{GatherShape, gather_sum, gather_sum_backward};
use sizer::graph::{Adjacency, geodesic_distances, geodesic_knn, mesh_edges};
use sizer::io::{MeshData, PlyFormat, parse_obj, parse_ply, write_obj, write_ply};
use sizer::measures::{
    face_normals, surface_area, surface_area_batched, vertex_error_batched, vertex_normals,
};
use sizer::points::{PointTree, cloud_components, mesh_components};
use sizer::shapes::body_like;

/// Deterministic pseudo-random numbers in [0, 1).
fn uniform(count: usize, seed: u64) -> Vec<f32> {
    let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
    (0..count)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 40) as f32) / (1u64 << 24) as f32
        })
        .collect()
}

/// Points near the surface: vertices of the mesh moved by up to 30 mm.
fn near_surface(vertices: &[[f32; 3]], count: usize, seed: u64) -> Vec<[f32; 3]> {
    let noise = uniform(4 * count, seed);
    (0..count)
        .map(|i| {
            let v = vertices[(noise[4 * i] * vertices.len() as f32) as usize % vertices.len()];
            [0, 1, 2].map(|c| v[c] + (noise[4 * i + 1 + c] - 0.5) * 0.06)
        })
        .collect()
}

fn closest(c: &mut Criterion) {
    let (vertices, faces) = body_like(84, 82, 0).unwrap();
    let queries = near_surface(&vertices, 7000, 1);
    c.bench_function("bvh_build_13776", |b| {
        b.iter(|| MeshBvh::new(black_box(&vertices), &faces).unwrap())
    });
    let bvh = MeshBvh::new(&vertices, &faces).unwrap();
    c.bench_function("closest_points_7000", |b| {
        b.iter(|| bvh.closest_points(black_box(&queries)))
    });
    c.bench_function("closest_points_7000_with_build", |b| {
        b.iter(|| {
            MeshBvh::new(black_box(&vertices), &faces)
                .unwrap()
                .closest_points(&queries)
        })
    });
    c.bench_function("signed_distances_7000", |b| {
        b.iter(|| bvh.signed_distances(black_box(&queries)))
    });
    let batch = 64;
    let many_vertices: Vec<[f32; 3]> = (0..batch).flat_map(|_| vertices.iter().copied()).collect();
    let many_queries: Vec<[f32; 3]> = (0..batch)
        .flat_map(|b| near_surface(&vertices, 7000, b as u64))
        .collect();
    let mut group = c.benchmark_group("closest_points_batched");
    group.sample_size(10);
    group.bench_function("64x7000", |b| {
        b.iter(|| closest_points_batched(&many_vertices, &faces, &many_queries, batch).unwrap())
    });
    group.finish();
}

fn measures(c: &mut Criterion) {
    let (vertices, faces) = body_like(84, 82, 0).unwrap();
    c.bench_function("surface_area_13776", |b| {
        b.iter(|| surface_area(black_box(&vertices), &faces))
    });
    let many: Vec<[f32; 3]> = (0..64).flat_map(|_| vertices.iter().copied()).collect();
    c.bench_function("surface_area_batched_64x13776", |b| {
        b.iter(|| surface_area_batched(black_box(&many), &faces, 64).unwrap())
    });
    let mut normals = vec![[0.0; 3]; vertices.len()];
    c.bench_function("vertex_normals_6890", |b| {
        b.iter(|| vertex_normals(black_box(&vertices), &faces, &mut normals))
    });
    let mut normals = vec![[0.0; 3]; faces.len()];
    c.bench_function("face_normals_13776", |b| {
        b.iter(|| face_normals(black_box(&vertices), &faces, &mut normals))
    });
    let shifted: Vec<[f32; 3]> = many.iter().map(|v| [v[0] + 0.01, v[1], v[2]]).collect();
    c.bench_function("vertex_error_batched_64x6890", |b| {
        b.iter(|| vertex_error_batched(black_box(&many), &shifted, 64).unwrap())
    });
}

fn gather(c: &mut Criterion) {
    let (rows, k, n) = (7000, 50, 6890);
    let indices: Vec<i32> = uniform(rows * k, 3)
        .iter()
        .map(|x| (x * n as f32) as i32 % n as i32)
        .collect();
    let mut group = c.benchmark_group("gather_sum");
    group.sample_size(20);
    for batch in [8, 64] {
        let shape = GatherShape {
            batch,
            rows,
            k,
            sources: n,
        };
        let weights = uniform(batch * rows * k, 4);
        let sources: Vec<[f32; 3]> = uniform(batch * n * 3, 5)
            .chunks(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let mut out = vec![[0.0f32; 3]; batch * rows];
        group.bench_with_input(BenchmarkId::new("forward", batch), &batch, |b, _| {
            b.iter(|| gather_sum(shape, &weights, &indices, &sources, &mut out).unwrap())
        });
        let grad_out: Vec<[f32; 3]> = vec![[1.0, 0.5, -0.25]; batch * rows];
        let mut grad_weights = vec![0.0f32; weights.len()];
        let mut grad_sources = vec![[0.0f32; 3]; sources.len()];
        group.bench_with_input(BenchmarkId::new("backward", batch), &batch, |b, _| {
            b.iter(|| {
                gather_sum_backward(
                    shape,
                    &weights,
                    &indices,
                    &sources,
                    &grad_out,
                    &mut grad_weights,
                    &mut grad_sources,
                )
                .unwrap()
            })
        });
    }
    group.finish();
}

fn graph(c: &mut Criterion) {
    let (vertices, faces) = body_like(84, 82, 0).unwrap();
    c.bench_function("mesh_edges_13776", |b| {
        b.iter(|| mesh_edges(black_box(&faces)))
    });
    let adjacency = Adjacency::new(&vertices, &faces);
    c.bench_function("geodesic_distances_6890", |b| {
        b.iter(|| geodesic_distances(&adjacency, black_box(&[0, 3000])).unwrap())
    });
    let anchors: Vec<i64> = (0..vertices.len() as i64).collect();
    let mut group = c.benchmark_group("geodesic_knn");
    group.sample_size(10);
    group.bench_function("6890x50", |b| {
        b.iter(|| geodesic_knn(&adjacency, black_box(&anchors), 50).unwrap())
    });
    group.finish();
}

fn io(c: &mut Criterion) {
    // 548 x 548 rings x segments: 300,306 vertices, 600,608 faces.
    let (vertices, faces) = body_like(548, 548, 0).unwrap();
    let mesh = MeshData {
        vertices,
        faces,
        ..MeshData::default()
    };
    let text = write_obj(&mesh);
    let mut group = c.benchmark_group("obj_300k");
    group.sample_size(10);
    group.bench_function("read", |b| {
        b.iter(|| parse_obj(black_box(&text), "scan.obj").unwrap())
    });
    group.bench_function("write", |b| b.iter(|| write_obj(black_box(&mesh))));
    group.finish();
    let binary = write_ply(&mesh, PlyFormat::BinaryLittleEndian);
    let mut group = c.benchmark_group("ply_300k");
    group.sample_size(10);
    group.bench_function("read_binary", |b| {
        b.iter(|| parse_ply(black_box(&binary), "scan.ply").unwrap())
    });
    group.bench_function("write_binary", |b| {
        b.iter(|| write_ply(black_box(&mesh), PlyFormat::BinaryLittleEndian))
    });
    group.finish();
}

fn points(c: &mut Criterion) {
    let flat = uniform(3 * 300_000, 7);
    let cloud: Vec<[f32; 3]> = flat.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect();
    let queries: Vec<[f32; 3]> = uniform(3 * 13_348, 8)
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let mut group = c.benchmark_group("points");
    group.sample_size(20);
    group.bench_function("point_tree_build_300k", |b| {
        b.iter(|| PointTree::new(black_box(&cloud)).unwrap())
    });
    let tree = PointTree::new(&cloud).unwrap();
    group.bench_function("nearest_13348_in_300k", |b| {
        b.iter(|| tree.nearest(black_box(&queries), 1).unwrap())
    });
    group.bench_function("knn12_13348_in_300k", |b| {
        b.iter(|| tree.nearest(black_box(&queries), 12).unwrap())
    });
    group.bench_function("cloud_components_300k", |b| {
        b.iter(|| cloud_components(black_box(&cloud), 0.01).unwrap())
    });
    let (vertices, faces) = body_like(84, 82, 0).unwrap();
    group.bench_function("mesh_components_13776", |b| {
        b.iter(|| mesh_components(black_box(&faces), vertices.len()))
    });
    group.finish();
}

criterion_group!(benches, closest, measures, gather, graph, io, points);
criterion_main!(benches);
