"""How a garment fits a body: ease at the body's landmarks, how much of it
stands off the skin, how deep its folds are, and how much is inside.

- **ease** at a landmark is the garment's tape-measure girth minus the
  body's, in the same plane (`sizer.geometry.girth`): chest, waist and hip
  lines are horizontal (along the body's up axis) through the torso; the
  knee is across the leg at the knee joint (mean of both legs);
- **gap**: each garment vertex's distance to the body surface (signed:
  negative inside);
- **fold amplitude**: the standard deviation of the gap minus its smooth
  part (the gap averaged over about 5 cm of the garment's surface): a
  garment that follows the body has none, hanging cloth has folds of mm
  to cm.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays
from sizer.body.measurements import BodyMeasurements
from sizer.geometry.closest import MeshBVH
from sizer.geometry.sections import girth

__all__ = ["Fit", "fold_amplitude", "garment_fit", "smooth_on_mesh", "torso_ease"]

OFF_SKIN = 0.02  # m: a vertex this far from the body stands off the skin
INSIDE = 0.001  # m: a vertex deeper than this is inside the body
SMOOTHING_STEPS = 12  # neighbour averages: about 5 cm on a 12-15 mm mesh


@dataclass(frozen=True)
class Fit:
    """Fit of one garment on one body (cm for ease, mm for gaps).

    Attributes:
        ease: per landmark ("chest", "waist", "hip", "knee") that the
            garment covers, garment girth minus body girth (cm).
        off_skin: share of garment vertices more than 20 mm from the body.
        fold_amplitude: mm (see the module docstring).
        mean_gap: mean distance of the garment's vertices to the body (mm).
        gap_below_knee: mean distance of the vertices below the knee
            joints (mm), NaN where the garment has none.
        inside: share of vertices more than 1 mm inside the body.
    """

    ease: dict[str, float]
    off_skin: float
    fold_amplitude: float
    mean_gap: float
    gap_below_knee: float
    inside: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def smooth_on_mesh(
    values: NDArray[np.float64], faces: NDArray[np.int64], steps: int = SMOOTHING_STEPS
) -> NDArray[np.float64]:
    """`values` (V,) averaged `steps` times with each vertex's neighbours
    (itself included) over the mesh's edges."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    count = np.bincount(edges.ravel(), minlength=len(values)) + 1.0
    smooth = values.astype(np.float64).copy()
    for _ in range(steps):
        total = smooth.copy()
        np.add.at(total, edges[:, 0], smooth[edges[:, 1]])
        np.add.at(total, edges[:, 1], smooth[edges[:, 0]])
        smooth = total / count
    return smooth


def fold_amplitude(gap: NDArray[np.float64], faces: NDArray[np.int64]) -> float:
    """Standard deviation (same units as `gap`) of the gap minus its smooth
    part."""
    return float(np.std(gap - smooth_on_mesh(gap, faces)))


def torso_ease(
    vertices: Any, faces: Any, measurements: BodyMeasurements, torso_faces: Any | None = None
) -> dict[str, float]:
    """Ease (cm) at the chest, waist and hip lines the garment (V, 3), (F, 3)
    crosses: its girth there minus the body's. `torso_faces` (F,) bool
    keeps sleeves and hoods, which cross those planes in the A-pose, out
    of the girths."""
    points = np.asarray(_arrays.vertices_of(vertices), dtype=np.float64)
    lm = measurements.landmarks
    heights = points @ lm.up
    torso_mask = None if torso_faces is None else np.asarray(torso_faces, dtype=bool)
    ease = {}
    for name in ("chest", "waist", "hip"):
        height = getattr(lm, name)
        if heights.min() < height < heights.max():
            around = girth(points, faces, height * lm.up, lm.up, face_mask=torso_mask)
            ease[name] = around * 100 - getattr(measurements, name)
    return ease


def garment_fit(
    garment_vertices: Any,
    garment_faces: Any,
    body_vertices: Any,
    body_faces: Any = None,
    measurements: BodyMeasurements | None = None,
    knee_joints: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    ankle_joints: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    torso_faces: Any | None = None,
) -> Fit:
    """Measure how a draped garment fits its body.

    Call as `garment_fit(garment_vertices, garment_faces, body_vertices,
    body_faces, measurements)` or with mesh objects (a `trimesh.Trimesh`,
    a sizer `Mesh`) as `garment_fit(garment, body, measurements)`.

    Args:
        garment_vertices, garment_faces: the garment (metres).
        body_vertices, body_faces: the body under it.
        measurements: the body's (`sizer.body.measure`), for its landmarks
            and girths.
        knee_joints, ankle_joints: (left, right) joint positions; with them
            the knee ease and the gap below the knees are measured.
        torso_faces: optional (F,) bool: the garment faces that count for
            the torso girths (leave out sleeves that cross those planes).
    """
    body_mesh = _arrays.mesh_parts(garment_faces)
    if body_mesh is not None:  # garment_fit(garment, body, measurements, ...)
        if body_faces is not None or measurements is not None:
            raise ValueError("pass either two meshes or vertices and faces of each, not both")
        garment_mesh = _arrays.mesh_parts(garment_vertices)
        if garment_mesh is None:
            raise ValueError("garment_fit(garment, body, ...): the garment is no mesh object")
        measurements = body_vertices
        (garment_vertices, garment_faces), (body_vertices, body_faces) = garment_mesh, body_mesh
    measurements = _arrays.required(measurements, "measurements")
    body_faces = _arrays.required(body_faces, "body_faces")
    vertices = np.asarray(garment_vertices, dtype=np.float64)
    faces = np.asarray(garment_faces, dtype=np.int64)
    body_points = np.asarray(body_vertices, dtype=np.float64)
    body_triangles = np.asarray(body_faces, dtype=np.int64)
    up = measurements.landmarks.up
    heights = vertices @ up
    ease = torso_ease(vertices, faces, measurements, torso_faces)
    signed = MeshBVH(body_points, body_triangles).signed_distances(vertices).astype(np.float64)
    distance = np.abs(signed)
    below_knee = np.nan
    if knee_joints is not None and ankle_joints is not None:
        values = []
        for knee, ankle in zip(knee_joints, ankle_joints, strict=True):
            axis = ankle - knee
            near = np.linalg.norm(vertices - knee, axis=1) < 0.15
            if near.any() and heights.min() < knee @ up:
                values.append(girth(vertices, faces, knee, axis, 0.15))
        if values and all(v > 0 for v in values):
            ease["knee"] = float(np.mean(values)) * 100 - measurements.knee
        knee_height = float(np.mean([knee @ up for knee in knee_joints]))
        low = heights < knee_height
        if low.any():
            below_knee = float(distance[low].mean()) * 1000
    return Fit(
        ease={name: round(float(value), 2) for name, value in ease.items()},
        off_skin=float((distance > OFF_SKIN).mean()),
        fold_amplitude=fold_amplitude(signed, faces) * 1000,
        mean_gap=float(distance.mean()) * 1000,
        gap_below_knee=below_knee,
        inside=float((signed < -INSIDE).mean()),
    )
