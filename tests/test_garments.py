"""Garment templates: mesh quality, body maps, boundaries, neighbourhoods,
and the garment function of eq. 3."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import torch

from sizer import body, garments
from sizer.body import REGIONS, BodyModel
from sizer.garments.template import build_geometry
from sizer.geometry import MeshBVH, face_normals

EXPECTED_LOOPS = {
    "t-shirt": {"neck", "hem", "left_cuff", "right_cuff"},
    "polo": {"neck", "hem", "left_cuff", "right_cuff"},
    "shirt": {"neck", "hem", "left_cuff", "right_cuff"},
    "dress-shirt": {"neck", "hem", "left_cuff", "right_cuff"},
    "hoodie": {"neck", "hem", "left_cuff", "right_cuff"},
    "vest": {"neck", "hem", "left_armhole", "right_armhole"},
    "coat": {"neck", "left_cuff", "right_cuff", "left_hem", "right_hem"},
    "pants": {"waist", "left_hem", "right_hem"},
    "shorts": {"waist", "left_hem", "right_hem"},
    "skirt": {"waist", "hem"},
}
ALLOWED_REGIONS = {
    "upper": {"torso", "upper_arm", "lower_arm", "hips", "thigh", "neck"},
    "lower": {"torso", "hips", "thigh", "shin"},
}


@pytest.fixture(scope="module")
def model() -> BodyModel:
    return body.load("default", dtype="float64")


def test_the_ten_classes() -> None:
    assert len(garments.GARMENT_CLASSES) == 10
    assert set(EXPECTED_LOOPS) == set(garments.GARMENT_CLASSES)


def angles(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The smallest corner angle of each face, degrees."""
    corners = points[faces]
    smallest = np.full(len(faces), 180.0)
    for i in range(3):
        u = corners[:, (i + 1) % 3] - corners[:, i]
        w = corners[:, (i + 2) % 3] - corners[:, i]
        cosine = np.einsum("fc,fc->f", u, w) / (
            np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1)
        )
        smallest = np.minimum(smallest, np.degrees(np.arccos(np.clip(cosine, -1, 1))))
    return smallest


@pytest.mark.parametrize("name", garments.GARMENT_CLASSES)
def test_template_is_a_clean_mesh_on_the_body(model: BodyModel, name: str) -> None:
    template = garments.template(name, model)
    faces = template.faces
    assert template.num_vertices > 1000
    assert template.layer == garments.spec(name).layer
    # Edge-manifold and consistently oriented: every directed edge once,
    # every undirected edge in one or two faces.
    directed = Counter(
        (int(a), int(b)) for f in faces for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))
    )
    assert max(directed.values()) == 1
    undirected = Counter(tuple(sorted(edge)) for edge in directed)
    assert max(undirected.values()) <= 2
    assert set(np.unique(faces)) == set(range(template.num_vertices))
    # One connected piece.
    parent = list(range(template.num_vertices))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in undirected:
        parent[find(a)] = find(b)
    assert len({find(v) for v in range(template.num_vertices)}) == 1
    # Boundaries as the class says, each loop a closed chain of boundary edges.
    assert set(template.boundaries) == EXPECTED_LOOPS[name]
    boundary_edges = {edge for edge, count in undirected.items() if count == 1}
    loop_edges = set()
    for loop in template.boundaries.values():
        loop_edges |= {
            tuple(sorted((int(a), int(b)))) for a, b in zip(loop, np.roll(loop, -1), strict=True)
        }
    assert loop_edges == boundary_edges
    # Even triangles: no slivers, edges near the 12 mm target.
    rest = model().vertices[0].numpy()
    points = (
        np.einsum("mk,mkc->mc", template.body_barycentric, rest[template.body_indices])
        + template.rest_offsets
    )
    assert angles(points, faces).min() > 15.0
    edges = np.array(sorted(undirected))
    lengths = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1)
    assert 0.010 < np.median(lengths) < 0.014
    assert lengths.max() < 0.03
    # Faces point the way the body's do (outwards).
    if not np.any(template.rest_offsets):
        hits = MeshBVH(rest, model.faces.numpy()).closest_points(points[faces].mean(axis=1))
        body_normals = face_normals(rest, model.faces.numpy())[hits.face_ids]
        agreement = np.einsum("fc,fc->f", face_normals(points, faces), body_normals)
        assert np.mean(agreement > 0) > 0.999


@pytest.mark.parametrize("name", garments.GARMENT_CLASSES)
def test_body_map_anchors_and_neighbourhoods(model: BodyModel, name: str) -> None:
    template = garments.template(name, model)
    weights = template.body_weights.to_dense().numpy()
    assert weights.shape == (template.num_vertices, model.num_vertices)
    assert weights.min() >= 0
    np.testing.assert_allclose(weights.sum(1), 1.0, atol=1e-6)
    np.testing.assert_array_equal(template.anchors, weights.argmax(1))
    np.testing.assert_array_equal(
        template.covered_body_vertices, np.flatnonzero(weights.max(0) > 0)
    )
    regions = {REGIONS[i] for i in model.region_labels.numpy()[template.anchors]}
    allowed = set(ALLOWED_REGIONS[template.layer])
    if garments.spec(name).neckline > 0:
        allowed.add("head")  # a collar climbs the neck to where the head's weight starts
    assert regions <= allowed, regions
    np.testing.assert_allclose(template.skinning_weights.sum(1), 1.0, atol=1e-6)
    # 𝒩_i: K = 50 body vertices, anchor first, the row's support inside.
    assert template.neighbourhoods.shape == (template.num_vertices, garments.NEIGHBOURHOOD)
    np.testing.assert_array_equal(template.neighbourhoods[:, 0], template.anchors)
    for row in range(0, template.num_vertices, 97):
        support = set(template.body_indices[row][template.body_barycentric[row] > 0].tolist())
        assert support <= set(template.neighbourhoods[row].tolist())


