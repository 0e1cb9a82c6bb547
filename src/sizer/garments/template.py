"""SMPL+G garment templates (paper eq. 3) on any body model with SMPL's
joint names.

`template(name, body)` cuts the class from the body's rest surface (at
β = 0, zero pose), remeshes it to an even edge length and keeps, for every
garment vertex, its place on the body: a row of `body_weights` (barycentric
in one body triangle), so `T^g = body_weights · T(β, θ, 0)` for every β.
The skirt, which bridges the legs, adds a fixed `rest_offsets` from its
body points. Templates are built once per (class, body) and kept; for the
default body they ship precomputed (3-10 s each to build).
"""

from __future__ import annotations

import hashlib
import weakref
from collections.abc import Iterable
from dataclasses import dataclass
from importlib import resources
from typing import Literal

import numpy as np
import torch
from numpy.typing import NDArray

from sizer.body import BodyModel, BodyModelData
from sizer.garments.classes import GARMENT_CLASSES, GarmentSpec, spec
from sizer.garments.cut import cut_field, extract_positive
from sizer.garments.remesh import remesh
from sizer.garments.skirt import skirt_tube
from sizer.geometry import MeshBVH, geodesic_knn

__all__ = [
    "EDGE_LENGTH",
    "NEIGHBOURHOOD",
    "SHIPPED_TEMPLATES",
    "GarmentTemplate",
    "TemplateGeometry",
    "body_fingerprint",
    "build_geometry",
    "geometry_arrays",
    "template",
    "template_fingerprint",
    "visible_skin",
]

EDGE_LENGTH = 0.012  # m, the remeshing target: an even edge drapes without snagging
# Precomputed templates of the default body (training/build_templates.py).
SHIPPED_TEMPLATES = "default_templates.npz"
NEIGHBOURHOOD = 50  # |𝒩_i|, paper §4.5


@dataclass(frozen=True, eq=False)
class GarmentTemplate:
    """A garment class on a body.

    Attributes:
        name: the class.
        layer: "upper" or "lower".
        faces: (F, 3) int64 over the garment's m vertices.
        body_indices, body_barycentric: (m, 3) each: garment vertex i sits at
            `Σ_k body_barycentric[i, k] · body[body_indices[i, k]]`.
        rest_offsets: (m, 3) added to that point (zero but for the skirt).
        anchors: (m,) the largest-weight body vertex of each row.
        boundaries: named boundary loops (vertex ids in order along the
            loop): "neck", "hem", "waist", "left_cuff", "right_hem", ...
        skinning_weights: (m, J) interpolated from the body's.
        neighbourhoods: (m, K) the K body vertices geodesically nearest each
            anchor, anchor first (ParserNet's 𝒩_i).
        num_body_vertices: V of the body it was cut from.
    """

    name: str
    layer: Literal["upper", "lower"]
    faces: NDArray[np.int64]
    body_indices: NDArray[np.int64]
    body_barycentric: NDArray[np.float64]
    rest_offsets: NDArray[np.float64]
    anchors: NDArray[np.int64]
    boundaries: dict[str, NDArray[np.int64]]
    skinning_weights: NDArray[np.float64]
    neighbourhoods: NDArray[np.int64]
    num_body_vertices: int

    @property
    def num_vertices(self) -> int:
        return len(self.body_indices)

    def check_body(self, body: BodyModel) -> None:
        """ValueError naming both vertex counts unless `body` is the body
        model (by its vertex count) this template was cut from."""
        if self.num_body_vertices != body.num_vertices:
            raise ValueError(
                f"template {self.name!r} was cut from a body with {self.num_body_vertices} "
                f"vertices; this body has {body.num_vertices}"
            )

    @property
    def covered_body_vertices(self) -> NDArray[np.int64]:
        """The sorted body vertices the garment covers: those its cut-out
        (`body_weights`) uses."""
        return np.unique(self.body_indices[self.body_barycentric > 0]).astype(np.int64)

    @property
    def body_weights(self) -> torch.Tensor:
        """The sparse (m, V) map from body vertices to garment vertices,
        rows non-negative and summing to one (the paper's `I^g`, generalised)."""
        rows = np.repeat(np.arange(self.num_vertices), 3)
        indices = torch.tensor(np.stack([rows, self.body_indices.ravel()]))
        values = torch.tensor(self.body_barycentric.ravel())
        size = (self.num_vertices, self.num_body_vertices)
        return torch.sparse_coo_tensor(indices, values, size).coalesce()


