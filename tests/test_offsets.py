"""SMPL+D offsets (`sizer.registration.offsets`) against known answers:
a body seen from one side only keeps its unseen side, the seen side moves
onto the scan; the scan samples' pull against sums made by hand; the ring
growth against a naive breadth-first search. Fast:
no pose or shape fit runs here."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
import torch

from sizer import body
from sizer.geometry import mesh_edges, vertex_normals
from sizer.registration.offsets import OFFSETS, _samples_pull, fit_offsets, within_rings
from sizer.registration.scan import PreparedScan
from sizer.registration.surface import ScanSurface


@pytest.fixture(scope="module")
def model() -> body.BodyModel:
    return body.load()


def _cloud(points: np.ndarray, normals: np.ndarray) -> PreparedScan:
    return PreparedScan(
        vertices=points.astype(np.float32),
        faces=None,
        samples=points.astype(np.float32),
        normals=normals.astype(np.float32),
        kept=np.ones(len(points), dtype=bool),
        to_frame=np.eye(4),
        units="m",
        up="+z",
    )


def test_a_body_seen_from_the_front_keeps_its_back(model: body.BodyModel) -> None:
    """The scan: the front of the body 6 mm out along its normals, the
    normals' signs scrambled (a cloud does not know them). The seen front
    moves 6 mm out, the unseen back stays near the body."""
    with torch.no_grad():
        vertices = model(betas=model.sample_betas(1, seed=3)).vertices[0].numpy()
    faces = model.faces.numpy().astype(np.int32)
    normals = vertex_normals(vertices, faces)
    front = normals[:, 1] < -0.3  # the body faces -Y
    back = normals[:, 1] > 0.3
    points = vertices[front] + 0.006 * normals[front]
    signs = np.where(np.random.default_rng(0).random(int(front.sum())) < 0.5, -1.0, 1.0)
    surface = ScanSurface(_cloud(points, normals[front] * signs[:, None]))
    surface.facing_out_of(vertices, faces)
    # Out of the body wherever the closest body face is the point's own
    # (not where fingers or folds put another face nearer).
    agree = np.einsum("sc,sc->s", surface.normals, normals[front]) > 0.99
    assert agree.mean() > 0.9
    offsets = fit_offsets(vertices, faces, surface)
    along = np.einsum("vc,vc->v", offsets, normals)
    assert abs(1000 * np.median(along[front]) - 6.0) < 1.0
    # The back mostly stays (the Laplacian still carries some of the
    # front's move one edge past its matches): with unsigned normals and
    # the fill reaching everywhere, one-camera registrations were 35 mm off
    # on their far side.
    moved = 1000 * np.linalg.norm(offsets[back], axis=1)
    assert np.median(moved) < 4.0
    assert moved.mean() < 8.0


def _naive_rings(edges: np.ndarray, seeds: np.ndarray, rings: int) -> np.ndarray:
    neighbours: dict[int, list[int]] = {}
    for a, b in edges:
        neighbours.setdefault(int(a), []).append(int(b))
        neighbours.setdefault(int(b), []).append(int(a))
    hops = {int(v): 0 for v in np.flatnonzero(seeds)}
    queue = deque(hops)
    while queue:
        vertex = queue.popleft()
        if hops[vertex] == rings:
            continue
        for other in neighbours.get(vertex, []):
            if other not in hops:
                hops[other] = hops[vertex] + 1
                queue.append(other)
    reached = np.zeros(len(seeds), dtype=bool)
    reached[list(hops)] = True
    return reached


@pytest.mark.parametrize("rings", [0, 1, 3])
def test_within_rings_is_breadth_first_search(model: body.BodyModel, rings: int) -> None:
    faces = model.faces.numpy()
    edges = mesh_edges(faces, model.num_vertices)
    seeds = np.random.default_rng(rings).random(model.num_vertices) < 0.002
    np.testing.assert_array_equal(
        within_rings(edges, seeds, rings), _naive_rings(edges, seeds, rings)
    )


def test_scan_samples_pull_the_corners_they_lie_over(
    sphere: tuple[np.ndarray, np.ndarray],
) -> None:
    """On a convex mesh, samples straight out from a vertex have it as
    their closest point (barycentric weight 1), and a sample straight out
    from a face's centroid has the centroid (a third to each corner). Each
    vertex's pull is the robust weight of its share of the samples (in
    units of the samples a vertex gets on average), towards itself moved
    by their weighted mean displacement; every other vertex gets none."""
    vertices, faces = sphere
    vertices = vertices.astype(np.float64)
    equator = np.argsort(np.abs(vertices[:, 2]))
    vertex = equator[0]
    # A face none of whose corners is `vertex`.
    face = next(f for f in range(len(faces)) if vertex not in faces[f] and f > len(faces) // 3)
    corners = vertices[faces[face]]
    normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    normal /= np.linalg.norm(normal)
    radial = vertices[vertex] / np.linalg.norm(vertices[vertex])
    samples = np.stack(
        [
            vertices[vertex] + 0.001 * radial,
            vertices[vertex] + 0.003 * radial,
            corners.mean(axis=0) + 0.002 * normal,
        ]
    )
    lifts = np.array([0.001, 0.003, 0.002])
    surface = ScanSurface(_cloud(samples, np.stack([radial, radial, normal])))
    weights, targets = _samples_pull(vertices.astype(np.float32), faces, surface, OFFSETS)
    robust = OFFSETS.sigma**2 / (OFFSETS.sigma**2 + lifts**2)
    per_sample = len(vertices) / len(samples)
    expected = np.zeros(len(vertices))
    expected[vertex] = (robust[0] + robust[1]) * per_sample
    expected[faces[face]] = robust[2] / 3 * per_sample
    np.testing.assert_allclose(weights, expected, rtol=1e-4)
    shift = (robust[0] * 0.001 + robust[1] * 0.003) / (robust[0] + robust[1])
    np.testing.assert_allclose(targets[vertex], vertices[vertex] + shift * radial, atol=1e-6)
    np.testing.assert_allclose(targets[faces[face]], corners + 0.002 * normal, atol=1e-6)
    others = np.setdiff1d(np.arange(len(vertices)), [vertex, *faces[face]])
    np.testing.assert_allclose(targets[others], vertices[others], atol=1e-6)  # unmoved
