"""The paper's FC parsing baseline (Table 1): ParserNet's dense
architecture, but predicting the garment's displacement field `D^g` on
the template `T^g(β, θ, 0)` directly instead of the weights of a convex
combination of input vertices."""

from __future__ import annotations

import torch
from torch import nn

from sizer.body import BodyModel
from sizer.garments import GarmentTemplate, garment_frame
from sizer.geometry.differentiable import torch_vertex_normals
from sizer.models.features import zero_linear
from sizer.models.parser import ParserInput

__all__ = ["FCParser"]


class FCParser(nn.Module):
    """Registration (B, V, 3) and the body's β, θ -> garment (B, m, 3) =
    `G(β, θ, D^g)` with `D^g` from fully connected layers over the
    flattened input vertices and normals. Starts at `D^g = 0`, the
    body-fitted template.

    Args:
        body, template: the body model and the garment class's template.
        hidden: width of the two hidden layers.
    """

    def __init__(self, body: BodyModel, template: GarmentTemplate, hidden: int = 256) -> None:
        super().__init__()
        template.check_body(body)
        self._body = body
        self.template = template
        self.garment_class = template.name
        self.num_body_vertices = body.num_vertices
        self.register_buffer("faces", body.faces.detach().cpu().long())
        self.net = nn.Sequential(
            nn.Linear(6 * body.num_vertices, hidden),
            nn.ReLU(),
            nn.Linear(hidden, hidden),
            nn.ReLU(),
            zero_linear(hidden, 3 * template.num_vertices),
        )

    faces: torch.Tensor

    def forward(
        self,
        registration: torch.Tensor,
        betas: torch.Tensor,
        pose: torch.Tensor,
        trans: torch.Tensor | None = None,
    ) -> torch.Tensor:
        if registration.ndim != 3 or tuple(registration.shape[1:]) != (self.num_body_vertices, 3):
            raise ValueError(
                f"registration: expected (B, {self.num_body_vertices}, 3) for this body model, "
                f"got {tuple(registration.shape)}"
            )
        centre = registration.mean(dim=1, keepdim=True)
        normals = torch_vertex_normals(registration, self.faces)
        flat = torch.cat([registration - centre, normals], dim=-1).flatten(1)  # (B, 6V)
        offsets = self.net(flat).reshape(len(registration), -1, 3)  # (B, m, 3)
        frame = garment_frame(self._body, self.template, betas, pose, trans)
        return frame.pose(offsets).to(registration.dtype)

    def parse(self, inputs: ParserInput) -> torch.Tensor:
        """The garment layer (B, m, 3); needs the body's `betas` and `pose`."""
        if inputs.betas is None or inputs.pose is None:
            raise ValueError("the FC baseline needs the body's betas and pose")
        parsed: torch.Tensor = self(inputs.registration, inputs.betas, inputs.pose, inputs.trans)
        return parsed
