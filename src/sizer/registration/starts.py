"""Where the body fit starts: which way the feet say a standing person
faces, and which of the facing search's starts (the A-pose at several
headings, the other poses of `sizer.body.poses`) the fit goes on from."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FOOT_BAND",
    "MIN_FOOT_SHARE",
    "POSE_FAR_SHARE",
    "POSE_MARGIN",
    "choose_start",
    "feet_forward",
]

# Another pose's start must fit this much better than the A-pose's to win
# the facing search.
POSE_MARGIN = 0.2
# ... or leave less than half the share of the scan farther than 10 cm where
# the A-pose's leaves more than this.
POSE_FAR_SHARE = 0.05

FOOT_BAND = 0.07  # m above the lowest scan point: the feet
SHIN_BAND = (0.2, 0.4)  # m: the shins
MIN_FOOT_REACH = 0.02  # m: a smaller reach says nothing about the facing
# Feet seen this little say nothing either: a standing person's feet hold
# 1.8-4.8 % of a capture's samples; a three-camera cloud of a walking step
# in trousers 0.5-1.1 %, and there the feet pointed 157° off on one seed.
MIN_FOOT_SHARE = 0.015


def feet_forward(samples: NDArray[np.float32]) -> NDArray[np.float64] | None:
    """The horizontal direction (2,) the feet point to, from the shins'
    centroid to the feet's, or None when they do not reach out enough to
    tell (feet cut off, a long dress)."""
    heights = samples[:, 2] - samples[:, 2].min()
    feet = heights < FOOT_BAND
    shins = (heights > SHIN_BAND[0]) & (heights < SHIN_BAND[1])
    if feet.sum() < MIN_FOOT_SHARE * len(samples) or shins.sum() < 20:
        return None
    reach = samples[feet, :2].mean(axis=0) - samples[shins, :2].mean(axis=0)
    length = float(np.linalg.norm(reach))
    if length < MIN_FOOT_REACH:
        return None
    direction: NDArray[np.float64] = reach.astype(np.float64) / length
    return direction


def choose_start(poses: list[str], errors: list[float], far_shares: list[float]) -> int:
    """The start the fit goes on from, of starts in `poses` (names of
    `sizer.body.poses`, one "a-pose" at least) with their facing-stage
    `errors` and the share of the scan each leaves farther than 10 cm
    (`fit.FAR`).

    Scans are mostly taken in the A-pose, and another start that fits
    barely better pulls the fit towards its own pose: a T-pose start won an
    A-posed bare scan by 8 % and left the body 5.2 mm off it, against 2.4
    mm from the A-pose. So the best A-pose start is kept unless another
    reaches what it leaves out (it leaves over `POSE_FAR_SHARE` of the
    scan far away, the other under half of that: raised arms in a tee
    scored within 2 % of the A-pose, the robust distance saturating, but
    the A-pose left 12 % of the scan over 10 cm away and the arms-up start
    0.1 %), or fits better by `POSE_MARGIN`.
    """
    in_a_pose = [row for row, name in enumerate(poses) if name == "a-pose"]
    if not in_a_pose:
        raise ValueError("no start in the A-pose")
    best = min(in_a_pose, key=lambda row: errors[row])
    others = [row for row in range(len(poses)) if row not in in_a_pose]
    if not others:
        return best
    reaching = min(others, key=lambda row: far_shares[row])
    if far_shares[best] > POSE_FAR_SHARE and far_shares[reaching] < 0.5 * far_shares[best]:
        return reaching
    fitting = min(others, key=lambda row: errors[row])
    if errors[fitting] <= (1.0 - POSE_MARGIN) * errors[best]:
        return fitting
    return best
