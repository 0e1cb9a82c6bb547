"""The garment function `G(β, θ, D^g)` (paper eq. 3): a template deformed
with the body's shape and pose, plus per-vertex offsets, skinned with the
body's joint transforms."""

from __future__ import annotations

import torch

from sizer.body import BodyModel, lbs
from sizer.garments.template import GarmentTemplate
from sizer.geometry import torch_gather_sum

__all__ = ["garment_vertices"]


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
    if template.num_body_vertices != body.num_vertices:
        raise ValueError(
            f"template {template.name!r} was cut from a body with {template.num_body_vertices} "
            f"vertices; this body has {body.num_vertices}"
        )
    batch = body._batch_size(betas, pose, trans, garment_offsets)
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
    if garment_offsets is not None:
        body._check(garment_offsets, "garment_offsets", (batch, template.num_vertices, 3))
        rest = rest + garment_offsets.to(dtype=dtype, device=device)
    skinning = torch.tensor(template.skinning_weights, dtype=dtype, device=device)
    posed = lbs.linear_blend_skinning(rest, skinning, skinned.transforms)
    return posed + trans.to(dtype=dtype, device=device).unsqueeze(1)
