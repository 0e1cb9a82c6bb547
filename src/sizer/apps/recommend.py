"""Size recommendation: predict a garment in every size on one body with
SizerNet and pick a size from fit measures.

For each size: the mean gap between garment and body (how loose it sits),
the share of garment vertices within `TIGHT_MM` of the skin (where it
clings) and the share inside the body (it would not go on), the ease at
the chest, waist and hip lines (cm) and the fit map (`sizer.apps.fitmap`:
every vertex's gap, the tight regions named). A size is ruled out when
more than `MAX_INSIDE` of it is inside or more than `MAX_TIGHT` clings; of
the others, the one whose mean gap is nearest the wanted fit's is
recommended. The wanted gap comes from the training data's typical fits,
kept in the SizerNet weights file: with garments made to one size table
for every wearer (generator v2), the typical mean gap of a garment one
size below the wearer's chart size ("slim"), of the chart's size
("regular") or one above ("loose"); with weights that lack those (trained
on generator v1, where every size is graded on the wearer's own body, so
"regular" gives M to nearly everyone), the typical gap of S, M or L.
Beside it stands the size the class's size chart gives the body's
measurements (`sizer.patterns.sizes.chart_size`), and whether the fit
agrees. Without the person's own garment, the typical garment of the
body's chart size (v2 weights; of `size_in` otherwise) stands in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer import _arrays
from sizer.apps.fitmap import TIGHT_MM, FitMap, fit_map, garment_regions, torso_faces
from sizer.apps.resize import check_betas, check_pose, check_size, resize_on, sizer_net_for
from sizer.apps.session import BodySurface, PosedBody, Session
from sizer.body import BodyModel
from sizer.body.measurements import BodyMeasurements
from sizer.fit import torso_ease
from sizer.garments import GarmentTemplate, template
from sizer.models import SizerNet
from sizer.patterns.sizes import SIZE_TABLES, chart_size
from sizer.sizes import CHART_STEPS, SIZES

__all__ = [
    "FITS",
    "GRADED_FITS",
    "MAX_INSIDE",
    "MAX_TIGHT",
    "Recommendation",
    "SizeFit",
    "chart_for",
    "choose_size",
    "measure_fits",
    "recommend",
    "recommend_on",
    "target_gap_mm",
]

MAX_TIGHT = 0.3
MAX_INSIDE = 0.02
# Each fit as a step from the chart's size (`CHART_STEPS`), and as the
# absolute size whose typical gap it wants from weights without chart fits.
FITS = {"slim": -1, "regular": 0, "loose": 1}
GRADED_FITS = {"slim": "S", "regular": "M", "loose": "L"}


@dataclass(frozen=True)
class SizeFit:
    """The predicted garment (m, 3) in one size and its fit measures: mean
    gap (mm), shares clinging and inside, ease by line (cm; the lines the
    garment crosses) and its fit map."""

    size: str
    garment: NDArray[np.float64]
    mean_gap_mm: float
    tight_share: float
    inside_share: float
    ease_cm: dict[str, float] = field(default_factory=dict)
    fit_map: FitMap | None = None


@dataclass(frozen=True)
class Recommendation:
    """Attributes: the recommended size, every size's fit, the wanted mean
    gap (mm), one line of reasons per size (and one for the size chart);
    the size the class's size chart gives the body (None without one) and
    the body's measurements."""

    size: str
    fits: list[SizeFit]
    target_gap_mm: float
    reasons: list[str]
    chart_size: str | None = None
    measurements: BodyMeasurements | None = None

    @property
    def agrees_with_chart(self) -> bool:
        return self.chart_size is None or self.chart_size == self.size


def _typical(net: SizerNet, key: str) -> torch.Tensor:
    if key not in net.typical:
        raise ValueError(
            f"the {net.garment_class} SizerNet has no {key!r} (only shipped weights and "
            "files from training/export_weights.py carry the training data's typical fits)"
        )
    return net.typical[key]


