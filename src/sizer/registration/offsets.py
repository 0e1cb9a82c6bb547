"""SMPL+D: per-vertex offsets that carry the fitted body onto the scan
(the paper's eq. 2), regularised by a Laplacian against the smooth fit.

Each round takes every body vertex's closest scan point (dropped when
farther than `max_distance` or when the normals disagree, reweighted
robustly), and the other way, every scan sample's closest point on the
registration, its displacement from there shared among that face's
corners by their barycentric weights (the same distance and weights):
scan that no vertex's closest point reaches, a t-shirt hanging off a body
bent forward, still pulls the vertices under it. Then
it solves, per coordinate, the sparse system

    (W + k S + λ LᵀL + μ I) d = W (c - v) + k S (s - v)

by conjugate gradients, with `L` the mesh's uniform Laplacian, `v` the
smooth body, `c` the correspondences, `s` each vertex moved by the
weighted mean displacement of the samples it shares, `S` their weight (per vertex, in units of the
samples a vertex gets on average) and `k` `scan_weight`. λ falls from
round to round, so the offsets first follow the scan coarsely and then in
detail. Where the
scan has holes no vertex has a correspondence and the Laplacian fills the
offsets in from around the hole: the body's own shape shows through, and
no offset is stretched across it. Beyond `fill_rings` edges of the nearest
matched vertex the body is unseen (the far side of a one-sided cloud, a
big hole): the offsets there are pulled to zero with `mu_unseen`, so the
Laplacian does not drag the whole unseen side along with the seen edge of
it (the back of a body seen from the front collapsed onto its front).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

from sizer.geometry import MeshBVH, mesh_edges, vertex_normals
from sizer.registration.surface import ScanSurface

__all__ = ["BARE_OFFSETS", "OFFSETS", "OffsetSettings", "fit_offsets", "uniform_laplacian"]


@dataclass(frozen=True)
class OffsetSettings:
    """Attributes: Laplacian weights per round (falling); mu: the pull of
    every offset towards zero; mu_unseen: that pull on vertices more than
    fill_rings edges from any matched vertex; max_distance (m) and
    min_cosine reject correspondences; sigma (m): the robust reweighting
    scale; scan_weight: the scan samples' pull (k of the module docstring)
    beside the vertices' own matches."""

    laplacian: tuple[float, ...] = (20.0, 12.0, 8.0, 5.0, 4.0)
    mu: float = 0.01
    mu_unseen: float = 1.0
    fill_rings: int = 1
    max_distance: float = 0.05
    min_cosine: float = 0.6
    sigma: float = 0.015
    # A sewn tee and trousers bent forward: scan -> registration 3.3 mm,
    # p95 11.4, without the samples' pull; 1.0 and 2.9 with it (the true
    # correspondence 4.3 -> 4.1 mm). A-posed 1.6 / 6.0 -> 0.8 / 2.4; a
    # bare A-posed scan 0.55 -> 0.46 mm, correspondence 2.0 -> 1.9.
    scan_weight: float = 1.0
    iterations: int = 150


OFFSETS = OffsetSettings()
# Bare skin lies within a centimetre or two of a fitted body; matches
# farther away are other parts of the body. With 5 cm the vertices one
# camera does not see took offsets of 9.6 mm on average towards such
# points (a bent-forward cloud 11.5 mm from the true registration, 9.2 at
# 2 cm; upright 9.9 -> 7.9), and no bare capture explained its scan worse.
BARE_OFFSETS = OffsetSettings(max_distance=0.02, sigma=0.01)


def uniform_laplacian(faces: NDArray[np.integer], num_vertices: int) -> torch.Tensor:
    """(V, V) sparse COO `L = I - D⁻¹A` of the mesh graph (rows sum to zero)."""
    edges = mesh_edges(faces, num_vertices)
    rows = np.concatenate([edges[:, 0], edges[:, 1]])
    cols = np.concatenate([edges[:, 1], edges[:, 0]])
    degree = np.bincount(rows, minlength=num_vertices).astype(np.float64)
    degree[degree == 0] = 1.0
    values = -1.0 / degree[rows]
    diagonal = np.arange(num_vertices)
    indices = np.stack([np.concatenate([rows, diagonal]), np.concatenate([cols, diagonal])])
    data = np.concatenate([values, np.ones(num_vertices)])
    laplacian = torch.sparse_coo_tensor(
        torch.from_numpy(indices), torch.from_numpy(data), (num_vertices, num_vertices)
    )
    return laplacian.coalesce()


def _smoothness_matrix(laplacian: torch.Tensor) -> torch.Tensor:
    """`LᵀL` in CSR, the layout torch multiplies fastest (ten times COO
    here); torch warns that CSR is in beta, which is not the user's concern."""
    with warnings.catch_warnings():
        # Sparse products go through CSR inside torch, too.
        warnings.filterwarnings("ignore", "Sparse CSR tensor support is in beta", UserWarning)
        product = torch.sparse.mm(laplacian.t().coalesce(), laplacian).coalesce()
        csr: torch.Tensor = product.to_sparse_csr()
        return csr


def within_rings(
    edges: NDArray[np.integer], seeds: NDArray[np.bool_], rings: int
) -> NDArray[np.bool_]:
    """(V,) the vertices at most `rings` edges (E, 2) from a vertex of
    `seeds` (V,)."""
    reached = seeds.copy()
    for _ in range(rings):
        grown = reached.copy()
        grown[edges[reached[edges[:, 0]], 1]] = True
        grown[edges[reached[edges[:, 1]], 0]] = True
        reached = grown
    return reached


