"""One synthetic sample: a subject in an outfit (a lower and/or an upper
garment, each in a size), draped, checked, and turned into the arrays of
the dataset format."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer.body import REGIONS, BodyModel
from sizer.data.synth.drape import FAST, DrapeResult, DrapeSettings, drape, panel_rest
from sizer.data.synth.grading import scale_factors
from sizer.data.synth.scan import scan_like
from sizer.garments import GarmentTemplate, garment_vertices, template
from sizer.geometry import MeshBVH, surface_area, vertex_normals

__all__ = ["GarmentStats", "Outfit", "dress", "personal_details", "subject"]

START_OFFSET = 0.006  # m out along the normals (docs/dataset.md, generator v1)
WAISTBAND = 0.05  # m below the waist loop
WAISTBAND_GIRTH = 0.92  # of the body-fitted girth
WAISTBAND_STIFFNESS = 5.0
LAYER_GAP = 0.004  # m: an upper garment starts this far outside the lower one


@dataclass(frozen=True)
class Outfit:
    """What to make: a subject (shape, pose) wearing up to two garments."""

    subject: str
    betas: NDArray[np.float64]
    pose: NDArray[np.float64]
    garments: dict[str, str]  # class -> size; at most one upper and one lower
    detail_seed: int
    # Generator v2: draws each garment's design and cloth (the same for every
    # size of an outfit); None keeps the regular design and default cloth.
    variation_seed: int | None = None


@dataclass
class GarmentStats:
    """Measured on one draped garment."""

    garment_class: str
    size: str
    girth_scale: float
    length_scale: float
    rest_area: float  # m², the graded rest (panel) area
    area: float  # m², draped
    mean_gap: float  # m, mean signed distance of its vertices to the body
    inside_before_fix: float  # share of vertices that ended inside the body
    fixed: int  # vertices moved back outside
    max_stretch: float  # longest edge over its rest length
    p99_stretch: float
    frames: int
    settled: bool
    # Wall time is kept out of the sample files (they must be the same bytes
    # for the same seed); the generator logs it to timings.jsonl instead.
    seconds: float = field(default=0.0, compare=False)
    history: list[float] = field(default_factory=list)


def _segment_directions(
    body: BodyModel, tpl: GarmentTemplate, joints: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Per garment vertex, the direction "along" its body segment: up for
    torso joints, the bone direction for limb joints, blended by the
    template's skinning weights."""
    names = body.joint_names
    parents = body.parents.cpu().numpy()
    pelvis, neck = joints[names.index("pelvis")], joints[names.index("neck")]
    up = (neck - pelvis) / np.linalg.norm(neck - pelvis)
    directions = np.tile(up, (len(names), 1))
    limbs = ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")
    for joint, name in enumerate(names):
        if name.split("_")[-1] in limbs:
            children = np.flatnonzero(parents == joint)
            if len(children):
                bone = joints[children[0]] - joints[joint]
                # "Along" has no sign, but blending needs one: point every
                # bone upwards like the torso, or they cancel at the joints.
                directions[joint] = bone / np.linalg.norm(bone) * (1.0 if bone @ up >= 0 else -1.0)
    blended = tpl.skinning_weights @ directions
    unit: NDArray[np.float64] = blended / np.maximum(
        np.linalg.norm(blended, axis=1, keepdims=True), 1e-12
    )
    return unit


def _loop_length(points: NDArray[np.float64], loop: NDArray[np.int64]) -> float:
    ring = points[loop]
    return float(np.linalg.norm(ring - np.roll(ring, -1, axis=0), axis=1).sum())


def _edges(faces: NDArray[np.int64]) -> NDArray[np.int64]:
    return np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])