def recommend(
    garment_class: str,
    betas: Any,
    pose: Any | None = None,
    garment: Any | None = None,
    size_in: str = "M",
    fit: str = "regular",
    body: BodyModel | None = None,
    net: SizerNet | None = None,
    trans: Any | None = None,
    session: Session | None = None,
    under: Any | None = None,
) -> Recommendation:
    """Recommend a size of `garment_class` for the body `betas` (S,) in
    `pose` (J, 3; default A-pose) at `trans` (3,; default 0). `garment`
    (m, 3) (or a mesh object in its template's order) is the person's own
    garment in `size_in` (e.g. parsed from a scan); without one, the
    training data's typical garment of the body's chart size stands in
    (of `size_in` for weights without chart fits).
    `under` (V, 3) is the body the fits are measured against, e.g. the
    body under the clothing that parsed `garment` (`ParsedMesh.body`);
    default: the smooth body `M(β, θ)`. A parsed garment follows the body
    under it, not the regressors' smooth body, so measure it against that.

    The body is skinned once and its BVH built once, whatever the number of
    sizes: every size is predicted in one batch on that skinning and
    measured against that BVH."""
    if fit not in FITS:
        raise ValueError(f"fit: expected one of {sorted(FITS)}, got {fit!r}")
    session = session if session is not None else Session(body)
    model = session.body
    joints, shift = check_pose(pose, trans, model)
    posed = session.posed_body(check_betas(betas, model), joints, shift)
    surface = posed.surface if under is None else posed.under(under)
    return recommend_on(posed, surface, garment_class, session, garment, size_in, fit, net)


def recommend_on(
    posed: PosedBody,
    surface: BodySurface,
    garment_class: str,
    session: Session,
    garment: Any | None = None,
    size_in: str = "M",
    fit: str = "regular",
    net: SizerNet | None = None,
) -> Recommendation:
    """`recommend` on a body already skinned (`posed`) and the surface
    the fits are measured against (`surface`, its BVH and measurements
    built once): what `recommend_all` shares between the classes."""
    if fit not in FITS:
        raise ValueError(f"fit: expected one of {sorted(FITS)}, got {fit!r}")
    tpl = template(garment_class, session.body)
    network = sizer_net_for(garment_class, session, net)
    index_in = check_size(size_in, "size_in")
    chart, measurements = chart_for(garment_class, surface)
    if garment is None:
        offsets, index_in = _stand_in(network, chart, index_in)
        garment = posed.frame(tpl).pose(offsets[None])[0].numpy()
    vertices_in = np.asarray(_arrays.vertices_of(garment), dtype=np.float32)
    if vertices_in.shape != (tpl.num_vertices, 3):
        raise ValueError(
            f"garment: expected ({tpl.num_vertices}, 3) for the {garment_class} template, "
            f"got {vertices_in.shape}"
        )
    predicted = resize_on(posed, network, vertices_in, index_in, range(len(SIZES)))
    fits = measure_fits(tpl, surface, dict(zip(SIZES, predicted, strict=True)))
    return choose_size(fits, target_gap_mm(network, fit), fit, chart, measurements)


def _stand_in(network: SizerNet, chart: str | None, index_in: int) -> tuple[torch.Tensor, int]:
    """The typical offsets (m, 3) that stand in for the person's garment,
    and their size: of the body's chart size where the weights have it,
    else of size `index_in`."""
    typical = network.typical
    at_chart = CHART_STEPS.index(0)
    charted = chart is not None and "chart_gap_mm" in typical
    if charted and bool(torch.isfinite(typical["chart_gap_mm"][at_chart])):
        return typical["chart_offsets"][at_chart], SIZES.index(str(chart))
    return _typical(network, "mean_offsets")[index_in], index_in


