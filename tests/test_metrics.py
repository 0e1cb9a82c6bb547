"""The evaluation metrics against hand-computed values, and the resizing
baselines doing what they are documented to do."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sizer import body, garments, metrics
from sizer.baselines import LassoParser, LinearScaling, average_prediction, error_margin
from sizer.geometry import uv_sphere


def test_v_err_and_a_err_by_hand() -> None:
    # A right triangle with legs 1 m: area 0.5 m².
    faces = np.array([[0, 1, 2]])
    target = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    moved = target + np.array([0.003, 0.004, 0.0], np.float32)  # 5 mm each
    assert metrics.v_err(moved, target) == pytest.approx(5.0, rel=1e-5)
    doubled = target * np.float32(np.sqrt(2.0))  # twice the area: +100 %
    assert metrics.a_err(doubled, target, faces) == pytest.approx(100.0, rel=1e-5)
    halved = target * np.float32(np.sqrt(0.5))
    assert metrics.a_err(halved, target, faces) == pytest.approx(50.0, rel=1e-5)
    batch = metrics.v_err(np.stack([moved, target]), np.stack([target, target]))
    np.testing.assert_allclose(batch, [5.0, 0.0], atol=1e-4)
    with pytest.raises(ValueError, match="differ in shape"):
        metrics.a_err(moved[:2], target, faces)


def test_penetration_and_gap_on_a_sphere() -> None:
    vertices, faces = uv_sphere(24, 32, radius=0.1)
    directions = vertices / np.linalg.norm(vertices, axis=1, keepdims=True)
    # A quarter of the points 5 mm inside, the rest 10 mm outside.
    offsets = np.where(np.arange(len(vertices)) % 4 == 0, -0.005, 0.010)
    garment = (directions * (0.1 + offsets[:, None])).astype(np.float32)
    share_inside = float(np.mean(offsets < 0))
    assert metrics.penetration_rate(garment, vertices, faces) == pytest.approx(share_inside)
    # The sphere is faceted: a vertex-based offset is within 0.1 mm of the
    # distance to its polygon.
    assert metrics.mean_gap(garment, vertices, faces) == pytest.approx(
        1000 * offsets.mean(), abs=0.1
    )
    both = metrics.penetration_rate(np.stack([garment, garment]), vertices, faces)
    np.testing.assert_allclose(both, [share_inside, share_inside])


@pytest.fixture(scope="module")
def shirt() -> tuple[body.BodyModel, garments.GarmentTemplate]:
    model = body.load("default")
    return model, garments.template("t-shirt", model)


def test_error_margin_and_average(shirt: tuple[body.BodyModel, garments.GarmentTemplate]) -> None:
    model, template = shirt
    sizes = torch.stack(
        [
            garments.garment_vertices(model, template, model.sample_betas(1, seed=1))[0]
            * (1 + 0.03 * step)
            for step in range(3)
        ]
    ).numpy()
    # Error margin: its error is the change between the ground-truth sizes.
    prediction = error_margin(sizes[0])
    assert metrics.v_err(prediction, sizes[1]) == pytest.approx(metrics.v_err(sizes[0], sizes[1]))
    np.testing.assert_array_equal(prediction, sizes[0])
    # Average prediction: the mean of the sizes, vertex by vertex.
    expected = (sizes[0].astype(np.float64) + sizes[1] + sizes[2]) / 3
    np.testing.assert_allclose(average_prediction(sizes), expected, rtol=1e-12)


def test_linear_scaling_recovers_a_scaling(
    shirt: tuple[body.BodyModel, garments.GarmentTemplate],
) -> None:
    model, template = shirt
    scale = np.array([1.06, 1.08, 1.02])
    neck = template.boundaries["neck"]

    def grown(garment: np.ndarray) -> np.ndarray:
        centre = garment.mean(axis=0)
        out = centre + (garment - centre) * scale
        aligned: np.ndarray = out + (garment[neck].mean(axis=0) - out[neck].mean(axis=0))
        return aligned  # hangs from the neck

    bodies = [
        garments.garment_vertices(model, template, model.sample_betas(1, seed=s))[0]
        .double()
        .numpy()
        for s in range(4)
    ]
    fitted = LinearScaling.fit(template, [(g, grown(g), "M", "L") for g in bodies[:3]])
    np.testing.assert_allclose(fitted.ratios[(1, 2)], scale, rtol=1e-9)
    np.testing.assert_allclose(fitted.predict(bodies[3], "M", "L"), grown(bodies[3]), atol=1e-9)
    np.testing.assert_array_equal(fitted.predict(bodies[3], 1, 1), bodies[3])
    with pytest.raises(ValueError, match=r"no training pairs from L to XL"):
        fitted.predict(bodies[3], "L", "XL")
    with pytest.raises(ValueError, match="size_out: expected one of"):
        fitted.predict(bodies[3], "M", "XXL")
    with pytest.raises(ValueError, match=r"expected \(4767, 3\) for the t-shirt template"):
        fitted.predict(bodies[3][:10], "M", "L")


def test_lasso_parser_recovers_a_sparse_combination(
    shirt: tuple[body.BodyModel, garments.GarmentTemplate],
) -> None:
    model, template = shirt
    neighbours = template.neighbourhoods
    with torch.no_grad():
        poses = 0.1 * torch.randn(
            25, model.num_joints, 3, generator=torch.Generator().manual_seed(0)
        )
        meshes = model(model.sample_betas(25, seed=5), poses).vertices.double().numpy()
    # Ground truth: each garment vertex 0.7 of its anchor, 0.3 of its 4th neighbour.
    truth = np.zeros(neighbours.shape)
    truth[:, 0], truth[:, 3] = 0.7, 0.3
    garments_of = np.einsum("ik,nikc->nic", truth, meshes[:, neighbours])
    pairs = list(zip(meshes[:24], garments_of[:24], strict=True))
    fitted = LassoParser.fit(template, pairs, alpha=1e-9, iterations=100)
    # Held out: the linear model generalises to a new shape and pose.
    assert metrics.v_err(fitted.predict(meshes[24]), garments_of[24]) < 0.5
    batch = fitted.predict(meshes[22:])
    assert batch.shape == (3, template.num_vertices, 3)
    # A larger L1 weight gives sparser rows.
    sparse = LassoParser.fit(template, pairs, alpha=1e-3, iterations=20)
    assert (np.abs(sparse.weights) > 1e-9).sum() < (np.abs(fitted.weights) > 1e-9).sum()
    with pytest.raises(ValueError, match="no training pairs"):
        LassoParser.fit(template, [])
    with pytest.raises(ValueError, match=r"expected \(\.\.\., 13348, 3\)"):
        fitted.predict(meshes[0][:100])
