"""Raw captures with a known answer, for testing and benchmarking scan
registration: a surface in the body frame (metres, Z up, facing -Y) as a
body scanner or a depth camera would hand it over — turned to a random
heading (or any orientation), moved, in millimetres with Y up (or another
unit), with holes where scanners miss (armpits, crotch, soles), noise,
floor under the feet, a hair bun, or seen by one to three depth cameras
(what they see from where they stand, nothing behind) without faces.

The subjects themselves (poses beyond the A-pose, shapes at the edges of
the shape distribution) come from `sizer.body.poses`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sizer.frames import UNITS
from sizer.geometry import axis_angle_to_matrix, sample_surface, vertex_normals

__all__ = ["ORIENTATIONS", "Capture", "camera_cloud", "depth_cloud", "hair_bun", "scanner_mesh"]

# Body frame (Z up) to a Y-up scanner frame: (x, y, z) -> (x, z, -y).
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
HOLE_RADIUS = 0.06  # m: scanners miss this much round the armpits and crotch
SOLE = 0.015  # m: nor do they see under the feet
FLOOR_SIZE = 1.4  # m: square of floor under the feet
FLOOR_SPACING = 0.02  # m
# How the capture's axes sit on the person: "upright" turns about the
# vertical only; "tilted" leans up to 30° off it; "lying" 90°; "upside-down"
# 180°; "any" is a uniformly random rotation.
ORIENTATIONS = ("upright", "tilted", "lying", "upside-down", "any")
BUN_RADIUS = 0.05  # m
# A depth camera (a Kinect v2's depth image: 0.14° a pixel), its noise along
# the ray growing with the square of the distance.
PIXEL_ANGLE = np.radians(0.14)
RAY_NOISE = 0.0015  # m at 1 m
CAMERA_HEIGHT = (0.9, 1.5)  # m above the feet
OCCLUDED = 0.03  # m behind a neighbouring pixel's surface: hidden
MAX_DENSITY = 3_000_000


@dataclass(frozen=True)
class Capture:
    """Attributes:
    vertices: (N, 3) float64 in the capture's frame (mm, Y up, any heading).
    faces: (F, 3) int64, or None for a point cloud.
    to_capture: (4, 4) the similarity taking body-frame metres to it.
    cameras: (C, 3) where the depth cameras stood (body frame), or None.
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64] | None
    to_capture: NDArray[np.float64]
    cameras: NDArray[np.float64] | None = None

    def from_body(self, points: NDArray[np.floating]) -> NDArray[np.float64]:
        """Body-frame points (P, 3) in the capture's frame."""
        moved: NDArray[np.float64] = np.asarray(points, np.float64) @ self.to_capture[:3, :3].T
        return moved + self.to_capture[:3, 3]


def _lean(rng: np.random.Generator, orientation: str) -> NDArray[np.float64]:
    """The rotation (3, 3) that leans the person off the capture's up axis."""
    if orientation == "any":
        # A uniformly random rotation: the QR of a Gaussian matrix.
        q, r = np.linalg.qr(rng.normal(size=(3, 3)))
        q = q * np.sign(np.diag(r))
        return q if np.linalg.det(q) > 0 else -q
    angle = {"upright": 0.0, "lying": np.pi / 2, "upside-down": np.pi}.get(orientation)
    if angle is None:  # tilted
        angle = rng.uniform(np.radians(10.0), np.radians(30.0))
    heading = rng.uniform(0.0, 2 * np.pi)
    return axis_angle_to_matrix(angle * np.array([np.cos(heading), np.sin(heading), 0.0]))


