"""From a pattern to one sewn triangle mesh (the "box mesh").

Each panel is triangulated in its plane at an even edge length: its
outline sampled evenly along every edge, interior points on a hexagonal
grid, a Delaunay triangulation restricted to the panel. The two edges of a
seam get the same number of samples, so their vertices pair up one to one;
paired vertices become one vertex of the sewn mesh (a corner where three
panels meet becomes one vertex too). Every triangle keeps its corners'
panel coordinates: the cloth's rest shape, which is flat.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer.patterns.panel import Panel, Pattern

__all__ = ["PanelMesh", "PatternMesh", "sew", "sewn_faces", "triangulate_panel"]

Placement = Callable[[NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class PanelMesh:
    """One panel triangulated.

    Attributes:
        points: (n, 2) panel coordinates; the outline comes first.
        faces: (f, 3) counter-clockwise.
        edge_points: per edge name, the indices of its samples from its
            start to its end.
    """

    points: NDArray[np.float64]
    faces: NDArray[np.int64]
    edge_points: dict[str, NDArray[np.int64]]


@dataclass(frozen=True)
class PatternMesh:
    """A pattern sewn into one mesh.

    Attributes:
        vertices: (N, 3) start positions: each panel point placed in 3-D,
            seam partners at their mean.
        faces: (F, 3) int64, outward by the right-hand rule where the
            placements map each panel's counter-clockwise side outwards.
        rest: (F, 3, 2) each corner's panel coordinates (the rest shape).
        face_panels: (F,) index into `panel_names`.
        panel_names: the pattern's panels in order.
        openings: per free edge, "panel.edge", its vertices in order.
        seam_gap: (S,) per seam, the largest 3-D distance between paired
            points before they were merged (m): how far apart a seam starts.
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    rest: NDArray[np.float64]
    face_panels: NDArray[np.int64]
    panel_names: tuple[str, ...]
    openings: dict[str, NDArray[np.int64]]
    seam_gap: NDArray[np.float64]

    @property
    def rest_area(self) -> float:
        u = self.rest[:, 1] - self.rest[:, 0]
        w = self.rest[:, 2] - self.rest[:, 0]
        return float(0.5 * np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]).sum())


def _segments(pattern: Pattern, spacing: float) -> dict[tuple[str, str], int]:
    """Pieces per edge: about `spacing` long, equal across each seam."""
    counts = {
        (name, edge.name): max(1, round(edge.length / spacing))
        for name, panel in pattern.panels.items()
        for edge in panel.edges
    }
    for seam in pattern.seams:
        a, b = (seam.panel_a, seam.edge_a), (seam.panel_b, seam.edge_b)
        counts[a] = counts[b] = max(counts[a], counts[b])
    return counts


