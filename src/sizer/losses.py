"""The training losses of ParserNet and SizerNet (paper eqs. 9-14) as pure
torch functions.

Batched tensors are `(B, m, 3)` float vertices; faces and neighbourhoods
are shared by the batch. Every loss returns a scalar averaged over the
batch, in metres where it has a unit, and is differentiable in its
predicted arguments. Choices the paper leaves open are stated where they
are made: the normalisation of each sum, the Laplacian norm, the geodesic
sigmoid scale and `d_tol`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer.body import BodyModel
from sizer.geometry import closest_points, geodesic_distances, mesh_edges
from sizer.geometry.differentiable import laplacian_coordinates, torch_face_normals

__all__ = [
    "D_TOL",
    "GEODESIC_SCALE",
    "body_geodesic_l1",
    "interpenetration_loss",
    "laplacian_loss",
    "normal_loss",
    "pose_loss",
    "shape_loss",
    "skin_weights",
    "under_cloth_l1",
    "vertex_l1",
    "weight_regularizer",
]

GEODESIC_SCALE = 0.02  # m: the sigmoid of eq. 10 goes from 0.27 to 0.73 over ±2 cm
D_TOL = 0.01  # m: eq. 13 acts on vertices within 1 cm of their target


def _check_pair(predicted: torch.Tensor, target: torch.Tensor) -> None:
    if predicted.ndim != 3 or predicted.shape[-1] != 3:
        raise ValueError(f"predicted: expected (B, m, 3), got {tuple(predicted.shape)}")
    if predicted.shape != target.shape:
        raise ValueError(
            f"predicted {tuple(predicted.shape)} and target {tuple(target.shape)} differ in shape"
        )


def _faces(faces: Any, device: torch.device) -> torch.Tensor:
    tensor = torch.as_tensor(np.asarray(faces) if not torch.is_tensor(faces) else faces)
    if tensor.ndim != 2 or tensor.shape[1] != 3:
        raise ValueError(f"faces: expected (F, 3), got {tuple(tensor.shape)}")
    return tensor.to(device=device, dtype=torch.long)


def vertex_l1(predicted: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Eq. 9: `||G_P - G_GT||_1`, as the mean over batch and vertices of each
    vertex's L1 norm (summed over x, y, z), so it does not grow with `m`.

    Args:
        predicted, target: (B, m, 3).
    """
    _check_pair(predicted, target)
    return (predicted - target).abs().sum(dim=-1).mean()


def skin_weights(
    vertices: Any,
    faces: Any,
    covered: Any,
    scale: float = GEODESIC_SCALE,
) -> NDArray[np.float64]:
    """Eq. 10's `w_geo`: per body vertex, the sigmoid of its geodesic
    distance to the boundary between skin and cloth, positive on the skin
    and negative under the cloth: `sigmoid(±d / scale)`.

    With the default scale of 2 cm a vertex on the boundary weighs 0.5, one
    5 cm into the skin 0.92 and one 5 cm under the cloth 0.08. A body with
    no cloth weighs 1 everywhere, one with no skin 0.

    Args:
        vertices: (V, 3) a body (the distances are taken along its edges).
        faces: (F, 3).
        covered: (V,) bool, the vertices under some garment.
        scale: metres.
    """
    mask = np.asarray(covered, dtype=bool)
    points = np.asarray(vertices)
    if mask.shape != (len(points),):
        raise ValueError(f"covered: expected ({len(points)},) bool, got {mask.shape}")
    if scale <= 0:
        raise ValueError(f"scale: expected a positive length, got {scale}")
    if mask.all() or not mask.any():
        return np.full(len(points), 0.0 if mask.all() else 1.0)
    edges = mesh_edges(faces, len(points))
    crossing = edges[mask[edges[:, 0]] != mask[edges[:, 1]]]
    # The boundary is where an edge crosses from skin to cloth: both ends
    # are sources, so distances on either side start from zero at it.
    distances = geodesic_distances(points, faces, np.unique(crossing))
    distances = np.where(np.isfinite(distances), distances, 1e3 * scale)
    signed = np.where(mask, -distances, distances)
    weights: NDArray[np.float64] = 1.0 / (1.0 + np.exp(-signed / scale))
    return weights


