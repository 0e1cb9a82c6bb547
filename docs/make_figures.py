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


def _placed(points: np.ndarray, turn: bool, shift: np.ndarray) -> np.ndarray:
    """Points moved to their column; for the side view the body is turned
    90° about the up axis first, so one front render shows both views."""
    turned = points[:, [1, 0, 2]] * np.array([1.0, -1.0, 1.0]) if turn else points
    moved: np.ndarray = turned + shift
    return moved


def sewn_grid(sizes: tuple[str, ...] = ("S", "XL"), spacing: float = 0.95) -> None:
    """Generator v2: a t-shirt over trousers sewn in each of `sizes` (the
    same patterns for everyone) on a slim, an average and a heavy adult;
    front view above, side view below. Needs the sim extra (about 30 s an
    outfit)."""
    from sizer.data.synth import Outfit
    from sizer.data.synth.sewn import dress_sewn

    model = body.load("default")
    betas = spread_of_shapes(model, 3).double().numpy()
    faces = model.faces.numpy()
    rows: dict[str, list[viz.Layer]] = {"front": [], "side": []}
    column = 0
    for index, shape in enumerate(betas):
        for size in sizes:
            outfit = Outfit(
                f"s{index}",
                shape,
                np.zeros((model.num_joints, 3)),
                {"t-shirt": size, "pants": size},
                index,
            )
            arrays, _ = dress_sewn(model, outfit)
            shift = np.array([column * spacing, 0.0, 0.0])
            for view in ("front", "side"):
                turn = view == "side"
                rows[view].append(viz.Layer(_placed(arrays["body"], turn, shift), faces, SKIN))
                for name, layer in (("pants", "lower"), ("t-shirt", "upper")):
                    rows[view].append(
                        viz.Layer(
                            _placed(arrays[f"raw/{name}/vertices"], turn, shift),
                            arrays[f"raw/{name}/faces"],
                            CLOTH[layer],
                        )
                    )
            column += 1
    images = [viz.render(rows[view], "front", size=1600) for view in ("front", "side")]
    cropped = []
    for image in images:
        pixels = np.asarray(image)
        used = np.argwhere((pixels != 255).any(axis=2))
        (top, left), (bottom, right) = used.min(0) - 10, used.max(0) + 10
        cropped.append(image.crop((left, top, right, bottom)))
    from PIL import Image

    width = max(image.width for image in cropped)
    sheet = Image.new("RGB", (width, sum(image.height for image in cropped)), "white")
    top = 0
    for image in cropped:
        sheet.paste(image, (0, top))
        top += image.height
    sheet.save(OUT / "sewn_sizes.png")


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    garment_grid()
    sewn_grid()


if __name__ == "__main__":
    main()
