"""Mesh files: order preservation, every OBJ corner form, PLY encodings,
bit-exact round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sizer.geometry import uv_sphere
from sizer.io import Mesh, load_mesh, save_mesh


def write(path: Path, text: str | bytes) -> Path:
    if isinstance(text, str):
        text = text.encode()
    path.write_bytes(text)
    return path


def test_vertex_order_and_unreferenced_vertices_are_kept(tmp_path: Path) -> None:
    # Faces use vertices out of order and skip vertex 2 entirely; loaders that
    # renumber by first use (tobj, trimesh's default) would reorder or drop.
    text = "v 0 0 0\nv 1 0 0\nv 7 7 7\nv 0 1 0\nv 1 1 0\nf 5 4 2\nf 4 1 2\n"
    mesh = load_mesh(write(tmp_path / "m.obj", text))
    np.testing.assert_array_equal(
        mesh.vertices, [[0, 0, 0], [1, 0, 0], [7, 7, 7], [0, 1, 0], [1, 1, 0]]
    )
    np.testing.assert_array_equal(mesh.faces, [[4, 3, 1], [3, 0, 1]])
    assert mesh.vertices.dtype == np.float32
    assert mesh.faces.dtype == np.int32


def test_obj_corner_forms_and_layout_quirks(tmp_path: Path) -> None:
    text = (
        "# comment\r\n"
        "mtllib x.mtl\r\no thing\r\n"
        "v 0 0 0 1 0 0\r\n"  # with colour columns
        "v\t1 0 0\r\n"  # tab separated
        "v 1 1 0\r\n\r\n"
        "v 0 1 0\r\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "vn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n"
        "g group\nusemtl m\ns off\n"
        "f 1/1/1 2/2/2 3/3/3 4/4/4\n"  # a quad, a/b/c
        "f -4/-4/-4 -3/-3/-3 -2/-2/-2"  # relative, no final newline
    )
    mesh = load_mesh(write(tmp_path / "quirks.obj", text))
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3], [0, 1, 2]])
    assert mesh.uvs is not None
    assert mesh.uv_faces is not None
    np.testing.assert_array_equal(mesh.uv_faces, mesh.faces)
    assert mesh.normals is not None
    np.testing.assert_array_equal(mesh.normals, np.tile([0, 0, 1], (4, 1)))


@pytest.mark.parametrize(
    ("corners", "has_uv", "has_normal"),
    [("1 2 3", False, False), ("1/1 2/2 3/3", True, False), ("1//1 2//1 3//1", False, True)],
)
def test_obj_face_forms(tmp_path: Path, corners: str, has_uv: bool, has_normal: bool) -> None:
    text = f"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nf {corners}\n"
    mesh = load_mesh(write(tmp_path / "f.obj", text))
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2]])
    assert (mesh.uvs is not None) == has_uv
    assert (mesh.normals is not None) == has_normal


def test_hard_edge_normals_are_averaged(tmp_path: Path) -> None:
    text = (
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvn 0 0 1\nvn 1 0 0\n"
        "f 1//1 2//1 3//1\nf 1//2 4//2 3//2\n"
    )
    mesh = load_mesh(write(tmp_path / "hard.obj", text))
    assert mesh.normals is not None
    np.testing.assert_allclose(mesh.normals[0], np.array([1, 0, 1]) / np.sqrt(2), atol=1e-6)
    np.testing.assert_allclose(mesh.normals[3], [1, 0, 0])


def test_large_file_round_trip_is_bit_exact(tmp_path: Path) -> None:
    vertices, faces = uv_sphere(300, 400)  # 120k vertices: several parse chunks
    vertices = vertices + np.float32(1e-3) * np.sin(np.arange(vertices.size)).reshape(-1, 3).astype(
        np.float32
    )
    save_mesh(tmp_path / "big.obj", vertices, faces)
    mesh = load_mesh(tmp_path / "big.obj")
    np.testing.assert_array_equal(mesh.vertices.view(np.uint32), vertices.view(np.uint32))
    np.testing.assert_array_equal(mesh.faces, faces)


finite_floats = st.floats(allow_nan=False, allow_infinity=False, width=32)


@given(
    vertices=hnp.arrays(
        np.float32, st.tuples(st.integers(3, 30), st.just(3)), elements=finite_floats
    ),
    data=st.data(),
    suffix=st.sampled_from([".obj", ".ply"]),
    binary=st.booleans(),
)
@settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
def test_round_trip_is_bit_exact(
    tmp_path: Path, vertices: np.ndarray, data: st.DataObject, suffix: str, binary: bool
) -> None:
    faces = data.draw(
        hnp.arrays(
            np.int32,
            st.tuples(st.integers(0, 40), st.just(3)),
            elements=st.integers(0, len(vertices) - 1),
        )
    )
    normals = data.draw(
        st.none() | hnp.arrays(np.float32, (len(vertices), 3), elements=finite_floats)
    )
    path = tmp_path / f"round{suffix}"
    save_mesh(path, Mesh(vertices, faces, normals=normals), binary=binary)
    loaded = load_mesh(path)
    # Compare bits: -0.0 and subnormals must survive too.
    np.testing.assert_array_equal(loaded.vertices.view(np.uint32), vertices.view(np.uint32))
    np.testing.assert_array_equal(loaded.faces, faces)
    if normals is None:
        assert loaded.normals is None
    else:
        assert loaded.normals is not None
        np.testing.assert_array_equal(loaded.normals.view(np.uint32), normals.view(np.uint32))


def test_uvs_round_trip_through_obj_with_seams(tmp_path: Path) -> None:
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
    faces = np.array([[0, 1, 2], [1, 3, 2]], np.int32)
    uvs = np.array([[0, 0], [1, 0], [0, 1], [0.5, 0.5], [1, 1]], np.float32)
    uv_faces = np.array([[0, 1, 2], [3, 4, 2]], np.int32)  # vertex 1 has two UVs
    save_mesh(tmp_path / "uv.obj", Mesh(vertices, faces, uvs=uvs, uv_faces=uv_faces))
    loaded = load_mesh(tmp_path / "uv.obj")
    assert loaded.uvs is not None
    np.testing.assert_array_equal(loaded.uvs, uvs)
    np.testing.assert_array_equal(loaded.uv_faces, uv_faces)


def test_ply_with_seamed_uvs_drops_them_with_a_warning(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    vertices = np.eye(3, dtype=np.float32)
    mesh = Mesh(
        vertices,
        np.array([[0, 1, 2]], np.int32),
        uvs=np.zeros((4, 2), np.float32),
        uv_faces=np.array([[0, 1, 3]], np.int32),
    )
    save_mesh(tmp_path / "uv.ply", mesh)
    assert "UVs not written" in caplog.text
    assert load_mesh(tmp_path / "uv.ply").uvs is None


def test_ply_per_vertex_uvs_and_double_coordinates(tmp_path: Path) -> None:
    header = (
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty double x\n"
        "property double y\nproperty double z\nproperty float s\nproperty float t\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
    )
    body = b"".join(
        np.array([i, 2 * i, 3 * i], "<f8").tobytes() + np.array([i, -i], "<f4").tobytes()
        for i in range(3)
    )
    body += bytes([3]) + np.array([0, 1, 2], "<i4").tobytes()
    mesh = load_mesh(write(tmp_path / "d.ply", header.encode() + body))
    np.testing.assert_array_equal(mesh.vertices, [[0, 0, 0], [1, 2, 3], [2, 4, 6]])
    assert mesh.uvs is not None
    np.testing.assert_array_equal(mesh.uvs[:, 1], [0, -1, -2])


def test_save_accepts_vertices_and_faces_or_a_mesh(tmp_path: Path) -> None:
    vertices, faces = uv_sphere(4, 5)
    save_mesh(tmp_path / "a.ply", vertices, faces)
    save_mesh(tmp_path / "b.ply", Mesh(vertices, faces), binary=False)
    assert (tmp_path / "b.ply").read_bytes().startswith(b"ply\nformat ascii")
    for name in ("a.ply", "b.ply"):
        np.testing.assert_array_equal(load_mesh(tmp_path / name).vertices, vertices)
    assert not list(tmp_path.glob("*.tmp*")), "temporary files must be renamed away"


def ply_bytes(header_lines: list[str], body: bytes) -> bytes:
    header = "ply\nformat binary_little_endian 1.0\n" + "\n".join(header_lines) + "\nend_header\n"
    return header.encode() + body


XYZ = ["property float x", "property float y", "property float z"]
TRIANGLE_XYZ = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], "<f4")


@pytest.mark.parametrize(
    ("face_header", "face_body"),
    [
        # The common layout (read in one pass), with uint indices and a quad.
        (
            ["element face 1", "property list uchar uint vertex_indices"],
            bytes([4]) + np.array([0, 1, 3, 2], "<u4").tobytes(),
        ),
        # A face property after the list, and a ushort list: the general reader.
        (
            ["element face 1", "property list uchar ushort vertex_indices", "property uchar red"],
            bytes([4]) + np.array([0, 1, 3, 2], "<u2").tobytes() + bytes([255]),
        ),
    ],
)
def test_binary_ply_face_layouts(tmp_path: Path, face_header: list[str], face_body: bytes) -> None:
    content = ply_bytes(
        ["element vertex 4", *XYZ, *face_header], TRIANGLE_XYZ.tobytes() + face_body
    )
    mesh = load_mesh(write(tmp_path / "f.ply", content))
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 3], [0, 3, 2]])
    np.testing.assert_array_equal(mesh.vertices, TRIANGLE_XYZ)


def test_binary_ply_vertex_with_a_list_property(tmp_path: Path) -> None:
    rows = b"".join(
        v.tobytes() + bytes([2]) + np.array([7, 8], "<i4").tobytes() for v in TRIANGLE_XYZ
    )
    header = ["element vertex 4", *XYZ, "property list uchar int tags"]
    mesh = load_mesh(write(tmp_path / "l.ply", ply_bytes(header, rows)))
    np.testing.assert_array_equal(mesh.vertices, TRIANGLE_XYZ)


@pytest.mark.parametrize("suffix", [".obj", ".ply"])
def test_the_largest_floats_round_trip_in_text(tmp_path: Path, suffix: str) -> None:
    """float32's extremes, printed as their shortest decimals (which lie just
    past them), read back as themselves (found by the round-trip test)."""
    top = np.finfo(np.float32)
    vertices = np.array([[top.max, top.min, top.tiny], [0, 1, 0], [0, 0, 1]], dtype=np.float32)
    normals = np.full((3, 3), top.max, dtype=np.float32)
    path = tmp_path / f"extremes{suffix}"
    save_mesh(
        path, Mesh(vertices, np.array([[0, 1, 2]], dtype=np.int32), normals=normals), binary=False
    )
    loaded = load_mesh(path)
    np.testing.assert_array_equal(loaded.vertices.view(np.uint32), vertices.view(np.uint32))
    if loaded.normals is not None:  # OBJ normals are re-derived per vertex
        assert np.all(np.isfinite(loaded.normals))