def _drape_one(
    body: BodyModel,
    tpl: GarmentTemplate,
    size: str,
    betas: torch.Tensor,
    pose: torch.Tensor,
    joints: NDArray[np.float64],
    collider: tuple[NDArray[np.float32], NDArray[np.int32]],
    under: NDArray[np.float32] | None,
    under_faces: NDArray[np.int64] | None,
    settings: DrapeSettings,
) -> tuple[DrapeResult, NDArray[np.float64], GarmentStats]:
    with torch.no_grad():
        fitted = garment_vertices(body, tpl, betas, pose)[0].double().cpu().numpy()
    faces = tpl.faces
    # Girth is measured on the main loop: the waist of lower garments, the
    # hem of upper ones (a coat's mid-thigh hem is two loops, one per leg).
    main_loops = [
        loop
        for name, loop in tpl.boundaries.items()
        if name == ("waist" if tpl.layer == "lower" else "hem")
        or (tpl.layer == "upper" and name.endswith("_hem"))
    ]
    up = joints[body.joint_names.index("neck")] - joints[body.joint_names.index("pelvis")]
    up /= np.linalg.norm(up)
    heights = fitted @ up
    girth_scale, length_scale = scale_factors(
        tpl.name,
        size,
        sum(_loop_length(fitted, loop) for loop in main_loops),
        float(heights.max() - heights.min()),
    )
    girth = np.full(len(faces), girth_scale)
    stiffness = None
    if tpl.layer == "lower":
        # An elastic waistband holds lower garments up (docs/dataset.md).
        waist_height = float(heights[tpl.boundaries["waist"]].mean())
        band = heights[faces].mean(axis=1) > waist_height - WAISTBAND
        girth[band] = WAISTBAND_GIRTH
        stiffness = np.where(band, WAISTBAND_STIFFNESS, 1.0)
    directions = _segment_directions(body, tpl, joints)
    panel = panel_rest(fitted, faces, directions, girth, length_scale)
    own_normals = vertex_normals(fitted, faces)
    start = fitted + START_OFFSET * own_normals
    if under is not None and under_faces is not None:
        # Start outside the garment below wherever the two overlap, moving
        # along this garment's own normals (moving onto the closest points
        # would crush triangles where several vertices share one).
        hits = MeshBVH(under, under_faces).closest_points(start)
        normals = vertex_normals(under, under_faces)
        hit_normals = np.einsum("pk,pkc->pc", hits.barycentric, normals[under_faces[hits.face_ids]])
        depth = np.einsum("pc,pc->p", start - hits.points, hit_normals)
        close = (hits.distances < 0.03) & (depth < LAYER_GAP)
        start[close] += (LAYER_GAP - depth[close])[:, None] * own_normals[close]
    result = drape(
        collider[0], collider[1], start.astype(np.float32), faces, panel, stiffness, settings
    )
    draped = result.vertices.astype(np.float64)
    # Penetration check against the body: move any vertex inside back out.
    body_vertices = collider[0][: body.num_vertices]
    body_faces = body.faces.cpu().numpy().astype(np.int32)
    bvh = MeshBVH(body_vertices, body_faces)
    signed = bvh.signed_distances(draped)
    inside = signed < 0
    if inside.any():
        hits = bvh.closest_points(draped[inside])
        normals = vertex_normals(body_vertices, body_faces)
        hit_normals = np.einsum("pk,pkc->pc", hits.barycentric, normals[body_faces[hits.face_ids]])
        draped[inside] = hits.points + settings.particle_radius * hit_normals
    rest_edges = panel - np.roll(panel, -1, axis=1)  # (F, 3, 2): edges 0-1, 1-2, 2-0
    rest_lengths = np.linalg.norm(rest_edges, axis=2).T.ravel()  # ordered as _edges
    lengths = np.linalg.norm(draped[_edges(faces)[:, 0]] - draped[_edges(faces)[:, 1]], axis=1)
    stretch = lengths / np.maximum(rest_lengths, 1e-12)
    u, w = panel[:, 1] - panel[:, 0], panel[:, 2] - panel[:, 0]
    rest_area = float(0.5 * np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]).sum())
    stats = GarmentStats(
        garment_class=tpl.name,
        size=size,
        girth_scale=girth_scale,
        length_scale=length_scale,
        rest_area=rest_area,
        area=float(surface_area(draped, faces)),
        mean_gap=float(bvh.signed_distances(draped).mean()),
        inside_before_fix=float(inside.mean()),
        fixed=int(inside.sum()),
        max_stretch=float(stretch.max()),
        p99_stretch=float(np.percentile(stretch, 99)),
        frames=result.frames,
        settled=result.settled,
        seconds=result.seconds,
        history=result.history,
    )
    return result, draped, stats


def personal_details(
    body: BodyModel, vertices: NDArray[np.float64], seed: int
) -> NDArray[np.float64]:
    """Per-vertex offsets (V, 3) a subject has beyond the smooth body: hair
    on the top and back of the head (6-14 mm) and a little skin relief."""
    rng = np.random.default_rng(seed)
    faces = body.faces.cpu().numpy()
    normals = vertex_normals(vertices, faces).astype(np.float64)
    head = body.region_labels.cpu().numpy() == REGIONS.index("head")
    up = vertices[head].mean(axis=0) - vertices.mean(axis=0)
    up /= np.linalg.norm(up)
    heights = vertices @ up
    crown = vertices[head][np.argmax(heights[head])]
    thickness = rng.uniform(0.006, 0.014)
    falloff = np.exp(-np.sum((vertices - crown) ** 2, axis=1) / (2 * 0.07**2))
    scalp = head & (heights > crown @ up - 0.12)
    hair = thickness * falloff * scalp
    relief = np.zeros(len(vertices))
    for _ in range(8):
        centre = vertices[rng.integers(len(vertices))]
        relief += rng.uniform(-0.0015, 0.0015) * np.exp(
            -np.sum((vertices - centre) ** 2, axis=1) / (2 * 0.05**2)
        )
    offsets: NDArray[np.float64] = (hair + relief)[:, None] * normals
    return offsets


