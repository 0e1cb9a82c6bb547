"""Isotropic remeshing of a surface that lies on a body (Botsch & Kobbelt,
"A remeshing approach to multiresolution modeling", 2004), keeping every
vertex on the body surface and every boundary vertex on the original cut.

A garment cut from the body inherits the body's triangles, whose sizes
vary tenfold (1-3 mm round the nipples and navel, 20-28 mm on the torso);
a cloth simulator snags on the small ones. Remeshing to an even edge length
fixes that. Each pass splits long edges, collapses short ones, flips edges
towards valence 6 (4 on the boundary) and relaxes vertices tangentially;
then every vertex is projected back onto the body (closest point, through
the Rust BVH), boundary vertices first onto the original boundary curve.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
from numpy.typing import NDArray

from sizer.geometry import MeshBVH

__all__ = ["remesh"]


def _edges(faces: NDArray[np.int64]) -> dict[tuple[int, int], list[int]]:
    """Undirected edge -> the faces that use it."""
    keys, first, second = _edge_table(faces)
    adjacent: dict[tuple[int, int], list[int]] = {}
    for (u, v), f0, f1 in zip(keys.tolist(), first.tolist(), second.tolist(), strict=True):
        adjacent[(u, v)] = [f0] if f1 < 0 else [f0, f1]
    return adjacent


def _edge_table(
    faces: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Unique undirected edges (E, 2) with `u < v`, and the one or two faces
    using each (`second` is -1 on the boundary). Assumes edge-manifold."""
    corners = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    owners = np.tile(np.arange(len(faces)), 3)
    keys = np.sort(corners, axis=1)
    order = np.lexsort((keys[:, 1], keys[:, 0]))
    keys, owners = keys[order], owners[order]
    starts = np.flatnonzero(np.r_[True, np.any(keys[1:] != keys[:-1], axis=1)])
    counts = np.diff(np.r_[starts, len(keys)])
    second = np.where(counts > 1, owners[np.minimum(starts + 1, len(keys) - 1)], -1)
    return keys[starts], owners[starts], second


def _boundary_flags(faces: NDArray[np.int64], count: int) -> NDArray[np.bool_]:
    keys, _, second = _edge_table(faces)
    flags = np.zeros(count, dtype=bool)
    flags[keys[second < 0].ravel()] = True
    return flags


def _boundary_vertices(adjacent: dict[tuple[int, int], list[int]], count: int) -> NDArray[np.bool_]:
    flags = np.zeros(count, dtype=bool)
    for (u, v), users in adjacent.items():
        if len(users) == 1:
            flags[u] = flags[v] = True
    return flags


