"""Geometry kernels on triangle meshes and point sets: closest points and
signed distance, nearest neighbours, components, measures, gather-sum and
mesh-graph geodesics (numpy in, numpy out, on the Rust core), rotations,
and the differentiable torch forms of normals and the Laplacian. Batched forms take
`(B, V, 3)` vertices sharing one `(F, 3)` face array."""

from sizer.geometry.closest import ClosestPoints, MeshBVH, closest_points, signed_distances
from sizer.geometry.differentiable import (
    laplacian_coordinates,
    torch_face_normals,
    torch_vertex_normals,
)
from sizer.geometry.gather import GatherSum, gather_sum, gather_sum_backward, torch_gather_sum
from sizer.geometry.graph import GeodesicNeighbours, geodesic_distances, geodesic_knn, mesh_edges
from sizer.geometry.measures import face_normals, surface_area, vertex_error, vertex_normals
from sizer.geometry.points import (
    Neighbours,
    PointTree,
    cloud_components,
    cloud_normals,
    mesh_components,
)
from sizer.geometry.rotations import (
    axis_angle_to_matrix,
    matrix_to_axis_angle,
    rotation_between,
    yaw_rotation,
)
from sizer.geometry.sections import girth, hull_perimeter, plane_section
from sizer.geometry.shapes import body_like, points_near_surface, sample_surface, uv_sphere

__all__ = [
    "ClosestPoints",
    "GatherSum",
    "GeodesicNeighbours",
    "MeshBVH",
    "Neighbours",
    "PointTree",
    "axis_angle_to_matrix",
    "body_like",
    "closest_points",
    "cloud_components",
    "cloud_normals",
    "face_normals",
    "gather_sum",
    "gather_sum_backward",
    "geodesic_distances",
    "geodesic_knn",
    "girth",
    "hull_perimeter",
    "laplacian_coordinates",
    "matrix_to_axis_angle",
    "mesh_components",
    "mesh_edges",
    "plane_section",
    "points_near_surface",
    "rotation_between",
    "sample_surface",
    "signed_distances",
    "surface_area",
    "torch_face_normals",
    "torch_gather_sum",
    "torch_vertex_normals",
    "uv_sphere",
    "vertex_error",
    "vertex_normals",
    "yaw_rotation",
]
