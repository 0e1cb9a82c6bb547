"""A raw scan made ready to fit: units, up axis, floor and debris removed,
and an even sample of its surface with normals.

Scanners and photogrammetry hand out millimetres, centimetres or metres,
Y or Z up, with the floor under the feet, specks of debris around the
person, holes and, for depth cameras, no faces at all. Everything after
this module sees metres, Z up, the person only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays
from sizer.frames import AXES, UNITS
from sizer.geometry import (
    cloud_components,
    cloud_normals,
    face_normals,
    mesh_components,
    rotation_between,
    sample_surface,
)
from sizer.registration.floor import Floor, find_floor

__all__ = ["PreparedScan", "detect_units", "detect_up", "outliers", "prepare_scan", "up_name"]
MIN_POINTS = 500
# A standing adult or child is 0.5..2.5 m tall; the unit that puts the
# scan's height in that range is the scan's unit. Centimetres and inches
# both do for 50..98 units: the one nearer an adult's height wins (a
# person under 1 m is beyond the body model's shapes anyway).
HEIGHT_RANGE = (0.5, 2.5)
STATURE = 1.7  # m
# Points this far beyond the central 99 % of the scan (in multiples of its
# extent there) are outliers: a stray vertex at 1e15 would make every grid
# and tree after this one useless.
OUTLIER_REACH = 0.5
FLOOR_CLEARANCE = 0.01  # m: removed above a found floor (the soles go too)
FLOOR_SAMPLES = 20_000  # points of the raw scan the floor is looked for in
DEBRIS_SHARE = 0.01  # components smaller than this share of the largest are debris
CLOUD_CELL = 0.03  # m: the grid that joins a point cloud into components
SAMPLES = 20_000
# A cloud denser than this is thinned to a random subset of it first: 20,000
# samples are fitted in the end, and the neighbourhoods behind the normals
# would otherwise hold gigabytes at millions of points.
MAX_CLOUD_POINTS = 500_000


@dataclass(frozen=True)
class PreparedScan:
    """A scan in metres, Z up, the person only.

    Attributes:
        vertices: (N, 3) float32 the kept scan points, in the prepared frame.
        faces: (F, 3) int32 the kept faces (renumbered), or None for a cloud.
        samples: (S, 3) float32 points spread evenly over the surface.
        normals: (S, 3) float32 unit normals at the samples; their sign is
            not trusted (scans are not always consistently oriented).
        kept: (V,) bool which input vertices were kept.
        to_frame: (4, 4) the similarity (scale, rotation) taking input
            coordinates to the prepared frame.
        units, up: what the input was read as (`up` an axis of `AXES`, or
            the input's direction that is up, "(+0.00, +0.97, +0.26)", where
            a tilted floor or the body model says so).
        parts: the shares of the kept points in its largest connected
            parts (at most three, largest first): a person is one.
        removed: what was dropped (points): "outliers" (far beyond the rest),
            "thinned" (a cloud over `MAX_CLOUD_POINTS`), "floor", "debris"
            (parts under 1 % of the largest).
        floor: the floor found under the person (input frame and units),
            or None.
    """

    vertices: NDArray[np.float32]
    faces: NDArray[np.int32] | None
    samples: NDArray[np.float32]
    normals: NDArray[np.float32]
    kept: NDArray[np.bool_]
    to_frame: NDArray[np.float64]
    units: str
    up: str
    parts: tuple[float, ...] = (1.0,)
    removed: dict[str, int] = field(default_factory=dict)
    floor: Floor | None = None


def _axis(up: str) -> NDArray[np.float64]:
    """The unit vector (3,) of an axis of `AXES`."""
    direction = np.zeros(3)
    direction["xyz".index(up[1])] = 1.0 if up[0] == "+" else -1.0
    return direction


def _up_rotation(up: str) -> NDArray[np.float64]:
    """The rotation (3, 3) that takes direction `up` to +z (a proper
    rotation: the scan is turned, never mirrored)."""
    return rotation_between(_axis(up), [0.0, 0.0, 1.0])


def up_name(direction: NDArray[np.floating[Any]]) -> str:
    """A direction of the input named as its up: an axis of `AXES` where it
    is one, else its components, "(+0.00, +0.97, +0.26)"."""
    unit = np.asarray(direction, dtype=np.float64)
    unit = unit / np.linalg.norm(unit)
    for axis in range(3):
        if abs(abs(unit[axis]) - 1.0) < 1e-3:
            return ("+" if unit[axis] > 0 else "-") + "xyz"[axis]
    # Rounded before printing, so a component of -0.001 reads +0.00.
    return "(" + ", ".join(f"{round(float(value), 2) + 0.0:+.2f}" for value in unit) + ")"


def detect_up(points: NDArray[np.floating[Any]]) -> str:
    """The up axis of a standing person without a floor (`find_floor`
    decides where there is one): the coordinate axis of largest extent (a
    person is taller than wide, arms down or in an A-pose), its sign
    towards where more of the body lies above mid-height (the torso, arms
    and head hold more surface than the legs)."""
    cloud = np.asarray(points, dtype=np.float64)
    low, high = np.percentile(cloud, [0.5, 99.5], axis=0)
    axis = int(np.argmax(high - low))
    middle = 0.5 * (low[axis] + high[axis])
    above = float(np.mean(cloud[:, axis] > middle))
    return ("+" if above >= 0.5 else "-") + "xyz"[axis]


def detect_units(points: NDArray[np.floating[Any]], up: str) -> str:
    """The unit that makes the person's height (extent along `up`) a
    plausible human height."""
    cloud = np.asarray(points, dtype=np.float64)
    return _units_of_height(_height_along(cloud, _axis(up)), up)


def _height_along(points: NDArray[np.float64], direction: NDArray[np.float64]) -> float:
    """The extent of `points` along `direction` (central 99 %)."""
    low, high = np.percentile(points @ direction, [0.5, 99.5])
    return float(high - low)


def _units_of_height(height: float, up: str) -> str:
    plausible = [
        unit
        for unit, metres in UNITS.items()
        if HEIGHT_RANGE[0] <= height * metres <= HEIGHT_RANGE[1]
    ]
    if plausible:
        return min(plausible, key=lambda unit: abs(math.log(height * UNITS[unit] / STATURE)))
    readings = ", ".join(f"{height * metres:.3g} m in {unit}" for unit, metres in UNITS.items())
    raise ValueError(
        f"the scan is {height:.4g} units tall along {up} ({readings}): no unit makes it "
        f"a person's {HEIGHT_RANGE[0]}-{HEIGHT_RANGE[1]} m (give --units, or --up if the "
        "person is not upright along it)"
    )


def outliers(points: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Points far outside the bulk of the scan (`OUTLIER_REACH` times its
    central 99 % extent beyond it, per axis): stray vertices a scanner or a
    file left at absurd coordinates."""
    low, high = np.percentile(points, [0.5, 99.5], axis=0)
    reach = OUTLIER_REACH * np.maximum(high - low, 1e-12)
    far: NDArray[np.bool_] = np.any((points < low - reach) | (points > high + reach), axis=1)
    return far


