"""`sizer.geometry.rotations` against naive references: matrices built by
composing elementary rotations, and the defining properties."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sizer.geometry import (
    axis_angle_to_matrix,
    matrix_to_axis_angle,
    rotation_between,
    yaw_rotation,
)


def _about(axis: int, angle: float) -> np.ndarray:
    """Rotation by `angle` about coordinate axis `axis`, written out."""
    cos, sin = math.cos(angle), math.sin(angle)
    if axis == 0:
        return np.array([[1, 0, 0], [0, cos, -sin], [0, sin, cos]])
    if axis == 1:
        return np.array([[cos, 0, sin], [0, 1, 0], [-sin, 0, cos]])
    return np.array([[cos, -sin, 0], [sin, cos, 0], [0, 0, 1]])


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("angle", [0.0, 0.3, -1.2, math.pi / 2, 3.0, math.pi])
def test_axis_angle_matches_elementary_rotations(axis: int, angle: float) -> None:
    vector = np.zeros(3)
    vector[axis] = angle
    np.testing.assert_allclose(axis_angle_to_matrix(vector), _about(axis, angle), atol=1e-12)
    if axis == 2:
        np.testing.assert_allclose(yaw_rotation(angle), _about(2, angle), atol=1e-12)


def test_axis_angle_round_trips_including_half_turns() -> None:
    rng = np.random.default_rng(0)
    vectors = [rng.normal(size=3) for _ in range(50)]
    vectors = [v / np.linalg.norm(v) * rng.uniform(0, math.pi) for v in vectors]
    vectors += [np.array([math.pi, 0, 0]), np.array([0, -math.pi, 0]), np.zeros(3)]
    for vector in vectors:
        matrix = axis_angle_to_matrix(vector)
        np.testing.assert_allclose(matrix @ matrix.T, np.eye(3), atol=1e-12)
        again = axis_angle_to_matrix(matrix_to_axis_angle(matrix))
        np.testing.assert_allclose(again, matrix, atol=1e-9)


def test_rotation_between_takes_one_direction_to_the_other() -> None:
    rng = np.random.default_rng(1)
    pairs = [(rng.normal(size=3), rng.normal(size=3)) for _ in range(30)]
    for start, end in (
        ([0, 0, 1.0], [0, 0, 1.0]),
        ([0, 0, -1.0], [0, 0, 1.0]),
        ([1.0, 0, 0], [-2.0, 0, 0]),
    ):
        pairs.append((np.array(start), np.array(end)))
    for source, target in pairs:
        rotation = rotation_between(source, target)
        assert np.linalg.det(rotation) == pytest.approx(1.0)
        unit = np.asarray(source) / np.linalg.norm(source)
        np.testing.assert_allclose(
            rotation @ unit, np.asarray(target) / np.linalg.norm(target), atol=1e-9
        )
    # The shortest turn: its angle is the angle between the two.
    eighth = rotation_between(np.array([1.0, 0, 0]), np.array([1.0, 1.0, 0]))
    assert np.linalg.norm(matrix_to_axis_angle(eighth)) == (pytest.approx(math.pi / 4))
    # -z to +z: half a turn about x (the convention scans are read with).
    half = rotation_between([0, 0, -1.0], [0, 0, 1.0])
    np.testing.assert_allclose(half, np.diag([1, -1, -1.0]), atol=1e-12)
