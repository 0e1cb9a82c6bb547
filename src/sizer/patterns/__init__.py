"""Sewing patterns: flat panels with named edges and seams (`panel`),
sewn into one triangle mesh with a flat rest shape (`mesh`); size tables
(`sizes`), designs (`design`), the garment programs of the ten classes
(`programs`) and their placement round a body (`placement`)."""

from sizer.patterns.design import REGULAR, Design
from sizer.patterns.mesh import PanelMesh, PatternMesh, sew, sewn_faces, triangulate_panel
from sizer.patterns.panel import SEAM_TOLERANCE, Edge, Panel, Pattern, Seam, bezier

__all__ = [
    "REGULAR",
    "SEAM_TOLERANCE",
    "Design",
    "Edge",
    "Panel",
    "PanelMesh",
    "Pattern",
    "PatternMesh",
    "Seam",
    "bezier",
    "sew",
    "sewn_faces",
    "triangulate_panel",
]
