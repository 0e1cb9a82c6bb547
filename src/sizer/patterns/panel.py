"""Sewing patterns: flat panels bounded by named edges, and seams joining
edges of two panels (or two edges of one, for a tube).

Coordinates are metres in each panel's own plane: x across, y up, seen
from the outside of the garment, so a panel's edges run counter-clockwise.
An edge is a straight line or a Bézier curve (its control polygon). Two
edges are sewn start-to-end: a seam joins edge `a`'s start to edge `b`'s
end, the way two pieces of cloth both seen from outside meet.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import comb

import numpy as np
from numpy.typing import NDArray

__all__ = ["SEAM_TOLERANCE", "Edge", "Panel", "Pattern", "Seam", "bezier"]

# Two sewn edges may differ in length by this share of the longer one (the
# ease a sewer works in); more is a drafting error.
SEAM_TOLERANCE = 0.04
_DENSE = 256  # curve samples for lengths and even spacing


def bezier(control: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points (T, 2) of the Bézier curve with control polygon (K, 2) at
    parameters t (T,) in [0, 1] (K = 2 is a straight line)."""
    degree = len(control) - 1
    basis = np.stack(
        [comb(degree, k) * t**k * (1 - t) ** (degree - k) for k in range(degree + 1)], axis=1
    )  # (T, K)
    points: NDArray[np.float64] = basis @ control
    return points


