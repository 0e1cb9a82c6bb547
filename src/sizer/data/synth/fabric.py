"""Fabric variation of generator v2: each garment class is a knit or a
woven cloth, and each outfit draws its cloth's weight, stretch and bending
stiffness within the ranges of its kind.

- knit jersey (t-shirt, polo, vest): stretch 60 .. 120 N/m, bending
  3e-6 .. 1e-5, density 0.14 .. 0.22 kg/m²;
- knit fleece (hoodie): stretch 60 .. 120, bending 5e-6 .. 1.5e-5,
  density 0.25 .. 0.35;
- woven shirting (shirt, dress-shirt): stretch 150 .. 300, bending
  1e-5 .. 3e-5, density 0.10 .. 0.16;
- woven bottom weight (pants, shorts, skirt): stretch 150 .. 300, bending
  1.5e-5 .. 4e-5, density 0.18 .. 0.30;
- woven coating (coat): stretch 200 .. 300, bending 2e-5 .. 5e-5,
  density 0.30 .. 0.45.

Stretch is the warp and weft stiffness; shear is 0.3 times it.

The ranges keep the order of real cloth (knits stretch more than wovens,
coating is the heaviest and stiffest) at the scale that the Style3D solver
drapes stably at the sewing settings' steps; the default settings (100
N/m, 5e-6, 0.18 kg/m²) are a mid-range knit. Bending is drawn on a log
scale.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from sizer.data.synth.sewing import SewingSettings

__all__ = ["FABRICS", "Cloth", "FabricRange", "draw_cloth", "with_cloth"]


@dataclass(frozen=True)
class FabricRange:
    kind: str
    stretch: tuple[float, float]
    bending: tuple[float, float]
    density: tuple[float, float]


_JERSEY = FabricRange("knit", (60.0, 120.0), (3e-6, 1e-5), (0.14, 0.22))
_FLEECE = FabricRange("knit", (60.0, 120.0), (5e-6, 1.5e-5), (0.25, 0.35))
_SHIRTING = FabricRange("woven", (150.0, 300.0), (1e-5, 3e-5), (0.10, 0.16))
_BOTTOM = FabricRange("woven", (150.0, 300.0), (1.5e-5, 4e-5), (0.18, 0.30))
_COATING = FabricRange("woven", (200.0, 300.0), (2e-5, 5e-5), (0.30, 0.45))
FABRICS = {
    "t-shirt": _JERSEY,
    "polo": _JERSEY,
    "vest": _JERSEY,
    "hoodie": _FLEECE,
    "shirt": _SHIRTING,
    "dress-shirt": _SHIRTING,
    "pants": _BOTTOM,
    "shorts": _BOTTOM,
    "skirt": _BOTTOM,
    "coat": _COATING,
}
SHEAR = 0.3  # shear stiffness as a share of the stretch stiffness


@dataclass(frozen=True)
class Cloth:
    """One garment's cloth (SI units)."""

    kind: str
    stretch: float
    bending: float
    density: float


def draw_cloth(garment_class: str, rng: np.random.Generator) -> Cloth:
    """A cloth for `garment_class` within its range."""
    if garment_class not in FABRICS:
        raise ValueError(f"no fabric range for {garment_class!r}; have {sorted(FABRICS)}")
    fabric = FABRICS[garment_class]
    low, high = np.log(fabric.bending[0]), np.log(fabric.bending[1])
    return Cloth(
        kind=fabric.kind,
        stretch=round(float(rng.uniform(*fabric.stretch)), 1),
        bending=float(f"{np.exp(rng.uniform(low, high)):.3g}"),
        density=round(float(rng.uniform(*fabric.density)), 3),
    )


def with_cloth(settings: SewingSettings, cloth: Cloth) -> SewingSettings:
    """The sewing settings with `cloth`'s material in place of the default."""
    return dataclasses.replace(
        settings,
        stretch=(cloth.stretch, cloth.stretch, SHEAR * cloth.stretch),
        bending=cloth.bending,
        density=cloth.density,
    )
