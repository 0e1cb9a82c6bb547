"""Trousers and shorts round an ellipse about the pelvis above the hip line
and a cylinder along each leg below the crotch, blended in between; skirts
round an ellipse about the hips at each height."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sizer.patterns.panel import Panel, Pattern
from sizer.patterns.placement.body import BodyPlacement, Placement
from sizer.patterns.placement.moulds import (
    GATHER,
    INFLATE,
    Ellipse,
    aspect_and_centre,
    panel_extent,
)

__all__ = ["place_skirt", "place_trousers"]

CROTCH_DROP = 0.02  # m: trousers' crotch seam starts this far below the body's


def place_trousers(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
    m = pattern.meta
    lm = body.measurements.landmarks
    up, right, forward = body.up, body.right, body.forward
    aspect, centre = aspect_and_centre(body, lm.hip, ("hips", "thigh"))
    ellipse = Ellipse(aspect)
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
            low, high = panel_extent(panel, y)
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


def place_skirt(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
    """Front and back round an ellipse about the hips at each height (the
    body's aspect at the hip), the skirt's hip line on the body's; the
    waistband above, in the same coordinates."""
    m = pattern.meta
    lm = body.measurements.landmarks
    up, right, forward = body.up, body.right, body.forward
    aspect, centre = aspect_and_centre(body, lm.hip, ("hips", "thigh"))
    ellipse = Ellipse(aspect)
    waist_height = lm.hip + m["hip_depth"]
    length = m["length"]
    heights = np.linspace(waist_height - length, waist_height + m["waistband"], 16)
    profile = body.horizontal_girths(heights, ("torso", "hips", "thigh"))

    def half(panel: Panel, facing: float, plus_x: NDArray[np.float64]) -> Placement:
        def placement(points: NDArray[np.float64]) -> NDArray[np.float64]:
            x, y = points[:, 0], points[:, 1]
            height = waist_height + (y - length)
            _, extent = panel_extent(panel, np.minimum(y, length))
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