@dataclass(frozen=True)
class Edge:
    """A panel edge from `control[0]` to `control[-1]`.

    Attributes:
        name: unique within its panel ("hem", "side_left", ...).
        control: (K, 2) control polygon; K = 2 is a straight edge.
        smooth: a Bézier curve of that polygon (True) or the polygon
            itself (False: a polyline through every point).
    """

    name: str
    control: NDArray[np.float64]
    smooth: bool = True

    @staticmethod
    def line(name: str, start: tuple[float, float], end: tuple[float, float]) -> Edge:
        return Edge(name, np.array([start, end], dtype=np.float64))

    @staticmethod
    def curve(name: str, *points: tuple[float, float]) -> Edge:
        """A Bézier edge through its end points, pulled towards the others."""
        return Edge(name, np.array(points, dtype=np.float64))

    @staticmethod
    def polyline(name: str, *points: tuple[float, float]) -> Edge:
        """A piecewise straight edge through all its points."""
        return Edge(name, np.array(points, dtype=np.float64), smooth=False)

    def mirrored(self) -> Edge:
        """The edge reflected in x (x -> -x) and run the other way, so a
        mirrored panel still runs counter-clockwise."""
        control = self.control[::-1] * np.array([-1.0, 1.0])
        return Edge(self.name, control, self.smooth)

    def _dense(self) -> NDArray[np.float64]:
        if self.smooth:
            return bezier(self.control, np.linspace(0.0, 1.0, _DENSE))
        pieces = [
            a + np.linspace(0.0, 1.0, _DENSE // 4, endpoint=False)[:, None] * (b - a)
            for a, b in zip(self.control[:-1], self.control[1:], strict=True)
        ]
        return np.concatenate([*pieces, self.control[-1:]])

    @property
    def start(self) -> NDArray[np.float64]:
        start: NDArray[np.float64] = self.control[0]
        return start

    @property
    def end(self) -> NDArray[np.float64]:
        end: NDArray[np.float64] = self.control[-1]
        return end

    @property
    def length(self) -> float:
        dense = self._dense()
        return float(np.linalg.norm(np.diff(dense, axis=0), axis=1).sum())

    def at(self, fractions: NDArray[np.float64]) -> NDArray[np.float64]:
        """Points (T, 2) at `fractions` (T,) of the edge's arc length from
        its start (clipped to [0, 1])."""
        dense = self._dense()
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
        wanted = np.clip(np.asarray(fractions, dtype=np.float64), 0.0, 1.0) * arc[-1]
        return np.stack([np.interp(wanted, arc, dense[:, c]) for c in range(2)], axis=1)

    def sample(self, segments: int) -> NDArray[np.float64]:
        """`segments + 1` points (both ends included) evenly spaced along the
        edge by arc length."""
        if segments < 1:
            raise ValueError(f"segments: expected at least 1, got {segments}")
        dense = self._dense()
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
        wanted = np.linspace(0.0, arc[-1], segments + 1)
        points = np.stack([np.interp(wanted, arc, dense[:, c]) for c in range(2)], axis=1)
        points[0], points[-1] = self.start, self.end  # exact corners
        return points


@dataclass(frozen=True)
class Panel:
    """A flat piece of cloth: edges in counter-clockwise order, each ending
    where the next begins."""

    name: str
    edges: tuple[Edge, ...]

    def __post_init__(self) -> None:
        if len(self.edges) < 2:
            raise ValueError(f"panel {self.name!r}: needs at least two edges")
        names = [edge.name for edge in self.edges]
        if len(set(names)) != len(names):
            raise ValueError(f"panel {self.name!r}: edge names repeat: {names}")
        for edge, following in zip(self.edges, self.edges[1:] + self.edges[:1], strict=True):
            if not np.allclose(edge.end, following.start, atol=1e-9):
                raise ValueError(
                    f"panel {self.name!r}: edge {edge.name!r} ends at {edge.end.tolist()} but "
                    f"{following.name!r} starts at {following.start.tolist()}"
                )
        if self.area <= 0:
            raise ValueError(
                f"panel {self.name!r}: edges run clockwise (area {self.area:.4f} m²); "
                "list them counter-clockwise as seen from outside"
            )

    def mirrored(self) -> Panel:
        """The panel reflected in x, still counter-clockwise: the same piece
        of cloth for the other side of the body."""
        return Panel(self.name, tuple(edge.mirrored() for edge in reversed(self.edges)))

    def renamed(self, name: str) -> Panel:
        return Panel(name, self.edges)

    def edge(self, name: str) -> Edge:
        for edge in self.edges:
            if edge.name == name:
                return edge
        raise ValueError(
            f"panel {self.name!r} has no edge {name!r}; it has {[e.name for e in self.edges]}"
        )

    def outline(self, samples: int = 32) -> NDArray[np.float64]:
        """(N, 2) the closed outline, each edge sampled into `samples` pieces."""
        return np.concatenate([edge.sample(samples)[:-1] for edge in self.edges])

    @property
    def area(self) -> float:
        """Signed area (m²), positive when the edges run counter-clockwise."""
        ring = self.outline()
        x, y = ring[:, 0], ring[:, 1]
        return float(0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


@dataclass(frozen=True)
class Seam:
    """Edge `edge_a` of panel `panel_a` sewn to `edge_b` of `panel_b`,
    `a`'s start to `b`'s end."""

    panel_a: str
    edge_a: str
    panel_b: str
    edge_b: str


@dataclass(frozen=True)
class Pattern:
    """Panels and seams of one garment in one size. Edges in no seam are
    the garment's openings (hem, cuffs, neck, waist).

    Attributes:
        name: the garment class.
        panels: by name.
        seams: each edge is in one seam at most.
        meta: the measurements the pattern was drafted from (m).
    """

    name: str
    panels: dict[str, Panel]
    seams: tuple[Seam, ...]
    meta: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        used: set[tuple[str, str]] = set()
        for seam in self.seams:
            for panel, edge in ((seam.panel_a, seam.edge_a), (seam.panel_b, seam.edge_b)):
                if panel not in self.panels:
                    raise ValueError(f"pattern {self.name!r}: seam {seam} names no panel {panel!r}")
                self.panels[panel].edge(edge)
                if (panel, edge) in used:
                    raise ValueError(f"pattern {self.name!r}: {panel}.{edge} is in two seams")
                used.add((panel, edge))
            a = self.panels[seam.panel_a].edge(seam.edge_a).length
            b = self.panels[seam.panel_b].edge(seam.edge_b).length
            if abs(a - b) > SEAM_TOLERANCE * max(a, b):
                raise ValueError(
                    f"pattern {self.name!r}: seam {seam.panel_a}.{seam.edge_a} ({a * 100:.1f} cm) "
                    f"and {seam.panel_b}.{seam.edge_b} ({b * 100:.1f} cm) differ by more than "
                    f"{SEAM_TOLERANCE:.0%}"
                )

    def openings(self) -> list[tuple[str, str]]:
        """(panel, edge) of every edge in no seam."""
        sewn = {(s.panel_a, s.edge_a) for s in self.seams}
        sewn |= {(s.panel_b, s.edge_b) for s in self.seams}
        return [
            (name, edge.name)
            for name, panel in self.panels.items()
            for edge in panel.edges
            if (name, edge.name) not in sewn
        ]

    @property
    def area(self) -> float:
        """Cloth area of all panels (m²)."""
        return sum(panel.area for panel in self.panels.values())
