"""The lower garments' programs: trousers and shorts (a front and a back
per leg) in leg lengths, and an A-line skirt with a waistband."""

from __future__ import annotations

from sizer.patterns.design import REGULAR, Design
from sizer.patterns.panel import Edge, Panel, Pattern, Seam
from sizer.patterns.programs.drafting import measurements
from sizer.patterns.sizes import garment_measurements

__all__ = ["HEM_ABOVE_SOLE", "LEG_LENGTHS", "leg_length_for", "pants", "shorts", "skirt"]

# Trousers come in leg lengths as well as sizes (inseam change, m), as
# shops sell them (W32/L30): a shopper picks the one nearest their inseam.
LEG_LENGTHS = {"short": -0.05, "regular": 0.0, "long": 0.05}
# The hem of a well-chosen length ends this far above the body's inseam
# end (the sole): at the ankle, not on the foot.
HEM_ABOVE_SOLE = 0.06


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


def pants(size: str, design: Design = REGULAR) -> Pattern:
    """Straight-leg trousers: a front and a back per leg (4 panels, 6
    seams: centre front, centre back, two side seams, two inseams), in the
    design's leg length (`LEG_LENGTHS`)."""
    if design.leg not in LEG_LENGTHS:
        raise ValueError(f"leg: expected one of {list(LEG_LENGTHS)}, got {design.leg!r}")
    m = measurements("pants", size, design)
    m["inseam"] += LEG_LENGTHS[design.leg]
    return _legwear("pants", m)


def shorts(size: str, design: Design = REGULAR) -> Pattern:
    """Shorts to mid-thigh: the trousers' four panels and six seams, cut
    above the knee."""
    return _legwear("shorts", measurements("shorts", size, design))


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


def skirt(size: str, design: Design = REGULAR) -> Pattern:
    """An A-line skirt: a front and a back flaring from the hip to the hem,
    sewn at the sides, and a waistband in two halves drafted above them
    (4 panels, 6 seams)."""
    m = measurements("skirt", size, design)
    length, band = m["length"], m["waistband"]
    hip_y = length - m["hip_depth"]
    waist, hip, hem = m["waist"] / 4, m["hip"] / 4, m["hem"] / 4

    def half(name: str, plus_x: str) -> Panel:
        minus_x = "right" if plus_x == "left" else "left"
        return Panel(
            name,
            (
                Edge.line("hem", (-hem, 0.0), (hem, 0.0)),
                Edge.curve(
                    f"side_{plus_x}",
                    (hem, 0.0),
                    (hip + 0.25 * (hem - hip), 0.5 * hip_y),
                    (hip, hip_y + 0.3 * (length - hip_y)),
                    (waist, length),
                ),
                Edge.line("waist", (waist, length), (-waist, length)),
                Edge.curve(
                    f"side_{minus_x}",
                    (-waist, length),
                    (-hip, hip_y + 0.3 * (length - hip_y)),
                    (-hip - 0.25 * (hem - hip), 0.5 * hip_y),
                    (-hem, 0.0),
                ),
            ),
        )

    def waistband(name: str, plus_x: str) -> Panel:
        minus_x = "right" if plus_x == "left" else "left"
        return Panel(
            name,
            (
                Edge.line("bottom", (-waist, length), (waist, length)),
                Edge.line(f"side_{plus_x}", (waist, length), (waist, length + band)),
                Edge.line("waist", (waist, length + band), (-waist, length + band)),
                Edge.line(f"side_{minus_x}", (-waist, length + band), (-waist, length)),
            ),
        )

    panels = {
        "front": half("front", "left"),
        "back": half("back", "right"),
        "band_front": waistband("band_front", "left"),
        "band_back": waistband("band_back", "right"),
    }
    seams = (
        Seam("front", "side_left", "back", "side_left"),
        Seam("front", "side_right", "back", "side_right"),
        Seam("front", "waist", "band_front", "bottom"),
        Seam("back", "waist", "band_back", "bottom"),
        Seam("band_front", "side_left", "band_back", "side_left"),
        Seam("band_front", "side_right", "band_back", "side_right"),
    )
    return Pattern("skirt", panels, seams, meta=m)
