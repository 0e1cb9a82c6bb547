"""Raw scans registered to the body model: preparation (units, up axis,
floor, debris), bad input, and whole registrations of captures with a
known answer — scanner meshes and depth clouds made from the tiny
preset's samples (their own topology, noise, holes, floor, a random
heading, millimetres, Y up) and the bare body."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
import trimesh

from sizer import body, garments, io
from sizer.body.poses import named_pose, posed_subject, reposed
from sizer.data import read_manifest
from sizer.data.synth.capture import Capture, camera_cloud, depth_cloud, scanner_mesh
from sizer.data.synth.scan import scan_like
from sizer.geometry import MeshBVH, PointTree
from sizer.registration import Registration, prepare_scan, register
from sizer.registration.scan import _up_rotation

# Turning the body frame (Z up) into each of these frames, with a scale.
FRAMES = [("m", "+z", 1.0), ("cm", "+y", 100.0), ("mm", "-y", 1000.0), ("mm", "+x", 1000.0)]


@pytest.fixture(scope="module")
def model() -> body.BodyModel:
    return body.load()


@pytest.fixture(scope="module")
def rest_body(model: body.BodyModel) -> tuple[np.ndarray, np.ndarray]:
    with torch.no_grad():
        vertices = model(betas=torch.zeros(1, model.num_betas)).vertices[0].numpy()
    return vertices.astype(np.float64), model.faces.numpy()


def _in_frame(points: np.ndarray, up: str, scale: float) -> np.ndarray:
    # The inverse of the rotation that prepare_scan applies for `up`.
    rotation = _up_rotation(up)
    return scale * points @ rotation  # == (rotation.T @ p) per row


@pytest.mark.parametrize(("units", "up", "scale"), FRAMES)
def test_units_and_up_are_found(
    rest_body: tuple[np.ndarray, np.ndarray], units: str, up: str, scale: float
) -> None:
    vertices, faces = rest_body
    scan = prepare_scan(_in_frame(vertices, up, scale), faces)
    assert (scan.units, scan.up) == (units, up)
    # The prepared frame is metres, Z up: the body's own, up to nothing.
    np.testing.assert_allclose(scan.vertices, vertices, atol=1e-5)
    # And the same without faces.
    cloud = prepare_scan(_in_frame(vertices, up, scale))
    assert (cloud.units, cloud.up) == (units, up)
    assert cloud.faces is None


def test_floor_and_debris_are_removed(rest_body: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = rest_body
    floor_height = vertices[:, 2].min()
    grid = np.linspace(-0.8, 0.8, 60)
    x, y = np.meshgrid(grid, grid)
    floor = np.stack([x.ravel(), y.ravel(), np.full(x.size, floor_height - 0.002)], axis=1)
    rng = np.random.default_rng(0)
    debris = rng.normal(0.0, 0.01, (40, 3)) + np.array([0.9, 0.6, 0.3])
    points = np.concatenate([vertices, floor, debris])
    scan = prepare_scan(points)  # a cloud: components come from the grid
    assert not scan.kept[len(vertices) :].any()
    soles = vertices[:, 2] < floor_height + 0.012
    assert scan.kept[: len(vertices)][~soles].all()
    assert scan.removed["floor"] >= len(floor)
    assert scan.removed["debris"] == len(debris)
    # A mesh: the floor and a floating triangle are their own components.
    mesh_points = np.concatenate([vertices, debris[:3]])
    mesh_faces = np.concatenate([faces, [[len(vertices), len(vertices) + 1, len(vertices) + 2]]])
    meshed = prepare_scan(mesh_points, mesh_faces)
    assert meshed.kept[: len(vertices)].all()
    assert not meshed.kept[len(vertices) :].any()
    assert meshed.faces is not None
    assert len(meshed.faces) == len(faces)


def test_bad_scans_are_refused(rest_body: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = rest_body
    with pytest.raises(ValueError, match=r"expected shape \(V, 3\)"):
        prepare_scan(np.zeros((0,)))
    with pytest.raises(ValueError, match="a person needs at least"):
        prepare_scan(vertices[:12])
    broken = vertices.copy()
    broken[5, 1] = np.nan
    with pytest.raises(ValueError, match="row 5 is not finite"):
        prepare_scan(broken, faces)
    with pytest.raises(ValueError, match=r"no unit makes it a person.s 0\.5-2\.5 m"):
        prepare_scan(vertices * 10.0)  # 17 m tall
    with pytest.raises(ValueError, match="units: expected"):
        prepare_scan(vertices, units="inch")
    with pytest.raises(ValueError, match="up: expected"):
        prepare_scan(vertices, up="y")


def test_a_cube_is_no_person(model: body.BodyModel) -> None:
    # A 1.2 m box sampled densely enough to pass the point count.
    rng = np.random.default_rng(1)
    points = rng.uniform(-0.6, 0.6, (6000, 3))
    side = rng.integers(0, 3, 6000)
    points[np.arange(6000), side] = np.sign(rng.uniform(-1, 1, 6000)) * 0.6
    with pytest.raises(ValueError, match="does not look like a person"):
        register(points, body=model)


def test_a_fat_pole_is_no_person(model: body.BodyModel) -> None:
    """30 cm across, closed: person-sized to the shape checks, but the
    fitted body leaves 39 % of it unexplained (a warning once, exit 0)."""
    pole = trimesh.creation.cylinder(radius=0.15, height=1.7, sections=64)
    pole = pole.subdivide().subdivide()
    with pytest.raises(ValueError, match="does not look like a person: the body fitted to it"):
        register(pole.vertices, pole.faces, body=model)


def test_a_lone_garment_is_no_person(model: body.BodyModel) -> None:
    """A body wraps a lone t-shirt closely (most of its points lie within
    `FAR` of the torso), but not within the shirt's height."""
    tpl = garments.template("t-shirt", model)
    betas = model.sample_betas(3, seed=2)
    for index in range(3):
        shirt = garments.garment_vertices(model, tpl, betas[index : index + 1])[0].numpy()
        with pytest.raises(ValueError, match="does not look like a person"):
            register(shirt, tpl.faces, body=model)


