"""Design options of a garment program: the same size table cut slimmer or
looser, longer or shorter, with more or less flare.

A design changes the finished measurements of one size (cm, applied
before drafting); the size table's grade stays the same, so a design
worn in S, M and L still steps by the table's grade. Generator v2 draws
one design per outfit (`draw`), so every size of an outfit shares it.

- fit (every class): slim / regular / loose. Tops: chest, hem and hip
  -4 / 0 / +6 cm, biceps -1.5 / 0 / +2.5. Trousers and shorts: hip
  -3 / 0 / +4, thigh, knee and leg opening -2.5 / 0 / +3. Skirt: hip and
  hem -3 / 0 / +4.
- length (tops, skirt, shorts): ±3 cm (the skirt ±6) on the body length,
  the skirt's length or the shorts' inseam.
- sleeve (sleeved tops): ±2 cm on the sleeve length.
- flare (skirt): 0.6 .. 1.6, the hem sweep over the hip becomes
  hip + flare (hem - hip).
- leg (trousers): short / regular / long, inseam -5 / 0 / +5 cm, picked
  by the wearer's inseam rather than drawn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FITS", "REGULAR", "Design", "apply", "draw"]

FITS = ("slim", "regular", "loose")
_LOWER = ("pants", "shorts", "skirt")
_SLEEVED = ("t-shirt", "polo", "shirt", "dress-shirt", "hoodie", "coat")
# cm per fit, slim then loose.
_TOP_FIT = {"chest": (-4.0, 6.0), "hem": (-4.0, 6.0), "hip": (-4.0, 6.0), "biceps": (-1.5, 2.5)}
_LEG_FIT = {
    "hip": (-3.0, 4.0),
    "thigh": (-2.5, 3.0),
    "knee": (-2.5, 3.0),
    "leg_opening": (-2.5, 3.0),
}
_SKIRT_FIT = {"hip": (-3.0, 4.0), "hem": (-3.0, 4.0)}
LENGTH_RANGE = 3.0  # cm either way; the skirt's twice that
SLEEVE_RANGE = 2.0  # cm either way
FLARE_RANGE = (0.6, 1.6)


@dataclass(frozen=True)
class Design:
    """Attributes:
    fit: one of `FITS`.
    length: cm added to the body length (tops), skirt length or shorts' inseam.
    sleeve: cm added to the sleeve length.
    flare: the skirt's hem sweep over its hip, as a multiple of the table's.
    leg: the trousers' leg length (`sizer.patterns.programs.LEG_LENGTHS`).
    """

    fit: str = "regular"
    length: float = 0.0
    sleeve: float = 0.0
    flare: float = 1.0
    leg: str = "regular"

    def __post_init__(self) -> None:
        if self.fit not in FITS:
            raise ValueError(f"fit: expected one of {FITS}, got {self.fit!r}")
        if not self.flare > 0:
            raise ValueError(f"flare: expected a positive factor, got {self.flare}")


REGULAR = Design()


def apply(garment_class: str, measurements: dict[str, float], design: Design) -> dict[str, float]:
    """The size table's measurements (m) of one size changed by `design`."""
    m = dict(measurements)
    if design.fit != "regular":
        table = _SKIRT_FIT if garment_class == "skirt" else _LEG_FIT
        if garment_class not in _LOWER:
            table = _TOP_FIT
        for name, (slim, loose) in table.items():
            if name in m:
                m[name] += (slim if design.fit == "slim" else loose) / 100
    if design.length:
        key = {"skirt": "length", "shorts": "inseam", "pants": None}.get(garment_class, "length")
        if key is not None:
            m[key] += design.length / 100
    if design.sleeve and "sleeve_length" in m:
        m["sleeve_length"] += design.sleeve / 100
    if garment_class == "skirt" and design.flare != 1.0:
        m["hem"] = m["hip"] + design.flare * (m["hem"] - m["hip"])
    return m


def draw(garment_class: str, rng: np.random.Generator) -> Design:
    """A design for `garment_class` from `rng`: a fit (regular half the
    time), a length, a sleeve length and a flare within the documented
    ranges. The trousers' leg length is left to the wearer's inseam."""
    fit = str(rng.choice(FITS, p=(0.25, 0.5, 0.25)))
    spread = 2 * LENGTH_RANGE if garment_class == "skirt" else LENGTH_RANGE
    length = round(float(rng.uniform(-spread, spread)), 1) if garment_class != "pants" else 0.0
    sleeve = (
        round(float(rng.uniform(-SLEEVE_RANGE, SLEEVE_RANGE)), 1)
        if garment_class in _SLEEVED
        else 0.0
    )
    flare = round(float(rng.uniform(*FLARE_RANGE)), 2) if garment_class == "skirt" else 1.0
    return Design(fit=fit, length=length, sleeve=sleeve, flare=flare)
