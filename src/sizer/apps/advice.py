"""Your size from a scan of you: every garment class sized at once on a
bare scan's own surface.

A scan in underwear or swimwear is a body, not a garment. It is
registered bare (`sizer.registration.register(..., bare=True)`), and each
class's sizes are predicted from what SizerNet knows of the class on that
shape and pose (its typical garment of the body's chart size, as
`recommend` does without a garment), then measured against the
registration itself: the person's own surface with its offsets, not the
smooth body, whose tape measurements also give each class's size chart.
The body is skinned once and the surface's BVH and measurements are made
once for all the classes (`recommend_on`).

A clothed scan is refused (`check_bare`): its cloth would be taken for the
person. Bare skin lies on the smooth body fitted to it as skin; cloth
stands off it. Of bare captures (seven poses, heavy, one camera, noise, a
hair bun) at most 1.4 % of the scan lay more than `BARE_GAP` from the
smooth body (the bun's hair; 0.3 % or less without it); of a sewn tee and
trousers registered as bare, 31.6 % (a scanner mesh) and 12.6 % (one
depth camera).

`recommend_all` computes the result once (`SizeAdvice`); `advice_table`,
`advice_record` and `save_advice` render it.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.apps.recommend import FITS, Recommendation, recommend_on
from sizer.apps.session import Session
from sizer.body.measurements import BodyMeasurements
from sizer.garments import GARMENT_CLASSES

__all__ = [
    "BARE_GAP",
    "MAX_OFF_BODY",
    "SizeAdvice",
    "advice_record",
    "advice_table",
    "check_bare",
    "recommend_all",
    "save_advice",
]

BARE_GAP = 0.01  # m
MAX_OFF_BODY = 0.05  # the share of the scan beyond BARE_GAP that says clothing


@dataclass(frozen=True)
class SizeAdvice:
    """Every class's size for one person, measured on their own surface.

    Attributes:
        recommendations: {class: its `Recommendation`}, in the order of
            `GARMENT_CLASSES`.
        measurements: the person's tape measurements (of `surface`).
        surface: (V, 3) the person's surface the fits were measured against
            (the registration, in the body frame).
        betas: (S,) and pose: (J, 3) the body under it.
        fit: the wanted fit ("slim", "regular" or "loose").
    """

    recommendations: dict[str, Recommendation]
    measurements: BodyMeasurements
    surface: NDArray[np.float32]
    betas: NDArray[np.float64]
    pose: NDArray[np.float64]
    fit: str

    def sizes(self) -> dict[str, str]:
        """{class: the recommended size}."""
        return {name: item.size for name, item in self.recommendations.items()}


def check_bare(registration: Any) -> None:
    """Refuse a registration whose scan is not bare skin (more than
    `MAX_OFF_BODY` of its samples farther than `BARE_GAP` from the smooth
    body: `Registration.body_residuals`)."""
    residuals = np.asarray(registration.body_residuals, dtype=np.float64)
    off = float(np.mean(residuals > BARE_GAP)) if residuals.size else 0.0
    if off > MAX_OFF_BODY:
        raise ValueError(
            f"the scan does not look bare: {100 * off:.1f} % of it lies more than "
            f"{1000 * BARE_GAP:.0f} mm off the body fitted to it as skin (bare scans: under "
            f"{100 * MAX_OFF_BODY:.0f} %); to size what it wears, give --wearing CLASS..."
        )


def recommend_all(
    registration: Any,
    classes: tuple[str, ...] | list[str] | None = None,
    fit: str = "regular",
    session: Session | None = None,
) -> SizeAdvice:
    """A size of every garment class (or of `classes`) for the person a
    bare registration shows (`sizer.registration.register(..., bare=True)`,
    or anything with its `vertices`, `betas`, `pose` and `body_residuals`,
    in the body frame).

    Raises:
        ValueError: the scan is not bare (`check_bare`), an unknown class
            or fit.
    """
    check_bare(registration)
    if fit not in FITS:
        raise ValueError(f"fit: expected one of {sorted(FITS)}, got {fit!r}")
    chosen = tuple(GARMENT_CLASSES if classes is None else classes)
    unknown = [name for name in chosen if name not in GARMENT_CLASSES]
    if unknown or not chosen:
        raise ValueError(f"classes: expected some of {list(GARMENT_CLASSES)}, got {list(chosen)}")
    session = session if session is not None else Session()
    betas = np.asarray(registration.betas, dtype=np.float64).reshape(-1)
    pose = np.asarray(registration.pose, dtype=np.float64)
    posed = session.posed_body(betas, pose)
    surface = posed.under(registration.vertices)
    recommendations = {
        name: recommend_on(posed, surface, name, session, fit=fit)
        for name in GARMENT_CLASSES
        if name in chosen
    }
    return SizeAdvice(
        recommendations=recommendations,
        measurements=surface.measurements,
        surface=surface.vertices,
        betas=betas,
        pose=pose,
        fit=fit,
    )


def _chosen_fit(recommendation: Recommendation) -> Any:
    return next(item for item in recommendation.fits if item.size == recommendation.size)


def advice_table(advice: SizeAdvice) -> str:
    """The advice as a text table: per class the size, the chart's size,
    the recommended size's ease at the lines it crosses and where it is
    tight."""
    measurements = advice.measurements
    lines = [
        f"chest {measurements.chest:.1f} cm, waist {measurements.waist:.1f} cm, "
        f"hip {measurements.hip:.1f} cm ({advice.fit} fit)",
        f"{'class':<12} {'size':<5} {'chart':<6} {'ease (cm)':<34} tight at",
    ]
    for name, recommendation in advice.recommendations.items():
        chosen = _chosen_fit(recommendation)
        ease = ", ".join(f"{line} {value:+.1f}" for line, value in chosen.ease_cm.items())
        tight = ", ".join(chosen.fit_map.tight) if chosen.fit_map is not None else ""
        chart = recommendation.chart_size or "-"
        lines.append(
            f"{name:<12} {recommendation.size:<5} {chart:<6} {ease or '-':<34} {tight or '-'}"
        )
    return "\n".join(lines)


def advice_record(advice: SizeAdvice) -> dict[str, Any]:
    """The advice as plain data (`recommendation.json`)."""
    measurements = advice.measurements
    classes = {}
    for name, recommendation in advice.recommendations.items():
        classes[name] = {
            "size": recommendation.size,
            "chart_size": recommendation.chart_size,
            "target_gap_mm": recommendation.target_gap_mm,
            "reasons": recommendation.reasons,
            "sizes": {
                item.size: {
                    "mean_gap_mm": item.mean_gap_mm,
                    "tight_share": item.tight_share,
                    "inside_share": item.inside_share,
                    "ease_cm": item.ease_cm,
                    "tight": list(item.fit_map.tight) if item.fit_map is not None else [],
                }
                for item in recommendation.fits
            },
        }
    return {
        "fit": advice.fit,
        "measurements_cm": {
            "chest": measurements.chest,
            "waist": measurements.waist,
            "hip": measurements.hip,
        },
        "betas": advice.betas.tolist(),
        "classes": classes,
    }


def save_advice(
    folder: str | os.PathLike[str], advice: SizeAdvice, session: Session | None = None
) -> list[Path]:
    """Write `recommendation.json` and every class's and size's fit map
    (`fit-<class>-<size>.png`) to `folder`; returns the paths written."""
    from sizer.apps.fitmap import save_fit_maps
    from sizer.garments import template

    session = session if session is not None else Session()
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    record = out / "recommendation.json"
    record.write_text(json.dumps(advice_record(advice), indent=1))
    written = [record]
    faces = session.body.faces.numpy()
    for name, recommendation in advice.recommendations.items():
        written += save_fit_maps(
            out, recommendation, template(name, session.body), advice.surface, faces
        )
    return written
