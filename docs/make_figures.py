"""Render the README's pictures into docs/images/ (headless).

python docs/make_figures.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from sizer import body, garments, viz

OUT = Path(__file__).parent / "images"
SKIN = (0.87, 0.74, 0.63)
CLOTH = {"upper": (0.24, 0.44, 0.78), "lower": (0.22, 0.30, 0.42)}


def spread_of_shapes(model: body.BodyModel, count: int) -> torch.Tensor:
    """`count` sampled adults spanning slim to heavy: the smallest, middle
    and largest body volume among 64 samples."""
    betas = model.sample_betas(64, seed=11)
    with torch.no_grad():
        vertices = model(betas=betas).vertices
    f = model.faces
    volume = torch.einsum(
        "bfc,bfc->b",
        vertices[:, f[:, 0]],
        torch.linalg.cross(vertices[:, f[:, 1]], vertices[:, f[:, 2]], dim=-1),
    )
    order = torch.argsort(volume)
    picks = torch.linspace(0, len(order) - 1, count).round().long()
    return betas[order[picks]]


def garment_grid(shapes: int = 3, spacing: float = 0.95) -> None:
    """Every class (columns) on three sampled adult shapes (rows), front view."""
    model = body.load("default", dtype="float64")
    betas = spread_of_shapes(model, shapes)
    with torch.no_grad():
        bodies = model(betas=betas).vertices.numpy()
    faces = model.faces.numpy()
    layers = []
    for column, name in enumerate(garments.GARMENT_CLASSES):
        template = garments.template(name, model)
        with torch.no_grad():
            dressed = garments.garment_vertices(model, template, betas=betas).numpy()
        for row in range(shapes):
            shift = np.array([column * spacing, 0.0, -row * 1.95])
            layers.append(viz.Layer(bodies[row] + shift, faces, SKIN))
            layers.append(
                viz.Layer(
                    dressed[row] + shift, template.faces, CLOTH[template.layer], inflate=0.004
                )
            )
    image = viz.render(layers, "front", size=2000)
    # Crop the empty margins of the square frame.
    pixels = np.asarray(image)
    used = np.argwhere((pixels != 255).any(axis=2))
    (top, left), (bottom, right) = used.min(0) - 10, used.max(0) + 10
    image.crop((left, top, right, bottom)).save(OUT / "garment_classes.png")


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    garment_grid()


if __name__ == "__main__":
    main()
