"""Whether a prepared scan can be a person, from its geometry alone, before
any body is fitted to it.

A body fit explains almost anything that is roughly person-sized: a line
of points 1.7 m long lay inside the fitted body and passed every check of
the fit, a random box of points left only a warning. What no person
gives, in any pose or orientation, from a full scanner or a single depth
camera:

- **a line or a pole**: the scan's spread across its longest direction
  (the second principal extent) under `MIN_ACROSS` of its length; a
  person's shoulders, arms or hips make it 0.2-1.0 of the height.
- **a plane**: the third principal extent under `MIN_DEPTH` of the
  length; a person is 15-30 cm deep (chest, feet), and a depth camera's
  one side of them still curves by 10 cm and more.
- **a volume**: a point cloud whose points, seen at the scale of a few
  centimetres, fill space instead of lying on a surface (`MAX_FILL`);
  a mesh is a surface by construction.
- **two of them**: a second connected part holding `MAX_SECOND_PART` of
  the points or more (two people side by side, a person beside a chair).

Each refusal says what was seen and what to try.

A mesh in the body model's own topology is no shortcut past this:
`registration_problem` says when its vertex count is all it shares with a
registration in the body frame (millimetres, another up axis, another
facing, or vertices in no body's places).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sizer.geometry import PointTree
from sizer.registration.scan import PreparedScan

if TYPE_CHECKING:
    from sizer.body import BodyModel

__all__ = ["PersonEvidence", "check_person", "person_evidence", "registration_problem"]

MIN_ACROSS = 0.12  # of the length: thinner is a line or a pole
MIN_DEPTH = 0.04  # of the length: flatter is a plane
MAX_FILL = 0.4  # median smallest/middle local spread above this fills a volume
MAX_SECOND_PART = 0.25  # a second part this big is a second person or object
FILL_CELL = 0.02  # m: the cloud is thinned to one point per cell first
FILL_NEIGHBOURS = 16
FILL_POINTS = 3000


@dataclass(frozen=True)
class PersonEvidence:
    """What the checks saw.

    Attributes:
        extents: (3,) the scan's spread along its principal directions (m,
            1st-99th percentile, largest first).
        fill: median ratio of the smallest to the middle local spread (0 on
            a surface, near 1 in a volume); 0.0 for a mesh.
        parts: shares of the points in the largest connected parts.
    """

    extents: NDArray[np.float64]
    fill: float
    parts: tuple[float, ...]


def _principal_extents(points: NDArray[np.float32]) -> NDArray[np.float64]:
    centred = points.astype(np.float64) - points.mean(axis=0)
    _, _, axes = np.linalg.svd(centred[:: max(1, len(centred) // 20000)], full_matrices=False)
    projected = centred @ axes.T  # (N, 3) along the principal directions
    low, high = np.percentile(projected, [1, 99], axis=0)
    extents: NDArray[np.float64] = np.sort(high - low)[::-1]
    return extents


def _fill(points: NDArray[np.float32], seed: int) -> float:
    """Median smallest/middle eigenvalue ratio of local neighbourhoods, on
    the cloud thinned to `FILL_CELL` cells (so dense, noisy clouds are seen
    at centimetres, not at their noise)."""
    cells = np.floor(points / FILL_CELL).astype(np.int64)
    _, inverse, counts = np.unique(cells, axis=0, return_inverse=True, return_counts=True)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse.ravel(), points.astype(np.float64))
    thinned = (sums / counts[:, None]).astype(np.float32)
    if len(thinned) <= FILL_NEIGHBOURS:
        return 1.0
    rng = np.random.default_rng(seed)
    chosen = rng.choice(len(thinned), min(FILL_POINTS, len(thinned)), replace=False)
    neighbours = PointTree(thinned).nearest(thinned[chosen], FILL_NEIGHBOURS).indices
    patches = thinned[neighbours].astype(np.float64)  # (P, k, 3)
    patches -= patches.mean(axis=1, keepdims=True)
    spread = np.linalg.eigvalsh(np.einsum("pki,pkj->pij", patches, patches))  # ascending
    return float(np.median(spread[:, 0] / np.maximum(spread[:, 1], 1e-18)))


def person_evidence(scan: PreparedScan, seed: int = 0) -> PersonEvidence:
    """Measure what `check_person` decides on."""
    fill = 0.0 if scan.faces is not None else _fill(scan.vertices, seed)
    return PersonEvidence(_principal_extents(scan.samples), fill, scan.parts)


def check_person(scan: PreparedScan, seed: int = 0) -> PersonEvidence:
    """The evidence, or a ValueError saying what the scan looks like
    instead of a person and what to try."""
    evidence = person_evidence(scan, seed)
    length, across, depth = evidence.extents.tolist()
    size = f"{length:.2f} x {across:.2f} x {depth:.2f} m (read as {scan.units}, up {scan.up})"
    if across < MIN_ACROSS * length:
        raise ValueError(
            f"the scan does not look like a person: a line or a pole, {size}; a person is "
            f"at least {MIN_ACROSS:.2f} of their length across"
        )
    if depth < MIN_DEPTH * length:
        raise ValueError(
            f"the scan does not look like a person: flat, {size}; a person is at least "
            f"{MIN_DEPTH:.2f} of their length deep, even seen from one side"
        )
    if evidence.fill > MAX_FILL:
        raise ValueError(
            f"the scan does not look like a person: its points fill a volume of {size} "
            f"instead of lying on a surface (local spread ratio {evidence.fill:.2f}, a "
            f"surface's is under {MAX_FILL}); give a surface scan or a depth cloud"
        )
    if len(evidence.parts) > 1 and evidence.parts[1] >= MAX_SECOND_PART:
        shares = " and ".join(f"{100 * share:.0f} %" for share in evidence.parts[:2])
        raise ValueError(
            f"the scan does not look like one person: it has two separate parts of "
            f"similar size ({shares} of its points); two people, or a person beside an "
            "object? Crop it to one person"
        )
    return evidence


# A mesh in the body's topology is taken as a registration (body frame:
# metres, Z up, facing -Y) only within these bounds; anything else is a
# scan in some other frame, or not a body at all.
REGISTRATION_SCALE = (0.6, 1.5)  # its size over the mean body's (1.0-2.5 m tall)
REGISTRATION_TILT = 45.0  # degrees its up may lean off +Z
REGISTRATION_TURN = 60.0  # degrees its facing may turn off -Y
REGISTRATION_EDGES = 8.0  # 99th percentile edge over the mean body's, scaled (a coat: 3.6)


def _similarity(
    source: NDArray[np.float64], target: NDArray[np.float64]
) -> tuple[float, NDArray[np.float64]]:
    """Scale and rotation (3, 3) of the similarity taking `source` closest to
    `target` (Umeyama's least squares, no reflection)."""
    source_centred = source - source.mean(axis=0)
    target_centred = target - target.mean(axis=0)
    u, singular, vt = np.linalg.svd(target_centred.T @ source_centred)
    flip = np.diag([1.0, 1.0, float(np.sign(np.linalg.det(u @ vt)) or 1.0)])
    rotation: NDArray[np.float64] = u @ flip @ vt
    scale = float((singular * np.diag(flip)).sum() / np.square(source_centred).sum())
    return scale, rotation


def registration_problem(vertices: NDArray[np.floating], body: BodyModel) -> str | None:
    """Why `vertices` (V, 3), in `body`'s topology, are not a registration in
    the body frame, or None when they can be: compared with the mean body by
    the similarity that fits them best (its scale, up and facing) and by
    edge lengths (a registration's offsets stretch none far)."""
    import torch

    from sizer.geometry import mesh_edges

    points = np.asarray(vertices, dtype=np.float64)
    with torch.no_grad():
        rest = body().vertices[0].double().numpy()
    scale, rotation = _similarity(rest, points)
    up = rotation @ np.array([0.0, 0.0, 1.0])
    forward = rotation @ np.array([0.0, -1.0, 0.0])
    tilt = float(np.degrees(np.arccos(np.clip(up[2], -1.0, 1.0))))
    turn = float(np.degrees(np.arctan2(forward[0], -forward[1])))
    frame = f"{scale:.3g}x the mean body's size, up {tilt:.0f}° off +Z, facing {turn:.0f}° off -Y"
    # First: scale, up and facing mean nothing for vertices in no body's order.
    edges = mesh_edges(body.faces.numpy(), len(rest))
    ratio = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1) / (
        scale * np.linalg.norm(rest[edges[:, 0]] - rest[edges[:, 1]], axis=1) + 1e-12
    )
    stretched = float(np.percentile(ratio, 99))
    if stretched > REGISTRATION_EDGES:
        return (
            f"not a body: 1 % of its edges are {stretched:.3g}x or more the mean body's, "
            f"scaled (a registration's stay under {REGISTRATION_EDGES:g}x)"
        )
    if not REGISTRATION_SCALE[0] <= scale <= REGISTRATION_SCALE[1]:
        hint = " (in millimetres or centimetres?)" if scale > 5 else ""
        return f"not in metres: {frame}{hint}"
    if tilt > REGISTRATION_TILT:
        return f"not Z up: {frame}"
    if abs(turn) > REGISTRATION_TURN:
        return f"not facing -Y: {frame}"
    return None
