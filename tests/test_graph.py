"""Edges, geodesic distances and neighbourhoods against scipy's Dijkstra."""

from __future__ import annotations

import numpy as np
import scipy.sparse
from numpy.typing import NDArray
from scipy.sparse.csgraph import dijkstra

from sizer.geometry import geodesic_distances, geodesic_knn, mesh_edges


def edge_graph(vertices: NDArray[np.float32], faces: NDArray[np.int32]) -> scipy.sparse.csr_matrix:
    pairs = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    lengths = np.linalg.norm(
        vertices[pairs[:, 0]].astype(np.float64) - vertices[pairs[:, 1]], axis=1
    )
    n = len(vertices)
    graph = scipy.sparse.coo_matrix((lengths, (pairs[:, 0], pairs[:, 1])), shape=(n, n)).tocsr()
    # Duplicate edges were summed by tocsr; keep single lengths instead.
    graph.data = np.linalg.norm(
        vertices[graph.nonzero()[0]].astype(np.float64) - vertices[graph.nonzero()[1]], axis=1
    )
    return graph.maximum(graph.T)


def test_edges_are_unique_sorted_pairs(body: tuple[NDArray[np.float32], NDArray[np.int32]]) -> None:
    _, faces = body
    edges = mesh_edges(faces)
    expected = {
        tuple(sorted(pair))
        for f in faces.tolist()
        for pair in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))
    }
    assert edges.dtype == np.int64
    assert [tuple(e) for e in edges.tolist()] == sorted(expected)
    # A closed genus-0 mesh: V - E + F = 2.
    assert faces.max() + 1 - len(edges) + len(faces) == 2


def test_distances_match_scipy(body: tuple[NDArray[np.float32], NDArray[np.int32]]) -> None:
    vertices, faces = body
    sources = [0, 17, 400]
    reference = dijkstra(edge_graph(vertices, faces), indices=sources, min_only=True)
    np.testing.assert_allclose(geodesic_distances(vertices, faces, sources), reference, rtol=1e-12)


def test_knn_is_sorted_anchor_first_and_matches_scipy(
    body: tuple[NDArray[np.float32], NDArray[np.int32]],
) -> None:
    vertices, faces = body
    anchors = np.array([0, 5, 100, len(vertices) - 1])
    k = 50
    result = geodesic_knn(vertices, faces, anchors, k)
    assert result.indices.shape == (4, k)
    np.testing.assert_array_equal(result.indices[:, 0], anchors)
    assert np.all(np.diff(result.distances, axis=1) >= 0)
    full = dijkstra(edge_graph(vertices, faces), indices=anchors)
    for row, anchor in enumerate(anchors):
        expected = np.sort(full[row])[:k]
        np.testing.assert_allclose(result.distances[row], expected, rtol=1e-12)
        np.testing.assert_allclose(
            full[row][result.indices[row]], result.distances[row], rtol=1e-12
        )
        assert len(set(result.indices[row].tolist())) == k
        assert anchor == result.indices[row, 0]


def test_unreachable_vertices_are_infinite() -> None:
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]], np.float32)
    distances = geodesic_distances(vertices, [[0, 1, 2]], [0])
    assert np.isinf(distances[3])
    np.testing.assert_allclose(distances[:3], [0, 1, 1])
