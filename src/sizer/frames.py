"""Coordinate conventions. sizer's body frame is metres, Z up, the body
facing -Y (the body model's, and every network's); a mesh from outside
says nothing of its units or up axis, so these are the ones a scan may come
in. Plain constants, importable without numpy or torch (the command line
offers them as choices)."""

from __future__ import annotations

__all__ = ["AXES", "UNITS"]

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}  # metres per unit
AXES = ("+x", "-x", "+y", "-y", "+z", "-z")  # the axes that may point up
