"""A scan-like mesh of a clothed surface: its own connectivity (not the
body's or a garment's), an uneven sampling and scanner noise, so parsing
and fitting can be tried on input that does not share the template's
topology."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sizer.geometry import vertex_normals

__all__ = ["scan_like"]

CELL = 0.008  # m: the clustering grid, about a 0.8 cm scan resolution
NOISE = 0.001  # m: standard deviation of the noise along the normals


def _subdivide(
    vertices: NDArray[np.float64], faces: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Split every triangle into four at its edge midpoints."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])  # (3F, 2)
    unique, inverse = np.unique(np.sort(edges, axis=1), axis=0, return_inverse=True)
    midpoints = 0.5 * (vertices[unique[:, 0]] + vertices[unique[:, 1]])
    mid = inverse.ravel().reshape(3, -1).T + len(vertices)  # (F, 3): edges 01, 12, 20
    a, b, c = faces.T
    ab, bc, ca = mid.T
    split = np.concatenate(
        [
            np.stack(corners, axis=1)
            for corners in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))
        ]
    )
    return np.concatenate([vertices, midpoints]), split


def scan_like(
    vertices: NDArray[np.floating],
    faces: NDArray[np.integer],
    seed: int,
    cell: float = CELL,
    noise: float = NOISE,
) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    """Resample a surface into a scan-like mesh.

    The surface is subdivided once, its vertices clustered on a grid of
    `cell` metres at a random offset (the cluster means become the scan's
    vertices, the triangles that survive with three distinct corners its
    faces), then moved along their normals by Gaussian noise of `noise`
    metres.

    Args:
        vertices: (V, 3) the clothed surface, e.g. a sample's registration.
        faces: (F, 3) its triangles.
        seed: fixes the grid offset and the noise.

    Returns:
        (N, 3) float32 vertices and (G, 3) int32 faces.
    """
    points = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(faces, dtype=np.int64)
    if points.ndim != 2 or points.shape[1] != 3 or triangles.ndim != 2 or triangles.shape[1] != 3:
        raise ValueError(
            f"expected vertices (V, 3) and faces (F, 3), got {points.shape} and {triangles.shape}"
        )
    if cell <= 0 or noise < 0:
        raise ValueError(f"cell must be positive and noise non-negative, got {cell}, {noise}")
    rng = np.random.default_rng(seed)
    dense, dense_faces = _subdivide(points, triangles)
    keys = np.floor((dense + rng.uniform(0.0, cell, 3)) / cell).astype(np.int64)
    _, cluster = np.unique(keys, axis=0, return_inverse=True)
    cluster = cluster.ravel()
    count = int(cluster.max()) + 1
    sums = np.zeros((count, 3))
    np.add.at(sums, cluster, dense)
    centres = sums / np.bincount(cluster, minlength=count)[:, None]
    remapped = cluster[dense_faces]  # (4F, 3)
    distinct = (
        (remapped[:, 0] != remapped[:, 1])
        & (remapped[:, 1] != remapped[:, 2])
        & (remapped[:, 2] != remapped[:, 0])
    )
    remapped = remapped[distinct]
    # Several fine triangles collapse onto one coarse triangle: keep one.
    _, first = np.unique(np.sort(remapped, axis=1), axis=0, return_index=True)
    scan_faces = remapped[np.sort(first)]
    used = np.unique(scan_faces)
    renumber = np.full(count, -1, dtype=np.int64)
    renumber[used] = np.arange(len(used))
    scan_vertices = centres[used]
    scan_faces = renumber[scan_faces]
    normals = vertex_normals(scan_vertices, scan_faces).astype(np.float64)
    scan_vertices = scan_vertices + rng.normal(0.0, noise, (len(used), 1)) * normals
    return scan_vertices.astype(np.float32), scan_faces.astype(np.int32)
