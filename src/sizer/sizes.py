"""Garment sizes: the labels, their order, and the one check of a label.

Every module that names a size (the dataset format, the grading of the
patterns, the networks' one-hot size input, the applications) takes them
from here, so the set of sizes and the error a bad label gives are the same
everywhere.
"""

from __future__ import annotations

from typing import Any

__all__ = ["CHART_STEPS", "SIZES", "size_index", "size_steps"]

SIZES = ("S", "M", "L", "XL")
BASE = "M"  # the size a grade starts from: one step per letter either way
# Sizes relative to the one a garment's size chart gives its wearer, for
# which the training data's typical fits are kept: one below, the chart's,
# one above.
CHART_STEPS = (-1, 0, 1)


def size_index(label: Any, name: str = "size") -> int:
    """The index of a size, given as a label ("S" .. "XL") or as an index
    (0 .. 3); a ValueError naming `name` for anything else."""
    if isinstance(label, str):
        if label not in SIZES:
            raise ValueError(f"{name}: expected one of {list(SIZES)}, got {label!r}")
        return SIZES.index(label)
    # bool is an int; "True" as a size is a caller's mistake, not size 1.
    if isinstance(label, bool) or not hasattr(label, "__index__"):
        raise ValueError(f"{name}: expected a size label {list(SIZES)} or an index, got {label!r}")
    index = int(label.__index__())
    if not 0 <= index < len(SIZES):
        raise ValueError(
            f"{name}: expected an index into {list(SIZES)} (0..{len(SIZES) - 1}), got {index}"
        )
    return index


def size_steps(label: Any, name: str = "size") -> int:
    """How many grade steps `label` lies from M (S: -1, XL: +2)."""
    return size_index(label, name) - SIZES.index(BASE)