def _placement(
    rng: np.random.Generator, orientation: str = "upright", units: str = "mm"
) -> NDArray[np.float64]:
    """A random heading and position (±1.5 m) in `units`, Y up, the person
    leaned as `orientation` says."""
    if orientation not in ORIENTATIONS:
        raise ValueError(f"orientation: expected one of {ORIENTATIONS}, got {orientation!r}")
    if units not in UNITS:
        raise ValueError(f"units: expected one of {list(UNITS)}, got {units!r}")
    scale = 1.0 / UNITS[units]
    yaw = rng.uniform(0.0, 2 * np.pi)
    cos, sin = np.cos(yaw), np.sin(yaw)
    turn = np.array([[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]])
    transform = np.eye(4)
    transform[:3, :3] = scale * Z_UP_TO_Y_UP @ turn
    transform[:3, 3] = scale * rng.uniform(-1.5, 1.5, 3)
    if orientation != "upright":
        transform[:3, :3] = scale * Z_UP_TO_Y_UP @ _lean(rng, orientation) @ turn
    return transform


def hair_bun(
    vertices: NDArray[np.floating], faces: NDArray[np.integer], head: NDArray[np.floating]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The surface with a bun of hair (a ball of `BUN_RADIUS`) on the back of
    the head, `head` the head joint (body frame): a blob the body model has
    no part for."""
    import trimesh

    ball = trimesh.creation.icosphere(subdivisions=3, radius=BUN_RADIUS)
    # Behind (+y) and above the head joint, sunk a third into the skull.
    centre = np.asarray(head, dtype=np.float64) + np.array([0.0, 0.085, 0.07])
    points = np.concatenate([np.asarray(vertices, np.float64), ball.vertices + centre])
    triangles = np.concatenate([np.asarray(faces, np.int64), ball.faces + len(vertices)])
    return points, triangles


def scanner_mesh(
    vertices: NDArray[np.floating],
    faces: NDArray[np.integer],
    joints: Mapping[str, NDArray[np.floating]],
    seed: int,
    orientation: str = "upright",
    units: str = "mm",
    floor: bool = True,
    noise: float = 0.0,
) -> Capture:
    """A body-scanner mesh of a surface (its own topology, e.g. from
    `scan_like`): holes at the armpits, crotch and soles, a floor under
    the feet, a random heading and position, millimetres, Y up.

    Args:
        vertices, faces: the surface in the body frame (metres, Z up).
        joints: positions of at least "pelvis", "left_shoulder" and
            "right_shoulder" (body frame).
        seed: fixes the heading and position (and the noise).
        orientation: one of `ORIENTATIONS` (the floor leans with the person:
            it is the capture's axes that are turned).
        units: the capture's unit (`sizer.frames.UNITS`).
        floor: whether to add the floor.
        noise: standard deviation (m) of the noise on every vertex.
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
    if noise > 0:
        noisy = np.random.default_rng([seed, 1]).normal(0.0, noise, body_points.shape)
        body_points = body_points + noisy
    transform = _placement(np.random.default_rng(seed), orientation, units)
    capture = Capture(np.empty((0, 3)), None, transform)
    if not floor:
        return Capture(capture.from_body(body_points), body_faces, transform)
    # The floor: a grid of triangles just under the soles.
    steps = int(FLOOR_SIZE / FLOOR_SPACING) + 1
    axis = np.linspace(-FLOOR_SIZE / 2, FLOOR_SIZE / 2, steps)
    grid_x, grid_y = np.meshgrid(axis + points[:, 0].mean(), axis + points[:, 1].mean())
    ground = np.stack([grid_x.ravel(), grid_y.ravel(), np.full(grid_x.size, floor_height)], axis=1)
    corner = (np.arange(steps - 1)[:, None] * steps + np.arange(steps - 1)[None, :]).ravel()
    quads = np.stack([corner, corner + 1, corner + steps + 1, corner + steps], axis=1)
    floor_faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]) + len(body_points)
    return Capture(
        capture.from_body(np.concatenate([body_points, ground])),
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


def camera_cloud(
    vertices: NDArray[np.floating],
    faces: NDArray[np.integer],
    seed: int,
    cameras: int = 1,
    distance: tuple[float, float] = (1.0, 3.0),
    orientation: str = "upright",
    units: str = "mm",
    density: int | None = None,
) -> Capture:
    """What `cameras` depth cameras see of a surface, fused into one cloud:
    each stands 1-3 m away (`distance`) at chest height, the first within
    60° of the person's front and the others evenly round them, and keeps
    the nearest surface point per pixel (`PIXEL_ANGLE`: occlusion, so an
    arm hides the torso behind it), with noise along its rays
    (`RAY_NOISE` times the distance squared). No faces.

    Args:
        vertices, faces: the surface in the body frame (metres, Z up).
        seed: fixes the cameras, the noise and the placement.
        density: surface points sampled to project; default: four to each
            pixel's footprint at the nearest distance (at most `MAX_DENSITY`),
            so that no pixel sees through a surface its samples missed.
    """
    rng = np.random.default_rng(seed)
    mesh_vertices, mesh_faces = np.asarray(vertices, np.float32), np.asarray(faces)
    if density is None:
        corners = mesh_vertices[mesh_faces].astype(np.float64)
        area = (
            0.5
            * np.linalg.norm(
                np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
            ).sum()
        )
        footprint = distance[0] * PIXEL_ANGLE
        density = int(min(MAX_DENSITY, 4.0 * area / footprint**2))
    points, _ = sample_surface(mesh_vertices, mesh_faces, density, seed=seed)
    surface = points.astype(np.float64)
    centre = surface.mean(axis=0)
    bottom = float(surface[:, 2].min())
    first = rng.uniform(-np.pi / 3, np.pi / 3)
    seen, positions = [], []
    for index in range(cameras):
        angle = first + 2 * np.pi * index / cameras
        away = rng.uniform(*distance)
        # The body faces -Y: the front camera stands at -Y.
        position = np.array(
            [
                centre[0] + away * np.sin(angle),
                centre[1] - away * np.cos(angle),
                bottom + rng.uniform(*CAMERA_HEIGHT),
            ]
        )
        rays = surface - position
        ranges = np.linalg.norm(rays, axis=1)
        look = (centre - position) / np.linalg.norm(centre - position)
        side = np.cross(look, [0.0, 0.0, 1.0])
        side /= np.linalg.norm(side)
        upward = np.cross(side, look)
        # Pixel of each point: angles off the optical axis, binned.
        forward = rays @ look
        pixel = np.floor(
            np.stack([np.arctan2(rays @ side, forward), np.arctan2(rays @ upward, forward)], 1)
            / PIXEL_ANGLE
        ).astype(np.int64)
        order = np.lexsort((ranges, pixel[:, 1], pixel[:, 0]))
        ordered = pixel[order]
        nearest = order[np.r_[True, np.any(ordered[1:] != ordered[:-1], axis=1)]]
        # A pixel the front surface's samples happened to miss keeps a point
        # from behind: drop hits far behind the nearest of their 3x3 pixels.
        cells = pixel[nearest] - pixel[nearest].min(axis=0) + 1
        depth = np.full(cells.max(axis=0) + 2, np.inf)
        depth[cells[:, 0], cells[:, 1]] = ranges[nearest]
        front = np.full_like(depth, np.inf)
        for du in (-1, 0, 1):
            for dv in (-1, 0, 1):
                shifted = np.roll(np.roll(depth, du, axis=0), dv, axis=1)
                front = np.minimum(front, shifted)
        nearest = nearest[ranges[nearest] < front[cells[:, 0], cells[:, 1]] + OCCLUDED]
        hits, hit_ranges = surface[nearest], ranges[nearest]
        noisy = hit_ranges + rng.normal(0.0, 1.0, len(nearest)) * RAY_NOISE * hit_ranges**2
        seen.append(position + (hits - position) * (noisy / hit_ranges)[:, None])
        positions.append(position)
    transform = _placement(rng, orientation, units)
    capture = Capture(np.empty((0, 3)), None, transform)
    return Capture(capture.from_body(np.concatenate(seen)), None, transform, np.stack(positions))
