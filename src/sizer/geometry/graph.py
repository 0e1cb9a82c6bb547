"""The mesh as a graph of its edges: unique edges, geodesic distances along
edges (multi-source Dijkstra) and the K geodesically nearest vertices.

Geodesics here are shortest paths along mesh edges, which overestimate true
surface geodesics by a few percent on even triangulations; that is what
ParserNet's neighbourhoods and the body loss's weights need.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays, _core

__all__ = ["GeodesicNeighbours", "geodesic_distances", "geodesic_knn", "mesh_edges"]


@dataclass(frozen=True)
class GeodesicNeighbours:
    """Attributes:
    indices: (m, k) int64 vertex ids, nearest first; column 0 is the anchor.
    distances: (m, k) float64 edge-path distances, non-decreasing per row.
    """

    indices: NDArray[np.int64]
    distances: NDArray[np.float64]


def mesh_edges(faces: Any, num_vertices: int | None = None) -> NDArray[np.int64]:
    """Unique undirected edges (E, 2) int64, `i < j`, sorted lexicographically.
    `num_vertices` defaults to one more than the largest index (to the vertex
    count when `faces` is a mesh object)."""
    parts = _arrays.mesh_parts(faces)
    if parts is not None:
        if num_vertices is None:
            num_vertices = len(_arrays.points(parts[0], "vertices", batched=False))
        faces = parts[1]
    raw = _arrays.integer_array(faces, "faces", (None, 3), dtype=np.int64)
    if num_vertices is None:
        num_vertices = int(raw.max()) + 1 if raw.size else 0
    num_vertices = _arrays.count(num_vertices, "num_vertices")
    return _core.mesh_edges(_arrays.faces(raw, num_vertices), num_vertices)


def _graph_args(vertices: Any, faces: Any) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    vertices = _arrays.points(vertices, "vertices", batched=False)
    _arrays.require_nonempty(vertices, "vertices")
    return vertices, _arrays.faces(faces, len(vertices))


def _vertex_ids(value: Any, name: str, num_vertices: int) -> NDArray[np.int64]:
    ids = _arrays.integer_array(
        np.atleast_1d(_arrays.to_numpy(value, name)), name, (None,), np.int64
    )
    if ids.size and (ids.min() < 0 or ids.max() >= num_vertices):
        raise ValueError(
            f"{name}: vertex ids {ids.min()}..{ids.max()} are not all in [0, {num_vertices})"
        )
    return ids


def geodesic_distances(
    vertices: Any, faces: Any | None = None, sources: Any = None
) -> NDArray[np.float64]:
    """(V,) float64 distance along edges from each vertex to the nearest of
    `sources` (vertex ids); `inf` where no source is reachable. A mesh
    object may stand for vertices and faces: `geodesic_distances(mesh, sources)`."""
    vertices, faces, sources = _arrays.mesh_arrays(vertices, faces, sources)
    vertices, faces = _graph_args(vertices, faces)
    ids = _vertex_ids(_arrays.required(sources, "sources"), "sources", len(vertices))
    if ids.size == 0:
        raise ValueError("sources: expected at least one vertex")
    return _core.geodesic_distances(vertices, faces, ids)


def geodesic_knn(
    vertices: Any, faces: Any | None = None, anchors: Any = None, k: int | None = None
) -> GeodesicNeighbours:
    """The `k` geodesically nearest vertices of each anchor, sorted by
    distance with the anchor itself first; ties go to the smaller vertex id.
    A mesh object may stand for vertices and faces: `geodesic_knn(mesh, anchors, k)`.

    Raises ValueError when `k` exceeds the number of vertices reachable from
    an anchor (in particular, when it exceeds the mesh).
    """
    vertices, faces, anchors, k = _arrays.mesh_arrays(vertices, faces, anchors, k)
    vertices, faces = _graph_args(vertices, faces)
    k = _arrays.count(_arrays.required(k, "k"), "k", minimum=1)
    anchors = _arrays.required(anchors, "anchors")
    if k > len(vertices):
        raise ValueError(f"k = {k} is larger than the mesh ({len(vertices)} vertices)")
    ids = _vertex_ids(anchors, "anchors", len(vertices))
    return GeodesicNeighbours(*_core.geodesic_knn(vertices, faces, ids, k))
