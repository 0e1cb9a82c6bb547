"""The exception contract of the public API (docs/errors.md): bad input is
a ValueError, a missing file a FileNotFoundError, what the operating
system refuses an OSError and a request larger than memory a MemoryError;
nothing else (no TypeError, IndexError, OverflowError, RuntimeError or
panic). Every public function of `sizer.geometry`, `sizer.io` and
`sizer.metrics` is called with each of its arguments replaced in turn by
each of a set of bad values."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from sizer import geometry, io, metrics

CONTRACT = (ValueError, FileNotFoundError, OSError, MemoryError)

VERTICES, FACES = geometry.uv_sphere(6, 8)
QUERIES = VERTICES * 1.1
WEIGHTS = np.full((1, 4, 2), 0.5, np.float32)
INDICES = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
SOURCES = VERTICES[None, :5].copy()
GRAD = np.ones((1, 4, 3), np.float32)
UP = np.array([0.0, 0.0, 1.0])

BAD_VALUES: list[Any] = [
    None,
    "text",
    float("nan"),
    -1,
    2**70,
    1e30,
    [],
    np.zeros((2, 2)),
    np.zeros((0, 3)),
    np.full((3, 3), np.nan),
    np.array([[1, 2, 3]], dtype=np.complex64),
    torch.zeros((2, 3), dtype=torch.bfloat16),
    {"a": 1},
]


def _bvh_query(name: str) -> Callable[..., Any]:
    def call(vertices: Any, faces: Any, points: Any) -> Any:
        return getattr(geometry.MeshBVH(vertices, faces), name)(points)

    return call


def _tree_nearest(points: Any, queries: Any, k: Any) -> Any:
    return geometry.PointTree(points).nearest(queries, k)


CALLS: list[tuple[str, Callable[..., Any], tuple[Any, ...]]] = [
    ("closest_points", geometry.closest_points, (VERTICES, FACES, QUERIES)),
    ("signed_distances", geometry.signed_distances, (VERTICES, FACES, QUERIES)),
    ("MeshBVH.closest_points", _bvh_query("closest_points"), (VERTICES, FACES, QUERIES)),
    ("MeshBVH.signed_distances", _bvh_query("signed_distances"), (VERTICES, FACES, QUERIES)),
    ("face_normals", geometry.face_normals, (VERTICES, FACES)),
    ("vertex_normals", geometry.vertex_normals, (VERTICES, FACES)),
    ("surface_area", geometry.surface_area, (VERTICES, FACES)),
    ("vertex_error", geometry.vertex_error, (VERTICES, QUERIES)),
    ("gather_sum", geometry.gather_sum, (WEIGHTS, INDICES, SOURCES)),
    ("gather_sum_backward", geometry.gather_sum_backward, (WEIGHTS, INDICES, SOURCES, GRAD)),
    ("geodesic_distances", geometry.geodesic_distances, (VERTICES, FACES, [0])),
    ("geodesic_knn", geometry.geodesic_knn, (VERTICES, FACES, [0], 3)),
    ("mesh_edges", geometry.mesh_edges, (FACES, len(VERTICES))),
    ("uv_sphere", geometry.uv_sphere, (4, 6, 1.0)),
    ("body_like", geometry.body_like, (4, 6, 0)),
    ("sample_surface", geometry.sample_surface, (VERTICES, FACES, 10, 0)),
    ("points_near_surface", geometry.points_near_surface, (VERTICES, FACES, 10, 0.01, 0)),
    ("PointTree.nearest", _tree_nearest, (VERTICES, QUERIES, 2)),
    ("cloud_normals", geometry.cloud_normals, (VERTICES, 5)),
    ("mesh_components", geometry.mesh_components, (FACES, len(VERTICES))),
    ("cloud_components", geometry.cloud_components, (VERTICES, 0.1)),
    ("girth", geometry.girth, (VERTICES, FACES, np.zeros(3), UP)),
    ("plane_section", geometry.plane_section, (VERTICES, FACES, np.zeros(3), UP)),
    ("hull_perimeter", geometry.hull_perimeter, (VERTICES[:, :2],)),
    ("v_err", metrics.v_err, (VERTICES, QUERIES)),
    ("a_err", metrics.a_err, (VERTICES, QUERIES, FACES)),
    ("mean_gap", metrics.mean_gap, (QUERIES, VERTICES, FACES)),
    ("penetration_rate", metrics.penetration_rate, (QUERIES, VERTICES, FACES)),
    ("Mesh", io.Mesh, (VERTICES, FACES)),
]


@pytest.mark.parametrize(("name", "function", "arguments"), CALLS, ids=[c[0] for c in CALLS])
def test_every_bad_argument_raises_within_the_contract(
    name: str, function: Callable[..., Any], arguments: tuple[Any, ...]
) -> None:
    function(*arguments)  # the valid call works
    for position in range(len(arguments)):
        for bad in BAD_VALUES:
            changed = list(arguments)
            changed[position] = bad
            try:
                function(*changed)
            except CONTRACT:
                pass
            except Exception as error:
                raise AssertionError(
                    f"{name} with argument {position} = {bad!r:.40}: "
                    f"{type(error).__name__}: {error}"
                ) from None


def test_files_raise_within_the_contract(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        io.load_mesh(tmp_path / "missing.obj")
    (tmp_path / "folder.obj").mkdir()
    with pytest.raises(OSError, match="folder"):
        io.load_mesh(tmp_path / "folder.obj")
    for bad_path in (None, 3, ["a.obj"]):
        with pytest.raises(CONTRACT):
            io.load_mesh(bad_path)  # type: ignore[arg-type]
        with pytest.raises(CONTRACT):
            io.save_mesh(bad_path, VERTICES, FACES)  # type: ignore[arg-type]
    for bad in BAD_VALUES:
        with pytest.raises(CONTRACT):
            io.save_mesh(tmp_path / "out.ply", bad, FACES)
