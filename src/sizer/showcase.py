"""A tour of the Rust kernels on a body-sized mesh, with timings.

Runs every kernel the way a user would call it (through the public Python
API, input checks included) and reports what it computed and how long it
took. Used by `sizer showcase` and `make demo` until the full demo lands.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np

from sizer import _arrays, _core, geometry, io

__all__ = ["ShowcaseStep", "run_showcase"]

T = TypeVar("T")


@dataclass(frozen=True)
class ShowcaseStep:
    """One kernel call: what ran, its best wall time over repeats, and what it found."""

    name: str
    milliseconds: float
    result: str


def _timed(function: Callable[[], T], repeats: int) -> tuple[T, float]:
    best = float("inf")
    value: T | None = None
    for _ in range(repeats):
        start = time.perf_counter()
        value = function()
        best = min(best, time.perf_counter() - start)
    assert value is not None
    return value, best * 1e3


def run_showcase(
    out: Path, mesh_path: Path | None = None, queries: int = 7000, repeats: int = 5
) -> list[ShowcaseStep]:
    """Run the tour; write the mesh (if generated) and `summary.md` to `out`.

    Args:
        out: output directory, created if missing.
        mesh_path: a mesh to use instead of the generated body surrogate.
        queries: number of query points near the surface.
        repeats: timing repeats per step (the best is reported).
    """
    queries = _arrays.count(queries, "queries", minimum=1)
    repeats = _arrays.count(repeats, "repeats", minimum=1)
    out.mkdir(parents=True, exist_ok=True)
    steps: list[ShowcaseStep] = []
    if mesh_path is None:
        vertices, faces = geometry.body_like()
        mesh_path = out / "body.obj"
        io.save_mesh(mesh_path, vertices, faces)
    mesh, ms = _timed(lambda: io.load_mesh(mesh_path), repeats)
    steps.append(
        ShowcaseStep("load_mesh", ms, f"{mesh.num_vertices:,} vertices, {mesh.num_faces:,} faces")
    )
    vertices, faces = mesh.vertices, mesh.faces

    bvh, ms = _timed(lambda: geometry.MeshBVH(vertices, faces), repeats)
    steps.append(ShowcaseStep("MeshBVH build", ms, f"over {bvh.num_faces:,} triangles"))

    extent = float(np.linalg.norm(vertices.max(0) - vertices.min(0)))
    offset = 0.02 * extent
    points = geometry.points_near_surface(vertices, faces, queries, max_offset=offset, seed=0)
    closest, ms = _timed(lambda: bvh.closest_points(points), repeats)
    steps.append(
        ShowcaseStep(
            "closest_points",
            ms,
            f"{queries:,} queries within {offset * 1e3:.0f} mm: mean distance "
            f"{closest.distances.mean() * 1e3:.2f} mm, max {closest.distances.max() * 1e3:.2f} mm",
        )
    )
    signed, ms = _timed(lambda: bvh.signed_distances(points), repeats)
    steps.append(
        ShowcaseStep(
            "signed_distances", ms, f"{int((signed < 0).sum()):,} of {queries:,} queries inside"
        )
    )
    area, ms = _timed(lambda: geometry.surface_area(vertices, faces), repeats)
    steps.append(ShowcaseStep("surface_area", ms, f"{area:.4f} m²"))
    normals, ms = _timed(lambda: geometry.vertex_normals(vertices, faces), repeats)
    steps.append(ShowcaseStep("vertex_normals", ms, f"{len(normals):,} unit normals"))
    k = min(50, mesh.num_vertices)
    anchors = np.arange(mesh.num_vertices)
    neighbours, ms = _timed(
        lambda: geometry.geodesic_knn(vertices, faces, anchors, k), max(1, repeats // 2)
    )
    steps.append(
        ShowcaseStep(
            "geodesic_knn",
            ms,
            f"K={k} for every vertex: mean radius "
            f"{neighbours.distances[:, -1].mean() * 1e3:.1f} mm along edges",
        )
    )
    weights = np.full((1, mesh.num_vertices, k), 1.0 / k, dtype=np.float32)
    smoothed, ms = _timed(
        lambda: geometry.gather_sum(weights, neighbours.indices, vertices[None]), repeats
    )
    shift = geometry.vertex_error(smoothed[0], vertices)
    steps.append(
        ShowcaseStep(
            "gather_sum",
            ms,
            f"neighbourhood means of {mesh.num_vertices:,} vertices: "
            f"mean shift {shift * 1e3:.2f} mm",
        )
    )
    _write_summary(out / "summary.md", mesh_path, steps)
    return steps


def _write_summary(path: Path, mesh_path: Path, steps: list[ShowcaseStep]) -> None:
    lines = [
        "# sizer kernel showcase",
        "",
        f"Mesh: `{mesh_path}`; {_core.num_threads()} threads; best of repeated runs.",
        "",
        "| step | time | result |",
        "|---|---|---|",
        *(f"| {s.name} | {s.milliseconds:.2f} ms | {s.result} |" for s in steps),
        "",
    ]
    path.write_text("\n".join(lines))
