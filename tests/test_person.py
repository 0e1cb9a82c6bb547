"""What can be a person: the geometric checks before any fit (lines, poles,
planes, volumes, two people refused; people in scanner meshes and depth
clouds of any density accepted), outliers, units and the body-topology
shortcut. Fast: no registration runs here (test_registration has those)."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

from sizer import body
from sizer.apps.parse import check_registration
from sizer.cli import _signed_values, build_parser, main
from sizer.data.synth.capture import depth_cloud, scanner_mesh
from sizer.registration import check_person, person_evidence, prepare_scan
from sizer.registration.person import registration_problem
from sizer.registration.scan import detect_units

Rest = tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]


@pytest.fixture(scope="module")
def model() -> body.BodyModel:
    return body.load()


@pytest.fixture(scope="module")
def rest(model: body.BodyModel) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    with torch.no_grad():
        out = model()
    joints = {name: out.joints[0, i].double().numpy() for i, name in enumerate(model.joint_names)}
    return out.vertices[0].double().numpy(), model.faces.numpy(), joints


def _line() -> np.ndarray:
    height = np.linspace(0.0, 1.7, 1000)
    return np.stack([np.zeros_like(height), np.zeros_like(height), height], axis=1)


def _pole(radius: float) -> np.ndarray:
    rng = np.random.default_rng(0)
    angle, height = rng.uniform(0, 2 * np.pi, 5000), rng.uniform(0.0, 1.7, 5000)
    return np.stack([radius * np.cos(angle), radius * np.sin(angle), height], axis=1)


def _box_cloud(points: int) -> np.ndarray:
    return np.random.default_rng(1).uniform([0, 0, 0], [0.5, 0.3, 1.7], (points, 3))


def _plane() -> np.ndarray:
    rng = np.random.default_rng(2)
    width, height = rng.uniform(0, 0.5, 5000), rng.uniform(0, 1.7, 5000)
    return np.stack([width, np.zeros_like(width), height], axis=1)


@pytest.mark.parametrize(
    ("make", "seen"),
    [
        (_line, "a line or a pole"),
        (lambda: _pole(0.05), "a line or a pole"),
        (lambda: _box_cloud(20_000), "fill a volume"),
        (lambda: _box_cloud(1_000), "fill a volume"),
        (_plane, "flat"),
    ],
)
def test_shapes_no_person_has_are_refused_by_name(
    make: Callable[[], np.ndarray], seen: str
) -> None:
    scan = prepare_scan(make())
    with pytest.raises(ValueError, match=f"does not look like a person: .*{seen}"):
        check_person(scan)


def test_two_people_are_refused(rest: Rest) -> None:
    vertices, faces, _ = rest
    beside = vertices + np.array([0.8, 0.0, 0.0])
    both = np.concatenate([vertices, beside])
    scan = prepare_scan(both, np.concatenate([faces, faces + len(vertices)]))
    with pytest.raises(ValueError, match=r"two separate parts of similar size \(50 % and 50 %"):
        check_person(scan)


def test_people_pass_as_scanner_meshes_and_clouds_sparse_or_dense(
    rest: Rest,
) -> None:
    vertices, faces, joints = rest
    mesh = scanner_mesh(vertices, faces, joints, seed=3)
    captures = [
        prepare_scan(mesh.vertices, mesh.faces),
        prepare_scan(depth_cloud(vertices, faces, seed=3).vertices),
        # A fused depth camera's cloud: dense, with noise over its spacing.
        prepare_scan(depth_cloud(vertices, faces, seed=4, spacing=0.002, noise=0.008).vertices),
        prepare_scan(depth_cloud(vertices, faces, seed=5, spacing=0.02).vertices),
    ]
    for scan in captures:
        evidence = check_person(scan)
        length, across, depth = evidence.extents
        assert 1.5 < length < 1.8
        assert across > 0.3 * length
        assert depth > 0.15 * length
        assert evidence.fill < 0.3
    # The one-sided clouds fall apart at the hands (visibility by normals),
    # in small parts only.
    assert person_evidence(captures[1]).parts[1] < 0.15


def test_a_vertex_at_1e15_is_an_outlier_not_a_hang(
    rest: Rest,
) -> None:
    vertices, faces, _ = rest
    points = np.concatenate([vertices * 1000.0, [[1e15, 0.0, 0.0]]])
    scan = prepare_scan(points, faces)
    assert (scan.units, scan.up) == ("mm", "+z")
    assert scan.removed["outliers"] == 1
    assert not scan.kept[-1]
    np.testing.assert_allclose(scan.vertices, vertices, atol=1e-5)
    check_person(scan)


def test_inches_and_the_documented_heights_are_read(
    rest: Rest,
) -> None:
    vertices, _, _ = rest
    assert detect_units(vertices / 0.0254, "+z") == "in"  # 66.7 units: not a 0.67 m child in cm
    assert detect_units(vertices * 100.0, "+z") == "cm"
    for metres in (0.6, 2.3):
        assert detect_units(vertices * metres / np.ptp(vertices[:, 2]), "+z") == "m"
    with pytest.raises(ValueError, match=r"no unit makes it a person's 0.5-2.5 m \(give --units"):
        detect_units(vertices * 10.0, "+z")


def test_a_body_topology_mesh_takes_no_shortcut(model: body.BodyModel, rest: Rest) -> None:
    vertices, _, _ = rest
    assert registration_problem(vertices, model) is None
    y_up = vertices @ np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]).T
    turned = vertices @ np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]).T
    shuffled = np.random.default_rng(0).permutation(vertices)
    for moved, why in [
        (vertices * 1000.0, "not in metres: 1e\\+03x .* \\(in millimetres"),
        (y_up, "not Z up"),
        (turned, "not facing -Y: .* facing 90°"),
        (shuffled, "not a body"),
    ]:
        problem = registration_problem(moved, model)
        assert problem is not None
        assert re.search(why, problem), problem
        with pytest.raises(ValueError, match="has the body's vertex count but is not"):
            check_registration(moved.astype(np.float32), model)


def test_signed_up_axes_parse_as_shown_in_the_usage() -> None:
    assert _signed_values(["register", "s.ply", "--up", "-z", "-o", "out"]) == [
        "register",
        "s.ply",
        "--up=-z",
        "-o",
        "out",
    ]
    args = build_parser().parse_args(_signed_values(["register", "s.ply", "-o", "o", "--up", "-z"]))
    assert args.up == "-z"
    args = build_parser().parse_args(["measure", "s.ply", "--units", "in"])
    assert args.units == "in"


def test_running_out_of_memory_is_one_line_and_exit_2(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from sizer.cli import apps

    def exhausted(args: object) -> int:
        raise MemoryError

    monkeypatch.setattr(apps, "_register", exhausted)
    assert main(["register", "scan.ply", "-o", "out"]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1
    assert error.startswith("sizer register: error: out of memory")


@pytest.mark.parametrize(("make", "seen"), [(_line, "a line or a pole"), (_plane, "flat")])
def test_the_command_refuses_with_one_line_and_exit_2(
    make: Callable[[], np.ndarray],
    seen: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from sizer import io

    path = tmp_path / "scan.ply"
    io.save_mesh(path, (1000.0 * make()).astype(np.float32), np.zeros((0, 3), dtype=np.int64))
    assert main(["register", str(path), "-o", str(tmp_path / "out"), "--up", "+z"]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1
    assert f"does not look like a person: {seen}" in error
    assert "read as mm, up +z" in error
    assert not (tmp_path / "out").exists()


def test_measure_takes_a_registration_made_before(
    model: body.BodyModel,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """`sizer measure` on a registration folder measures its body without
    fitting; on a raw scan, the body the registration fitted (and warns when
    it did not converge)."""
    import json
    from types import SimpleNamespace

    from sizer.cli import apps

    betas = model.sample_betas(1, seed=4)
    pose = torch.zeros(1, model.num_joints, 3, dtype=model.template.dtype)
    pose[0, model.joint_names.index("left_knee"), 0] = 0.3
    with torch.no_grad():
        posed = model(betas=betas, pose=pose)
    vertices, joints = posed.vertices[0].numpy(), posed.joints[0].numpy()
    expected = body.measure(
        vertices, model.faces.numpy(), joints, model.joint_names, model.region_labels.numpy()
    ).as_dict()
    folder = tmp_path / "registered"
    folder.mkdir()
    parameters = {"betas": betas[0].tolist(), "pose": pose[0].tolist(), "trans": [0.0] * 3}
    (folder / "registration.json").write_text(json.dumps(parameters))
    for where in (folder, folder / "registration.json"):
        assert main(["measure", str(where), "--json"]) == 0
        measured = json.loads(capsys.readouterr().out)
        assert measured == pytest.approx(expected, abs=1e-3)

    def registered(args: object, body_model: object) -> tuple[SimpleNamespace, None, None]:
        fitted = SimpleNamespace(
            body_vertices=vertices, joints=joints, converged=False, message="far off"
        )
        return fitted, None, None

    monkeypatch.setattr(apps, "_register_scan", registered)
    assert main(["measure", str(tmp_path / "scan.ply"), "--json"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out) == pytest.approx(expected, abs=1e-3)
    assert "did not converge: far off" in out.err
    (folder / "registration.json").write_text(json.dumps({"betas": [0.0]}))
    assert main(["measure", str(folder)]) == 2
    assert "not a parse.json or registration.json" in capsys.readouterr().err
