"""Nearest neighbours, cloud normals and components against references
written here."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sizer.geometry import (
    PointTree,
    cloud_components,
    cloud_normals,
    mesh_components,
    uv_sphere,
)


@settings(max_examples=25, deadline=None)
@given(
    count=st.integers(1, 400),
    k=st.integers(1, 8),
    seed=st.integers(0, 2**16),
    duplicates=st.booleans(),
)
def test_nearest_matches_brute_force(count: int, k: int, seed: int, duplicates: bool) -> None:
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(count, 3)).astype(np.float32)
    if duplicates:
        points[count // 2 :] = points[0]  # many points on one spot, as in real scans
    queries = rng.normal(size=(50, 3)).astype(np.float32)
    found = PointTree(points).nearest(queries, k)
    distances = np.linalg.norm(queries[:, None] - points[None], axis=2)  # (Q, N)
    expected = np.sort(distances, axis=1)[:, : min(k, count)]
    assert found.indices.shape == found.distances.shape == expected.shape
    np.testing.assert_allclose(found.distances, expected, atol=1e-5)
    # Each index really is at its reported distance.
    rows = np.arange(len(queries))[:, None]
    np.testing.assert_allclose(distances[rows, found.indices], found.distances, atol=1e-5)


def test_point_tree_input_is_checked() -> None:
    with pytest.raises(ValueError, match="points"):
        PointTree(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="non-finite"):
        PointTree(np.array([[0.0, np.nan, 0.0]]))
    with pytest.raises(ValueError, match="k: expected an integer >= 1"):
        PointTree(np.zeros((3, 3))).nearest(np.zeros((1, 3)), 0)


def test_cloud_normals_of_a_sphere_point_outwards() -> None:
    vertices, _ = uv_sphere(30, 40, 1.0)
    normals = cloud_normals(vertices)
    radial = vertices / np.linalg.norm(vertices, axis=1, keepdims=True)
    assert np.einsum("vc,vc->v", normals, radial).min() > 0.98
    # Away from a given point instead of the centroid.
    inward = cloud_normals(vertices, towards=[0.0, 0.0, 5.0])
    assert (np.einsum("vc,vc->v", inward, radial)[vertices[:, 2] > 0.5] < -0.98).all()


def test_components_of_meshes_and_clouds() -> None:
    vertices, faces = uv_sphere(8, 12, 1.0)
    two = np.concatenate([faces, faces + len(vertices)])
    labels = mesh_components(two, 2 * len(vertices) + 1)
    assert labels[: len(vertices)].tolist() == [0] * len(vertices)
    assert labels[len(vertices) : -1].tolist() == [1] * len(vertices)
    assert labels[-1] == 2  # an unused vertex is its own component
    rng = np.random.default_rng(0)
    near = rng.uniform(0.0, 0.2, (300, 3))
    far = rng.uniform(0.0, 0.2, (50, 3)) + 1.0
    cloud = np.concatenate([near, far, near[:5]])
    labels = cloud_components(cloud, 0.05)
    assert set(labels[:300]) == {0}
    assert set(labels[300:350]) == {1}
    assert set(labels[350:]) == {0}
    with pytest.raises(ValueError, match="cell"):
        cloud_components(cloud, 0.0)
