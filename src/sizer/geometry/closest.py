"""Closest points and signed distances on triangle meshes, over a BVH."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays, _core

__all__ = ["ClosestPoints", "MeshBVH", "closest_points", "signed_distances"]


@dataclass(frozen=True)
class ClosestPoints:
    """The nearest surface point of each query, with a leading batch axis
    `(B, ...)` when the query was batched.

    Attributes:
        points: (P, 3) float32 closest points on the surface.
        distances: (P,) float32 Euclidean distances (not squared).
        face_ids: (P,) int64 index of the face holding each closest point.
        barycentric: (P, 3) float32 weights of that face's corners;
            `points == sum_j barycentric[:, j] * vertices[faces[face_ids, j]]`.
    """

    points: NDArray[np.float32]
    distances: NDArray[np.float32]
    face_ids: NDArray[np.int64]
    barycentric: NDArray[np.float32]


class MeshBVH:
    """A bounding-volume hierarchy over one triangle mesh, built once and
    queried many times. Queries run in parallel without the GIL.

    Args:
        vertices: (V, 3) vertex positions, or a mesh object (a sizer `Mesh`,
            a `trimesh.Trimesh`) with `faces` left out.
        faces: (F, 3) vertex indices, F >= 1.
    """

    def __init__(self, vertices: Any, faces: Any | None = None) -> None:
        vertices, faces = _arrays.mesh_arrays(vertices, faces)
        vertices = _arrays.points(vertices, "vertices", batched=False)
        _arrays.require_nonempty(vertices, "vertices")
        faces = _arrays.faces(faces, len(vertices))
        _arrays.require_nonempty(faces, "faces")
        self._bvh = _core.MeshBVH(vertices, faces)

    @property
    def num_vertices(self) -> int:
        return self._bvh.num_vertices

    @property
    def num_faces(self) -> int:
        return self._bvh.num_faces

    def closest_points(self, points: Any) -> ClosestPoints:
        """Closest surface points of query `points` (P, 3)."""
        return ClosestPoints(
            *self._bvh.closest_points(_arrays.points(points, "points", batched=False))
        )

    def signed_distances(self, points: Any) -> NDArray[np.float32]:
        """(P,) distances to the surface, negative inside.

        The sign comes from angle-weighted pseudo-normals (Bærentzen & Aanæs),
        exact for a closed, consistently outward-oriented mesh.
        """
        return self._bvh.signed_distances(_arrays.points(points, "points", batched=False))


def _batched_args(
    vertices: Any, faces: Any, points: Any
) -> tuple[NDArray[np.float32], NDArray[np.int32], NDArray[np.float32]]:
    vertices = _arrays.points(vertices, "vertices", batched=True)
    points = _arrays.points(points, "points", batched=True)
    if len(vertices) != len(points):
        raise ValueError(
            f"vertices hold {len(vertices)} meshes but points hold {len(points)} query sets"
        )
    _arrays.require_nonempty(vertices, "vertices")
    faces = _arrays.faces(faces, vertices.shape[1])
    _arrays.require_nonempty(faces, "faces")
    return vertices, faces, points


def closest_points(vertices: Any, faces: Any | None = None, points: Any = None) -> ClosestPoints:
    """Closest surface points, for one mesh or a batch sharing `faces`.

    Args:
        vertices: (V, 3) one mesh, or (B, V, 3) a batch of meshes; or a mesh
            object (a sizer `Mesh`, a `trimesh.Trimesh`): `closest_points(mesh, points)`.
        faces: (F, 3) shared by every mesh of the batch.
        points: (P, 3) queries, or (B, P, 3): set b against mesh b.

    Batches build one BVH per mesh and run the meshes in parallel.
    """
    vertices, faces, points = _arrays.mesh_arrays(vertices, faces, points)
    points = _arrays.required(points, "points")
    vertex_array = _arrays.points(vertices, "vertices")
    if vertex_array.ndim == 2:
        return MeshBVH(vertex_array, faces).closest_points(points)
    return ClosestPoints(*_core.closest_points_batched(*_batched_args(vertex_array, faces, points)))


def signed_distances(
    vertices: Any, faces: Any | None = None, points: Any = None
) -> NDArray[np.float32]:
    """Signed distances (negative inside), for one mesh or a batch; arguments
    as in `closest_points`, result (P,) or (B, P)."""
    vertices, faces, points = _arrays.mesh_arrays(vertices, faces, points)
    points = _arrays.required(points, "points")
    vertex_array = _arrays.points(vertices, "vertices")
    if vertex_array.ndim == 2:
        return MeshBVH(vertex_array, faces).signed_distances(points)
    return _core.signed_distances_batched(*_batched_args(vertex_array, faces, points))
