"""trimesh interop: every function that takes a mesh takes a
`trimesh.Trimesh` (a `trimesh.PointCloud` where points suffice), gives
what it gives for the same arrays, and the conversions keep the vertex
order. trimesh's own attributes (area, face normals, unique edges,
connected components) are the reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from sizer import geometry, io, metrics, viz
from sizer.apps import parse_mesh
from sizer.body import REGIONS, default_body
from sizer.viewer import ViewerLayer, write_viewer


@pytest.fixture(scope="module")
def mesh() -> trimesh.Trimesh:
    vertices, faces = geometry.body_like(20, 24, seed=1)
    # process=False: trimesh would otherwise merge and reorder vertices.
    return trimesh.Trimesh(vertices.astype(np.float64), faces.astype(np.int64), process=False)


def test_conversions_keep_the_vertex_order(mesh: trimesh.Trimesh, tmp_path: Path) -> None:
    ours = io.Mesh.from_trimesh(mesh)
    assert ours.vertices.dtype == np.float32
    assert ours.faces.dtype == np.int32
    np.testing.assert_array_equal(ours.vertices, mesh.vertices.astype(np.float32))
    np.testing.assert_array_equal(ours.faces, mesh.faces)
    back = ours.to_trimesh()
    assert isinstance(back, trimesh.Trimesh)
    np.testing.assert_array_equal(back.vertices, ours.vertices)
    np.testing.assert_array_equal(back.faces, ours.faces)
    # Per-vertex UVs and file normals travel; UV seams cannot keep the order.
    uvs = np.random.default_rng(0).random((ours.num_vertices, 2)).astype(np.float32)
    textured = io.Mesh(ours.vertices, ours.faces, normals=None, uvs=uvs, uv_faces=ours.faces)
    np.testing.assert_allclose(textured.to_trimesh().visual.uv, uvs)
    carried = io.Mesh.from_trimesh(textured.to_trimesh()).uvs
    assert carried is not None
    np.testing.assert_allclose(carried, uvs)
    normals = geometry.vertex_normals(ours)
    with_normals = io.Mesh(ours.vertices, ours.faces, normals=normals).to_trimesh()
    np.testing.assert_allclose(with_normals.vertex_normals, normals, atol=1e-6)
    # save_mesh takes the Trimesh itself.
    io.save_mesh(tmp_path / "mesh.ply", mesh)
    loaded = io.load_mesh(tmp_path / "mesh.ply")
    np.testing.assert_array_equal(loaded.vertices, ours.vertices)
    np.testing.assert_array_equal(loaded.faces, ours.faces)
    with pytest.raises(ValueError, match=r"trimesh\.Trimesh"):
        io.Mesh.from_trimesh(np.zeros((3, 3)))


def test_measures_agree_with_trimesh(mesh: trimesh.Trimesh) -> None:
    assert geometry.surface_area(mesh) == pytest.approx(mesh.area, rel=1e-6)
    np.testing.assert_allclose(geometry.face_normals(mesh), mesh.face_normals, atol=1e-5)
    np.testing.assert_array_equal(
        geometry.mesh_edges(mesh), np.unique(np.sort(mesh.edges_unique, axis=1), axis=0)
    )
    two = trimesh.util.concatenate([mesh, mesh.copy().apply_translation([2.0, 0, 0])])
    labels = geometry.mesh_components(two)
    expected = trimesh.graph.connected_component_labels(two.edges_unique, len(two.vertices))
    assert len(np.unique(labels)) == len(np.unique(expected)) == 2
    # Same partition: each of our labels maps to exactly one of trimesh's.
    assert len({(a, b) for a, b in zip(labels, expected, strict=True)}) == 2


def test_every_mesh_function_takes_a_trimesh(mesh: trimesh.Trimesh) -> None:
    vertices, faces = mesh.vertices, mesh.faces
    points = geometry.points_near_surface(mesh, 200, max_offset=0.02, seed=3)
    np.testing.assert_array_equal(
        points, geometry.points_near_surface(vertices, faces, 200, max_offset=0.02, seed=3)
    )
    hits = geometry.closest_points(mesh, points)
    expected = geometry.closest_points(vertices, faces, points)
    np.testing.assert_array_equal(hits.points, expected.points)
    np.testing.assert_array_equal(hits.face_ids, expected.face_ids)
    np.testing.assert_array_equal(
        geometry.signed_distances(mesh, points), geometry.signed_distances(vertices, faces, points)
    )
    np.testing.assert_array_equal(
        geometry.MeshBVH(mesh).closest_points(points).distances, expected.distances
    )
    np.testing.assert_array_equal(
        geometry.vertex_normals(mesh), geometry.vertex_normals(vertices, faces)
    )
    np.testing.assert_array_equal(
        geometry.geodesic_distances(mesh, [0]), geometry.geodesic_distances(vertices, faces, [0])
    )
    knn = geometry.geodesic_knn(mesh, [0, 5], 4)
    np.testing.assert_array_equal(
        knn.indices, geometry.geodesic_knn(vertices, faces, [0, 5], 4).indices
    )
    sampled = geometry.sample_surface(mesh, 50, seed=2)
    np.testing.assert_array_equal(sampled[0], geometry.sample_surface(vertices, faces, 50, 2)[0])
    centre, up = vertices.mean(axis=0), np.array([0.0, 0.0, 1.0])
    assert geometry.girth(mesh, centre, up) == geometry.girth(vertices, faces, centre, up) > 0
    # Point sets: a PointCloud, or a mesh's vertices.
    cloud = trimesh.PointCloud(points)
    tree = geometry.PointTree(cloud)
    assert tree.num_points == len(points)
    np.testing.assert_array_equal(
        geometry.cloud_normals(cloud, k=8), geometry.cloud_normals(points, k=8)
    )


def test_metrics_take_meshes(mesh: trimesh.Trimesh) -> None:
    bigger = mesh.copy()
    bigger.vertices *= 1.1
    assert metrics.a_err(bigger, mesh) == pytest.approx(100 * (1.1**2 - 1), rel=1e-5)
    assert metrics.a_err(bigger, mesh) == metrics.a_err(bigger.vertices, mesh.vertices, mesh.faces)
    assert metrics.v_err(bigger, mesh) == metrics.v_err(bigger.vertices, mesh.vertices)
    inner = trimesh.PointCloud(0.5 * mesh.vertices + 0.5 * mesh.vertices.mean(axis=0))
    assert metrics.penetration_rate(inner, mesh) == 1.0
    assert metrics.mean_gap(bigger, mesh) == metrics.mean_gap(
        bigger.vertices, mesh.vertices, mesh.faces
    )


def test_a_mesh_and_faces_together_are_refused(mesh: trimesh.Trimesh) -> None:
    with pytest.raises(ValueError, match="not both"):
        geometry.surface_area(mesh, mesh.faces)
    with pytest.raises(ValueError, match="not both"):
        geometry.closest_points(mesh, mesh.faces, mesh.vertices)
    with pytest.raises(ValueError, match="faces are missing"):
        geometry.surface_area(mesh.vertices)
    with pytest.raises(ValueError, match="points is missing"):
        geometry.closest_points(mesh)


def test_renders_and_viewer_take_meshes(mesh: trimesh.Trimesh, tmp_path: Path) -> None:
    image = viz.render([mesh], size=64)
    pixels = np.asarray(image)
    assert (pixels != 255).any()  # something was drawn on the white background
    np.testing.assert_array_equal(
        pixels, np.asarray(viz.render([(mesh.vertices, mesh.faces)], size=64))
    )
    viz.save_heatmap(tmp_path / "heat.png", mesh, np.arange(len(mesh.vertices)), "index")
    assert (tmp_path / "heat.png").stat().st_size > 0
    write_viewer(tmp_path / "viewer.html", [ViewerLayer("body", mesh)])
    assert (tmp_path / "viewer.html").stat().st_size > 0


def test_parse_takes_a_trimesh_and_gives_a_scene() -> None:
    model = default_body()
    with torch.no_grad():
        vertices = model(betas=model.sample_betas(1, seed=2)).vertices[0].numpy()
    labels = model.region_labels.numpy()
    covered = np.isin(labels, [REGIONS.index(name) for name in ("torso", "hips", "thigh")])
    normals = geometry.vertex_normals(vertices, model.faces.numpy())
    clothed = (vertices + 0.01 * normals * covered[:, None]).astype(np.float32)
    dressed = trimesh.Trimesh(clothed, model.faces.numpy(), process=False)
    parsed = parse_mesh(dressed, ["t-shirt", "pants"])
    again = parse_mesh(clothed, ["t-shirt", "pants"])
    np.testing.assert_array_equal(parsed.garments["t-shirt"], again.garments["t-shirt"])
    scene = parsed.to_trimesh()
    assert isinstance(scene, trimesh.Scene)
    assert set(scene.geometry) == {"body", "t-shirt", "pants"}
    for name, layer in parsed.meshes().items():
        if name == "smooth_body":
            continue
        np.testing.assert_allclose(scene.geometry[name].vertices, layer.vertices)
        np.testing.assert_array_equal(scene.geometry[name].faces, layer.faces)
    np.testing.assert_allclose(scene.geometry["body"].vertices, parsed.body, atol=1e-6)


def test_body_measures_and_fit_take_meshes() -> None:
    from sizer.body import measure
    from sizer.fit import garment_fit
    from sizer.registration import prepare_scan

    model = default_body()
    with torch.no_grad():
        out = model(betas=model.sample_betas(1, seed=4))
    vertices, joints = out.vertices[0].numpy(), out.joints[0].numpy()
    faces = model.faces.numpy()
    labels = model.region_labels.numpy()
    body_mesh = trimesh.Trimesh(vertices, faces, process=False)
    measured = measure(
        body_mesh, joints=joints, joint_names=model.joint_names, region_labels=labels
    )
    assert (
        measured.as_dict() == measure(vertices, faces, joints, model.joint_names, labels).as_dict()
    )
    loose = vertices + 0.01 * geometry.vertex_normals(vertices, faces)
    garment = trimesh.Trimesh(loose, faces, process=False)
    fit = garment_fit(garment, body_mesh, measured)
    assert fit.as_dict() == garment_fit(loose, faces, vertices, faces, measured).as_dict()
    # Pushed out 10 mm along the normals: less where the body is concave.
    assert 8.0 < fit.mean_gap <= 10.0
    with pytest.raises(ValueError, match="not both"):
        garment_fit(garment, body_mesh, measured, faces)
    cloud = prepare_scan(trimesh.PointCloud(1000 * vertices), seed=1)
    assert cloud.units == "mm"
    np.testing.assert_array_equal(
        cloud.samples, prepare_scan(1000 * vertices, None, seed=1).samples
    )
