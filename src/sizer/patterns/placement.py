"""Placing a pattern's panels around a body, ready to be sewn.

Each panel is wrapped onto a simple mould round the body part it covers,
so that the two edges of every seam start close together (a seam that
starts far apart closes violently in the simulation):

- tops: the front and back round an elliptic cylinder of the garment's
  own girth at each height (the body's aspect ratio at the chest), folded
  in over the shoulders so the shoulder seams meet on top; sleeves round a
  cylinder along the upper arm, the top of the cap at the shoulder;
- trousers: round an ellipse about the pelvis above the hip line, round a
  cylinder along each leg below the crotch, blended in between.

A panel point's distance across the panel is arc length round the mould,
so the cloth starts unstretched across wherever the mould's girth is the
garment's. Where a mould passes inside the body, the simulation's start
pushes the cloth out (`sizer.data.synth.sew`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.body.data import REGIONS
from sizer.body.measurements import BodyMeasurements, measure
from sizer.geometry.sections import girth, plane_section
from sizer.patterns.panel import Panel, Pattern

__all__ = ["BodyPlacement", "Placement", "place"]

Placement = Callable[[NDArray[np.float64]], NDArray[np.float64]]

LONG_SLEEVE = 0.35  # m: sleeves longer than this follow the forearm past the elbow
SHOULDER_FOLD = 0.04  # m: radius of a top's fold over the shoulders
CLEARANCE = 0.015  # m: how far above the shoulders a top's seams start
ARM_CLEARANCE = 0.012  # m: a top's mould stays this far inside of the arms
CROTCH_DROP = 0.02  # m: trousers' crotch seam starts this far below the body's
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


class _Ellipse:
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


def _extent(panel: Panel, y: NDArray[np.float64]) -> tuple[NDArray[Any], NDArray[Any]]:
    """The panel's smallest and largest x at each height y."""
    ring = panel.outline(64)
    a, b = ring, np.roll(ring, -1, axis=0)
    low, high = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    yy = np.clip(y, ring[:, 1].min() + 1e-9, ring[:, 1].max() - 1e-9)[:, None]
    hits = (yy >= low) & (yy <= high) & (high > low)
    with np.errstate(divide="ignore", invalid="ignore"):
        x = a[:, 0] + (yy - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return np.where(hits, x, np.inf).min(axis=1), np.where(hits, x, -np.inf).max(axis=1)


def _aspect_and_centre(
    body: BodyPlacement, height: float, regions: tuple[str, ...]
) -> tuple[float, NDArray[np.float64]]:
    section = body.section(height, regions)
    across, depth = section @ body.right, section @ body.forward
    width, thickness = np.ptp(across), np.ptp(depth)
    centre = 0.5 * (across.max() + across.min()) * body.right
    centre += 0.5 * (depth.max() + depth.min()) * body.forward
    return float(thickness / width), centre


def _top(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
    m = pattern.meta
    lm = body.measurements.landmarks
    up, right, forward = body.up, body.right, body.forward
    aspect, centre = _aspect_and_centre(body, lm.chest, ("torso",))
    ellipse = _Ellipse(aspect * 1.1)  # a little rounder than the body: clears the bust
    underarm_y = m["length"] - m["armhole_depth"]
    chest_stretch = max(GATHER, INFLATE * body.measurements.chest / 100 / m["chest"])
    chest = m["chest"] * chest_stretch
    seam_x = 0.5 * (m["neck_width"] + m["shoulder"]) / 2 * chest_stretch  # mid shoulder seam
    seam_y = m["length"] - 0.5 * m["shoulder_drop"]
    seam_lateral, seam_depth = ellipse.point(np.array([seam_x]), np.array([chest]))
    # Where the body's shoulder is under the middle of the shoulder seam.
    lateral = (body.vertices - centre) @ right
    near = np.abs(np.abs(lateral) - seam_lateral[0]) < 0.015
    near &= np.abs((body.vertices - centre) @ forward) < 0.08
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
            _, half = _extent(panel, np.minimum(y, underarm_y))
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
            _, half = _extent(panel, np.minimum(points[:, 1], cap_base))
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
            low, high = _extent(panel, y)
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


def _pants(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
    m = pattern.meta
    lm = body.measurements.landmarks
    up, right, forward = body.up, body.right, body.forward
    aspect, centre = _aspect_and_centre(body, lm.hip, ("hips", "thigh"))
    ellipse = _Ellipse(aspect)
    inseam, rise = m["inseam"], m["rise"]
    top_y = inseam + rise
    hip_y = top_y - 0.65 * rise
    knee_y = 0.45 * inseam
    crotch = lm.crotch - CROTCH_DROP
    pelvis_heights = np.linspace(lm.crotch, crotch + rise + 0.02, 12)
    pelvis_profile = body.horizontal_girths(pelvis_heights, ("torso", "hips", "thigh"))
    fractions = np.linspace(0.1, 1.0, 10)
    leg_profiles = {
        side: body.limb_girths(f"{side}_hip", f"{side}_ankle", fractions, ("hips", "thigh", "shin"))
        for side in ("left", "right")
    }

    def leg_girth(y: NDArray[np.float64]) -> NDArray[np.float64]:
        if "knee" in m:  # trousers; shorts end above the knee
            heights, girths = [0.0, knee_y, inseam], [m["leg_opening"], m["knee"], m["thigh"]]
        else:
            heights, girths = [0.0, inseam], [m["leg_opening"], m["thigh"]]
        girth: NDArray[np.float64] = np.interp(y, heights, girths)
        return girth

    def panel_placement(name: str) -> Placement:
        panel = pattern.panels[name]
        facing = 1.0 if name.startswith("front") else -1.0
        side = "left" if name.endswith("left") else "right"
        lateral_dir = -right if side == "left" else right
        # Drafted with the side seam at +x unless mirrored.
        mirrored = (name == "front_right") or (name == "back_left")
        hip, ankle = body.joints[f"{side}_hip"], body.joints[f"{side}_ankle"]

        def placement(points: NDArray[np.float64]) -> NDArray[np.float64]:
            x, y = points[:, 0], points[:, 1]
            low, high = _extent(panel, y)
            across = np.clip((x - low) / np.maximum(high - low, 1e-9), 0.0, 1.0)
            nu = 1.0 - across if mirrored else across  # 0 at the centre, 1 at the side
            height = crotch + (y - inseam)
            # Round the leg: from the inner side (nu 0) over the front or
            # back to the outer side (nu 1).
            t = (hip @ up - height) / (hip @ up - ankle @ up)
            leg_centre = hip + t[:, None] * (ankle - hip)
            under = np.interp(t, fractions, leg_profiles[side])
            radius = np.maximum(leg_girth(y), INFLATE * under) / (2 * np.pi)
            theta = np.pi * (1.0 - nu)
            leg = (
                leg_centre
                + (radius * np.cos(theta))[:, None] * lateral_dir
                + (facing * radius * np.sin(theta))[:, None] * forward
            )
            leg += (height - leg @ up)[:, None] * up
            # Round the pelvis: a quarter of the ellipse, centre to side.
            perimeter = np.interp(y, [hip_y, top_y], [m["hip"], m["waist"]])
            perimeter = np.maximum(
                perimeter, INFLATE * np.interp(height, pelvis_heights, pelvis_profile)
            )
            quarter = nu * perimeter / 4
            lateral, depth = ellipse.point(quarter, perimeter)
            pelvis = (
                centre
                + lateral[:, None] * lateral_dir
                + (facing * depth)[:, None] * forward
                + height[:, None] * up
            )
            blend = np.clip((y - inseam) / (hip_y - inseam), 0.0, 1.0)[:, None]
            placed: NDArray[np.float64] = (1 - blend) * leg + blend * pelvis
            return placed

        return placement

    return {name: panel_placement(name) for name in pattern.panels}


def _skirt(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
    """Front and back round an ellipse about the hips at each height (the
    body's aspect at the hip), the skirt's hip line on the body's; the
    waistband above, in the same coordinates."""
    m = pattern.meta
    lm = body.measurements.landmarks
    up, right, forward = body.up, body.right, body.forward
    aspect, centre = _aspect_and_centre(body, lm.hip, ("hips", "thigh"))
    ellipse = _Ellipse(aspect)
    waist_height = lm.hip + m["hip_depth"]
    length = m["length"]
    heights = np.linspace(waist_height - length, waist_height + m["waistband"], 16)
    profile = body.horizontal_girths(heights, ("torso", "hips", "thigh"))

    def half(panel: Panel, facing: float, plus_x: NDArray[np.float64]) -> Placement:
        def placement(points: NDArray[np.float64]) -> NDArray[np.float64]:
            x, y = points[:, 0], points[:, 1]
            height = waist_height + (y - length)
            _, extent = _extent(panel, np.minimum(y, length))
            perimeter = 4 * extent
            under = np.interp(height, heights, profile)
            stretch = np.maximum(INFLATE * under / perimeter, GATHER)
            lateral, depth = ellipse.point(np.abs(x) * stretch, perimeter * stretch)
            placed: NDArray[np.float64] = (
                centre
                + (np.sign(x) * lateral)[:, None] * plus_x
                + (facing * depth)[:, None] * forward
                + height[:, None] * up
            )
            return placed

        return placement

    front, back = pattern.panels["front"], pattern.panels["back"]
    return {
        "front": half(front, 1.0, -right),
        "back": half(back, -1.0, right),
        "band_front": half(front, 1.0, -right),
        "band_back": half(back, -1.0, right),
    }


_PLACERS = {
    **dict.fromkeys(("t-shirt", "polo", "shirt", "dress-shirt", "hoodie", "vest", "coat"), _top),
    "pants": _pants,
    "shorts": _pants,
    "skirt": _skirt,
}


def place(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
    """Per panel of `pattern`, its map from panel coordinates to 3-D start
    positions around `body`."""
    if pattern.name not in _PLACERS:
        raise ValueError(f"no placement for garment class {pattern.name!r}")
    return _PLACERS[pattern.name](pattern, body)
