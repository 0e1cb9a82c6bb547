"""The body model against a naive per-vertex reference, its invariants and
gradients, and the SMPL file loaders on synthetic files in both layouts."""

from __future__ import annotations

import pickle
import struct
import sys
import tempfile
import types
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
import torch
from scipy.spatial.transform import Rotation

from sizer import body
from sizer.body import BodyModel, BodyModelData, lbs
from sizer.geometry import uv_sphere

PARENTS = np.array([-1, 0, 1, 0, 3])


def synthetic_model(seed: int = 0, with_posedirs: bool = True) -> dict[str, np.ndarray]:
    """A small SMPL-layout model: a 62-vertex sphere, five joints."""
    rng = np.random.default_rng(seed)
    template, faces = uv_sphere(6, 10, 0.5)
    v, j, s = len(template), len(PARENTS), 4
    logits = rng.normal(size=(v, j)) * 2
    weights = np.exp(logits) / np.exp(logits).sum(1, keepdims=True)
    regressor = rng.random((j, v)) ** 4
    regressor /= regressor.sum(1, keepdims=True)
    model = {
        "v_template": template.astype(np.float64),
        "f": faces.astype(np.uint32),
        "shapedirs": rng.normal(size=(v, 3, s)) * 0.02,
        "J_regressor": regressor,
        "weights": weights,
        "kintree_table": np.stack([np.where(PARENTS < 0, 2**32 - 1, PARENTS), np.arange(j)]).astype(
            np.int64
        ),
    }
    if with_posedirs:
        model["posedirs"] = rng.normal(size=(v, 3, 9 * (j - 1))) * 0.01
    return model


