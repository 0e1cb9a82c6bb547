"""Raw captures with a known answer, for testing and benchmarking scan
registration: a surface in the body frame (metres, Z up, facing -Y) as a
body scanner or a depth camera would hand it over — turned to a random
heading, moved, in millimetres with Y up, with holes where scanners miss
(armpits, crotch, soles), floor under the feet, or seen from one side only
and without faces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sizer.geometry import vertex_normals

__all__ = ["Capture", "depth_cloud", "scanner_mesh"]

# Body frame (Z up) to a Y-up scanner frame: (x, y, z) -> (x, z, -y).
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
HOLE_RADIUS = 0.06  # m: scanners miss this much round the armpits and crotch
SOLE = 0.015  # m: nor do they see under the feet
FLOOR_SIZE = 1.4  # m: square of floor under the feet
FLOOR_SPACING = 0.02  # m


@dataclass(frozen=True)
class Capture:
    """Attributes:
    vertices: (N, 3) float64 in the capture's frame (mm, Y up, any heading).
    faces: (F, 3) int64, or None for a point cloud.
    to_capture: (4, 4) the similarity taking body-frame metres to it.
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64] | None
    to_capture: NDArray[np.float64]

    def from_body(self, points: NDArray[np.floating]) -> NDArray[np.float64]:
        """Body-frame points (P, 3) in the capture's frame."""
        moved: NDArray[np.float64] = np.asarray(points, np.float64) @ self.to_capture[:3, :3].T
        return moved + self.to_capture[:3, 3]


def _placement(rng: np.random.Generator) -> NDArray[np.float64]:
    """A random heading and position, in millimetres, Y up."""
    yaw = rng.uniform(0.0, 2 * np.pi)
    cos, sin = np.cos(yaw), np.sin(yaw)
    turn = np.array([[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]])
    transform = np.eye(4)
    transform[:3, :3] = 1000.0 * Z_UP_TO_Y_UP @ turn
    transform[:3, 3] = rng.uniform(-1500.0, 1500.0, 3)
    return transform


def scanner_mesh(
    vertices: NDArray[np.floating],
    faces: NDArray[np.integer],
    joints: dict[str, NDArray[np.floating]],
    seed: int,
) -> Capture:
    """A body-scanner mesh of a surface (its own topology, e.g. from
    `scan_like`): holes at the armpits, crotch and soles, a floor under
    the feet, a random heading and position, millimetres, Y up.

    Args:
        vertices, faces: the surface in the body frame (metres, Z up).
        joints: positions of at least "pelvis", "left_shoulder" and
            "right_shoulder" (body frame).
        seed: fixes the heading and position.
    """
    points = np.asarray(vertices, dtype=np.float64)
    triangles = np.asarray(faces, dtype=np.int64)
    centroids = points[triangles].mean(axis=1)
    floor_height = float(points[:, 2].min())
    down = np.array([0.0, 0.0, 1.0])
    hidden = [
        # An armpit lies under the shoulder joint, a crotch under the pelvis.
        joints["left_shoulder"] - 0.08 * down,
        joints["right_shoulder"] - 0.08 * down,
        joints["pelvis"] - 0.1 * down,
    ]
    missed = centroids[:, 2] < floor_height + SOLE
    for centre in hidden:
        missed |= np.linalg.norm(centroids - centre, axis=1) < HOLE_RADIUS
    kept = triangles[~missed]
    used = np.unique(kept)
    renumber = np.full(len(points), -1, dtype=np.int64)
    renumber[used] = np.arange(len(used))
    body_points, body_faces = points[used], renumber[kept]
    # The floor: a grid of triangles just under the soles.
    steps = int(FLOOR_SIZE / FLOOR_SPACING) + 1
    axis = np.linspace(-FLOOR_SIZE / 2, FLOOR_SIZE / 2, steps)
    grid_x, grid_y = np.meshgrid(axis + points[:, 0].mean(), axis + points[:, 1].mean())
    floor = np.stack([grid_x.ravel(), grid_y.ravel(), np.full(grid_x.size, floor_height)], axis=1)
    corner = (np.arange(steps - 1)[:, None] * steps + np.arange(steps - 1)[None, :]).ravel()
    quads = np.stack([corner, corner + 1, corner + steps + 1, corner + steps], axis=1)
    floor_faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]) + len(body_points)
    transform = _placement(np.random.default_rng(seed))
    capture = Capture(np.empty((0, 3)), None, transform)
    return Capture(
        capture.from_body(np.concatenate([body_points, floor])),
        np.concatenate([body_faces, floor_faces]),
        transform,
    )


def depth_cloud(
    vertices: NDArray[np.floating],
    faces: NDArray[np.integer],
    seed: int,
    spacing: float = 0.0075,
    noise: float = 0.002,
) -> Capture:
    """A depth camera's view of a surface: the points facing a camera in
    front of the body (from a random side within 60° of the front), thinned
    to about `spacing` apart, with noise, no faces; random heading and
    position, millimetres, Y up.

    Visibility is by normals only (no occlusion test), so a limb's side
    facing the camera is kept even where the torso would hide it.
    """
    points = np.asarray(vertices, dtype=np.float64)
    rng = np.random.default_rng(seed)
    angle = rng.uniform(-np.pi / 3, np.pi / 3)
    towards_camera = np.array([np.sin(angle), -np.cos(angle), 0.0])  # the body faces -Y
    normals = vertex_normals(points, faces).astype(np.float64)
    seen = points[normals @ towards_camera > 0.2]
    keys = np.floor((seen + rng.uniform(0.0, spacing, 3)) / spacing).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    thinned = seen[np.sort(first)]
    thinned = thinned + rng.normal(0.0, noise, thinned.shape)
    transform = _placement(rng)
    capture = Capture(np.empty((0, 3)), None, transform)
    return Capture(capture.from_body(thinned), None, transform)