_CACHE: weakref.WeakKeyDictionary[BodyModelData, dict[str, GarmentTemplate]] = (
    weakref.WeakKeyDictionary()
)


def template(name: str, body: BodyModel) -> GarmentTemplate:
    """The template of garment class `name` on `body`: read from the shipped
    templates for the default body, built on first use for any other."""
    if name not in GARMENT_CLASSES:
        raise ValueError(f"unknown garment class {name!r}; expected one of {list(GARMENT_CLASSES)}")
    built = _CACHE.setdefault(body.data, {})
    if name not in built:
        geometry = _shipped(name, body) or build_geometry(name, body)
        built[name] = _complete(name, geometry, body)
    return built[name]


def visible_skin(garment_classes: Iterable[str], body: BodyModel) -> NDArray[np.bool_]:
    """(V,) bool: the body vertices none of `garment_classes` covers (the
    body network's `skin`, and where the regressors' body is laid)."""
    covered = np.zeros(body.num_vertices, dtype=bool)
    for name in garment_classes:
        covered[template(name, body).covered_body_vertices] = True
    return ~covered


@dataclass(frozen=True)
class TemplateGeometry:
    """What cutting and remeshing decide; the rest of a template follows.

    Attributes:
        faces: (F, 3) int64.
        body_indices, body_barycentric: (m, 3) the body map.
        rest_offsets: (m, 3).
        boundaries: named loops.
    """

    faces: NDArray[np.int64]
    body_indices: NDArray[np.int64]
    body_barycentric: NDArray[np.float64]
    rest_offsets: NDArray[np.float64]
    boundaries: dict[str, NDArray[np.int64]]


def body_fingerprint(body: BodyModel) -> str:
    """Identifies a body's rest template and faces, to match shipped files."""
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(body.data.template, dtype=np.float32).tobytes())
    digest.update(np.ascontiguousarray(body.data.faces, dtype=np.int32).tobytes())
    return digest.hexdigest()[:16]


def template_fingerprint(template: GarmentTemplate) -> str:
    """Identifies a template's connectivity and its place on the body, so
    data registered into it can tell when it changed."""
    digest = hashlib.sha256(template.name.encode())
    for array, dtype in (
        (template.faces, np.int64),
        (template.body_indices, np.int64),
        (template.body_barycentric, np.float32),
        (template.rest_offsets, np.float32),
    ):
        digest.update(np.ascontiguousarray(array, dtype=dtype).tobytes())
    return digest.hexdigest()[:16]


def _shipped(name: str, body: BodyModel) -> TemplateGeometry | None:
    """The shipped geometry of `name` if it was built for this very body."""
    asset = resources.files("sizer.garments").joinpath("assets", SHIPPED_TEMPLATES)
    if not asset.is_file():
        return None
    with resources.as_file(asset) as path, np.load(path, allow_pickle=False) as archive:
        if str(archive["body"]) != body_fingerprint(body) or f"{name}/faces" not in archive:
            return None
        loop_names = [str(n) for n in archive[f"{name}/loop_names"]]
        loop_sizes = archive[f"{name}/loop_sizes"]
        loops = np.split(archive[f"{name}/loops"], np.cumsum(loop_sizes)[:-1])
        return TemplateGeometry(
            faces=archive[f"{name}/faces"].astype(np.int64),
            body_indices=archive[f"{name}/body_indices"].astype(np.int64),
            body_barycentric=archive[f"{name}/body_barycentric"].astype(np.float64),
            rest_offsets=archive[f"{name}/rest_offsets"].astype(np.float64),
            boundaries={
                n: loop.astype(np.int64) for n, loop in zip(loop_names, loops, strict=True)
            },
        )


def geometry_arrays(name: str, geometry: TemplateGeometry) -> dict[str, NDArray[np.generic]]:
    """`geometry` as the arrays a shipped templates file holds for `name`."""
    names = list(geometry.boundaries)
    return {
        f"{name}/faces": geometry.faces.astype(np.int32),
        f"{name}/body_indices": geometry.body_indices.astype(np.int32),
        f"{name}/body_barycentric": geometry.body_barycentric.astype(np.float32),
        f"{name}/rest_offsets": geometry.rest_offsets.astype(np.float32),
        f"{name}/loop_names": np.array(names),
        f"{name}/loop_sizes": np.array([len(geometry.boundaries[n]) for n in names]),
        f"{name}/loops": np.concatenate([geometry.boundaries[n] for n in names]).astype(np.int32),
    }


