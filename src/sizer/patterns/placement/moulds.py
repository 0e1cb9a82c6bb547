"""The moulds panels are wrapped onto: an arc-length parametrised ellipse,
a panel's width at each height, and the body's aspect and centre at a
height; with how much longer round than the body a mould is (`INFLATE`)
and how far a large garment's girth is gathered onto it (`GATHER`)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.patterns.panel import Panel
from sizer.patterns.placement.body import BodyPlacement

__all__ = ["GATHER", "INFLATE", "Ellipse", "aspect_and_centre", "panel_extent"]

# A mould is at least this much longer round than the body under it: a
# garment smaller than its wearer starts stretched round them, not inside.
INFLATE = 1.06
# A top's moulds follow the body (times INFLATE) even where the garment is
# larger, gathering its girth by down to this factor: started round a
# loose mould, a large tee's top had to fold in over a wide ledge above
# the shoulders and kept a horizontal crease across the chest; gathered,
# its excess girth falls into vertical folds as cloth hangs from the
# shoulders.
GATHER = 0.8
_ARC_TABLE = 2048


class Ellipse:
    """Arc-length parametrised ellipse of a fixed aspect (depth / width):
    arc 0 at the front, growing towards +lateral."""

    def __init__(self, aspect: float) -> None:
        phi = np.linspace(0.0, 2 * np.pi, _ARC_TABLE)
        self.lateral, self.depth = np.sin(phi), aspect * np.cos(phi)
        steps = np.hypot(np.diff(self.lateral), np.diff(self.depth))
        self.arc = np.concatenate([[0.0], np.cumsum(steps)])  # of the unit-width ellipse
        self.phi = phi

    def point(
        self, arc: NDArray[np.float64], perimeter: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(lateral, depth) at `arc` along an ellipse of `perimeter`."""
        scale = perimeter / self.arc[-1]  # half-width of the ellipse
        phi = np.interp(np.mod(arc / scale, self.arc[-1]), self.arc, self.phi)
        return scale * np.sin(phi), scale * self.depth[0] * np.cos(phi)


def panel_extent(panel: Panel, y: NDArray[np.float64]) -> tuple[NDArray[Any], NDArray[Any]]:
    """The panel's smallest and largest x at each height y."""
    ring = panel.outline(64)
    a, b = ring, np.roll(ring, -1, axis=0)
    low, high = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    yy = np.clip(y, ring[:, 1].min() + 1e-9, ring[:, 1].max() - 1e-9)[:, None]
    hits = (yy >= low) & (yy <= high) & (high > low)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = a[:, 0] + (yy - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return np.where(hits, x, np.inf).min(axis=1), np.where(hits, x, -np.inf).max(axis=1)


def aspect_and_centre(
    body: BodyPlacement, height: float, regions: tuple[str, ...]
) -> tuple[float, NDArray[np.float64]]:
    section = body.section(height, regions)
    if len(section) == 0 and "torso" not in regions:
        # The labels follow the skinning weights, not anatomy: on some
        # bodies the measured hip line lies just above the faces labelled
        # hips (5.6 cm against 5.0 on the full preset's s047), and the
        # section there is the torso's.
        section = body.section(height, (*regions, "torso"))
    if len(section) == 0:
        raise ValueError(f"no section of the body's {regions} at height {height:.3f} m")
    across, depth = section @ body.right, section @ body.forward
    width, thickness = np.ptp(across), np.ptp(depth)
    centre = 0.5 * (across.max() + across.min()) * body.right
    centre += 0.5 * (depth.max() + depth.min()) * body.forward
    return float(thickness / width), centre
