"""Areas, normals and vertex error against dense numpy references."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sizer.geometry import face_normals, surface_area, vertex_error, vertex_normals


def reference_cross(
    vertices: NDArray[np.floating], faces: NDArray[np.integer]
) -> NDArray[np.float64]:
    v = np.asarray(vertices, np.float64)
    return np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])


def test_area_and_face_normals(body: tuple[NDArray[np.float32], NDArray[np.int32]]) -> None:
    vertices, faces = body
    cross = reference_cross(vertices, faces)
    assert np.isclose(
        surface_area(vertices, faces), 0.5 * np.linalg.norm(cross, axis=1).sum(), rtol=1e-6
    )
    unit = cross / np.linalg.norm(cross, axis=1, keepdims=True)
    np.testing.assert_allclose(face_normals(vertices, faces), unit, atol=1e-5)


def test_vertex_normals_are_normalised_area_weighted_sums(
    body: tuple[NDArray[np.float32], NDArray[np.int32]],
) -> None:
    vertices, faces = body
    cross = reference_cross(vertices, faces)
    sums = np.zeros((len(vertices), 3))
    for corner in range(3):
        np.add.at(sums, faces[:, corner], cross)
    expected = sums / np.linalg.norm(sums, axis=1, keepdims=True)
    np.testing.assert_allclose(vertex_normals(vertices, faces), expected, atol=1e-5)


def test_batched_forms_match_single(body: tuple[NDArray[np.float32], NDArray[np.int32]]) -> None:
    vertices, faces = body
    batch = np.stack([vertices, 2 * vertices, vertices[:, [1, 0, 2]]]).astype(np.float32)
    areas = surface_area(batch, faces)
    assert isinstance(areas, np.ndarray)
    assert areas.shape == (3,)
    assert np.isclose(areas[1], 4 * areas[0], rtol=1e-6)
    for b in range(3):
        assert np.isclose(areas[b], surface_area(batch[b], faces), rtol=1e-9)
        np.testing.assert_array_equal(face_normals(batch, faces)[b], face_normals(batch[b], faces))
        np.testing.assert_array_equal(
            vertex_normals(batch, faces)[b], vertex_normals(batch[b], faces)
        )


def test_degenerate_faces_give_zero_not_nan() -> None:
    vertices = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]], np.float32)
    faces = np.array([[0, 1, 2], [1, 1, 1], [0, 1, 3]], np.int32)
    normals = face_normals(vertices, faces)
    np.testing.assert_array_equal(normals[:2], 0.0)
    np.testing.assert_allclose(normals[2], [0, 0, 1])
    assert surface_area(vertices, faces) == 0.5
    isolated = np.concatenate([vertices, [[5, 5, 5]]]).astype(np.float32)
    np.testing.assert_array_equal(vertex_normals(isolated, faces)[4], 0.0)


def test_vertex_error_is_mean_euclidean_distance() -> None:
    rng = np.random.default_rng(0)
    a = rng.normal(size=(4, 100, 3)).astype(np.float32)
    b = rng.normal(size=(4, 100, 3)).astype(np.float32)
    expected = np.linalg.norm(a.astype(np.float64) - b, axis=-1).mean(axis=1)
    np.testing.assert_allclose(vertex_error(a, b), expected, rtol=1e-6)
    assert np.isclose(vertex_error(a[0], b[0]), expected[0], rtol=1e-6)
    assert vertex_error(a[0], a[0]) == 0.0
