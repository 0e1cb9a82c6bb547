"""Plane sections of triangle meshes and tape-measure girths.

A tape measure laid round a body part does not follow its concavities: it
spans them. So a girth here is the perimeter of the convex hull of the
section of the surface by a plane, taken within a radius of a centre point
(so one limb's section is measured apart from the rest of the body).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays

__all__ = ["girth", "hull_perimeter", "plane_basis", "plane_section"]


def plane_section(
    vertices: Any,
    faces: Any | None = None,
    point: Any = None,
    normal: Any = None,
    face_mask: Any | None = None,
) -> NDArray[np.float64]:
    """Points (N, 3) float64 where mesh edges cross the plane through `point`
    with `normal`: one per crossing edge of every face the plane cuts (an
    edge shared by two faces appears twice). Vertices exactly on the plane
    count as above it, so no crossing is lost or doubled within a face.

    Args:
        vertices: (V, 3); faces: (F, 3); or a mesh object in their place:
            `plane_section(mesh, point, normal)`.
        point, normal: (3,) the plane (the normal need not be unit).
        face_mask: optional (F,) bool: only these faces are cut.
    """
    vertices, faces, point, normal = _arrays.mesh_arrays(vertices, faces, point, normal)
    point, normal = _arrays.required(point, "point"), _arrays.required(normal, "normal")
    points = _arrays.points(vertices, "vertices").astype(np.float64)
    if points.ndim != 2:
        raise ValueError(f"vertices: expected shape (V, 3), got {points.shape}")
    triangles = _arrays.faces(faces, len(points)).astype(np.int64)
    origin, direction = _plane(point, normal)
    if face_mask is not None:
        mask = np.asarray(face_mask, dtype=bool)
        if mask.shape != (len(triangles),):
            raise ValueError(f"face_mask: expected shape ({len(triangles)},), got {mask.shape}")
        triangles = triangles[mask]
    height = (points - origin) @ direction  # (V,)
    above = height >= 0
    crossings = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        start, end = triangles[:, a], triangles[:, b]
        cut = above[start] != above[end]
        start, end = start[cut], end[cut]
        t = height[start] / (height[start] - height[end])  # never 0/0: signs differ
        crossings.append(points[start] + t[:, None] * (points[end] - points[start]))
    return np.concatenate(crossings) if crossings else np.zeros((0, 3))


def plane_basis(normal: Any) -> NDArray[np.float64]:
    """(2, 3): two orthonormal directions spanning the plane with `normal`."""
    _, direction = _plane(np.zeros(3), normal)
    helper = np.eye(3)[int(np.argmin(np.abs(direction)))]
    first = np.cross(direction, helper)
    first /= np.linalg.norm(first)
    return np.stack([first, np.cross(direction, first)])


def hull_perimeter(points: Any) -> float:
    """Perimeter of the convex hull of 2-D points (N, 2); 0 for fewer than
    two distinct points (Andrew's monotone chain)."""
    planar = _arrays.float_array(points, "points", (None, 2), dtype=np.float64)
    if not np.isfinite(planar).all():
        raise ValueError("points: contains NaN or infinite values")
    unique = np.unique(planar, axis=0)  # sorted by x, then y
    if len(unique) < 2:
        return 0.0
    hull = _chain(unique) + _chain(unique[::-1])
    ring = np.asarray(hull)
    return float(np.linalg.norm(ring - np.roll(ring, -1, axis=0), axis=1).sum())


def girth(
    vertices: Any,
    faces: Any | None = None,
    point: Any = None,
    normal: Any = None,
    radius: float = np.inf,
    face_mask: Any | None = None,
) -> float:
    """Tape-measure girth (same units as `vertices`): the convex-hull
    perimeter of the section by the plane through `point` with `normal`,
    counting only crossings within `radius` of `point` (and, optionally,
    only faces in `face_mask`). 0 where the plane misses the mesh. A mesh
    object may stand for vertices and faces: `girth(mesh, point, normal)`."""
    vertices, faces, point, normal = _arrays.mesh_arrays(vertices, faces, point, normal)
    point, normal = _arrays.required(point, "point"), _arrays.required(normal, "normal")
    origin, direction = _plane(point, normal)
    section = plane_section(vertices, faces, origin, direction, face_mask)
    if not radius > 0:  # NaN fails this too
        raise ValueError(f"radius: expected a positive number, got {radius}")
    section = section[np.linalg.norm(section - origin, axis=1) <= radius]
    return hull_perimeter((section - origin) @ plane_basis(direction).T)


def _plane(point: Any, normal: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    origin = _arrays.float_array(point, "point and normal: point", (3,), dtype=np.float64)
    direction = _arrays.float_array(normal, "point and normal: normal", (3,), dtype=np.float64)
    length = float(np.linalg.norm(direction))
    if not (np.isfinite(origin).all() and np.isfinite(length) and length > 0):
        raise ValueError("point and normal: expected finite values and a non-zero normal")
    return origin, direction / length


def _chain(points: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """One half of the monotone chain: the hull from the first point to the
    last, turning left; the last point is left for the other half."""
    chain: list[NDArray[np.float64]] = []
    for p in points:
        while len(chain) >= 2:
            o, a = chain[-2], chain[-1]
            if (a[0] - o[0]) * (p[1] - o[1]) - (a[1] - o[1]) * (p[0] - o[0]) > 0:
                break
            chain.pop()
        chain.append(p)
    return chain[:-1]
