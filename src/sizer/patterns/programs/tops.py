"""The tops' programs: a front and a back (the tee's block), set-in
sleeves (into cuffs where the size table has a cuff), a collar band, a
placket or a hood."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sizer.patterns.design import REGULAR, Design
from sizer.patterns.panel import Edge, Panel, Pattern, Seam, bezier
from sizer.patterns.programs.drafting import measurements

__all__ = ["coat", "dress_shirt", "hoodie", "polo", "shirt", "t_shirt", "vest"]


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
    if "hip" in m:  # long tops (the coat) are cut over the hip
        hip, hip_y = m["hip"] / 4, m["hip_height"]
        side = Edge.polyline(f"side_{plus_x}", (hem, 0.0), (hip, hip_y), (chest, underarm))
        other = Edge.polyline(f"side_{minus_x}", (-chest, underarm), (-hip, hip_y), (-hem, 0.0))
    else:
        side = Edge.line(f"side_{plus_x}", (hem, 0.0), (chest, underarm))
        other = Edge.line(f"side_{minus_x}", (-chest, underarm), (-hem, 0.0))
    edges = (
        Edge.line("hem", (-hem, 0.0), (hem, 0.0)),
        side,
        Edge.curve(f"armhole_{plus_x}", *armhole(1.0)),
        Edge.line(f"shoulder_{plus_x}", (shoulder, shoulder_y), (neck, length)),
        Edge.curve(
            "neck", (neck, length), (neck, length - deep), (-neck, length - deep), (-neck, length)
        ),
        Edge.line(f"shoulder_{minus_x}", (-neck, length), (-shoulder, shoulder_y)),
        Edge.curve(f"armhole_{minus_x}", *right_armhole),
        other,
    )
    return Panel(name, edges)


def _split_cubic(
    control: NDArray[np.float64], t: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The two cubic Bézier control polygons of a cubic cut at `t` (de
    Casteljau)."""
    a, b, c, d = control
    ab, bc, cd = a + t * (b - a), b + t * (c - b), c + t * (d - c)
    abc, bcd = ab + t * (bc - ab), bc + t * (cd - bc)
    middle = abc + t * (bcd - abc)
    return np.array([a, ab, abc, middle]), np.array([middle, bcd, cd, d])


def _at_x(control: NDArray[np.float64], x: float) -> float:
    """The parameter where a cubic that runs monotonically in x reaches `x`."""
    low, high = 0.0, 1.0
    increasing = control[-1, 0] > control[0, 0]
    for _ in range(60):
        mid = 0.5 * (low + high)
        beyond = bezier(control, np.array([mid]))[0, 0] > x
        low, high = (low, mid) if beyond == increasing else (mid, high)
    return 0.5 * (low + high)


def _open_neck(panel: Panel, plus_x: str, slot: tuple[float, float] | None = None) -> Panel:
    """The panel's neck cut in two at its centre, `neck_<plus_x>` from the
    +x shoulder in and `neck_<other>` out to the -x one (for a collar or a
    hood open at the front); with `slot` (width, depth), a placket slot is
    cut down from the neck between the two halves."""
    minus_x = "right" if plus_x == "left" else "left"
    edges: list[Edge] = []
    for edge in panel.edges:
        if edge.name != "neck":
            edges.append(edge)
            continue
        half = 0.0 if slot is None else slot[0] / 2
        first, _ = _split_cubic(edge.control, _at_x(edge.control, half))
        _, second = _split_cubic(edge.control, _at_x(edge.control, -half))
        edges.append(Edge(f"neck_{plus_x}", first))
        if slot is not None:
            top = float(first[-1, 1])
            bottom = top - slot[1]
            edges += [
                Edge.line("slot_plus", (half, top), (half, bottom)),
                Edge.line("slot_bottom", (half, bottom), (-half, bottom)),
                Edge.line("slot_minus", (-half, bottom), (-half, top)),
            ]
            second = second.copy()
            second[0, 1] = top  # the two halves end level with the slot
        edges.append(Edge(f"neck_{minus_x}", second))
    return Panel(panel.name, tuple(edges))


def _band(name: str, pieces: list[tuple[str, float]], height: float) -> Panel:
    """A straight band (collar, waistband), x along its length and y up:
    its bottom in named pieces of the given lengths, sewn to what it
    finishes; ends `end_start` (x = 0) and `end_finish`; top `top`."""
    edges, x = [], 0.0
    for piece, length in pieces:
        edges.append(Edge.line(piece, (x, 0.0), (x + length, 0.0)))
        x += length
    edges += [
        Edge.line("end_finish", (x, 0.0), (x, height)),
        Edge.line("top", (x, height), (0.0, height)),
        Edge.line("end_start", (0.0, height), (0.0, 0.0)),
    ]
    return Panel(name, tuple(edges))


def _cuff(name: str, girth: float, height: float) -> Panel:
    """A cuff drafted in its sleeve's coordinates, below the sleeve's
    opening (y from -height to 0): its top is sewn to the sleeve's `cuff`
    edge, its sides to each other, its bottom is the opening."""
    half = girth / 2
    return Panel(
        name,
        (
            Edge.line("opening", (-half, -height), (half, -height)),
            Edge.line("side_plus", (half, -height), (half, 0.0)),
            Edge.line("top", (half, 0.0), (-half, 0.0)),
            Edge.line("side_minus", (-half, 0.0), (-half, -height)),
        ),
    )


