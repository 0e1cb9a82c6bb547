"""The applications: parse a clothed mesh, resize garments, recommend a
size (of every class at once from a bare scan: `recommend_all`), and the
demo that runs them all; a `Session` shares the body model,
the networks and the skinned body between them."""

from sizer.apps.advice import (
    SizeAdvice,
    advice_record,
    advice_table,
    check_bare,
    recommend_all,
    save_advice,
)
from sizer.apps.fitmap import FitMap, fit_map
from sizer.apps.parse import ParsedMesh, check_registration, parse_mesh
from sizer.apps.recommend import FITS, Recommendation, SizeFit, recommend, recommend_on
from sizer.apps.resize import ResizedMesh, check_size, resize_garment, resize_mesh
from sizer.apps.session import PosedBody, Session

__all__ = [
    "FITS",
    "FitMap",
    "ParsedMesh",
    "PosedBody",
    "Recommendation",
    "ResizedMesh",
    "Session",
    "SizeAdvice",
    "SizeFit",
    "advice_record",
    "advice_table",
    "check_bare",
    "check_registration",
    "check_size",
    "fit_map",
    "parse_mesh",
    "recommend",
    "recommend_all",
    "recommend_on",
    "resize_garment",
    "resize_mesh",
    "save_advice",
]
