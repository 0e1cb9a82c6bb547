"""Subjects as real scans show them, for captures with a known answer:
named poses beyond the A-pose, and shapes at the edges of the body
model's shape distribution.

Poses are axis-angle (J, 3) for a model whose zero pose is the A-pose
(arms about 48° below horizontal), Z up, facing -Y, with SMPL's joints:
the default body, or SMPL converted to Z up. About the model's axes: +x
turns the trunk forward (the head towards -Y) and a leg backward, -x a
leg forward; a negative angle about y raises the left arm, a positive
one the right.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["POSES", "SHAPES", "Subject", "named_pose", "posed_subject", "reposed", "shape_betas"]

A_POSE_ARMS = math.radians(48.0)  # the zero pose's arms below horizontal

# name -> {joint: (x, y, z) axis-angle}; "left_*" arm angles about y are
# mirrored for the right side by `named_pose`.
_ARMS = "arms"  # key of the arm raise (rad, from the A-pose; mirrored)
POSES: dict[str, dict[str, Any]] = {
    "a-pose": {},
    "t-pose": {_ARMS: A_POSE_ARMS},
    "arms-up": {_ARMS: A_POSE_ARMS + math.radians(70.0)},
    # 40° down from the A-pose: the arms hang 2° off the torso's sides.
    "arms-down": {_ARMS: -math.radians(40.0)},
    # 75° forward: the pelvis tips 30° (the legs stay upright), the spine
    # bends the rest; the arms hang.
    "bend-forward": {
        "pelvis": (math.radians(30.0), 0.0, 0.0),
        "left_hip": (-math.radians(30.0), 0.0, 0.0),
        "right_hip": (-math.radians(30.0), 0.0, 0.0),
        "spine1": (math.radians(15.0), 0.0, 0.0),
        "spine2": (math.radians(15.0), 0.0, 0.0),
        "spine3": (math.radians(15.0), 0.0, 0.0),
        "left_shoulder": (-math.radians(35.0), 0.0, 0.0),
        "right_shoulder": (-math.radians(35.0), 0.0, 0.0),
    },
    # Mid-stride: the left leg forward, the right back and bent, the arms
    # swinging against them.
    "walk": {
        "left_hip": (-math.radians(25.0), 0.0, 0.0),
        "right_hip": (math.radians(15.0), 0.0, 0.0),
        "right_knee": (math.radians(30.0), 0.0, 0.0),
        "left_knee": (math.radians(10.0), 0.0, 0.0),
        "left_shoulder": (math.radians(20.0), 0.0, 0.0),
        "right_shoulder": (-math.radians(20.0), 0.0, 0.0),
        _ARMS: -math.radians(25.0),
    },
    # A slight sit (on a high stool): thighs 50° forward, shins back under
    # the knees, the trunk leaning a little forward.
    "sit": {
        "left_hip": (-math.radians(50.0), 0.0, 0.0),
        "right_hip": (-math.radians(50.0), 0.0, 0.0),
        "left_knee": (math.radians(55.0), 0.0, 0.0),
        "right_knee": (math.radians(55.0), 0.0, 0.0),
        "spine1": (math.radians(10.0), 0.0, 0.0),
    },
}

# name -> (girth, height) in standard deviations along the directions of
# β that grow the waist and the stature fastest (`shape_betas`).
SHAPES: dict[str, tuple[float, float]] = {
    "mean": (0.0, 0.0),
    "heavy": (3.0, 0.0),
    "heavier": (4.0, -1.0),
    "slim": (-2.5, 0.0),
    "tall-slim": (-2.0, 2.5),
    "short-heavy": (3.0, -2.5),
}


def named_pose(body: Any, name: str) -> NDArray[np.float64]:
    """The axis-angle pose (J, 3) of `POSES[name]` for `body` (any model
    with `joint_names` in SMPL's names)."""
    if name not in POSES:
        raise ValueError(f"pose: expected one of {list(POSES)}, got {name!r}")
    names = tuple(body.joint_names)
    pose = np.zeros((len(names), 3))
    for joint, value in POSES[name].items():
        if joint == _ARMS:
            for side, sign in (("left", 1.0), ("right", -1.0)):
                pose[names.index(f"{side}_shoulder"), 1] -= sign * float(value)
        else:
            pose[names.index(joint)] += np.asarray(value, dtype=np.float64)
    return pose


def _direction(body: Any, measure: str) -> NDArray[np.float64]:
    """The unit-variance direction (S,) of β along which `measure` ("girth":
    the trunk's spread, "height") grows fastest, at the mean shape."""
    import torch

    dtype = body.template.dtype
    betas = torch.zeros(1, body.num_betas, dtype=dtype, requires_grad=True)
    with torch.enable_grad():  # type: ignore[no-untyped-call]
        vertices = body(betas=betas).vertices[0]  # (V, 3)
        if measure == "height":
            value = vertices[:, 2].max() - vertices[:, 2].min()
        else:
            # The trunk's (torso and hips, not the arms beside them) mean
            # horizontal distance from its own axis: belly, breasts, hips.
            from sizer.body import REGIONS

            labels = body.region_labels
            trunk = (labels == REGIONS.index("torso")) | (labels == REGIONS.index("hips"))
            ring = vertices[trunk, :2]
            value = (ring - ring.mean(dim=0)).norm(dim=1).mean()
        (gradient,) = torch.autograd.grad(value, betas)
    covariance = torch.as_tensor(body.data.betas_cov, dtype=dtype)
    step = covariance @ gradient[0]
    # One standard deviation along `step` under the shape distribution.
    direction = step / torch.sqrt(gradient[0] @ covariance @ gradient[0])
    return direction.detach().double().numpy()


def shape_betas(body: Any, name: str) -> NDArray[np.float64]:
    """β (S,) of `SHAPES[name]`: so many standard deviations along the
    height direction and the girth direction at a fixed height."""
    if name not in SHAPES:
        raise ValueError(f"shape: expected one of {list(SHAPES)}, got {name!r}")
    girth_sigmas, height_sigmas = SHAPES[name]
    girth = _direction(body, "girth")
    height = _direction(body, "height")
    precision = np.linalg.inv(np.asarray(body.data.betas_cov, dtype=np.float64))
    # Gram-Schmidt under the shape distribution's metric: a heavy body is
    # as tall as the mean one (girth grows with height in the data).
    girth = girth - (girth @ precision @ height) * height
    girth /= math.sqrt(float(girth @ precision @ girth))
    betas: NDArray[np.float64] = girth_sigmas * girth + height_sigmas * height
    return betas


@dataclass(frozen=True)
class Subject:
    """A body in a named pose and shape (body frame).

    Attributes:
        vertices: (V, 3) float64.
        joints: joint name -> (3,) float64 position.
    """

    vertices: NDArray[np.float64]
    joints: dict[str, NDArray[np.float64]]


def posed_subject(body: Any, pose: str = "a-pose", shape: str = "mean") -> Subject:
    """`body` in `POSES[pose]` with the β of `SHAPES[shape]`."""
    import torch

    dtype = body.template.dtype
    with torch.no_grad():
        out = body(
            betas=torch.as_tensor(shape_betas(body, shape), dtype=dtype)[None],
            pose=torch.as_tensor(named_pose(body, pose), dtype=dtype)[None],
        )
    joints = {name: out.joints[0, i].double().numpy() for i, name in enumerate(body.joint_names)}
    return Subject(out.vertices[0].double().numpy(), joints)


def reposed(
    body: Any,
    betas: NDArray[np.floating[Any]],
    pose: NDArray[np.floating[Any]],
    vertices: NDArray[np.floating[Any]],
    new_pose: NDArray[np.floating[Any]],
) -> tuple[Subject, Subject]:
    """An SMPL+D mesh `vertices` (V, 3) of `body` in `pose` (J, 3) with
    shape `betas` (S,) (a registration, a clothed sample; no translation),
    moved to `new_pose` (J, 3): its offsets from the smooth body taken to
    the rest frame and skinned again. Returns (the reposed mesh, the
    smooth body in `new_pose`). Clothing follows the body as SMPL+D
    does: loose cloth between the legs moves with the nearer leg."""
    import torch

    from sizer.body.lbs import unpose_offsets

    dtype = torch.float64
    shape = torch.as_tensor(np.asarray(betas), dtype=dtype)[None]
    old = body.skin(shape, torch.as_tensor(np.asarray(pose), dtype=dtype)[None])
    posed_offsets = torch.as_tensor(np.asarray(vertices), dtype=dtype)[None] - old.vertices.double()
    offsets = unpose_offsets(body.weights.double(), old.transforms.double(), posed_offsets)
    target = torch.as_tensor(np.asarray(new_pose), dtype=dtype)[None]
    with torch.no_grad():
        smooth = body(betas=shape, pose=target)
        mesh = body(betas=shape, pose=target, offsets=offsets)
    joints = {name: smooth.joints[0, i].double().numpy() for i, name in enumerate(body.joint_names)}
    return (
        Subject(mesh.vertices[0].double().numpy(), joints),
        Subject(smooth.vertices[0].double().numpy(), joints),
    )
