"""Every documented bad input raises a clear ValueError (or FileNotFoundError),
never a crash, a panic or NaN."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from sizer import geometry
from sizer.geometry import MeshBVH, closest_points, gather_sum, geodesic_distances, geodesic_knn
from sizer.io import Mesh, load_mesh, save_mesh

Sphere = tuple[NDArray[np.float32], NDArray[np.int32]]
EYE = np.eye(3, dtype=np.float32)
TRIANGLE = np.array([[0, 1, 2]], np.int32)
RINGS_AS_FLOAT: Any = 2.5


def test_wrong_vertex_shape(sphere: Sphere) -> None:
    vertices, faces = sphere
    with pytest.raises(ValueError, match=r"vertices: expected shape \(\?, 3\), got \(\d+, 2\)"):
        MeshBVH(vertices[:, :2], faces)


def test_wrong_point_shape(sphere: Sphere) -> None:
    with pytest.raises(ValueError, match="points"):
        MeshBVH(*sphere).closest_points(np.zeros((4, 4)))


def test_wrong_face_shape(sphere: Sphere) -> None:
    vertices, _ = sphere
    with pytest.raises(ValueError, match=r"faces: expected shape \(\?, 3\)"):
        MeshBVH(vertices, np.zeros((2, 4), np.int32))


def test_batch_sizes_must_agree(sphere: Sphere) -> None:
    vertices, faces = sphere
    with pytest.raises(ValueError, match="2 meshes but points hold 3"):
        closest_points(np.stack([vertices] * 2), faces, np.zeros((3, 5, 3)))


def test_unconvertible_dtypes(sphere: Sphere) -> None:
    vertices, faces = sphere
    with pytest.raises(ValueError, match="expected real numbers, got dtype complex"):
        MeshBVH(vertices.astype(np.complex64), faces)
    with pytest.raises(ValueError, match="faces: expected integers"):
        MeshBVH(vertices, faces.astype(str))
    with pytest.raises(ValueError, match="non-integral"):
        MeshBVH(vertices, faces + 0.5)
    with pytest.raises(ValueError, match=r"ragged|inhomogeneous"):
        MeshBVH([[0, 0, 0], [1, 0]], faces)


def test_integral_floats_and_int64_faces_are_accepted(sphere: Sphere) -> None:
    vertices, faces = sphere
    assert MeshBVH(vertices, faces.astype(np.float64)).num_faces == len(faces)
    assert MeshBVH(vertices, faces.astype(np.uint16)).num_faces == len(faces)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_vertices(sphere: Sphere, bad: float) -> None:
    vertices, faces = sphere
    vertices = vertices.copy()
    vertices[7, 1] = bad
    with pytest.raises(ValueError, match="vertices: row 7 has a non-finite coordinate"):
        MeshBVH(vertices, faces)
    with pytest.raises(ValueError, match="row 7"):
        geometry.surface_area(vertices, faces)
    with pytest.raises(ValueError, match="row 7"):
        save_mesh(Path("unused.obj"), vertices, faces)


def test_non_finite_points(sphere: Sphere) -> None:
    points = np.zeros((3, 3), np.float32)
    points[2, 0] = np.nan
    with pytest.raises(ValueError, match="points: row 2"):
        MeshBVH(*sphere).closest_points(points)
    with pytest.raises(ValueError, match="points: row 2"):
        MeshBVH(*sphere).signed_distances(points)


@pytest.mark.parametrize("index", [-1, 10_000])
def test_face_index_out_of_range(sphere: Sphere, index: int) -> None:
    vertices, faces = sphere
    faces = faces.copy()
    faces[3, 2] = index
    with pytest.raises(ValueError, match=r"faces: row 3 is \[.*\]; expected indices in \[0, \d+\)"):
        MeshBVH(vertices, faces)
    with pytest.raises(ValueError, match="faces: row 3"):
        geometry.vertex_normals(vertices, faces)


def test_empty_meshes(sphere: Sphere) -> None:
    vertices, _ = sphere
    with pytest.raises(ValueError, match="faces: the mesh is empty"):
        MeshBVH(vertices, np.zeros((0, 3), np.int32))
    with pytest.raises(ValueError, match="vertices: the mesh is empty"):
        MeshBVH(np.zeros((0, 3)), np.zeros((0, 3), np.int32))
    with pytest.raises(ValueError, match="empty"):
        geometry.vertex_error(np.zeros((0, 3)), np.zeros((0, 3)))


def test_k_larger_than_the_mesh(sphere: Sphere) -> None:
    vertices, faces = sphere
    with pytest.raises(ValueError, match=r"k = 100000 is larger than the mesh \(\d+ vertices\)"):
        geodesic_knn(vertices, faces, [0], 100_000)
    with pytest.raises(ValueError, match="k: expected an integer >= 1"):
        geodesic_knn(vertices, faces, [0], 0)


def test_k_larger_than_the_reachable_component() -> None:
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5]], np.float32)
    with pytest.raises(ValueError, match="reaches only 3 vertices"):
        geodesic_knn(vertices, [[0, 1, 2]], [0], 4)


def test_vertex_ids_out_of_range(sphere: Sphere) -> None:
    vertices, faces = sphere
    with pytest.raises(ValueError, match="sources: vertex ids"):
        geodesic_distances(vertices, faces, [len(vertices)])
    with pytest.raises(ValueError, match="at least one"):
        geodesic_distances(vertices, faces, [])


def test_gather_sum_shape_and_index_errors() -> None:
    weights = np.ones((2, 4, 3), np.float32)
    sources = np.ones((2, 5, 3), np.float32)
    with pytest.raises(ValueError, match=r"indices: values 0\.\.5 are not rows of sources"):
        gather_sum(weights, np.array([[0, 1, 5]] * 4), sources)
    with pytest.raises(ValueError, match=r"indices: expected shape \(4, 3\)"):
        gather_sum(weights, np.zeros((4, 2), np.int64), sources)
    with pytest.raises(ValueError, match=r"sources: expected shape \(2, \?, 3\)"):
        gather_sum(weights, np.zeros((4, 3), np.int64), np.ones((3, 5, 3), np.float32))


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"nothing\.obj"):
        load_mesh(tmp_path / "nothing.obj")


def test_unknown_suffix(tmp_path: Path) -> None:
    (tmp_path / "mesh.stl").write_text("solid")
    with pytest.raises(ValueError, match=r"unknown mesh format \"stl\"; expected .obj or .ply"):
        load_mesh(tmp_path / "mesh.stl")


@pytest.mark.parametrize(
    ("text", "line", "message"),
    [
        ("v 0 0 0\nv 1 0\n", 2, "a vertex needs 3 numbers, got 2"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 x\n", 5, "expected a vertex index"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "index 4 refers to element 4 of 3"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, "a face needs 3 corners"),
        ("v 0 0 0\nv 1 0 0\nf -3 1 2\n", 3, "index -3 refers to element 0 of 2"),
        ("v 0 0 nan\n", 1, "non-finite"),
        ("v 0 0 0\nf 0 1 1\n", 2, "index 0 is invalid: OBJ indices start at 1"),
    ],
)
def test_malformed_obj_names_file_and_line(
    tmp_path: Path, text: str, line: int, message: str
) -> None:
    path = tmp_path / "bad.obj"
    path.write_text(text)
    with pytest.raises(ValueError, match=rf"bad\.obj:{line}: {message}"):
        load_mesh(path)


def test_obj_without_vertices(tmp_path: Path) -> None:
    (tmp_path / "empty.obj").write_text("# nothing here\n")
    with pytest.raises(ValueError, match=r"empty\.obj: no vertices"):
        load_mesh(tmp_path / "empty.obj")


XYZ_HEADER = (
    b"ply\nformat FORMAT 1.0\nelement vertex 1\n"
    b"property float x\nproperty float y\nproperty float z\nend_header\n"
)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"plx\n", "not a PLY file"),
        (b"ply\nformat binary_big_endian 1.0\nend_header\n", "unsupported PLY format"),
        (b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n", "without 'end_header'"),
        (XYZ_HEADER.replace(b"FORMAT", b"ascii") + b"1 2\n", "body ends early"),
        (XYZ_HEADER.replace(b"FORMAT", b"binary_little_endian") + b"\x00\x00", "truncated"),
    ],
)
def test_malformed_ply(tmp_path: Path, content: bytes, message: str) -> None:
    path = tmp_path / "bad.ply"
    path.write_bytes(content)
    with pytest.raises(ValueError, match=rf"bad\.ply.*{message}"):
        load_mesh(path)


def test_mesh_dataclass_checks_its_fields() -> None:
    with pytest.raises(ValueError, match="uvs and uv_faces must be given together"):
        Mesh(EYE, TRIANGLE, uvs=np.zeros((3, 2), np.float32))
    with pytest.raises(ValueError, match=r"normals: expected shape \(3, 3\)"):
        Mesh(EYE, TRIANGLE, normals=np.zeros((2, 3), np.float32))


def test_write_to_missing_directory(tmp_path: Path) -> None:
    with pytest.raises(OSError, match="missing"):
        save_mesh(tmp_path / "missing" / "m.obj", np.eye(3), [[0, 1, 2]])


def test_binary_ply_with_nan_vertex(tmp_path: Path) -> None:
    body = np.array([[0, 0, 0], [np.nan, 0, 0]], "<f4").tobytes()
    header = XYZ_HEADER.replace(b"FORMAT", b"binary_little_endian").replace(
        b"vertex 1", b"vertex 2"
    )
    (tmp_path / "nan.ply").write_bytes(header + body)
    with pytest.raises(ValueError, match="vertex 1 has a non-finite coordinate"):
        load_mesh(tmp_path / "nan.ply")


def test_binary_ply_with_negative_index(tmp_path: Path) -> None:
    header = (
        b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
        b"property float y\nproperty float z\nelement face 1\n"
        b"property list uchar int vertex_indices\nend_header\n"
    )
    body = np.zeros((3, 3), "<f4").tobytes() + bytes([3]) + np.array([0, -1, 2], "<i4").tobytes()
    (tmp_path / "neg.ply").write_bytes(header + body)
    with pytest.raises(ValueError, match="bad vertex index -1"):
        load_mesh(tmp_path / "neg.ply")


# Sizes from a file or an argument are checked before anything is allocated:
# each of these used to abort the interpreter or grow without bound.


@pytest.mark.parametrize("count", [2**32 - 1, 2**64 - 1])
@pytest.mark.parametrize("encoding", [b"ascii", b"binary_little_endian"])
def test_ply_counts_past_the_file_are_refused(tmp_path: Path, count: int, encoding: bytes) -> None:
    header = XYZ_HEADER.replace(b"FORMAT", encoding).replace(b"vertex 1", b"vertex %d" % count)
    (tmp_path / "huge.ply").write_bytes(header + b"0 0 0\n")
    with pytest.raises(ValueError, match=r"huge\.ply: the header declares elements"):
        load_mesh(tmp_path / "huge.ply")


def test_shapes_past_int32_or_memory_are_errors() -> None:
    with pytest.raises(ValueError, match="int32"):
        geometry.uv_sphere(100_000, 100_000)
    with pytest.raises(ValueError, match="int32"):
        geometry.body_like(100_000, 100_000)
    with pytest.raises(MemoryError, match="overflow"):
        geometry.uv_sphere(2**40, 2**40)


def test_a_neighbourhood_table_past_memory_is_a_memory_error() -> None:
    vertices, faces = geometry.uv_sphere(245, 245)  # 60,027 vertices
    with pytest.raises(MemoryError, match="cannot be allocated"):
        geodesic_knn(vertices, faces, np.arange(60_000), 60_000)


# Files that used to load silently wrong.


def test_obj_with_cr_only_line_endings_or_a_bom_loads_whole(tmp_path: Path) -> None:
    text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\n"
    (tmp_path / "unix.obj").write_text(text)
    (tmp_path / "mac.obj").write_bytes(text.replace("\n", "\r").encode())
    (tmp_path / "bom.obj").write_bytes(b"\xef\xbb\xbf" + text.encode())
    expected = load_mesh(tmp_path / "unix.obj")
    assert (expected.num_vertices, expected.num_faces) == (4, 2)
    for name in ("mac.obj", "bom.obj"):
        mesh = load_mesh(tmp_path / name)
        np.testing.assert_array_equal(mesh.vertices, expected.vertices)
        np.testing.assert_array_equal(mesh.faces, expected.faces)


def test_ascii_ply_values_must_fit_their_declared_type(tmp_path: Path) -> None:
    header = XYZ_HEADER.replace(b"FORMAT", b"ascii").replace(
        b"end_header", b"property uchar red\nend_header"
    )
    (tmp_path / "red.ply").write_bytes(header + b"0 0 0 75844\n")
    with pytest.raises(ValueError, match=r"red\.ply:9: 75844 does not fit the declared type uchar"):
        load_mesh(tmp_path / "red.ply")


def test_binary_ply_with_nan_normal(tmp_path: Path) -> None:
    header = XYZ_HEADER.replace(b"FORMAT", b"binary_little_endian").replace(
        b"end_header", b"property float nx\nproperty float ny\nproperty float nz\nend_header"
    )
    (tmp_path / "n.ply").write_bytes(header + np.array([0, 0, 0, np.nan, 0, 1], "<f4").tobytes())
    with pytest.raises(ValueError, match="vertex 0 has a non-finite normal"):
        load_mesh(tmp_path / "n.ply")


# Results at the edges of the input domain.


def test_empty_batches_keep_their_shape() -> None:
    areas = geometry.surface_area(np.zeros((4, 0, 3)), np.zeros((0, 3), np.int32))
    np.testing.assert_array_equal(areas, np.zeros(4))
    out = gather_sum(np.zeros((0, 5, 2)), np.zeros((5, 2), np.int32), np.zeros((0, 7, 3)))
    assert out.shape == (0, 5, 3)


def test_points_too_far_to_measure_are_refused(sphere: Sphere) -> None:
    with pytest.raises(ValueError, match=r"row 0 has a coordinate of 3e19, beyond"):
        MeshBVH(*sphere).closest_points(np.array([[3e19, 0, 0]], np.float32))


@pytest.mark.parametrize("scale", [1e-10, 1e12])
def test_distances_scale_with_the_mesh(sphere: Sphere, scale: float) -> None:
    vertices, faces = sphere
    # Just off the face centres: the interior case of the triangle test.
    centres = vertices[faces].mean(axis=1)
    queries = centres * 1.01
    unit = MeshBVH(vertices, faces).closest_points(queries).distances
    scaled = MeshBVH(vertices * scale, faces).closest_points(queries * scale).distances
    np.testing.assert_allclose(scaled / scale, unit, rtol=1e-3, atol=1e-6)


def test_torch_gather_sum_refuses_integer_tensors() -> None:
    torch = pytest.importorskip("torch")
    from sizer.geometry import torch_gather_sum

    ones = torch.ones(1, 5, 2, dtype=torch.int64)
    with pytest.raises(ValueError, match=r"expected float32 or float64 tensors, got torch\.int64"):
        torch_gather_sum(ones, torch.zeros(5, 2, dtype=torch.long), torch.ones(1, 7, 3).long())


# Bad scalars and unusual dtypes: a ValueError (or a result), never another type.


def test_bfloat16_tensors_are_read(sphere: Sphere) -> None:
    torch = pytest.importorskip("torch")
    vertices, faces = sphere
    area = geometry.surface_area(torch.tensor(vertices, dtype=torch.bfloat16), faces)
    assert area == pytest.approx(geometry.surface_area(vertices, faces), rel=1e-2)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda s: geometry.mesh_edges(s[1], num_vertices=-1), "num_vertices: expected"),
        (lambda s: geometry.body_like(seed=-1), "seed: expected"),
        (lambda s: geometry.body_like(seed=2**70), "seed: expected"),
        (lambda s: geometry.uv_sphere(RINGS_AS_FLOAT, 8), "rings: expected an integer"),
        (lambda s: geometry.uv_sphere(8, 8, float("nan")), "radius: expected a positive"),
        (
            lambda s: geometry.points_near_surface(s[0], s[1], 10, max_offset=float("nan")),
            "max_offset",
        ),
        (lambda s: geometry.sample_surface(s[0], s[1], -1), "count: expected"),
        (lambda s: geodesic_knn(s[0], s[1], [0], 2**80), "k: expected"),
        (lambda s: geometry.PointTree(s[0]).nearest(s[0], True), "k: expected an integer"),
        (lambda s: geometry.mesh_components(s[1], -5), "num_vertices"),
        (lambda s: geometry.cloud_components(s[0], float("inf")), "cell"),
    ],
)
def test_bad_scalars_are_value_errors(sphere: Sphere, call: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        call(sphere)  # type: ignore[operator]


def test_threads_saving_one_path_each_write_a_whole_file(tmp_path: Path) -> None:
    from concurrent.futures import ThreadPoolExecutor

    vertices, faces = geometry.uv_sphere(40, 40)
    target = tmp_path / "shared.ply"

    def save(seed: int) -> None:
        save_mesh(target, vertices + seed, faces)

    with ThreadPoolExecutor(8) as pool:
        list(pool.map(save, range(80)))
    loaded = load_mesh(target)
    shift = loaded.vertices[0] - vertices[0]
    np.testing.assert_array_equal(loaded.vertices, vertices + shift[0])
    assert not [p for p in tmp_path.iterdir() if p.name != "shared.ply"]
