"""Reading and writing triangle meshes (OBJ; PLY ascii and binary).

Vertex order and unreferenced vertices are kept exactly as in the file, so a
registration's per-vertex correspondence survives a load. Polygons are
fan-triangulated. Saving then loading gives bit-identical float32 vertices.

`Mesh.from_trimesh` and `Mesh.to_trimesh` convert to and from
`trimesh.Trimesh` with the vertex order kept (trimesh's merging and
reordering are off), so correspondences survive the trip.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from sizer import _arrays, _core

if TYPE_CHECKING:
    import trimesh

__all__ = ["Mesh", "as_mesh", "load_mesh", "save_mesh"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh as stored in a file.

    Attributes:
        vertices: (V, 3) float32, in file order.
        faces: (F, 3) int32 vertex indices.
        normals: (V, 3) float32 per-vertex normals, or None. OBJ normals are per
            face corner; a vertex whose corners disagree gets their mean.
        uvs: (T, 2) float32 texture coordinates, or None.
        uv_faces: (F, 3) int32 index into `uvs` for each face corner (UV seams
            give one vertex several coordinates), or None.
    """

    vertices: NDArray[np.float32]
    faces: NDArray[np.int32]
    normals: NDArray[np.float32] | None = None
    uvs: NDArray[np.float32] | None = None
    uv_faces: NDArray[np.int32] | None = None

    def __post_init__(self) -> None:
        vertices = _arrays.points(self.vertices, "vertices", batched=False)
        object.__setattr__(self, "vertices", vertices)
        object.__setattr__(self, "faces", _arrays.faces(self.faces, len(vertices)))
        if self.normals is not None:
            normals = _arrays.float_array(self.normals, "normals", (len(vertices), 3))
            object.__setattr__(self, "normals", normals)
        if (self.uvs is None) != (self.uv_faces is None):
            raise ValueError("uvs and uv_faces must be given together")
        if self.uvs is not None:
            uvs = _arrays.float_array(self.uvs, "uvs", (None, 2))
            uv_faces = _arrays.faces(self.uv_faces, len(uvs), name="uv_faces")
            if len(uv_faces) != len(self.faces):
                raise ValueError(
                    f"uv_faces: expected one row per face ({len(self.faces)}), got {len(uv_faces)}"
                )
            object.__setattr__(self, "uvs", uvs)
            object.__setattr__(self, "uv_faces", uv_faces)

    @property
    def num_vertices(self) -> int:
        return len(self.vertices)

    @property
    def num_faces(self) -> int:
        return len(self.faces)

    @classmethod
    def from_trimesh(cls, mesh: trimesh.Trimesh) -> Mesh:
        """The vertices and faces of a `trimesh.Trimesh`, in its order, with
        its per-vertex texture coordinates when it has them. Normals are
        left out: trimesh computes them on demand, they are not data."""
        parts = _arrays.mesh_parts(mesh)
        if parts is None:
            raise ValueError(f"mesh: expected a trimesh.Trimesh, got {type(mesh).__name__}")
        vertices, faces = parts
        uv = getattr(getattr(mesh, "visual", None), "uv", None)
        if uv is not None and len(uv) == len(vertices):
            return cls(vertices, faces, uvs=uv, uv_faces=faces)
        return cls(vertices, faces)

    def to_trimesh(self) -> trimesh.Trimesh:
        """This mesh as a `trimesh.Trimesh` (float64 vertices, int64 faces,
        the same order; the normals and per-vertex UVs carried over). UVs
        with seams (several per vertex) need split vertices, which would
        break the order, so they are left out with a warning.

        Raises:
            ImportError: trimesh is not installed (`pip install 'sizer[trimesh]'`).
        """
        try:
            import trimesh
        except ImportError as error:
            raise ImportError("to_trimesh needs trimesh: pip install 'sizer[trimesh]'") from error
        visual = None
        if self.uvs is not None:
            per_vertex = self.uv_faces is not None and np.array_equal(self.uv_faces, self.faces)
            if per_vertex and len(self.uvs) == self.num_vertices:
                visual = trimesh.visual.TextureVisuals(uv=self.uvs)
            else:
                logger.warning("to_trimesh: UVs with seams need split vertices; not carried over")
        return trimesh.Trimesh(
            vertices=self.vertices,
            faces=self.faces,
            vertex_normals=self.normals,
            visual=visual,
            process=False,
            validate=False,
        )


def as_mesh(value: Any, faces: Any | None = None) -> Mesh:
    """A `Mesh` from a mesh object (a `Mesh`, a `trimesh.Trimesh`, anything
    with `vertices` and `faces`) or from vertices and faces."""
    if isinstance(value, Mesh) and faces is None:
        return value
    if faces is None and _arrays.mesh_parts(value) is not None and hasattr(value, "visual"):
        return Mesh.from_trimesh(value)
    vertices, faces = _arrays.mesh_arrays(value, faces)
    return Mesh(vertices, faces)


def _path(path: Any) -> str:
    try:
        text = os.fspath(path)
    except TypeError:
        raise ValueError(f"path: expected a str or os.PathLike, got {path!r}") from None
    if not isinstance(text, str):
        raise ValueError(f"path: expected a text path, got {path!r}")
    return text


def load_mesh(path: str | os.PathLike[str]) -> Mesh:
    """Load an `.obj` or `.ply` file.

    Raises:
        FileNotFoundError: the file does not exist.
        ValueError: the file is malformed (the message names the file and line)
            or its suffix is neither `.obj` nor `.ply`.
    """
    vertices, faces, normals, uvs, uv_faces = _core.load_mesh(_path(path))
    return Mesh(vertices, faces, normals, uvs, uv_faces)


def save_mesh(
    path: str | os.PathLike[str],
    mesh_or_vertices: Mesh | Any,
    faces: Any | None = None,
    *,
    binary: bool = True,
) -> None:
    """Write a mesh as `.obj` or `.ply` (by suffix).

    Call as `save_mesh(path, mesh)` (a `Mesh` or a `trimesh.Trimesh`) or
    `save_mesh(path, vertices, faces)`.
    `binary` selects binary little-endian PLY (default) or ascii; OBJ is
    always text. PLY stores texture coordinates per vertex only, so a mesh
    whose UVs have seams is written to PLY without them (with a warning).
    The file is written under a temporary name and renamed into place.
    """
    mesh = as_mesh(mesh_or_vertices, faces)
    uvs, uv_faces = mesh.uvs, mesh.uv_faces
    if (
        uvs is not None
        and _path(path).lower().endswith(".ply")
        and uv_faces is not None
        and not (len(uvs) == mesh.num_vertices and np.array_equal(uv_faces, mesh.faces))
    ):
        logger.warning("%s: PLY has no per-corner texture coordinates; UVs not written", path)
        uvs, uv_faces = None, None
    _core.save_mesh(_path(path), mesh.vertices, mesh.faces, mesh.normals, uvs, uv_faces, binary)
