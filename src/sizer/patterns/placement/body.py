"""What placing a pattern needs to know of a body: its surface, joints,
tape measurements and region labels, with sections and girths through
them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.body.data import REGIONS
from sizer.body.measurements import BodyMeasurements, measure
from sizer.geometry.sections import girth, plane_section

__all__ = ["BodyPlacement", "Placement"]

# A panel's map from its flat coordinates (n, 2) to 3-D start positions (n, 3).
Placement = Callable[[NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class BodyPlacement:
    """What placing needs to know of a body (metres, its own frame).

    Attributes:
        vertices, faces: the body surface.
        joints: by SMPL joint name.
        measurements: its tape measurements and landmarks.
        region_labels: (V,) into `REGIONS`.
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    joints: dict[str, NDArray[np.float64]]
    measurements: BodyMeasurements
    region_labels: NDArray[np.int64]

    @staticmethod
    def of(
        vertices: Any, faces: Any, joints: Any, joint_names: tuple[str, ...], region_labels: Any
    ) -> BodyPlacement:
        points = np.asarray(vertices, dtype=np.float64)
        joint_points = np.asarray(joints, dtype=np.float64)
        labels = np.asarray(region_labels, dtype=np.int64)
        return BodyPlacement(
            vertices=points,
            faces=np.asarray(faces, dtype=np.int64),
            joints={name: joint_points[i] for i, name in enumerate(joint_names)},
            measurements=measure(points, faces, joint_points, joint_names, labels),
            region_labels=labels,
        )

    @property
    def up(self) -> NDArray[np.float64]:
        return self.measurements.landmarks.up

    @property
    def right(self) -> NDArray[np.float64]:
        return self.measurements.landmarks.right

    @property
    def forward(self) -> NDArray[np.float64]:
        return self.measurements.landmarks.forward

    def section(self, height: float, regions: tuple[str, ...]) -> NDArray[np.float64]:
        """Points (N, 3) of a horizontal section at `height` through faces
        of `regions` only."""
        wanted = [REGIONS.index(name) for name in regions]
        mask = np.isin(self.region_labels[self.faces], wanted).all(axis=1)
        return plane_section(self.vertices, self.faces, height * self.up, self.up, mask)

    def faces_in(self, regions: tuple[str, ...], side: str | None = None) -> NDArray[np.bool_]:
        """(F,) faces all of whose corners are in `regions` (and whose
        centroid is on the wearer's `side`, "left" or "right", if given)."""
        wanted = [REGIONS.index(name) for name in regions]
        mask: NDArray[np.bool_] = np.asarray(
            np.isin(self.region_labels[self.faces], wanted).all(axis=1)
        )
        if side is not None:
            across = (self.vertices[self.faces].mean(axis=1) - self.joints["pelvis"]) @ self.right
            mask &= across > 0 if side == "right" else across < 0
        return mask

    def horizontal_girths(
        self, heights: NDArray[np.float64], regions: tuple[str, ...]
    ) -> NDArray[np.float64]:
        """Tape girths (m) of horizontal sections at `heights` through `regions`."""
        mask = self.faces_in(regions)
        return np.array(
            [
                girth(self.vertices, self.faces, h * self.up, self.up, face_mask=mask)
                for h in heights
            ]
        )

    def limb_girths(
        self, start: str, end: str, fractions: NDArray[np.float64], regions: tuple[str, ...]
    ) -> NDArray[np.float64]:
        """Tape girths (m) across the bone from joint `start` to `end` (named
        with their side, e.g. "left_hip") at `fractions` along it."""
        a, b = self.joints[start], self.joints[end]
        mask = self.faces_in(regions, side=start.split("_")[0])
        return np.array(
            [
                girth(self.vertices, self.faces, a + f * (b - a), b - a, 0.15, mask)
                for f in fractions
            ]
        )
