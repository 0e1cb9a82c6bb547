"""Tops: the front and back round an elliptic cylinder of the garment's own
girth, folded in over the shoulders and kept clear of the arms; sleeves
round a cylinder along the upper arm (bent at the elbow when long);
collars standing up from the neckline; hoods round the head."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from sizer.body.data import REGIONS
from sizer.patterns.panel import Panel, Pattern
from sizer.patterns.placement.body import BodyPlacement, Placement
from sizer.patterns.placement.moulds import (
    GATHER,
    INFLATE,
    Ellipse,
    aspect_and_centre,
    panel_extent,
)

__all__ = ["place_top"]

LONG_SLEEVE = 0.35  # m: sleeves longer than this follow the forearm past the elbow
SHOULDER_FOLD = 0.04  # m: radius of a top's fold over the shoulders
CLEARANCE = 0.015  # m: how far above the shoulders a top's seams start
ARM_CLEARANCE = 0.012  # m: a top's mould stays this far inside of the arms
# Where the top of the shoulder under a top's seam is looked for: not on
# the head.
SHOULDER_REGIONS = ("torso", "neck", "upper_arm")


def place_top(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
    m = pattern.meta
    lm = body.measurements.landmarks
    up, right, forward = body.up, body.right, body.forward
    aspect, centre = aspect_and_centre(body, lm.chest, ("torso",))
    ellipse = Ellipse(aspect * 1.1)  # a little rounder than the body: clears the bust
    underarm_y = m["length"] - m["armhole_depth"]
    chest_stretch = max(GATHER, INFLATE * body.measurements.chest / 100 / m["chest"])
    chest = m["chest"] * chest_stretch
    seam_x = 0.5 * (m["neck_width"] + m["shoulder"]) / 2 * chest_stretch  # mid shoulder seam
    seam_y = m["length"] - 0.5 * m["shoulder_drop"]
    seam_lateral, seam_depth = ellipse.point(np.array([seam_x]), np.array([chest]))
    # Where the body's shoulder is under the middle of the shoulder seam.
    # A narrow top's seam (a vest's) is as far out as the ears: found on
    # the head, the vest started 27 cm above the shoulders, its armholes
    # above them and its sides over the arms.
    lateral = (body.vertices - centre) @ right
    near = np.abs(np.abs(lateral) - seam_lateral[0]) < 0.015
    near &= np.abs((body.vertices - centre) @ forward) < 0.08
    near &= np.isin(body.region_labels, [REGIONS.index(name) for name in SHOULDER_REGIONS])
    shoulder_top = float((body.vertices[near] @ up).max()) if near.any() else lm.chest + 0.15
    top = shoulder_top + CLEARANCE
    hinge_y = seam_y - np.pi / 2 * SHOULDER_FOLD - (float(seam_depth[0]) - SHOULDER_FOLD)
    hinge_height = top - SHOULDER_FOLD
    if "hip" in m:  # a top cut over the hip (the coat): its hem round both thighs
        hem_height = top - SHOULDER_FOLD - hinge_y
        profile_heights = np.linspace(min(hem_height, lm.crotch), lm.chest, 20)
        profile = body.horizontal_girths(profile_heights, ("torso", "hips", "thigh"))
    else:
        profile_heights = np.linspace(lm.crotch, lm.chest, 16)
        profile = body.horizontal_girths(profile_heights, ("torso", "hips"))

    arm_limits = _arm_limits(body, centre, float(body.joints["left_shoulder"] @ up) - 0.05)

    def torso(panel: Panel, facing: float, plus_x: NDArray[np.float64]) -> Placement:
        side_sign = float(plus_x @ right)  # +1 where the panel's +x is the wearer's right

        def placement(points: NDArray[np.float64]) -> NDArray[np.float64]:
            x, y = points[:, 0], points[:, 1]
            height = top - SHOULDER_FOLD - (hinge_y - y)
            _, half = panel_extent(panel, np.minimum(y, underarm_y))
            perimeter = np.where(y < underarm_y, 4 * half, m["chest"])
            under = np.interp(np.minimum(height, hinge_height), profile_heights, profile)
            stretch = np.maximum(INFLATE * under / perimeter, GATHER)
            stretch = np.where(y < underarm_y, stretch, chest_stretch)
            lateral, depth = ellipse.point(np.abs(x) * stretch, perimeter * stretch)
            s = y - hinge_y
            arc = np.pi / 2 * SHOULDER_FOLD
            bend = np.clip(s / SHOULDER_FOLD, 0.0, np.pi / 2)
            folded = s > 0
            depth = np.where(folded, depth - SHOULDER_FOLD * (1 - np.cos(bend)), depth)
            height = np.where(folded, top - SHOULDER_FOLD + SHOULDER_FOLD * np.sin(bend), height)
            flat = s > arc  # past the fold: straight in towards the mid-plane
            depth = np.where(flat, depth - (s - arc), depth)
            overshoot = np.maximum(-depth, 0.0)  # past the mid-plane: rise instead
            depth, height = depth + overshoot, height + overshoot
            # Never round the arms: cloth started inside an arm is pushed
            # out on its far side and stays wrapped round it.
            right_side = np.sign(x) * side_sign > 0
            limit = np.where(right_side, arm_limits[0](height), arm_limits[1](height))
            lateral = np.minimum(lateral, limit)
            return (
                centre
                + (np.sign(x) * lateral)[:, None] * plus_x
                + (facing * depth)[:, None] * forward
                + height[:, None] * up
            )

        return placement

    placements: dict[str, Placement] = {
        "front": torso(pattern.panels["front"], 1.0, -right),
        "back": torso(pattern.panels["back"], -1.0, right),
    }
    if "placket" in pattern.panels:  # drafted in the front's own coordinates
        placements["placket"] = placements["front"]
    if "sleeve_left" in pattern.panels:
        placements |= _sleeves(pattern, body)
    if "collar" in pattern.panels:
        placements["collar"] = _collar(pattern, placements, up)
    if "hood_left" in pattern.panels:
        placements |= _hood(pattern, placements, body)
    return placements


def _arm_limits(
    body: BodyPlacement, centre: NDArray[np.float64], below: float
) -> tuple[Callable[[NDArray[np.float64]], NDArray[np.float64]], ...]:
    """Per side (the wearer's right, then left), the largest lateral
    distance from `centre` a torso mould may reach at each height below
    `below` without entering that arm: `ARM_CLEARANCE` inside it, or
    halfway across a narrower gap between arm and torso; infinite where no
    arm is level or the arm lies against the torso (the cloth cannot pass
    between them there, and goes round both)."""

    def lateral_of(regions: tuple[str, ...]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        points = body.vertices[np.isin(body.region_labels, [REGIONS.index(n) for n in regions])]
        return points @ body.up, (points - centre) @ body.right

    arm_heights, arm_across = lateral_of(("upper_arm", "lower_arm", "hand"))
    torso_heights, torso_across = lateral_of(("torso", "hips"))
    bins = np.arange(float(arm_heights.min()), below, 0.01)
    limits = []
    for sign in (1.0, -1.0):
        arm_lateral, torso_lateral = sign * arm_across, sign * torso_across
        nearest = np.full(len(bins), np.inf)
        for k, low in enumerate(bins):
            arm = (arm_lateral > 0) & (arm_heights >= low - 0.01) & (arm_heights < low + 0.02)
            torso = (
                (torso_lateral > 0) & (torso_heights >= low - 0.01) & (torso_heights < low + 0.02)
            )
            if not arm.any() or not torso.any():
                continue
            inner, outer = float(arm_lateral[arm].min()), float(torso_lateral[torso].max())
            if inner > outer:
                nearest[k] = max(inner - ARM_CLEARANCE, 0.5 * (inner + outer))

        def limit(
            height: NDArray[np.float64], nearest: NDArray[np.float64] = nearest
        ) -> NDArray[np.float64]:
            index = np.clip(np.round((height - bins[0]) / 0.01).astype(int), 0, len(bins) - 1)
            inside = (height >= bins[0]) & (height < below)
            found: NDArray[np.float64] = np.where(inside, nearest[index], np.inf)
            return found

        limits.append(limit)
    return tuple(limits)


def _sleeves(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
    m = pattern.meta
    up, forward = body.up, body.forward
    placements: dict[str, Placement] = {}
    arm_stretch = max(GATHER, INFLATE * body.measurements.upper_arm / 100 / m["biceps"])
    for side in ("left", "right"):
        joint, elbow = body.joints[f"{side}_shoulder"], body.joints[f"{side}_elbow"]
        axis = (elbow - joint) / np.linalg.norm(elbow - joint)
        top_dir = up - (up @ axis) * axis
        top_dir /= np.linalg.norm(top_dir)
        # The top of the cap at the shoulder joint: placed at the torso's
        # shoulder point instead, the sleeve started tangled with the torso.
        shoulder = joint
        # The +x half of the left sleeve faces backwards, of the right one forwards.
        toward = -forward if side == "left" else forward
        around = toward - (toward @ axis) * axis - (toward @ top_dir) * top_dir
        around /= np.linalg.norm(around)
        length = m["sleeve_length"]

        panel = pattern.panels[f"sleeve_{side}"]
        cap_base = float(panel.edge("cap_plus").start[1])

        def sleeve(
            points: NDArray[np.float64],
            panel: Panel = panel,
            shoulder: NDArray[np.float64] = shoulder,
            axis: NDArray[np.float64] = axis,
            top_dir: NDArray[np.float64] = top_dir,
            around: NDArray[np.float64] = around,
            length: float = length,
            cap_base: float = cap_base,
        ) -> NDArray[np.float64]:
            # A cone: the sleeve's own girth at each height below the cap.
            _, half = panel_extent(panel, np.minimum(points[:, 1], cap_base))
            ring = np.maximum(half / np.pi, 1e-3)  # radius: girth 2 half over 2 pi
            angle = points[:, 0] / ring
            along = length - points[:, 1]
            ring = ring * arm_stretch
            return (
                shoulder
                + along[:, None] * axis
                + (ring * np.cos(angle))[:, None] * top_dir
                + (ring * np.sin(angle))[:, None] * around
            )

        placed: Placement = sleeve
        if m["sleeve_length"] > LONG_SLEEVE:
            placed = _bent(sleeve, shoulder, elbow, body.joints[f"{side}_wrist"])
        placements[f"sleeve_{side}"] = placed
        if f"cuff_{side}" in pattern.panels:  # drafted below the sleeve's opening
            placements[f"cuff_{side}"] = placed
    return placements


def _bent(
    straight: Placement,
    shoulder: NDArray[np.float64],
    elbow: NDArray[np.float64],
    wrist: NDArray[np.float64],
    bend: float = 0.05,
) -> Placement:
    """A long sleeve placed straight along the upper arm, turned at the
    elbow to follow the forearm: each ring below the elbow is rotated
    about the elbow, the turn spread over `bend` either side of it."""
    upper = (elbow - shoulder) / np.linalg.norm(elbow - shoulder)
    fore = (wrist - elbow) / np.linalg.norm(wrist - elbow)
    axis = np.cross(upper, fore)
    angle = float(np.arctan2(np.linalg.norm(axis), upper @ fore))
    axis /= max(float(np.linalg.norm(axis)), 1e-12)
    reach = float(np.linalg.norm(elbow - shoulder))

    def placement(points: NDArray[np.float64]) -> NDArray[np.float64]:
        placed = straight(points)
        along = (placed - shoulder) @ upper
        turn = angle * np.clip((along - reach + bend) / (2 * bend), 0.0, 1.0)
        relative = placed - elbow
        cos, sin = np.cos(turn)[:, None], np.sin(turn)[:, None]
        # Rodrigues' rotation of each point about the elbow.
        rotated = (
            relative * cos
            + np.cross(axis, relative) * sin
            + np.outer(relative @ axis, axis) * (1 - cos)
        )
        bent: NDArray[np.float64] = elbow + rotated
        return bent

    return placement


def _along_partner(
    pattern: Pattern, panel: str, edge: str, placements: dict[str, Placement]
) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """Where the points at fractions (n,) along `panel`'s `edge` start in
    3-D: at the matching points of the edge it is sewn to (run the other
    way), as that edge's panel is placed."""
    for seam in pattern.seams:
        if (seam.panel_b, seam.edge_b) == (panel, edge):
            other, other_edge = seam.panel_a, seam.edge_a
            break
        if (seam.panel_a, seam.edge_a) == (panel, edge):
            other, other_edge = seam.panel_b, seam.edge_b
            break
    else:
        raise ValueError(f"{panel}.{edge} is in no seam")
    partner = pattern.panels[other].edge(other_edge)

    def points(fractions: NDArray[np.float64]) -> NDArray[np.float64]:
        return placements[other](partner.at(1.0 - fractions))

    return points


def _pieces(panel: Panel, names: tuple[str, ...]) -> NDArray[np.float64]:
    """Cumulative lengths of the named consecutive edges, from 0."""
    return np.concatenate([[0.0], np.cumsum([panel.edge(name).length for name in names])])


def _ring(
    pattern: Pattern, panel: str, names: tuple[str, ...], placements: dict[str, Placement]
) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """3-D start points of positions s (n,) in [0, 1] along a panel's
    bottom made of the named edges, each on the edge it is sewn to."""
    bounds = _pieces(pattern.panels[panel], names)
    partners = [_along_partner(pattern, panel, name, placements) for name in names]

    def points(s: NDArray[np.float64]) -> NDArray[np.float64]:
        arc = np.clip(s, 0.0, 1.0) * bounds[-1]
        piece = np.clip(np.searchsorted(bounds, arc, side="right") - 1, 0, len(names) - 1)
        result = np.zeros((len(arc), 3))
        for k, partner in enumerate(partners):
            mine = piece == k
            if mine.any():
                fraction = (arc[mine] - bounds[k]) / (bounds[k + 1] - bounds[k])
                result[mine] = partner(fraction)
        return result

    return points


def _collar(
    pattern: Pattern, placements: dict[str, Placement], up: NDArray[np.float64]
) -> Placement:
    """A collar band standing straight up from the neckline it is sewn to."""
    names = ("front_left", "back", "front_right")
    bounds = _pieces(pattern.panels["collar"], names)
    ring = _ring(pattern, "collar", names, placements)

    def placement(points: NDArray[np.float64]) -> NDArray[np.float64]:
        base = ring(points[:, 0] / bounds[-1])
        placed: NDArray[np.float64] = base + points[:, 1:2] * up
        return placed

    return placement


def _hood(
    pattern: Pattern, placements: dict[str, Placement], body: BodyPlacement
) -> dict[str, Placement]:
    """The hood round the head: each half rises from its half of the
    neckline, its crown on the body's mid-plane behind the head, its face
    edge turning from the front of the neck to the side of the face; the
    rings widen with the panel (the crown's bulge)."""
    up = body.up
    result: dict[str, Placement] = {}
    for side in ("left", "right"):
        name = f"hood_{side}"
        panel = pattern.panels[name]
        # Each half's neck runs face -> back on the left, back -> face on
        # the mirrored right.
        pieces = ("neck_back", "neck_front") if side == "right" else ("neck_front", "neck_back")
        ring = _ring(pattern, name, pieces, placements)
        centre_ring = ring(np.linspace(0.0, 1.0, 33))
        centre = 0.5 * (centre_ring[0] + centre_ring[-1])  # centre front and centre back
        neck_width = float(np.ptp(panel.edge("neck_front").control[:, 0]))
        neck_width += float(np.ptp(panel.edge("neck_back").control[:, 0]))

        def placement(
            points: NDArray[np.float64],
            panel: Panel = panel,
            ring: Callable[[NDArray[np.float64]], NDArray[np.float64]] = ring,
            centre: NDArray[np.float64] = centre,
            neck_width: float = neck_width,
            mirrored: bool = side == "right",
        ) -> NDArray[np.float64]:
            x, y = points[:, 0], points[:, 1]
            low, high = panel_extent(panel, y)
            width = np.maximum(high - low, 1e-6)
            # The left half runs face -> back in +x, the right (mirrored) in -x.
            u = (high - x) / width if mirrored else (x - low) / width
            face = 0.3 * np.clip(y / 0.12, 0.0, 1.0) ** 2  # the face opens to the side
            from_face = face + (1.0 - face) * u
            base = ring(1.0 - from_face if mirrored else from_face)
            spread = np.maximum(width / neck_width, 0.6)[:, None]
            flat = base - (base @ up)[:, None] * up - (centre - (centre @ up) * up)
            placed: NDArray[np.float64] = (
                centre + flat * spread + (base @ up - centre @ up + y)[:, None] * up
            )
            return placed

        result[name] = placement
    return result