def _joints(model: body.BodyModel, sample: Any) -> dict[str, np.ndarray]:
    with torch.no_grad():
        out = model(
            betas=torch.as_tensor(sample["betas"], dtype=torch.float32)[None],
            pose=torch.as_tensor(sample["pose"], dtype=torch.float32)[None],
            trans=torch.as_tensor(sample["trans"], dtype=torch.float32)[None],
        )
    return {name: out.joints[0, i].double().numpy() for i, name in enumerate(model.joint_names)}


def _errors(registration: Registration, capture: Capture, truth: np.ndarray) -> np.ndarray:
    """Per-vertex distance (mm) of the registration, back in the capture's
    frame, to the true registration there."""
    mapped = registration.to_scan(registration.vertices)
    errors: np.ndarray = np.linalg.norm(mapped - capture.from_body(truth), axis=1)
    return errors


def _facing_error(registration: Registration, capture: Capture, truth_pose: np.ndarray) -> float:
    """Angle (deg) between the fitted and the true forward directions, in
    the capture's frame."""
    forward = np.array([0.0, -1.0, 0.0])
    fitted = np.linalg.inv(registration.scan_to_body[:3, :3]) @ _rotate(
        registration.pose[0], forward
    )
    true = capture.to_capture[:3, :3] @ _rotate(truth_pose[0], forward)
    fitted, true = fitted / np.linalg.norm(fitted), true / np.linalg.norm(true)
    return float(np.degrees(np.arccos(np.clip(fitted @ true, -1.0, 1.0))))


def _rotate(axis_angle: np.ndarray, vector: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(axis_angle))
    if angle < 1e-12:
        return vector
    axis = axis_angle / angle
    rotated: np.ndarray = (
        vector * np.cos(angle)
        + np.cross(axis, vector) * np.sin(angle)
        + axis * (axis @ vector) * (1 - np.cos(angle))
    )
    return rotated


@pytest.fixture(scope="module")
def samples(tiny_dataset: Path) -> list[Any]:
    entries = read_manifest(tiny_dataset).samples
    # Two subjects, the shortest and the tallest of the three.
    return [np.load(tiny_dataset / entries[index].file) for index in (0, 8)]


