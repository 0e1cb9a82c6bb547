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

from sizer.patterns.panel import Pattern
from sizer.patterns.placement.body import BodyPlacement, Placement
from sizer.patterns.placement.bottoms import place_skirt, place_trousers
from sizer.patterns.placement.tops import place_top

__all__ = ["BodyPlacement", "Placement", "place"]

_PLACERS = {
    **dict.fromkeys(
        ("t-shirt", "polo", "shirt", "dress-shirt", "hoodie", "vest", "coat"), place_top
    ),
    "pants": place_trousers,
    "shorts": place_trousers,
    "skirt": place_skirt,
}


def place(pattern: Pattern, body: BodyPlacement) -> dict[str, Placement]:
    """Per panel of `pattern`, its map from panel coordinates to 3-D start
    positions around `body`."""
    if pattern.name not in _PLACERS:
        raise ValueError(f"no placement for garment class {pattern.name!r}")
    return _PLACERS[pattern.name](pattern, body)
