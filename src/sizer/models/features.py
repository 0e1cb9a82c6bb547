"""Input features the networks share: an even subset of body vertices,
one-hot sizes, and zero-initialised output layers (the normals they read
are `sizer.geometry.differentiable.torch_vertex_normals`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from sizer.sizes import SIZES

__all__ = ["farthest_points", "size_one_hot", "zero_linear"]


def farthest_points(points: NDArray[Any], count: int) -> NDArray[np.int64]:
    """`count` indices of `points` (N, 3) spread evenly by farthest-point
    sampling from point 0 (deterministic)."""
    points = np.asarray(points, dtype=np.float64)
    if not 1 <= count <= len(points):
        raise ValueError(f"count: expected 1..{len(points)}, got {count}")
    chosen = np.zeros(count, dtype=np.int64)
    distances = np.linalg.norm(points - points[0], axis=1)
    for step in range(1, count):
        chosen[step] = int(distances.argmax())
        distances = np.minimum(distances, np.linalg.norm(points - points[chosen[step]], axis=1))
    return chosen


def size_one_hot(sizes: torch.Tensor) -> torch.Tensor:
    """(B,) size indices into ("S", "M", "L", "XL") -> (B, 4) float one-hot."""
    if sizes.ndim != 1 or sizes.dtype.is_floating_point:
        raise ValueError(
            f"sizes: expected (B,) integer indices, got {tuple(sizes.shape)} {sizes.dtype}"
        )
    if len(sizes) and (int(sizes.min()) < 0 or int(sizes.max()) >= len(SIZES)):
        raise ValueError(
            f"sizes: expected indices into {SIZES} (0..{len(SIZES) - 1}), got {sizes.tolist()}"
        )
    return torch.nn.functional.one_hot(sizes.long(), len(SIZES)).float()


def zero_linear(inputs: int, outputs: int) -> nn.Linear:
    """A linear layer that starts at zero (weights and bias), so a network
    ending in it starts at whatever its output is added to."""
    layer = nn.Linear(inputs, outputs)
    nn.init.zeros_(layer.weight)
    nn.init.zeros_(layer.bias)
    return layer
