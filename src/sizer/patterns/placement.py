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

SHOULDER_FOLD = 0.04  # m: radius of a top's fold over the shoulders
CLEARANCE = 0.015  # m: how far above the shoulders a top's seams start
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


def _t_shirt(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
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
    profile_heights = np.linspace(lm.crotch, lm.chest, 16)
    profile = body.horizontal_girths(profile_heights, ("torso", "hips"))

    def torso(panel: Panel, facing: float, plus_x: NDArray[np.float64]) -> Placement:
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

        placements[f"sleeve_{side}"] = sleeve
    return placements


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


_PLACERS = {"t-shirt": _t_shirt, "pants": _pants, "shorts": _pants}


def place(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
    """Per panel of `pattern`, its map from panel coordinates to 3-D start
    positions around `body`."""
    if pattern.name not in _PLACERS:
        raise ValueError(f"no placement for garment class {pattern.name!r}")
    return _PLACERS[pattern.name](pattern, body)
