"""Closest points on a prepared scan, with the normals there: over its BVH
(a mesh) or its k-d tree (a point cloud), built once per scan and shared by
the body fit and the offsets."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sizer.geometry import MeshBVH, PointTree, face_normals
from sizer.registration.scan import PreparedScan

__all__ = ["ScanSurface"]


class ScanSurface:
    """Closest points on the scan: over its BVH (a mesh) or its k-d tree
    (a point cloud), with the normals there."""

    def __init__(self, scan: PreparedScan) -> None:
        self.scan = scan
        self.normals = scan.normals
        if scan.faces is not None:
            self.bvh: MeshBVH | None = MeshBVH(scan.vertices, scan.faces)
            self.face_normals = face_normals(scan.vertices, scan.faces)
            self.tree: PointTree | None = None
        else:
            self.bvh = None
            self.tree = PointTree(scan.samples)

    def facing_out_of(self, body_vertices: NDArray[np.float32], faces: NDArray[np.int32]) -> None:
        """Turn the scan's normals (their sign untrusted) to point out of
        `body_vertices` (V, 3), a body fitted inside it: the normal of each
        scan face or sample is flipped where it disagrees with the body's at
        the closest point. A body vertex on the side away from a one-sided
        cloud then no longer matches the cloud's front, whose normal points
        the other way (with unsigned normals the back of the body collapsed
        onto the front)."""
        body_bvh = MeshBVH(body_vertices, faces)
        body_normals = face_normals(body_vertices, faces)
        if self.bvh is not None:
            assert self.scan.faces is not None
            centres = self.scan.vertices[self.scan.faces].mean(axis=1)
            found = body_bvh.closest_points(centres)
            agree = np.einsum("fc,fc->f", self.face_normals, body_normals[found.face_ids])
            self.face_normals = np.where(
                (agree < 0)[:, None], -self.face_normals, self.face_normals
            )
        else:
            found = body_bvh.closest_points(self.scan.samples)
            agree = np.einsum("sc,sc->s", self.normals, body_normals[found.face_ids])
            self.normals = np.where((agree < 0)[:, None], -self.normals, self.normals)

    def closest(
        self, points: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]:
        """(closest points (P, 3), distances (P,), normals there (P, 3))."""
        if self.bvh is not None:
            found = self.bvh.closest_points(points)
            return found.points, found.distances, self.face_normals[found.face_ids]
        assert self.tree is not None
        near = self.tree.nearest(points, 1)
        index = near.indices[:, 0]
        return self.scan.samples[index], near.distances[:, 0], self.normals[index]

    def signed(self, points: NDArray[np.float32]) -> NDArray[np.float32] | None:
        """Signed distances (negative inside), or None for a point cloud."""
        return None if self.bvh is None else self.bvh.signed_distances(points)