def _rest_body(body: BodyModel) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    with torch.no_grad():
        out = body()
    return out.vertices[0].double().cpu().numpy(), out.joints[0].double().cpu().numpy()


def build_geometry(name: str, body: BodyModel) -> TemplateGeometry:
    """Cut (or, for the skirt, build) class `name` on `body` and remesh it."""
    rules = spec(name)
    vertices, joints = _rest_body(body)
    faces = body.faces.cpu().numpy().astype(np.int64)
    weights = body.weights.double().cpu().numpy()
    names = body.joint_names
    if name == "skirt":
        points, garment_faces = _skirt(rules, vertices, faces, weights, joints, names)
        hits = MeshBVH(vertices, faces).closest_points(points)
        body_indices = faces[hits.face_ids]
        barycentric = hits.barycentric.astype(np.float64)
        rest_offsets = points - hits.points
        pelvis, neck = joints[names.index("pelvis")], joints[names.index("neck")]
        up = (neck - pelvis) / np.linalg.norm(neck - pelvis)
        boundaries = _tube_loops(_boundary_loops(garment_faces), points, up)
    else:
        surface = extract_positive(cut_field(rules, vertices, weights, joints, names), faces)
        cut_points = surface.body_map.apply(vertices)
        points, garment_faces, face_ids, barycentric = remesh(
            cut_points, surface.faces, vertices, faces, EDGE_LENGTH
        )
        body_indices = faces[face_ids]
        rest_offsets = np.zeros_like(points)
        boundaries = _name_loops(_boundary_loops(garment_faces), points, joints, names, rules)
    return TemplateGeometry(garment_faces, body_indices, barycentric, rest_offsets, boundaries)


def _complete(name: str, geometry: TemplateGeometry, body: BodyModel) -> GarmentTemplate:
    """Anchors, skinning weights and neighbourhoods for a template geometry."""
    vertices, _ = _rest_body(body)
    faces = body.faces.cpu().numpy().astype(np.int64)
    weights = body.weights.double().cpu().numpy()
    indices = geometry.body_indices
    # float32 closest points can leave a weight at -1e-8; rows must be convex.
    barycentric = np.clip(geometry.body_barycentric, 0.0, None)
    barycentric /= barycentric.sum(axis=1, keepdims=True)
    anchors = indices[np.arange(len(indices)), np.argmax(barycentric, axis=1)]
    if np.any(geometry.rest_offsets):
        points = np.einsum("mk,mkc->mc", barycentric, vertices[indices]) + geometry.rest_offsets
        skinning = _nearest_vertex_weights(points, vertices, weights)
    else:
        skinning = np.einsum("mk,mkj->mj", barycentric, weights[indices])
    return GarmentTemplate(
        name=name,
        layer=spec(name).layer,
        faces=geometry.faces,
        body_indices=indices,
        body_barycentric=barycentric,
        rest_offsets=geometry.rest_offsets,
        anchors=anchors,
        boundaries=geometry.boundaries,
        skinning_weights=skinning / skinning.sum(axis=1, keepdims=True),
        neighbourhoods=geodesic_knn(vertices, faces, anchors, NEIGHBOURHOOD).indices,
        num_body_vertices=len(vertices),
    )


