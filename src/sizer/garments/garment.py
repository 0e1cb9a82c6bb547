"""The garment function `G(β, θ, D^g)` (paper eq. 3): a template deformed
with the body's shape and pose, plus per-vertex offsets, skinned with the
body's joint transforms."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from sizer.body import BodyModel, lbs
from sizer.garments.template import GarmentTemplate
from sizer.geometry import torch_gather_sum

__all__ = ["garment_offsets", "garment_vertices"]


@dataclass(frozen=True)
class _Frame:
    rest: torch.Tensor  # (B, m, 3) T^g before offsets
    blended: torch.Tensor  # (B, m, 4, 4) per-vertex skinning transforms
    trans: torch.Tensor  # (B, 3)


def _frame(
    body: BodyModel,
    template: GarmentTemplate,
    betas: torch.Tensor | None,
    pose: torch.Tensor | None,
    trans: torch.Tensor | None,
    garment: torch.Tensor | None,
    garment_name: str,
) -> _Frame:
    if template.num_body_vertices != body.num_vertices:
        raise ValueError(
            f"template {template.name!r} was cut from a body with {template.num_body_vertices} "
            f"vertices; this body has {body.num_vertices}"
        )
    batch = body._batch_size(betas, pose, trans, garment)
    dtype, device = body.template.dtype, body.template.device
    if betas is None:
        betas = torch.zeros(batch, body.num_betas, dtype=dtype, device=device)
    if pose is None:
        pose = torch.zeros(batch, body.num_joints, 3, dtype=dtype, device=device)
    if trans is None:
        trans = torch.zeros(batch, 3, dtype=dtype, device=device)
    body._check(betas, "betas", (batch, body.num_betas))
    if pose.dim() == 2:
        body._check(pose, "pose", (batch, 3 * body.num_joints))
        pose = pose.reshape(batch, body.num_joints, 3)
    body._check(pose, "pose", (batch, body.num_joints, 3))
    body._check(trans, "trans", (batch, 3))
    if garment is not None:
        body._check(garment, garment_name, (batch, template.num_vertices, 3))
    skinned = lbs.skin_body(
        body.template,
        body.shapedirs,
        body.posedirs,
        body.joint_regressor,
        body.weights,
        body.parents,
        betas.to(dtype=dtype, device=device),
        pose.to(dtype=dtype, device=device),
        trans.to(dtype=dtype, device=device),
    )
    weights = torch.tensor(template.body_barycentric, dtype=dtype, device=device)
    indices = torch.tensor(template.body_indices, device=device)
    rest = torch_gather_sum(
        weights.expand(batch, -1, -1).contiguous(), indices, skinned.rest_vertices
    )
    rest = rest + torch.tensor(template.rest_offsets, dtype=dtype, device=device)
    skinning = torch.tensor(template.skinning_weights, dtype=dtype, device=device)
    blended = torch.einsum("mj,bjrc->bmrc", skinning, skinned.transforms)  # (B, m, 4, 4)
    return _Frame(rest, blended, trans.to(dtype=dtype, device=device))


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
    frame = _frame(body, template, betas, pose, trans, garment_offsets, "garment_offsets")
    rest = frame.rest
    if garment_offsets is not None:
        rest = rest + garment_offsets.to(rest)
    posed = torch.einsum("bmrc,bmc->bmr", frame.blended[..., :3, :3], rest)
    return posed + frame.blended[..., :3, 3] + frame.trans.unsqueeze(1)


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
    frame = _frame(body, template, betas, pose, trans, garment, "garment")
    local = garment.to(frame.rest) - frame.trans.unsqueeze(1) - frame.blended[..., :3, 3]
    unposed: torch.Tensor = torch.linalg.solve(
        frame.blended[..., :3, :3], local.unsqueeze(-1)
    ).squeeze(-1)
    return unposed - frame.rest
