"""Each loss of `sizer.losses` against a naive reference written here, with
gradient checks in float64."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest
import torch

from sizer import losses
from sizer.geometry import uv_sphere


@pytest.fixture(scope="module")
def sphere() -> tuple[np.ndarray, np.ndarray]:
    vertices, faces = uv_sphere(radius=0.2, rings=10, segments=14)
    return vertices.astype(np.float64), faces.astype(np.int64)


def noisy(vertices: np.ndarray, scale: float, seed: int, batch: int = 2) -> torch.Tensor:
    rng = np.random.default_rng(seed)
    return torch.tensor(vertices[None] + rng.normal(0, scale, (batch, *vertices.shape)))


def naive_face_normal(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    n = np.cross(b - a, c - a)
    unit: np.ndarray = n / np.linalg.norm(n)
    return unit


def test_vertex_l1(sphere: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, _ = sphere
    p, t = noisy(vertices, 0.01, 0), noisy(vertices, 0.01, 1)
    expected = np.mean(
        [
            sum(abs(float(p[b, i, c] - t[b, i, c])) for c in range(3))
            for b in range(2)
            for i in range(len(vertices))
        ]
    )
    assert float(losses.vertex_l1(p, t)) == pytest.approx(expected, rel=1e-12)
    p.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: losses.vertex_l1(x, t), (p,))
    with pytest.raises(ValueError, match="differ in shape"):
        losses.vertex_l1(p, t[:, :-1])


def test_normal_loss(sphere: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = sphere
    p, t = noisy(vertices, 0.005, 2), noisy(vertices, 0.005, 3)
    total = 0.0
    for b in range(2):
        for face in faces:
            n_p = naive_face_normal(*(p[b, face].numpy()))
            n_t = naive_face_normal(*(t[b, face].numpy()))
            total += 1.0 - float(n_p @ n_t)
    assert float(losses.normal_loss(p, t, faces)) == pytest.approx(total / (2 * len(faces)))
    assert float(losses.normal_loss(t, t, faces)) == pytest.approx(0.0, abs=1e-12)
    # A mesh mirrored through a plane has every face normal mirrored; through
    # the z = 0 plane of a sphere-like mesh that flips the z components only.
    mirrored = t * torch.tensor([1.0, 1.0, -1.0])
    assert float(losses.normal_loss(mirrored, t, faces)) > 0.5
    p.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: losses.normal_loss(x, t, faces), (p,))


def test_laplacian_loss(sphere: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = sphere
    p, t = noisy(vertices, 0.005, 4), noisy(vertices, 0.005, 5)
    neighbours: dict[int, set[int]] = {i: set() for i in range(len(vertices))}
    for face in faces:
        for a in face:
            for b in face:
                if a != b:
                    neighbours[int(a)].add(int(b))

    def delta(x: np.ndarray) -> np.ndarray:
        return np.array([x[i] - x[sorted(neighbours[i])].mean(axis=0) for i in range(len(x))])

    expected = np.mean(
        [np.linalg.norm(delta(t[b].numpy()) - delta(p[b].numpy()), axis=1).mean() for b in range(2)]
    )
    assert float(losses.laplacian_loss(p, t, faces)) == pytest.approx(expected, rel=1e-9)
    # Invariant: a translated copy has the same differential coordinates.
    assert float(losses.laplacian_loss(t + 0.3, t, faces)) == pytest.approx(0.0, abs=1e-9)
    p.requires_grad_(True)
    assert torch.autograd.gradcheck(lambda x: losses.laplacian_loss(x, t, faces), (p,))


def test_interpenetration_loss(sphere: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = sphere
    body = torch.tensor(vertices[None].repeat(2, axis=0))
    rng = np.random.default_rng(6)
    directions = rng.normal(size=(2, 300, 3))
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    radii = rng.uniform(0.17, 0.23, (2, 300, 1))
    predicted = torch.tensor(directions * radii)
    target = predicted + torch.tensor(rng.normal(0, 0.006, predicted.shape))
    d_tol = 0.01
    # Naive reference: brute-force closest point over every triangle of the
    # body, by dense sampling of each triangle, and that triangle's normal.
    weights = np.array(
        [
            (a, b, 1 - a - b)
            for a in np.linspace(0, 1, 41)
            for b in np.linspace(0, 1, 41)
            if a + b <= 1
        ]
    )
    expected = 0.0
    for b in range(2):
        samples = np.einsum("sk,fkc->fsc", weights, vertices[faces])  # (F, S, 3)
        for j in range(300):
            g = predicted[b, j].numpy()
            distances = np.linalg.norm(samples - g, axis=-1)
            face = np.unravel_index(distances.argmin(), distances.shape)[0]
            if np.linalg.norm(g - target[b, j].numpy()) >= d_tol:
                continue
            normal = naive_face_normal(*vertices[faces[face]])
            nearest = samples[face][distances[face].argmin()]
            expected += max(0.0, -float(normal @ (g - nearest)))
    expected /= 2 * 300
    value = float(losses.interpenetration_loss(predicted, target, body, faces, d_tol=d_tol))
    # Sampling the triangles puts the reference's closest point within ~0.3 mm.
    assert value == pytest.approx(expected, abs=2e-4)
    assert value > 1e-3
    # Points outside the body cost nothing; far from their target, nothing either.
    outside = predicted * (0.25 / predicted.norm(dim=-1, keepdim=True))
    assert float(losses.interpenetration_loss(outside, outside, body, faces)) == 0.0
    assert float(losses.interpenetration_loss(predicted, predicted + 0.05, body, faces)) == 0.0
    # Gradients hold while each point keeps its closest triangle, which a
    # finite-difference step of 1e-6 m does not change for these points.
    few = predicted[:1, :40].clone().requires_grad_(True)
    one_body = body[:1].clone().requires_grad_(True)
    assert torch.autograd.gradcheck(
        lambda x, y: losses.interpenetration_loss(x, target[:1, :40], y, faces, d_tol),
        (few, one_body),
    )


def naive_geodesics(vertices: np.ndarray, faces: np.ndarray, sources: set[int]) -> np.ndarray:
    graph: dict[int, dict[int, float]] = {i: {} for i in range(len(vertices))}
    for face in faces:
        for a, b in ((face[0], face[1]), (face[1], face[2]), (face[2], face[0])):
            length = float(np.linalg.norm(vertices[a] - vertices[b]))
            graph[int(a)][int(b)] = graph[int(b)][int(a)] = length
    best = np.full(len(vertices), math.inf)
    queue = [(0.0, s) for s in sources]
    while queue:
        d, v = heapq.heappop(queue)
        if d >= best[v]:
            continue
        best[v] = d
        for u, length in graph[v].items():
            if d + length < best[u]:
                heapq.heappush(queue, (d + length, u))
    return best


def test_skin_weights_and_body_loss(sphere: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = sphere
    covered = vertices[:, 2] < 0.05  # the lower part is clothed
    boundary = {
        int(v)
        for face in faces
        for a, b in ((face[0], face[1]), (face[1], face[2]), (face[2], face[0]))
        if covered[a] != covered[b]
        for v in (a, b)
    }
    distances = naive_geodesics(vertices, faces, boundary)
    expected = 1 / (1 + np.exp(-np.where(covered, -distances, distances) / 0.02))
    weights = losses.skin_weights(vertices, faces, covered)
    np.testing.assert_allclose(weights, expected, rtol=1e-5)
    assert weights[covered].max() <= 0.5 <= weights[~covered].min()
    assert np.all(losses.skin_weights(vertices, faces, np.zeros(len(vertices), bool)) == 1.0)

    predicted, registration = noisy(vertices, 0.01, 7), noisy(vertices, 0.01, 8)
    w = torch.tensor(weights)
    per_vertex = (predicted - registration).abs().sum(-1).numpy()
    reference = np.mean([(weights * per_vertex[b]).sum() / weights.sum() for b in range(2)])
    assert float(losses.body_geodesic_l1(predicted, registration, w)) == pytest.approx(reference)
    predicted.requires_grad_(True)
    assert torch.autograd.gradcheck(
        lambda x: losses.body_geodesic_l1(x, registration, w), (predicted,)
    )
    # Its complement holds the covered body to the smooth body instead.
    smooth = noisy(vertices, 0.01, 9)
    to_smooth = (predicted.detach() - smooth).abs().sum(-1).numpy()
    under = 1 - weights
    reference = np.mean([(under * to_smooth[b]).sum() / under.sum() for b in range(2)])
    assert float(losses.under_cloth_l1(predicted.detach(), smooth, w)) == pytest.approx(reference)
    assert torch.autograd.gradcheck(lambda x: losses.under_cloth_l1(x, smooth, w), (predicted,))
    bare = torch.ones(len(vertices), dtype=torch.float64)  # nothing covered
    assert float(losses.under_cloth_l1(predicted.detach(), smooth, bare)) == 0.0
    with pytest.raises(ValueError, match="covered: expected"):
        losses.skin_weights(vertices, faces, covered[:-1])


def test_weight_regularizer() -> None:
    rng = np.random.default_rng(9)
    mesh = torch.tensor(rng.normal(size=(2, 30, 3)))
    neighbours = torch.tensor(rng.integers(0, 30, (12, 5)))
    weights = torch.softmax(torch.tensor(rng.normal(size=(2, 12, 5))), dim=-1)
    expected = 0.0
    for b in range(2):
        for i in range(12):
            k = int(neighbours[i, int(weights[b, i].argmax())])
            for slot in range(5):
                j = int(neighbours[i, slot])
                expected += float(weights[b, i, slot]) * float((mesh[b, k] - mesh[b, j]).norm())
    expected /= 2 * 12
    assert float(losses.weight_regularizer(weights, neighbours, mesh)) == pytest.approx(expected)
    # One-hot rows cost nothing.
    one_hot = torch.nn.functional.one_hot(weights.argmax(-1), 5).double()
    assert float(losses.weight_regularizer(one_hot, neighbours, mesh)) == 0.0
    weights.requires_grad_(True)
    assert torch.autograd.gradcheck(
        lambda w: losses.weight_regularizer(w, neighbours, mesh), (weights,)
    )


def test_pose_and_shape_losses() -> None:
    from sizer import body

    model = body.load("default", dtype="float64")
    rng = np.random.default_rng(10)
    betas = torch.tensor(rng.normal(size=(2, model.num_betas)))
    pose = torch.tensor(rng.normal(0, 0.1, (2, model.num_joints, 3)))
    predicted_pose = pose + torch.tensor(rng.normal(0, 0.05, pose.shape))
    predicted_betas = betas + torch.tensor(rng.normal(0, 0.3, betas.shape))
    registration = model(betas, pose).vertices + 0.01
    expected_pose = np.mean(
        [((predicted_pose[b] - pose[b]) ** 2).sum().item() for b in range(2)]
    ) + 0.5 * np.mean(
        np.linalg.norm((model(betas, predicted_pose).vertices - registration).numpy(), axis=-1)
    )
    value = losses.pose_loss(model, predicted_pose, pose, betas, registration, 1.0, 0.5)
    assert value.item() == pytest.approx(expected_pose)
    sigmas = np.sqrt((model.shapedirs.numpy() ** 2).sum(axis=1).mean(axis=0))
    expected_shape = 2.0 * np.mean(
        [(sigmas * (predicted_betas[b] - betas[b]).numpy() ** 2).sum() for b in range(2)]
    ) + np.mean(
        np.linalg.norm((model(predicted_betas, pose).vertices - registration).numpy(), axis=-1)
    )
    value = losses.shape_loss(model, predicted_betas, betas, pose, registration, 2.0, 1.0)
    assert value.item() == pytest.approx(expected_shape)
    # At the reference parameters and an unclothed input, both are zero.
    exact = model(betas, pose).vertices
    assert losses.pose_loss(model, pose, pose, betas, exact).item() == pytest.approx(0, abs=1e-9)
    few = predicted_betas.clone().requires_grad_(True)
    assert torch.autograd.gradcheck(
        lambda b: losses.shape_loss(model, b, betas, pose, registration), (few,), atol=1e-5
    )
