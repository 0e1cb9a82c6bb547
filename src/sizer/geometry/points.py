"""Point sets: nearest neighbours over a k-d tree, normals of a point
cloud, and connected components of meshes and point clouds."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays, _core

__all__ = ["Neighbours", "PointTree", "cloud_components", "cloud_normals", "mesh_components"]


@dataclass(frozen=True)
class Neighbours:
    """The k nearest points of each query, nearest first.

    Attributes:
        indices: (P, k) int64 indices into the tree's points.
        distances: (P, k) float32 Euclidean distances.
    """

    indices: NDArray[np.int64]
    distances: NDArray[np.float32]


class PointTree:
    """A k-d tree over a point set, built once and queried many times.
    Queries run in parallel without the GIL.

    Args:
        points: (N, 3) finite points, N >= 1, or a point-set object (a
            `trimesh.PointCloud`, a mesh: its vertices).
    """

    def __init__(self, points: Any) -> None:
        points = _arrays.points(points, "points", batched=False)
        _arrays.require_nonempty(points, "points")
        self._tree = _core.PointTree(points)

    @property
    def num_points(self) -> int:
        return self._tree.num_points

    def nearest(self, queries: Any, k: int = 1) -> Neighbours:
        """The `k` nearest points of each query (P, 3); k is capped at the
        number of points."""
        k = _arrays.count(k, "k", minimum=1)
        queries = _arrays.points(queries, "queries", batched=False)
        return Neighbours(*self._tree.nearest(queries, k))  # the core caps k


def cloud_normals(points: Any, k: int = 12, towards: Any | None = None) -> NDArray[np.float32]:
    """Unit normals (N, 3) of a point cloud: the direction of least spread
    of each point's `k` nearest neighbours (principal component analysis).

    A cloud has no inside, so the sign is a choice: each normal points away
    from `towards` (a point, e.g. a sensor or the cloud's axis) when it is
    given, else away from the cloud's centroid.
    """
    cloud = _arrays.points(points, "points", batched=False)
    _arrays.require_nonempty(cloud, "points")
    k = _arrays.count(k, "k (at least 3 neighbours make a plane)", minimum=3)
    neighbours = PointTree(cloud).nearest(cloud, k).indices
    patches = cloud[neighbours].astype(np.float64)  # (N, k, 3)
    centred = patches - patches.mean(axis=1, keepdims=True)
    covariance = np.einsum("nki,nkj->nij", centred, centred)  # (N, 3, 3)
    _, vectors = np.linalg.eigh(covariance)
    normals = vectors[:, :, 0]  # eigenvalues ascending: least spread first
    centre = cloud.mean(axis=0) if towards is None else np.asarray(towards, dtype=np.float64)
    away = np.einsum("ni,ni->n", normals, cloud - centre) < 0
    normals[away] *= -1
    result: NDArray[np.float32] = normals.astype(np.float32)
    return result


def mesh_components(faces: Any, num_vertices: int | None = None) -> NDArray[np.int64]:
    """Connected-component label (V,) of every vertex, joined by shared
    faces and numbered 0.. in order of first appearance (an unused vertex
    is a component of its own). `faces` may be a mesh object, which gives
    `num_vertices` too."""
    parts = _arrays.mesh_parts(faces)
    if parts is not None:
        if num_vertices is None:
            num_vertices = len(_arrays.points(parts[0], "vertices", batched=False))
        faces = parts[1]
    num_vertices = _arrays.required(num_vertices, "num_vertices")
    num_vertices = _arrays.count(num_vertices, "num_vertices")
    triangles = _arrays.faces(faces, num_vertices)
    labels: NDArray[np.int64] = _core.mesh_components(triangles, num_vertices)
    return labels


def cloud_components(points: Any, cell: float) -> NDArray[np.int64]:
    """Connected-component label (N,) of every point: points fall into
    cubes of side `cell` and touching occupied cubes (26 neighbours) join;
    numbered 0.. in order of first appearance."""
    cloud = _arrays.points(points, "points", batched=False)
    cell = _arrays.number(cell, "cell", positive=True)
    labels: NDArray[np.int64] = _core.cloud_components(cloud, cell)
    return labels
