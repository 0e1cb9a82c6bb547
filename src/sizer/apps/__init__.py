"""The applications: parse a clothed mesh, resize garments, recommend a
size, and the demo that runs them all."""

from sizer.apps.parse import ParsedMesh, check_registration, parse_mesh
from sizer.apps.recommend import FITS, Recommendation, SizeFit, recommend
from sizer.apps.resize import ResizedMesh, check_size, resize_garment, resize_mesh

__all__ = [
    "FITS",
    "ParsedMesh",
    "Recommendation",
    "ResizedMesh",
    "SizeFit",
    "check_registration",
    "check_size",
    "parse_mesh",
    "recommend",
    "resize_garment",
    "resize_mesh",
]