def test_scanner_meshes_register_to_their_true_registrations(
    model: body.BodyModel, samples: list[Any]
) -> None:
    for index, sample in enumerate(samples):
        capture = scanner_mesh(
            sample["scan/vertices"], sample["scan/faces"], _joints(model, sample), seed=31 + index
        )
        registration = register(capture.vertices, capture.faces, body=model)
        assert registration.converged, registration.message
        assert (registration.units, registration.up) == ("mm", "+y")
        assert registration.removed["floor"] > 0
        errors = _errors(registration, capture, sample["registration"])
        assert errors.mean() <= 10.0, errors.mean()
        assert np.percentile(errors, 95) <= 30.0
        assert 1000 * registration.residuals.mean() <= 3.0
        assert _facing_error(registration, capture, sample["pose"]) < 20.0
        # The offsets are the model's D: the model reproduces the registration.
        with torch.no_grad():
            again = model(
                betas=torch.as_tensor(registration.betas)[None],
                pose=torch.as_tensor(registration.pose)[None],
                offsets=torch.as_tensor(registration.offsets)[None],
            ).vertices[0]
        np.testing.assert_allclose(again.numpy(), registration.vertices, atol=1e-4)


@pytest.mark.parametrize("seed", [78, 79])
def test_legs_in_trousers_get_their_length_from_the_feet(
    model: body.BodyModel, samples: list[Any], seed: int
) -> None:
    """Captures of the tallest subject whose legs the fit left 6 cm short
    while the normal test dropped the matches of the scan's feet (11-14
    mm mean error, the feet flexed down to reach the scan)."""
    sample = samples[1]
    joints = _joints(model, sample)
    capture = scanner_mesh(sample["scan/vertices"], sample["scan/faces"], joints, seed=seed)
    registration = register(capture.vertices, capture.faces, body=model)
    assert _errors(registration, capture, sample["registration"]).mean() <= 8.0
    to_body = registration.scan_to_body
    true_ankle = to_body[:3, :3] @ capture.from_body(joints["left_ankle"][None])[0] + to_body[:3, 3]
    fitted_ankle = registration.joints[model.joint_names.index("left_ankle")]
    assert abs(fitted_ankle[2] - true_ankle[2]) < 0.02


def test_a_bare_body_gets_small_offsets(model: body.BodyModel, samples: list[Any]) -> None:
    sample = samples[0]
    scan_vertices, scan_faces = scan_like(sample["body"], model.faces.numpy(), seed=5)
    capture = scanner_mesh(scan_vertices, scan_faces, _joints(model, sample), seed=9)
    # As a user holding the scan in trimesh would pass it.
    scan = trimesh.Trimesh(capture.vertices, capture.faces, process=False)
    registration = register(scan, body=model)
    as_trimesh = registration.to_trimesh()
    np.testing.assert_array_equal(as_trimesh.vertices, registration.vertices)
    np.testing.assert_array_equal(as_trimesh.faces, model.faces.numpy())
    np.testing.assert_array_equal(registration.body_mesh().vertices, registration.body_vertices)
    assert 1000 * registration.body_residuals.mean() <= 5.0
    offsets = np.linalg.norm(registration.vertices - registration.body_vertices, axis=1)
    assert 1000 * offsets.mean() <= 5.0
    assert _errors(registration, capture, sample["body"]).mean() <= 10.0


def test_a_depth_cloud_registers(model: body.BodyModel, samples: list[Any]) -> None:
    sample = samples[1]
    capture = depth_cloud(sample["registration"], model.faces.numpy(), seed=3)
    assert capture.faces is None
    registration = register(trimesh.PointCloud(capture.vertices), body=model)
    assert 1000 * registration.residuals.mean() <= 10.0
    assert _facing_error(registration, capture, sample["pose"]) < 30.0


