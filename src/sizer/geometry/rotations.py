"""Rotations in 3D as numpy arrays: axis-angle vectors (3,) and proper
rotation matrices (3, 3), float64. The body model's pose is axis-angle;
scans are turned by matrices."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["axis_angle_to_matrix", "matrix_to_axis_angle", "rotation_between", "yaw_rotation"]


def _skew(axis: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])


def axis_angle_to_matrix(vector: Any) -> NDArray[np.float64]:
    """The rotation (3, 3) by |vector| radians about `vector` (Rodrigues)."""
    vector = np.asarray(vector, dtype=np.float64)
    angle = float(np.linalg.norm(vector))
    if angle < 1e-12:
        return np.eye(3)
    skew = _skew(vector / angle)
    matrix: NDArray[np.float64] = (
        np.eye(3) + math.sin(angle) * skew + (1 - math.cos(angle)) * skew @ skew
    )
    return matrix


def matrix_to_axis_angle(matrix: Any) -> NDArray[np.float64]:
    """The axis-angle vector (3,) of a rotation (3, 3), angle in [0, π]."""
    matrix = np.asarray(matrix, dtype=np.float64)
    angle = math.acos(float(np.clip((np.trace(matrix) - 1.0) / 2.0, -1.0, 1.0)))
    if angle < 1e-9:
        return np.zeros(3)
    if math.pi - angle < 1e-6:
        # Half a turn: the axis is the dominant column of (R + I) / 2.
        symmetric = (matrix + np.eye(3)) / 2.0
        column: NDArray[np.float64] = symmetric[:, int(np.argmax(np.diag(symmetric)))]
        return angle * column / float(np.linalg.norm(column))
    axis = np.array(
        [matrix[2, 1] - matrix[1, 2], matrix[0, 2] - matrix[2, 0], matrix[1, 0] - matrix[0, 1]]
    )
    result: NDArray[np.float64] = angle * axis / (2.0 * math.sin(angle))
    return result


def rotation_between(source: Any, target: Any) -> NDArray[np.float64]:
    """The shortest proper rotation (3, 3) taking direction `source` to
    `target`; for opposite directions, half a turn about the first
    coordinate axis perpendicular to them (x for ±z)."""
    source = np.asarray(source, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    source, target = source / np.linalg.norm(source), target / np.linalg.norm(target)
    cross = np.cross(source, target)
    sine, cosine = float(np.linalg.norm(cross)), float(source @ target)
    if sine < 1e-9:
        if cosine > 0:
            return np.eye(3)
        axis = np.eye(3)[int(np.argmin(np.abs(source)))]
        axis = axis - (axis @ source) * source
        return axis_angle_to_matrix(math.pi * axis / np.linalg.norm(axis))
    skew = _skew(cross / sine)
    turned: NDArray[np.float64] = np.eye(3) + sine * skew + (1 - cosine) * skew @ skew
    return turned


def yaw_rotation(angle: float) -> NDArray[np.float64]:
    """(3, 3) rotation by `angle` about +z."""
    cos, sin = math.cos(angle), math.sin(angle)
    return np.array([[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]])
