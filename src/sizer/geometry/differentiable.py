"""Differentiable mesh operations in torch (any device, batched): the
normals and the graph Laplacian that the losses and the networks' input
features are written with. The numpy/Rust kernels of the same quantities
(`sizer.geometry.measures`) are for evaluation; these carry gradients."""

from __future__ import annotations

import torch

__all__ = ["laplacian_coordinates", "torch_face_normals", "torch_vertex_normals"]


def _face_cross(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """(B, F, 3) cross products of each face's edges: the normal by the
    right-hand rule, of length twice the face's area."""
    corners = vertices[:, faces]  # (B, F, 3, 3)
    cross: torch.Tensor = torch.linalg.cross(
        corners[:, :, 1] - corners[:, :, 0], corners[:, :, 2] - corners[:, :, 0], dim=-1
    )
    return cross


def _unit(vectors: torch.Tensor) -> torch.Tensor:
    unit: torch.Tensor = vectors / vectors.norm(dim=-1, keepdim=True).clamp_min(1e-20)
    return unit


def torch_face_normals(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """(B, F, 3) unit face normals of `vertices` (B, V, 3) over `faces`
    (F, 3) by the right-hand rule; zero-area faces give a zero vector."""
    return _unit(_face_cross(vertices, faces))


def torch_vertex_normals(vertices: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    """(B, V, 3) area-weighted unit vertex normals of `vertices` (B, V, 3)
    over `faces` (F, 3); zero for vertices no face uses."""
    face_normals = _face_cross(vertices, faces)  # (B, F, 3), length twice the area
    sums = torch.zeros_like(vertices)
    for corner in range(3):
        sums = sums.index_add(1, faces[:, corner], face_normals)
    return _unit(sums)


def laplacian_coordinates(vertices: torch.Tensor, edges: torch.Tensor) -> torch.Tensor:
    """Uniform graph Laplacian `L G`: each vertex minus the mean of its
    edge neighbours, (B, m, 3); isolated vertices give zero.

    Args:
        vertices: (B, m, 3).
        edges: (E, 2) unique undirected edges.
    """
    count = vertices.shape[1]
    source = torch.cat([edges[:, 0], edges[:, 1]])
    target = torch.cat([edges[:, 1], edges[:, 0]])
    sums = torch.zeros_like(vertices).index_add_(1, source, vertices[:, target])
    degree = torch.zeros(count, dtype=vertices.dtype, device=vertices.device)
    degree.index_add_(0, source, torch.ones_like(source, dtype=vertices.dtype))
    means = sums / degree.clamp_min(1.0)[None, :, None]
    return torch.where(degree[None, :, None] > 0, vertices - means, torch.zeros_like(vertices))