def _subject(
    model: body.BodyModel, pose: str, shape: str
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    subject = posed_subject(model, pose, shape)
    return subject.vertices, subject.joints


def test_a_person_bending_forward_in_any_orientation_registers(model: body.BodyModel) -> None:
    """Bent 75° forward, the capture's axes turned every way, no floor: the
    A-pose start and the longest axis as up were 72 % off (refused)."""
    truth, joints = _subject(model, "bend-forward", "mean")
    faces = model.faces.numpy()
    scan_vertices, scan_faces = scan_like(truth, faces, seed=6)
    capture = scanner_mesh(scan_vertices, scan_faces, joints, 6, orientation="any", floor=False)
    registration = register(capture.vertices, capture.faces, body=model, bare=True)
    assert 1000 * registration.residuals.mean() <= 3.0
    assert 1000 * np.percentile(registration.residuals, 95) <= 8.0
    assert _errors(registration, capture, truth).mean() <= 10.0
    fitted = registration.to_scan(registration.joints)
    true_joints = capture.from_body(np.stack([joints[name] for name in model.joint_names]))
    assert np.linalg.norm(fitted - true_joints, axis=1).mean() <= 30.0  # mm: faces and stands right


def test_a_person_on_a_floor_turned_any_way_registers(model: body.BodyModel) -> None:
    """The capture's axes turned every way with the floor under the feet:
    the floor, found off the axes, says which way is up (taken for no
    floor, it and the person were 80 % off and refused)."""
    truth, joints = _subject(model, "a-pose", "mean")
    faces = model.faces.numpy()
    scan_vertices, scan_faces = scan_like(truth, faces, seed=3)
    capture = scanner_mesh(scan_vertices, scan_faces, joints, 3, orientation="any")
    registration = register(capture.vertices, capture.faces, body=model, bare=True)
    assert registration.removed["floor"] > 5000  # the whole floor grid
    assert 1000 * registration.residuals.mean() <= 3.0
    assert _errors(registration, capture, truth).mean() <= 10.0
    true_up = capture.to_capture[:3, :3] @ np.array([0.0, 0.0, 1.0])
    fitted_up = np.linalg.inv(registration.scan_to_body[:3, :3]) @ np.array([0.0, 0.0, 1.0])
    cosine = fitted_up @ true_up / (np.linalg.norm(fitted_up) * np.linalg.norm(true_up))
    assert np.degrees(np.arccos(min(1.0, cosine))) < 1.0


def test_a_heavy_bare_body_is_reached_by_the_smooth_body(model: body.BodyModel) -> None:
    """+4 σ of girth, -1 σ of height, bare: the smooth body itself fits the
    belly and breasts (with the clothing weights it stayed 61 mm inside in
    the worst 10 cm patch)."""
    truth, joints = _subject(model, "a-pose", "heavier")
    faces = model.faces.numpy()
    capture = scanner_mesh(*scan_like(truth, faces, seed=2), joints, seed=2)
    registration = register(capture.vertices, capture.faces, body=model, bare=True)
    to_body = registration.scan_to_body
    true_in_body = capture.from_body(truth) @ to_body[:3, :3].T + to_body[:3, 3]
    gaps = MeshBVH(true_in_body, faces).closest_points(registration.body_vertices).distances
    assert 1000 * gaps.mean() <= 8.0
    tree = PointTree(registration.body_vertices)
    near = tree.nearest(registration.body_vertices[::7], 64)
    patches = [
        gaps[index][distance < 0.05].mean()
        for index, distance in zip(near.indices, near.distances, strict=True)
    ]
    assert 1000 * max(patches) <= 10.0
    assert 1000 * registration.residuals.mean() <= 3.0


def test_a_clothed_person_with_raised_arms_registers(
    model: body.BodyModel, samples: list[Any]
) -> None:
    """A sewn tee and trousers moved into the arms-up pose: the A-pose start
    scored within 2 % of the arms-up one and, kept, left the arms down
    (scan -> registration 38 mm, 350 mm from the true vertices)."""
    sample = samples[0]
    target = named_pose(model, "arms-up")
    target[0] = sample["pose"][0]
    clothed, smooth = reposed(
        model, sample["betas"], sample["pose"], sample["registration"], target
    )
    faces = model.faces.numpy()
    capture = scanner_mesh(*scan_like(clothed.vertices, faces, seed=4), clothed.joints, seed=4)
    registration = register(capture.vertices, capture.faces, body=model)
    assert 1000 * registration.residuals.mean() <= 3.0
    assert _errors(registration, capture, clothed.vertices).mean() <= 10.0
    wrists = [model.joint_names.index(name) for name in ("left_wrist", "right_wrist")]
    fitted = registration.to_scan(registration.joints[wrists])
    true = capture.from_body(
        np.stack([smooth.joints[name] for name in ("left_wrist", "right_wrist")])
    )
    assert np.linalg.norm(fitted - true, axis=1).max() <= 40.0  # mm


def test_cloth_hanging_off_a_person_bending_forward_is_registered(
    model: body.BodyModel, samples: list[Any]
) -> None:
    """A sewn tee and trousers bent forward: the tee hangs off the torso
    where no body vertex's closest scan point reaches it, so only the scan
    samples' own pull covers it (`OffsetSettings.scan_weight`; without it
    scan -> registration p95 9.2 mm)."""
    sample = samples[0]
    target = named_pose(model, "bend-forward")
    target[0] = sample["pose"][0]
    clothed, _ = reposed(model, sample["betas"], sample["pose"], sample["registration"], target)
    faces = model.faces.numpy()
    capture = scanner_mesh(*scan_like(clothed.vertices, faces, seed=5), clothed.joints, seed=5)
    registration = register(capture.vertices, capture.faces, body=model)
    assert 1000 * registration.residuals.mean() <= 3.0
    assert 1000 * np.percentile(registration.residuals, 95) <= 8.0
    assert _errors(registration, capture, clothed.vertices).mean() <= 10.0


def test_three_depth_cameras_see_a_walking_person(model: body.BodyModel) -> None:
    truth, _ = _subject(model, "walk", "slim")
    capture = camera_cloud(truth, model.faces.numpy(), seed=3, cameras=3)
    registration = register(capture.vertices, None, body=model, bare=True)
    assert registration.removed["floor"] == 0  # a walking step's soles are no floor
    assert 1000 * registration.residuals.mean() <= 8.0
    assert _errors(registration, capture, truth).mean() <= 10.0


def _sizer(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sizer", *args], capture_output=True, text=True, timeout=600
    )


def test_register_and_measure_commands(
    model: body.BodyModel, samples: list[Any], tmp_path: Path
) -> None:
    sample = samples[1]
    capture = scanner_mesh(
        sample["scan/vertices"], sample["scan/faces"], _joints(model, sample), seed=77
    )
    scan_path = tmp_path / "scan.ply"
    io.save_mesh(scan_path, capture.vertices.astype(np.float32), capture.faces)
    out = tmp_path / "registered"
    result = _sizer("register", str(scan_path), "-o", str(out))
    assert result.returncode == 0, result.stderr
    for name in ("registration.obj", "body.obj", "registration.json", "registration.png"):
        assert (out / name).is_file(), name
    summary = json.loads((out / "registration.json").read_text())
    assert summary["units"] == "mm"
    assert summary["up"] == "+y"
    assert summary["converged"]
    assert summary["residual_mm"]["mean"] <= 3.0
    registered = io.load_mesh(out / "registration.obj").vertices.astype(np.float64)
    to_body = np.array(summary["scan_to_body"])
    back = (registered - to_body[:3, 3]) @ np.linalg.inv(to_body[:3, :3]).T
    errors = np.linalg.norm(back - capture.from_body(sample["registration"]), axis=1)
    assert errors.mean() <= 10.0
    # Measured on the registered body (the folder just written: no fit
    # again): close to the true body's measures.
    measured = _sizer("measure", str(out), "--json")
    assert measured.returncode == 0, measured.stderr
    values = json.loads(measured.stdout)
    truth = body.measure(
        sample["body"],
        model.faces.numpy(),
        np.stack(list(_joints(model, sample).values())),
        model.joint_names,
        model.region_labels.numpy(),
    ).as_dict()
    assert set(values) == set(truth)
    # Under a loose tee the waist is the least certain: the cloth hangs
    # 15-20 cm of ease around it (docs/registration.md).
    for key, tolerance in (
        ("height_cm", 2.0),
        ("chest_cm", 4.0),
        ("hip_cm", 5.0),
        ("waist_cm", 7.0),
    ):
        assert abs(values[key] - truth[key]) < tolerance, (key, values[key], truth[key])
    # `parse` takes the raw scan too: registered first, then parsed.
    parsed = tmp_path / "parsed"
    result = _sizer("parse", str(scan_path), "-o", str(parsed), "--classes", "t-shirt", "pants")
    assert result.returncode == 0, result.stderr
    assert "a raw scan, registered" in result.stderr
    assert (parsed / "registration" / "registration.json").is_file()
    for name in ("body.obj", "t-shirt.obj", "pants.obj", "parse.json"):
        assert (parsed / name).is_file(), name
    # Bad input: one line, exit 2.
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\n")
    failed = _sizer("register", str(empty), "-o", str(tmp_path / "none"))
    assert failed.returncode == 2
    assert failed.stderr.strip().count("\n") == 0
    assert "no vertices" in failed.stderr
