"""The arrays that define a body model, independent of where they came from."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["REGIONS", "SMPL_JOINT_NAMES", "BodyModelData", "regions_from_weights"]

# Per-vertex region labels index into this tuple.
REGIONS = (
    "torso",
    "upper_arm",
    "lower_arm",
    "hand",
    "hips",
    "thigh",
    "shin",
    "foot",
    "neck",
    "head",
)

SMPL_JOINT_NAMES = (
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
)

# The region a vertex belongs to when a joint dominates its skinning: the
# body part that joint moves (a hip joint moves the thigh, and so on).
_JOINT_REGION = {
    "pelvis": "hips",
    "hip": "thigh",
    "spine": "torso",
    "collar": "torso",
    "knee": "shin",
    "ankle": "foot",
    "foot": "foot",
    "neck": "neck",
    "head": "head",
    "shoulder": "upper_arm",
    "elbow": "lower_arm",
    "wrist": "hand",
    "hand": "hand",
}


def regions_from_weights(weights: NDArray[Any], joint_names: tuple[str, ...]) -> NDArray[np.int8]:
    """Region label of each vertex from its dominant skinning joint.

    Joint names are matched by the part after a side prefix (`left_knee` is a
    knee); a joint name no rule covers raises ValueError.
    """
    joint_regions = []
    for name in joint_names:
        part = name.removeprefix("left_").removeprefix("right_").rstrip("0123456789")
        if part not in _JOINT_REGION:
            raise ValueError(f"joint {name!r} has no region rule")
        joint_regions.append(REGIONS.index(_JOINT_REGION[part]))
    dominant = np.asarray(weights).argmax(axis=1)
    labels: NDArray[np.int8] = np.asarray(joint_regions, dtype=np.int8)[dominant]
    return labels


def _require(array: NDArray[Any], name: str, shape: tuple[int | None, ...]) -> None:
    if array.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(array.shape, shape, strict=True)
    ):
        expected = "(" + ", ".join("?" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {expected}, got {array.shape}")


@dataclass(frozen=True, eq=False)
class BodyModelData:
    """Everything a `BodyModel` needs, as numpy arrays (float64 unless noted).

    Attributes:
        name: where the model came from (a path, or "default").
        template: (V, 3) rest vertices `T̄`, metres.
        faces: (F, 3) int32.
        shapedirs: (V, 3, S) shape directions per unit β.
        posedirs: (9 (J - 1), 3 V) pose correctives, or None.
        joint_regressor: (J, V) rows summing to ~1.
        weights: (V, J) skinning weights, rows summing to 1.
        parents: (J,) int64, -1 for the root, parents before children.
        joint_names: J names.
        region_labels: (V,) int8 indices into `REGIONS`.
        betas_mean, betas_cov: (S,), (S, S) the distribution `sample_betas`
            draws from (standard normal when the file does not say).
    """

    name: str
    template: NDArray[np.float64]
    faces: NDArray[np.int32]
    shapedirs: NDArray[np.float64]
    posedirs: NDArray[np.float64] | None
    joint_regressor: NDArray[np.float64]
    weights: NDArray[np.float64]
    parents: NDArray[np.int64]
    joint_names: tuple[str, ...]
    region_labels: NDArray[np.int8]
    betas_mean: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    betas_cov: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))

    def __post_init__(self) -> None:
        v = len(self.template)
        _require(self.template, "template", (None, 3))
        _require(self.faces, "faces", (None, 3))
        _require(self.shapedirs, "shapedirs", (v, 3, None))
        j = len(self.parents)
        _require(self.joint_regressor, "J_regressor", (j, v))
        _require(self.weights, "weights", (v, j))
        if self.posedirs is not None:
            _require(self.posedirs, "posedirs", (9 * (j - 1), 3 * v))
        _require(self.region_labels, "region labels", (v,))
        if len(self.joint_names) != j:
            raise ValueError(f"joint names: expected {j}, got {len(self.joint_names)}")
        if self.faces.size and (self.faces.min() < 0 or self.faces.max() >= v):
            raise ValueError(f"faces: indices must be in [0, {v})")
        if self.parents[0] != -1 or np.any(self.parents[1:] >= np.arange(1, j)):
            raise ValueError(
                "parents: expected the root first (-1) and every parent before its child"
            )
        s = self.shapedirs.shape[2]
        if self.betas_mean.size == 0:
            object.__setattr__(self, "betas_mean", np.zeros(s))
            object.__setattr__(self, "betas_cov", np.eye(s))
        _require(self.betas_mean, "betas mean", (s,))
        _require(self.betas_cov, "betas covariance", (s, s))

    @property
    def num_betas(self) -> int:
        return int(self.shapedirs.shape[2])
