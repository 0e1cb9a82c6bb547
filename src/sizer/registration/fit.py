"""Pose and shape of the body model fitted to a prepared scan.

Three stages, each Adam over the model's parameters against robust
(Geman-McClure) point-to-surface distances both ways, correspondences
found anew every step with the Rust kernels and rejected when too far or
when the normals disagree:

1. **facing**: the body is tried in the A-pose turned to `yaws` headings
   about the up axis and in each other pose of `sizer.body.poses` at its
   best heading (`orient.rank_hypotheses`), each fitted briefly
   (rotation, translation, shape; the limbs held in the start pose); the
   best few go on, and the start that fits best is kept. A body seen from
   behind fits a chamfer almost as well as from the front (on one of the
   tiny preset's subjects the back won by 15 %), so the feet decide the
   side first: a standing person's feet reach forward of the shins (4-10
   cm on every capture tried), and only headings within 90° of that
   direction are tried.
2. **coarse**: rotation, translation, shape and the pose of the trunk,
   hips, shoulders and knees, under a strong pose prior.
3. **fine**: every joint, a weaker prior, tighter rejection.

Clothing: the scan's surface is the clothed one. The body is pulled onto
the scan only where it sticks out of it (signed distance, where the scan
is a mesh) and on skin regions (head, hands, forearms, feet); the scan is
pulled onto the body everywhere, robustly, so loose cloth draws the body
out only a little.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch
from numpy.typing import NDArray

from sizer.body import REGIONS, BodyModel
from sizer.body.poses import named_pose
from sizer.geometry import (
    MeshBVH,
    axis_angle_to_matrix,
    face_normals,
    matrix_to_axis_angle,
    vertex_normals,
    yaw_rotation,
)
from sizer.registration.orient import rank_hypotheses
from sizer.registration.scan import PreparedScan
from sizer.registration.starts import FOOT_BAND, choose_start, feet_forward
from sizer.registration.surface import ScanSurface

__all__ = [
    "FIT",
    "BodyFit",
    "FitSettings",
    "Progress",
    "fit_body",
    "fit_steps",
]

logger = logging.getLogger(__name__)

# Regions usually uncovered: the body is pulled onto the scan there even
# where it lies inside it.
SKIN = ("head", "hand", "lower_arm", "foot")
# After the facing search, a scan with more than NOT_A_PERSON of its points
# farther than FAR from the best body is not a person (or not one standing);
# nor is one that leaves more than NOT_A_PERSON of that body's vertices
# above or below it by FAR: a body can wrap a lone garment closely, but not
# within the garment's height.
FAR = 0.1
NOT_A_PERSON = 0.3
# The default body's shapes within 5 σ of β stand 1.17-2.22 m tall: a
# person outside this cannot be fitted (a child, a scan in the wrong unit).
STATURES = (1.2, 2.2)
# Joints posed in the coarse stage (the trunk and the limbs' first joints).
COARSE_JOINTS = (
    "spine1",
    "spine2",
    "spine3",
    "neck",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_collar",
    "right_collar",
    "left_shoulder",
    "right_shoulder",
)


class Progress(Protocol):
    def update(self, n: int = 1) -> object: ...


@dataclass(frozen=True)
class Stage:
    steps: int
    learning_rate: float
    sigma: float  # m: the Geman-McClure scale
    max_distance: float  # m: correspondences farther than this are dropped
    pose_prior: float
    shape_prior: float
    scan_samples: int  # scan points pulled onto the body per step
    body_samples: int  # body vertices pulled onto the scan per step
    shape_rate: float = 1.0  # β's learning rate over the pose's


@dataclass(frozen=True)
class FitSettings:
    """Attributes: yaws tried in the facing search; the three stages;
    min_cosine: correspondences whose normals make a smaller |cos| are
    dropped (|·|: a scan's orientation is not trusted); pose_starts: how
    many other poses (`orient.rank_hypotheses`, each at its best heading)
    the facing search starts from beside the A-pose's headings;
    facing_probe, facing_keep: every start is fitted for the first
    `facing_probe` steps of the facing stage, and only the `facing_keep`
    best (and the best A-pose start) go on for the rest."""

    yaws: int = 8
    facing: Stage = Stage(25, 0.04, 0.05, 0.3, 0.0, 1e-3, 1500, 1500)
    # β moves 2.5 times faster than the pose after the facing search: at one
    # rate the shape stopped short on bodies 2.5 σ tall or short (legs 3 cm
    # short, the feet pointed to reach the floor: 12.8 mm from the true
    # vertices, 2.0 mm at 2.5x). In the facing search itself the faster β
    # ran away on a sparse one-sided cloud (scan -> registration 46 mm).
    coarse: Stage = Stage(100, 0.02, 0.04, 0.15, 1e-3, 1e-3, 6000, 4000, shape_rate=2.5)
    fine: Stage = Stage(80, 0.01, 0.02, 0.08, 2e-4, 5e-4, 12000, 4000, shape_rate=2.5)
    min_cosine: float = 0.3
    cloth_weight: float = 0.05  # of a scan point outside the body, off the skin regions
    # Every other pose: the chamfer ranking put a clothed body bent forward
    # 8th, behind two sits and two arms-up; ten steps of fitting put it
    # first by far (0.49 against 0.67).
    pose_starts: int = 6
    facing_probe: int = 10
    facing_keep: int = 4


FIT = FitSettings()


@dataclass(frozen=True)
class BodyFit:
    """Attributes (the prepared scan's frame):
    betas: (S,); pose: (J, 3) axis-angle, joint 0 the global rotation;
    trans: (3,).
    vertices: (V, 3) the fitted body; joints: (J, 3).
    yaw: heading (rad about +z) the facing search chose; yaws: the
        headings of every start and yaw_scores their fit errors (of the
        starts dropped after the probe steps, the error there).
    start_pose: the name of the pose the chosen start was in
        (`sizer.body.poses.POSES`).
    seconds: wall time per stage.
    """

    betas: NDArray[np.float32]
    pose: NDArray[np.float32]
    trans: NDArray[np.float32]
    vertices: NDArray[np.float32]
    joints: NDArray[np.float32]
    yaw: float
    yaws: list[float]
    yaw_scores: list[float]
    start_pose: str = "a-pose"
    seconds: dict[str, float] = field(default_factory=dict)


def _geman_mcclure(squared: torch.Tensor, sigma: float) -> torch.Tensor:
    return squared / (squared + sigma**2)


def _cosines(a: NDArray[np.float32], b: NDArray[np.float32]) -> NDArray[np.float32]:
    cosines: NDArray[np.float32] = np.abs(np.einsum("pc,pc->p", a, b))
    return cosines


class _Objective:
    """The data terms of one stage, for a batch of bodies (B, V, 3)."""

    def __init__(
        self,
        model: BodyModel,
        surface: ScanSurface,
        settings: FitSettings,
        rng: np.random.Generator,
        bare: bool = False,
    ) -> None:
        self.faces = model.faces.numpy().astype(np.int32)
        self.faces_torch = model.faces.long()
        labels = model.region_labels.numpy()
        self.skin: NDArray[np.bool_] = np.isin(labels, [REGIONS.index(name) for name in SKIN])
        self.skin_faces: NDArray[np.bool_] = np.all(self.skin[self.faces], axis=1)
        self.surface = surface
        self.settings = settings
        self.rng = rng
        self.floor = float(surface.scan.samples[:, 2].min())  # the scan stands on it
        self.bare = bare

    def __call__(
        self, vertices: torch.Tensor, stage: Stage, clothed: bool | None = None
    ) -> torch.Tensor:
        """(B,) the robust mean distance both ways of each body; `clothed`
        (default: unless the scan is bare) weighs the scan as clothing."""
        clothed = not self.bare if clothed is None else clothed
        scan = self.surface.scan
        samples = scan.samples
        if stage.scan_samples < len(samples):
            chosen = self.rng.choice(len(samples), stage.scan_samples, replace=False)
            samples, sample_normals = samples[chosen], scan.normals[chosen]
        else:
            sample_normals = scan.normals
        # The feet are all that shows how long legs in trousers are, and a
        # body whose legs start too short meets the tops of the scan's feet
        # with its shins, across the normals: the feet keep their matches.
        feet = samples[:, 2] < self.floor + FOOT_BAND
        losses = []
        detached = vertices.detach().numpy()
        for body, body_vertices in zip(vertices, detached, strict=True):
            # Scan -> body: each scan sample to its closest body point.
            bvh = MeshBVH(body_vertices, self.faces)
            found = bvh.closest_points(samples)
            normals = face_normals(body_vertices, self.faces)[found.face_ids]
            keep = (found.distances < stage.max_distance) & (
                (_cosines(normals, sample_normals) > self.settings.min_cosine) | feet
            )
            weight = np.ones(len(samples))
            if clothed:
                # Scan outside the body may be cloth: it pulls the body out
                # only a little, unless it lies on bare skin.
                outside = bvh.signed_distances(samples) > 0
                weight[outside & ~self.skin_faces[found.face_ids]] = self.settings.cloth_weight
            corners = body[self.faces_torch[torch.from_numpy(found.face_ids[keep])]]  # (K, 3, 3)
            barycentric = torch.from_numpy(found.barycentric[keep])[..., None]
            on_body = (corners * barycentric).sum(dim=1)
            squared = (on_body - torch.from_numpy(samples[keep])).square().sum(dim=1)
            robust = _geman_mcclure(squared, stage.sigma) * torch.from_numpy(weight[keep])
            to_body = robust.sum() / len(samples)
            # Body -> scan: a subset of body vertices to the scan.
            count = min(stage.body_samples, len(body_vertices))
            picked = np.sort(self.rng.choice(len(body_vertices), count, replace=False))
            points, distances, scan_normals = self.surface.closest(body_vertices[picked])
            body_normals = vertex_normals(body_vertices, self.faces)[picked]
            keep = (distances < stage.max_distance) & (
                _cosines(body_normals, scan_normals) > self.settings.min_cosine
            )
            if clothed:
                signed = self.surface.signed(body_vertices[picked])
                if signed is not None:
                    # Under clothing the body may lie inside the scan; it is
                    # pulled on only where it sticks out, or on bare skin.
                    keep &= (signed > 0) | self.skin[picked]
            pulled = torch.from_numpy(picked[keep])
            squared = (body[pulled] - torch.from_numpy(points[keep])).square().sum(dim=1)
            to_scan = _geman_mcclure(squared, stage.sigma).sum() / count
            losses.append(to_body + to_scan)
        return torch.stack(losses)


def _shape_prior(betas: torch.Tensor, precision: torch.Tensor) -> torch.Tensor:
    """(B,) Mahalanobis norm² of β under the model's shape distribution."""
    return torch.einsum("bi,ij,bj->b", betas, precision, betas)


def _run_stage(
    model: BodyModel,
    objective: _Objective,
    stage: Stage,
    betas: torch.Tensor,
    pose: torch.Tensor,
    trans: torch.Tensor,
    free_joints: NDArray[np.bool_],
    precision: torch.Tensor,
    progress: Progress | None,
    start_pose: torch.Tensor | None = None,
    prune: tuple[int, Callable[[torch.Tensor], list[int]]] | None = None,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Adam over (betas, pose, trans) of a batch; joints not in
    `free_joints` keep their pose (joint 0, the global rotation, is always
    free). The pose prior pulls towards `start_pose` (B, J, 3) (default:
    the A-pose, zero). `prune` = (step, choose): after that many steps
    only the bodies `choose(vertices (B, V, 3))` names go on, their
    optimiser state kept; the batch returned is theirs, in that order."""
    centre = torch.zeros_like(pose) if start_pose is None else start_pose
    betas = betas.clone().requires_grad_(True)
    pose = pose.clone().requires_grad_(True)
    trans = trans.clone().requires_grad_(True)
    mask = torch.from_numpy(free_joints.astype(np.float32))[None, :, None]
    groups: list[dict[str, Any]] = [
        {"params": [betas], "lr": stage.learning_rate * stage.shape_rate},
        {"params": [pose, trans]},
    ]
    optimiser = torch.optim.Adam(groups, lr=stage.learning_rate)
    for step in range(stage.steps):
        if prune is not None and step == prune[0]:
            with torch.no_grad():
                kept = torch.tensor(prune[1](model(betas=betas, pose=pose, trans=trans).vertices))
            centre = centre[kept]
            betas, pose, trans = _select(optimiser, (betas, pose, trans), kept)
        optimiser.zero_grad()
        vertices = model(betas=betas, pose=pose, trans=trans).vertices
        loss = objective(vertices, stage)
        loss = loss + stage.shape_prior * _shape_prior(betas, precision)
        loss = loss + stage.pose_prior * (pose[:, 1:] - centre[:, 1:]).square().sum(dim=(1, 2))
        torch.autograd.backward(loss.sum())
        assert pose.grad is not None
        pose.grad *= mask
        optimiser.step()
        if progress is not None:
            progress.update(1)
    return betas.detach(), pose.detach(), trans.detach()


def _select(
    optimiser: torch.optim.Adam, parameters: tuple[torch.Tensor, ...], kept: torch.Tensor
) -> tuple[torch.Tensor, ...]:
    """The batch rows `kept` of each parameter, as new parameters of
    `optimiser` with their Adam moments (the step count is shared)."""
    chosen = []
    replaced: dict[int, torch.Tensor] = {}
    for parameter in parameters:
        row = parameter.detach()[kept].clone().requires_grad_(True)
        state = optimiser.state.pop(parameter, {})
        optimiser.state[row] = {
            key: value[kept].clone() if key.startswith("exp_avg") else value
            for key, value in state.items()
        }
        chosen.append(row)
        replaced[id(parameter)] = row
    for group in optimiser.param_groups:
        group["params"] = [replaced[id(parameter)] for parameter in group["params"]]
    return tuple(chosen)


def _stature_hint(scan: PreparedScan) -> str:
    """What a refusal adds when the scan's height is beyond the body's."""
    height = float(np.ptp(scan.samples[:, 2]))
    if STATURES[0] <= height <= STATURES[1]:
        return ""
    return (
        f"; it is {height:.2f} m tall (read as {scan.units}, up {scan.up}), and the body "
        f"model's shapes stand {STATURES[0]}-{STATURES[1]} m (give --units or --up if those "
        "are wrong)"
    )


def _turned_pose(pose: NDArray[np.float64], yaw: float, dtype: torch.dtype) -> torch.Tensor:
    """`pose` (J, 3) with its global rotation turned by `yaw` about +z."""
    turned = pose.copy()
    turned[0] = matrix_to_axis_angle(yaw_rotation(yaw) @ axis_angle_to_matrix(pose[0]))
    return torch.as_tensor(turned, dtype=dtype)


def fit_steps(settings: FitSettings = FIT) -> int:
    """Optimiser steps `fit_body` takes (for a progress bar)."""
    return settings.facing.steps + settings.coarse.steps + settings.fine.steps


def fit_body(
    model: BodyModel,
    scan: PreparedScan,
    settings: FitSettings = FIT,
    seed: int = 0,
    progress: Progress | None = None,
    bare: bool = False,
) -> BodyFit:
    """Fit pose and shape of `model` to a prepared scan (metres, Z up).
    `bare`: the scan is of bare skin (underwear, swimwear), so the body is
    pulled onto all of it, not only where it sticks out.

    The model must stand Z up (its rest pose facing -Y, as the default
    body and SMPL converted to Z up do). `progress` is told of every
    optimiser step (`update(1)`, e.g. a tqdm bar).

    Raises:
        ValueError: the best heading's body leaves more than `NOT_A_PERSON`
            of the scan farther than `FAR`, or more than `NOT_A_PERSON` of
            its own vertices lie beyond the scan's height by `FAR` (not a
            standing person).
    """
    rng = np.random.default_rng(seed)
    surface = ScanSurface(scan)
    objective = _Objective(model, surface, settings, rng, bare=bare)
    dtype = model.template.dtype
    precision = torch.linalg.inv(torch.as_tensor(model.data.betas_cov, dtype=dtype))
    joints = model.num_joints
    seconds: dict[str, float] = {}

    started = time.perf_counter()
    yaws = [2 * math.pi * k / settings.yaws for k in range(settings.yaws)]
    feet = feet_forward(scan.samples)
    if feet is not None:
        # The model faces -Y at yaw 0: a heading's forward is (sin, -cos).
        yaws = [a for a in yaws if math.sin(a) * feet[0] - math.cos(a) * feet[1] > 0]
    # Every heading in the A-pose, and the other poses' best few headings
    # (`orient.rank_hypotheses`: a body bent forward or sitting is out of
    # the A-pose fit's reach).
    starts = [(yaw, "a-pose") for yaw in yaws]
    if settings.pose_starts > 0:
        ranked = rank_hypotheses(model, scan, [np.array([0.0, 0.0, 1.0])], forward=feet, seed=seed)
        # One start per pose (its best heading): two headings of one pose
        # 9° apart are one start twice, and crowded out the pose that fits.
        best_yaws: dict[str, float] = {}
        for hypothesis in ranked:
            if hypothesis.pose != "a-pose" and hypothesis.pose not in best_yaws:
                best_yaws[hypothesis.pose] = hypothesis.yaw
        starts += [(yaw, name) for name, yaw in list(best_yaws.items())[: settings.pose_starts]]
    batch = len(starts)
    betas = torch.zeros(batch, model.num_betas, dtype=dtype)
    start_pose = torch.stack(
        [_turned_pose(named_pose(model, name), yaw, dtype) for yaw, name in starts]
    )
    with torch.no_grad():
        posed = model(betas=betas, pose=start_pose).vertices.double().numpy()
    centre = scan.samples.mean(axis=0).astype(np.float64)
    trans = torch.as_tensor(centre[None] - posed.mean(axis=1), dtype=dtype)
    pose = start_pose.clone()
    only_global = np.zeros(joints, dtype=bool)
    only_global[0] = True
    # Every start is fitted `facing_probe` steps, the best few the rest
    # (scored as in the final choice: every scan point with full weight).
    scores = [math.inf] * len(starts)
    kept = list(range(len(starts)))

    def survivors(vertices: torch.Tensor) -> list[int]:
        scores[:] = objective(vertices, settings.facing, clothed=False).tolist()
        order = [int(index) for index in np.argsort(scores)]
        chosen = order[: settings.facing_keep]
        best_a_pose = next(index for index in order if starts[index][1] == "a-pose")
        kept[:] = chosen if best_a_pose in chosen else [*chosen, best_a_pose]
        return kept

    betas, pose, trans = _run_stage(
        model,
        objective,
        settings.facing,
        betas,
        pose,
        trans,
        only_global,
        precision,
        progress,
        prune=(settings.facing_probe, survivors) if len(starts) > settings.facing_keep else None,
    )
    with torch.no_grad():
        vertices = model(betas=betas, pose=pose, trans=trans).vertices
        final = objective(vertices, settings.facing, clothed=False).tolist()
    for index, score in zip(kept, final, strict=True):
        scores[index] = score
    faces = model.faces.numpy().astype(np.int32)
    far_shares = [
        float(np.mean(MeshBVH(body.numpy(), faces).closest_points(scan.samples).distances > FAR))
        for body in vertices
    ]

    for row, index in enumerate(kept):
        yaw, name = starts[index]
        logger.debug(
            "facing: %s at %.0f°: error %.4f, %.1f %% of the scan over %.0f cm away",
            name,
            math.degrees(yaw),
            scores[index],
            100 * far_shares[row],
            100 * FAR,
        )

    best = choose_start(
        [starts[index][1] for index in kept], [scores[index] for index in kept], far_shares
    )
    chosen_start = starts[kept[best]]
    start_pose = start_pose[kept]
    seconds["facing"] = time.perf_counter() - started
    far = far_shares[best]
    if far > NOT_A_PERSON:
        raise ValueError(
            f"the scan does not look like a person: the best body fit leaves {100 * far:.0f} % "
            f"of it more than {100 * FAR:.0f} cm away{_stature_hint(scan)}"
        )
    heights = vertices[best, :, 2].numpy()
    low, high = float(scan.samples[:, 2].min()) - FAR, float(scan.samples[:, 2].max()) + FAR
    beyond = float(np.mean((heights < low) | (heights > high)))
    if beyond > NOT_A_PERSON:
        raise ValueError(
            f"the scan does not look like a person: {100 * beyond:.0f} % of the best body fit "
            f"lies more than {100 * FAR:.0f} cm above or below it{_stature_hint(scan)}"
        )

    started = time.perf_counter()
    coarse = np.isin(np.array(model.joint_names), COARSE_JOINTS)
    coarse[0] = True
    state = betas[best : best + 1], pose[best : best + 1], trans[best : best + 1]
    prior = start_pose[best : best + 1]
    state = _run_stage(
        model, objective, settings.coarse, *state, coarse, precision, progress, prior
    )
    seconds["coarse"] = time.perf_counter() - started

    started = time.perf_counter()
    every = np.ones(joints, dtype=bool)
    state = _run_stage(model, objective, settings.fine, *state, every, precision, progress, prior)
    seconds["fine"] = time.perf_counter() - started

    fitted_betas, fitted_pose, fitted_trans = state
    with torch.no_grad():
        out = model(betas=fitted_betas, pose=fitted_pose, trans=fitted_trans)
    return BodyFit(
        betas=fitted_betas[0].numpy().astype(np.float32),
        pose=fitted_pose[0].numpy().astype(np.float32),
        trans=fitted_trans[0].numpy().astype(np.float32),
        vertices=out.vertices[0].numpy().astype(np.float32),
        joints=out.joints[0].numpy().astype(np.float32),
        yaw=chosen_start[0],
        yaws=[yaw for yaw, _ in starts],
        yaw_scores=[float(score) for score in scores],
        start_pose=chosen_start[1],
        seconds=seconds,
    )