def body_geodesic_l1(
    predicted: torch.Tensor, registration: torch.Tensor, weights: torch.Tensor
) -> torch.Tensor:
    """Eq. 10: `||w_geo^T abs(G^s_P - I^s M)||_1`, the body's per-vertex L1
    distance to the clothed input weighted by `skin_weights`, normalised by
    the total weight (a weighted mean per body) and averaged over the batch.

    Args:
        predicted: (B, V, 3) the body ParserNet predicts.
        registration: (B, V, 3) the clothed input `M`.
        weights: (V,) or (B, V) from `skin_weights` (per outfit).
    """
    _check_pair(predicted, registration)
    w = weights.to(predicted)
    if w.ndim == 1:
        w = w.expand(predicted.shape[0], -1)
    if w.shape != predicted.shape[:2]:
        raise ValueError(
            f"weights: expected ({predicted.shape[1]},) or {tuple(predicted.shape[:2])}, "
            f"got {tuple(weights.shape)}"
        )
    per_vertex = (predicted - registration).abs().sum(dim=-1)  # (B, V)
    return ((w * per_vertex).sum(dim=1) / w.sum(dim=1).clamp_min(1e-12)).mean()


def under_cloth_l1(
    predicted: torch.Tensor, smooth_body: torch.Tensor, weights: torch.Tensor
) -> torch.Tensor:
    """Eq. 10's complement (ours): the body's per-vertex L1 distance to the
    smooth body `M(β̂, θ̂, 0)` weighted by `1 - w_geo`, normalised like
    `body_geodesic_l1`. Eq. 10 alone still ties the body under the cloth to
    the cloth, if weakly, and Adam's per-parameter step sizes make a weak
    tie as strong as any: trained on it alone, the body network put the
    cloth surface in place of the body everywhere (8.4 mm from the body
    under a hoodie, where the smooth body was 0.1 mm off).

    Args:
        predicted: (B, V, 3) the body ParserNet predicts.
        smooth_body: (B, V, 3) the smooth body it falls back to.
        weights: (V,) or (B, V) from `skin_weights` (a body with nothing
            covered adds 0).
    """
    return body_geodesic_l1(predicted, smooth_body, 1.0 - weights)


def normal_loss(predicted: torch.Tensor, target: torch.Tensor, faces: Any) -> torch.Tensor:
    """Eq. 11: mean over faces (and the batch) of `1 - N_GT . N_P`, from 0
    (same orientation) to 2 (flipped).

    Args:
        predicted, target: (B, m, 3).
        faces: (F, 3) the garment's triangles.
    """
    _check_pair(predicted, target)
    face_ids = _faces(faces, predicted.device)
    cosine = (torch_face_normals(predicted, face_ids) * torch_face_normals(target, face_ids)).sum(
        dim=-1
    )
    return (1.0 - cosine).mean()


def laplacian_loss(predicted: torch.Tensor, target: torch.Tensor, faces: Any) -> torch.Tensor:
    """Eq. 12: `||Δ_GT - L G_P||_2` with `L` the uniform graph Laplacian of
    the garment, as the mean over vertices (and the batch) of the Euclidean
    norm of each vertex's difference of differential coordinates.

    The norm: per vertex L2 (not squared) then a mean, so the term is in
    metres like eqs. 9-10 and keeps its gradient where the differences are
    small (a squared norm of millimetre-sized coordinates would vanish
    next to them); the mean keeps it independent of the vertex count.

    Args:
        predicted, target: (B, m, 3).
        faces: (F, 3) the garment's triangles.
    """
    _check_pair(predicted, target)
    face_ids = _faces(faces, predicted.device)
    edges = torch.from_numpy(mesh_edges(face_ids.cpu().numpy(), predicted.shape[1])).to(
        predicted.device
    )
    difference = laplacian_coordinates(target, edges) - laplacian_coordinates(predicted, edges)
    # Per-vertex norms with a tiny floor: the norm's gradient is undefined at 0.
    return (difference.square().sum(dim=-1) + 1e-24).sqrt().mean()


def interpenetration_loss(
    predicted: torch.Tensor,
    target: torch.Tensor,
    body: torch.Tensor,
    body_faces: Any,
    d_tol: float = D_TOL,
) -> torch.Tensor:
    """Eq. 13 (after GarNet): for each predicted garment vertex `G_P,j`, the
    closest point `B_j` on the body *surface* (any point of any triangle,
    found with the BVH kernel) and that triangle's outward normal `N_j`;
    penalty `ReLU(-N_j . (G_P,j - B_j))`, only where `|G_P,j - G_GT,j| <
    d_tol`; summed over vertices, divided by `m`, averaged over the batch.

    The correspondences are found without gradient; the penalty is then
    computed in torch from the tensors, so it is differentiable in
    `predicted` and in `body`.

    Args:
        predicted, target: (B, m, 3) garment.
        body: (B, V, 3) the body under the garment (outward-oriented faces).
        body_faces: (F, 3).
        d_tol: metres; default 1 cm (see `D_TOL`): our draped garments sit
            3-9 mm from the skin, so a vertex within a centimetre of its
            target is where penetration can happen; farther away the vertex
            loss is the one to move it.
    """
    _check_pair(predicted, target)
    if body.ndim != 3 or body.shape[0] != predicted.shape[0] or body.shape[-1] != 3:
        raise ValueError(f"body: expected ({predicted.shape[0]}, V, 3), got {tuple(body.shape)}")
    if d_tol <= 0:
        raise ValueError(f"d_tol: expected a positive length, got {d_tol}")
    face_ids = _faces(body_faces, predicted.device)
    hits = closest_points(
        body.detach().cpu().float().numpy(),
        face_ids.cpu().numpy(),
        predicted.detach().cpu().float().numpy(),
    )
    hit_faces = torch.from_numpy(hits.face_ids).to(predicted.device)  # (B, m)
    batch = torch.arange(body.shape[0], device=body.device)[:, None]
    # B_j lies in the plane of its triangle, so N . (G - B_j) equals
    # N . (G - any corner): exact, and free of the float32 barycentric
    # coordinates the kernel returns.
    corner = body[batch, face_ids[hit_faces, 0]]  # (B, m, 3)
    hit_normals = torch_face_normals(body, face_ids)[batch, hit_faces]  # (B, m, 3)
    depth = torch.relu(-(hit_normals * (predicted - corner)).sum(dim=-1))  # (B, m)
    active = (predicted - target).norm(dim=-1) < d_tol
    loss: torch.Tensor = (depth * active).sum(dim=1).mean() / predicted.shape[1]
    return loss


