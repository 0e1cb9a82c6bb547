"""The HTML viewer is self-contained and its script draws; heat colours."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from sizer.geometry import uv_sphere
from sizer.viewer import ViewerLayer, heat_colors, write_viewer

STUB = Path(__file__).with_name("viewer_stub.js")


@pytest.fixture
def page(tmp_path: Path) -> tuple[Path, np.ndarray, np.ndarray]:
    vertices, faces = uv_sphere(12, 16, radius=0.3)
    values = np.linalg.norm(vertices - vertices[0], axis=1)
    path = tmp_path / "viewer.html"
    write_viewer(
        path,
        [
            ViewerLayer("body", vertices, faces),
            ViewerLayer("change", vertices * 1.1, faces, heat_colors(values), "0-600 mm"),
        ],
        title="a <test>",
    )
    return path, vertices, faces


def test_viewer_is_self_contained(page: tuple[Path, np.ndarray, np.ndarray]) -> None:
    path, vertices, faces = page
    text = path.read_text()
    assert not re.search(r"https?:|//[a-z0-9.-]+\.[a-z]{2,}/|\bsrc\s*=|\bhref\s*=|@import", text)
    assert "<title>a &lt;test&gt;</title>" in text
    data = re.search(r'<script id="meshes" type="application/json">(.*?)</script>', text, re.S)
    assert data is not None
    layers = json.loads(data.group(1))
    assert [layer["name"] for layer in layers] == ["body", "change"]
    np.testing.assert_allclose(
        np.array(layers[0]["vertices"]).reshape(-1, 3) / 1e4, vertices, atol=5e-5
    )
    np.testing.assert_array_equal(np.array(layers[0]["faces"]).reshape(-1, 3), faces)


@pytest.mark.skipif(shutil.which("node") is None, reason="needs node to run the viewer's script")
def test_viewer_script_draws_the_front_half(page: tuple[Path, np.ndarray, np.ndarray]) -> None:
    path, _, faces = page
    result = subprocess.run(
        ["node", str(STUB), str(path)], capture_output=True, text=True, check=True
    )
    drawn = int(result.stdout.strip())
    # Two closed spheres seen from the front: about half of each one's faces.
    assert 0.4 * 2 * len(faces) < drawn < 0.6 * 2 * len(faces)


def test_heat_colors_and_bad_input() -> None:
    colors = heat_colors(np.array([0.0, 0.5, 1.0, 2.0]), vmax=1.0)
    assert colors.shape == (4, 3)
    np.testing.assert_allclose(colors[2], colors[3])  # clipped at vmax
    luminance = colors @ np.array([0.2126, 0.7152, 0.0722])
    assert luminance[0] < luminance[1] < luminance[2]
    with pytest.raises(ValueError, match="finite numbers"):
        heat_colors(np.array([np.nan]))
    with pytest.raises(ValueError, match="no layers"):
        write_viewer("unused.html", [])
    vertices, faces = uv_sphere(4, 6)
    with pytest.raises(ValueError, match=r"color must be one RGB or \(26, 3\)"):
        write_viewer("unused.html", [ViewerLayer("x", vertices, faces, np.zeros((5, 3)))])