def _hood_half(neck_front: float, neck_back: float, height: float) -> Panel:
    """The wearer's left half of a two-panel hood seen from its left, x
    from the face towards the back, y up from the neck seam: its neck in a
    front and a back piece, the crown sewn to the other half."""
    back = neck_front + neck_back
    depth = back + 0.03  # the crown bulges behind the neck seam
    return Panel(
        "hood_left",
        (
            Edge.line("neck_front", (0.0, 0.0), (neck_front, 0.0)),
            Edge.line("neck_back", (neck_front, 0.0), (back, 0.0)),
            Edge.curve(
                "crown",
                (back, 0.0),
                (depth + 0.02, 0.45 * height),
                (depth, height),
                (0.35 * back, height),
            ),
            Edge.curve("face", (0.35 * back, height), (0.02, 0.6 * height), (0.0, 0.0)),
        ),
    )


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


def t_shirt(size: str, design: Design = REGULAR) -> Pattern:
    """A crew-neck tee with set-in short sleeves: front, back and two
    sleeves (4 panels, 8 seams)."""
    return _top("t-shirt", measurements("t-shirt", size, design))


def polo(size: str, design: Design = REGULAR) -> Pattern:
    """A polo: the tee's block with a collar band open at the front over a
    placket set into the front (6 panels, 14 seams)."""
    return _top("polo", measurements("polo", size, design), collar=True, placket=True)


def shirt(size: str, design: Design = REGULAR) -> Pattern:
    """A casual shirt: long sleeves into cuffs, a collar band open at the
    front (7 panels, 15 seams)."""
    return _top("shirt", measurements("shirt", size, design), collar=True)


def dress_shirt(size: str, design: Design = REGULAR) -> Pattern:
    """A dress shirt: the shirt's construction from a slimmer, longer size
    table."""
    return _top("dress-shirt", measurements("dress-shirt", size, design), collar=True)


def hoodie(size: str, design: Design = REGULAR) -> Pattern:
    """A hoodie: long sleeves into ribbed cuffs and a two-panel hood sewn
    to the neck (8 panels, 18 seams)."""
    return _top("hoodie", measurements("hoodie", size, design), hood=True)


def vest(size: str, design: Design = REGULAR) -> Pattern:
    """A sleeveless vest (tank top): front and back sewn at the sides and
    shoulders; the armholes are openings (2 panels, 4 seams)."""
    return _top("vest", measurements("vest", size, design), sleeves=False)


def coat(size: str, design: Design = REGULAR) -> Pattern:
    """A coat to mid-thigh: cut over the hip, long sleeves, a standing
    collar open at the front (5 panels, 13 seams)."""
    return _top("coat", measurements("coat", size, design), collar=True)


def _top(
    name: str,
    m: dict[str, float],
    sleeves: bool = True,
    collar: bool = False,
    placket: bool = False,
    hood: bool = False,
) -> Pattern:
    """Front and back, set-in sleeves (into cuffs where the size table
    has a cuff), and a collar band or a hood."""
    front = _torso_panel("front", m, m["front_neck_drop"], plus_x="left")
    back = _torso_panel("back", m, m["back_neck_drop"], plus_x="right")
    armhole = front.edge("armhole_left").length
    seams = [
        Seam("front", "side_left", "back", "side_left"),
        Seam("front", "side_right", "back", "side_right"),
        Seam("front", "shoulder_left", "back", "shoulder_left"),
        Seam("front", "shoulder_right", "back", "shoulder_right"),
    ]
    panels: dict[str, Panel] = {}
    if collar or hood:
        slot = (m["placket_width"], m["placket_length"]) if placket else None
        front = _open_neck(front, "left", slot)
    if hood:
        back = _open_neck(back, "right")
    panels |= {"front": front, "back": back}
    if placket:
        top = front.edge("slot_plus").start
        bottom = front.edge("slot_bottom").start
        half, low, high = float(top[0]), float(bottom[1]), float(top[1])
        panels["placket"] = Panel(
            "placket",
            (
                Edge.line("bottom", (-half, low), (half, low)),
                Edge.line("side_plus", (half, low), (half, high)),
                Edge.line("top", (half, high), (-half, high)),
                Edge.line("side_minus", (-half, high), (-half, low)),
            ),
        )
        seams += [
            Seam("front", "slot_plus", "placket", "side_plus"),
            Seam("front", "slot_bottom", "placket", "bottom"),
            Seam("front", "slot_minus", "placket", "side_minus"),
        ]
    if collar:
        # From the front's left half round the back to its right half.
        pieces = [
            ("front_left", front.edge("neck_left").length),
            ("back", back.edge("neck").length),
            ("front_right", front.edge("neck_right").length),
        ]
        panels["collar"] = _band("collar", pieces, m["collar_height"])
        seams += [
            Seam("front", "neck_left", "collar", "front_left"),
            Seam("back", "neck", "collar", "back"),
            Seam("front", "neck_right", "collar", "front_right"),
        ]
    if hood:
        left = _hood_half(
            front.edge("neck_left").length, back.edge("neck_left").length, m["hood_height"]
        )
        panels["hood_left"] = left
        panels["hood_right"] = left.mirrored().renamed("hood_right")
        seams += [
            Seam("front", "neck_left", "hood_left", "neck_front"),
            Seam("back", "neck_left", "hood_left", "neck_back"),
            Seam("front", "neck_right", "hood_right", "neck_front"),
            Seam("back", "neck_right", "hood_right", "neck_back"),
            Seam("hood_left", "crown", "hood_right", "crown"),
        ]
    if sleeves:
        if "cuff" in m:
            m = m | {"sleeve_opening": m["cuff"]}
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
            if "cuff" in m:
                cuff = f"cuff_{side}"
                panels[cuff] = _cuff(cuff, m["cuff"], m["cuff_height"])
                seams += [
                    Seam(sleeve, "cuff", cuff, "top"),
                    Seam(cuff, "side_plus", cuff, "side_minus"),
                ]
    return Pattern(name, panels, tuple(seams), meta=m)
