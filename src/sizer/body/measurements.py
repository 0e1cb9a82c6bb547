"""Tape-measure body measurements of any body-model output, in centimetres.

Girths are convex hulls of plane sections (`sizer.geometry.girth`): what a
tape laid round the body reads. Torso girths are horizontal cuts (normal
along the body's up axis, pelvis to neck) through the torso, hips and
thigh regions only, so the hanging arms of the A-pose are left out. Limb
girths are cuts across the bone through that limb's own regions, within
20 cm of the bone. Where each is taken:

| measurement | where |
|---|---|
| height | top of the head to the lowest point (the soles), along up |
| chest (bust) | largest torso girth from the spine2 joint up to 6 cm below the shoulder joints |
| underbust | smallest torso girth 4 to 14 cm below the chest line (at 1.70 m; scaled by height) |
| waist | smallest torso girth between the chest line and the pelvis joint |
| hip | largest girth (torso, hips, thighs) from crotch + 4 cm to pelvis joint + 8 cm |
| thigh | 20 % of the way from hip to knee joint, across the thigh |
| knee | at the knee joint, across the leg |
| calf | largest girth across the shin from 20 % to 60 % of the way from knee to ankle |
| upper arm | halfway from shoulder to elbow joint, across the upper arm region |
| wrist | at the wrist joint, across the forearm |
| neck | halfway from the neck joint to the head joint, across the neck |
| shoulder width | breadth of torso and upper arms at the shoulder joints' height (left-right) |
| arm length | shoulder to elbow to wrist joint |
| inseam | crotch height above the soles |

The crotch is the lowest point of the hips region within 3 cm of the
body's mid-plane. Measurements of a left/right pair are their mean.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays
from sizer.body.data import REGIONS
from sizer.geometry.sections import girth

__all__ = ["BodyMeasurements", "Landmarks", "body_frame", "measure"]

LIMB_RADIUS = 0.2  # m: a limb section is taken within this distance of its bone
_STEPS = 15  # heights tried when searching a largest or smallest girth
# The underbust's window is in proportion to the height: in fixed
# centimetres it covered less of a larger body, and a sampled adult
# scaled by 1.1 measured 1.15 times the underbust (its smallest girth had
# been at the window's far end).
UNDERBUST_WINDOW = (0.04, 0.14)  # m below the chest line at REFERENCE_HEIGHT
REFERENCE_HEIGHT = 1.70


@dataclass(frozen=True)
class Landmarks:
    """Heights (m, along `up`, from the origin) and the body's frame.

    Attributes:
        up, right, forward: (3,) unit axes of the body: pelvis to neck; the
            body's right (left shoulder to right shoulder, made orthogonal
            to up); forward = up x right, the way the body faces.
        floor, crown: lowest and highest surface points along up.
        chest, waist, hip, crotch: heights of those lines.
    """

    up: NDArray[np.float64]
    right: NDArray[np.float64]
    forward: NDArray[np.float64]
    floor: float
    crown: float
    chest: float
    waist: float
    hip: float
    crotch: float


@dataclass(frozen=True)
class BodyMeasurements:
    """Body measurements in cm (see the module docstring for where)."""

    height: float
    chest: float
    underbust: float
    waist: float
    hip: float
    thigh: float
    knee: float
    calf: float
    upper_arm: float
    wrist: float
    neck: float
    shoulder_width: float
    arm_length: float
    inseam: float
    landmarks: Landmarks

    def as_dict(self) -> dict[str, float]:
        """The measurements (not the landmarks) as `{name_cm: value}`."""
        return {f"{k}_cm": round(float(v), 2) for k, v in asdict(self).items() if k != "landmarks"}


def body_frame(joints: NDArray[np.float64], joint_names: tuple[str, ...]) -> NDArray[np.float64]:
    """(3, 3) rows up, right, forward of a body from its joints: up from
    the pelvis to the neck, right from the left to the right shoulder
    (orthogonalised), forward = up x right, the way a body faces."""
    position = {name: joints[joint_names.index(name)] for name in _needed(joint_names)}
    up = position["neck"] - position["pelvis"]
    up /= np.linalg.norm(up)
    right = position["right_shoulder"] - position["left_shoulder"]
    right -= (right @ up) * up
    right /= np.linalg.norm(right)
    forward = np.cross(up, right)
    return np.stack([up, right, forward])


def measure(
    vertices: Any,
    faces: Any | None = None,
    joints: Any = None,
    joint_names: tuple[str, ...] | None = None,
    region_labels: Any = None,
) -> BodyMeasurements:
    """Measure one body surface.

    Args:
        vertices: (V, 3) the body's surface in metres (any pose close to
            standing: the A-pose or a T-pose); or a mesh object (a
            `trimesh.Trimesh`, a sizer `Mesh`) in the body model's vertex
            order: `measure(mesh, joints=..., joint_names=..., region_labels=...)`.
        faces: (F, 3).
        joints: (J, 3) its joints, named by `joint_names` (SMPL's names).
        region_labels: (V,) indices into `sizer.body.REGIONS`.

    Example: `out = model(betas)`; `measure(out.vertices[0], model.faces,
    out.joints[0], model.joint_names, model.region_labels)`.
    """
    vertices, faces, joints, joint_names, region_labels = _arrays.mesh_arrays(
        vertices, faces, joints, joint_names, region_labels
    )
    joints = _arrays.required(joints, "joints")
    joint_names = _arrays.required(joint_names, "joint_names")
    region_labels = _arrays.required(region_labels, "region_labels")
    points = _numpy(vertices, "vertices", (None, 3))
    triangles = _numpy(faces, "faces", (None, 3)).astype(np.int64)
    joint_points = _numpy(joints, "joints", (len(joint_names), 3))
    labels = _numpy(region_labels, "region_labels", (len(points),)).astype(np.int64)
    if triangles.size and (triangles.min() < 0 or triangles.max() >= len(points)):
        raise ValueError(f"faces: indices outside 0..{len(points) - 1}")
    up, right, forward = body_frame(joint_points, joint_names)
    joint = {name: joint_points[joint_names.index(name)] for name in _needed(joint_names)}
    heights = points @ up
    # A face belongs to a region when all three corners do.
    face_regions = labels[triangles]

    def faces_in(*names: str) -> NDArray[np.bool_]:
        wanted = [REGIONS.index(name) for name in names]
        inside: NDArray[np.bool_] = np.asarray(np.isin(face_regions, wanted).all(axis=1))
        return inside

    trunk = faces_in("torso", "hips", "thigh")
    centre = joint["pelvis"]

    def torso_girth(height: float) -> float:
        point = centre + (height - centre @ up) * up
        return girth(points, triangles, point, up, face_mask=trunk)

    def search(low: float, high: float, pick: Any) -> tuple[float, float]:
        tried = [(torso_girth(h), h) for h in np.linspace(low, high, _STEPS)]
        value, height = pick(tried)
        return value, float(height)

    floor, crown = float(heights.min()), float(heights.max())
    shoulder_height = float(np.mean([joint[f"{s}_shoulder"] @ up for s in ("left", "right")]))
    chest, chest_height = search(float(joint["spine2"] @ up), shoulder_height - 0.06, max)
    proportion = (crown - floor) / REFERENCE_HEIGHT
    nearest, farthest = (proportion * offset for offset in UNDERBUST_WINDOW)
    underbust, _ = search(chest_height - farthest, chest_height - nearest, min)
    waist, waist_height = search(float(centre @ up), chest_height, min)
    hips_region = labels == REGIONS.index("hips")
    mid = np.abs((points - centre) @ right) < 0.03
    crotch_candidates = heights[hips_region & mid]
    crotch = float(crotch_candidates.min()) if len(crotch_candidates) else float(centre @ up)
    hip, hip_height = search(crotch + 0.04, float(centre @ up) + 0.08, max)

    def limb(a: str, b: str, fraction: float, regions: tuple[str, ...]) -> float:
        values = []
        for side in ("left", "right"):
            start, end = joint[f"{side}_{a}"], joint[f"{side}_{b}"]
            point = start + fraction * (end - start)
            mask = faces_in(*regions) & _side_faces(points, triangles, centre, right, side)
            values.append(girth(points, triangles, point, end - start, LIMB_RADIUS, mask))
        return float(np.mean(values))

    leg = ("hips", "thigh", "shin")
    calf = max(limb("knee", "ankle", f, ("shin",)) for f in np.linspace(0.2, 0.6, 9))
    neck_point = 0.5 * (joint["neck"] + joint["head"])
    neck_mask = faces_in("neck", "head", "torso")
    neck = girth(points, triangles, neck_point, joint["head"] - joint["neck"], 0.15, neck_mask)
    band = np.abs(heights - shoulder_height) < 0.015
    band &= np.isin(labels, [REGIONS.index("torso"), REGIONS.index("upper_arm")])
    across = points[band] @ right
    arm_length = np.mean(
        [
            np.linalg.norm(joint[f"{s}_elbow"] - joint[f"{s}_shoulder"])
            + np.linalg.norm(joint[f"{s}_wrist"] - joint[f"{s}_elbow"])
            for s in ("left", "right")
        ]
    )
    cm = 100.0
    return BodyMeasurements(
        height=(crown - floor) * cm,
        chest=chest * cm,
        underbust=underbust * cm,
        waist=waist * cm,
        hip=hip * cm,
        thigh=limb("hip", "knee", 0.2, leg) * cm,
        knee=limb("knee", "ankle", 0.0, leg) * cm,
        calf=calf * cm,
        upper_arm=limb("shoulder", "elbow", 0.5, ("upper_arm",)) * cm,
        wrist=limb("wrist", "hand", 0.0, ("lower_arm", "hand")) * cm,
        neck=neck * cm,
        shoulder_width=float(across.max() - across.min()) * cm if len(across) else 0.0,
        arm_length=float(arm_length) * cm,
        inseam=(crotch - floor) * cm,
        landmarks=Landmarks(
            up=up,
            right=right,
            forward=forward,
            floor=floor,
            crown=crown,
            chest=chest_height,
            waist=waist_height,
            hip=hip_height,
            crotch=crotch,
        ),
    )


def _side_faces(
    points: NDArray[np.float64],
    triangles: NDArray[np.int64],
    centre: NDArray[np.float64],
    right: NDArray[np.float64],
    side: str,
) -> NDArray[np.bool_]:
    """Faces whose centroid is on the body's `side` of its mid-plane."""
    across = (points[triangles].mean(axis=1) - centre) @ right
    on_side: NDArray[np.bool_] = across > 0 if side == "right" else across < 0
    return on_side


def _needed(joint_names: tuple[str, ...]) -> tuple[str, ...]:
    needed: tuple[str, ...] = ("pelvis", "spine2", "neck", "head")
    needed += tuple(
        f"{side}_{part}"
        for side in ("left", "right")
        for part in ("shoulder", "elbow", "wrist", "hand", "hip", "knee", "ankle")
    )
    missing = [name for name in needed if name not in joint_names]
    if missing:
        raise ValueError(f"joint_names: measuring needs SMPL's joint names; missing {missing}")
    return needed


def _numpy(value: Any, name: str, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    if hasattr(value, "detach"):
        value = value.detach().cpu().numpy()
    array = np.asarray(value, dtype=np.float64)
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape, strict=True)
    ):
        raise ValueError(f"{name}: expected shape {shape}, got {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name}: contains NaN or infinite values")
    return array