def _skirt(
    rules: GarmentSpec,
    vertices: NDArray[np.float64],
    faces: NDArray[np.int64],
    weights: NDArray[np.float64],
    joints: NDArray[np.float64],
    names: tuple[str, ...],
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The skirt tube: from the waist loop of a lower-garment cut down to
    the hem height, clearing the legs there by 2 cm, flaring 10 %."""
    surface = extract_positive(cut_field(rules, vertices, weights, joints, names), faces)
    points = surface.body_map.apply(vertices)
    pelvis, neck = joints[names.index("pelvis")], joints[names.index("neck")]
    up = (neck - pelvis) / np.linalg.norm(neck - pelvis)
    loops = _boundary_loops(surface.faces)
    waist = max(loops, key=lambda loop: float(points[loop].mean(axis=0) @ up))
    waist_points = points[waist]
    hips = [joints[names.index(f"{side}_hip")] for side in ("left", "right")]
    knees = [joints[names.index(f"{side}_knee")] for side in ("left", "right")]
    ankles = [joints[names.index(f"{side}_ankle")] for side in ("left", "right")]
    leg = np.mean(
        [
            np.linalg.norm(k - h) + np.linalg.norm(a - k)
            for h, k, a in zip(hips, knees, ankles, strict=True)
        ]
    )
    hem_height = float(np.mean(hips, axis=0) @ up) - rules.leg * leg
    centre = waist_points.mean(axis=0)
    hem_drop = float(centre @ up) - hem_height
    near_hem = np.abs(vertices @ up - hem_height) < 0.02
    radial = vertices[near_hem] - centre
    radial -= (radial @ up)[:, None] * up
    clearance = float(np.linalg.norm(radial, axis=1).max()) + 0.02
    return skirt_tube(waist_points, up, hem_drop, clearance, flare=0.1, edge_length=EDGE_LENGTH)


def _nearest_vertex_weights(
    points: NDArray[np.float64],
    vertices: NDArray[np.float64],
    weights: NDArray[np.float64],
    count: int = 8,
) -> NDArray[np.float64]:
    """Skinning weights (m, J): inverse-distance blend of the `count` nearest
    body vertices' weights (searched among the body vertices within 10 cm of
    the points' bounding box)."""
    low, high = points.min(axis=0) - 0.1, points.max(axis=0) + 0.1
    candidates = np.flatnonzero(np.all((vertices >= low) & (vertices <= high), axis=1))
    near = vertices[candidates]
    # Squared distances by |a|² + |b|² - 2 a·b: one matrix product.
    squared = (points**2).sum(1)[:, None] + (near**2).sum(1)[None] - 2 * points @ near.T
    nearest = np.argpartition(squared, count, axis=1)[:, :count]
    distance = np.sqrt(np.maximum(np.take_along_axis(squared, nearest, axis=1), 0))
    inverse = 1.0 / np.maximum(distance, 1e-6)
    inverse /= inverse.sum(axis=1, keepdims=True)
    blended: NDArray[np.float64] = np.einsum("mk,mkj->mj", inverse, weights[candidates[nearest]])
    return blended


def _boundary_loops(faces: NDArray[np.int64]) -> list[NDArray[np.int64]]:
    """Boundary loops in the faces' orientation, each as ordered vertex ids."""
    directed = {}
    undirected: dict[tuple[int, int], int] = {}
    for a, b, c in faces.tolist():
        for u, v in ((a, b), (b, c), (c, a)):
            key = (min(u, v), max(u, v))
            undirected[key] = undirected.get(key, 0) + 1
            directed[(u, v)] = True
    following = {u: v for (u, v) in directed if undirected[(min(u, v), max(u, v))] == 1}
    loops = []
    while following:
        start, current = next(iter(following.items()))
        loop = [start]
        del following[start]
        while current != start and current in following:
            loop.append(current)
            current = following.pop(current)
        loops.append(np.asarray(loop, dtype=np.int64))
    return loops


def _name_loops(
    loops: list[NDArray[np.int64]],
    points: NDArray[np.float64],
    joints: NDArray[np.float64],
    names: tuple[str, ...],
    rules: GarmentSpec,
) -> dict[str, NDArray[np.int64]]:
    """Name each loop after the joint nearest its centre: neck, left/right
    cuff (arm joints; armhole when the class has no sleeves), left/right hem
    (leg joints), hem or waist (torso)."""
    named: dict[str, NDArray[np.int64]] = {}
    for loop in loops:
        centre = points[loop].mean(axis=0)
        joint = names[int(np.argmin(np.linalg.norm(joints - centre, axis=1)))]
        side = joint.split("_")[0] if joint.startswith(("left_", "right_")) else ""
        part = joint.removeprefix(f"{side}_") if side else joint
        if part in ("neck", "head"):
            label = "neck"
        elif part in ("shoulder", "elbow", "wrist", "hand", "collar"):
            label = f"{side}_{'armhole' if rules.sleeve < 0 else 'cuff'}"
        elif part in ("hip", "knee", "ankle", "foot"):
            label = f"{side}_hem"
        else:
            label = "hem" if rules.layer == "upper" else "waist"
        key, suffix = label, 2
        while key in named:
            key, suffix = f"{label}_{suffix}", suffix + 1
        named[key] = loop
    return named


def _tube_loops(
    loops: list[NDArray[np.int64]], points: NDArray[np.float64], up: NDArray[np.float64]
) -> dict[str, NDArray[np.int64]]:
    """A tube's two loops: the higher is the waist, the lower the hem."""
    top, bottom = sorted(loops, key=lambda loop: -float(points[loop].mean(axis=0) @ up))
    return {"waist": top, "hem": bottom}
