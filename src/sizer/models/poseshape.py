"""The pose and shape regressors `f^θ`, `f^β` (paper Sec. 4.1, 4.5): two
fully connected layers and a linear output, from the clothed registration
to the body's pose or shape."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from sizer.body import BodyModel
from sizer.models.features import farthest_points, zero_linear

__all__ = [
    "PoseRegressor",
    "PoseShapeNet",
    "ShapeRegressor",
    "SmoothBody",
    "regressed_smooth_body",
]

INPUT_VERTICES = 1024  # evenly spread body vertices the regressors read
HIDDEN = 256


class _Regressor(nn.Module):
    """Registration (B, V, 3) -> a parameter vector, through the centred
    coordinates of `INPUT_VERTICES` farthest-point-sampled body vertices
    (the full 13k-vertex mesh would make the first layer 40 times larger
    without telling a smooth body's pose or shape much more)."""

    def __init__(self, body: BodyModel, outputs: int, hidden: int, input_vertices: int) -> None:
        super().__init__()
        self.num_body_vertices = body.num_vertices
        rest = body.template.detach().cpu().double().numpy()
        self.register_buffer(
            "input_ids",
            torch.from_numpy(farthest_points(rest, min(input_vertices, body.num_vertices))),
        )
        self.layers = nn.Sequential(
            nn.Linear(3 * len(self.input_ids), hidden),
            nn.ReLU(),
            nn.Linear(hidden, hidden),
            nn.ReLU(),
            zero_linear(hidden, outputs),  # starts at the A-pose, the mean shape
        )

    input_ids: torch.Tensor

    def _features(self, registration: torch.Tensor) -> torch.Tensor:
        if registration.ndim != 3 or registration.shape[1:] != (self.num_body_vertices, 3):
            raise ValueError(
                f"registration: expected (B, {self.num_body_vertices}, 3) for this body model, "
                f"got {tuple(registration.shape)}"
            )
        points = registration[:, self.input_ids]  # (B, N, 3)
        points = points - points.mean(dim=1, keepdim=True)
        return points.flatten(1)  # (B, 3N)


class PoseRegressor(_Regressor):
    """`f^θ`: registration (B, V, 3) -> axis-angle pose (B, J, 3)."""

    def __init__(
        self, body: BodyModel, hidden: int = HIDDEN, input_vertices: int = INPUT_VERTICES
    ) -> None:
        super().__init__(body, 3 * body.num_joints, hidden, input_vertices)
        self.num_joints = body.num_joints

    def forward(self, registration: torch.Tensor) -> torch.Tensor:
        out: torch.Tensor = self.layers(self._features(registration))
        return out.reshape(-1, self.num_joints, 3)  # (B, J, 3)


class ShapeRegressor(_Regressor):
    """`f^β`: registration (B, V, 3) -> shape coefficients (B, S), offset by
    the body model's mean shape."""

    def __init__(
        self, body: BodyModel, hidden: int = HIDDEN, input_vertices: int = INPUT_VERTICES
    ) -> None:
        super().__init__(body, body.num_betas, hidden, input_vertices)
        self.register_buffer("betas_mean", torch.tensor(body.data.betas_mean, dtype=torch.float32))

    betas_mean: torch.Tensor

    def forward(self, registration: torch.Tensor) -> torch.Tensor:
        out: torch.Tensor = self.layers(self._features(registration)) + self.betas_mean
        return out  # (B, S)


class PoseShapeNet(nn.Module):
    """Both regressors in one module, as they are trained (one optimiser,
    one DDP wrapper) and shipped (one weights file): registration (B, V, 3)
    -> (pose (B, J, 3), betas (B, S))."""

    def __init__(
        self, body: BodyModel, hidden: int = HIDDEN, input_vertices: int = INPUT_VERTICES
    ) -> None:
        super().__init__()
        self.pose = PoseRegressor(body, hidden, input_vertices)
        self.shape = ShapeRegressor(body, hidden, input_vertices)

    def forward(self, registration: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.pose(registration), self.shape(registration)


@dataclass
class SmoothBody:
    """Attributes:
    betas: (B, S) and pose: (B, J, 3) the regressed parameters.
    trans: (B, 3) the translation that lays the smooth body on the skin.
    vertices: (B, V, 3) the smooth body `M(β̂, θ̂, 0)` moved by `trans`.
    """

    betas: torch.Tensor
    pose: torch.Tensor
    trans: torch.Tensor
    vertices: torch.Tensor


def regressed_smooth_body(
    body: BodyModel,
    pose_regressor: nn.Module,
    shape_regressor: nn.Module,
    registration: torch.Tensor,
    skin: torch.Tensor,
) -> SmoothBody:
    """The smooth body the body ParserNet starts from (paper Sec. 4.3), for
    `registration` (B, V, 3): the regressors' β̂, θ̂ through `body`, moved
    by the mean offset of the visible `skin` vertices (B, V) bool (the
    regressors see centred coordinates, so they cannot say where the body
    is); no skin leaves it where the body model puts it. The regressors
    are a `PoseRegressor` and a `ShapeRegressor` (or modules like them)."""
    betas = shape_regressor(registration)
    pose = pose_regressor(registration)
    dtype = body.template.dtype
    vertices = body(betas.to(dtype), pose.to(dtype)).vertices.to(registration.dtype)
    if skin.shape != registration.shape[:2]:
        raise ValueError(f"skin: expected {tuple(registration.shape[:2])}, got {tuple(skin.shape)}")
    mask = skin.to(registration.dtype)[..., None]  # (B, V, 1)
    trans = ((registration - vertices) * mask).sum(dim=1) / mask.sum(dim=1).clamp_min(1.0)
    return SmoothBody(betas, pose, trans, vertices + trans[:, None])
