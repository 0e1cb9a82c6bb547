"""Sewing patterns: flat panels with named edges and seams (`panel`),
sewn into one triangle mesh with a flat rest shape (`mesh`)."""

from sizer.patterns.mesh import PanelMesh, PatternMesh, sew, triangulate_panel
from sizer.patterns.panel import SEAM_TOLERANCE, Edge, Panel, Pattern, Seam, bezier

__all__ = [
    "SEAM_TOLERANCE",
    "Edge",
    "Panel",
    "PanelMesh",
    "Pattern",
    "PatternMesh",
    "Seam",
    "bezier",
    "sew",
    "triangulate_panel",
]
