"""The floor under a scan, found in any orientation (`sizer.registration.floor`
through `prepare_scan`): its normal is the person's up, its points are
removed, and a person's own flat parts or a wall behind them are no floor."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sizer import body
from sizer.body.poses import posed_subject
from sizer.data.synth.capture import camera_cloud
from sizer.geometry import axis_angle_to_matrix
from sizer.registration import prepare_scan


@pytest.fixture(scope="module")
def model() -> body.BodyModel:
    return body.load()


@pytest.fixture(scope="module")
def standing(model: body.BodyModel) -> tuple[np.ndarray, np.ndarray]:
    with torch.no_grad():
        vertices = model(betas=torch.zeros(1, model.num_betas)).vertices[0].numpy()
    return vertices.astype(np.float64), model.faces.numpy().astype(np.int64)


def _plane(
    centre: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    sizes: tuple[float, float],
    spacing: float = 0.02,
) -> tuple[np.ndarray, np.ndarray]:
    """A grid of triangles spanned by the unit vectors `first` and `second`
    about `centre`, `sizes` long along them."""
    rows, columns = (int(size / spacing) + 1 for size in sizes)
    grid_b, grid_a = np.meshgrid(
        np.linspace(-sizes[1] / 2, sizes[1] / 2, rows),
        np.linspace(-sizes[0] / 2, sizes[0] / 2, columns),
        indexing="ij",
    )  # (rows, columns): along `second`, then `first`
    points = centre + grid_a.reshape(-1, 1) * first + grid_b.reshape(-1, 1) * second
    corner = (np.arange(rows - 1)[:, None] * columns + np.arange(columns - 1)[None, :]).ravel()
    quads = np.stack([corner, corner + 1, corner + columns + 1, corner + columns], axis=1)
    return points, np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])


def _on_floor(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """The body with a 1.4 m floor 2 mm under its soles (body frame); and
    how many of the points are the floor's (the last ones)."""
    centre = np.array([vertices[:, 0].mean(), vertices[:, 1].mean(), vertices[:, 2].min() - 0.002])
    floor, floor_faces = _plane(centre, np.eye(3)[0], np.eye(3)[1], (1.4, 1.4))
    points = np.concatenate([vertices, floor])
    triangles = np.concatenate([faces, floor_faces + len(vertices)])
    return points, triangles, len(floor)


def _rotation(seed: int) -> np.ndarray:
    """A uniformly random proper rotation (3, 3): the QR of a Gaussian matrix."""
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    cosine = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return float(np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0))))


@pytest.mark.parametrize("seed", range(4))
def test_a_floor_turned_any_way_is_found_and_removed(
    standing: tuple[np.ndarray, np.ndarray], seed: int
) -> None:
    points, triangles, floor_points = _on_floor(*standing)
    turn = _rotation(seed)
    captured = 1000.0 * points @ turn.T  # mm, turned
    true_up = turn @ np.array([0.0, 0.0, 1.0])
    for faces in (triangles, None):  # a mesh, and the same points as a cloud
        scan = prepare_scan(captured, faces)
        assert scan.floor is not None
        assert _angle(scan.floor.normal, true_up) < 0.2
        # The prepared frame's up is the person's.
        assert _angle(scan.to_frame[:3, :3] @ true_up, np.array([0.0, 0.0, 1.0])) < 0.2
        assert scan.units == "mm"
        assert not scan.kept[-floor_points:].any()  # every floor point went
        # Only the soles (within 1 cm of the floor) went with it.
        soles = standing[0][:, 2] < standing[0][:, 2].min() + 0.012
        assert scan.kept[: len(standing[0])][~soles].all()


def test_a_level_floor_is_the_axis_itself(standing: tuple[np.ndarray, np.ndarray]) -> None:
    points, triangles, _ = _on_floor(*standing)
    z_up_to_y_up = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    scan = prepare_scan(points @ z_up_to_y_up.T, triangles)
    assert scan.up == "+y"
    assert scan.floor is not None
    np.testing.assert_array_equal(scan.floor.normal, [0.0, 1.0, 0.0])


def test_a_tilted_floor_names_the_up_it_gives(standing: tuple[np.ndarray, np.ndarray]) -> None:
    points, triangles, _ = _on_floor(*standing)
    lean = axis_angle_to_matrix(np.radians(20.0) * np.array([1.0, 0.0, 0.0]))
    scan = prepare_scan(points @ lean.T, triangles)
    up = lean @ np.array([0.0, 0.0, 1.0])
    named = [float(value) for value in scan.up.strip("()").split(",")]
    np.testing.assert_allclose(named, up, atol=0.005)


@pytest.mark.parametrize("seed", range(3))
def test_a_body_alone_has_no_floor(standing: tuple[np.ndarray, np.ndarray], seed: int) -> None:
    vertices, faces = standing
    turn = _rotation(seed)
    assert prepare_scan(vertices @ turn.T, faces).floor is None
    assert prepare_scan(vertices @ turn.T).floor is None


def test_a_wall_behind_the_person_is_no_floor(standing: tuple[np.ndarray, np.ndarray]) -> None:
    """A wall is a wide plane with the person on one side, but they are a
    body's depth deep from it and a body tall across it. This one is wide
    enough that the person's back spans little of it."""
    vertices, faces = standing
    middle = 0.5 * (vertices[:, 2].min() + vertices[:, 2].max())
    centre = np.array([vertices[:, 0].mean(), vertices[:, 1].max() + 0.05, middle])
    wall, wall_faces = _plane(centre, np.eye(3)[0], np.eye(3)[2], (2.4, 2.4))
    scan = prepare_scan(
        np.concatenate([vertices, wall]), np.concatenate([faces, wall_faces + len(vertices)])
    )
    assert scan.floor is None
    assert scan.removed["floor"] == 0


def test_a_sheet_the_person_stands_through_is_no_floor(
    standing: tuple[np.ndarray, np.ndarray],
) -> None:
    """A wide plane at the hips has half the person on each side: taking it
    for the floor would throw the legs away as below it."""
    vertices, faces = standing
    middle = 0.5 * (vertices[:, 2].min() + vertices[:, 2].max())
    centre = np.array([vertices[:, 0].mean(), vertices[:, 1].mean(), middle])
    sheet, sheet_faces = _plane(centre, np.eye(3)[0], np.eye(3)[1], (1.4, 1.4))
    scan = prepare_scan(
        np.concatenate([vertices, sheet]), np.concatenate([faces, sheet_faces + len(vertices)])
    )
    assert scan.floor is None
    assert scan.removed["floor"] == 0


def test_one_cameras_view_of_a_bent_back_is_no_floor(model: body.BodyModel) -> None:
    """One depth camera sees a back bent forward as a wide, flat patch with
    all the rest of the view behind it; the arms and sides beside it reach
    as wide as it does, which a floor's feet do not (this capture was once
    read as standing on its own back)."""
    subject = posed_subject(model, "bend-forward", "mean")
    capture = camera_cloud(
        subject.vertices, model.faces.numpy(), seed=2, cameras=1, orientation="any"
    )
    scan = prepare_scan(capture.vertices)
    assert scan.floor is None
    assert scan.removed["floor"] == 0