def target_gap_mm(network: SizerNet, fit: str = "regular") -> float:
    """The wanted mean gap (mm) of `fit` for the network's class: the
    training data's typical mean gap of garments `FITS[fit]` sizes from
    their wearer's chart size, or, for weights without chart fits, of the
    size `GRADED_FITS[fit]`."""
    if fit not in FITS:
        raise ValueError(f"fit: expected one of {sorted(FITS)}, got {fit!r}")
    if "chart_gap_mm" in network.typical:
        gap = float(network.typical["chart_gap_mm"][CHART_STEPS.index(FITS[fit])])
        if gap != gap:  # NaN: no training garment that many sizes from its chart size
            raise ValueError(
                f"the {network.garment_class} SizerNet's training data has no garment "
                f"{FITS[fit]:+d} size from its wearer's chart size: no {fit!r} fit"
            )
        return gap
    return float(_typical(network, "mean_gap_mm")[SIZES.index(GRADED_FITS[fit])])


def chart_for(garment_class: str, surface: BodySurface) -> tuple[str | None, BodyMeasurements]:
    """The size chart's size for the body (None for a class without a
    size table) and the body's measurements."""
    measurements = surface.measurements
    has_table = garment_class in SIZE_TABLES
    return (chart_size(garment_class, measurements) if has_table else None), measurements


def measure_fits(
    tpl: GarmentTemplate, surface: BodySurface, garments: dict[str, Any]
) -> list[SizeFit]:
    """The fit of each garment {size: (m, 3)} of class `tpl` on the body
    `surface` (its one BVH and measurements), in size order."""
    model = surface.body
    measurements = surface.measurements
    regions = garment_regions(tpl, model, measurements, surface.vertices)
    torso = torso_faces(tpl, model)
    fits = []
    for size in sorted(garments, key=SIZES.index):
        vertices = np.asarray(_arrays.vertices_of(garments[size]), dtype=np.float64)
        # Signed distance to the closed, outward body: the mean gap is
        # `metrics.mean_gap`'s measure, from the same distances.
        mapped = fit_map(vertices, regions, surface.bvh)
        fits.append(
            SizeFit(
                size=size,
                garment=vertices,
                mean_gap_mm=float(mapped.gaps_mm.mean()),
                tight_share=float(np.mean(mapped.gaps_mm < TIGHT_MM)),
                inside_share=float(np.mean(mapped.gaps_mm < 0)),
                ease_cm=torso_ease(vertices, tpl.faces, measurements, torso),
                fit_map=mapped,
            )
        )
    return fits


def choose_size(
    fits: list[SizeFit],
    target_gap_mm: float,
    fit: str = "regular",
    chart: str | None = None,
    measurements: BodyMeasurements | None = None,
) -> Recommendation:
    """The rule of the module docstring over measured `fits` (in size
    order), with the wanted mean gap `target_gap_mm`; `chart` is the size
    chart's size for the body (`measurements`), reported beside."""
    if not fits:
        raise ValueError("choose_size: no sizes to choose from")
    reasons = []
    candidates = []
    for item in fits:
        ease = " / ".join(f"{name} {value:+.1f}" for name, value in item.ease_cm.items())
        tight = item.fit_map.tight if item.fit_map is not None else ()
        facts = (
            f"{item.size}: mean gap {item.mean_gap_mm:.1f} mm ({fit} fit: {target_gap_mm:.1f} mm), "
            + (f"ease {ease} cm, " if ease else "")
            + f"{100 * item.tight_share:.0f} % within {TIGHT_MM:g} mm of the skin"
            + (f" (tight at the {', '.join(tight)})" if tight else "")
            + f", {100 * item.inside_share:.1f} % inside the body"
        )
        if item.inside_share > MAX_INSIDE:
            reasons.append(f"{facts}: too small, it would cut into the body")
        elif item.tight_share > MAX_TIGHT:
            reasons.append(f"{facts}: too tight")
        else:
            reasons.append(facts)
            candidates.append(item)
    if candidates:
        chosen = min(candidates, key=lambda item: abs(item.mean_gap_mm - target_gap_mm))
    else:
        chosen = fits[-1]
        reasons.append(f"every size is too tight; {chosen.size} is the largest")
    if chart is not None:
        agreement = "as the fit" if chart == chosen.size else f"the fit picks {chosen.size}"
        reasons.append(f"size chart: {chart} for this body's measurements ({agreement})")
    return Recommendation(chosen.size, fits, target_gap_mm, reasons, chart, measurements)
