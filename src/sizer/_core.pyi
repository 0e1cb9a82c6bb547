# Hand-written stub for the Rust extension (rust/py/), checked against the
# compiled module by `python -m mypy.stubtest sizer._core`.

from typing import final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MeshBVH",
    "PointTree",
    "__version__",
    "body_like",
    "closest_points_batched",
    "cloud_components",
    "face_normals",
    "gather_sum",
    "gather_sum_backward",
    "geodesic_distances",
    "geodesic_knn",
    "load_mesh",
    "mesh_components",
    "mesh_edges",
    "num_threads",
    "save_mesh",
    "signed_distances_batched",
    "surface_area",
    "uv_sphere",
    "vertex_error",
    "vertex_normals",
]

__version__: str

_F32 = NDArray[np.float32]
_F64 = NDArray[np.float64]
_I32 = NDArray[np.int32]
_I64 = NDArray[np.int64]
_Floating = NDArray[np.float32] | NDArray[np.float64]

@final
class MeshBVH:
    def __new__(cls, vertices: _F32, faces: _I32) -> MeshBVH: ...
    @property
    def num_vertices(self) -> int: ...
    @property
    def num_faces(self) -> int: ...
    def closest_points(self, points: _F32) -> tuple[_F32, _F32, _I64, _F32]: ...
    def signed_distances(self, points: _F32) -> _F32: ...

@final
class PointTree:
    def __new__(cls, points: _F32) -> PointTree: ...
    @property
    def num_points(self) -> int: ...
    def nearest(self, queries: _F32, k: int) -> tuple[_I64, _F32]: ...

def mesh_components(faces: _I32, vertex_count: int) -> _I64: ...
def cloud_components(points: _F32, cell: float) -> _I64: ...
def load_mesh(path: str) -> tuple[_F32, _I32, _F32 | None, _F32 | None, _I32 | None]: ...
def save_mesh(
    path: str,
    vertices: _F32,
    faces: _I32,
    normals: _F32 | None = None,
    uvs: _F32 | None = None,
    uv_faces: _I32 | None = None,
    binary: bool = True,
) -> None: ...
def closest_points_batched(
    vertices: _F32, faces: _I32, points: _F32
) -> tuple[_F32, _F32, _I64, _F32]: ...
def signed_distances_batched(vertices: _F32, faces: _I32, points: _F32) -> _F32: ...
def surface_area(vertices: _F32, faces: _I32) -> _F64: ...
def face_normals(vertices: _F32, faces: _I32) -> _F32: ...
def vertex_normals(vertices: _F32, faces: _I32) -> _F32: ...
def vertex_error(predicted: _F32, target: _F32) -> _F64: ...
def gather_sum(weights: _Floating, indices: _I32, sources: _Floating) -> _Floating: ...
def gather_sum_backward(
    weights: _Floating, indices: _I32, sources: _Floating, grad_out: _Floating
) -> tuple[_Floating, _Floating]: ...
def mesh_edges(faces: _I32, num_vertices: int) -> _I64: ...
def geodesic_distances(vertices: _F32, faces: _I32, sources: _I64) -> _F64: ...
def geodesic_knn(vertices: _F32, faces: _I32, anchors: _I64, k: int) -> tuple[_I64, _F64]: ...
def uv_sphere(rings: int, segments: int, radius: float) -> tuple[_F32, _I32]: ...
def body_like(rings: int, segments: int, seed: int) -> tuple[_F32, _I32]: ...
def num_threads() -> int: ...