def weight_regularizer(
    weights: torch.Tensor, neighbours: torch.Tensor, mesh: torch.Tensor
) -> torch.Tensor:
    """Eq. 14: `sum_i sum_{j in N_i} W_ij d(M_k, M_j)` with `k` the
    neighbour of largest weight in row i and `d` Euclidean (the authors'
    answer in the paper's margin); averaged over garment vertices and the
    batch, so it is in metres. `k` is picked without gradient.

    Args:
        weights: (B, m, K) non-negative, rows summing to 1.
        neighbours: (m, K) int64 indices of `N_i` into the mesh.
        mesh: (B, V, 3) the input mesh `M`.
    """
    if weights.ndim != 3 or neighbours.shape != weights.shape[1:]:
        raise ValueError(
            f"weights {tuple(weights.shape)} and neighbours {tuple(neighbours.shape)}: "
            "expected (B, m, K) and (m, K)"
        )
    gathered = mesh[:, neighbours]  # (B, m, K, 3)
    strongest = weights.detach().argmax(dim=-1)  # (B, m)
    anchor = torch.gather(
        gathered, 2, strongest[:, :, None, None].expand(-1, -1, 1, 3)
    )  # (B, m, 1, 3)
    distances = (gathered - anchor).norm(dim=-1)  # (B, m, K)
    loss: torch.Tensor = (weights * distances).sum(dim=-1).mean()
    return loss


def _mean_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    distance: torch.Tensor = (a - b).norm(dim=-1).mean()
    return distance


def pose_loss(
    body: BodyModel,
    predicted_pose: torch.Tensor,
    pose: torch.Tensor,
    betas: torch.Tensor,
    registration: torch.Tensor,
    w_pose: float = 1.0,
    w_vertex: float = 1.0,
) -> torch.Tensor:
    """Eq. 4: `w_pose ||θ̂ - θ||² + w_v ||M(β, θ̂, 0) - M(β, θ, D)||` with the
    reference β; the first term summed over the pose and averaged over the
    batch, the second the mean vertex distance (m) to the clothed input.

    Args:
        predicted_pose, pose: (B, J, 3) axis-angle.
        betas: (B, S) the reference shape.
        registration: (B, V, 3) the clothed input.
    """
    parameters = (predicted_pose - pose).square().flatten(1).sum(dim=1).mean()
    smooth = body(betas, predicted_pose).vertices
    return w_pose * parameters + w_vertex * _mean_distance(smooth, registration)


def shape_loss(
    body: BodyModel,
    predicted_betas: torch.Tensor,
    betas: torch.Tensor,
    pose: torch.Tensor,
    registration: torch.Tensor,
    w_shape: float = 1.0,
    w_vertex: float = 1.0,
) -> torch.Tensor:
    """Eq. 5: `w_shape Σ_i σ_i (β̂_i - β_i)² + w_v ||M(β̂, θ, 0) - M(β, θ, D)||`
    with the reference θ; reductions as in `pose_loss`.

    σ is the body model's `betas_std` (the paper's shape-PCA standard
    deviations) taken per vertex: divided by sqrt(V), it is the RMS
    displacement (m) one unit of `β_i` gives a vertex, so the term does not
    grow with the mesh's resolution."""
    sigmas = (body.betas_std / math.sqrt(body.num_vertices)).to(predicted_betas)
    parameters = (sigmas * (predicted_betas - betas).square()).sum(dim=1).mean()
    smooth = body(predicted_betas, pose).vertices
    return w_shape * parameters + w_vertex * _mean_distance(smooth, registration)
