"""The shipped networks' outputs, pinned: whatever moves between modules,
the weights must still load into the same networks and give the same
numbers. The values were computed once with the shipped weights (float32
on CPU); a refactor that rebuilds a network differently (a missing
buffer, another layer order, a lost `mix`) moves them by millimetres,
while float noise between machines stays below the tolerance."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sizer import body
from sizer.apps.parse import parse_mesh
from sizer.apps.recommend import recommend
from sizer.apps.resize import resize_garment
from sizer.body import REGIONS
from sizer.geometry import vertex_normals

METRES = 2e-5  # 0.02 mm
PINNED = {
    "betas": [0.919523, 1.057055, -1.210833, 0.479016],
    "pose": [
        -0.000109,
        4.3e-05,
        0.000279,
        -0.022223,
        0.011155,
        0.000193,
        0.023825,
        0.018857,
        -0.025925,
    ],
    "trans": [-0.000721, -0.006394, 0.007206],
    "smooth": [0.000307, -0.134165, 0.129871],
    "body": [0.000329, -0.134158, 0.129865],
    "body1000": [-0.042363, -0.088887, 0.581292],
    "tee": [-0.000479, -0.032008, 0.264828],
    "tee10": [-0.167487, -0.066933, 0.508444],
    "pants": [-0.000355, -0.028479, -0.261512],
    "pants10": [-0.054471, 0.116459, 0.092771],
    "S": [-0.001274, -0.031875, 0.272418],
    "gaps": [6.0087, 9.4327, 13.7669, 16.7253],
}


@pytest.fixture(scope="module")
def model() -> body.BodyModel:
    return body.load()


@pytest.fixture(scope="module")
def dressed(model: body.BodyModel) -> tuple[np.ndarray, np.ndarray]:
    """A sampled adult with the torso, arms, hips and thighs pushed 12 mm
    out along the normals: a close-fitting outfit in the body's topology."""
    betas = model.sample_betas(1, seed=5)[0]
    with torch.no_grad():
        vertices = model(betas=betas[None]).vertices[0].numpy()
    labels = model.region_labels.numpy()
    names = ("torso", "upper_arm", "hips", "thigh")
    clothed = np.isin(labels, [REGIONS.index(name) for name in names])
    normals = vertex_normals(vertices, model.faces.numpy().astype(np.int32))
    return (vertices + 0.012 * normals * clothed[:, None]).astype(np.float32), betas.numpy()


def test_parse_resize_and_recommend_give_the_pinned_outputs(
    model: body.BodyModel, dressed: tuple[np.ndarray, np.ndarray]
) -> None:
    registration, betas = dressed
    parsed = parse_mesh(registration, ["t-shirt", "pants"], model)
    np.testing.assert_allclose(parsed.betas[:4], PINNED["betas"], atol=1e-4)
    np.testing.assert_allclose(parsed.pose[[0, 3, 16]].ravel(), PINNED["pose"], atol=1e-5)
    np.testing.assert_allclose(parsed.trans, PINNED["trans"], atol=METRES)
    np.testing.assert_allclose(parsed.smooth_body.mean(0), PINNED["smooth"], atol=METRES)
    np.testing.assert_allclose(parsed.body.mean(0), PINNED["body"], atol=METRES)
    np.testing.assert_allclose(parsed.body[1000], PINNED["body1000"], atol=METRES)
    tee, pants = parsed.garments["t-shirt"], parsed.garments["pants"]
    np.testing.assert_allclose(tee.mean(0), PINNED["tee"], atol=METRES)
    np.testing.assert_allclose(tee[10], PINNED["tee10"], atol=METRES)
    np.testing.assert_allclose(pants.mean(0), PINNED["pants"], atol=METRES)
    np.testing.assert_allclose(pants[10], PINNED["pants10"], atol=METRES)
    resized = resize_garment(
        tee, "t-shirt", "M", ["S"], parsed.betas, parsed.pose, model, trans=parsed.trans
    )
    np.testing.assert_allclose(resized["S"].mean(0), PINNED["S"], atol=METRES)
    recommendation = recommend("t-shirt", betas, body=model)
    gaps = [fit.mean_gap_mm for fit in recommendation.fits]
    np.testing.assert_allclose(gaps, PINNED["gaps"], atol=0.01)
    assert recommendation.size == "M"
