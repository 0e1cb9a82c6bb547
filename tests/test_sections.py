"""Plane sections and tape-measure girths against closed-form shapes and a
per-face reference."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from sizer.geometry import uv_sphere
from sizer.geometry.sections import girth, hull_perimeter, plane_basis, plane_section


def cylinder(radius: float, height: float, segments: int = 64) -> tuple[NDArray, NDArray]:
    """An open cylinder round z from 0 to `height`, 8 rings."""
    angle = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    rings = np.linspace(0, height, 8)
    vertices = np.array([[radius * np.cos(a), radius * np.sin(a), z] for z in rings for a in angle])
    faces = []
    for r in range(len(rings) - 1):
        for s in range(segments):
            a, b = r * segments + s, r * segments + (s + 1) % segments
            faces += [[a, b, b + segments], [a, b + segments, a + segments]]
    return vertices, np.array(faces)


def naive_section(vertices: NDArray, faces: NDArray, z: float) -> list[NDArray]:
    """Crossings of the plane z = const, face by face."""
    points = []
    for face in faces:
        for i, j in ((0, 1), (1, 2), (2, 0)):
            p, q = vertices[face[i]], vertices[face[j]]
            if (p[2] >= z) != (q[2] >= z):
                t = (z - p[2]) / (q[2] - p[2])
                points.append(p + t * (q - p))
    return points


def test_section_matches_a_per_face_reference() -> None:
    vertices, faces = uv_sphere(12, 16, 1.0)
    section = plane_section(vertices, faces, (0, 0, 0.3), (0, 0, 2.0))
    expected = np.array(naive_section(vertices.astype(np.float64), faces, 0.3))
    assert section.shape == expected.shape
    np.testing.assert_allclose(np.sort(section, axis=0), np.sort(expected, axis=0), atol=1e-6)
    np.testing.assert_allclose(section[:, 2], 0.3, atol=1e-6)


def test_hull_perimeter_of_known_shapes() -> None:
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.2, 0.7]])
    assert hull_perimeter(square) == pytest.approx(4.0)
    # A concave "C" is measured like a tape: across its mouth.
    c_shape = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 2], [3, 2], [3, 3], [0, 3]])
    assert hull_perimeter(c_shape) == pytest.approx(12.0)
    assert hull_perimeter(np.zeros((1, 2))) == 0.0
    assert hull_perimeter(np.array([[0, 0], [2, 0]])) == pytest.approx(4.0)


def test_girth_of_a_cylinder_is_its_circumference() -> None:
    vertices, faces = cylinder(0.15, 0.5, segments=256)
    assert girth(vertices, faces, (0, 0, 0.2), (0, 0, 1)) == pytest.approx(2 * np.pi * 0.15, 1e-3)
    # Tilted by 30°, the ellipse's perimeter is longer.
    tilt = np.radians(30)
    tilted = girth(vertices, faces, (0, 0, 0.25), (0, np.sin(tilt), np.cos(tilt)))
    a, b = 0.15 / np.cos(tilt), 0.15
    ramanujan = np.pi * (3 * (a + b) - np.sqrt((3 * a + b) * (a + 3 * b)))
    assert tilted == pytest.approx(ramanujan, 2e-3)
    # Only crossings within the radius count; a plane past the mesh gives 0.
    assert girth(vertices, faces, (0.15, 0, 0.2), (0, 0, 1), radius=0.01) < 0.05
    assert girth(vertices, faces, (0, 0, 0.9), (0, 0, 1)) == 0.0


def test_plane_basis_is_orthonormal_and_in_the_plane() -> None:
    normal = np.array([0.3, -0.2, 0.9])
    basis = plane_basis(normal)
    np.testing.assert_allclose(basis @ basis.T, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(basis @ normal, 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("point", "normal"), [((0, 0), (0, 0, 1)), ((0, 0, 0), (0, 0, 0)), ((0, 0, np.nan), (0, 0, 1))]
)
def test_bad_planes_are_value_errors(point: tuple[float, ...], normal: tuple[float, ...]) -> None:
    vertices, faces = uv_sphere(6, 8, 1.0)
    with pytest.raises(ValueError, match="point and normal"):
        plane_section(vertices, faces, point, normal)