def naive_body(
    model: dict[str, np.ndarray],
    betas: np.ndarray,
    pose: np.ndarray,
    trans: np.ndarray,
    offsets: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """SMPL written out one vertex and one joint at a time, in float64."""
    shaped = model["v_template"] + np.einsum("vcs,s->vc", model["shapedirs"], betas)
    joints = model["J_regressor"] @ shaped
    rotations = Rotation.from_rotvec(pose).as_matrix()  # (J, 3, 3)
    rest = shaped.copy()
    if "posedirs" in model:
        features = np.concatenate([(r - np.eye(3)).ravel() for r in rotations[1:]])
        rest += np.einsum("vcp,p->vc", model["posedirs"], features)
    if offsets is not None:
        rest += offsets
    world: list[np.ndarray] = []
    for joint, parent in enumerate(PARENTS):
        local = np.eye(4)
        local[:3, :3] = rotations[joint]
        local[:3, 3] = joints[joint] - (joints[parent] if parent >= 0 else 0)
        world.append(local if parent < 0 else world[parent] @ local)
    posed_joints = np.array([w[:3, 3] for w in world])
    vertices = np.zeros_like(rest)
    for i, point in enumerate(rest):
        blended = np.zeros((4, 4))
        for joint in range(len(PARENTS)):
            skinning = world[joint].copy()
            skinning[:3, 3] -= world[joint][:3, :3] @ joints[joint]
            blended += model["weights"][i, joint] * skinning
        vertices[i] = blended[:3, :3] @ point + blended[:3, 3]
    return vertices + trans, posed_joints + trans


def write_npz(path: Path, model: dict[str, np.ndarray]) -> Path:
    np.savez(path, **model)  # type: ignore[arg-type]
    return path


def write_pkl(path: Path, model: dict[str, np.ndarray], old_scipy_path: bool = True) -> Path:
    """Pickle like SMPL's release: chumpy arrays for the template, shape and
    pose directions, a scipy CSC joint regressor. The chumpy class is faked
    (chumpy is not installed) and removed before the file is read."""
    fake = types.ModuleType("chumpy.ch")

    class Ch:
        def __init__(self, x: np.ndarray) -> None:
            self.x = x

    Ch.__module__ = "chumpy.ch"
    Ch.__qualname__ = "Ch"
    fake.Ch = Ch  # type: ignore[attr-defined]
    sys.modules["chumpy"] = types.ModuleType("chumpy")
    sys.modules["chumpy.ch"] = fake
    content: dict[str, object] = dict(model)
    for key in ("v_template", "shapedirs", "posedirs"):
        if key in content:
            content[key] = Ch(model[key])
    content["J_regressor"] = scipy.sparse.csc_matrix(model["J_regressor"])
    try:
        data = pickle.dumps(content, protocol=2)
    finally:
        del sys.modules["chumpy.ch"], sys.modules["chumpy"]
    if old_scipy_path:  # the module path scipy used when SMPL was released
        data = data.replace(b"scipy.sparse._csc", b"scipy.sparse.csc")
    path.write_bytes(data)
    return path


@pytest.fixture(scope="module")
def model_arrays() -> dict[str, np.ndarray]:
    return synthetic_model()


def random_inputs(seed: int, batch: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (
        rng.normal(size=(batch, 4)),
        rng.normal(size=(batch, 5, 3)) * 0.6,
        rng.normal(size=(batch, 3)),
    )


@pytest.mark.parametrize("layout", ["npz", "pkl", "pkl-new-scipy"])
def test_loaded_model_matches_naive_reference(
    tmp_path: Path, model_arrays: dict[str, np.ndarray], layout: str
) -> None:
    if layout == "npz":
        path = write_npz(tmp_path / "m.npz", model_arrays)
    else:
        path = write_pkl(tmp_path / "m.pkl", model_arrays, old_scipy_path=layout == "pkl")
    model = body.load(path, dtype="float64")
    betas, pose, trans = random_inputs(1)
    offsets = np.random.default_rng(2).normal(size=(2, model.num_vertices, 3)) * 0.01
    out = model(torch.tensor(betas), torch.tensor(pose), torch.tensor(trans), torch.tensor(offsets))
    for b in range(2):
        vertices, joints = naive_body(model_arrays, betas[b], pose[b], trans[b], offsets[b])
        np.testing.assert_allclose(out.vertices[b].numpy(), vertices, atol=1e-10)
        np.testing.assert_allclose(out.joints[b].numpy(), joints, atol=1e-10)
    assert model.num_joints == 5
    assert model.faces.shape == (120, 3)
    np.testing.assert_array_equal(model.parents.numpy(), PARENTS)


def test_zero_pose_is_the_shaped_template(model_arrays: dict[str, np.ndarray]) -> None:
    model = BodyModel(_data(model_arrays), dtype=torch.float64)
    betas = torch.tensor(np.random.default_rng(3).normal(size=(3, 4)))
    out = model(betas=betas)
    expected = model.template + torch.einsum("bs,vcs->bvc", betas, model.shapedirs)
    torch.testing.assert_close(out.vertices, expected, rtol=0, atol=1e-12)


def _data(model_arrays: dict[str, np.ndarray]) -> BodyModelData:
    with tempfile.TemporaryDirectory() as directory:
        return body.load_smpl(write_npz(Path(directory) / "m.npz", model_arrays))


def test_root_rotation_is_rigid_and_translation_shifts(model_arrays: dict[str, np.ndarray]) -> None:
    model = BodyModel(_data(model_arrays), dtype=torch.float64)
    betas = torch.tensor(np.random.default_rng(4).normal(size=(1, 4)))
    rest = model(betas=betas)
    rotvec = np.array([0.3, -0.8, 0.5])
    pose = torch.zeros(1, 5, 3, dtype=torch.float64)
    pose[0, 0] = torch.tensor(rotvec)
    turned = model(betas=betas, pose=pose)
    rotation = torch.tensor(Rotation.from_rotvec(rotvec).as_matrix())
    root = rest.joints[0, 0]
    expected = (rest.vertices[0] - root) @ rotation.T + root
    torch.testing.assert_close(turned.vertices[0], expected, rtol=0, atol=1e-12)
    shift = torch.tensor([[0.1, -2.0, 0.5]], dtype=torch.float64)
    moved = model(betas=betas, trans=shift)
    torch.testing.assert_close(moved.vertices, rest.vertices + shift[:, None], rtol=0, atol=1e-12)
    torch.testing.assert_close(moved.joints, rest.joints + shift[:, None], rtol=0, atol=1e-12)


def test_gradients_in_every_input(model_arrays: dict[str, np.ndarray]) -> None:
    model = BodyModel(_data(synthetic_model(seed=5)), dtype=torch.float64)
    betas, pose, trans = (torch.tensor(x, requires_grad=True) for x in random_inputs(6, batch=1))
    offsets = torch.zeros(1, model.num_vertices, 3, dtype=torch.float64, requires_grad=True)

    def surface(b: torch.Tensor, p: torch.Tensor, t: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        vertices: torch.Tensor = model(b, p, t, d).vertices
        return vertices[:, ::7]

    assert torch.autograd.gradcheck(surface, (betas, pose, trans, offsets))


def test_rodrigues_matches_scipy_and_is_smooth_at_zero() -> None:
    rng = np.random.default_rng(7)
    rotvecs = np.concatenate(
        [rng.normal(size=(50, 3)), rng.normal(size=(5, 3)) * 1e-6, np.zeros((1, 3))]
    )
    matrices = lbs.batch_rodrigues(torch.tensor(rotvecs))
    np.testing.assert_allclose(
        matrices.numpy(), Rotation.from_rotvec(rotvecs).as_matrix(), atol=1e-12
    )
    zero = torch.zeros(1, 3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lbs.batch_rodrigues, (zero,))
    small = torch.full((1, 3), 1e-5, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lbs.batch_rodrigues, (small,))


def test_float32_and_flat_pose(model_arrays: dict[str, np.ndarray]) -> None:
    model32 = BodyModel(_data(model_arrays))
    model64 = BodyModel(_data(model_arrays), dtype=torch.float64)
    betas, pose, trans = random_inputs(8)
    out32 = model32(
        torch.tensor(betas, dtype=torch.float32),
        torch.tensor(pose.reshape(2, 15), dtype=torch.float32),
        torch.tensor(trans, dtype=torch.float32),
    )
    out64 = model64(torch.tensor(betas), torch.tensor(pose), torch.tensor(trans))
    assert out32.vertices.dtype == torch.float32
    np.testing.assert_allclose(out32.vertices.numpy(), out64.vertices.numpy(), atol=1e-5)


def test_betas_std_and_sampling(model_arrays: dict[str, np.ndarray]) -> None:
    model = BodyModel(_data(model_arrays), dtype=torch.float64)
    expected = np.linalg.norm(model_arrays["shapedirs"].reshape(-1, 4), axis=0)
    np.testing.assert_allclose(model.betas_std.numpy(), expected)
    samples = model.sample_betas(4000, seed=1)
    assert samples.shape == (4000, 4)
    np.testing.assert_allclose(samples.mean(0).numpy(), 0, atol=0.06)
    np.testing.assert_allclose(samples.std(0).numpy(), 1, atol=0.05)
    torch.testing.assert_close(model.sample_betas(3, seed=2), model.sample_betas(3, seed=2))


def test_default_body_samples_do_not_hang_on_rounding() -> None:
    """The default body's shape covariance is the identity up to rounding
    (1e-13). A factorisation that depends on that rounding (the singular
    vectors of a near-identity can be any rotation) draws other bodies on
    another CPU from one seed; the samples must be the seed's standard
    normal draws, whatever the rounding."""
    model = body.load()
    cov = model.data.betas_cov
    assert np.abs(cov - np.eye(len(cov))).max() < 1e-9
    draws = np.random.default_rng(9).standard_normal((5, len(cov)))
    expected = model.data.betas_mean + draws @ np.linalg.cholesky(cov).T
    np.testing.assert_allclose(model.sample_betas(5, seed=9).numpy(), expected, atol=1e-6)
    np.testing.assert_allclose(model.sample_betas(5, seed=9).numpy(), draws, atol=1e-6)


def test_smpl_regions_come_from_the_dominant_joint() -> None:
    weights = np.zeros((3, 24))
    weights[0, 4] = 1  # left knee -> shin
    weights[1, 18] = 0.7  # left elbow -> lower arm
    weights[1, 16] = 0.3
    weights[2, 15] = 1  # head
    labels = body.regions_from_weights(weights, body.SMPL_JOINT_NAMES)
    assert [body.REGIONS[i] for i in labels] == ["shin", "lower_arm", "head"]


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda m: m(betas=torch.zeros(1, 3)), r"betas: expected shape \(1, 4\), got \(1, 3\)"),
        (
            lambda m: m(pose=torch.zeros(1, 4, 3)),
            r"pose: expected shape \(1, 5, 3\), got \(1, 4, 3\)",
        ),
        (lambda m: m(pose=torch.zeros(1, 14)), r"pose: expected shape \(1, 15\)"),
        (lambda m: m(offsets=torch.zeros(1, 61, 3)), r"offsets: expected shape \(1, 62, 3\)"),
        (
            lambda m: m(betas=torch.zeros(2, 4), trans=torch.zeros(3, 3)),
            "disagree on the batch size",
        ),
    ],
)
def test_bad_inputs(model_arrays: dict[str, np.ndarray], call, message: str) -> None:  # type: ignore[no-untyped-def]
    model = BodyModel(_data(model_arrays))
    with pytest.raises(ValueError, match=message):
        call(model)


