"""The shipped networks' outputs, pinned: whatever moves between modules,
the weights must still load into the same networks and give the same
numbers. The values were computed once with the shipped weights (float32
on CPU); a refactor that rebuilds a network differently (a missing
buffer, another layer order, a lost `mix`) moves them by millimetres,
while float noise between machines stays below the tolerance. (They were
pinned again when `sample_betas` moved to the Cholesky factor: with numpy's
default SVD the sampled subject itself depended on the CPU.)"""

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
    "betas": [-0.84104, -0.692213, -0.477028, 0.337396],
    "pose": [
        -0.000285,
        -0.000254,
        8.9e-05,
        0.003543,
        0.006691,
        -0.014934,
        0.002673,
        -0.000847,
        -0.014124,
    ],
    "trans": [0.000206, 0.000677, -0.003834],
    "smooth": [0.000303, -0.139133, 0.238517],
    "body": [0.000326, -0.139137, 0.238539],
    "body1000": [-0.046054, -0.081445, 0.735758],
    "tee": [-0.000455, -0.02404, 0.39853],
    "tee10": [-0.195747, -0.060021, 0.645135],
    "pants": [-0.000298, -0.015184, -0.161729],
    "pants10": [-0.048232, 0.086209, 0.21963],
    "S": [-0.001275, -0.024349, 0.406301],
    "gaps": [5.7976, 9.4402, 13.6901, 16.6473],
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