def _look_for_floor(
    points: NDArray[np.float64],
    triangles: NDArray[Any] | None,
    usable: NDArray[np.bool_],
    seed: int,
) -> Floor | None:
    """`find_floor` on a sample of the usable points: spread over the
    faces among them by area for a mesh (a floor holds as much surface as
    the person), drawn at random from a cloud."""
    if triangles is not None:
        whole = triangles[usable[triangles].all(axis=1)]
        if len(whole) == 0:
            return None
        surface = points.astype(np.float32)
        sample_points, face_ids = sample_surface(surface, whole, FLOOR_SAMPLES, seed=seed)
        sample_normals = face_normals(surface, whole)[face_ids]
    else:
        candidates = np.flatnonzero(usable)
        count = min(FLOOR_SAMPLES, len(candidates))
        chosen = np.random.default_rng(seed).choice(candidates, count, replace=False)
        sample_points = points[chosen].astype(np.float32)
        sample_normals = cloud_normals(sample_points)
    return find_floor(sample_points, sample_normals, seed=seed)


def _signed_volume(vertices: NDArray[np.float32], faces: NDArray[np.int32]) -> float:
    """Volume enclosed by a mesh, positive when its faces turn outwards
    (meaningful for a scan with holes too: they change it little)."""
    corners = vertices[faces].astype(np.float64)  # (F, 3, 3)
    centred = corners - corners.reshape(-1, 3).mean(axis=0)
    return float(
        np.einsum("fi,fi->f", centred[:, 0], np.cross(centred[:, 1], centred[:, 2])).sum() / 6.0
    )


