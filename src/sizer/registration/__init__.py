"""Raw scans to the body model: `register` fits pose and shape (SMPL) and
per-vertex offsets (SMPL+D) to a mesh or point cloud in any unit and
orientation, and says where the scan sits in the body's frame.

Modules, in the order a scan goes through them: `scan` (units, up axis,
floor, debris, samples), `fit` (facing, pose and shape), `offsets`
(SMPL+D), `register` (the whole, and the `Registration` result).
"""

from sizer.frames import AXES, UNITS
from sizer.registration.fit import FIT, BodyFit, FitSettings, fit_body
from sizer.registration.offsets import OFFSETS, OffsetSettings, fit_offsets
from sizer.registration.register import UNEXPLAINED, Registration, register
from sizer.registration.scan import PreparedScan, prepare_scan

__all__ = [
    "AXES",
    "FIT",
    "OFFSETS",
    "UNEXPLAINED",
    "UNITS",
    "BodyFit",
    "FitSettings",
    "OffsetSettings",
    "PreparedScan",
    "Registration",
    "fit_body",
    "fit_offsets",
    "prepare_scan",
    "register",
]
