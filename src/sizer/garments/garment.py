"""The garment function `G(β, θ, D^g)` (paper eq. 3): a template deformed
with the body's shape and pose, plus per-vertex offsets, skinned with the
body's joint transforms."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from sizer.body import BodyModel
from sizer.body.lbs import SkinnedBody
from sizer.garments.template import GarmentTemplate
from sizer.geometry import torch_gather_sum

__all__ = [
    "GarmentFrame",
    "frame_of_skinned",
    "garment_frame",
    "garment_offsets",
    "garment_vertices",
]


@dataclass(frozen=True)
class GarmentFrame:
    """A template on one batch of bodies (shape, pose, translation): where
    each garment vertex rests and how it is skinned. `pose` and `unpose`
    map offsets `D^g` to garment vertices and back, so code doing both
    skins the body once.

    Attributes:
        rest: (B, m, 3) `T^g` before offsets (`body_weights · T(β, θ, 0)`
            plus the template's rest offsets).
        blended: (B, m, 4, 4) each vertex's blended skinning transform.
        trans: (B, 3).
    """

    rest: torch.Tensor
    blended: torch.Tensor
    trans: torch.Tensor

    def pose(self, offsets: torch.Tensor | None = None) -> torch.Tensor:
        """`G(β, θ, D^g)` (B, m, 3) for offsets (B, m, 3) (None: zero)."""
        rest = self.rest if offsets is None else self.rest + offsets.to(self.rest)
        posed = torch.einsum("bmrc,bmc->bmr", self.blended[..., :3, :3], rest)
        return posed + self.blended[..., :3, 3] + self.trans.unsqueeze(1)

    def unpose(self, garment: torch.Tensor) -> torch.Tensor:
        """The offsets `D^g` (B, m, 3) with `pose(D^g) == garment`."""
        local = garment.to(self.rest) - self.trans.unsqueeze(1) - self.blended[..., :3, 3]
        unposed: torch.Tensor = torch.linalg.solve(
            self.blended[..., :3, :3], local.unsqueeze(-1)
        ).squeeze(-1)
        return unposed - self.rest

    def expand(self, batch: int) -> GarmentFrame:
        """This frame of one body (batch 1) repeated `batch` times, without
        copying: one body wearing `batch` garments (e.g. every size)."""
        if self.rest.shape[0] == batch:
            return self
        if self.rest.shape[0] != 1:
            raise ValueError(f"a frame of {self.rest.shape[0]} bodies cannot serve {batch}")
        return GarmentFrame(
            self.rest.expand(batch, -1, -1),
            self.blended.expand(batch, -1, -1, -1),
            self.trans.expand(batch, -1),
        )


def garment_frame(
    body: BodyModel,
    template: GarmentTemplate,
    betas: torch.Tensor | None = None,
    pose: torch.Tensor | None = None,
    trans: torch.Tensor | None = None,
    garment: torch.Tensor | None = None,
    garment_name: str = "garment",
) -> GarmentFrame:
    """The template's `GarmentFrame` on the bodies `betas`, `pose`, `trans`
    (as for `BodyModel`; left out: zero). `garment`, when given, is only
    checked against the batch and the template (named `garment_name`)."""
    template.check_body(body)
    skinned = body.skin(betas, pose, trans, batch_of=(garment,))
    if garment is not None:
        batch = skinned.vertices.shape[0]
        body._check(garment, garment_name, (batch, template.num_vertices, 3))
    return frame_of_skinned(body, template, skinned, trans)


def frame_of_skinned(
    body: BodyModel,
    template: GarmentTemplate,
    skinned: SkinnedBody,
    trans: torch.Tensor | None = None,
) -> GarmentFrame:
    """The template's `GarmentFrame` on bodies already skinned (`body.skin`
    with the same `trans`), so that a body skinned once serves every
    garment class and size worn on it."""
    batch = skinned.vertices.shape[0]
    dtype, device = body.template.dtype, body.template.device
    weights = torch.tensor(template.body_barycentric, dtype=dtype, device=device)
    indices = torch.tensor(template.body_indices, device=device)
    rest = torch_gather_sum(
        weights.expand(batch, -1, -1).contiguous(), indices, skinned.rest_vertices
    )
    rest = rest + torch.tensor(template.rest_offsets, dtype=dtype, device=device)
    skinning = torch.tensor(template.skinning_weights, dtype=dtype, device=device)
    blended = torch.einsum("mj,bjrc->bmrc", skinning, skinned.transforms)  # (B, m, 4, 4)
    if trans is None:
        trans = torch.zeros(batch, 3, dtype=dtype, device=device)
    return GarmentFrame(rest, blended, trans.to(dtype=dtype, device=device))


def garment_vertices(
    body: BodyModel,
    template: GarmentTemplate,
    betas: torch.Tensor | None = None,
    pose: torch.Tensor | None = None,
    trans: torch.Tensor | None = None,
    garment_offsets: torch.Tensor | None = None,
) -> torch.Tensor:
    """`G(β, θ, D^g)`: (B, m_g, 3).

    `T^g = body_weights · T(β, θ, 0) + rest_offsets + D^g`, skinned with the
    template's skinning weights and the body's transforms, then translated.
    Inputs as for `BodyModel` (left out: zero); `garment_offsets` is
    (B, m_g, 3). At zero offsets this is `body_weights` applied to the
    posed body (exactly for garments that are body subsets).
    """
    frame = garment_frame(body, template, betas, pose, trans, garment_offsets, "garment_offsets")
    return frame.pose(garment_offsets)


def garment_offsets(
    body: BodyModel,
    template: GarmentTemplate,
    garment: torch.Tensor,
    betas: torch.Tensor | None = None,
    pose: torch.Tensor | None = None,
    trans: torch.Tensor | None = None,
) -> torch.Tensor:
    """The inverse of `garment_vertices`: the offsets `D^g` (B, m_g, 3) for
    which `G(β, θ, D^g)` is `garment` (B, m_g, 3), by undoing each vertex's
    blended skinning transform. Differentiable."""
    return garment_frame(body, template, betas, pose, trans, garment).unpose(garment)
