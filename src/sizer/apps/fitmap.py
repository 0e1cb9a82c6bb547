"""Fit maps: where a garment sits on its body, vertex by vertex, and where
it is tight — what a fitting tool shows a shopper.

Each garment vertex gets its signed gap to the body (mm, negative inside)
and the body region under it: the region of its template anchor (the body
vertex it was cut from), with the torso split at the middle between the
chest and waist lines into "chest" and "waist", and "hips" named "hip". A
region is tight when more than `TIGHT_REGION_SHARE` of its vertices lie
within `TIGHT_MM` of the skin or inside it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from sizer.body import REGIONS, BodyModel
from sizer.body.measurements import BodyMeasurements
from sizer.garments import GarmentTemplate
from sizer.geometry import MeshBVH

if TYPE_CHECKING:
    from sizer.apps.recommend import Recommendation

__all__ = [
    "FIT_MAP_MM",
    "FIT_REGIONS",
    "TIGHT_MM",
    "TIGHT_REGION_SHARE",
    "FitMap",
    "fit_map",
    "garment_regions",
    "save_fit_maps",
    "torso_faces",
]

TIGHT_MM = 2.0  # a garment vertex this near the skin clings there
TIGHT_REGION_SHARE = 0.3
FIT_MAP_MM = 40.0  # the colour scale of fit maps: gaps from 0 to this
# The regions a shopper asks about, in the order reports name them.
FIT_REGIONS = ("chest", "waist", "hip", "thigh", "upper arm")
_LIMBS = ("upper_arm", "lower_arm", "hand", "head", "neck")


@dataclass(frozen=True)
class FitMap:
    """One garment's fit on one body.

    Attributes:
        gaps_mm: (m,) each vertex's signed distance to the body surface
            (mm, negative inside).
        regions: (m,) the body region under each vertex ("chest", "waist",
            "hip", "thigh", "upper arm", or another region's name).
        tight: the tight regions, `FIT_REGIONS` first, in that order.
    """

    gaps_mm: NDArray[np.float64]
    regions: NDArray[np.str_]
    tight: tuple[str, ...]


def garment_regions(
    template: GarmentTemplate, body: BodyModel, measurements: BodyMeasurements, body_vertices: Any
) -> NDArray[np.str_]:
    """(m,) the region name of each template vertex on the posed body
    `body_vertices` (V, 3), whose `measurements` give the chest and waist
    lines."""
    template.check_body(body)
    labels = body.region_labels.cpu().numpy()[template.anchors]
    names = np.array([REGIONS[label].replace("_", " ") for label in labels], dtype=object)
    names[names == "hips"] = "hip"
    landmarks = measurements.landmarks
    split = 0.5 * (landmarks.chest + landmarks.waist)
    heights = np.asarray(body_vertices, dtype=np.float64)[template.anchors] @ landmarks.up
    torso = names == "torso"
    names[torso & (heights >= split)] = "chest"
    names[torso & (heights < split)] = "waist"
    return names.astype(str)


def torso_faces(template: GarmentTemplate, body: BodyModel) -> NDArray[np.bool_]:
    """(F,) the template's faces off the arms, neck and head: those whose
    girths at the chest, waist and hip lines are the garment's (a sleeve
    crosses those planes in the A-pose)."""
    template.check_body(body)
    labels = body.region_labels.cpu().numpy()[template.anchors]
    limb = np.isin(labels, [REGIONS.index(name) for name in _LIMBS])
    return np.asarray(~limb[template.faces].any(axis=1), dtype=np.bool_)


def fit_map(garment: Any, regions: NDArray[np.str_], body_bvh: MeshBVH) -> FitMap:
    """The fit map of `garment` (m, 3) on the body of `body_bvh` (closed,
    outward), with `regions` from `garment_regions`."""
    gaps_mm = 1000.0 * body_bvh.signed_distances(garment).astype(np.float64)
    if regions.shape != gaps_mm.shape:
        raise ValueError(f"regions: expected shape {gaps_mm.shape}, got {regions.shape}")
    clinging = gaps_mm < TIGHT_MM
    present = list(dict.fromkeys(regions.tolist()))
    ordered = [name for name in FIT_REGIONS if name in present]
    ordered += [name for name in present if name not in FIT_REGIONS]
    tight = tuple(name for name in ordered if clinging[regions == name].mean() > TIGHT_REGION_SHARE)
    return FitMap(gaps_mm, regions, tight)


def save_fit_maps(
    folder: str | os.PathLike[str],
    recommendation: Recommendation,
    template: GarmentTemplate,
    body_vertices: Any,
    body_faces: Any,
) -> list[Path]:
    """Write `fit-<class>-<size>.png` for every size of `recommendation`:
    the garment coloured by its gap to the body (0 to `FIT_MAP_MM`), on
    the body, front and back, titled with the tight regions. Returns the
    paths written."""
    from sizer.viz import SKIN, Layer, save_heatmap

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for item in recommendation.fits:
        if item.fit_map is None:
            raise ValueError(f"size {item.size}: no fit map (fits from `recommend` have one)")
        tight = ", ".join(item.fit_map.tight) or "nowhere"
        chosen = " (recommended)" if item.size == recommendation.size else ""
        path = out / f"fit-{template.name}-{item.size}.png"
        save_heatmap(
            path,
            item.garment,
            template.faces,
            np.clip(item.fit_map.gaps_mm, 0.0, None),
            f"{template.name} {item.size}{chosen}: gap to the body (mm); tight: {tight}",
            vmax=FIT_MAP_MM,
            context=[Layer(body_vertices, body_faces, SKIN)],
            views=("front", "back"),
            size=384,
        )
        written.append(path)
    return written
