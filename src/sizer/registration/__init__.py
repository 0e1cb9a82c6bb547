"""Raw scans to the body model: `register` fits pose and shape (SMPL) and
per-vertex offsets (SMPL+D) to a mesh or point cloud in any unit and
orientation, and says where the scan sits in the body's frame.

Modules, in the order a scan goes through them: `floor` (the floor in any
orientation), `scan` (units, up axis, outliers, floor, debris, samples),
`person` (whether it can be one), `orient` (up, heading and pose
hypotheses), `starts` and `fit` (facing, pose and shape), `offsets`
(SMPL+D), `register` (the whole, and the `Registration` result).
"""

from sizer.frames import AXES, UNITS
from sizer.registration.fit import FIT, BodyFit, FitSettings, fit_body
from sizer.registration.floor import Floor, find_floor
from sizer.registration.offsets import BARE_OFFSETS, OFFSETS, OffsetSettings, fit_offsets
from sizer.registration.person import PersonEvidence, check_person, person_evidence
from sizer.registration.register import UNEXPLAINED, Registration, register
from sizer.registration.scan import PreparedScan, prepare_scan

__all__ = [
    "AXES",
    "BARE_OFFSETS",
    "FIT",
    "OFFSETS",
    "UNEXPLAINED",
    "UNITS",
    "BodyFit",
    "FitSettings",
    "Floor",
    "OffsetSettings",
    "PersonEvidence",
    "PreparedScan",
    "Registration",
    "check_person",
    "find_floor",
    "fit_body",
    "fit_offsets",
    "person_evidence",
    "prepare_scan",
    "register",
]