def test_bad_files(tmp_path: Path, model_arrays: dict[str, np.ndarray]) -> None:
    with pytest.raises(FileNotFoundError):
        body.load(tmp_path / "none.pkl")
    (tmp_path / "m.obj").write_text("v 0 0 0\n")
    with pytest.raises(ValueError, match=r"unknown body model format '\.obj'"):
        body.load(tmp_path / "m.obj")
    partial = {k: v for k, v in model_arrays.items() if k != "weights"}
    with pytest.raises(ValueError, match=r"missing weights"):
        body.load(write_npz(tmp_path / "partial.npz", partial))
    wrong = dict(model_arrays, weights=model_arrays["weights"][:, :4])
    with pytest.raises(ValueError, match=r"weights: expected shape \(62, 5\)"):
        body.load(write_npz(tmp_path / "wrong.npz", wrong))
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"junk\.npz"):
        body.load(tmp_path / "junk.npz")


class Exploit:
    def __reduce__(self) -> tuple[object, tuple[str]]:
        import os

        return (os.system, ("echo unsafe",))


def test_pickles_with_other_classes_are_refused(
    tmp_path: Path, model_arrays: dict[str, np.ndarray]
) -> None:
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps(dict(model_arrays, weights=Exploit()), protocol=2))
    with pytest.raises(ValueError, match=r"refusing to load (posix|os|nt)\.system"):
        body.load(path)


