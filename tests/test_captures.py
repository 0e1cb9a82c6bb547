"""Captures with a known answer (`sizer.data.synth.capture`) and the
subjects they are made of (`sizer.body.poses`): each property checked
against an invariant of its own, without registering anything."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sizer import body
from sizer.body.poses import POSES, SHAPES, named_pose, posed_subject, reposed, shape_betas
from sizer.data.synth.capture import (
    ORIENTATIONS,
    camera_cloud,
    hair_bun,
    scanner_mesh,
)
from sizer.geometry import MeshBVH, mesh_components, sample_surface


@pytest.fixture(scope="module")
def model() -> body.BodyModel:
    return body.load()


def _posed(
    model: body.BodyModel, pose: str = "a-pose", shape: str = "mean"
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    subject = posed_subject(model, pose, shape)
    return subject.vertices, model.faces.numpy(), subject.joints


def test_named_poses_move_the_joints_they_say(model: body.BodyModel) -> None:
    rest = _posed(model)[2]
    for name in POSES:
        joints = _posed(model, name)[2]
        if name == "a-pose":
            assert all(np.allclose(joints[j], rest[j]) for j in rest)
    # Forward is -Y: bending moves the head forward and down.
    bent = _posed(model, "bend-forward")[2]
    assert bent["head"][1] < rest["head"][1] - 0.4
    assert bent["head"][2] < rest["head"][2] - 0.3
    # T-pose: the wrists level with the shoulders; arms up: above the head.
    tee = _posed(model, "t-pose")[2]
    assert abs(tee["left_wrist"][2] - tee["left_shoulder"][2]) < 0.08
    up = _posed(model, "arms-up")[2]
    assert min(up["left_wrist"][2], up["right_wrist"][2]) > up["head"][2]
    # Arms down: the wrists nearer the hips than in the A-pose.
    down = _posed(model, "arms-down")[2]
    assert abs(down["left_wrist"][0] - down["left_hip"][0]) < abs(
        rest["left_wrist"][0] - rest["left_hip"][0]
    )
    # Walking: one foot ahead of the other; sitting: the knees forward.
    walk = _posed(model, "walk")[2]
    assert walk["left_ankle"][1] < walk["right_ankle"][1] - 0.3
    sit = _posed(model, "sit")[2]
    assert sit["left_knee"][1] < rest["left_knee"][1] - 0.25
    # Left and right mirror each other in the symmetric poses.
    for name in ("t-pose", "arms-up", "arms-down", "bend-forward", "sit"):
        joints = _posed(model, name)[2]
        left, right = joints["left_wrist"], joints["right_wrist"]
        np.testing.assert_allclose(left * [-1, 1, 1], right, atol=0.03)


def test_shapes_reach_the_edges_of_the_distribution(model: body.BodyModel) -> None:
    def height(vertices: np.ndarray) -> float:
        return float(np.ptp(vertices[:, 2]))

    def trunk(vertices: np.ndarray) -> float:
        labels = model.region_labels.numpy()
        ring = vertices[np.isin(labels, [0, 4])][:, :2]  # torso, hips
        return float(np.linalg.norm(ring - ring.mean(axis=0), axis=1).mean())

    mean = _posed(model)[0]
    for name, (girth, tallness) in SHAPES.items():
        betas = shape_betas(model, name)
        sigmas = math.sqrt(float(betas @ np.linalg.inv(model.data.betas_cov) @ betas))
        assert sigmas == pytest.approx(math.hypot(girth, tallness), rel=1e-6)
        vertices = _posed(model, shape=name)[0]
        if tallness == 0:  # girth at a fixed height
            assert height(vertices) == pytest.approx(height(mean), abs=0.005)
        if girth > 0:
            assert trunk(vertices) > 1.2 * trunk(mean)
        if girth < 0:
            assert trunk(vertices) < trunk(mean)
    assert height(_posed(model, shape="tall-slim")[0]) > height(mean) + 0.2


@pytest.mark.parametrize("orientation", ORIENTATIONS)
def test_orientations_lean_the_person_off_the_capture_up(
    model: body.BodyModel, orientation: str
) -> None:
    vertices, faces, joints = _posed(model)
    leans = []
    for seed in range(4):
        capture = scanner_mesh(vertices, faces, joints, seed=seed, orientation=orientation)
        rotation = capture.to_capture[:3, :3] / 1000.0
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-9)
        assert np.linalg.det(rotation) > 0  # turned, never mirrored
        # The capture is Y up: the body's up (z) lands this far off it.
        leans.append(math.degrees(math.acos(np.clip((rotation @ [0, 0, 1.0])[1], -1, 1))))
    expected = {"upright": (0, 0), "tilted": (10, 30), "lying": (90, 90), "upside-down": (180, 180)}
    low, high = expected.get(orientation, (0, 180))
    assert all(low - 1e-6 <= lean <= high + 1e-6 for lean in leans), leans


def test_units_noise_and_floor(model: body.BodyModel) -> None:
    vertices, faces, joints = _posed(model)
    plain = scanner_mesh(vertices, faces, joints, seed=1, units="m", floor=False)
    assert plain.faces is not None
    assert np.ptp(plain.vertices, axis=0).max() == pytest.approx(np.ptp(vertices[:, 2]), rel=0.02)
    assert len(np.unique(mesh_components(plain.faces, len(plain.vertices)))) <= 3
    inches = scanner_mesh(vertices, faces, joints, seed=1, units="in", floor=False)
    np.testing.assert_allclose(inches.vertices * 0.0254, plain.vertices, atol=1e-9)
    noisy = scanner_mesh(vertices, faces, joints, seed=1, units="m", floor=False, noise=0.002)
    moved = np.linalg.norm(noisy.vertices - plain.vertices, axis=1)
    assert moved.mean() == pytest.approx(0.002 * math.sqrt(8 / math.pi), rel=0.05)
    floored = scanner_mesh(vertices, faces, joints, seed=1, units="m")
    assert len(floored.vertices) > len(plain.vertices) + 4000
    with pytest.raises(ValueError, match="units: expected"):
        scanner_mesh(vertices, faces, joints, seed=1, units="ft")
    with pytest.raises(ValueError, match="orientation: expected"):
        scanner_mesh(vertices, faces, joints, seed=1, orientation="sideways")


def test_a_hair_bun_sits_on_the_back_of_the_head(model: body.BodyModel) -> None:
    vertices, faces, joints = _posed(model)
    points, triangles = hair_bun(vertices, faces, joints["head"])
    bun = points[len(vertices) :]
    assert len(np.unique(mesh_components(triangles, len(points))[len(vertices) :])) == 1
    assert bun[:, 1].mean() > joints["head"][1] + 0.05  # behind: the body faces -Y
    # Sunk into the skull: part of it inside the body, most of it outside.
    inside = MeshBVH(vertices, faces).signed_distances(bun.astype(np.float32)) < 0
    assert 0.05 < inside.mean() < 0.5


def test_a_camera_sees_the_near_side_and_not_behind_an_occluder(model: body.BodyModel) -> None:
    import trimesh

    vertices, faces, _ = _posed(model, "arms-down")
    capture = camera_cloud(vertices, faces, seed=0, units="m", cameras=1)
    assert capture.faces is None
    back_to_body = np.linalg.inv(capture.to_capture)
    points = capture.vertices @ back_to_body[:3, :3].T + back_to_body[:3, 3]
    # On the surface (ray noise: 1.5 mm at 1 m, growing with the square).
    found = MeshBVH(vertices, faces).closest_points(points.astype(np.float32))
    assert np.percentile(found.distances, 50) < 0.01
    # The near side only: the camera stands within 60° of the front (-Y).
    surface, _ = sample_surface(vertices.astype(np.float32), faces, 20_000)
    assert points[:, 1].mean() < surface[:, 1].mean() - 0.03
    three = camera_cloud(vertices, faces, seed=0, units="m", cameras=3)
    assert len(three.vertices) > 1.5 * len(capture.vertices)  # distances differ
    # A wall 20 cm behind the person: no point of it is seen through the
    # person (every ray from the camera to a point kept stays outside them).
    assert capture.cameras is not None
    wall = trimesh.creation.box(extents=(1.6, 0.01, 2.0))
    wall.apply_translation([0.0, vertices[:, 1].max() + 0.2, vertices[:, 2].mean()])
    wall = wall.subdivide().subdivide().subdivide().subdivide()
    scene = camera_cloud(
        np.concatenate([vertices, wall.vertices]),
        np.concatenate([faces, wall.faces + len(vertices)]),
        seed=0,
        units="m",
    )
    assert scene.cameras is not None
    scene_to_body = np.linalg.inv(scene.to_capture)
    back = scene.vertices @ scene_to_body[:3, :3].T + scene_to_body[:3, 3]
    on_wall = back[back[:, 1] > vertices[:, 1].max() + 0.1]
    steps = np.linspace(0.02, 0.98, 60)
    rays = scene.cameras[0] + steps[None, :, None] * (on_wall[:, None] - scene.cameras[0])
    inside = MeshBVH(vertices, faces).signed_distances(rays.reshape(-1, 3).astype(np.float32))
    assert (inside.reshape(len(on_wall), -1) > -0.005).all()
    assert len(on_wall) > 1000


def test_an_smpl_d_mesh_is_reposed_with_its_offsets(model: body.BodyModel) -> None:
    """`reposed` against the model itself: a mesh made as M(β, θ, D) moved to
    θ' is M(β, θ', D), offsets and all (rest-frame D recovered from the
    posed mesh by `lbs.unpose_offsets`)."""
    import torch

    rng = np.random.default_rng(5)
    betas = model.sample_betas(1, seed=5)[0].double().numpy()
    pose = named_pose(model, "walk") + rng.normal(0.0, 0.05, (model.num_joints, 3))
    offsets = rng.normal(0.0, 0.004, (model.num_vertices, 3))
    dtype = model.template.dtype

    def made(theta: np.ndarray, with_offsets: bool) -> np.ndarray:
        with torch.no_grad():
            out = model(
                betas=torch.as_tensor(betas, dtype=dtype)[None],
                pose=torch.as_tensor(theta, dtype=dtype)[None],
                offsets=torch.as_tensor(offsets, dtype=dtype)[None] if with_offsets else None,
            )
        vertices: np.ndarray = out.vertices[0].double().numpy()
        return vertices

    target = named_pose(model, "bend-forward")
    mesh, smooth = reposed(model, betas, pose, made(pose, True), target)
    np.testing.assert_allclose(mesh.vertices, made(target, True), atol=2e-5)
    np.testing.assert_allclose(smooth.vertices, made(target, False), atol=2e-5)
    same, _ = reposed(model, betas, pose, made(pose, True), pose)
    np.testing.assert_allclose(same.vertices, made(pose, True), atol=2e-5)