def _conjugate_gradient(
    apply: object, rhs: torch.Tensor, start: torch.Tensor, iterations: int
) -> torch.Tensor:
    """Solve `apply(x) = rhs` (symmetric positive definite, columns
    independent) from `start`."""
    assert callable(apply)
    x = start.clone()
    residual = rhs - apply(x)
    direction = residual.clone()
    norm = (residual * residual).sum(dim=0)
    for _ in range(iterations):
        product = apply(direction)
        alpha = norm / (direction * product).sum(dim=0).clamp_min(1e-30)
        x = x + alpha * direction
        residual = residual - alpha * product
        new_norm = (residual * residual).sum(dim=0)
        if float(new_norm.max()) < 1e-16:
            break
        direction = residual + (new_norm / norm.clamp_min(1e-30)) * direction
        norm = new_norm
    return x


def fit_offsets(
    body_vertices: NDArray[np.float32],
    faces: NDArray[np.integer],
    surface: ScanSurface,
    settings: OffsetSettings = OFFSETS,
) -> NDArray[np.float32]:
    """Offsets (V, 3) in the body's posed frame that move `body_vertices`
    onto the scan; `surface`'s normals must face out of the body
    (`ScanSurface.facing_out_of`)."""
    smooth = torch.from_numpy(body_vertices.astype(np.float64))
    smoothness_matrix = _smoothness_matrix(uniform_laplacian(faces, len(body_vertices)))
    edges = mesh_edges(faces, len(body_vertices))
    offsets = torch.zeros_like(smooth)
    for weight in settings.laplacian:
        current = (smooth + offsets).numpy().astype(np.float32)
        points, distances, scan_normals = surface.closest(current)
        normals = vertex_normals(current, faces)
        # Signed: the scan's normals face out of this body (`facing_out_of`).
        cosines = np.einsum("vc,vc->v", normals, scan_normals)
        valid = (distances < settings.max_distance) & (cosines > settings.min_cosine)
        robust = _robust(distances, settings)
        vertex_weights = np.where(valid, robust, 0.0)
        vertex_targets = points.astype(np.float64)
        if settings.scan_weight > 0:
            sample_weights, sample_targets = _samples_pull(current, faces, surface, settings)
            # One weighted target per vertex: its own match and the samples'.
            total = vertex_weights + settings.scan_weight * sample_weights
            vertex_targets = np.where(
                (total > 0)[:, None],
                (
                    vertex_weights[:, None] * vertex_targets
                    + settings.scan_weight * sample_weights[:, None] * sample_targets
                )
                / np.maximum(total, 1e-30)[:, None],
                vertex_targets,
            )
            valid |= sample_weights > 0
            vertex_weights = total
        weights = torch.from_numpy(vertex_weights)[:, None]
        seen = within_rings(edges, valid, settings.fill_rings)
        pull = torch.from_numpy(np.where(seen, settings.mu, settings.mu_unseen))[:, None]

        def apply(
            x: torch.Tensor,
            weights: torch.Tensor = weights,
            weight: float = weight,
            pull: torch.Tensor = pull,
        ) -> torch.Tensor:
            smoothness = smoothness_matrix @ x
            result: torch.Tensor = weights * x + weight * smoothness + pull * x
            return result

        target = torch.from_numpy(vertex_targets) - smooth
        offsets = _conjugate_gradient(apply, weights * target, offsets, settings.iterations)
    result: NDArray[np.float32] = offsets.numpy().astype(np.float32)
    return result


def _robust(distances: NDArray[np.floating], settings: OffsetSettings) -> NDArray[np.float64]:
    """Geman-McClure weights (P,) of matches `distances` (P,) apart."""
    squared = distances.astype(np.float64) ** 2
    weights: NDArray[np.float64] = settings.sigma**2 / (settings.sigma**2 + squared)
    return weights


def _samples_pull(
    current: NDArray[np.float32],
    faces: NDArray[np.integer],
    surface: ScanSurface,
    settings: OffsetSettings,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The scan samples' pull on the registration `current` (V, 3). Each
    sample's displacement from its closest point on the registration is
    shared among that face's corners by their barycentric weights (times
    its robust weight): per vertex, the summed weight (V,), in units of the
    samples a vertex gets on average, and the vertex moved by its weighted
    mean displacement (V, 3) (where it has none: the vertex itself). A
    sample on the registration moves nothing."""
    samples = surface.scan.samples.astype(np.float64)
    found = MeshBVH(current, faces).closest_points(surface.scan.samples)
    robust = np.where(
        found.distances < settings.max_distance, _robust(found.distances, settings), 0.0
    )
    displacements = samples - found.points.astype(np.float64)  # (S, 3)
    corners = np.asarray(faces)[found.face_ids]  # (S, 3)
    shares = robust[:, None] * found.barycentric.astype(np.float64)  # (S, 3)
    count = len(current)
    weights = np.bincount(corners.ravel(), weights=shares.ravel(), minlength=count)
    moved = np.stack(
        [
            np.bincount(
                corners.ravel(),
                weights=(shares * displacements[:, axis : axis + 1]).ravel(),
                minlength=count,
            )
            for axis in range(3)
        ],
        axis=1,
    )
    mean_displacement = moved / np.maximum(weights, 1e-30)[:, None]
    targets: NDArray[np.float64] = current.astype(np.float64) + np.where(
        (weights > 0)[:, None], mean_displacement, 0.0
    )
    return weights * count / len(samples), targets
