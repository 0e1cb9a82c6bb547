"""Garment programs: a class's pattern drafted from its size table's
measurements (`sizer.patterns.sizes`), the same for every wearer; the
tops in `tops`, the lower garments in `bottoms`.

Panels are drafted in their own plane seen from outside, x across and y
up from the hem. Panel and edge names say which side of the wearer they
are on; the `left`/`right` of a panel's edges are the wearer's.
"""

from __future__ import annotations

from collections.abc import Callable

from sizer.patterns.design import REGULAR, Design
from sizer.patterns.panel import Pattern
from sizer.patterns.programs.bottoms import LEG_LENGTHS, leg_length_for, pants, shorts, skirt
from sizer.patterns.programs.tops import coat, dress_shirt, hoodie, polo, shirt, t_shirt, vest

__all__ = [
    "LEG_LENGTHS",
    "PROGRAMS",
    "coat",
    "dress_shirt",
    "hoodie",
    "leg_length_for",
    "pants",
    "pattern",
    "polo",
    "shirt",
    "shorts",
    "skirt",
    "t_shirt",
    "vest",
]


PROGRAMS: dict[str, Callable[..., Pattern]] = {
    "t-shirt": t_shirt,
    "polo": polo,
    "shirt": shirt,
    "dress-shirt": dress_shirt,
    "hoodie": hoodie,
    "vest": vest,
    "coat": coat,
    "pants": pants,
    "shorts": shorts,
    "skirt": skirt,
}


def pattern(garment_class: str, size: str, design: Design = REGULAR) -> Pattern:
    """The pattern of `garment_class` in letter size `size`, cut to
    `design` (`sizer.patterns.design`)."""
    if garment_class not in PROGRAMS:
        raise ValueError(f"no garment program for {garment_class!r}; have {sorted(PROGRAMS)}")
    return PROGRAMS[garment_class](size, design)
