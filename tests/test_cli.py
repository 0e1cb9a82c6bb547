"""The `sizer` command line, run as a user would (a subprocess)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from sizer.geometry import uv_sphere
from sizer.io import save_mesh


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sizer", *args], capture_output=True, text=True, check=False
    )


def test_showcase_runs_every_kernel_and_writes_a_summary(tmp_path: Path) -> None:
    result = run("showcase", "--out", str(tmp_path), "--queries", "500", "--repeats", "1")
    assert result.returncode == 0, result.stderr
    for step in (
        "load_mesh",
        "MeshBVH build",
        "closest_points",
        "signed_distances",
        "geodesic_knn",
        "gather_sum",
    ):
        assert step in result.stdout
    summary = (tmp_path / "summary.md").read_text()
    assert "| closest_points |" in summary
    assert (tmp_path / "body.obj").exists()


def test_showcase_on_a_user_mesh(tmp_path: Path) -> None:
    vertices, faces = uv_sphere(10, 12)
    save_mesh(tmp_path / "ball.ply", vertices, faces)
    result = run(
        "showcase",
        "--mesh",
        str(tmp_path / "ball.ply"),
        "--out",
        str(tmp_path / "out"),
        "--repeats",
        "1",
    )
    assert result.returncode == 0, result.stderr
    assert "122 vertices, 240 faces" in result.stdout


def test_bad_mesh_is_one_clear_line_without_traceback(tmp_path: Path) -> None:
    (tmp_path / "broken.obj").write_text("v 0 0 0\nf 1 2 3\n")
    result = run("showcase", "--mesh", str(tmp_path / "broken.obj"), "--out", str(tmp_path / "out"))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert result.stderr.strip().count("\n") == 0
    assert "broken.obj:2:" in result.stderr


def test_missing_mesh_exits_non_zero(tmp_path: Path) -> None:
    result = run("showcase", "--mesh", str(tmp_path / "nope.obj"), "--out", str(tmp_path))
    assert result.returncode == 2
    assert "no such file" in result.stderr


def test_bad_numbers_are_usage_errors(tmp_path: Path) -> None:
    for args, message in [
        (["showcase", "--repeats", "0"], "--repeats: expected an integer >= 1, got 0"),
        (["showcase", "--queries", "many"], "--queries: expected an integer, got 'many'"),
        (["recommend", "--class", "t-shirt", "--betas", "nan"], "expected a finite number"),
        (["data", "synth", "--preset", "tiny", "--workers", "-1"], "expected an integer >= 1"),
    ]:
        result = run(*args, "--out", str(tmp_path)) if args[0] == "showcase" else run(*args)
        assert result.returncode == 2, result.stderr
        assert message in result.stderr
        assert "Traceback" not in result.stderr


def test_register_outside_a_dataset_is_one_line(tmp_path: Path) -> None:
    result = run("data", "register", str(tmp_path))
    assert result.returncode == 2, result.stderr
    assert "no manifest" in result.stderr
    assert "Traceback" not in result.stderr


def test_help_lists_the_commands() -> None:
    result = run("--help")
    assert result.returncode == 0
    assert "showcase" in result.stdout
