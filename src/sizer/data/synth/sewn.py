"""One sample of generator v2: a subject in an outfit of garments sewn from
their size tables' patterns, draped, checked, registered into the class
templates (SMPL+G) and turned into the arrays of the dataset format.

Per garment, lower first: the pattern of its size (`sizer.patterns`),
placed round the body and sewn into one mesh, pushed clear of whatever it
will lie on (the body, and the lower garment for the upper one), closed
and settled (`sizer.data.synth.sewing`); the few vertices still inside
the body step out to its nearest point (`step_out`: each moves no more
than its depth). The draped mesh is kept (`raw/<class>/...`)
and registered into the class template (`garment/<class>`), so networks
keep fixed connectivity.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer.body import REGIONS, BodyModel
from sizer.data.store import on_grid
from sizer.data.synth.fabric import draw_cloth, with_cloth
from sizer.data.synth.outfit import Outfit, personal_details, subject
from sizer.data.synth.scan import scan_like
from sizer.data.synth.sewing import (
    SEWING,
    Guide,
    SewingSettings,
    push_out,
    simulate_sewing,
    step_out,
)
from sizer.fit import garment_fit
from sizer.garments import GARMENT_CLASSES, GarmentTemplate, garment_vertices, template
from sizer.garments.template import template_fingerprint
from sizer.geometry import MeshBVH, surface_area, vertex_normals
from sizer.patterns import PatternMesh, sew
from sizer.patterns.design import REGULAR, draw
from sizer.patterns.placement import BodyPlacement, place
from sizer.patterns.programs import leg_length_for, pattern

__all__ = [
    "SewnGarmentStats",
    "covered_by",
    "dress_sewn",
    "register_to_template",
    "registration_stamp",
]

WAISTBAND = 0.04  # m: the top of a lower garment is a waistband this deep
WAISTBAND_STIFFNESS = 5.0
# A top's start vertex pushed along its normal for more than this many
# times the distance it had to clear steps to the body's nearest point
# instead: of a start's 1,000-2,700 pushed vertices 90 % travel under 1.3
# times it, the 10-50 past 3 times (up to 100 times) were inside an arm or
# a thigh. Not for trousers: between the legs the nearest point caught
# three of tiny's nine pants (3.4-4.0x) that draped clean without it.
START_OVERSHOOT = 3.0
LAYER_CLEARANCE = 0.006  # m: an upper garment starts this far outside the lower one
LAYER_REACH = 0.03  # m: ... where it starts within this of the lower one
REGISTRATION_ROUNDS = (16.0, 4.0, 1.0, 0.25)  # smoothness weight of each round
REGISTRATION_ITERATIONS = 3  # fits per round, each with fresh closest points
# A hood is sewn up round the head, then its top (above this share of its
# height) is pushed back over the head by this angle about the neck.
HOOD_TOP = 0.7
HOOD_TURN = np.radians(175.0)
HOOD_PIVOT_BEHIND = 0.07  # m behind the neck joint
# ... drawing in to this share of its distance from the axis: turned at
# full reach, the hood's top hung too far down the back for its front to
# follow round the neck, and the hood stayed stretched (p99 edge 1.75x).
HOOD_REACH = 0.6


@dataclass
class SewnGarmentStats:
    """Measured on one sewn and draped garment (SI units; fit in cm/mm).

    The fields v1 and v2 share (class, size, areas, mean gap, penetration,
    stretch, frames, settled) mean the same in both.
    """

    garment_class: str
    size: str
    measurements: dict[str, float]  # the pattern's, m (size table and design)
    design: dict[str, Any]  # `sizer.patterns.design.Design` as a dict
    cloth: dict[str, Any] | None  # the drawn cloth, None for the default settings
    rest_area: float
    area: float
    mean_gap: float  # m, mean signed distance to the body
    inside_before_fix: float
    fixed: int
    max_stretch: float
    p99_stretch: float
    frames: int
    settled: bool
    p99_speed: float  # m/s at the last frame
    closing_steps: int
    pushed_at_start: int
    fit: dict[str, Any]
    registration_to_drape: float  # m, mean: template vertices to the drape
    drape_to_registration: float  # m, mean: drape vertices to the registered template
    drape_vertices: int
    # Steps a hood was pushed back before it was let go (None: no hood);
    # fewer than the guide's steps when the push blew up and was undone.
    guided_steps: int | None = None
    # How `garment/<class>` was registered (`registration_stamp`).
    registered: dict[str, Any] = field(default_factory=dict)
    # Wall time stays out of the sample files (same seed, same bytes).
    seconds: dict[str, float] = field(default_factory=dict, compare=False)


def _edges(faces: NDArray[np.integer[Any]]) -> NDArray[np.int64]:
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    unique: NDArray[np.int64] = np.unique(np.sort(edges, axis=1), axis=0)
    return unique


def register_to_template(
    start: NDArray[np.floating[Any]],
    faces: NDArray[np.integer[Any]],
    drape_vertices: NDArray[np.floating[Any]],
    drape_faces: NDArray[np.integer[Any]],
    rounds: tuple[float, ...] = REGISTRATION_ROUNDS,
    iterations: int = REGISTRATION_ITERATIONS,
) -> tuple[NDArray[np.float64], float, float]:
    """Fit a template mesh (`start`, (m, 3), fitted to the body) onto a
    draped garment, both ways: every template vertex is pulled to its
    closest point on the drape and every drape vertex pulls the closest
    point of the template (through its face's barycentric weights) to
    itself, while a graph Laplacian keeps the displacement from `start`
    smooth (one weight per round, `iterations` fits per round with fresh
    closest points); the result is projected onto the drape.

    The pulls from the drape carry the template's boundary out to a longer
    sleeve, hem or waistband, which closest points from the template alone
    never reach (a template vertex at a short template's hem finds its
    nearest drape point beside it, not at the drape's hem).

    Returns the registered vertices and the mean distances template ->
    drape (before the projection: how far the template had to be pulled
    apart from it) and drape -> registered template (cloth the template
    does not reach).
    """
    from scipy.sparse import coo_matrix, diags, identity
    from scipy.sparse.linalg import cg

    start = np.asarray(start, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    drape_vertices = np.asarray(drape_vertices, dtype=np.float64)
    count, drape_count = len(start), len(drape_vertices)
    edges = _edges(faces)
    adjacency = coo_matrix(
        (np.ones(2 * len(edges)), (edges.ravel(), edges[:, ::-1].ravel())), shape=(count, count)
    ).tocsr()
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    laplacian = identity(count) - diags(1.0 / np.maximum(degree, 1)) @ adjacency
    smoothness = (laplacian.T @ laplacian).tocsr()
    anchored = smoothness @ start
    # Both data terms count per vertex of their mesh; scaled so that each
    # mesh weighs the same in all whatever its resolution.
    drape_share = count / drape_count
    drape = MeshBVH(drape_vertices, drape_faces)
    current = start.copy()
    rows = np.repeat(np.arange(drape_count), 3)
    for weight in rounds:
        for _ in range(iterations):
            targets = drape.closest_points(current).points.astype(np.float64)
            back = MeshBVH(current, faces).closest_points(drape_vertices)
            pull = coo_matrix(
                (
                    back.barycentric.astype(np.float64).ravel(),
                    (rows, faces[back.face_ids].ravel()),
                ),
                shape=(drape_count, count),
            ).tocsr()
            system = identity(count) + drape_share * (pull.T @ pull) + weight * smoothness
            right = targets + drape_share * (pull.T @ drape_vertices) + weight * anchored
            # Conjugate gradients from the last fit (a few dozen iterations
            # to 1e-10; an LU factorisation per fit was most of the time).
            jacobi = diags(1.0 / system.diagonal())
            current = np.stack(
                [
                    cg(system, right[:, axis], x0=current[:, axis], rtol=1e-10, M=jacobi)[0]
                    for axis in range(3)
                ],
                axis=1,
            )
    landed = drape.closest_points(current)
    to_drape = float(landed.distances.mean())
    registered = landed.points.astype(np.float64)
    back_distances = MeshBVH(registered, faces).closest_points(drape_vertices).distances
    return registered, to_drape, float(back_distances.mean())


def registration_stamp(tpl: GarmentTemplate) -> dict[str, Any]:
    """How a garment is registered into `tpl` now: the rounds, the fits
    per round and the template's fingerprint (stored in each garment's
    stats, so `sizer data register` redoes only what is out of date)."""
    return {
        "rounds": list(REGISTRATION_ROUNDS),
        "iterations": REGISTRATION_ITERATIONS,
        "template": template_fingerprint(tpl),
    }


def covered_by(
    body_vertices: NDArray[np.floating[Any]],
    body_faces: NDArray[np.integer[Any]],
    garment_vertices: NDArray[np.floating[Any]],
    garment_faces: NDArray[np.integer[Any]],
    candidates: NDArray[np.bool_],
    reach: float = 0.1,
    smoothing: int = 10,
) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Which body vertices (V,) a garment covers, and where each lands on
    it (V, 3).

    A candidate vertex is covered when its closest garment point is within
    `reach` and lies out along the skin's normal (within 45°), so a forearm
    beside a short sleeve's cuff is not covered. Closest points of a loose
    garment jump between neighbouring skin vertices, so the offsets to them
    are smoothed over the covered skin before landing on the garment.
    """
    body_vertices = np.asarray(body_vertices, dtype=np.float64)
    body_faces = np.asarray(body_faces, dtype=np.int64)
    garment = MeshBVH(garment_vertices, garment_faces)
    hits = garment.closest_points(body_vertices)
    normals = vertex_normals(body_vertices, body_faces).astype(np.float64)
    offset = hits.points.astype(np.float64) - body_vertices
    distance = np.linalg.norm(offset, axis=1)
    along = np.einsum("vc,vc->v", offset, normals)
    covered = candidates & (distance < reach) & (along > np.cos(np.pi / 4) * distance)
    edges = _edges(body_faces)
    edges = edges[covered[edges[:, 0]] & covered[edges[:, 1]]]
    for _ in range(smoothing):
        total = offset.copy()
        np.add.at(total, edges[:, 0], offset[edges[:, 1]])
        np.add.at(total, edges[:, 1], offset[edges[:, 0]])
        count = 1.0 + np.bincount(edges.ravel(), minlength=len(offset))
        offset = np.where(covered[:, None], total / count[:, None], offset)
    landed = garment.closest_points(body_vertices + offset).points.astype(np.float64)
    return covered, landed


def _repair(
    vertices: NDArray[np.float64],
    body_vertices: NDArray[np.float32],
    body_faces: NDArray[np.int32],
    radius: float,
) -> tuple[NDArray[np.float64], float, int]:
    """Vertices the drape left inside the body stepped out to its surface
    (`step_out`); returns them, the share that was inside and how many
    moved."""
    repaired, inside = step_out(vertices, body_vertices, body_faces, radius)
    return repaired, float(inside.mean()), int(inside.sum())


def _hood_down(
    sewn: PatternMesh, measurements: dict[str, float], placement: BodyPlacement
) -> Guide | None:
    """How to push a hood sewn up round the head back behind the neck, as
    a wearer does: its top turned about a lateral axis behind the neck
    joint, backwards and down (None for a garment without a hood)."""
    hood = [i for i, name in enumerate(sewn.panel_names) if name.startswith("hood")]
    if not hood:
        return None
    top_faces = np.isin(sewn.face_panels, hood)[:, None] & (
        sewn.rest[..., 1] > HOOD_TOP * measurements["hood_height"]
    )  # (F, 3): corners high on the hood
    guided = np.unique(sewn.faces[top_faces])
    up, right, forward = placement.up, placement.right, placement.forward
    # Turning `up` towards the back is a positive turn about this axis.
    axis = right if np.cross(right, up) @ forward < 0 else -right
    pivot = placement.joints["neck"] - HOOD_PIVOT_BEHIND * forward
    return Guide(guided.astype(np.int64), pivot, axis, float(HOOD_TURN), reach=HOOD_REACH)


def _stretch(vertices: NDArray[np.float64], sewn: PatternMesh) -> tuple[float, float]:
    rest_edges = sewn.rest - np.roll(sewn.rest, -1, axis=1)  # (F, 3, 2): 0-1, 1-2, 2-0
    rest = np.linalg.norm(rest_edges, axis=2).ravel()
    corners = vertices[sewn.faces]
    draped = np.linalg.norm(corners - np.roll(corners, -1, axis=1), axis=2).ravel()
    ratio = draped / np.maximum(rest, 1e-12)
    return float(ratio.max()), float(np.percentile(ratio, 99))


def _drape_garment(
    body: BodyModel,
    placement: BodyPlacement,
    tpl: GarmentTemplate,
    size: str,
    fitted: NDArray[np.float64],
    collider: tuple[NDArray[np.float32], NDArray[np.int32]],
    under: tuple[NDArray[np.float32], NDArray[np.int32]] | None,
    settings: SewingSettings,
    device: str,
    variation_seed: int | None = None,
) -> tuple[NDArray[np.float64], PatternMesh, NDArray[np.float64], SewnGarmentStats]:
    seconds: dict[str, float] = {}
    started = time.perf_counter()
    design, cloth = REGULAR, None
    if variation_seed is not None:
        rng = np.random.default_rng([variation_seed, GARMENT_CLASSES.index(tpl.name)])
        design, cloth = draw(tpl.name, rng), draw_cloth(tpl.name, rng)
        settings = with_cloth(settings, cloth)
    if tpl.name == "pants":
        design = replace(design, leg=leg_length_for(placement.measurements.inseam, size))
    drafted = pattern(tpl.name, size, design)
    sewn = sew(drafted, place(drafted, placement), settings.spacing)
    body_vertices = placement.vertices.astype(np.float32)
    body_faces = placement.faces.astype(np.int32)
    start, pushed = push_out(
        sewn.vertices,
        sewn.faces,
        body_vertices,
        body_faces,
        settings.start_clearance,
        overshoot=START_OVERSHOOT if tpl.layer == "upper" else None,
    )
    if under is not None:
        start, over = push_out(
            start, sewn.faces, under[0], under[1], LAYER_CLEARANCE, reach=LAYER_REACH
        )
        pushed += over
    top = sewn.rest[..., 1].max()
    stiffness, held = None, None
    if tpl.layer == "lower":
        # The waistband: held while the seams close, stiffer after.
        band = sewn.rest[..., 1].mean(axis=1) > top - WAISTBAND
        stiffness = np.where(band, WAISTBAND_STIFFNESS, 1.0)
        waist = [loop for name, loop in sewn.openings.items() if name.endswith(".waist")]
        held = np.unique(np.concatenate(waist))
    guide = _hood_down(sewn, drafted.meta, placement)
    seconds["sewing"] = time.perf_counter() - started
    result = simulate_sewing(
        collider[0],
        collider[1],
        start,
        sewn.faces,
        sewn.rest,
        stiffness,
        held,
        settings,
        device=device,
        guide=guide,
    )
    seconds["scene"] = result.scene_seconds
    seconds["closing"], seconds["settling"] = result.closing_seconds, result.settle_seconds
    started = time.perf_counter()
    draped, inside, fixed = _repair(
        result.vertices.astype(np.float64),
        body_vertices,
        body_faces,
        settings.particle_radius,
    )
    registered, to_drape, from_drape = register_to_template(fitted, tpl.faces, draped, sewn.faces)
    seconds["registration"] = time.perf_counter() - started
    j = placement.joints
    # Sleeves, cuffs and a hood cross the torso's girth planes in the A-pose.
    limbs = ("sleeve", "cuff", "hood")
    torso = np.array([not name.startswith(limbs) for name in sewn.panel_names])[sewn.face_panels]
    fit = garment_fit(
        draped,
        sewn.faces,
        placement.vertices,
        placement.faces,
        placement.measurements,
        (j["left_knee"], j["right_knee"]),
        (j["left_ankle"], j["right_ankle"]),
        torso,
    )
    max_stretch, p99_stretch = _stretch(draped, sewn)
    signed = MeshBVH(body_vertices, body_faces).signed_distances(draped)
    stats = SewnGarmentStats(
        garment_class=tpl.name,
        size=size,
        measurements={k: round(v, 4) for k, v in drafted.meta.items()},
        design=asdict(design),
        cloth=None if cloth is None else asdict(cloth),
        rest_area=sewn.rest_area,
        area=float(surface_area(draped, sewn.faces)),
        mean_gap=float(signed.mean()),
        inside_before_fix=inside,
        fixed=fixed,
        max_stretch=max_stretch,
        p99_stretch=p99_stretch,
        frames=result.settle_frames,
        closing_steps=result.closing_steps,
        settled=result.settled,
        p99_speed=result.p99_speed,
        pushed_at_start=pushed,
        fit=fit.as_dict(),
        registration_to_drape=to_drape,
        drape_to_registration=from_drape,
        drape_vertices=len(draped),
        guided_steps=None if guide is None else result.guide_steps,
        registered=registration_stamp(tpl),
        seconds=seconds,
    )
    return draped, sewn, registered, stats


def dress_sewn(
    body: BodyModel,
    outfit: Outfit,
    settings: SewingSettings = SEWING,
    scan: bool = False,
    device: str = "cpu",
) -> tuple[dict[str, NDArray[Any]], list[SewnGarmentStats]]:
    """Sew and drape the outfit on the subject (lower garment first, then
    the upper one over the body and the lower garment) and build the
    sample arrays; with `scan`, also a scan-like mesh of the clothed
    surface.

    Raises:
        ValueError: an outfit with two garments of one layer, a body model
            without head labels, or a class with no garment program yet.
    """
    betas, pose, vertices, joints, faces = subject(body, outfit)
    templates = {name: template(name, body) for name in outfit.garments}
    placement = BodyPlacement.of(vertices, faces, joints, body.joint_names, body.region_labels)
    collider_vertices, collider_faces = vertices.astype(np.float32), faces
    order = sorted(outfit.garments, key=lambda name: templates[name].layer == "upper")
    draped_garments: list[tuple[GarmentTemplate, NDArray[np.float64], NDArray[np.int64]]] = []
    arrays: dict[str, NDArray[Any]] = {}
    stats = []
    under: tuple[NDArray[np.float32], NDArray[np.int32]] | None = None
    for name in order:
        tpl = templates[name]
        with torch.no_grad():
            fitted = garment_vertices(body, tpl, betas, pose)[0].double().cpu().numpy()
        draped, sewn, registered, garment_stats = _drape_garment(
            body,
            placement,
            tpl,
            outfit.garments[name],
            fitted,
            (collider_vertices, collider_faces),
            under,
            settings,
            device,
            outfit.variation_seed,
        )
        stats.append(garment_stats)
        draped_garments.append((tpl, draped, sewn.faces))
        arrays[f"garment/{name}"] = registered.astype(np.float32)
        arrays[f"raw/{name}/vertices"] = draped.astype(np.float32)
        arrays[f"raw/{name}/faces"] = sewn.faces.astype(np.int32)
        # What comes next lies on the body and this garment.
        collider_faces = np.concatenate(
            [collider_faces, sewn.faces.astype(np.int32) + len(collider_vertices)]
        )
        collider_vertices = np.concatenate([collider_vertices, draped.astype(np.float32)])
        under = (draped.astype(np.float32), sewn.faces.astype(np.int32))
    details = personal_details(body, vertices, outfit.detail_seed)
    with torch.no_grad():
        detailed = body(betas, pose, offsets=torch.tensor(details[None], dtype=body.template.dtype))
    body_under = detailed.vertices[0].double().cpu().numpy()
    registration = body_under.copy()
    # Hands, feet and the head are never under these garments; the
    # templates' own cut-outs always are. Outermost layer wins: the upper
    # garment comes last.
    labels = body.region_labels.cpu().numpy()
    bare = np.isin(labels, [REGIONS.index(name) for name in ("head", "hand", "foot")])
    for tpl, draped, garment_faces in draped_garments:
        covered, points = covered_by(
            body_under, faces.astype(np.int64), draped, garment_faces, ~bare
        )
        covered[tpl.covered_body_vertices] = True
        registration[covered] = points[covered]
    arrays.update(
        {
            "registration": registration.astype(np.float32),
            "body": body_under.astype(np.float32),
            "betas": outfit.betas.astype(np.float64),
            "pose": outfit.pose.astype(np.float64),
            "trans": np.zeros(3),
            "stats": np.array(
                json.dumps([{k: v for k, v in asdict(s).items() if k != "seconds"} for s in stats])
            ),
        }
    )
    # Every position on the dataset's grid (0.1 mm), before the scan is made
    # of the registration: a pack then stores the sample exactly.
    for key in arrays:
        if (
            key in ("registration", "body")
            or key.startswith("garment/")
            or key.endswith("/vertices")
        ):
            arrays[key] = on_grid(arrays[key])
    if scan:
        arrays["scan/vertices"], arrays["scan/faces"] = scan_like(
            arrays["registration"], faces, seed=outfit.detail_seed + 1
        )
    return arrays, stats
