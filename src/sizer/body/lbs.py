"""Body-model math as small pure functions (paper eqs. 1-2).

`M(β, θ, D) = W(T(β, θ, D), J(β), θ, 𝒲)` with `T = T̄ + B_s(β) + B_p(θ) + D`.
Every function is differentiable in its tensor inputs and works for float32
and float64 on any device. Shapes: B batch, V vertices, J joints, S shape
components, P = 9 (J - 1) pose-corrective features.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

__all__ = [
    "SkinnedBody",
    "batch_rodrigues",
    "linear_blend_skinning",
    "pose_blend_shapes",
    "pose_features",
    "regress_joints",
    "rigid_transforms",
    "shape_blend_shapes",
    "skin_body",
    "unpose_offsets",
]


def shape_blend_shapes(betas: torch.Tensor, shapedirs: torch.Tensor) -> torch.Tensor:
    """`B_s(β)`: per-vertex displacements from shape coefficients.

    Args:
        betas: (B, S).
        shapedirs: (V, 3, S).

    Returns:
        (B, V, 3).
    """
    return torch.einsum("bs,vcs->bvc", betas, shapedirs)


def batch_rodrigues(rotvecs: torch.Tensor) -> torch.Tensor:
    """Rotation matrices from axis-angle vectors (Rodrigues' formula).

    Args:
        rotvecs: (N, 3), angle = norm, axis = direction.

    Returns:
        (N, 3, 3). Exact at zero (identity) with finite gradients there: the
        sin(θ)/θ and (1 - cos θ)/θ² factors switch to their Taylor series for
        small angles.
    """
    angle_squared = (rotvecs * rotvecs).sum(-1, keepdim=True)  # (N, 1)
    small = angle_squared < 1e-8
    safe_squared = torch.where(small, torch.ones_like(angle_squared), angle_squared)
    angle = safe_squared.sqrt()
    sin_over = torch.where(small, 1 - angle_squared / 6, torch.sin(angle) / angle)
    cos_over = torch.where(small, 0.5 - angle_squared / 24, (1 - torch.cos(angle)) / safe_squared)
    x, y, z = rotvecs.unbind(-1)
    zeros = torch.zeros_like(x)
    skew = torch.stack([zeros, -z, y, z, zeros, -x, -y, x, zeros], -1).reshape(-1, 3, 3)
    identity = torch.eye(3, dtype=rotvecs.dtype, device=rotvecs.device).expand_as(skew)
    return identity + sin_over[..., None] * skew + cos_over[..., None] * (skew @ skew)


def pose_features(rotations: torch.Tensor) -> torch.Tensor:
    """The pose-corrective input: `R_j - I` of every joint but the root.

    Args:
        rotations: (B, J, 3, 3).

    Returns:
        (B, 9 (J - 1)).
    """
    identity = torch.eye(3, dtype=rotations.dtype, device=rotations.device)
    return (rotations[:, 1:] - identity).flatten(1)


def pose_blend_shapes(features: torch.Tensor, posedirs: torch.Tensor) -> torch.Tensor:
    """`B_p(θ)`: pose-corrective displacements.

    Args:
        features: (B, P) from `pose_features`.
        posedirs: (P, V * 3).

    Returns:
        (B, V, 3).
    """
    return (features @ posedirs).reshape(features.shape[0], -1, 3)


def regress_joints(regressor: torch.Tensor, vertices: torch.Tensor) -> torch.Tensor:
    """`J(β)`: joint locations as fixed linear combinations of vertices.

    Args:
        regressor: (J, V).
        vertices: (B, V, 3).

    Returns:
        (B, J, 3).
    """
    return torch.einsum("jv,bvc->bjc", regressor, vertices)


def rigid_transforms(
    rotations: torch.Tensor, joints: torch.Tensor, parents: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Compose joint rotations along the kinematic tree.

    Args:
        rotations: (B, J, 3, 3) local rotations.
        joints: (B, J, 3) rest-pose joint locations.
        parents: (J,) parent index of each joint, -1 for the root; every
            parent comes before its children.

    Returns:
        `(posed_joints (B, J, 3), transforms (B, J, 4, 4))`: the world
        position of each joint, and the transform that takes a rest-pose
        point skinned to that joint to its posed position.
    """
    batch, count = joints.shape[:2]
    relative = joints.clone()
    relative[:, 1:] = joints[:, 1:] - joints[:, parents[1:]]
    local = torch.cat([rotations, relative.unsqueeze(-1)], dim=-1)  # (B, J, 3, 4)
    bottom = torch.zeros(batch, count, 1, 4, dtype=joints.dtype, device=joints.device)
    bottom[..., 3] = 1
    local = torch.cat([local, bottom], dim=-2)  # (B, J, 4, 4)
    chain = [local[:, 0]]
    for joint in range(1, count):
        chain.append(chain[int(parents[joint])] @ local[:, joint])
    world = torch.stack(chain, dim=1)  # (B, J, 4, 4)
    posed_joints = world[:, :, :3, 3]
    # Subtract the rest position so the transform acts on rest-pose points.
    rest = torch.einsum("bjrc,bjc->bjr", world[:, :, :3, :3], joints)
    transforms = world.clone()
    transforms[:, :, :3, 3] = world[:, :, :3, 3] - rest
    return posed_joints, transforms


def linear_blend_skinning(
    vertices: torch.Tensor, weights: torch.Tensor, transforms: torch.Tensor
) -> torch.Tensor:
    """`W(·)`: move each vertex by the weight-blended joint transforms.

    Args:
        vertices: (B, V, 3) rest-pose vertices.
        weights: (V, J) skinning weights, rows summing to one.
        transforms: (B, J, 4, 4) from `rigid_transforms`.

    Returns:
        (B, V, 3).
    """
    blended = torch.einsum("vj,bjrc->bvrc", weights, transforms)  # (B, V, 4, 4)
    return torch.einsum("bvrc,bvc->bvr", blended[..., :3, :3], vertices) + blended[..., :3, 3]


@dataclass(frozen=True)
class SkinnedBody:
    """Attributes:
    vertices: (B, V, 3) posed vertices, translation applied.
    joints: (B, J, 3) posed joints, translation applied.
    rest_vertices: (B, V, 3) `T(β, θ, D)` before skinning.
    transforms: (B, J, 4, 4) skinning transforms (without translation).
    """

    vertices: torch.Tensor
    joints: torch.Tensor
    rest_vertices: torch.Tensor
    transforms: torch.Tensor


def skin_body(
    template: torch.Tensor,
    shapedirs: torch.Tensor,
    posedirs: torch.Tensor | None,
    regressor: torch.Tensor,
    weights: torch.Tensor,
    parents: torch.Tensor,
    betas: torch.Tensor,
    pose: torch.Tensor,
    trans: torch.Tensor,
    offsets: torch.Tensor | None = None,
) -> SkinnedBody:
    """The whole body model, eqs. 1-2.

    Args:
        template: (V, 3) `T̄`.
        shapedirs: (V, 3, S).
        posedirs: (P, V * 3) or None (no pose correctives).
        regressor: (J, V).
        weights: (V, J).
        parents: (J,).
        betas: (B, S).
        pose: (B, J, 3) axis-angle per joint, root first.
        trans: (B, 3).
        offsets: (B, V, 3) `D`, or None.

    Joints are regressed from the shaped template (`T̄ + B_s(β)`), as in SMPL;
    offsets and pose correctives move vertices but not joints.
    """
    batch, count = pose.shape[:2]
    shaped = template + shape_blend_shapes(betas, shapedirs)  # (B, V, 3)
    joints = regress_joints(regressor, shaped)  # (B, J, 3)
    rotations = batch_rodrigues(pose.reshape(-1, 3)).reshape(batch, count, 3, 3)
    rest = shaped
    if posedirs is not None:
        rest = rest + pose_blend_shapes(pose_features(rotations), posedirs)
    if offsets is not None:
        rest = rest + offsets
    posed_joints, transforms = rigid_transforms(rotations, joints, parents)
    vertices = linear_blend_skinning(rest, weights, transforms)
    shift = trans.unsqueeze(1)
    return SkinnedBody(vertices + shift, posed_joints + shift, rest, transforms)


def unpose_offsets(
    weights: torch.Tensor, transforms: torch.Tensor, posed_offsets: torch.Tensor
) -> torch.Tensor:
    """`D` in the rest frame from offsets measured on the posed body: each
    vertex's blended skinning rotation undone (skinning is linear in the
    rest vertex, so `W(T + D) - W(T)` is that rotation times `D`).

    Args:
        weights: (V, J) skinning weights.
        transforms: (B, J, 4, 4) from `rigid_transforms` (`SkinnedBody.transforms`).
        posed_offsets: (B, V, 3) posed vertices minus the posed body's.

    Returns:
        (B, V, 3).
    """
    blended = torch.einsum("vj,bjrc->bvrc", weights, transforms[..., :3, :3])  # (B, V, 3, 3)
    rest: torch.Tensor = torch.linalg.solve(blended, posed_offsets[..., None])[..., 0]
    return rest
