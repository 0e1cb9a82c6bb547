"""Closest points and signed distances against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from conftest import point_triangle_distance, winding_number
from sizer.geometry import MeshBVH, closest_points, points_near_surface, signed_distances


def check_against_brute_force(
    vertices: NDArray[np.float32], faces: NDArray[np.int32], queries: NDArray[np.float32]
) -> None:
    result = MeshBVH(vertices, faces).closest_points(queries)
    reference = point_triangle_distance(queries, vertices, faces)
    scale = max(1.0, float(np.abs(vertices).max()), float(np.abs(queries).max()))
    np.testing.assert_allclose(result.distances, reference, atol=2e-5 * scale, rtol=1e-5)
    # The reported point is at the reported distance and on the reported face.
    np.testing.assert_allclose(
        np.linalg.norm(result.points - queries, axis=1), result.distances, atol=2e-5 * scale
    )
    corners = vertices[faces[result.face_ids]]  # (P, 3, 3)
    rebuilt = np.einsum("pj,pjc->pc", result.barycentric, corners)
    np.testing.assert_allclose(rebuilt, result.points, atol=2e-5 * scale)
    assert np.all(result.barycentric >= -1e-5)
    np.testing.assert_allclose(result.barycentric.sum(axis=1), 1.0, atol=1e-5)


def test_matches_brute_force_near_a_body(
    body: tuple[NDArray[np.float32], NDArray[np.int32]],
) -> None:
    vertices, faces = body
    queries = points_near_surface(vertices, faces, 500, max_offset=0.03, seed=2)
    check_against_brute_force(vertices, faces, queries)


def test_far_queries(sphere: tuple[NDArray[np.float32], NDArray[np.int32]]) -> None:
    vertices, faces = sphere
    rng = np.random.default_rng(0)
    queries = (rng.normal(size=(300, 3)) * 5).astype(np.float32)
    check_against_brute_force(vertices, faces, queries)


@st.composite
def random_meshes(
    draw: st.DrawFn,
) -> tuple[NDArray[np.float32], NDArray[np.int32], NDArray[np.float32]]:
    """Random triangle soups, with duplicated corners and collinear
    (zero-area) triangles mixed in."""
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    count = draw(st.integers(1, 40))
    vertices = rng.uniform(-1, 1, (count + 3, 3)).astype(np.float32)
    faces = rng.integers(0, len(vertices), (draw(st.integers(1, 60)), 3)).astype(np.int32)
    if draw(st.booleans()):
        faces[0] = [0, 0, 1]  # a repeated corner
    if draw(st.booleans()):
        vertices[-1] = 0.5 * (vertices[-2] + vertices[-3])  # collinear corners
        faces[-1] = [len(vertices) - 3, len(vertices) - 2, len(vertices) - 1]
    queries = rng.uniform(-1.5, 1.5, (draw(st.integers(1, 50)), 3)).astype(np.float32)
    return vertices, faces, queries


@given(random_meshes())
@settings(max_examples=150, deadline=None)
def test_random_meshes_with_degenerate_triangles(
    mesh: tuple[NDArray[np.float32], NDArray[np.int32], NDArray[np.float32]],
) -> None:
    vertices, faces, queries = mesh
    result = MeshBVH(vertices, faces).closest_points(queries)
    assert np.all(np.isfinite(result.points))
    assert np.all(np.isfinite(result.barycentric))
    check_against_brute_force(vertices, faces, queries)


def test_all_degenerate_mesh_gives_finite_distances() -> None:
    vertices = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], np.float32)
    faces = np.array([[0, 1, 2], [0, 0, 0]], np.int32)
    result = MeshBVH(vertices, faces).closest_points([[0.5, 1.0, 0.0]])
    np.testing.assert_allclose(result.distances, [1.0], atol=1e-6)
    assert np.all(np.isfinite(MeshBVH(vertices, faces).signed_distances([[0.5, 1.0, 0.0]])))


def test_signed_distance_sign_matches_winding_number(
    body: tuple[NDArray[np.float32], NDArray[np.int32]],
) -> None:
    vertices, faces = body
    queries = points_near_surface(vertices, faces, 400, max_offset=0.05, seed=5)
    signed = MeshBVH(vertices, faces).signed_distances(queries)
    winding = winding_number(queries, vertices, faces)
    np.testing.assert_allclose(
        np.abs(signed), point_triangle_distance(queries, vertices, faces), atol=2e-5
    )
    decided = np.abs(signed) > 1e-4  # points on the surface can go either way
    np.testing.assert_array_equal((signed < 0)[decided], (winding > 0.5)[decided])


def test_signed_distance_at_vertex_and_edge_features(
    sphere: tuple[NDArray[np.float32], NDArray[np.int32]],
) -> None:
    vertices, faces = sphere
    bvh = MeshBVH(vertices, faces)
    # Straight out from and in towards vertices and edge midpoints, where the
    # closest feature is a corner or an edge rather than a face interior.
    edge_midpoints = 0.5 * (vertices[faces[:, 0]] + vertices[faces[:, 1]])
    features = np.concatenate([vertices, edge_midpoints])
    outside = bvh.signed_distances(features * 1.05)
    inside = bvh.signed_distances(features * 0.95)
    assert np.all(outside > 0)
    assert np.all(inside < 0)


def test_batched_equals_one_by_one(body: tuple[NDArray[np.float32], NDArray[np.int32]]) -> None:
    vertices, faces = body
    rng = np.random.default_rng(1)
    meshes = np.stack([vertices * s for s in (1.0, 0.9, 1.1)]).astype(np.float32)
    queries = (rng.normal(size=(3, 200, 3)) * 0.3).astype(np.float32)
    batched = closest_points(meshes, faces, queries)
    assert batched.points.shape == (3, 200, 3)
    assert batched.face_ids.shape == (3, 200)
    signed = signed_distances(meshes, faces, queries)
    for b in range(3):
        single = MeshBVH(meshes[b], faces).closest_points(queries[b])
        np.testing.assert_array_equal(batched.distances[b], single.distances)
        np.testing.assert_array_equal(batched.face_ids[b], single.face_ids)
        np.testing.assert_array_equal(signed[b], signed_distances(meshes[b], faces, queries[b]))


def test_float64_and_int64_inputs_are_accepted(
    sphere: tuple[NDArray[np.float32], NDArray[np.int32]],
) -> None:
    vertices, faces = sphere
    a = closest_points(vertices.astype(np.float64), faces.astype(np.int64), [[0.0, 0.0, 2.0]])
    np.testing.assert_allclose(a.distances, [1.0], atol=1e-6)
    assert a.face_ids.dtype == np.int64


@pytest.mark.parametrize("count", [1, 7000])
def test_query_counts_around_the_parallel_chunking(
    sphere: tuple[NDArray[np.float32], NDArray[np.int32]], count: int
) -> None:
    vertices, faces = sphere
    queries = np.random.default_rng(count).normal(size=(count, 3)).astype(np.float32)
    distances = MeshBVH(vertices, faces).closest_points(queries).distances
    assert distances.shape == (count,)
    sample = slice(0, count, max(1, count // 100))
    np.testing.assert_allclose(
        distances[sample], point_triangle_distance(queries[sample], vertices, faces), atol=2e-5
    )