def test_visible_skin_is_what_no_worn_garment_covers(model: BodyModel) -> None:
    outfit = ["t-shirt", "pants"]
    covered_by = [set(garments.template(name, model).covered_body_vertices) for name in outfit]
    skin = garments.visible_skin(outfit, model)
    assert skin.shape == (model.num_vertices,)
    assert set(np.flatnonzero(~skin)) == covered_by[0] | covered_by[1]
    assert garments.visible_skin([], model).all()


@pytest.mark.parametrize("name", ["t-shirt", "pants", "skirt"])
def test_garment_function_at_zero_offsets(model: BodyModel, name: str) -> None:
    template = garments.template(name, model)
    rng = np.random.default_rng(3)
    betas = model.sample_betas(2, seed=7)
    pose = torch.tensor(rng.uniform(-0.3, 0.3, (2, model.num_joints, 3)))
    trans = torch.tensor(rng.normal(size=(2, 3)))
    garment = garments.garment_vertices(model, template, betas, pose, trans)
    assert garment.shape == (2, template.num_vertices, 3)
    weights = template.body_weights.to_dense()
    if name != "skirt":
        # A body subset: the posed garment is the map applied to the posed body.
        posed_body = model(betas, pose, trans).vertices
        expected = torch.einsum("mv,bvc->bmc", weights, posed_body)
        torch.testing.assert_close(garment, expected, rtol=0, atol=2e-3)
    # At zero pose the rest garment is exactly the map plus its offsets.
    rest = garments.garment_vertices(model, template, betas)
    shaped = model(betas).vertices
    expected_rest = torch.einsum("mv,bvc->bmc", weights, shaped) + torch.tensor(
        template.rest_offsets
    )
    torch.testing.assert_close(rest, expected_rest, rtol=0, atol=1e-9)
    # Offsets move the rest garment before skinning.
    offsets = torch.zeros(2, template.num_vertices, 3, dtype=torch.float64)
    offsets[..., 2] = 0.01
    lifted = garments.garment_vertices(model, template, betas, garment_offsets=offsets)
    torch.testing.assert_close(lifted - rest, offsets, rtol=0, atol=1e-9)


def test_subset_garments_follow_the_body_exactly_in_a_pose(model: BodyModel) -> None:
    # For a body subset with one-hot-like rows the skinning of the garment is
    # the interpolated body skinning: within a few mm of the posed body map.
    template = garments.template("shorts", model)
    pose = torch.zeros(1, model.num_joints, 3, dtype=torch.float64)
    pose[0, model.joint_names.index("left_hip"), 0] = -0.8  # raise the left thigh
    garment = garments.garment_vertices(model, template, pose=pose)
    posed = torch.einsum("mv,bvc->bmc", template.body_weights.to_dense(), model(pose=pose).vertices)
    assert float((garment - posed).norm(dim=-1).max()) < 0.005


def test_shipped_templates_match_a_fresh_build(model: BodyModel) -> None:
    # Remeshing decisions can differ in the last bit between machines, so
    # this checks that the shipped file comes from the current rules, not
    # that it is bit-identical (rebuild: python training/build_templates.py).
    shipped = garments.template("shorts", model)
    fresh = build_geometry("shorts", model)
    assert abs(len(fresh.body_indices) / shipped.num_vertices - 1) < 0.01
    assert set(fresh.boundaries) == set(shipped.boundaries)
    rest = model().vertices[0].numpy()
    fresh_points = np.einsum("mk,mkc->mc", fresh.body_barycentric, rest[fresh.body_indices])
    shipped_points = np.einsum("mk,mkc->mc", shipped.body_barycentric, rest[shipped.body_indices])
    # Same hems: the lowest and highest points agree within a millimetre.
    for axis in range(3):
        assert abs(fresh_points[:, axis].min() - shipped_points[:, axis].min()) < 1e-3
        assert abs(fresh_points[:, axis].max() - shipped_points[:, axis].max()) < 1e-3


def test_templates_build_for_another_body(tmp_path: Path, model: BodyModel) -> None:
    # The default model written as an SMPL-layout file, made 5 % larger: a
    # body the shipped templates were not made for.
    data = model.data
    arrays = {
        "v_template": data.template * 1.05,
        "f": data.faces,
        "shapedirs": data.shapedirs,
        "J_regressor": data.joint_regressor,
        "weights": data.weights,
        "kintree_table": np.stack(
            [np.where(data.parents < 0, 2**32 - 1, data.parents), np.arange(24)]
        ),
    }
    np.savez(tmp_path / "big.npz", **arrays)  # type: ignore[arg-type]
    other = body.load(tmp_path / "big.npz", dtype="float64")
    shipped = garments.template("vest", model)
    built = garments.template("vest", other)
    assert set(built.boundaries) == EXPECTED_LOOPS["vest"]
    # 5 % larger at the same edge length: about 10 % more vertices.
    assert 1.0 < built.num_vertices / shipped.num_vertices < 1.25


def test_bad_input(model: BodyModel, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown garment class 'tshirt'"):
        garments.template("tshirt", model)
    with pytest.raises(ValueError, match="unknown garment class"):
        garments.spec("gown")
    template = garments.template("t-shirt", model)
    with pytest.raises(ValueError, match=r"garment_offsets: expected shape \(1, \d+, 3\)"):
        garments.garment_vertices(model, template, garment_offsets=torch.zeros(1, 10, 3))
    with pytest.raises(ValueError, match=r"betas: expected shape \(1, 20\)"):
        garments.garment_vertices(model, template, betas=torch.zeros(1, 5))
