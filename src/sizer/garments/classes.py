"""The paper's ten garment classes and the rules that cut each from a body.

A garment template is the part of the body surface where a *cut field* is
positive. The field is a skinning-weighted blend of one simple function per
joint, each in metres along that joint's segment:

- torso joints (pelvis, spine, collars, neck, head): height along the body's
  up axis (pelvis to neck), against a hem below and a neckline above for
  upper garments, against the waist for lower ones;
- arm joints (shoulder, elbow, wrist, hand): distance along the arm from the
  shoulder, against the sleeve length (upper garments; lower garments
  exclude arms);
- leg joints (hip, knee, ankle, foot): height (upper garments: the hem
  cuts thighs horizontally) or distance along the leg from the hip, against
  the leg length (lower garments).

Because skinning weights vary smoothly, so does the blend, and its zero set
gives smooth hems and cuffs; a sleeve cut only acts where the arm joints
carry the weight. Lengths are fractions of the body's own segments, so the
rules fit any body model with SMPL's joint names.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["GARMENT_CLASSES", "GarmentSpec", "spec"]

GARMENT_CLASSES = (
    "t-shirt",
    "polo",
    "shirt",
    "dress-shirt",
    "hoodie",
    "vest",
    "coat",
    "pants",
    "shorts",
    "skirt",
)


@dataclass(frozen=True)
class GarmentSpec:
    """Cut rules of one class at the base size (M), in units of the body.

    Attributes:
        layer: "upper" or "lower".
        hem: upper garments: hem height below the pelvis joint, as a fraction
            of the torso length T (pelvis to neck); negative is below.
            "mid-thigh" cuts halfway between hip and knee heights.
        neckline: upper garments: neckline height relative to the neck joint,
            fraction of T (positive climbs the neck: collars, hoods).
        sleeve: upper garments: sleeve length from the shoulder joint as a
            fraction of the arm (shoulder to wrist); negative cuts an armhole.
        waist: lower garments: waist height above the pelvis joint, fraction of T.
        leg: lower garments: leg length from the hip joint, fraction of the
            leg (hip to ankle).
    """

    layer: Literal["upper", "lower"]
    hem: float | Literal["mid-thigh"] = 0.0
    neckline: float = 0.0
    sleeve: float = 0.0
    waist: float = 0.0
    leg: float = 0.0


_SPECS = {
    "t-shirt": GarmentSpec("upper", hem=-0.08, neckline=-0.06, sleeve=0.22),
    # A polo is a t-shirt whose collar band climbs the neck.
    "polo": GarmentSpec("upper", hem=-0.08, neckline=0.04, sleeve=0.25),
    # Hems stop above the crotch: lower, a body-surface shirt would wrap the
    # thighs instead of hanging; the dress-shirt is the longer of the two.
    "shirt": GarmentSpec("upper", hem=-0.11, neckline=0.03, sleeve=0.96),
    "dress-shirt": GarmentSpec("upper", hem=-0.13, neckline=0.06, sleeve=0.97),
    # The hood is not separate geometry: it is worn down, as a high collar
    # round the neck (the paper's hoodies are registered the same way).
    "hoodie": GarmentSpec("upper", hem=-0.1, neckline=0.1, sleeve=0.96),
    "vest": GarmentSpec("upper", hem=-0.06, neckline=-0.1, sleeve=-0.04),
    # Cut from the body, a coat to mid-thigh covers each thigh separately.
    "coat": GarmentSpec("upper", hem="mid-thigh", neckline=0.06, sleeve=0.97),
    "pants": GarmentSpec("lower", waist=0.12, leg=0.96),
    "shorts": GarmentSpec("lower", waist=0.12, leg=0.38),
    # The skirt is not a body surface; its template bridges the legs.
    "skirt": GarmentSpec("lower", waist=0.12, leg=0.45),
}


def spec(name: str) -> GarmentSpec:
    """The cut rules of garment class `name`."""
    if name not in _SPECS:
        raise ValueError(f"unknown garment class {name!r}; expected one of {list(GARMENT_CLASSES)}")
    return _SPECS[name]
