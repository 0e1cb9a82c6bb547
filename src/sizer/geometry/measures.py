"""Surface area, normals and per-vertex error, for one mesh `(V, 3)` or a
batch `(B, V, 3)` sharing one face array; a mesh object (a sizer `Mesh`, a
`trimesh.Trimesh`) may stand for vertices and faces."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays, _core

__all__ = ["face_normals", "surface_area", "vertex_error", "vertex_normals"]


def _mesh_args(
    vertices: Any, faces: Any | None
) -> tuple[NDArray[np.float32], NDArray[np.int32], bool]:
    """Vertices as a (B, V, 3) batch, the faces, and whether the input was one mesh."""
    vertices, faces = _arrays.mesh_arrays(vertices, faces)
    array = _arrays.points(vertices, "vertices")
    single = array.ndim == 2
    batch = array[None] if single else array
    return batch, _arrays.faces(faces, batch.shape[1]), single


def surface_area(vertices: Any, faces: Any | None = None) -> float | NDArray[np.float64]:
    """Total surface area: a float for one mesh, (B,) float64 for a batch.
    Summed in float64; zero-area faces contribute zero."""
    batch, faces, single = _mesh_args(vertices, faces)
    areas = _core.surface_area(batch, faces)
    return float(areas[0]) if single else areas


def face_normals(vertices: Any, faces: Any | None = None) -> NDArray[np.float32]:
    """Unit normals by the right-hand rule, (F, 3) or (B, F, 3); zero for
    zero-area faces."""
    batch, faces, single = _mesh_args(vertices, faces)
    normals = _core.face_normals(batch, faces)
    return normals[0] if single else normals


def vertex_normals(vertices: Any, faces: Any | None = None) -> NDArray[np.float32]:
    """Area-weighted unit vertex normals, (V, 3) or (B, V, 3): the normalised
    sum of the (unnormalised) normals of the faces around each vertex; zero
    for vertices no face uses."""
    batch, faces, single = _mesh_args(vertices, faces)
    normals = _core.vertex_normals(batch, faces)
    return normals[0] if single else normals


def vertex_error(predicted: Any, target: Any) -> float | NDArray[np.float64]:
    """Mean Euclidean distance between corresponding vertices, in the input's
    units: a float for (V, 3) inputs, (B,) float64 for (B, V, 3)."""
    a = _arrays.points(predicted, "predicted")
    b = _arrays.points(target, "target")
    if a.shape != b.shape:
        raise ValueError(f"predicted {a.shape} and target {b.shape} differ in shape")
    _arrays.require_nonempty(a, "predicted")
    single = a.ndim == 2
    errors = _core.vertex_error(a[None] if single else a, b[None] if single else b)
    return float(errors[0]) if single else errors
