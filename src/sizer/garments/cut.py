"""Cutting a garment out of a body surface: the cut field of a class on a
body, and the exact extraction of the surface where it is positive.

The extracted surface keeps, for every vertex, its place on the body as a
convex combination of at most three body vertices (one-hot for a body
vertex, two weights for a point on a cut edge), so it follows the body
through any change of shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sizer.garments.classes import GarmentSpec

__all__ = ["BodyMap", "CutSurface", "cut_field", "extract_positive"]

_ARM = ("shoulder", "elbow", "wrist", "hand")
_LEG = ("hip", "knee", "ankle", "foot")
# Cut points closer than this fraction of an edge to its end snap onto the
# end vertex, so cuts never leave slivers.
_SNAP = 0.2


def _joint(names: tuple[str, ...], name: str) -> int:
    if name not in names:
        raise ValueError(f"garment cuts need a joint named {name!r}; the body has {list(names)}")
    return names.index(name)


def _chain_coordinate(
    vertices: NDArray[np.float64],
    joints: NDArray[np.float64],
    chain: list[int],
) -> tuple[dict[int, NDArray[np.float64]], float]:
    """Distance along a joint chain (root to tip) for each chain joint's
    vertices: the segment's offset plus the projection on its axis. Returns
    the per-joint coordinates and the length of the first two segments."""
    coordinates = {}
    offset = 0.0
    lengths = []
    for position, joint in enumerate(chain):
        child = chain[min(position + 1, len(chain) - 1)]
        if child == joint:  # the tip continues the last segment's direction
            axis = joints[joint] - joints[chain[position - 1]]
        else:
            axis = joints[child] - joints[joint]
        length = float(np.linalg.norm(axis))
        axis = axis / max(length, 1e-12)
        coordinates[joint] = offset + (vertices - joints[joint]) @ axis
        if child != joint:
            lengths.append(length)
            offset += length
    return coordinates, lengths[0] + lengths[1]


def cut_field(
    spec: GarmentSpec,
    vertices: NDArray[np.float64],
    weights: NDArray[np.float64],
    joints: NDArray[np.float64],
    joint_names: tuple[str, ...],
) -> NDArray[np.float64]:
    """The cut field (V,) in metres on a body in its rest pose: positive on
    the garment. See `sizer.garments.classes` for the rules.

    Args:
        spec: the class's rules.
        vertices: (V, 3) rest vertices.
        weights: (V, J) skinning weights.
        joints: (J, 3) rest joints.
        joint_names: SMPL-style names (`pelvis`, `neck`, `left_shoulder`, ...).
    """
    pelvis, neck = joints[_joint(joint_names, "pelvis")], joints[_joint(joint_names, "neck")]
    up = (neck - pelvis) / np.linalg.norm(neck - pelvis)
    torso = float(np.linalg.norm(neck - pelvis))
    height = (vertices - pelvis) @ up  # (V,)
    per_joint = np.zeros((len(joint_names), len(vertices)))
    arm_joints, leg_joints = set(), set()
    arm_coordinates, leg_coordinates = {}, {}
    arm_length = leg_length = 0.0
    for side in ("left", "right"):
        chain = [_joint(joint_names, f"{side}_{part}") for part in _ARM]
        coordinates, arm_length = _chain_coordinate(vertices, joints, chain)
        arm_coordinates.update(coordinates)
        arm_joints.update(chain)
        chain = [_joint(joint_names, f"{side}_{part}") for part in _LEG]
        coordinates, leg_length = _chain_coordinate(vertices, joints, chain)
        leg_coordinates.update(coordinates)
        leg_joints.update(chain)
    if spec.layer == "upper":
        if spec.hem == "mid-thigh":
            knees = [joints[_joint(joint_names, f"{s}_knee")] for s in ("left", "right")]
            hips = [joints[_joint(joint_names, f"{s}_hip")] for s in ("left", "right")]
            hem = float(
                np.mean([(h + k) / 2 - pelvis for h, k in zip(hips, knees, strict=True)], axis=0)
                @ up
            )
        else:
            hem = spec.hem * torso
        neckline = float((neck - pelvis) @ up) + spec.neckline * torso
        body_part = np.minimum(height - hem, neckline - height)
        for joint in range(len(joint_names)):
            if joint in arm_joints:
                per_joint[joint] = spec.sleeve * arm_length - arm_coordinates[joint]
            elif joint in leg_joints:
                per_joint[joint] = height - hem
            else:
                per_joint[joint] = body_part
    else:
        waist = spec.waist * torso
        for joint in range(len(joint_names)):
            if joint in arm_joints:
                per_joint[joint] = -torso  # lower garments never take arms
            elif joint in leg_joints:
                per_joint[joint] = spec.leg * leg_length - leg_coordinates[joint]
            else:
                per_joint[joint] = waist - height
    field: NDArray[np.float64] = np.einsum("vj,jv->v", weights, per_joint)
    return field


@dataclass(frozen=True)
class BodyMap:
    """Each garment vertex as a convex combination of body vertices.

    Attributes:
        indices: (m, 3) body vertex ids (padding repeats a real id).
        weights: (m, 3) non-negative, rows summing to one (padding weight 0).
    """

    indices: NDArray[np.int64]
    weights: NDArray[np.float64]

    def apply(self, body_vertices: NDArray[np.float64]) -> NDArray[np.float64]:
        """Garment vertices (m, 3) from body vertices (V, 3)."""
        points: NDArray[np.float64] = np.einsum(
            "mk,mkc->mc", self.weights, body_vertices[self.indices]
        )
        return points


@dataclass(frozen=True)
class CutSurface:
    """Attributes:
    faces: (F, 3) over the surface's own vertices.
    body_map: where each of its vertices sits on the body.
    """

    faces: NDArray[np.int64]
    body_map: BodyMap


def _snap(field: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.float64]:
    """Move the field to zero at vertices a cut would pass too close to."""
    snapped = field.copy()
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    a, b = snapped[edges[:, 0]], snapped[edges[:, 1]]
    crossing = (a > 0) & (b < 0) | (a < 0) & (b > 0)
    t = np.where(crossing, a / np.where(crossing, a - b, 1.0), 0.5)
    snapped[edges[crossing & (t < _SNAP), 0]] = 0.0
    snapped[edges[crossing & (t > 1 - _SNAP), 1]] = 0.0
    return snapped


def extract_positive(field: NDArray[np.float64], faces: NDArray[np.int64]) -> CutSurface:
    """The part of a triangle mesh where `field` (per vertex) is positive,
    cut exactly along its zero set (linear along edges), largest connected
    piece only. Orientation is kept."""
    field = _snap(field, faces)
    sign = np.sign(field).astype(np.int64)  # +1 inside, 0 on the cut, -1 out
    cut_points: dict[tuple[int, int], int] = {}
    # Garment vertices: body vertex v -> id, and cut points after them.
    rows: list[tuple[tuple[int, int], tuple[float, float]]] = []
    body_vertex: dict[int, int] = {}

    def vertex(v: int) -> int:
        if v not in body_vertex:
            body_vertex[v] = len(rows)
            rows.append(((v, v), (1.0, 0.0)))
        return body_vertex[v]

    def cut(inside: int, outside: int) -> int:
        key = (min(inside, outside), max(inside, outside))
        if key not in cut_points:
            t = field[inside] / (field[inside] - field[outside])
            cut_points[key] = len(rows)
            rows.append(((inside, outside), (1.0 - t, t)))
        return cut_points[key]

    triangles: list[tuple[int, int, int]] = []
    for face in faces:
        s = sign[face]
        if np.all(s >= 0):
            if np.any(s > 0) or np.all(s == 0):
                triangles.append(tuple(vertex(int(v)) for v in face))  # type: ignore[arg-type]
            continue
        if not np.any(s > 0):
            continue
        # Rotate (keeping orientation) so the pattern reads from corner 0.
        for shift in range(3):
            r = np.roll(face, -shift)
            rs = np.roll(s, -shift)
            a, b, c = (int(v) for v in r)
            if rs[0] > 0 and rs[1] < 0 and rs[2] < 0:  # one in
                triangles.append((vertex(a), cut(a, b), cut(a, c)))
                break
            if rs[0] > 0 and rs[1] > 0 and rs[2] < 0:  # two in: a quad
                p, q, x, y = vertex(a), vertex(b), cut(b, c), cut(a, c)
                triangles.extend([(p, q, x), (p, x, y)])
                break
            if rs[0] > 0 and rs[1] == 0 and rs[2] < 0:  # in, on the cut, out
                triangles.append((vertex(a), vertex(b), cut(a, c)))
                break
            if rs[0] > 0 and rs[1] < 0 and rs[2] == 0:  # in, out, on the cut
                triangles.append((vertex(a), cut(a, b), vertex(c)))
                break
    faces_out = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    indices = np.array([[i, j, j] for (i, j), _ in rows], dtype=np.int64).reshape(-1, 3)
    weights = np.array([[wi, wj, 0.0] for _, (wi, wj) in rows]).reshape(-1, 3)
    return _largest_component(CutSurface(faces_out, BodyMap(indices, weights)))


def _largest_component(surface: CutSurface) -> CutSurface:
    """Keep the connected piece with the most faces (connected via shared
    vertices) and renumber its vertices."""
    faces = surface.faces
    count = len(surface.body_map.indices)
    parent = np.arange(count)

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = int(parent[x])
        return x

    for a, b, c in faces:
        for u, v in ((a, b), (b, c)):
            ru, rv = find(int(u)), find(int(v))
            if ru != rv:
                parent[ru] = rv
    roots = np.array([find(int(f[0])) for f in faces])
    if len(roots) == 0:
        return surface
    values, counts = np.unique(roots, return_counts=True)
    kept_faces = faces[roots == values[np.argmax(counts)]]
    used = np.unique(kept_faces)
    renumber = np.full(count, -1)
    renumber[used] = np.arange(len(used))
    body_map = BodyMap(surface.body_map.indices[used], surface.body_map.weights[used])
    return CutSurface(renumber[kept_faces], body_map)
