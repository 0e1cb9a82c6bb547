"""Body models: eqs. 1-2 of the paper as pure functions (`lbs`), a
`BodyModel` module over them, and loaders for model files.

`load("default")` gives the embedded model derived from Anny (free, no
download); `load(path)` reads an official SMPL `.pkl` or an `.npz` with the
same keys.
"""

from __future__ import annotations

import functools
import os

from sizer.body.data import REGIONS, SMPL_JOINT_NAMES, BodyModelData, regions_from_weights
from sizer.body.default import load_default
from sizer.body.measurements import BodyMeasurements, Landmarks, measure
from sizer.body.model import BodyModel, BodyOutput
from sizer.body.smpl_files import load_smpl

__all__ = [
    "REGIONS",
    "SMPL_JOINT_NAMES",
    "BodyMeasurements",
    "BodyModel",
    "BodyModelData",
    "BodyOutput",
    "Landmarks",
    "default_body",
    "load",
    "load_default",
    "load_smpl",
    "measure",
    "regions_from_weights",
]


def load(path: str | os.PathLike[str] = "default", dtype: str = "float32") -> BodyModel:
    """A `BodyModel`: `"default"` (the embedded model) or a model file
    (`.pkl` or `.npz`, SMPL layout).

    Args:
        path: "default" or a file; nothing is downloaded.
        dtype: "float32" or "float64".
    """
    if dtype not in ("float32", "float64"):
        raise ValueError(f"dtype: expected 'float32' or 'float64', got {dtype!r}")
    import torch

    data = load_default() if str(path) == "default" else load_smpl(path)
    return BodyModel(data, dtype=getattr(torch, dtype))


@functools.cache
def default_body() -> BodyModel:
    """The embedded body model (float32, CPU), built once per process and
    shared by every caller that is given no body: the applications, the
    registration and the shipped networks. Shared means read-only: for a
    copy to move to a GPU or to change, call `load("default")`."""
    return load("default")
