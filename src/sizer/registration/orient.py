"""Starting hypotheses for the fit: which way is up, which way the person
faces and which pose they are in, scored cheaply against the scan before
any optimisation.

Without a floor, a scan's up axis is a guess: the longest coordinate axis
of a person lying, tilted or turned in any way is not their height, and a
person bending forward or with their arms up is not longest head to foot
either. And a fit that starts from the A-pose cannot reach a body bent 75°
forward in a hundred steps under a pose prior. So the body model, posed in
each of `HYPOTHESIS_POSES` and turned to every candidate up (the scan's
principal axes both ways, and the axis the preparation chose) and heading,
is laid over the scan and scored by the clipped chamfer distance both
ways; the best few go on to the fit. No gradients, nearest points only:
hundreds of hypotheses cost about a second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer.geometry import PointTree, rotation_between, yaw_rotation
from sizer.registration.scan import PreparedScan, up_name

__all__ = [
    "HYPOTHESIS_POSES",
    "Hypothesis",
    "candidate_ups",
    "find_up",
    "rank_hypotheses",
    "reorient",
]

# Arms down by the sides: from the A-pose the fit kept the arms 15 mm off
# and bent the shins to make up for it (the worst 10 cm patch 11.1 mm off
# the scan, at a foot; 6.8 from this start).
HYPOTHESIS_POSES = (
    "a-pose",
    "t-pose",
    "arms-up",
    "arms-down",
    "bend-forward",
    "sit",
    "walk",
)
CLIP = 0.15  # m: a distance counts at most this much in the score
SCORE_POINTS = 600
DISTINCT_UP = math.radians(20.0)  # candidate ups closer than this are one
Z = np.array([0.0, 0.0, 1.0])
# Another up must score under this share of the best at +z to be taken: an
# A-posed scan turned off its axes scores 0.11-0.12 of it, bent-forward
# scanner meshes 55-59° off 0.56-0.57 (none of the candidate ups is theirs),
# while one depth camera's view of a person bending forward, upright, was
# matched by a sitting body tilted 32° at 0.78 (its true up, +z, lost).
UP_MARGIN = 0.7


@dataclass(frozen=True)
class Hypothesis:
    """One start: `up` (3,) the scan's direction taken as the body's up
    (prepared frame), `yaw` the heading (rad about that up), `pose` the
    name of its pose in `HYPOTHESIS_POSES`, `score` its clipped chamfer
    distance (m, lower is better)."""

    up: NDArray[np.float64]
    yaw: float
    pose: str
    score: float


def candidate_ups(scan: PreparedScan) -> list[NDArray[np.float64]]:
    """+z (the preparation's choice) and the scan's principal axes both
    ways, without near-duplicates."""
    centred = scan.samples.astype(np.float64) - scan.samples.mean(axis=0)
    _, _, axes = np.linalg.svd(centred, full_matrices=False)
    found: list[NDArray[np.float64]] = [np.array([0.0, 0.0, 1.0])]
    for axis in axes:
        for sign in (1.0, -1.0):
            direction = sign * axis / np.linalg.norm(axis)
            if all(
                math.acos(float(np.clip(direction @ known, -1, 1))) > DISTINCT_UP for known in found
            ):
                found.append(direction)
    return found


def _posed_bodies(model: Any, poses: tuple[str, ...]) -> dict[str, NDArray[np.float64]]:
    """The mean-shaped body (V, 3) in each named pose, centred on its
    surface's centroid (area-weighted: turning does not move it, unlike a
    bounding box's centre)."""
    from sizer.body.poses import named_pose

    dtype = model.template.dtype
    stacked = torch.stack([torch.as_tensor(named_pose(model, name), dtype=dtype) for name in poses])
    with torch.no_grad():
        vertices = model(
            betas=torch.zeros(len(poses), model.num_betas, dtype=dtype), pose=stacked
        ).vertices
    faces = model.faces.numpy()
    bodies = {}
    for name, posed in zip(poses, vertices.double().numpy(), strict=True):
        corners = posed[faces]  # (F, 3, 3)
        areas = np.linalg.norm(
            np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
        )
        centroid = (corners.mean(axis=1) * areas[:, None]).sum(axis=0) / areas.sum()
        bodies[name] = posed - centroid
    return bodies


def _main_direction(points: NDArray[np.float64]) -> float:
    """Angle (rad) of the horizontal principal direction of `points`."""
    flat = points[:, :2] - points[:, :2].mean(axis=0)
    _, _, axes = np.linalg.svd(flat, full_matrices=False)
    return math.atan2(axes[0, 1], axes[0, 0])


def rank_hypotheses(
    model: Any,
    scan: PreparedScan,
    ups: list[NDArray[np.float64]],
    poses: tuple[str, ...] = HYPOTHESIS_POSES,
    forward: NDArray[np.float64] | None = None,
    seed: int = 0,
) -> list[Hypothesis]:
    """Every (up, yaw, pose) scored, best first. The headings tried per up
    and pose are eight evenly spaced and four that line the body's
    horizontal principal direction up with the scan's; with `forward` (the
    direction (2,) the feet point, for up +z), only those within 90° of it.
    Both the scan and the body are centred on their bounding boxes; the
    body is the mean shape."""
    rng = np.random.default_rng(seed)
    samples = scan.samples.astype(np.float64)
    chosen = rng.choice(len(samples), min(SCORE_POINTS, len(samples)), replace=False)
    scan_points = samples[chosen]
    scan_tree = PointTree(samples.astype(np.float32))
    bodies = _posed_bodies(model, poses)
    trees = {name: PointTree(vertices.astype(np.float32)) for name, vertices in bodies.items()}
    picked = np.sort(rng.choice(model.num_vertices, SCORE_POINTS, replace=False))
    ranked = []
    for up in ups:
        tilt = rotation_between(up, Z)
        upright = samples @ tilt.T
        centre = upright.mean(axis=0)
        scan_upright = scan_points @ tilt.T - centre  # (P, 3)
        scan_angle = _main_direction(upright)
        for name in poses:
            body = bodies[name]
            aligned = scan_angle - _main_direction(body)
            yaws = [2 * math.pi * k / 8 for k in range(8)]
            yaws += [(aligned + k * math.pi / 2) % (2 * math.pi) for k in range(4)]
            if forward is not None:
                # The model faces -Y at yaw 0: a heading's forward is (sin, -cos).
                yaws = [a for a in yaws if math.sin(a) * forward[0] - math.cos(a) * forward[1] > 0]
            turns = np.stack([yaw_rotation(yaw) for yaw in yaws])  # (Y, 3, 3)
            # Scan -> body: the scan turned back by each yaw, in the body's frame.
            in_body = np.einsum("yji,pj->ypi", turns, scan_upright)  # (Y, P, 3) = R^T p
            to_body = trees[name].nearest(in_body.reshape(-1, 3).astype(np.float32), 1)
            to_body_distances = to_body.distances[:, 0].reshape(len(yaws), -1)
            # Body -> scan: the body turned by each yaw, back in the scan's frame.
            in_scan = np.einsum("yij,pj->ypi", turns, body[picked]) + centre  # (Y, P, 3)
            in_scan = in_scan @ tilt  # tilt^T applied: the prepared frame
            to_scan = scan_tree.nearest(in_scan.reshape(-1, 3).astype(np.float32), 1)
            to_scan_distances = to_scan.distances[:, 0].reshape(len(yaws), -1)
            scores = np.minimum(to_body_distances, CLIP).mean(axis=1) + np.minimum(
                to_scan_distances, CLIP
            ).mean(axis=1)
            ranked += [
                Hypothesis(up, yaw, name, float(score))
                for yaw, score in zip(yaws, scores, strict=True)
            ]
    ranked.sort(key=lambda hypothesis: hypothesis.score)
    return ranked


def reorient(scan: PreparedScan, up: NDArray[np.float64]) -> PreparedScan:
    """`scan` turned so that `up` (prepared frame) points along +z."""
    if np.allclose(up, [0.0, 0.0, 1.0]):
        return scan
    tilt = rotation_between(up, Z)
    frame = np.eye(4)
    frame[:3, :3] = tilt
    original = scan.to_frame[:3, :3] / np.cbrt(np.linalg.det(scan.to_frame[:3, :3]))
    # The input's own direction that is now up.
    seen = original.T @ tilt.T @ np.array([0.0, 0.0, 1.0])
    return replace(
        scan,
        vertices=(scan.vertices.astype(np.float64) @ tilt.T).astype(np.float32),
        samples=(scan.samples.astype(np.float64) @ tilt.T).astype(np.float32),
        normals=(scan.normals.astype(np.float64) @ tilt.T).astype(np.float32),
        to_frame=frame @ scan.to_frame,
        up=up_name(seen),
    )


def find_up(model: Any, scan: PreparedScan, seed: int = 0) -> PreparedScan:
    """`scan` turned so that the up of its best hypothesis (over
    `candidate_ups`, headings and `HYPOTHESIS_POSES`) is +z, where that
    beats the best hypothesis at the preparation's +z by `UP_MARGIN`."""
    ranked = rank_hypotheses(model, scan, candidate_ups(scan), seed=seed)
    at_z = min(h.score for h in ranked if np.allclose(h.up, Z))
    if ranked[0].score > UP_MARGIN * at_z:
        return scan
    return reorient(scan, ranked[0].up)
