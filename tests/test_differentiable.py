"""The torch mesh ops against the Rust kernels of the same quantities and
against finite differences."""

from __future__ import annotations

import numpy as np
import torch

from sizer.geometry import (
    face_normals,
    laplacian_coordinates,
    mesh_edges,
    torch_face_normals,
    torch_vertex_normals,
    uv_sphere,
    vertex_normals,
)


def _mesh() -> tuple[np.ndarray, np.ndarray]:
    vertices, faces = uv_sphere(12, 16)
    rng = np.random.default_rng(0)
    return (vertices * rng.uniform(0.8, 1.2, (len(vertices), 1))).astype(np.float64), faces


def test_normals_match_the_kernels() -> None:
    vertices, faces = _mesh()
    batch = torch.from_numpy(np.stack([vertices, 2 * vertices]))
    ids = torch.from_numpy(faces.astype(np.int64))
    for index in range(2):
        np.testing.assert_allclose(
            torch_face_normals(batch, ids)[index].numpy(),
            face_normals(batch[index].numpy(), faces),
            atol=1e-6,
        )
        np.testing.assert_allclose(
            torch_vertex_normals(batch, ids)[index].numpy(),
            vertex_normals(batch[index].numpy(), faces),
            atol=1e-6,
        )


def test_laplacian_is_each_vertex_minus_its_neighbours_mean() -> None:
    vertices, faces = _mesh()
    edges = mesh_edges(faces)
    neighbours: list[set[int]] = [set() for _ in vertices]
    for a, b in edges:
        neighbours[a].add(int(b))
        neighbours[b].add(int(a))
    expected = np.array(
        [v - vertices[sorted(n)].mean(0) for v, n in zip(vertices, neighbours, strict=True)]
    )
    found = laplacian_coordinates(
        torch.from_numpy(vertices)[None], torch.from_numpy(edges.astype(np.int64))
    )[0]
    np.testing.assert_allclose(found.numpy(), expected, atol=1e-12)


def test_gradients_match_finite_differences() -> None:
    vertices, faces = _mesh()
    ids = torch.from_numpy(faces.astype(np.int64))
    edges = torch.from_numpy(mesh_edges(faces).astype(np.int64))
    start = torch.from_numpy(vertices)[None].requires_grad_(True)
    weights = torch.randn(3, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    for op in (
        lambda v: torch_face_normals(v, ids),
        lambda v: torch_vertex_normals(v, ids),
        lambda v: laplacian_coordinates(v, edges),
    ):
        assert torch.autograd.gradcheck(lambda v, op=op: (op(v) @ weights).sum(), (start,))
