"""Headless renders of bodies and garments to PNG (no display, no OpenGL).

Flat-shaded triangles drawn back to front (painter's algorithm) with Pillow,
under a fixed orthographic camera: good enough to look at a fit, fast on a
CPU (a 13k-vertex body in well under a second per view).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from sizer import _arrays
from sizer.geometry import vertex_normals

__all__ = ["SKIN", "VIEWS", "Layer", "render", "save_heatmap", "save_views"]

# Camera directions (from the subject towards the camera) for a Z-up body
# facing -Y, with the image's "right" axis.
VIEWS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "front": ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0)),
    "side": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "back": ((0.0, 1.0, 0.0), (-1.0, 0.0, 0.0)),
}


SKIN = (0.87, 0.72, 0.62)  # the body's colour in renders, heat maps and the viewer


@dataclass(frozen=True)
class Layer:
    """One mesh to draw: vertices (V, 3), faces (F, 3), an RGB colour in
    [0, 1] or per-vertex colours (V, 3) for heat maps, and `inflate`: metres
    to push it out along its normals for display (a garment that lies on
    the body would otherwise fight it for the same depth)."""

    vertices: NDArray[np.floating[Any]]
    faces: NDArray[np.integer[Any]]
    color: tuple[float, float, float] | NDArray[np.floating[Any]] = (0.8, 0.8, 0.8)
    inflate: float = 0.0


def _layer(value: Any) -> Layer:
    """A Layer from a Layer, a (vertices, faces) pair or a mesh object."""
    if isinstance(value, Layer):
        layer = value
    else:
        parts = _arrays.mesh_parts(value)
        layer = Layer(*(value if parts is None else parts))
    vertices = _arrays.points(layer.vertices, "vertices", batched=False)
    faces = _arrays.faces(layer.faces, len(vertices))
    if layer.inflate:
        vertices = vertices + np.float32(layer.inflate) * vertex_normals(vertices, faces)
    return Layer(vertices, faces, layer.color)


def render(
    layers: Sequence[Any],
    view: str = "front",
    size: int = 512,
    background: tuple[int, int, int] = (255, 255, 255),
    bounds: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> Image.Image:
    """Render `layers` (later ones drawn over earlier ones where they tie in
    depth) seen from `view` ("front", "side" or "back") as a square image.
    A layer is a `Layer`, a `(vertices, faces)` pair or a mesh object (a
    sizer `Mesh`, a `trimesh.Trimesh`), drawn grey.

    `bounds` (min, max corners) fixes the framing across images; by default
    it is the layers' bounding box.
    """
    if view not in VIEWS:
        raise ValueError(f"view: expected one of {sorted(VIEWS)}, got {view!r}")
    prepared = [_layer(layer) for layer in layers]
    if not prepared:
        raise ValueError("render: nothing to draw")
    towards, right = (np.array(axis) for axis in VIEWS[view])
    up = np.cross(towards, right)
    if bounds is None:
        stacked = np.concatenate([layer.vertices for layer in prepared])
        bounds = (stacked.min(0), stacked.max(0))
    low, high = (np.asarray(b, dtype=np.float64) for b in bounds)
    centre = (low + high) / 2
    extent = max(float(np.max(high - low)), 1e-9) * 1.08
    scale = size / extent
    image = Image.new("RGB", (size, size), background)
    draw = ImageDraw.Draw(image)
    polygons = []
    depths = []
    colours = []
    for order, layer in enumerate(prepared):
        v = layer.vertices.astype(np.float64) - centre
        x = v @ right * scale + size / 2
        y = size / 2 - v @ up * scale
        corners = v[layer.faces]  # (F, 3, 3)
        normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        lengths = np.linalg.norm(normals, axis=1)
        visible = normals @ towards > 0
        unit = normals / np.maximum(lengths, 1e-20)[:, None]
        # A key light from over the camera's right shoulder, whatever the view.
        light = towards + 0.6 * up + 0.3 * right
        shade = 0.35 + 0.65 * np.clip(unit @ (light / np.linalg.norm(light)), 0, 1)
        colour = np.asarray(layer.color, dtype=np.float64)
        if colour.ndim == 2:
            face_colour = colour[layer.faces].mean(axis=1)
        else:
            face_colour = np.broadcast_to(colour, (len(layer.faces), 3))
        rgb = np.clip(face_colour * shade[:, None] * 255, 0, 255).astype(np.uint8)
        # Later layers win ties within 1.5 cm of depth: painter's sorting by
        # centroid would otherwise let big body triangles poke through the
        # small garment triangles lying on them.
        depth = corners.mean(axis=1) @ towards + order * 0.015
        for face in np.flatnonzero(visible):
            a, b, c = layer.faces[face]
            polygons.append(((x[a], y[a]), (x[b], y[b]), (x[c], y[c])))
        depths.append(depth[visible])
        colours.append(rgb[visible])
    depth_all = np.concatenate(depths)
    colour_all = np.concatenate(colours)
    for index in np.argsort(depth_all):  # far (most negative) first
        fill = tuple(int(c) for c in colour_all[index])
        draw.polygon(polygons[index], fill=fill, outline=fill)
    return image


def save_views(
    path: str | os.PathLike[str],
    layers: Sequence[Any],
    views: Sequence[str] = ("front", "side"),
    size: int = 512,
) -> None:
    """Render several views of `layers` (as in `render`) side by side into one PNG."""
    prepared = [_layer(layer) for layer in layers]
    stacked = np.concatenate([layer.vertices for layer in prepared])
    bounds = (stacked.min(0), stacked.max(0))
    images = [render(prepared, view, size, bounds=bounds) for view in views]
    sheet = Image.new("RGB", (size * len(images), size), (255, 255, 255))
    for index, image in enumerate(images):
        sheet.paste(image, (index * size, 0))
    sheet.save(os.fspath(path))


def save_heatmap(
    path: str | os.PathLike[str],
    vertices: Any,
    faces: Any | None = None,
    values: Any = None,
    label: str | None = None,
    vmax: float | None = None,
    context: Sequence[Any] = (),
    views: Sequence[str] = ("front", "side", "back"),
    size: int = 512,
) -> None:
    """A heat map of per-vertex `values` (V,) (e.g. the change between two
    sizes, in mm) on a mesh, with grey `context` meshes behind it, several
    views side by side and a colour bar from 0 to `vmax` named `label`. A
    mesh object may stand for vertices and faces:
    `save_heatmap(path, mesh, values, label)`."""
    from sizer.viewer import heat_colors

    vertices, faces, values, label = _arrays.mesh_arrays(vertices, faces, values, label)
    values, label = _arrays.required(values, "values"), _arrays.required(label, "label")

    scalars = np.asarray(values, dtype=np.float64)
    top = float(scalars.max()) if vmax is None else float(vmax)
    layers = [*context, Layer(vertices, faces, heat_colors(scalars, top), inflate=0.002)]
    prepared = [_layer(layer) for layer in layers]
    stacked = np.concatenate([layer.vertices for layer in prepared])
    bounds = (stacked.min(0), stacked.max(0))
    images = [render(prepared, view, size, bounds=bounds) for view in views]
    bar = 40
    sheet = Image.new("RGB", (size * len(images), size + bar), (255, 255, 255))
    for index, image in enumerate(images):
        sheet.paste(image, (index * size, 0))
    width = sheet.width - 160
    ramp = (heat_colors(np.linspace(0.0, 1.0, width), 1.0) * 255).astype(np.uint8)
    strip = Image.fromarray(np.repeat(ramp[None], 12, axis=0))
    sheet.paste(strip, (80, size + 4))
    draw = ImageDraw.Draw(sheet)
    draw.text((8, size + 4), "0", fill=(0, 0, 0))
    draw.text((width + 88, size + 4), f"{top:.3g}", fill=(0, 0, 0))
    draw.text((80, size + 20), label, fill=(0, 0, 0))
    sheet.save(os.fspath(path))
