"""Generator v2's plan raises the arms of subjects whose arms lie close to
the torso, and nothing else: the rule draws no random numbers, so every
other subject, size, seed and split of the plan stays as it was."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sizer import body
from sizer.data.synth import generate
from sizer.data.synth.generate import ARM_GAP, ARM_LIMIT, ARM_STEP, Preset, arm_gap, plan

PRESET = Preset("arms", 16, ("t-shirt",), ("pants",), (2,), 0.25, 0.0, variation=True)


def _shoulder_raise(model: body.BodyModel, raised: np.ndarray, stance: np.ndarray) -> float:
    """The angle (rad) the left arm was raised from `stance` to `raised`;
    the right one must mirror it and no other joint may move."""
    left = model.joint_names.index("left_shoulder")
    right = model.joint_names.index("right_shoulder")
    change = raised - stance
    angle = float(-change[left, 1])
    assert change[right, 1] == pytest.approx(angle, abs=1e-12)
    others = np.ones(len(change), dtype=bool)
    others[[left, right]] = False
    assert np.array_equal(change[others], np.zeros_like(change[others]))
    assert np.allclose(change[[left, right]][:, [0, 2]], 0.0, atol=1e-12)
    return angle


def test_plan_raises_arms_only_until_they_clear_the_torso(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    model = body.load("default")
    monkeypatch.setitem(generate.PRESETS, "arms", PRESET)
    raised_plan = plan("arms", 3, model)
    monkeypatch.setattr(generate, "ARM_GAP", -1.0)  # the stance alone
    stance_plan = plan("arms", 3, model)
    assert [entry for entry, _ in raised_plan] == [entry for entry, _ in stance_plan]
    raised_count = 0
    for (_, raised), (_, stance) in zip(raised_plan, stance_plan, strict=True):
        assert np.array_equal(raised.betas, stance.betas)
        assert raised.variation_seed == stance.variation_seed is not None
        angle = _shoulder_raise(model, raised.pose, stance.pose)
        steps = angle / ARM_STEP
        assert steps == pytest.approx(round(steps), abs=1e-9)
        gap = arm_gap(model, raised.betas, raised.pose)
        if angle == 0:
            assert gap >= ARM_GAP
            continue
        raised_count += 1
        # Raised just far enough: one step less was not clear.
        assert gap >= ARM_GAP or angle == pytest.approx(ARM_LIMIT)
        one_less = stance.pose.copy()
        for name, sign in (("left_shoulder", 1.0), ("right_shoulder", -1.0)):
            one_less[model.joint_names.index(name), 1] -= sign * (angle - ARM_STEP)
        assert arm_gap(model, raised.betas, one_less) < ARM_GAP
    # The shape distribution has heavy subjects whose arms touch the torso.
    assert 0 < raised_count < len(raised_plan)


def test_arm_gap_is_the_distance_from_the_middle_of_the_upper_arm_to_the_trunk() -> None:
    """Against a brute-force reference: every mid-arm vertex against every
    trunk vertex (an upper bound of the distance to the trunk's surface),
    and no closer than that minus the trunk's longest edge."""
    from sizer.body import REGIONS

    model = body.load("default")
    betas = model.sample_betas(1, seed=5)[0].double().numpy()
    pose = np.zeros((model.num_joints, 3))
    gap = arm_gap(model, betas, pose)
    with torch.no_grad():
        out = model(model.template.new_tensor(betas)[None], model.template.new_tensor(pose)[None])
    vertices = out.vertices[0].double().numpy()
    joints = out.joints[0].double().numpy()
    labels = model.region_labels.numpy()
    faces = model.faces.numpy()
    trunk_vertices = np.isin(labels, [REGIONS.index("torso"), REGIONS.index("hips")])
    trunk_faces = faces[trunk_vertices[faces].all(axis=1)]
    used = np.unique(trunk_faces)
    nearest = np.inf
    for side in ("left", "right"):
        shoulder = joints[model.joint_names.index(f"{side}_shoulder")]
        elbow = joints[model.joint_names.index(f"{side}_elbow")]
        sign = np.sign(shoulder[0] - joints[0][0])
        arm = vertices[(labels == REGIONS.index("upper_arm")) & (np.sign(vertices[:, 0]) == sign)]
        along = (arm - shoulder) @ (elbow - shoulder) / np.sum((elbow - shoulder) ** 2)
        middle = arm[(along >= 0.4) & (along < 0.6)]
        distances = np.linalg.norm(middle[:, None] - vertices[used][None], axis=2)
        nearest = min(nearest, float(distances.min()))
    corners = vertices[trunk_faces]
    longest = float(np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max())
    assert nearest - longest <= gap <= nearest + 1e-9
    assert gap > 0.01  # the default pose's arms are clear of the torso