def _outermost(
    body_vertices: NDArray[np.float64],
    garments: list[tuple[GarmentTemplate, NDArray[np.float64]]],
) -> NDArray[np.float64]:
    """The single-mesh registration: each body vertex a garment covers moves
    to the closest point of the outermost garment covering it (upper over
    lower); the rest keep the skin."""
    registration = body_vertices.copy()
    for tpl, draped in sorted(garments, key=lambda item: item[0].layer == "upper"):
        covered = tpl.covered_body_vertices
        hits = MeshBVH(draped, tpl.faces).closest_points(body_vertices[covered])
        registration[covered] = hits.points
    return registration


def subject(
    body: BodyModel, outfit: Outfit
) -> tuple[torch.Tensor, torch.Tensor, NDArray[np.float64], NDArray[np.float64], NDArray[np.int32]]:
    """Check an outfit against its body model and pose the subject's smooth
    body: (betas (1, S), pose (1, J, 3)) as tensors, vertices (V, 3) and
    joints (J, 3) as float64 arrays, faces (F, 3) int32.

    Raises:
        ValueError: two garments of one layer, or a body model whose region
            labels have no head (personal detail needs it).
    """
    if not (body.region_labels == REGIONS.index("head")).any():
        raise ValueError(
            f"body model {body.data.name!r}: no vertex is labelled 'head'; the generator "
            "needs region labels (give the model a `region_labels` array)"
        )
    layers = [template(name, body).layer for name in outfit.garments]
    if len(layers) != len(set(layers)):
        raise ValueError(
            f"outfit {sorted(outfit.garments)}: at most one upper and one lower garment"
        )
    betas = torch.tensor(outfit.betas[None], dtype=body.template.dtype)
    pose = torch.tensor(outfit.pose[None], dtype=body.template.dtype)
    with torch.no_grad():
        smooth = body(betas, pose)
    vertices = smooth.vertices[0].double().cpu().numpy()
    joints = smooth.joints[0].double().cpu().numpy()
    faces = body.faces.cpu().numpy().astype(np.int32)
    return betas, pose, vertices, joints, faces


def dress(
    body: BodyModel, outfit: Outfit, settings: DrapeSettings = FAST, scan: bool = False
) -> tuple[dict[str, NDArray[Any]], list[GarmentStats]]:
    """Drape the outfit on the subject (lower garment first, then the upper
    one over the body and the lower garment) and build the sample arrays;
    with `scan`, also a scan-like mesh of the clothed surface.

    Raises:
        ValueError: an outfit with two garments of one layer, or a body
            model whose region labels have no head (personal detail needs it).
    """
    betas, pose, vertices, joints, faces = subject(body, outfit)
    order = sorted(
        outfit.garments.items(), key=lambda item: template(item[0], body).layer == "upper"
    )
    collider_vertices, collider_faces = vertices.astype(np.float32), faces
    draped_garments: list[tuple[GarmentTemplate, NDArray[np.float64]]] = []
    stats = []
    under = under_faces = None
    for garment_class, size in order:
        tpl = template(garment_class, body)
        _, draped, garment_stats = _drape_one(
            body,
            tpl,
            size,
            betas,
            pose,
            joints,
            (collider_vertices, collider_faces),
            under,
            under_faces,
            settings,
        )
        stats.append(garment_stats)
        draped_garments.append((tpl, draped))
        # What comes next collides with the body and this garment.
        under, under_faces = draped.astype(np.float32), tpl.faces
        collider_faces = np.concatenate(
            [collider_faces, tpl.faces.astype(np.int32) + len(collider_vertices)]
        )
        collider_vertices = np.concatenate([collider_vertices, under])
    details = personal_details(body, vertices, outfit.detail_seed)
    with torch.no_grad():
        detailed = body(betas, pose, offsets=torch.tensor(details[None], dtype=body.template.dtype))
    body_under = detailed.vertices[0].double().cpu().numpy()
    arrays: dict[str, NDArray[Any]] = {
        "registration": _outermost(body_under, draped_garments).astype(np.float32),
        "body": body_under.astype(np.float32),
        "betas": outfit.betas.astype(np.float64),
        "pose": outfit.pose.astype(np.float64),
        "trans": np.zeros(3),
        "stats": np.array(
            json.dumps([{k: v for k, v in asdict(s).items() if k != "seconds"} for s in stats])
        ),
    }
    for tpl, draped in draped_garments:
        arrays[f"garment/{tpl.name}"] = draped.astype(np.float32)
    if scan:
        arrays["scan/vertices"], arrays["scan/faces"] = scan_like(
            arrays["registration"], faces, seed=outfit.detail_seed + 1
        )
    return arrays, stats
