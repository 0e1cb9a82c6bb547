"""sizer: size-sensitive 3D clothing (SIZER, ECCV 2020) on a fast Rust core.

Public API, re-exported here:

- `sizer.io`: `Mesh`, `load_mesh`, `save_mesh` (OBJ, PLY).
- `sizer.body`: `BodyModel`, `load` (the embedded default, SMPL files).
- `sizer.garments`: `GARMENT_CLASSES`, `template`, `garment_vertices`.
- `sizer.viz`: headless PNG renders; `sizer.viewer`: a self-contained
  interactive HTML viewer and the heat-map colours.
- `sizer.data`: the dataset format, `SizerDataset`, `SizePairs`,
  `synthesize`, readers for the released SIZER files.
- `sizer.losses`: the training losses (eqs. 4-5, 9-14).
- `sizer.models`, `sizer.training`: the networks and their training.
- `sizer.metrics`: `v_err`, `a_err`, `penetration_rate`, `mean_gap`;
  `sizer.baselines`: the paper's resizing baselines.
- `sizer.geometry`: `MeshBVH`, `closest_points`, `signed_distances`,
  `surface_area`, `face_normals`, `vertex_normals`, `vertex_error`,
  `gather_sum`, `GatherSum`, `mesh_edges`, `geodesic_distances`,
  `geodesic_knn`.

Subpackages and names load on first use (PEP 562): `import sizer` itself
loads neither torch nor numpy-heavy code, so `sizer --help` is instant and
a script that only reads meshes never pays for torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from sizer._core import __version__

if TYPE_CHECKING:
    from sizer import (
        baselines,
        body,
        data,
        garments,
        geometry,
        io,
        losses,
        metrics,
        viewer,
        viz,
    )
    from sizer.geometry import (
        ClosestPoints,
        GatherSum,
        GeodesicNeighbours,
        MeshBVH,
        closest_points,
        face_normals,
        gather_sum,
        geodesic_distances,
        geodesic_knn,
        mesh_edges,
        signed_distances,
        surface_area,
        vertex_error,
        vertex_normals,
    )
    from sizer.io import Mesh, load_mesh, save_mesh

_SUBPACKAGES = (
    "baselines",
    "body",
    "data",
    "garments",
    "geometry",
    "io",
    "losses",
    "metrics",
    "viewer",
    "viz",
)
_NAMES = {
    **{
        name: "sizer.geometry"
        for name in (
            "ClosestPoints",
            "GatherSum",
            "GeodesicNeighbours",
            "MeshBVH",
            "closest_points",
            "face_normals",
            "gather_sum",
            "geodesic_distances",
            "geodesic_knn",
            "mesh_edges",
            "signed_distances",
            "surface_area",
            "vertex_error",
            "vertex_normals",
        )
    },
    **{name: "sizer.io" for name in ("Mesh", "load_mesh", "save_mesh")},
}

__all__ = [
    "ClosestPoints",
    "GatherSum",
    "GeodesicNeighbours",
    "Mesh",
    "MeshBVH",
    "__version__",
    "baselines",
    "body",
    "closest_points",
    "data",
    "face_normals",
    "garments",
    "gather_sum",
    "geodesic_distances",
    "geodesic_knn",
    "geometry",
    "io",
    "load_mesh",
    "losses",
    "mesh_edges",
    "metrics",
    "save_mesh",
    "signed_distances",
    "surface_area",
    "vertex_error",
    "vertex_normals",
    "viewer",
    "viz",
]


def __getattr__(name: str) -> Any:
    if name in _SUBPACKAGES:
        return importlib.import_module(f"sizer.{name}")
    if name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name]), name)
        globals()[name] = value  # later lookups skip this function
        return value
    raise AttributeError(f"module 'sizer' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
