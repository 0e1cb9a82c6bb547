"""The applications do each piece of work once: a body is skinned once and
its BVH built once however many sizes are predicted and measured, and a
session loads each network once."""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np
import pytest
import torch

from sizer import _core as core
from sizer import body
from sizer.apps import Session, recommend, resize_garment
from sizer.body import lbs
from sizer.garments import garment_frame, template
from sizer.geometry import MeshBVH, closest
from sizer.models import pretrained


@pytest.fixture
def counts(monkeypatch: pytest.MonkeyPatch) -> Counter[str]:
    """Counts skinnings, BVH builds and weights files read while a test runs."""
    seen: Counter[str] = Counter()

    def counted(name: str, function: Any) -> Any:
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            seen[name] += 1
            return function(*args, **kwargs)

        return wrapper

    monkeypatch.setattr("sizer.body.model.skin_body", counted("skin", lbs.skin_body))

    class CountingCore:
        """The extension, counting every BVH it builds (one per mesh of a
        batched query)."""

        def __getattr__(self, name: str) -> Any:
            real = getattr(core, name)
            if name == "MeshBVH":
                return counted("bvh", real)
            if name.endswith("_batched"):

                def batched(vertices: Any, *rest: Any) -> Any:
                    seen["bvh"] += len(vertices)
                    return real(vertices, *rest)

                return batched
            return real

    monkeypatch.setattr(closest, "_core", CountingCore())
    monkeypatch.setattr(pretrained, "read_pretrained", counted("load", pretrained.read_pretrained))
    return seen


@pytest.fixture(scope="module")
def model() -> body.BodyModel:
    return body.load()


def test_recommend_skins_the_body_once_and_builds_one_bvh(
    model: body.BodyModel, counts: Counter[str]
) -> None:
    betas = model.sample_betas(1, seed=2)[0].numpy()
    session = Session(model)
    session.sizer_net("t-shirt")  # loading builds the template and skins its rest body
    assert counts["load"] == 1, counts
    counts.clear()
    first = recommend("t-shirt", betas, session=session)
    assert len(first.fits) == 4
    assert counts == {"skin": 1, "bvh": 1}, counts
    # The same question again on the same session: one more of each, and
    # no weights read again.
    again = recommend("t-shirt", betas, session=session)
    assert counts == {"skin": 2, "bvh": 2}, counts
    assert again.size == first.size


def test_a_session_gives_what_separate_calls_give(model: body.BodyModel) -> None:
    """The shared skinning is the one SizerNet would do on its own."""
    betas = model.sample_betas(1, seed=4)[0].numpy()
    pose = np.zeros((model.num_joints, 3))
    pose[model.joint_names.index("spine1")] = [0.1, 0.0, 0.05]
    tpl = template("t-shirt", model)
    with torch.no_grad():
        frame = garment_frame(
            model,
            tpl,
            torch.tensor(betas, dtype=torch.float32)[None],
            torch.tensor(pose, dtype=torch.float32)[None],
        )
        garment = frame.pose()[0].numpy()
    session = Session(model)
    shared = resize_garment(garment, "t-shirt", "M", ["S", "XL"], betas, pose, session=session)
    net = session.sizer_net("t-shirt")
    with torch.no_grad():
        alone = net(
            torch.from_numpy(garment)[None].expand(2, -1, -1),
            torch.tensor(betas, dtype=torch.float32)[None].expand(2, -1),
            torch.tensor([1, 1]),
            torch.tensor([0, 3]),
            torch.tensor(pose, dtype=torch.float32)[None].expand(2, -1, -1),
        )
    np.testing.assert_allclose(shared["S"], alone[0].numpy(), atol=1e-6)
    np.testing.assert_allclose(shared["XL"], alone[1].numpy(), atol=1e-6)
    posed = session.posed_body(betas, pose)
    assert posed.bvh is posed.bvh  # built once, then cached
    assert isinstance(posed.bvh, MeshBVH)
