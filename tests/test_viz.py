"""Headless renders."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sizer import viz
from sizer.geometry import uv_sphere


def test_render_draws_the_mesh_and_garment_layers_on_top() -> None:
    vertices, faces = uv_sphere(20, 30, 0.5)
    plain = np.asarray(viz.render([(vertices, faces)], size=128))
    assert plain.shape == (128, 128, 3)
    centre, corner = plain[64, 64], plain[2, 2]
    assert tuple(corner) == (255, 255, 255)
    assert centre.sum() < 3 * 255  # shaded grey, not background
    # A red cap over the front half, drawn as a later layer, shows in red.
    front = faces[(vertices[faces].mean(1) @ np.array([0, -1, 0])) > 0.2]
    layered = np.asarray(
        viz.render(
            [(vertices, faces), viz.Layer(vertices, front, (1.0, 0.0, 0.0), inflate=0.002)],
            size=128,
        )
    )
    r, g, b = (int(x) for x in layered[64, 64])
    assert r > 2 * max(g, b)


def test_views_differ_and_per_vertex_colours_work(tmp_path: Path) -> None:
    vertices, faces = uv_sphere(10, 16, 0.5)
    vertices = vertices * np.array([1.0, 0.3, 1.0], dtype=np.float32)  # a flattened ball
    colours = np.zeros((len(vertices), 3), dtype=np.float32)
    colours[:, 0] = (vertices[:, 2] > 0).astype(np.float32)
    front = np.asarray(viz.render([viz.Layer(vertices, faces, colours)], "front", size=96))
    side = np.asarray(viz.render([viz.Layer(vertices, faces, colours)], "side", size=96))
    assert (front != 255).any(axis=2).sum() > 1.5 * (side != 255).any(axis=2).sum()
    viz.save_views(
        tmp_path / "sheet.png", [(vertices, faces)], views=("front", "side", "back"), size=64
    )
    with Image.open(tmp_path / "sheet.png") as sheet:
        assert sheet.size == (192, 64)


def test_bad_input() -> None:
    vertices, faces = uv_sphere(4, 6)
    with pytest.raises(ValueError, match="view: expected one of"):
        viz.render([(vertices, faces)], view="top")
    with pytest.raises(ValueError, match="nothing to draw"):
        viz.render([])


def test_heatmap_sheet(tmp_path: Path) -> None:
    vertices, faces = uv_sphere(12, 16, radius=0.3)
    values = 10.0 * (vertices[:, 2] - vertices[:, 2].min())  # grows upwards
    path = tmp_path / "heat.png"
    viz.save_heatmap(
        path, vertices, faces, values, "change (mm)", views=("front", "side"), size=128
    )
    sheet = np.asarray(Image.open(path).convert("RGB")).astype(int)
    assert sheet.shape == (128 + 40, 2 * 128, 3)
    # The top of the sphere wears the yellow high end of the ramp, the bottom
    # its purple low end (shading scales the channels alike, not their order).
    front = sheet[:128, :128]
    top, bottom = front[22:32, 59:69].reshape(-1, 3), front[96:106, 59:69].reshape(-1, 3)
    assert (top[:, 1] - top[:, 2]).mean() > 60
    assert (bottom[:, 2] - bottom[:, 1]).mean() > 0
