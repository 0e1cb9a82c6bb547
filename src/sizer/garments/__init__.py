"""SMPL+G garments: the paper's ten classes as templates cut from the body
surface (the skirt as its own mesh), and the garment function of eq. 3."""

from sizer.garments.classes import GARMENT_CLASSES, GarmentSpec, spec
from sizer.garments.garment import (
    GarmentFrame,
    frame_of_skinned,
    garment_frame,
    garment_offsets,
    garment_vertices,
)
from sizer.garments.template import (
    EDGE_LENGTH,
    NEIGHBOURHOOD,
    GarmentTemplate,
    template,
    visible_skin,
)

__all__ = [
    "EDGE_LENGTH",
    "GARMENT_CLASSES",
    "NEIGHBOURHOOD",
    "GarmentFrame",
    "GarmentSpec",
    "GarmentTemplate",
    "frame_of_skinned",
    "garment_frame",
    "garment_offsets",
    "garment_vertices",
    "spec",
    "template",
    "visible_skin",
]
