"""The skirt template: not a body surface, so it gets its own mesh.

A skirt hangs from the waist and bridges the legs. Its template is a tube
of rings from the waist loop (cut from the body like a lower garment) down
to the hem: each ring blends the waist loop's shape into a circle round the
legs that is wide enough to clear both thighs, widening linearly (an
A-line). Every vertex is then tied to the body by its nearest body point
(its body map) plus a fixed offset from there, and skins with the
inverse-distance blend of its nearest body vertices' weights, as TailorNet
does for skirts.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["skirt_tube"]


def _ordered_loop(
    boundary_loop: NDArray[np.float64], up: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The loop's points, anticlockwise seen from above, starting at the
    front (-y side of the body's frame)."""
    centre = boundary_loop.mean(axis=0)
    side = np.cross(up, np.array([0.0, -1.0, 0.0]))
    side /= np.linalg.norm(side)
    front = np.cross(side, up)
    angles = np.arctan2((boundary_loop - centre) @ side, (boundary_loop - centre) @ front)
    return boundary_loop[np.argsort(angles)]


def _resample(loop: NDArray[np.float64], count: int) -> NDArray[np.float64]:
    """`count` points evenly spaced along a closed polyline."""
    closed = np.concatenate([loop, loop[:1]])
    steps = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    targets = np.linspace(0.0, along[-1], count, endpoint=False)
    return np.stack([np.interp(targets, along, closed[:, c]) for c in range(3)], axis=1)


def skirt_tube(
    waist_loop: NDArray[np.float64],
    up: NDArray[np.float64],
    hem_drop: float,
    clearance_radius: float,
    flare: float,
    edge_length: float,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Vertices and faces of a skirt tube (rest pose).

    Args:
        waist_loop: (L, 3) points round the waist, in any order.
        up: (3,) the body's up axis.
        hem_drop: distance from the waist down to the hem (m).
        clearance_radius: radius round the loop centre that clears the legs
            at the hem (m).
        flare: extra radius at the hem, as a fraction of the clearance.
        edge_length: the target edge length (m).
    """
    ordered = _ordered_loop(waist_loop, up)
    waist_perimeter = float(
        np.linalg.norm(np.diff(np.concatenate([ordered, ordered[:1]]), axis=0), axis=1).sum()
    )
    hem_radius = clearance_radius * (1 + flare)
    # One column count for every ring: edges run from a little under the
    # target at the waist to a little over at the hem.
    mean_perimeter = (waist_perimeter + 2 * np.pi * hem_radius) / 2
    columns = max(12, round(mean_perimeter / edge_length))
    rows = max(2, round(hem_drop / (edge_length * 0.866)) + 1)
    top = _resample(ordered, columns)
    centre = top.mean(axis=0)
    radial = top - centre
    radial -= (radial @ up)[:, None] * up
    directions = radial / np.linalg.norm(radial, axis=1, keepdims=True)
    rings = []
    for row in range(rows):
        t = row / (rows - 1)
        circle = centre + directions * hem_radius - up * hem_drop
        rings.append((1 - t) * top + t * circle)
    vertices = np.concatenate(rings)
    faces = []
    for row in range(rows - 1):
        for column in range(columns):
            a = row * columns + column
            b = row * columns + (column + 1) % columns
            c, d = a + columns, b + columns
            # Outward normals with the ring running anticlockwise from above.
            faces.extend([(a, c, b), (b, c, d)])
    return vertices, np.asarray(faces, dtype=np.int64)
