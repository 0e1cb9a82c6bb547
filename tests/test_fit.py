"""The body fit's pieces that decide where it starts: which side the feet
say is forward, which start goes on after the facing search, and the
optimiser state kept when the search drops starts."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import torch

from sizer.registration.fit import _select
from sizer.registration.starts import (
    MIN_FOOT_SHARE,
    POSE_FAR_SHARE,
    choose_start,
    feet_forward,
)


def _standing_legs(feet: int, rng: np.random.Generator) -> np.ndarray:
    """Shins: a column 0.2-0.5 m high at the origin; feet: a patch on the
    floor 8 cm ahead of them along +x; the rest: a torso far above."""
    shins = np.c_[rng.normal(0, 0.03, (400, 2)), rng.uniform(0.2, 0.5, 400)]
    on_floor = np.c_[rng.normal((0.08, 0.0), 0.03, (feet, 2)), rng.uniform(0, 0.05, feet)]
    torso = np.c_[rng.normal(0, 0.15, (6000, 2)), rng.uniform(0.8, 1.7, 6000)]
    return np.concatenate([shins, on_floor, torso]).astype(np.float32)


def test_feet_say_forward_only_when_enough_of_them_are_seen() -> None:
    rng = np.random.default_rng(0)
    seen = _standing_legs(400, rng)
    direction = feet_forward(seen)
    assert direction is not None
    np.testing.assert_allclose(direction, [1.0, 0.0], atol=0.05)
    # The same feet, seen in half the share of the samples they must hold.
    few = int(0.5 * MIN_FOOT_SHARE * 6400)
    assert feet_forward(_standing_legs(few, rng)) is None


def test_the_a_pose_start_stays_unless_another_fits_or_reaches_more() -> None:
    # Only A-pose headings: the lowest error.
    assert choose_start(["a-pose", "a-pose"], [0.5, 0.4], [0.0, 0.0]) == 1
    # A T-pose fitting 8 % better does not win; 25 % better does.
    assert choose_start(["a-pose", "t-pose"], [0.50, 0.46], [0.01, 0.0]) == 0
    assert choose_start(["a-pose", "t-pose"], [0.50, 0.375], [0.01, 0.0]) == 1
    # Raised arms: a higher error, but the A-pose leaves 12 % far away.
    poses = ["t-pose", "a-pose", "arms-up", "a-pose"]
    assert choose_start(poses, [0.288, 0.320, 0.305, 0.285], [0.124, 0.118, 0.001, 0.121]) == 2
    # What the A-pose leaves far away counts only over POSE_FAR_SHARE.
    below = 0.9 * POSE_FAR_SHARE
    assert choose_start(["a-pose", "arms-up"], [0.30, 0.31], [below, 0.0]) == 0
    with pytest.raises(ValueError, match="A-pose"):
        choose_start(["t-pose"], [0.1], [0.0])


def test_starts_kept_go_on_as_if_fitted_alone() -> None:
    """Rows are independent under Adam (element-wise moments): the rows kept
    after some steps end where they would have alone."""
    targets = torch.tensor([[1.0, -2.0], [0.5, 3.0], [-1.0, 0.0]])

    def run(rows: list[int], keep_after: int | None) -> torch.Tensor:
        first = torch.zeros(len(rows), 2, requires_grad=True)
        second = torch.zeros(len(rows), 1, requires_grad=True)
        groups: list[dict[str, Any]] = [{"params": [first], "lr": 0.05}, {"params": [second]}]
        optimiser = torch.optim.Adam(groups, lr=0.1)
        chosen = torch.tensor(rows)
        for step in range(30):
            if keep_after is not None and step == keep_after:
                kept = torch.tensor([2, 0])
                first, second = _select(optimiser, (first, second), kept)
                chosen = chosen[kept]
            optimiser.zero_grad()
            loss = (first - targets[chosen]).square().sum() + (second - 2.0).pow(4).sum()
            torch.autograd.backward(loss)
            optimiser.step()
        return torch.cat([first, second], dim=1).detach()

    pruned = run([0, 1, 2], keep_after=12)
    alone = torch.cat([run([2], None), run([0], None)])
    torch.testing.assert_close(pruned, alone)
