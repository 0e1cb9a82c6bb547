"""The wheel users install, in an environment like theirs.

The wheel is built as `make wheel` builds it (one abi3 wheel, manylinux
2.17 through zig) and checked with auditwheel and abi3audit. A fresh
virtual environment gets the floors of the runtime ranges first
(constraints/oldest.txt: torch 2.4.1, numpy 1.26 — "another allowed
torch" than the one `make` pins), then the wheel: the torch stays, no
extra (tensorboard, newton, trimesh, scipy) comes along, and the README's
quick start, `sizer parse` and `sizer recommend` run there and give what
the newest pins give here. Slow (a few minutes, most of it pip
downloading torch); needs network access to PyPI, as `make` does.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from sizer import body, io
from sizer.apps import parse_mesh
from sizer.body import REGIONS
from sizer.geometry import vertex_normals

ROOT = Path(__file__).parents[1]
OLDEST = ROOT / "constraints" / "oldest.txt"
EXTRAS = ("tensorboard", "newton", "warp", "trimesh", "scipy", "ray")


def _environ() -> dict[str, str]:
    """This environment's variables without what `make` sets for its own
    venv: the pins of constraints/newest.txt and the active venv."""
    environ = {k: v for k, v in os.environ.items() if k not in ("PIP_CONSTRAINT", "VIRTUAL_ENV")}
    environ["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{environ.get('PATH', '')}"
    return environ


def _run(command: list[str], cwd: Path | None = None) -> str:
    done = subprocess.run(
        command, capture_output=True, text=True, cwd=cwd, env=_environ(), timeout=1200
    )
    assert done.returncode == 0, f"{' '.join(command)}\n{done.stdout}\n{done.stderr}"
    return done.stdout


def _pins(path: Path) -> dict[str, str]:
    pins = {}
    for line in path.read_text().splitlines():
        if line and not line.startswith("#"):
            name, version = line.split("==")
            pins[name.lower()] = version
    return pins


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("ziglang", reason="the manylinux wheel links through zig (dev extra)")
    maturin = shutil.which("maturin", path=_environ()["PATH"])
    assert maturin, "maturin is missing (dev extra)"
    out = tmp_path_factory.mktemp("dist")
    build = ["build", "--release", "--zig", "--compatibility", "manylinux2014", "--quiet"]
    _run([maturin, *build, "--out", str(out)], cwd=ROOT)
    (built,) = out.glob("*.whl")
    return built


@pytest.fixture(scope="module")
def user_env(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A fresh venv holding the oldest allowed torch, then the wheel."""
    root = tmp_path_factory.mktemp("user-env")
    _run([sys.executable, "-m", "venv", str(root / "venv")])
    python = root / "venv" / "bin" / "python"
    pins = _pins(OLDEST)
    _run([str(python), "-m", "pip", "install", "--quiet", "-c", str(OLDEST), *pins])
    before = _versions(python)
    _run([str(python), "-m", "pip", "install", "--quiet", str(wheel)])
    return {"python": python, "bin": python.parent, "pins": pins, "before": before}


def _versions(python: Path) -> dict[str, str]:
    listed = json.loads(_run([str(python), "-m", "pip", "list", "--format", "json"]))
    return {entry["name"].lower(): entry["version"] for entry in listed}


def test_the_wheel_is_one_abi3_manylinux_2_17_wheel(wheel: Path) -> None:
    assert "-cp310-abi3-" in wheel.name, wheel.name
    assert "manylinux_2_17_x86_64" in wheel.name, wheel.name
    bin_dir = Path(sys.executable).parent
    shown = _run([str(bin_dir / "auditwheel"), "show", str(wheel)])
    assert re.search(
        r'consistent with the following platform tag:\s+"manylinux_2_17_x86_64"', shown
    )
    report = json.loads(_run([str(bin_dir / "abi3audit"), "--strict", "--report", str(wheel)]))
    (extensions,) = (spec["wheel"] for spec in report["specs"].values())
    assert [extension["name"] for extension in extensions] == ["_core.abi3.so"]
    for extension in extensions:
        result = extension["result"]
        assert result["is_abi3"], result
        assert result["is_abi3_baseline_compatible"], result
        assert result["baseline"] == result["computed"] == "3.10", result
        assert not result["non_abi3_symbols"], result


def test_installing_keeps_the_users_torch_and_pulls_no_extra(user_env: dict[str, Any]) -> None:
    after = _versions(user_env["python"])
    for name, version in user_env["pins"].items():
        assert after[name] == user_env["before"][name] == version, name
    assert "sizer" in after
    for extra in EXTRAS:
        assert not any(name.startswith(extra) for name in after), f"{extra} came with the wheel"
    _run([str(user_env["python"]), "-m", "pip", "check"])
    loaded = _run(
        [
            str(user_env["python"]),
            "-c",
            "import sys, sizer.apps, sizer.models; print(sorted(sys.modules))",
        ]
    )
    assert "torch" in loaded
    assert "tensorboard" not in loaded


def test_the_quick_start_runs_there(user_env: dict[str, Any], tmp_path: Path) -> None:
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## Quick start") :]
    (block,) = re.findall(r"```python\n(.*?)```", section[: section.index("\n## ", 1)], re.S)[:1]
    (tmp_path / "quick_start.py").write_text(block)
    _run([str(user_env["python"]), "quick_start.py"], cwd=tmp_path)
    assert (tmp_path / "body.obj").is_file()


def test_parse_and_recommend_run_there_as_here(user_env: dict[str, Any], tmp_path: Path) -> None:
    """The oldest torch and numpy give the newest pins' parse (0.05 mm) and
    the same advice."""
    model = body.load()
    with torch.no_grad():
        vertices = model(betas=model.sample_betas(1, seed=5)).vertices[0].numpy()
    covered = np.isin(
        model.region_labels.numpy(), [REGIONS.index(name) for name in ("torso", "hips", "thigh")]
    )
    faces = model.faces.numpy().astype(np.int32)
    clothed = (vertices + 0.012 * vertex_normals(vertices, faces) * covered[:, None]).astype(
        np.float32
    )
    io.save_mesh(tmp_path / "clothed.obj", clothed, faces)
    sizer = str(user_env["bin"] / "sizer")
    _run([sizer, "parse", "clothed.obj", "-o", "parsed", "--classes", "t-shirt", "pants"], tmp_path)
    here = parse_mesh(io.load_mesh(tmp_path / "clothed.obj").vertices, ["t-shirt", "pants"], model)
    for name, expected in (("t-shirt", here.garments["t-shirt"]), ("body", here.body)):
        there = io.load_mesh(tmp_path / "parsed" / f"{name}.obj").vertices
        assert np.abs(there - expected).max() < 5e-5, name
    recommend = ["recommend", "--class", "t-shirt", "--params", "parsed/parse.json"]
    advice = _run([sizer, *recommend], tmp_path)
    local = subprocess.run(
        [sys.executable, "-m", "sizer", *recommend],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=True,
    ).stdout
    assert advice.splitlines()[0] == local.splitlines()[0], (advice, local)
