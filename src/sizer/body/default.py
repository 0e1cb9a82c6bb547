"""The embedded default body model, built from Anny by
`training/convert_anny.py` and shipped as `assets/default_body.npz`.

Conventions: metres, Z up, facing -Y, A-pose at zero pose (arms about 48°
below horizontal), SMPL's 24 joints and joint order, 20 shape components
with unit-variance β. No `anny` import at run time.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
from numpy.typing import NDArray

from sizer.body.data import BodyModelData

__all__ = ["DEFAULT_ASSET", "load_default"]

DEFAULT_ASSET = "default_body.npz"


def load_default() -> BodyModelData:
    """The default model's arrays (float64)."""
    asset = resources.files("sizer.body").joinpath("assets", DEFAULT_ASSET)
    with resources.as_file(asset) as path, np.load(path, allow_pickle=False) as archive:
        return BodyModelData(
            name=f"default ({archive['provenance']})",
            template=archive["template"].astype(np.float64),
            faces=archive["faces"].astype(np.int32),
            shapedirs=archive["shapedirs"].astype(np.float64),
            posedirs=None,
            joint_regressor=archive["J_regressor"].astype(np.float64),
            # Stored as float32; rows renormalised so skinning is exact at rest.
            weights=_normalised(archive["weights"].astype(np.float64)),
            parents=archive["parents"].astype(np.int64),
            joint_names=tuple(str(name) for name in archive["joint_names"]),
            region_labels=archive["region_labels"].astype(np.int8),
            betas_mean=archive["betas_mean"].astype(np.float64),
            betas_cov=archive["betas_cov"].astype(np.float64),
        )


def _normalised(weights: NDArray[np.float64]) -> NDArray[np.float64]:
    normalised: NDArray[np.float64] = weights / weights.sum(axis=1, keepdims=True)
    return normalised
