"""Shared fixtures and naive reference implementations for the tests.

The references here are deliberately simple (loops and dense numpy in
float64) so that they are obviously right; the kernels are checked against
them, never against themselves.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from filelock import FileLock
from numpy.typing import NDArray

from sizer.geometry import body_like, uv_sphere


@pytest.fixture(scope="session")
def sphere() -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    return uv_sphere(16, 24, 1.0)


@pytest.fixture(scope="session")
def body() -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    return body_like(30, 32, seed=3)


def _made_once(
    tmp_path_factory: pytest.TempPathFactory, name: str, make: Callable[[Path], object]
) -> Path:
    """The directory `name`, filled by `make` once per test run: under
    pytest-xdist the first worker to ask makes it while the others wait,
    and all of them read it (each worker has its own session fixtures)."""
    if "PYTEST_XDIST_WORKER" not in os.environ:
        root = tmp_path_factory.mktemp(name)
        make(root)
        return root
    # Every worker's base temp directory sits in the run's own.
    root = tmp_path_factory.getbasetemp().parent / name
    with FileLock(f"{root}.lock"):
        done = Path(f"{root}.made")  # beside it: the directory holds only what `make` wrote
        if not done.exists():
            root.mkdir(exist_ok=True)
            make(root)
            done.touch()
    return root


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The `tiny` synthetic preset, draped once per test run (minutes on
    two cores; needs newton)."""
    pytest.importorskip("newton")
    from sizer.data import synthesize

    return _made_once(
        tmp_path_factory, "tiny", lambda root: synthesize(root, "tiny", seed=0, workers=2)
    )


@pytest.fixture(scope="session")
def smoke_weights(tiny_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Weights files (as `export_weights` writes them) of one-epoch smoke
    runs on the tiny preset of every network the applications use: the
    regressors, ParserNets for t-shirt, pants and the body, SizerNets for
    t-shirt and pants. Point SIZER_WEIGHTS at the directory to use them."""
    made = _made_once(tmp_path_factory, "smoke", lambda root: _train_smoke(tiny_dataset, root))
    return made / "weights"


def _train_smoke(tiny_dataset: Path, root: Path) -> None:
    from sizer import body
    from sizer.training import load_config, train
    from sizer.training.config import preset_path
    from sizer.training.export import export_weights, typical_fits

    runs, out = root / "runs", root / "weights"
    runs.mkdir()
    out.mkdir()
    jobs = [("poseshape", "", "poseshape.pt")]
    jobs += [("parser", name, f"parser-{name}.pt") for name in ("t-shirt", "pants", "body")]
    jobs += [("sizer", name, f"sizer-{name}.pt") for name in ("t-shirt", "pants")]
    model = body.load("default")
    for task, garment_class, file_name in jobs:
        config = load_config(
            preset_path(f"{task}-smoke"),
            data=str(tiny_dataset),
            out=str(runs / file_name.removesuffix(".pt")),
            garment_class=garment_class or None,
            epochs=1,
        )
        train(config)
        extras = typical_fits(tiny_dataset, garment_class, model) if task == "sizer" else None
        export_weights(Path(config.out) / "checkpoint.pt", out / file_name, extras)


def segment_distance(
    points: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distance from each point (P, 3) to each segment a-b (F, 3): (P, F)."""
    ab = b - a  # (F, 3)
    ap = points[:, None, :] - a[None]  # (P, F, 3)
    length2 = np.einsum("fc,fc->f", ab, ab)
    t = np.where(length2 > 0, np.einsum("pfc,fc->pf", ap, ab) / np.maximum(length2, 1e-300), 0.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=-1)


def point_triangle_distance(
    points: NDArray[np.floating], vertices: NDArray[np.floating], faces: NDArray[np.integer]
) -> NDArray[np.float64]:
    """Brute-force distance from each point to the mesh: (P,), float64.

    The closest point of a triangle is either the projection onto its plane
    (when that lies inside) or the closest point of one of its edges.
    """
    p = np.asarray(points, np.float64)
    a, b, c = (np.asarray(vertices, np.float64)[faces[:, i]] for i in range(3))
    edges = np.minimum(
        np.minimum(segment_distance(p, a, b), segment_distance(p, b, c)), segment_distance(p, c, a)
    )
    normal = np.cross(b - a, c - a)  # (F, 3)
    norm = np.linalg.norm(normal, axis=1)
    solid = norm > 1e-12 * np.maximum(
        np.linalg.norm(b - a, axis=1) * np.linalg.norm(c - a, axis=1), 1e-300
    )
    unit = normal / np.where(norm > 0, norm, 1.0)[:, None]
    height = np.einsum("pfc,fc->pf", p[:, None] - a[None], unit)
    projected = p[:, None] - height[..., None] * unit[None]  # (P, F, 3)
    inside = np.ones(height.shape, dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        side = np.einsum("pfc,fc->pf", np.cross(v - u, projected - u[None]), normal)
        inside &= side >= 0
    plane = np.where(inside & solid[None], np.abs(height), np.inf)
    return np.minimum(edges, plane).min(axis=1)


def winding_number(
    points: NDArray[np.floating], vertices: NDArray[np.floating], faces: NDArray[np.integer]
) -> NDArray[np.float64]:
    """Generalised winding number (Jacobson et al. 2013): ~1 inside a closed
    outward-oriented mesh, ~0 outside. An independent inside/outside test."""
    p = np.asarray(points, np.float64)
    a, b, c = (np.asarray(vertices, np.float64)[faces[:, i]][None] - p[:, None] for i in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
    numerator = np.einsum("pfc,pfc->pf", a, np.cross(b, c))
    denominator = (
        la * lb * lc
        + np.einsum("pfc,pfc->pf", a, b) * lc
        + np.einsum("pfc,pfc->pf", b, c) * la
        + np.einsum("pfc,pfc->pf", c, a) * lb
    )
    return np.arctan2(numerator, denominator).sum(axis=1) / (2 * np.pi)
