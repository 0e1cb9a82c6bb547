"""The main job (`sizer demo`, `make demo`): a new subject dressed in two
garments, parsed, its garments resized to every size, and what came out
written as OBJs, PNG renders, heat maps, an HTML viewer and a summary.

The subject is draped in every size with the dataset generator's cloth
simulation (the `sim` extra), so each prediction is compared with the
physically draped garment of that size: the parse of the size-M mesh
against the draped layers, SizerNet's resizing of the parsed garment (and
of the draped M garment) against the draped garment of each size.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from sizer import io, metrics
from sizer.apps.recommend import recommend
from sizer.apps.resize import resize_garment, resize_mesh
from sizer.apps.session import Session
from sizer.body import default_body
from sizer.garments import template
from sizer.sizes import SIZES
from sizer.viewer import ViewerLayer, heat_colors, write_viewer
from sizer.viz import Layer, render, save_heatmap, save_views

__all__ = ["DEMO_OUTFIT", "DemoResult", "run_demo"]

logger = logging.getLogger(__name__)

DEMO_OUTFIT = ("t-shirt", "pants")
SKIN = (0.87, 0.72, 0.62)
COLOURS = {"upper": (0.22, 0.42, 0.78), "lower": (0.32, 0.32, 0.38)}


@dataclass(frozen=True)
class DemoResult:
    """Attributes: where it wrote, the summary's text, the seconds each
    stage took."""

    out: Path
    summary: str
    seconds: dict[str, float]


def _drape_every_size(
    body: Any,
    betas: NDArray[np.float64],
    seed: int,
    outfit: Sequence[str],
    sizes: Sequence[str],
) -> dict[str, dict[str, NDArray[Any]]]:
    from tqdm import tqdm

    from sizer.data.synth import Outfit, dress

    pose = np.zeros((body.num_joints, 3))
    draped = {}
    for size in tqdm(sizes, desc="draping the subject", unit="size"):
        draped[size], _ = dress(
            body, Outfit("demo", betas, pose, dict.fromkeys(outfit, size), seed)
        )
    return draped


def _errors(predicted: NDArray[np.float64], target: NDArray[Any], faces: Any) -> str:
    return (
        f"{float(metrics.v_err(predicted, target)):.1f} mm | "
        f"{float(metrics.a_err(predicted, target, faces)):.1f} %"
    )


def run_demo(
    out: str | Path,
    seed: int = 7,
    outfit: Sequence[str] = DEMO_OUTFIT,
    sizes: Sequence[str] = SIZES,
) -> DemoResult:
    """Run the demo into `out` (created if missing); see the module
    docstring. `seed` picks the subject's shape, `outfit` the garments
    (one upper, one lower; shipped weights needed), `sizes` the sizes
    draped and predicted (M, the parsed one, always among them)."""
    sizes = [size for size in SIZES if size in {*sizes, "M"}]
    folder = Path(out)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    seconds: dict[str, float] = {}
    body = default_body()
    faces = body.faces.numpy()
    betas = body.sample_betas(1, seed=seed)[0].double().numpy()

    started = time.perf_counter()
    draped = _drape_every_size(body, betas, seed, outfit, sizes)
    seconds[f"drape (ground truth, {len(sizes)} sizes)"] = time.perf_counter() - started
    registration = draped["M"]["registration"]
    templates = {name: template(name, body) for name in outfit}

    started = time.perf_counter()
    # One session: each network loads once, each body is skinned once.
    session = Session(body)
    resized_mesh = resize_mesh(registration, outfit, sizes, "M", session=session)
    parsed, resized = resized_mesh.parsed, resized_mesh.garments
    from_truth = {
        name: resize_garment(
            draped["M"][f"garment/{name}"], name, "M", sizes, betas, session=session
        )
        for name in outfit
    }
    advice = {
        name: recommend(name, parsed.betas, parsed.pose, trans=parsed.trans, session=session)
        for name in outfit
    }
    seconds["parse, resize, recommend"] = time.perf_counter() - started

    started = time.perf_counter()
    mesh_dir = folder / "meshes"
    io.save_mesh(mesh_dir / "input.obj", registration, faces)
    io.save_mesh(mesh_dir / "body.obj", parsed.body, faces)
    io.save_mesh(mesh_dir / "smooth_body.obj", parsed.smooth_body, faces)
    for name, tpl in templates.items():
        io.save_mesh(mesh_dir / f"{name}.obj", parsed.garments[name], tpl.faces)
        for size in sizes:
            io.save_mesh(mesh_dir / f"{name}-{size}.obj", resized[name][size], tpl.faces)
            io.save_mesh(
                mesh_dir / f"{name}-{size}-draped.obj", draped[size][f"garment/{name}"], tpl.faces
            )

    def outfit_layers(garments: dict[str, NDArray[Any]], under: NDArray[Any]) -> list[Layer]:
        layers = [Layer(under, faces, SKIN)]
        for name in sorted(garments, key=lambda n: templates[n].layer == "upper"):
            tpl = templates[name]
            layers.append(Layer(garments[name], tpl.faces, COLOURS[tpl.layer], inflate=0.002))
        return layers

    save_views(folder / "input.png", [Layer(registration, faces, (0.75, 0.75, 0.75))])
    save_views(folder / "parsed.png", outfit_layers(parsed.garments, parsed.body))
    strip = []
    for size in sizes:
        garments = {name: resized[name][size] for name in outfit}
        layers = outfit_layers(garments, parsed.body)
        save_views(folder / f"resized-{size}.png", layers, ("front",))
        strip.append(render(layers, "front", 384))
    sheet = Image.new("RGB", (384 * len(strip), 384), (255, 255, 255))
    for index, (size, image) in enumerate(zip(sizes, strip, strict=True)):
        ImageDraw.Draw(image).text((12, 12), size, fill=(0, 0, 0))
        sheet.paste(image, (384 * index, 0))
    sheet.save(folder / "sizes.png")
    viewer_layers = [
        ViewerLayer("input (size M)", registration, faces, (0.75, 0.75, 0.75)),
        ViewerLayer("parsed body", parsed.body, faces, SKIN),
    ]
    for name, tpl in templates.items():
        change = 1000.0 * np.linalg.norm(resized[name][sizes[-1]] - resized[name][sizes[0]], axis=1)
        top = float(np.percentile(change, 99))
        save_heatmap(
            folder / f"heatmap-{name}.png",
            resized[name][sizes[-1]],
            tpl.faces,
            change,
            f"{name}: vertex displacement {sizes[0]} to {sizes[-1]} (mm)",
            vmax=top,
            context=[Layer(parsed.body, faces, SKIN)],
        )
        error = 1000.0 * np.linalg.norm(
            parsed.garments[name] - draped["M"][f"garment/{name}"], axis=1
        )
        save_heatmap(
            folder / f"parse-error-{name}.png",
            parsed.garments[name],
            tpl.faces,
            error,
            f"{name}: parsing error against the draped garment (mm)",
            vmax=float(np.percentile(error, 99)),
            context=[Layer(parsed.body, faces, SKIN)],
        )
        viewer_layers.append(
            ViewerLayer(f"{name} parsed", parsed.garments[name], tpl.faces, COLOURS[tpl.layer])
        )
        for size in sizes:
            viewer_layers.append(
                ViewerLayer(f"{name} {size}", resized[name][size], tpl.faces, COLOURS[tpl.layer])
            )
        viewer_layers.append(
            ViewerLayer(
                f"{name} {sizes[0]} to {sizes[-1]} change",
                resized[name][sizes[-1]],
                tpl.faces,
                heat_colors(change, top),
                legend=f"0 to {top:.0f} mm",
            )
        )
    write_viewer(folder / "viewer.html", viewer_layers, title="sizer demo")
    seconds["write meshes, renders, viewer"] = time.perf_counter() - started

    lines = [
        "# sizer demo",
        "",
        f"A new subject (shape seed {seed}) in a {' and '.join(outfit)}, draped in every "
        "size with the cloth simulator; the size-M mesh is parsed by the shipped networks and "
        "its garments are resized by SizerNet to every size. Errors are against the draped "
        "garments (V_err | A_err).",
        "",
        "## Parsing the size-M mesh",
        "",
        "| layer | V_err | A_err |",
        "|---|---:|---:|",
    ]
    for name, tpl in templates.items():
        truth = draped["M"][f"garment/{name}"]
        lines.append(f"| {name} | {_errors(parsed.garments[name], truth, tpl.faces)} |")
    lines.append(f"| body | {_errors(parsed.body, draped['M']['body'], faces)} |")
    lines += [
        "",
        "## Resizing from M",
        "",
        "| garment | size | from the parsed garment: V_err | A_err "
        "| from the draped M garment: V_err | A_err |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for name, tpl in templates.items():
        for size in sizes:
            truth = draped[size][f"garment/{name}"]
            lines.append(
                f"| {name} | {size} | {_errors(resized[name][size], truth, tpl.faces)} | "
                f"{_errors(from_truth[name][size], truth, tpl.faces)} |"
            )
    lines += ["", "## Size recommendation (regular fit, on the parsed body)", ""]
    for name, result in advice.items():
        lines.append(f"- **{name}: {result.size}**")
        lines += [f"  - {reason}" for reason in result.reasons]
    lines += ["", "## Files", ""]
    lines += [
        "- `viewer.html`: every mesh, interactive, no network needed",
        "- `input.png`, `parsed.png`, `resized-<size>.png`, `sizes.png`: renders",
        f"- `heatmap-<class>.png`: per-vertex change from {sizes[0]} to {sizes[-1]}",
        "- `parse-error-<class>.png`: per-vertex parsing error",
        "- `meshes/`: the input, the parsed body and garments, every resized and draped size",
        "",
        "## Time (seconds)",
        "",
    ]
    lines += [f"- {stage}: {value:.1f}" for stage, value in seconds.items()]
    summary = "\n".join(lines) + "\n"
    (folder / "summary.md").write_text(summary)
    return DemoResult(folder, summary, seconds)