def test_a_crafted_array_shape_is_refused_before_allocating(tmp_path: Path) -> None:
    # _reconstruct(ndarray, (600000000,), "b"): 600 MB asked for by 50 bytes.
    crafted = (
        b"\x80\x02cnumpy.core.multiarray\n_reconstruct\ncnumpy\nndarray\n"
        + b"J"
        + struct.pack("<i", 600_000_000)
        + b"\x85U\x01b\x87R."
    )
    (tmp_path / "big.pkl").write_bytes(crafted)
    with pytest.raises(ValueError, match=r"refusing an array reconstructed at shape"):
        body.load(tmp_path / "big.pkl")


def test_an_object_array_of_any_shape_is_refused(tmp_path: Path) -> None:
    # An empty array rebuilt, then given the state of a 10^9-element
    # object array: numpy would allocate and fill 8 GB from 80 bytes.
    crafted = (
        b"\x80\x02cnumpy.core.multiarray\n_reconstruct\ncnumpy\nndarray\nK\x00\x85U\x01b"
        b"\x87R(K\x01J\x00\xca\x9a;\x85cnumpy\ndtype\nU\x02O8K\x00K\x01\x87R"
        b"\x89]tb."
    )
    (tmp_path / "objects.pkl").write_bytes(crafted)
    with pytest.raises(ValueError, match="refusing an array of dtype"):
        body.load(tmp_path / "objects.pkl")


def test_a_refused_pickle_leaves_no_trace_in_the_process(tmp_path: Path) -> None:
    import copyreg

    # BUILD on the reconstructor itself: sets an attribute on what it got.
    crafted = b"\x80\x02ccopyreg\n_reconstructor\n}U\x06markerK\x01sb."
    (tmp_path / "trace.pkl").write_bytes(crafted)
    with pytest.raises(ValueError, match="expected a pickled dict"):
        body.load(tmp_path / "trace.pkl")
    assert not hasattr(copyreg._reconstructor, "marker")  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("crafted", "message"),
    [
        (b"\x80\x02c_codecs\nencode\nU\x01aU\x07nothing\x86R.", "refusing _codecs.encode"),
        (b"\x80\x02cnumpy\ndtype\nU\x02f8\x85R}b.", "expected a pickled dict"),
    ],
)
def test_any_unreadable_pickle_is_a_value_error(
    tmp_path: Path, crafted: bytes, message: str
) -> None:
    (tmp_path / "bad.pkl").write_bytes(crafted)
    with pytest.raises(ValueError, match=message):
        body.load(tmp_path / "bad.pkl")


def test_content_of_the_wrong_kind_is_a_value_error(
    tmp_path: Path, model_arrays: dict[str, np.ndarray]
) -> None:
    for key, value in [("v_template", "NESTED"), ("kintree_table", "text"), ("f", {"a": 1})]:
        raw = pickle.dumps(dict(model_arrays, **{key: value}), protocol=2)
        # Lists nested 100,000 deep (too deep for pickle.dumps to write).
        depth = 100_000
        raw = raw.replace(b"X\x06\x00\x00\x00NESTED", b"]" * depth + b"a" * (depth - 1))
        path = tmp_path / f"{key}.pkl"
        path.write_bytes(raw)
        with pytest.raises(ValueError, match=rf"{key}\.pkl"):
            body.load(path)
    (tmp_path / "torn.npz").write_bytes(b"PK\x03\x04" + b"\x00" * 40)
    with pytest.raises(ValueError, match=r"torn\.npz"):
        body.load(tmp_path / "torn.npz")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_cuda_matches_cpu(model_arrays: dict[str, np.ndarray]) -> None:
    model = BodyModel(_data(model_arrays), dtype=torch.float64)
    betas, pose, trans = (torch.tensor(x) for x in random_inputs(9))
    cpu = model(betas, pose, trans)
    gpu = model.cuda()(betas.cuda(), pose.cuda(), trans.cuda())
    torch.testing.assert_close(gpu.vertices.cpu(), cpu.vertices)
