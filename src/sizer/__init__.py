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
"""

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
from sizer._core import __version__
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