def _inside(points: NDArray[np.float64], ring: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Crossing-number test of points (P, 2) against a closed ring (R, 2)."""
    a, b = ring, np.roll(ring, -1, axis=0)
    px, py = points[:, :1], points[:, 1:]
    straddles = (a[:, 1] > py) != (b[:, 1] > py)  # (P, R)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    inside: NDArray[np.bool_] = (np.sum(straddles & (px < x_cross), axis=1) % 2) == 1
    return inside


def _distance_to_ring(points: NDArray[np.float64], ring: NDArray[np.float64]) -> NDArray[Any]:
    a, b = ring, np.roll(ring, -1, axis=0)
    ab = b - a  # (R, 2)
    ap = points[:, None, :] - a[None]  # (P, R, 2)
    t = np.clip(np.einsum("prc,rc->pr", ap, ab) / np.maximum((ab**2).sum(1), 1e-30), 0, 1)
    nearest = a[None] + t[..., None] * ab[None]
    distance: NDArray[Any] = np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)
    return distance


def triangulate_panel(panel: Panel, segments: Mapping[str, int], spacing: float) -> PanelMesh:
    """Triangulate `panel` with `segments[edge]` pieces per edge and
    interior points about `spacing` apart.

    Raises:
        ValueError: when the Delaunay triangulation misses an outline
            piece (an edge sampled too coarsely for how sharply the outline
            turns there).
    """
    from scipy.spatial import Delaunay

    outline, edge_points = [], {}
    start = 0
    for edge in panel.edges:
        samples = edge.sample(segments[edge.name])[:-1]
        outline.append(samples)
        edge_points[edge.name] = np.arange(start, start + len(samples) + 1, dtype=np.int64)
        start += len(samples)
    ring = np.concatenate(outline)
    count = len(ring)
    for name in edge_points:  # the last edge ends on the first point
        edge_points[name] %= count
    low, high = ring.min(axis=0), ring.max(axis=0)
    row = spacing * np.sqrt(3) / 2
    grid = []
    for k, y in enumerate(np.arange(low[1] + row / 2, high[1], row)):
        xs = np.arange(low[0] + (spacing / 2 if k % 2 else 0.0), high[0], spacing)
        grid.append(np.stack([xs, np.full_like(xs, y)], axis=1))
    interior = np.concatenate(grid) if grid else np.zeros((0, 2))
    interior = interior[_inside(interior, ring)]
    interior = interior[_distance_to_ring(interior, ring) > 0.6 * spacing]
    points = np.concatenate([ring, interior])
    triangles = Delaunay(points).simplices.astype(np.int64)
    centroids = points[triangles].mean(axis=1)
    triangles = triangles[_inside(centroids, ring)]
    corners = points[triangles]
    first, second = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    signed = first[:, 0] * second[:, 1] - first[:, 1] * second[:, 0]
    triangles[signed < 0] = triangles[signed < 0][:, [0, 2, 1]]
    # Slivers of four nearly cocircular outline points have no area.
    triangles = triangles[np.abs(signed) > 1e-6 * spacing**2]
    present = {
        tuple(sorted(pair))
        for t in triangles.tolist()
        for pair in zip(t, t[1:] + t[:1], strict=True)
    }
    missing = [i for i in range(count) if tuple(sorted((i, (i + 1) % count))) not in present]
    if missing:
        raise ValueError(
            f"panel {panel.name!r}: the triangulation misses {len(missing)} outline pieces "
            f"(first at {ring[missing[0]].round(4).tolist()}); sample its edges finer"
        )
    return PanelMesh(points, triangles, edge_points)


class _Union:
    def __init__(self, count: int) -> None:
        self.parent = np.arange(count)

    def find(self, i: int) -> int:
        root = i
        while self.parent[root] != root:
            root = self.parent[root]
        while self.parent[i] != root:
            self.parent[i], i = root, self.parent[i]
        return int(root)

    def join(self, i: int, j: int) -> None:
        a, b = self.find(i), self.find(j)
        if a != b:
            self.parent[max(a, b)] = min(a, b)


def sew(
    pattern: Pattern, placements: Mapping[str, Placement], spacing: float = 0.015
) -> PatternMesh:
    """Triangulate every panel, place it in 3-D and merge seam partners.

    Args:
        pattern: the panels and seams.
        placements: per panel, a map from panel coordinates (n, 2) to 3-D
            start positions (n, 3) around the body.
        spacing: target edge length (m).
    """
    if not spacing > 0:
        raise ValueError(f"spacing: expected a positive length, got {spacing}")
    missing = sorted(set(pattern.panels) - set(placements))
    if missing:
        raise ValueError(f"placements: no placement for panels {missing}")
    counts = _segments(pattern, spacing)
    names = tuple(pattern.panels)
    meshes, offsets, placed = {}, {}, []
    total = 0
    for name in names:
        mesh = triangulate_panel(
            pattern.panels[name], {e: counts[(name, e)] for e in _edges(pattern, name)}, spacing
        )
        meshes[name], offsets[name] = mesh, total
        positions = np.asarray(placements[name](mesh.points), dtype=np.float64)
        if positions.shape != (len(mesh.points), 3) or not np.isfinite(positions).all():
            raise ValueError(f"placement of panel {name!r}: expected finite (n, 3) positions")
        placed.append(positions)
        total += len(mesh.points)
    positions = np.concatenate(placed)
    union = _Union(total)
    gaps = []
    for seam in pattern.seams:
        a = offsets[seam.panel_a] + meshes[seam.panel_a].edge_points[seam.edge_a]
        b = offsets[seam.panel_b] + meshes[seam.panel_b].edge_points[seam.edge_b][::-1]
        gaps.append(float(np.linalg.norm(positions[a] - positions[b], axis=1).max()))
        for i, j in zip(a.tolist(), b.tolist(), strict=True):
            union.join(i, j)
    roots = np.array([union.find(i) for i in range(total)])
    unique, welded = np.unique(roots, return_inverse=True)
    vertices = np.zeros((len(unique), 3))
    np.add.at(vertices, welded, positions)
    vertices /= np.bincount(welded, minlength=len(unique))[:, None]
    faces, rest, face_panels = [], [], []
    for index, name in enumerate(names):
        mesh = meshes[name]
        faces.append(welded[offsets[name] + mesh.faces])
        rest.append(mesh.points[mesh.faces])
        face_panels.append(np.full(len(mesh.faces), index))
    openings = {
        f"{panel}.{edge}": welded[offsets[panel] + meshes[panel].edge_points[edge]]
        for panel, edge in pattern.openings()
    }
    return PatternMesh(
        vertices=vertices,
        faces=np.concatenate(faces).astype(np.int64),
        rest=np.concatenate(rest),
        face_panels=np.concatenate(face_panels).astype(np.int64),
        panel_names=names,
        openings=openings,
        seam_gap=np.array(gaps),
    )


def sewn_faces(pattern: Pattern, spacing: float = 0.015) -> NDArray[np.int64]:
    """The faces (F, 3) `sew` gives `pattern` at `spacing`, without placing
    it: they follow from the panels' triangulation and the seams alone
    (so a packed sample's drape can be stored without its faces)."""
    unplaced = {name: _unplaced for name in pattern.panels}
    return sew(pattern, unplaced, spacing).faces


def _unplaced(points: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.zeros((len(points), 3))


def _edges(pattern: Pattern, panel: str) -> list[str]:
    return [edge.name for edge in pattern.panels[panel].edges]
