"""The embedded default body model: loads without anny, and matches anny's
own skinned output (run where anny is installed, as in the dev environment
and CI)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from sizer import body
from sizer.body import lbs

TRAINING = Path(__file__).parents[1] / "training"


def test_loads_without_anny() -> None:
    # A fresh interpreter in which importing anny fails.
    script = (
        "import sys; sys.modules['anny'] = None\n"
        "import sizer.body as b\n"
        "m = b.load('default')\n"
        "print(m.num_vertices, m.num_joints, m.num_betas, m.faces.shape[0])"
    )
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["13348", "24", "20", "26692"]


def test_default_model_is_a_plausible_adult_in_a_pose() -> None:
    model = body.load("default", dtype="float64")
    out = model(betas=model.sample_betas(64, seed=3))
    heights = out.vertices[..., 2].amax(1) - out.vertices[..., 2].amin(1)
    assert float(heights.min()) > 1.4
    assert float(heights.max()) < 2.1
    # Faces point outward: the closed surface encloses positive volume.
    v = out.vertices[0]
    f = model.faces
    volume = (
        torch.einsum("fc,fc->f", v[f[:, 0]], torch.linalg.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6
    )
    assert 0.03 < float(volume) < 0.2
    # A-pose: the wrists sit well below the shoulders and away from the hips.
    joints = out.joints[0]
    names = model.joint_names
    for side in ("left", "right"):
        shoulder, wrist = (
            joints[names.index(f"{side}_shoulder")],
            joints[names.index(f"{side}_wrist")],
        )
        assert float(shoulder[2] - wrist[2]) > 0.25
        assert abs(float(wrist[0])) > abs(float(shoulder[0]))
    np.testing.assert_allclose(model.weights.sum(1).numpy(), 1.0, atol=1e-6)
    np.testing.assert_allclose(model.joint_regressor.sum(1).numpy(), 1.0, atol=1e-6)


@pytest.fixture(scope="module")
def anny_model():  # type: ignore[no-untyped-def]
    pytest.importorskip("anny")
    sys.path.insert(0, str(TRAINING))
    import convert_anny

    return convert_anny, convert_anny.build_anny()


def test_matches_anny_on_random_adults_and_small_poses(anny_model) -> None:  # type: ignore[no-untyped-def]
    convert_anny, anny = anny_model
    model = body.load("default", dtype="float64")
    phenotypes = convert_anny.sample_adults(anny, 12, seed=1234)  # not the training seed
    shapes = convert_anny.rest_shapes(anny, phenotypes)
    # Our β for each anny shape: least squares in our shape space.
    directions = model.shapedirs.reshape(-1, model.num_betas).numpy()
    centred = (shapes.vertices - model.template.numpy()).reshape(len(shapes.vertices), -1)
    betas = torch.tensor(np.linalg.lstsq(directions, centred.T, rcond=None)[0].T)
    pose = torch.tensor(np.random.default_rng(5).uniform(-0.25, 0.25, (len(betas), 24, 3)))
    skinned = lbs.skin_body(
        model.template,
        model.shapedirs,
        None,
        model.joint_regressor,
        model.weights,
        model.parents,
        betas,
        pose,
        torch.zeros(len(betas), 3),
    )
    # Anny posed by the same skinning transforms: bone b follows its joint.
    labels = list(anny.bone_labels)
    bone_joint = np.zeros(len(labels), dtype=np.int64)
    for joint, name in enumerate(body.SMPL_JOINT_NAMES):
        for bone in convert_anny.joint_bones(name)[1]:
            bone_joint[labels.index(bone)] = joint
    bone_poses = skinned.transforms[:, bone_joint] @ torch.tensor(shapes.bone_poses)
    with torch.no_grad():
        theirs = anny(
            pose_parameters=bone_poses, phenotype_kwargs=phenotypes, pose_parameterization="world"
        )
    error = (skinned.vertices - theirs["vertices"]).norm(dim=-1).numpy() * 1e3  # mm
    p95 = np.percentile(error, 95)
    print(f"\nvertices vs anny: mean {error.mean():.3f}, p95 {p95:.3f}, max {error.max():.3f} mm")
    assert error.mean() < 0.5
    assert p95 < 1.5
    assert error.max() < 10.0
    joints = lbs.regress_joints(
        model.joint_regressor, model.template + lbs.shape_blend_shapes(betas, model.shapedirs)
    )
    heads = convert_anny.joint_heads(anny, shapes)
    joint_error = np.linalg.norm(joints.numpy() - heads, axis=-1) * 1e3
    print(f"joints vs anny heads: mean {joint_error.mean():.3f}, max {joint_error.max():.3f} mm")
    assert joint_error.max() < 5.0
