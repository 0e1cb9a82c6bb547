"""The HTML viewer is self-contained, and in a real browser (Debian's
headless Chromium, the network off) it draws every mesh, its size switch
and heat-map toggle work, and nothing goes to the console; heat colours.

The browser pages are real sizer output: a dressed body parsed by the
shipped networks, its t-shirt resized to every size, each size's gap to
the body as the heat map. With SIZER_SCREENSHOTS=DIR the screenshots are
kept in DIR (the README's picture is `viewer-XL-heat.png`)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from sizer.geometry import uv_sphere
from sizer.viewer import ViewerLayer, heat_colors, write_viewer

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="needs Chromium for the browser test (Debian's chromium; `make test` installs it "
    "where it can)",
)
WHITE = 250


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


@pytest.fixture(scope="module")
def outfit_page(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from sizer.apps import parse_mesh, resize_garment
    from sizer.apps.demo import COLOURS
    from sizer.body import REGIONS, default_body
    from sizer.garments import template
    from sizer.geometry import MeshBVH, vertex_normals
    from sizer.sizes import SIZES
    from sizer.viz import SKIN

    model = default_body()
    with torch.no_grad():
        vertices = model(betas=model.sample_betas(1, seed=5)).vertices[0].numpy()
    body_faces = model.faces.numpy().astype(np.int32)
    covered = np.isin(
        model.region_labels.numpy(),
        [REGIONS.index(name) for name in ("torso", "upper_arm", "hips", "thigh", "shin")],
    )
    clothed = vertices + 0.012 * vertex_normals(vertices, body_faces) * covered[:, None]
    parsed = parse_mesh(clothed, ["t-shirt", "pants"], model)
    sizes = resize_garment(
        parsed.garments["t-shirt"], "t-shirt", "M", SIZES, parsed.betas, parsed.pose,
        trans=parsed.trans,
    )  # fmt: skip
    under = MeshBVH(parsed.body, body_faces)
    shirt = template("t-shirt", model)
    layers = [
        ViewerLayer("body", parsed.body, body_faces, SKIN),
        ViewerLayer("pants", parsed.garments["pants"], template("pants", model).faces,
                    COLOURS["lower"]),
    ]  # fmt: skip
    for size, garment in sizes.items():
        gap_mm = 1000 * np.maximum(under.signed_distances(garment), 0)
        layers.append(
            ViewerLayer(
                "t-shirt", garment, shirt.faces, COLOURS["upper"], legend="gap to the body, "
                "0 to 40 mm", size=size, heat=heat_colors(gap_mm, 40.0),
            )
        )  # fmt: skip
    path = tmp_path_factory.mktemp("viewer") / "viewer.html"
    write_viewer(path, layers, title="sizer viewer", size="M")
    return path


def _open(page: Path, fragment: str, tmp_path: Path) -> tuple[dict[str, str], np.ndarray]:
    """The page's <body data-*> state and a screenshot, from headless
    Chromium with every host unresolvable and no proxy to reach."""
    assert CHROMIUM is not None
    url = page.as_uri() + "#" + fragment
    flags = [
        "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--no-first-run",
        "--disable-background-networking", "--disable-extensions",
        "--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=127.0.0.1:9",
        "--window-size=960,720", "--enable-logging=stderr", "--v=0",
    ]  # fmt: skip
    profile = f"--user-data-dir={tmp_path / 'profile'}"
    dom = subprocess.run(
        [CHROMIUM, *flags, profile, "--dump-dom", url],
        capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    body = re.search(r"<body([^>]*)>", dom.stdout)
    assert body is not None, dom.stdout[:500]
    state = dict(re.findall(r'data-([a-z]+)="([^"]*)"', body.group(1)))
    shot = tmp_path / f"viewer-{fragment.replace('&', '-').replace('=', '')}.png"
    taken = subprocess.run(
        [CHROMIUM, *flags, profile, f"--screenshot={shot}", url],
        capture_output=True, text=True, timeout=120, check=True,
    )  # fmt: skip
    for log in (dom.stderr, taken.stderr):
        console = [line for line in log.splitlines() if "CONSOLE" in line or "Uncaught" in line]
        assert not console, console
    keep = os.environ.get("SIZER_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(keep) / shot.name)
    return state, np.asarray(Image.open(shot).convert("RGB")).astype(np.int64)


def _blue(pixels: np.ndarray) -> int:
    """Pixels of the t-shirt's flat colour (blue is the brightest channel by far)."""
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return int(np.sum((b > r + 60) & (b > g + 40)))


def _heat(pixels: np.ndarray) -> int:
    """Pixels of the heat ramp's teal to yellow (green the brightest channel)."""
    r, g, b = pixels[..., 0], pixels[..., 1], pixels[..., 2]
    return int(np.sum((g >= r) & (g >= b) & (g - np.minimum(r, b) > 40)))


@needs_chromium
def test_the_viewer_draws_in_a_real_browser(outfit_page: Path, tmp_path: Path) -> None:
    state, pixels = _open(outfit_page, "", tmp_path)
    assert "error" not in state, state["error"]
    assert state["size"] == "M"  # where write_viewer started the switch
    assert state["layers"] == "body|pants|t-shirt M"
    assert int(state["drawn"]) > 10_000
    drawn = np.any(pixels < WHITE, axis=-1)
    assert drawn.mean() > 0.1  # the outfit fills a good part of the window
    assert _blue(pixels) > 5_000
    assert _heat(pixels) < 100


@needs_chromium
def test_the_size_switch_and_heat_toggle_work(outfit_page: Path, tmp_path: Path) -> None:
    small, small_pixels = _open(outfit_page, "size=S", tmp_path)
    large, large_pixels = _open(outfit_page, "size=XL", tmp_path)
    assert small["layers"] == "body|pants|t-shirt S"
    assert large["layers"] == "body|pants|t-shirt XL"
    # The XL shirt is longer and wider: it covers more of the window.
    assert _blue(large_pixels) > 1.05 * _blue(small_pixels)
    heat, heat_pixels = _open(outfit_page, "size=XL&heat=1", tmp_path)
    assert heat["heat"] == "1"
    assert _heat(large_pixels) < 100
    assert _heat(heat_pixels) > 0.1 * _blue(large_pixels)  # the larger gaps: teal to yellow
    # Only the shirt changes colour: about as many pixels as it covers.
    changed = np.sum(np.abs(heat_pixels - large_pixels).sum(axis=-1) > 60)
    assert 0.8 * _blue(large_pixels) < changed < 1.2 * _blue(large_pixels)
    alone, alone_pixels = _open(outfit_page, "size=L&hide=body,pants", tmp_path)
    assert alone["layers"] == "t-shirt L"
    skin = (alone_pixels[..., 0] > alone_pixels[..., 2] + 40) & (alone_pixels[..., 0] < WHITE)
    assert skin.sum() < 100
