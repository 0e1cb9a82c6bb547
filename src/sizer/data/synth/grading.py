"""Size grading: how much bigger each size is, per garment class.

Apparel grading adds a fixed girth and length per size step on a base size
fitted to a reference body (here M, fitted to the wearer's own body with
the class's ease). Girths follow common industry steps (about 4-5 cm of
chest, waist or hip per size for knits and shirts, 6 cm for outerwear);
lengths about 1.5-2.5 cm per size.

| class | ease at M (cm) | girth per size (cm) | length per size (cm) |
|---|---|---|---|
| t-shirt, polo | 8 | 4 | 1.5 |
| shirt, dress-shirt | 10 | 5 | 2 |
| hoodie | 14 | 5 | 2 |
| vest | 8 | 4 | 1.5 |
| coat | 16 | 6 | 2.5 |
| pants, shorts | 6 | 4 | 1.5 |
| skirt | 4 | 4 | 1.5 |

A garment's girth is measured on its template as the length of its main
loop (hem for upper garments, both thigh loops of the coat's hem, waist
for lower ones) and its length along
the body's up axis; each size becomes two scale factors applied to every
triangle's rest shape across (girth) and along (length) the body segment
it covers.
"""

from __future__ import annotations

from dataclasses import dataclass

from sizer.sizes import size_steps

__all__ = ["GRADING", "Grade", "scale_factors"]


@dataclass(frozen=True)
class Grade:
    """Attributes (metres): ease at M, girth and length added per size step."""

    ease: float
    girth_step: float
    length_step: float


GRADING = {
    "t-shirt": Grade(0.08, 0.04, 0.015),
    "polo": Grade(0.08, 0.04, 0.015),
    "shirt": Grade(0.10, 0.05, 0.02),
    "dress-shirt": Grade(0.10, 0.05, 0.02),
    "hoodie": Grade(0.14, 0.05, 0.02),
    "vest": Grade(0.08, 0.04, 0.015),
    "coat": Grade(0.16, 0.06, 0.025),
    "pants": Grade(0.06, 0.04, 0.015),
    "shorts": Grade(0.06, 0.04, 0.015),
    "skirt": Grade(0.04, 0.04, 0.015),
}


def scale_factors(
    garment_class: str, size: str, girth: float, length: float
) -> tuple[float, float]:
    """(girth scale, length scale) of `size` for a garment whose body-fitted
    template measures `girth` round and `length` long (metres)."""
    if garment_class not in GRADING:
        raise ValueError(f"no grading for garment class {garment_class!r}")
    steps = size_steps(size)
    grade = GRADING[garment_class]
    girth_scale = (girth + grade.ease + steps * grade.girth_step) / girth
    length_scale = (length + steps * grade.length_step) / length
    return girth_scale, length_scale
