"""Body measurements of the default body: against independent computations
of the same definitions, and invariants (scaling, ordering)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sizer import body
from sizer.body import REGIONS
from sizer.body.measurements import BodyMeasurements, measure


@pytest.fixture(scope="module")
def model() -> body.BodyModel:
    return body.load("default")


def measure_output(model: body.BodyModel, out: body.BodyOutput, index: int = 0) -> BodyMeasurements:
    return measure(
        out.vertices[index], model.faces, out.joints[index], model.joint_names, model.region_labels
    )


def hull_perimeter(points: np.ndarray) -> float:
    """Convex-hull perimeter by Qhull (scipy), independent of sizer.geometry."""
    from scipy.spatial import ConvexHull

    return float(ConvexHull(points).area)  # in 2-D, "area" is the perimeter


def test_default_body_torso_girths_match_a_reference(model: body.BodyModel) -> None:
    out = model()
    result = measure_output(model, out)
    vertices = out.vertices[0].double().numpy()
    faces = model.faces.numpy()
    labels = model.region_labels.numpy()
    trunk = [REGIONS.index(n) for n in ("torso", "hips", "thigh")]
    keep = np.isin(labels[faces], trunk).all(axis=1)
    up = result.landmarks.up
    for name in ("chest", "waist"):
        height = getattr(result.landmarks, name)
        crossings = []
        for face in faces[keep]:
            for i, j in ((0, 1), (1, 2), (2, 0)):
                p, q = vertices[face[i]], vertices[face[j]]
                hp, hq = p @ up - height, q @ up - height
                if (hp >= 0) != (hq >= 0):
                    crossings.append(p + hp / (hp - hq) * (q - p))
        planar = np.array(crossings)[:, :2]  # up is z to 0.3 %: drop it
        assert getattr(result, name) == pytest.approx(hull_perimeter(planar) * 100, 2e-3)
    assert result.height == pytest.approx(np.ptp(vertices @ up) * 100, 1e-6)
    # The body model's rest shape: a woman of average build (cm).
    assert 160 < result.height < 180
    assert result.waist < result.chest < result.hip
    assert result.wrist < result.upper_arm < result.thigh
    assert result.knee < result.thigh
    assert 0.4 < result.inseam / result.height < 0.55


def test_measurements_scale_with_the_body(model: body.BodyModel) -> None:
    out = model(model.sample_betas(1, seed=3))
    base = measure_output(model, out)
    scaled = measure(
        out.vertices[0] * 1.1,
        model.faces,
        out.joints[0] * 1.1,
        model.joint_names,
        model.region_labels,
    )
    for name, value in base.as_dict().items():
        assert scaled.as_dict()[name] == pytest.approx(1.1 * value, rel=0.02, abs=0.05), name


def test_a_heavier_body_measures_larger(model: body.BodyModel) -> None:
    betas = model.sample_betas(16, seed=0)
    out = model(betas)
    results = [measure_output(model, out, i) for i in range(16)]
    volume_proxy = np.array([r.hip for r in results])
    waists = np.array([r.waist for r in results])
    # Hip and waist girths go together across sampled adults.
    assert np.corrcoef(volume_proxy, waists)[0, 1] > 0.7
    assert all(r.as_dict().keys() == results[0].as_dict().keys() for r in results)
    assert all(np.isfinite(list(r.as_dict().values())).all() for r in results)


def test_bad_input_is_a_value_error(model: body.BodyModel) -> None:
    out = model()
    with pytest.raises(ValueError, match="vertices"):
        measure(
            torch.zeros(5, 2), model.faces, out.joints[0], model.joint_names, model.region_labels
        )
    names = ("a",) * model.num_joints
    with pytest.raises(ValueError, match="joint_names"):
        measure(out.vertices[0], model.faces, out.joints[0], names, model.region_labels)
    vertices = out.vertices[0].clone()
    vertices[0, 0] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        measure(vertices, model.faces, out.joints[0], model.joint_names, model.region_labels)