def _debris(labels: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Points of components far smaller than the largest."""
    sizes = np.bincount(labels)
    small = sizes < DEBRIS_SHARE * sizes.max()
    debris: NDArray[np.bool_] = small[labels]
    return debris


def prepare_scan(
    vertices: Any,
    faces: Any | None = None,
    units: str = "auto",
    up: str = "auto",
    samples: int = SAMPLES,
    seed: int = 0,
) -> PreparedScan:
    """Read a raw scan (mesh or point cloud) into metres, Z up, the person
    only, and sample it.

    Args:
        vertices: (V, 3) scan points in any unit and orientation, or the
            scan as a mesh or point-cloud object (a `trimesh.Trimesh`, a
            `trimesh.PointCloud`, a sizer `Mesh`).
        faces: (F, 3) triangles, or None for a point cloud.
        units: "auto" (from the height), "m", "cm", "mm" or "in".
        up: "auto" (the longest axis, sign from the body's shape) or one of
            `AXES`.
        samples: points to spread over the surface for fitting.
        seed: fixes the sampling.
    """
    parts = _arrays.mesh_parts(vertices)
    if parts is not None and faces is None:
        vertices, faces = parts
    points = np.asarray(_arrays.vertices_of(vertices), dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"scan vertices: expected shape (V, 3), got {points.shape}")
    if not np.isfinite(points).all():
        bad = int(np.argwhere(~np.isfinite(points))[0, 0])
        raise ValueError(f"scan vertices: row {bad} is not finite ({points[bad].tolist()})")
    if len(points) < MIN_POINTS:
        raise ValueError(
            f"scan has {len(points)} points; a person needs at least {MIN_POINTS} to register"
        )
    if units != "auto" and units not in UNITS:
        raise ValueError(f"units: expected 'auto' or one of {list(UNITS)}, got {units!r}")
    if up != "auto" and up not in AXES:
        raise ValueError(f"up: expected 'auto' or one of {list(AXES)}, got {up!r}")
    triangles = None
    if faces is not None:
        triangles = np.asarray(faces)
        if triangles.ndim != 2 or triangles.shape[1] != 3:
            raise ValueError(f"scan faces: expected shape (F, 3), got {triangles.shape}")
        if len(triangles) == 0:
            triangles = None
    far = outliers(points)
    thinned = 0
    if triangles is None and len(points) > MAX_CLOUD_POINTS:
        # Not kept is as good as removed: the mask marks the subset used.
        subset = np.random.default_rng(seed).choice(len(points), MAX_CLOUD_POINTS, replace=False)
        dropped = np.ones(len(points), dtype=bool)
        dropped[subset] = False
        thinned = int((dropped & ~far).sum())
        far |= dropped
    inlying = points[~far]
    floor = _look_for_floor(points, triangles, ~far, seed)
    if up != "auto":
        up_direction = _axis(up)
    elif floor is not None:
        # A floor says which way is up, tilted off the axes or not.
        up_direction = floor.normal
        up = up_name(up_direction)
    else:
        up = detect_up(inlying)
        up_direction = _axis(up)
    turn = rotation_between(up_direction, [0.0, 0.0, 1.0])
    if units == "auto":
        units = _units_of_height(_height_along(inlying, up_direction), up)
    to_frame = np.eye(4)
    to_frame[:3, :3] = UNITS[units] * turn
    framed = points @ to_frame[:3, :3].T
    kept = ~far
    if floor is not None:
        # The floor's plane in the prepared frame; everything below it goes too.
        heights = UNITS[units] * (points[kept] @ floor.normal - floor.level)
        kept[kept] = heights >= FLOOR_CLEARANCE
    removed = {
        "outliers": int(far.sum()) - thinned,
        "thinned": thinned,
        "floor": int((~kept).sum() - far.sum()),
    }
    if triangles is not None:
        labels = mesh_components(triangles, len(points))
        # Floor points are removed before components count, so a floor
        # joined to the soles does not make the person one with the floor.
        labels = np.where(kept, labels, labels.max() + 1 + np.arange(len(points)))
        _, labels = np.unique(labels, return_inverse=True)
    else:
        labels = np.full(len(points), -1, dtype=np.int64)
        labels[kept] = cloud_components(framed[kept].astype(np.float32), CLOUD_CELL)
        labels[~kept] = labels.max() + 1 + np.arange(int((~kept).sum()))
    debris = _debris(labels.ravel()) & kept
    removed["debris"] = int(debris.sum())
    kept &= ~debris
    sizes = np.sort(np.bincount(labels.ravel()[kept]))[::-1]
    shares = tuple(float(size) / float(kept.sum()) for size in sizes[:3] if size > 0)
    if kept.sum() < MIN_POINTS:
        raise ValueError(
            f"only {int(kept.sum())} scan points are left after removing floor and debris"
        )
    renumber = np.full(len(points), -1, dtype=np.int64)
    renumber[kept] = np.arange(int(kept.sum()))
    kept_vertices = framed[kept].astype(np.float32)
    kept_faces = None
    if triangles is not None:
        whole = kept[triangles].all(axis=1)
        kept_faces = renumber[triangles[whole]].astype(np.int32)
        if len(kept_faces) == 0:
            kept_faces = None
        elif _signed_volume(kept_vertices, kept_faces) < 0:
            # Inward-facing triangles: turn them so signed distances read
            # negative inside the person.
            kept_faces = np.ascontiguousarray(kept_faces[:, ::-1])
    rng = np.random.default_rng(seed)
    if kept_faces is not None:
        sample_points, face_ids = sample_surface(kept_vertices, kept_faces, samples, seed=seed)
        sample_normals = face_normals(kept_vertices, kept_faces)[face_ids]
    else:
        count = min(samples, len(kept_vertices))
        chosen = np.sort(rng.choice(len(kept_vertices), size=count, replace=False))
        sample_points = kept_vertices[chosen]
        sample_normals = cloud_normals(kept_vertices)[chosen]
    return PreparedScan(
        vertices=kept_vertices,
        faces=kept_faces,
        samples=np.ascontiguousarray(sample_points, dtype=np.float32),
        normals=np.ascontiguousarray(sample_normals, dtype=np.float32),
        kept=kept,
        to_frame=to_frame,
        units=units,
        up=up,
        parts=shares,
        removed=removed,
        floor=floor,
    )