def _split_long(
    points: NDArray[np.float64], faces: NDArray[np.int64], limit: float
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Split every edge longer than `limit` at its midpoint (repeatedly, one
    edge per face per round)."""
    while True:
        adjacent = _edges(faces)
        keys = np.array(list(adjacent.keys()))
        lengths = np.linalg.norm(points[keys[:, 0]] - points[keys[:, 1]], axis=1)
        order = np.argsort(-lengths)
        busy = np.zeros(len(faces), dtype=bool)
        chosen = []
        for index in order:
            if lengths[index] <= limit:
                break
            users = adjacent[(int(keys[index, 0]), int(keys[index, 1]))]
            if busy[users].any():
                continue
            busy[users] = True
            chosen.append(index)
        if not chosen:
            return points, faces
        new_points = [points]
        face_list = faces.tolist()
        replaced = np.zeros(len(faces), dtype=bool)
        added = []
        next_id = len(points)
        for index in chosen:
            u, v = int(keys[index, 0]), int(keys[index, 1])
            new_points.append(((points[u] + points[v]) / 2)[None])
            middle = next_id
            next_id += 1
            for face in adjacent[(u, v)]:
                a, b, c = face_list[face]
                # Rotate so the split edge is (a, b), in either direction.
                for _ in range(3):
                    if {a, b} == {u, v}:
                        break
                    a, b, c = b, c, a
                added.extend([(a, middle, c), (middle, b, c)])
                replaced[face] = True
        faces = np.concatenate([faces[~replaced], np.asarray(added, dtype=np.int64)])
        points = np.concatenate(new_points)


def _collapse_short(
    points: NDArray[np.float64],
    faces: NDArray[np.int64],
    short: float,
    long: float,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Collapse edges shorter than `short` where the result stays manifold,
    keeps its boundary, flips no face and makes no edge longer than `long`."""
    adjacent = _edges(faces)
    boundary = _boundary_vertices(adjacent, len(points))
    neighbours: dict[int, set[int]] = defaultdict(set)
    vertex_faces: dict[int, set[int]] = defaultdict(set)
    for u, v in adjacent:
        neighbours[u].add(v)
        neighbours[v].add(u)
    for index, face in enumerate(faces.tolist()):
        for corner in face:
            vertex_faces[corner].add(index)
    face_list = faces.tolist()
    alive = np.ones(len(faces), dtype=bool)
    locked = np.zeros(len(points), dtype=bool)
    remap = np.arange(len(points))
    points = points.copy()
    keys = list(adjacent.keys())
    lengths = np.array([np.linalg.norm(points[u] - points[v]) for u, v in keys])
    for index in np.argsort(lengths):
        if lengths[index] >= short:
            break
        u, v = keys[index]
        if locked[u] or locked[v]:
            continue
        on_boundary = len(adjacent[(u, v)]) == 1
        if boundary[u] and boundary[v] and not on_boundary:
            continue  # would pinch the surface across
        shared = neighbours[u] & neighbours[v]
        if len(shared) != (1 if on_boundary else 2):
            continue  # link condition: the result would not be manifold
        if on_boundary or boundary[u] == boundary[v]:
            target = (points[u] + points[v]) / 2
        else:
            target = points[u] if boundary[u] else points[v]
        others = (neighbours[u] | neighbours[v]) - {u, v}
        if any(np.linalg.norm(points[w] - target) > long for w in others):
            continue
        if _flips_a_face(points, face_list, vertex_faces, (u, v), target, alive):
            continue
        # Collapse v into u at `target`.
        points[u] = target
        for face in vertex_faces[v]:
            if not alive[face]:
                continue
            if u in face_list[face]:
                alive[face] = False
                continue
            face_list[face] = [u if corner == v else corner for corner in face_list[face]]
            vertex_faces[u].add(face)
        remap[v] = u
        locked[list(others | {u, v})] = True
    faces = np.asarray([face_list[i] for i in np.flatnonzero(alive)], dtype=np.int64)
    return _compact(points, faces)


def _flips_a_face(
    points: NDArray[np.float64],
    face_list: list[list[int]],
    vertex_faces: dict[int, set[int]],
    edge: tuple[int, int],
    target: NDArray[np.float64],
    alive: NDArray[np.bool_],
) -> bool:
    """Whether moving both ends of `edge` to `target` turns any surviving
    face by more than ~78° (or makes it degenerate)."""
    u, v = edge
    moved = []
    for corner in edge:
        for face in vertex_faces[corner]:
            if alive[face] and not (u in face_list[face] and v in face_list[face]):
                moved.append((face_list[face], face_list[face].index(corner)))
    if not moved:
        return False
    old = points[np.array([f for f, _ in moved])]  # (k, 3, 3)
    new = old.copy()
    new[np.arange(len(moved)), [slot for _, slot in moved]] = target
    before = _cross(old[:, 1] - old[:, 0], old[:, 2] - old[:, 0])
    after = _cross(new[:, 1] - new[:, 0], new[:, 2] - new[:, 0])
    agreement = np.einsum("kc,kc->k", before, after)
    scale = np.linalg.norm(before, axis=1) * np.linalg.norm(after, axis=1)
    return bool(np.any(agreement <= 0.2 * scale))


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row-wise cross products of (k, 3) arrays (np.cross is slow on small inputs)."""
    return np.stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ],
        axis=1,
    )


def _flip_for_valence(points: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.int64]:
    """Flip interior edges where that brings the four vertices' valences
    closer to 6 (4 on the boundary) without folding the surface."""
    adjacent = _edges(faces)
    boundary = _boundary_vertices(adjacent, len(points))
    valence = np.zeros(len(points), dtype=np.int64)
    for u, v in adjacent:
        valence[u] += 1
        valence[v] += 1
    ideal = np.where(boundary, 4, 6)
    face_list = faces.tolist()
    busy = np.zeros(len(faces), dtype=bool)
    existing = set(adjacent)
    for (u, v), users in adjacent.items():
        if len(users) != 2 or busy[users].any():
            continue
        f0, f1 = users
        c = next(w for w in face_list[f0] if w not in (u, v))
        d = next(w for w in face_list[f1] if w not in (u, v))
        if (min(c, d), max(c, d)) in existing:
            continue
        quad = [u, v, c, d]
        before = np.abs(valence[quad] - ideal[quad]).sum()
        change = np.array([-1, -1, 1, 1])
        after = np.abs(valence[quad] + change - ideal[quad]).sum()
        if after >= before:
            continue
        # f0 reads (x, y, c) with c last; the quad is x, d, y, c in order,
        # so the flipped pair is (x, d, c) and (d, y, c), same orientation.
        x, y, _ = _rotate_to_end(face_list[f0], c)
        first, second = [x, d, c], [d, y, c]
        old_normal = _normal(points, face_list[f0])
        if any(_dot(_normal(points, t), old_normal) <= 0 for t in (first, second)):
            continue
        face_list[f0], face_list[f1] = first, second
        busy[users] = True
        valence[quad] += change
        existing.discard((u, v))
        existing.add((min(c, d), max(c, d)))
    return np.asarray(face_list, dtype=np.int64)


def _rotate_to_end(face: list[int], corner: int) -> list[int]:
    """The face's corners, cyclically rotated so `corner` comes last."""
    at = face.index(corner)
    return face[at + 1 :] + face[: at + 1]


def _normal(points: NDArray[np.float64], face: list[int]) -> tuple[float, float, float]:
    (ax, ay, az), (bx, by, bz), (cx, cy, cz) = points[face].tolist()
    ux, uy, uz, vx, vy, vz = bx - ax, by - ay, bz - az, cx - ax, cy - ay, cz - az
    return (uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx)


def _dot(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _compact(
    points: NDArray[np.float64], faces: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    used = np.unique(faces)
    renumber = np.full(len(points), -1)
    renumber[used] = np.arange(len(used))
    return points[used], renumber[faces]


def _relax(
    points: NDArray[np.float64], faces: NDArray[np.int64], strength: float = 0.5
) -> NDArray[np.float64]:
    """Move interior vertices towards their neighbours' centroid within
    their tangent plane, boundary vertices towards their two boundary
    neighbours' midpoint."""
    keys, _, second = _edge_table(faces)
    count = len(points)
    u, v = keys[:, 0], keys[:, 1]
    sums = np.zeros_like(points)
    np.add.at(sums, u, points[v])
    np.add.at(sums, v, points[u])
    degree = np.bincount(keys.ravel(), minlength=count).astype(np.float64)
    rim = second < 0
    boundary = np.zeros(count, dtype=bool)
    boundary[keys[rim].ravel()] = True
    rim_sums = np.zeros_like(points)
    np.add.at(rim_sums, u[rim], points[v[rim]])
    np.add.at(rim_sums, v[rim], points[u[rim]])
    rim_degree = np.bincount(keys[rim].ravel(), minlength=count).astype(np.float64)
    corners = points[faces]
    face_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normals = np.zeros_like(points)
    for corner in range(3):
        np.add.at(normals, faces[:, corner], face_normals)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-20)
    move = sums / np.maximum(degree, 1)[:, None] - points
    move -= np.einsum("vc,vc->v", move, normals)[:, None] * normals
    rim_target = rim_sums / np.maximum(rim_degree, 1)[:, None]
    move[boundary] = (rim_target - points)[boundary]
    return points + strength * move


def _closest_on_polyline(
    queries: NDArray[np.float64], starts: NDArray[np.float64], ends: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Closest point of each query on a set of segments (brute force; the
    boundaries here have a few hundred segments)."""
    direction = ends - starts  # (S, 3)
    length2 = np.maximum(np.einsum("sc,sc->s", direction, direction), 1e-30)
    t = np.clip(np.einsum("qsc,sc->qs", queries[:, None] - starts[None], direction) / length2, 0, 1)
    candidates = starts[None] + t[..., None] * direction[None]  # (Q, S, 3)
    best = np.argmin(np.linalg.norm(candidates - queries[:, None], axis=-1), axis=1)
    closest: NDArray[np.float64] = candidates[np.arange(len(queries)), best]
    return closest


def remesh(
    points: NDArray[np.float64],
    faces: NDArray[np.int64],
    body_vertices: NDArray[np.float64],
    body_faces: NDArray[np.int64],
    edge_length: float,
    iterations: int = 6,
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Remesh a surface lying on the body to even `edge_length`.

    Returns `(points, faces, face_ids, barycentric)`: the new surface, and
    for each vertex the body face it lies on with barycentric weights.
    """
    bvh = MeshBVH(body_vertices, body_faces)
    keys, _, second = _edge_table(faces)
    original = keys[second < 0]
    starts, ends = points[original[:, 0]], points[original[:, 1]]
    for _ in range(iterations):
        points, faces = _split_long(points, faces, 4 / 3 * edge_length)
        points, faces = _collapse_short(points, faces, 4 / 5 * edge_length, 4 / 3 * edge_length)
        faces = _flip_for_valence(points, faces)
        points = _relax(points, faces)
        boundary = _boundary_flags(faces, len(points))
        points[boundary] = _closest_on_polyline(points[boundary], starts, ends)
        points = bvh.closest_points(points).points.astype(np.float64)
    hits = bvh.closest_points(points)
    return points, faces, hits.face_ids, hits.barycentric.astype(np.float64)
