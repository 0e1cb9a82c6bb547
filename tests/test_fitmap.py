"""Fit maps and the size advice around them: regions under a garment, the
tight ones found where a garment is made to cling, the ease and the size
chart reported by `recommend`, the PNGs written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from sizer.apps import recommend
from sizer.apps.fitmap import (
    FIT_REGIONS,
    TIGHT_MM,
    fit_map,
    garment_regions,
    save_fit_maps,
    torso_faces,
)
from sizer.body import REGIONS, BodyModel, default_body, measure
from sizer.body.measurements import BodyMeasurements
from sizer.garments import garment_vertices, template
from sizer.geometry import MeshBVH, vertex_normals
from sizer.patterns.sizes import chart_size
from sizer.sizes import SIZES

ALLOWED = {*FIT_REGIONS, *(name.replace("_", " ") for name in REGIONS)} - {"torso", "hips"}


@pytest.fixture(scope="module")
def model() -> BodyModel:
    return default_body()


@pytest.fixture(scope="module")
def standing(model: BodyModel) -> tuple[np.ndarray, BodyMeasurements]:
    with torch.no_grad():
        out = model(betas=model.sample_betas(1, seed=11))
    vertices = out.vertices[0].numpy()
    measured = measure(
        vertices,
        model.faces.numpy(),
        out.joints[0].numpy(),
        model.joint_names,
        model.region_labels.numpy(),
    )
    return vertices, measured


def test_regions_under_the_garments(
    model: BodyModel, standing: tuple[np.ndarray, BodyMeasurements]
) -> None:
    vertices, measured = standing
    up = measured.landmarks.up
    shirt, pants = template("t-shirt", model), template("pants", model)
    shirt_regions = garment_regions(shirt, model, measured, vertices)
    assert set(shirt_regions) <= ALLOWED
    assert {"chest", "waist", "upper arm"} <= set(shirt_regions)
    heights = vertices[shirt.anchors] @ up
    assert heights[shirt_regions == "chest"].min() >= heights[shirt_regions == "waist"].max()
    assert {"hip", "thigh"} <= set(garment_regions(pants, model, measured, vertices))
    # Sleeve faces leave the torso girths; the pants keep every face.
    torso = torso_faces(shirt, model)
    sleeve_vertices = np.flatnonzero(shirt_regions == "upper arm")
    assert not torso[np.isin(shirt.faces, sleeve_vertices).any(axis=1)].any()
    assert 0.5 < torso.mean() < 1.0
    assert torso_faces(pants, model).all()


def test_a_garment_made_to_cling_at_the_chest_is_tight_there(
    model: BodyModel, standing: tuple[np.ndarray, BodyMeasurements]
) -> None:
    vertices, measured = standing
    shirt = template("t-shirt", model)
    worn = garment_vertices(model, shirt, betas=model.sample_betas(1, seed=11))[0].numpy()
    regions = garment_regions(shirt, model, measured, vertices)
    normals = vertex_normals(worn, shirt.faces)
    # 12 mm off the skin everywhere, 1 mm at the chest.
    offsets = np.where(regions == "chest", 0.001, 0.012)
    loose_but_chest = worn + offsets[:, None] * normals
    bvh = MeshBVH(vertices, model.faces.numpy())
    mapped = fit_map(loose_but_chest, regions, bvh)
    assert mapped.tight == ("chest",)
    assert mapped.gaps_mm.shape == (shirt.num_vertices,)
    assert np.median(mapped.gaps_mm[regions == "waist"]) == pytest.approx(12.0, abs=1.5)
    assert np.mean(mapped.gaps_mm[regions == "chest"] < TIGHT_MM) > 0.5
    with pytest.raises(ValueError, match="regions"):
        fit_map(loose_but_chest, regions[:-1], bvh)


def test_recommend_reports_ease_chart_and_fit_maps(model: BodyModel, tmp_path: Path) -> None:
    betas = np.zeros(model.num_betas)
    betas[:2] = (1.5, 0.5)
    advice = recommend("t-shirt", betas)
    assert [item.size for item in advice.fits] == list(SIZES)
    chest = [item.ease_cm["chest"] for item in advice.fits]
    assert chest == sorted(chest)  # a larger size has more ease
    for item in advice.fits:
        assert item.fit_map is not None
        assert item.mean_gap_mm == pytest.approx(float(item.fit_map.gaps_mm.mean()))
        assert set(item.ease_cm) <= {"chest", "waist", "hip"}
    assert advice.measurements is not None
    assert advice.chart_size == chart_size("t-shirt", advice.measurements)
    assert advice.reasons[-1].startswith(f"size chart: {advice.chart_size}")
    assert advice.agrees_with_chart == (advice.chart_size == advice.size)
    shirt = template("t-shirt", model)
    with torch.no_grad():
        body = model(betas=torch.as_tensor(betas, dtype=torch.float32)[None]).vertices[0]
    written = save_fit_maps(tmp_path, advice, shirt, body.numpy(), model.faces.numpy())
    assert [path.name for path in written] == [f"fit-t-shirt-{size}.png" for size in SIZES]
    assert all(path.stat().st_size > 10_000 for path in written)


def test_advice_can_be_measured_against_another_surface(model: BodyModel) -> None:
    from sizer.apps import Session

    session = Session(model)
    betas = np.zeros(model.num_betas)
    posed = session.posed_body(betas)
    default = recommend("pants", betas, session=session)
    same = recommend("pants", betas, session=session, under=posed.vertices)
    assert [f.mean_gap_mm for f in same.fits] == [f.mean_gap_mm for f in default.fits]
    # The same body 5 mm fuller: every gap 5 mm smaller (about; not at sharp folds).
    normals = vertex_normals(posed.vertices, model.faces.numpy())
    fuller = recommend("pants", betas, session=session, under=posed.vertices + 0.005 * normals)
    for wider, base in zip(fuller.fits, default.fits, strict=True):
        assert wider.mean_gap_mm == pytest.approx(base.mean_gap_mm - 5.0, abs=0.5)
    with pytest.raises(ValueError, match="under"):
        posed.under(posed.vertices[:-1])
