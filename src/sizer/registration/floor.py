"""The floor a scan stands on, found in any orientation.

Body scanners and depth cameras often keep the floor (or a turntable)
under the feet, and a capture is not always levelled with its axes: the
scanner's frame may be tilted, or the whole scan turned. A floor is the
one large plane of a scan with the person on one side of it: found by
RANSAC over planes through single samples along their normals, refined by
least squares, and told from the person's own flat parts (a back, the
soles of a walking step) and from a wall behind them by its spread and by
the person standing on it. Its normal is then the person's up.

The units are not known yet when the floor is looked for, so its sizes are
shares of the scan's extent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Floor", "find_floor"]

# Samples this close to a plane (a share of the scan's extent) lie on it:
# 1.7 cm for a 1.7 m person, above a scanner's noise and the floor grid's
# own sampling.
FLOOR_TOLERANCE = 0.01
# A floor spreads wider than this share of the extent both ways across it;
# a person's flattest parts do not (a walking step's soles span 0.8 m front
# to back but 0.3 m across).
FLOOR_SPREAD = 0.35
# At least this share of the samples off the plane lie on the person's side.
ONE_SIDED = 0.97
# The person stands on it: taller along its normal than this share of their
# reach across it (a T-pose's span is its height; a wall behind a person
# has them a body's depth deep and a body tall across it).
STANDING = 0.6
# The person's footprint (what lies within `CONTACT_BAND` of the extent
# above the plane) spreads under this share of the floor both ways: a
# floor reaches beyond the feet (a walking step's: 0.6 of a 1.4 m floor),
# while a flat back, seen by one camera with nothing behind it, is
# flanked by the sides and arms as wide as itself (1.06-1.36).
FOOTPRINT = 0.8
CONTACT_BAND = 0.1
MIN_PERSON_SHARE = 0.02  # of the samples off the plane: a plane alone is no floor
NORMALS_AGREE = math.cos(math.radians(15.0))
PLANE_TRIALS = 200
CANDIDATES = 5  # the best trial planes tested as floors, most inliers first
AXIS_SNAP = math.radians(0.5)  # a floor this close to a coordinate axis is level with it


@dataclass(frozen=True)
class Floor:
    """A floor under the person.

    Attributes:
        normal: (3,) unit normal, from the floor towards the person (the
            scan's own frame), exactly a coordinate axis where the floor
            lies within `AXIS_SNAP` of one.
        level: `normal @ p` for the points p of the floor (scan units).
        share: the share of the samples that lie on it.
    """

    normal: NDArray[np.float64]
    level: float
    share: float


def _plane(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """The least-squares plane through `points` (P, 3): its unit normal and
    level."""
    centre = points.mean(axis=0)
    _, _, axes = np.linalg.svd(points - centre, full_matrices=False)
    normal = axes[2]
    return normal, float(normal @ centre)


def _snapped(normal: NDArray[np.float64]) -> NDArray[np.float64]:
    axis = int(np.argmax(np.abs(normal)))
    if math.acos(min(1.0, abs(float(normal[axis])))) < AXIS_SNAP:
        exact = np.zeros(3)
        exact[axis] = math.copysign(1.0, float(normal[axis]))
        return exact
    return normal


def _as_floor(
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    normal: NDArray[np.float64],
    level: float,
    extent: float,
) -> Floor | None:
    """The plane (`normal`, `level`) as a floor of `points`, or None where
    it is not one."""
    tolerance = FLOOR_TOLERANCE * extent
    for _ in range(2):  # refine on the inliers, then once more on the new ones
        on = (np.abs(points @ normal - level) < tolerance) & (
            np.abs(normals @ normal) > NORMALS_AGREE
        )
        if on.sum() < 10:
            return None
        normal, level = _plane(points[on])
    heights = points @ normal - level
    on = np.abs(heights) < tolerance
    off = np.abs(heights) > 3.0 * tolerance
    if off.sum() < MIN_PERSON_SHARE * len(points):
        return None
    above = float(np.mean(heights[off] > 0))
    if above < 0.5:
        normal, level, heights, above = -normal, -level, -heights, 1.0 - above
    if above < ONE_SIDED:
        return None
    # Two directions across the plane.
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    across_u = np.cross(normal, helper)
    across_u /= np.linalg.norm(across_u)
    across = np.stack([across_u, np.cross(normal, across_u)], axis=1)  # (3, 2)
    low, high = np.percentile(points[on] @ across, [2, 98], axis=0)
    spread = high - low  # (2,)
    if float(np.min(spread)) <= FLOOR_SPREAD * extent:
        return None
    contact = (heights > 3.0 * tolerance) & (
        heights < (3.0 * FLOOR_TOLERANCE + CONTACT_BAND) * extent
    )
    if contact.sum() < 10:
        return None
    low, high = np.percentile(points[contact] @ across, [2, 98], axis=0)
    if np.any(high - low > FOOTPRINT * spread):
        return None
    person = points[off & (heights > 0)]
    height = float(np.percentile(person @ normal - level, 99.5))
    low, high = np.percentile(person @ across, [0.5, 99.5], axis=0)
    if height < STANDING * float(np.max(high - low)):
        return None
    normal = _snapped(normal)
    level = float(np.median(points[on] @ normal))
    return Floor(normal=normal, level=level, share=float(on.mean()))


def find_floor(
    points: NDArray[np.floating], normals: NDArray[np.floating], seed: int = 0
) -> Floor | None:
    """The floor under the person in a sample of a scan, or None.

    Args:
        points: (S, 3) samples spread over the scan's surface (area-weighted
            for a mesh), in its own frame and units.
        normals: (S, 3) their normals (the sign is not used).
        seed: fixes the RANSAC trials.
    """
    samples = np.asarray(points, dtype=np.float64)
    directions = np.asarray(normals, dtype=np.float64)
    directions = directions / np.maximum(np.linalg.norm(directions, axis=1, keepdims=True), 1e-12)
    low, high = np.percentile(samples, [0.5, 99.5], axis=0)
    extent = float(np.max(high - low))
    if len(samples) < 10 or extent <= 0:
        return None
    rng = np.random.default_rng(seed)
    trials = rng.choice(len(samples), min(PLANE_TRIALS, len(samples)), replace=False)
    trial_normals = directions[trials]  # (T, 3)
    trial_levels = np.einsum("ti,ti->t", samples[trials], trial_normals)
    near = np.abs(samples @ trial_normals.T - trial_levels) < FLOOR_TOLERANCE * extent  # (S, T)
    near &= np.abs(directions @ trial_normals.T) > NORMALS_AGREE
    # The planes with most inliers first, each next one among the samples
    # the planes before it did not hold (trials on one plane are one try).
    untried = np.ones(len(samples), dtype=bool)
    for _ in range(CANDIDATES):
        counts = (near & untried[:, None]).sum(axis=0)
        trial = int(np.argmax(counts))
        if counts[trial] < 10:
            break
        floor = _as_floor(
            samples, directions, trial_normals[trial], float(trial_levels[trial]), extent
        )
        if floor is not None:
            return floor
        untried &= ~near[:, trial]
    return None
