"""Procedural meshes and surface sampling, for tests, benchmarks and demos."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays, _core
from sizer.geometry.measures import vertex_normals

__all__ = ["body_like", "points_near_surface", "sample_surface", "uv_sphere"]


def uv_sphere(
    rings: int, segments: int, radius: float = 1.0
) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    """A closed, outward-oriented UV sphere centred at the origin, poles on z.

    `rings` latitude rings between the poles with `segments` vertices each:
    `rings * segments + 2` vertices and `2 * rings * segments` triangles.
    `uv_sphere(84, 82)` has SMPL's 6,890 vertices and 13,776 faces.
    """
    return _core.uv_sphere(
        _arrays.count(rings, "rings", minimum=1),
        _arrays.count(segments, "segments", minimum=3),
        _arrays.number(radius, "radius", positive=True),
    )


def body_like(
    rings: int = 84, segments: int = 82, seed: int = 0
) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    """A closed, body-sized surface (metres, z up): a UV sphere stretched to
    1.7 m tall and 0.36 x 0.24 m across, with twelve smooth random bumps.

    Not a human body; a stand-in with SMPL's vertex and face counts (by
    default) for benchmarks and demos that must not depend on a body model.
    """
    return _core.body_like(
        _arrays.count(rings, "rings", minimum=1),
        _arrays.count(segments, "segments", minimum=3),
        _arrays.count(seed, "seed", maximum=2**64 - 1),
    )


def sample_surface(
    vertices: Any, faces: Any | None = None, count: int | None = None, seed: int = 0
) -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    """`count` points uniformly distributed over the surface (by area), and
    the face each lies on: `(points (count, 3), face_ids (count,))`. A mesh
    object may stand for vertices and faces: `sample_surface(mesh, count)`."""
    vertices, faces, count = _arrays.mesh_arrays(vertices, faces, count)
    count = _arrays.required(count, "count")
    vertices = _arrays.points(vertices, "vertices", batched=False)
    faces = _arrays.faces(faces, len(vertices))
    count = _arrays.count(count, "count")
    seed = _arrays.count(seed, "seed")
    corners = vertices[faces].astype(np.float64)  # (F, 3, 3)
    areas = 0.5 * np.linalg.norm(
        np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
    )
    if not areas.sum() > 0:
        raise ValueError("sample_surface: the mesh has no area")
    rng = np.random.default_rng(seed)
    face_ids = rng.choice(len(faces), size=count, p=areas / areas.sum())
    # Uniform barycentric coordinates by folding the unit square.
    u, v = rng.random(count), rng.random(count)
    folded = u + v > 1
    u[folded], v[folded] = 1 - u[folded], 1 - v[folded]
    chosen = corners[face_ids]
    points = chosen[:, 0] + u[:, None] * (chosen[:, 1] - chosen[:, 0])
    points += v[:, None] * (chosen[:, 2] - chosen[:, 0])
    return points.astype(np.float32), face_ids.astype(np.int64)


def points_near_surface(
    vertices: Any,
    faces: Any | None = None,
    count: int | None = None,
    max_offset: float = 0.03,
    seed: int = 0,
) -> NDArray[np.float32]:
    """`count` points within `max_offset` of the surface: uniform surface
    samples moved along the interpolated vertex normal by a uniform offset in
    `[-max_offset, max_offset]` (inside and outside). A mesh object may
    stand for vertices and faces: `points_near_surface(mesh, count)`."""
    vertices, faces, count = _arrays.mesh_arrays(vertices, faces, count)
    count = _arrays.required(count, "count")
    vertices = _arrays.points(vertices, "vertices", batched=False)
    faces = _arrays.faces(faces, len(vertices))
    max_offset = _arrays.number(max_offset, "max_offset", minimum=0.0)
    seed = _arrays.count(seed, "seed", maximum=2**63 - 2)  # seed + 1 seeds the offsets
    points, face_ids = sample_surface(vertices, faces, count, seed)
    normals = vertex_normals(vertices, faces)[faces[face_ids]].mean(axis=1)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    offsets = np.random.default_rng(seed + 1).uniform(-max_offset, max_offset, count)
    moved: NDArray[np.float32] = (points + offsets[:, None] * normals).astype(np.float32)
    return moved
