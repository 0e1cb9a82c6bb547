"""What every garment program starts from: its size table's measurements
(`sizer.patterns.sizes`) in one size, cut to a design."""

from __future__ import annotations

from sizer.patterns.design import REGULAR, Design, apply
from sizer.patterns.sizes import garment_measurements

__all__ = ["measurements"]


def measurements(garment_class: str, size: str, design: Design) -> dict[str, float]:
    """The class's pattern measurements (m) in `size`, changed by `design`."""
    m = garment_measurements(garment_class, size)
    return m if design == REGULAR else apply(garment_class, m, design)
