"""The generator's plans: deterministic, the `full` preset's shape (classes,
splits, one design per outfit), and generator v2's arm rule, which raises
the arms of subjects whose arms lie close to the torso and nothing else:
it draws no random numbers, so every other subject, size, seed and split
of the plan stays as it was."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest
import torch

from sizer import body, garments
from sizer.data import SampleEntry
from sizer.data.synth import PRESETS, Outfit, generate, scale_factors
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


@pytest.fixture(scope="module")
def full_plan() -> list[tuple[SampleEntry, Outfit]]:
    """The `full` preset's plan (about a minute: it measures and poses 100
    subjects), made once for the tests that read it."""
    return plan("full", 0, body.load("default"))


def test_grading_and_plans(full_plan: list[tuple[SampleEntry, Outfit]]) -> None:
    girth, length = scale_factors("t-shirt", "M", girth=1.0, length=0.7)
    assert girth == pytest.approx(1.08)
    assert length == 1.0
    small, large = (scale_factors("t-shirt", s, 1.0, 0.7) for s in ("S", "XL"))
    assert small[0] < girth < large[0]
    model = body.load("default")
    # A plan is a function of preset and seed only: no state carries over
    # from one plan to the next (the arm test plans twice with variation).
    first_tiny = [(entry, outfit.pose) for entry, outfit in plan("tiny", 0, model)]
    again_tiny = [(entry, outfit.pose) for entry, outfit in plan("tiny", 0, model)]
    assert [e for e, _ in first_tiny] == [e for e, _ in again_tiny]
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(first_tiny, again_tiny, strict=True))
    first = [entry for entry, _ in full_plan]
    assert len({e.subject for e in first}) == PRESETS["full"].subjects
    assert 1500 < len(first) < 2200
    assert {name for e in first for name in e.garments} == set(garments.GARMENT_CLASSES)
    assert not [e.id for e in first if {"coat", "skirt"} <= set(e.garments)]
    # About a fifth held out, as the paper's 40 scans per class.
    assert 0.15 < sum(e.split == "test" for e in first) / len(first) < 0.25


def test_full_plan_draws_one_design_per_outfit(
    full_plan: list[tuple[SampleEntry, Outfit]],
) -> None:
    model = body.load()
    full = full_plan
    by_outfit: dict[tuple[str, str], set[int | None]] = defaultdict(set)
    for entry, outfit in full:
        upper = next(n for n in entry.garments if garments.spec(n).layer == "upper")
        by_outfit[(entry.subject, upper)].add(outfit.variation_seed)
    assert all(len(seeds) == 1 and None not in seeds for seeds in by_outfit.values())
    assert len({next(iter(seeds)) for seeds in by_outfit.values()}) == len(by_outfit)
    assert all(outfit.variation_seed is None for _, outfit in plan("tiny", 0, model))


def test_the_hip_section_of_a_body_whose_hips_end_below_the_hip_line(
    full_plan: list[tuple[SampleEntry, Outfit]],
) -> None:
    """The full preset's s047: its measured hip line lies 6 mm above the
    faces labelled hips, so the section through hips and thighs there is
    empty; the skirt's aspect comes from the torso's section instead."""
    from sizer.data.synth.outfit import subject
    from sizer.patterns.placement.body import BodyPlacement
    from sizer.patterns.placement.moulds import aspect_and_centre

    model = body.load("default")
    _, outfit = next(item for item in full_plan if item[0].id == "s047_t-shirt-M_skirt-M")
    _, _, vertices, joints, faces = subject(model, outfit)
    placement = BodyPlacement.of(vertices, faces, joints, model.joint_names, model.region_labels)
    hip = placement.measurements.landmarks.hip
    assert len(placement.section(hip, ("hips", "thigh"))) == 0
    aspect, centre = aspect_and_centre(placement, hip, ("hips", "thigh"))
    assert 0.4 < aspect < 1.0  # deeper than nothing, narrower than round
    assert np.isfinite(centre).all()
    with pytest.raises(ValueError, match="no section of the body's"):
        aspect_and_centre(placement, hip + 2.0, ("hips", "thigh"))
