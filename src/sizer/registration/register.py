"""`register`: a raw scan to the body model's topology (SMPL+D)."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer.body import BodyModel
from sizer.body.lbs import unpose_offsets
from sizer.geometry import MeshBVH, axis_angle_to_matrix, matrix_to_axis_angle, yaw_rotation
from sizer.registration.fit import FIT, FitSettings, fit_body, fit_steps
from sizer.registration.offsets import BARE_OFFSETS, OFFSETS, OffsetSettings, fit_offsets
from sizer.registration.orient import find_up
from sizer.registration.person import check_person
from sizer.registration.scan import PreparedScan, prepare_scan
from sizer.registration.surface import ScanSurface

if TYPE_CHECKING:
    import trimesh

    from sizer.io import Mesh

__all__ = ["UNEXPLAINED", "Registration", "register"]

logger = logging.getLogger(__name__)

UNEXPLAINED = 0.02  # m: scan points farther than this from the registration are unexplained
# A fit leaving more than this share of the scan unexplained did not converge.
CONVERGED_UNEXPLAINED = 0.1
# One leaving more than this is no person at all: a fat pole (30 cm across)
# leaves 39 %, a person in clothing under 5 %.
REFUSED_UNEXPLAINED = 0.3


@dataclass(frozen=True)
class Registration:
    """A scan registered to the body model, in the **body frame** (metres,
    Z up, facing -Y: the scan turned about its up axis so the hips and
    shoulders face the model's way, and moved so the model's translation
    is zero, as in the model's own samples and the SIZER data).

    A registration is a mesh object itself (`vertices`, `faces`): it can be
    passed wherever a mesh is taken, `parse_mesh` included.

    Attributes:
        vertices: (V, 3) the registration M(β, θ, D), the body's topology.
        faces: (F, 3) int32 the body model's triangles (of both meshes).
        body_vertices: (V, 3) the smooth body M(β, θ) under it; joints:
            (J, 3) its joints.
        betas: (S,); pose: (J, 3) axis-angle, joint 0 the global rotation
            (what is left of a lean); offsets: (V, 3) D in the model's rest
            frame, so that
            `model(betas, pose, offsets=offsets)` gives `vertices`.
        scan_to_body: (4, 4) the similarity (scale from the units, rotation,
            translation) taking input scan coordinates to the body frame.
        units, up: how the scan was read.
        residuals: (S,) distance of each scan sample to the registration (m).
        unexplained: share of the scan samples farther than `UNEXPLAINED`.
        body_residuals: (S,) the same for the smooth body.
        converged: whether the fit explains the scan (see `message`).
        headings: fit error of each heading tried by the facing search
            (degrees about the up axis of the scan read Z up -> error); the
            lowest was kept.
        removed: scan points dropped as floor or debris.
        seconds: wall time per phase.
    """

    vertices: NDArray[np.float32]
    faces: NDArray[np.int32]
    body_vertices: NDArray[np.float32]
    joints: NDArray[np.float32]
    betas: NDArray[np.float32]
    pose: NDArray[np.float32]
    offsets: NDArray[np.float32]
    scan_to_body: NDArray[np.float64]
    units: str
    up: str
    residuals: NDArray[np.float32]
    unexplained: float
    body_residuals: NDArray[np.float32]
    converged: bool
    message: str
    headings: dict[float, float]
    removed: dict[str, int] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    def to_scan(self, points: NDArray[np.floating[Any]]) -> NDArray[np.float64]:
        """Body-frame points (P, 3) back in the scan's own coordinates."""
        inverse = np.linalg.inv(self.scan_to_body)
        moved: NDArray[np.float64] = np.asarray(points, np.float64) @ inverse[:3, :3].T
        return moved + inverse[:3, 3]

    def mesh(self) -> Mesh:
        """The registration M(β, θ, D) as a `sizer.io.Mesh` (body frame)."""
        from sizer.io import Mesh

        return Mesh(self.vertices, self.faces)

    def body_mesh(self) -> Mesh:
        """The smooth body M(β, θ) under it as a `sizer.io.Mesh`."""
        from sizer.io import Mesh

        return Mesh(self.body_vertices, self.faces)

    def to_trimesh(self) -> trimesh.Trimesh:
        """The registration as a `trimesh.Trimesh` (body frame, the body's
        vertex order); `body_mesh().to_trimesh()` gives the body under it."""
        return self.mesh().to_trimesh()


def _heading(joints: NDArray[np.float64], names: tuple[str, ...]) -> float:
    """Yaw (rad about +z) of a standing body from its hips and shoulders
    (the model faces -Y, its right side towards -X, at yaw 0)."""
    at = {name: joints[names.index(name)] for name in names}
    right = at["right_hip"] - at["left_hip"] + at["right_shoulder"] - at["left_shoulder"]
    return math.atan2(-right[1], -right[0])


def _distances_to(
    vertices: NDArray[np.float32], faces: NDArray[np.int32], points: NDArray[np.float32]
) -> NDArray[np.float32]:
    return MeshBVH(vertices, faces).closest_points(points).distances


def register(
    vertices: Any,
    faces: Any | None = None,
    body: BodyModel | None = None,
    units: str = "auto",
    up: str = "auto",
    fit: FitSettings = FIT,
    offsets: OffsetSettings | None = None,
    seed: int = 0,
    progress: bool = False,
    bare: bool = False,
) -> Registration:
    """Register a raw scan to the body model: pose and shape (SMPL), then
    per-vertex offsets (SMPL+D).

    Args:
        vertices: (N, 3) the scan's points, any unit and orientation; or the
            scan as an object: a mesh (a sizer `Mesh`, a `trimesh.Trimesh`)
            or a point cloud (a `trimesh.PointCloud`).
        faces: (F, 3) its triangles, or None for a point cloud.
        body: the body model (default: `sizer.body.default_body()`).
        units: "auto", "m", "cm", "mm" or "in"; up: "auto" or "+x" ... "-z".
        fit, offsets: the settings of the two fits (offsets default:
            `OFFSETS`, or `BARE_OFFSETS` for a bare scan).
        seed: fixes the surface sampling and the fit's subsampling.
        progress: show a progress bar (stderr) over the fit's steps.
        bare: the scan shows bare skin (underwear, swimwear): the smooth
            body is fitted to all of it. By default the scan may be
            clothing, and the body is pulled out only where it sticks out
            of the scan or on the skin regions (head, hands, forearms,
            feet), so a heavy bare body's belly would stay inside.

    Raises:
        ValueError: a scan that cannot be read as a person (too few
            points, non-finite, an implausible size, no person's shape:
            `sizer.registration.person`, or a fit that leaves more than
            `REFUSED_UNEXPLAINED` of it unexplained).
    """
    from sizer import body as body_models

    model = body if body is not None else body_models.default_body()
    seconds: dict[str, float] = {}
    started = time.perf_counter()
    scan: PreparedScan = prepare_scan(vertices, faces, units=units, up=up, seed=seed)
    check_person(scan, seed=seed)
    if up == "auto" and scan.floor is None:
        # No floor to say which way is up: the body model, posed and turned
        # every way, decides (`orient`).
        scan = find_up(model, scan, seed=seed)
    seconds["prepare"] = time.perf_counter() - started

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=fit_steps(fit), desc="registering", unit="step", leave=False)
    try:
        body_fit = fit_body(model, scan, fit, seed=seed, progress=bar, bare=bare)
    finally:
        if bar is not None:
            bar.close()
    seconds.update(body_fit.seconds)
    model_faces = model.faces.numpy().astype(np.int32)

    started = time.perf_counter()
    surface = ScanSurface(scan)
    surface.facing_out_of(body_fit.vertices, model_faces)
    if offsets is None:
        offsets = BARE_OFFSETS if bare else OFFSETS
    posed_offsets = fit_offsets(body_fit.vertices, model_faces, surface, offsets)
    dtype = model.template.dtype
    betas = torch.as_tensor(body_fit.betas, dtype=dtype)[None]
    pose = torch.as_tensor(body_fit.pose, dtype=dtype)[None]
    trans = torch.as_tensor(body_fit.trans, dtype=dtype)[None]
    with torch.no_grad():
        skinned = model.skin(betas, pose, trans)
    # D lives in the rest frame.
    rest_offsets = unpose_offsets(
        model.weights.double(),
        skinned.transforms.double(),
        torch.from_numpy(posed_offsets.astype(np.float64))[None],
    )[0]
    seconds["offsets"] = time.perf_counter() - started

    # Into the body frame: turned about the (exact) up axis of the scan so
    # the hips and shoulders face -Y, and moved so the model's translation
    # is zero. Undoing the whole global rotation instead would tilt the
    # scan by whatever part of a lean the fit gave the root rather than
    # the spine (1-2°, 18 mm at the head against 11 mm this way).
    global_rotation = axis_angle_to_matrix(body_fit.pose[0].astype(np.float64))
    turn = yaw_rotation(-_heading(body_fit.joints.astype(np.float64), model.joint_names))
    # The global rotation turns the body about its root joint (in the rest
    # pose, shaped), so turning the posed body turns root + translation.
    with torch.no_grad():
        root_joint = model(betas=betas).joints[0, 0].double().numpy()
    moved_root = turn @ (root_joint + body_fit.trans.astype(np.float64))
    translation = -(moved_root - root_joint)
    body_pose = body_fit.pose.astype(np.float64).copy()
    body_pose[0] = matrix_to_axis_angle(turn @ global_rotation)
    frame = np.eye(4)
    frame[:3, :3] = turn
    frame[:3, 3] = translation
    scan_to_body = frame @ scan.to_frame

    pose_body = torch.as_tensor(body_pose, dtype=dtype)[None]
    with torch.no_grad():
        smooth_out = model(betas=betas, pose=pose_body)
        smooth = smooth_out.vertices[0].numpy()
        registered = (
            model(betas=betas, pose=pose_body, offsets=rest_offsets.to(dtype)[None])
            .vertices[0]
            .numpy()
        )
    samples = (scan.samples.astype(np.float64) @ frame[:3, :3].T + frame[:3, 3]).astype(np.float32)
    residuals = _distances_to(registered, model_faces, samples)
    unexplained = float(np.mean(residuals > UNEXPLAINED))
    converged = unexplained <= CONVERGED_UNEXPLAINED
    message = (
        f"{100 * unexplained:.1f} % of the scan farther than {1000 * UNEXPLAINED:.0f} mm "
        f"from the registration; mean {1000 * float(residuals.mean()):.1f} mm"
    )
    if unexplained > REFUSED_UNEXPLAINED:
        raise ValueError(
            f"the scan does not look like a person: the body fitted to it leaves {message} "
            f"(read as {scan.units}, up {scan.up}; give --units or --up if those are wrong)"
        )
    if not converged:
        logger.warning("registration did not converge: %s", message)
    seconds["total"] = sum(seconds.values())
    return Registration(
        vertices=registered.astype(np.float32),
        faces=model_faces,
        body_vertices=smooth.astype(np.float32),
        joints=smooth_out.joints[0].numpy().astype(np.float32),
        betas=body_fit.betas,
        pose=body_pose.astype(np.float32),
        offsets=rest_offsets.numpy().astype(np.float32),
        scan_to_body=scan_to_body,
        units=scan.units,
        up=scan.up,
        residuals=residuals,
        unexplained=unexplained,
        body_residuals=_distances_to(smooth.astype(np.float32), model_faces, samples),
        converged=converged,
        message=message,
        headings={
            round(math.degrees(yaw), 1): score
            for yaw, score in zip(body_fit.yaws, body_fit.yaw_scores, strict=True)
        },
        removed=scan.removed,
        seconds=seconds,
    )
