"""Body models: eqs. 1-2 of the paper as pure functions (`lbs`), a
`BodyModel` module over them, and loaders for model files.

`load(path)` reads an official SMPL `.pkl` or an `.npz` with the same keys.
"""

from __future__ import annotations

import os

from sizer.body.data import REGIONS, SMPL_JOINT_NAMES, BodyModelData, regions_from_weights
from sizer.body.model import BodyModel, BodyOutput
from sizer.body.smpl_files import load_smpl

__all__ = [
    "REGIONS",
    "SMPL_JOINT_NAMES",
    "BodyModel",
    "BodyModelData",
    "BodyOutput",
    "load",
    "load_smpl",
    "regions_from_weights",
]


def load(path: str | os.PathLike[str], dtype: str = "float32") -> BodyModel:
    """A `BodyModel` from a model file (`.pkl` or `.npz`, SMPL layout).

    Args:
        path: the file; nothing is downloaded.
        dtype: "float32" or "float64".
    """
    if dtype not in ("float32", "float64"):
        raise ValueError(f"dtype: expected 'float32' or 'float64', got {dtype!r}")
    import torch

    return BodyModel(load_smpl(path), dtype=getattr(torch, dtype))
