"""Garment programs: a class's pattern drafted from its size table's
measurements (`sizer.patterns.sizes`), the same for every wearer.

Panels are drafted in their own plane seen from outside, x across and y
up from the hem. Panel and edge names say which side of the wearer they
are on; the `left`/`right` of a panel's edges are the wearer's.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sizer.patterns.panel import Edge, Panel, Pattern, Seam
from sizer.patterns.sizes import garment_measurements

__all__ = ["LEG_LENGTHS", "PROGRAMS", "leg_length_for", "pants", "pattern", "shorts", "t_shirt"]

# Trousers come in leg lengths as well as sizes (inseam change, m), as
# shops sell them (W32/L30): a shopper picks the one nearest their inseam.
LEG_LENGTHS = {"short": -0.05, "regular": 0.0, "long": 0.05}
# The hem of a well-chosen length ends this far above the body's inseam
# end (the sole): at the ankle, not on the foot.
HEM_ABOVE_SOLE = 0.06


def _torso_panel(name: str, m: dict[str, float], neck_drop: float, plus_x: str) -> Panel:
    """Front or back of a tee: `plus_x` is the wearer's side at +x ("left"
    for the front seen from the front, "right" for the back)."""
    minus_x = "right" if plus_x == "left" else "left"
    chest, hem = m["chest"] / 4, m["hem"] / 4
    length, shoulder, neck = m["length"], m["shoulder"] / 2, m["neck_width"] / 2
    underarm = length - m["armhole_depth"]
    shoulder_y = length - m["shoulder_drop"]

    def armhole(sign: float) -> tuple[tuple[float, float], ...]:
        return (
            (sign * chest, underarm),
            (sign * (shoulder + 0.3 * (chest - shoulder)), underarm),
            (sign * shoulder, underarm + 0.35 * (shoulder_y - underarm)),
            (sign * shoulder, shoulder_y),
        )

    deep = neck_drop / 0.75  # a cubic's middle reaches 3/4 of its controls' drop
    right_armhole = armhole(-1.0)[::-1]
    edges = (
        Edge.line("hem", (-hem, 0.0), (hem, 0.0)),
        Edge.line(f"side_{plus_x}", (hem, 0.0), (chest, underarm)),
        Edge.curve(f"armhole_{plus_x}", *armhole(1.0)),
        Edge.line(f"shoulder_{plus_x}", (shoulder, shoulder_y), (neck, length)),
        Edge.curve(
            "neck", (neck, length), (neck, length - deep), (-neck, length - deep), (-neck, length)
        ),
        Edge.line(f"shoulder_{minus_x}", (-neck, length), (-shoulder, shoulder_y)),
        Edge.curve(f"armhole_{minus_x}", *right_armhole),
        Edge.line(f"side_{minus_x}", (-chest, underarm), (-hem, 0.0)),
    )
    return Panel(name, edges)


def _sleeve(name: str, m: dict[str, float], armhole: float) -> Panel:
    """A set-in short sleeve: x across (0 on top of the arm), y from the
    cuff up to the top of the cap. Its cap height is chosen so each half
    of the cap is as long as the armhole it is sewn to. Edge `cap_plus`
    runs from the +x underarm to the top, `cap_minus` from the top to the
    -x underarm."""
    biceps, opening, length = m["biceps"] / 2, m["sleeve_opening"] / 2, m["sleeve_length"]

    def cap(height: float) -> Edge:
        base = length - height
        return Edge.curve(
            "cap_plus", (biceps, base), (biceps / 2, base), (biceps / 2, length), (0.0, length)
        )

    low, high = 0.01, length - 0.02
    for _ in range(40):  # the cap grows longer with its height
        mid = 0.5 * (low + high)
        low, high = (mid, high) if cap(mid).length < armhole else (low, mid)
    plus = cap(0.5 * (low + high))
    base = plus.start[1]
    minus = Edge("cap_minus", plus.control[::-1] * np.array([-1.0, 1.0]))
    return Panel(
        name,
        (
            Edge.line("cuff", (-opening, 0.0), (opening, 0.0)),
            Edge.line("underarm_plus", (opening, 0.0), (biceps, base)),
            plus,
            minus,
            Edge.line("underarm_minus", (-biceps, base), (-opening, 0.0)),
        ),
    )


def t_shirt(size: str) -> Pattern:
    """A crew-neck tee with set-in short sleeves: front, back and two
    sleeves (4 panels, 8 seams)."""
    m = garment_measurements("t-shirt", size)
    front = _torso_panel("front", m, m["front_neck_drop"], plus_x="left")
    back = _torso_panel("back", m, m["back_neck_drop"], plus_x="right")
    armhole = front.edge("armhole_left").length
    seams = [
        Seam("front", "side_left", "back", "side_left"),
        Seam("front", "side_right", "back", "side_right"),
        Seam("front", "shoulder_left", "back", "shoulder_left"),
        Seam("front", "shoulder_right", "back", "shoulder_right"),
    ]
    panels = {"front": front, "back": back}
    for side in ("left", "right"):
        sleeve = f"sleeve_{side}"
        panels[sleeve] = _sleeve(sleeve, m, armhole)
        # Seen from outside, the left sleeve's -x half faces forward and the
        # right sleeve's +x half does (each sleeve's top points away from
        # the body, its underarm seam hangs below the arm).
        front_cap, back_cap = (
            ("cap_minus", "cap_plus") if side == "left" else ("cap_plus", "cap_minus")
        )
        seams += [
            Seam("front", f"armhole_{side}", sleeve, front_cap),
            Seam("back", f"armhole_{side}", sleeve, back_cap),
            Seam(sleeve, "underarm_plus", sleeve, "underarm_minus"),
        ]
    return Pattern("t-shirt", panels, tuple(seams), meta=m)


def _leg_panel(m: dict[str, float], front: bool) -> Panel:
    """One leg's front or back, drafted for the wearer's left seen from
    the front (front) or the wearer's right seen from behind (back): the
    side seam at +x, the centre (crotch) seam at x <= 0."""
    offset = -0.01 if front else 0.01  # backs are cut wider than fronts
    hip = m["hip"] / 4 + offset
    waist = m["waist"] / 4 + offset
    extension = m["hip"] * (0.05 if front else 0.1)
    inseam, rise = m["inseam"], m["rise"]
    top = inseam + rise
    hip_y = top - 0.65 * rise
    knee_y = 0.45 * inseam
    thigh = m["thigh"] / 2 + 2 * offset
    centre = -extension + thigh / 2
    opening = m["leg_opening"] / 4 + offset
    # Trousers pass the knee; shorts end above it.
    half_knee = [m["knee"] / 4 + offset] if "knee" in m else []
    knee = [(centre + half, knee_y) for half in half_knee]
    inner_knee = [(centre - half, knee_y) for half in half_knee]
    return Panel(
        "leg",
        (
            Edge.line("hem", (centre - opening, 0.0), (centre + opening, 0.0)),
            Edge.polyline(
                "side",
                (centre + opening, 0.0),
                *knee,
                (-extension + thigh, inseam),
                (hip, hip_y),
                (waist, top),
            ),
            Edge.line("waist", (waist, top), (0.0, top)),
            Edge.curve(
                "centre",
                (0.0, top),
                (0.0, inseam + 0.25 * (top - inseam)),
                (-0.4 * extension, inseam),
                (-extension, inseam),
            ),
            Edge.polyline("inseam", (-extension, inseam), *inner_knee, (centre - opening, 0.0)),
        ),
    )


def leg_length_for(inseam_cm: float, size: str = "M") -> str:
    """The leg length whose hem ends nearest the ankle of a body with this
    inseam (cm; `sizer.body.measure`)."""
    regular = garment_measurements("pants", size)["inseam"]
    wanted = inseam_cm / 100 - HEM_ABOVE_SOLE
    return min(LEG_LENGTHS, key=lambda name: abs(regular + LEG_LENGTHS[name] - wanted))


def pants(size: str, leg: str = "regular") -> Pattern:
    """Straight-leg trousers: a front and a back per leg (4 panels, 6
    seams: centre front, centre back, two side seams, two inseams), in a
    leg length of `LEG_LENGTHS`."""
    if leg not in LEG_LENGTHS:
        raise ValueError(f"leg: expected one of {list(LEG_LENGTHS)}, got {leg!r}")
    m = garment_measurements("pants", size)
    m["inseam"] += LEG_LENGTHS[leg]
    return _legwear("pants", m)


def shorts(size: str) -> Pattern:
    """Shorts to mid-thigh: the trousers' four panels and six seams, cut
    above the knee."""
    return _legwear("shorts", garment_measurements("shorts", size))


def _legwear(name: str, m: dict[str, float]) -> Pattern:
    front, back = _leg_panel(m, front=True), _leg_panel(m, front=False)
    panels = {
        "front_left": front.renamed("front_left"),
        "front_right": front.mirrored().renamed("front_right"),
        "back_right": back.renamed("back_right"),
        "back_left": back.mirrored().renamed("back_left"),
    }
    seams = (
        Seam("front_left", "centre", "front_right", "centre"),
        Seam("back_right", "centre", "back_left", "centre"),
        Seam("front_left", "side", "back_left", "side"),
        Seam("back_right", "side", "front_right", "side"),
        Seam("front_left", "inseam", "back_left", "inseam"),
        Seam("back_right", "inseam", "front_right", "inseam"),
    )
    return Pattern(name, panels, seams, meta=m)


PROGRAMS: dict[str, Callable[..., Pattern]] = {"t-shirt": t_shirt, "pants": pants, "shorts": shorts}


def pattern(garment_class: str, size: str, **design: str) -> Pattern:
    """The pattern of `garment_class` in letter size `size`, with the
    program's design options (`pants(..., leg="short")`)."""
    if garment_class not in PROGRAMS:
        raise ValueError(f"no garment program for {garment_class!r}; have {sorted(PROGRAMS)}")
    return PROGRAMS[garment_class](size, **design)
