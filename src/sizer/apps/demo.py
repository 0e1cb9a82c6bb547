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
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from sizer import io, metrics
from sizer.apps.fitmap import FIT_MAP_MM, save_fit_maps
from sizer.apps.parse import ParsedMesh
from sizer.apps.recommend import (
    Recommendation,
    chart_for,
    choose_size,
    measure_fits,
    recommend,
    target_gap_mm,
)
from sizer.apps.resize import resize_garment, resize_mesh
from sizer.apps.session import Session
from sizer.body import BodyModel, default_body
from sizer.data.store import Sample
from sizer.garments import template
from sizer.sizes import SIZES
from sizer.viewer import ViewerLayer, heat_colors, write_viewer
from sizer.viz import SKIN, Layer, render, save_heatmap, save_views

__all__ = [
    "DEMO_OUTFIT",
    "DemoResult",
    "DemoRun",
    "compute_demo",
    "demo_summary",
    "run_demo",
    "write_meshes",
    "write_renders",
    "write_viewer_page",
]

logger = logging.getLogger(__name__)

DEMO_OUTFIT = ("t-shirt", "pants")
COLOURS = {"upper": (0.22, 0.42, 0.78), "lower": (0.32, 0.32, 0.38)}


@dataclass(frozen=True)
class DemoResult:
    """Attributes: where it wrote, the summary's text, the seconds each
    stage took."""

    out: Path
    summary: str
    seconds: dict[str, float]


@dataclass
class DemoRun:
    """What the demo computed, before anything is written.

    Attributes:
        seed: the subject's shape seed; betas (S,) its shape.
        outfit: the garment classes; sizes: the sizes draped and predicted.
        draped: size -> the draped sample, the ground truth.
        parsed: the parse of the size-M registration.
        resized: class -> size -> the parsed garment resized by SizerNet.
        from_truth: class -> size -> the draped M garment resized.
        advice: class -> the size recommendation for the parsed body
            (β̂, θ̂): the training data's typical garment of each size on
            it, with fit maps. (Fed the parsed garment, the fits would be
            measured against the body the parse found under the clothing,
            which the regressors make too large under the clothing.)
        truth_advice: class -> the same rule over the draped garments on
            the subject's own body: the size physics recommends.
        seconds: stage -> seconds.
    """

    seed: int
    outfit: list[str]
    sizes: list[str]
    betas: NDArray[np.float64]
    draped: dict[str, Sample]
    parsed: ParsedMesh
    resized: dict[str, dict[str, NDArray[np.float64]]]
    from_truth: dict[str, dict[str, NDArray[np.float64]]]
    advice: dict[str, Recommendation]
    truth_advice: dict[str, Recommendation] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def registration(self) -> NDArray[Any]:
        """The size-M mesh the demo parses."""
        return self.draped["M"].registration


def _drape_every_size(
    body: Any,
    betas: NDArray[np.float64],
    seed: int,
    outfit: Sequence[str],
    sizes: Sequence[str],
) -> dict[str, Sample]:
    from tqdm import tqdm

    from sizer.data.synth import Outfit, dress

    pose = np.zeros((body.num_joints, 3))
    draped = {}
    for size in tqdm(sizes, desc="draping the subject", unit="size"):
        arrays, _ = dress(body, Outfit("demo", betas, pose, dict.fromkeys(outfit, size), seed))
        draped[size] = Sample.from_arrays(arrays)
    return draped


def _errors(predicted: NDArray[np.float64], target: NDArray[Any], faces: Any) -> str:
    return (
        f"{float(metrics.v_err(predicted, target)):.1f} mm | "
        f"{float(metrics.a_err(predicted, target, faces)):.1f} %"
    )


def compute_demo(
    seed: int = 7,
    outfit: Sequence[str] = DEMO_OUTFIT,
    sizes: Sequence[str] = SIZES,
    session: Session | None = None,
) -> DemoRun:
    """Drape the subject in every size, parse the size-M mesh, resize and
    recommend (see the module docstring); nothing is written."""
    session = session if session is not None else Session()
    body = session.body
    chosen = [size for size in SIZES if size in {*sizes, "M"}]
    seconds: dict[str, float] = {}
    betas = body.sample_betas(1, seed=seed)[0].double().numpy()

    started = time.perf_counter()
    draped = _drape_every_size(body, betas, seed, outfit, chosen)
    seconds[f"drape (ground truth, {len(chosen)} sizes)"] = time.perf_counter() - started

    started = time.perf_counter()
    resized_mesh = resize_mesh(draped["M"].registration, outfit, chosen, "M", session=session)
    parsed = resized_mesh.parsed
    from_truth = {
        name: resize_garment(draped["M"].garments[name], name, "M", chosen, betas, session=session)
        for name in outfit
    }
    advice = {
        name: recommend(name, parsed.betas, parsed.pose, trans=parsed.trans, session=session)
        for name in outfit
    }
    seconds["parse, resize, recommend"] = time.perf_counter() - started
    truth = draped["M"]
    # The draped garments against the body they were draped on.
    subject = session.posed_body(truth.betas, truth.pose, truth.trans).under(truth.body)
    truth_advice = {}
    for name in outfit:
        fits = measure_fits(
            template(name, body), subject, {size: draped[size].garments[name] for size in chosen}
        )
        target = target_gap_mm(session.sizer_net(name))
        truth_advice[name] = choose_size(fits, target, "regular", *chart_for(name, subject))
    return DemoRun(
        seed,
        list(outfit),
        chosen,
        betas,
        draped,
        parsed,
        resized_mesh.garments,
        from_truth,
        advice,
        truth_advice,
        seconds,
    )


def write_meshes(run: DemoRun, folder: Path, body: BodyModel) -> None:
    """OBJs: the input, the parsed body and garments, every resized and
    draped size, under `folder/meshes`."""
    mesh_dir = folder / "meshes"
    mesh_dir.mkdir(parents=True, exist_ok=True)
    faces = body.faces.numpy()
    io.save_mesh(mesh_dir / "input.obj", run.registration, faces)
    io.save_mesh(mesh_dir / "body.obj", run.parsed.body, faces)
    io.save_mesh(mesh_dir / "smooth_body.obj", run.parsed.smooth_body, faces)
    for name in run.outfit:
        tpl = template(name, body)
        io.save_mesh(mesh_dir / f"{name}.obj", run.parsed.garments[name], tpl.faces)
        for size in run.sizes:
            io.save_mesh(mesh_dir / f"{name}-{size}.obj", run.resized[name][size], tpl.faces)
            io.save_mesh(
                mesh_dir / f"{name}-{size}-draped.obj",
                run.draped[size].garments[name],
                tpl.faces,
            )


def _outfit_layers(
    garments: dict[str, NDArray[Any]], under: NDArray[Any], body: BodyModel
) -> list[Layer]:
    layers = [Layer(under, body.faces.numpy(), SKIN)]
    templates = {name: template(name, body) for name in garments}
    for name in sorted(garments, key=lambda n: templates[n].layer == "upper"):
        tpl = templates[name]
        layers.append(Layer(garments[name], tpl.faces, COLOURS[tpl.layer], inflate=0.002))
    return layers


def _change_mm(run: DemoRun, name: str) -> NDArray[np.float64]:
    """Per-vertex displacement (mm) of a resized garment, smallest size to largest."""
    smallest, largest = run.resized[name][run.sizes[0]], run.resized[name][run.sizes[-1]]
    change: NDArray[np.float64] = 1000.0 * np.linalg.norm(largest - smallest, axis=1)
    return change


def write_renders(run: DemoRun, folder: Path, body: BodyModel) -> None:
    """PNGs: the input, the parse, each size and a strip of them, and per
    class a heat map of the change across sizes, of the parsing error and
    the fit map of every size."""
    faces = body.faces.numpy()
    parsed = run.parsed
    save_views(folder / "input.png", [Layer(run.registration, faces, (0.75, 0.75, 0.75))])
    save_views(folder / "parsed.png", _outfit_layers(parsed.garments, parsed.body, body))
    strip = []
    for size in run.sizes:
        garments = {name: run.resized[name][size] for name in run.outfit}
        layers = _outfit_layers(garments, parsed.body, body)
        save_views(folder / f"resized-{size}.png", layers, ("front",))
        strip.append(render(layers, "front", 384))
    sheet = Image.new("RGB", (384 * len(strip), 384), (255, 255, 255))
    for index, (size, image) in enumerate(zip(run.sizes, strip, strict=True)):
        ImageDraw.Draw(image).text((12, 12), size, fill=(0, 0, 0))
        sheet.paste(image, (384 * index, 0))
    sheet.save(folder / "sizes.png")
    for name in run.outfit:
        tpl = template(name, body)
        change = _change_mm(run, name)
        save_heatmap(
            folder / f"heatmap-{name}.png",
            run.resized[name][run.sizes[-1]],
            tpl.faces,
            change,
            f"{name}: vertex displacement {run.sizes[0]} to {run.sizes[-1]} (mm)",
            vmax=float(np.percentile(change, 99)),
            context=[Layer(parsed.body, faces, SKIN)],
        )
        error = 1000.0 * np.linalg.norm(
            parsed.garments[name] - run.draped["M"].garments[name], axis=1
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
        save_fit_maps(folder, run.advice[name], tpl, parsed.smooth_body, faces)


def write_viewer_page(run: DemoRun, folder: Path, body: BodyModel) -> None:
    """`viewer.html`: every mesh, interactive, self-contained; the size
    switch shows each garment in that size on the parsed body as the size
    advice measured it (its fit map under the heat-map toggle) and,
    ticked, the parsed garment resized to it."""
    faces = body.faces.numpy()
    layers = [
        ViewerLayer("input (size M)", run.registration, faces, (0.75, 0.75, 0.75), visible=False),
        ViewerLayer("parsed body", run.parsed.body, faces, SKIN),
    ]
    for name in run.outfit:
        tpl = template(name, body)
        colour = COLOURS[tpl.layer]
        layers.append(
            ViewerLayer(
                f"{name} parsed", run.parsed.garments[name], tpl.faces, colour, visible=False
            )
        )
        fits = {item.size: item for item in run.advice[name].fits}
        for size in run.sizes:
            mapped = fits[size].fit_map
            assert mapped is not None  # recommend's fits carry their maps
            layers.append(
                ViewerLayer(
                    name,
                    fits[size].garment,
                    tpl.faces,
                    colour,
                    legend=f"gap to the body, 0 to {FIT_MAP_MM:.0f} mm",
                    size=size,
                    heat=heat_colors(np.clip(mapped.gaps_mm, 0.0, None), FIT_MAP_MM),
                )
            )
            layers.append(
                ViewerLayer(
                    f"{name} resized from the parse",
                    run.resized[name][size],
                    tpl.faces,
                    colour,
                    size=size,
                    visible=False,
                )
            )
        change = _change_mm(run, name)
        top = float(np.percentile(change, 99))
        layers.append(
            ViewerLayer(
                f"{name} {run.sizes[0]} to {run.sizes[-1]} change",
                run.resized[name][run.sizes[-1]],
                tpl.faces,
                heat_colors(change, top),
                legend=f"0 to {top:.0f} mm",
                visible=False,
            )
        )
    write_viewer(folder / "viewer.html", layers, title="sizer demo", size="M")


def demo_summary(run: DemoRun, body: BodyModel) -> str:
    """The Markdown summary: errors against the draped sizes, the
    recommendations, the files and the time of each stage."""
    faces = body.faces.numpy()
    sizes = run.sizes
    lines = [
        "# sizer demo",
        "",
        f"A new subject (shape seed {run.seed}) in a {' and '.join(run.outfit)}, draped in "
        "every size with the cloth simulator; the size-M mesh is parsed by the shipped networks "
        "and its garments are resized by SizerNet to every size. Errors are against the draped "
        "garments (V_err | A_err).",
        "",
        "## Parsing the size-M mesh",
        "",
        "| layer | V_err | A_err |",
        "|---|---:|---:|",
    ]
    for name in run.outfit:
        tpl = template(name, body)
        truth = run.draped["M"].garments[name]
        lines.append(f"| {name} | {_errors(run.parsed.garments[name], truth, tpl.faces)} |")
    lines.append(f"| body | {_errors(run.parsed.body, run.draped['M'].body, faces)} |")
    lines += [
        "",
        "## Resizing from M",
        "",
        "| garment | size | from the parsed garment: V_err | A_err "
        "| from the draped M garment: V_err | A_err |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for name in run.outfit:
        tpl = template(name, body)
        for size in sizes:
            truth = run.draped[size].garments[name]
            lines.append(
                f"| {name} | {size} | {_errors(run.resized[name][size], truth, tpl.faces)} | "
                f"{_errors(run.from_truth[name][size], truth, tpl.faces)} |"
            )
    lines += ["", "## Size recommendation (regular fit, on the parsed body)", ""]
    for name, result in run.advice.items():
        physics = run.truth_advice.get(name)
        verdict = ""
        if physics is not None:
            agree = "agrees" if physics.size == result.size else "disagrees"
            verdict = (
                f" (the draped garments give {physics.size}: SizerNet {agree} with the physics)"
            )
        lines.append(f"- **{name}: {result.size}**{verdict}")
        lines += [f"  - {reason}" for reason in result.reasons]
        if physics is not None:
            lines.append("  - from the draped garments on the subject's own body:")
            lines += [f"    - {reason}" for reason in physics.reasons]
    lines += ["", "## Files", ""]
    lines += [
        "- `viewer.html`: every mesh, interactive, no network needed",
        "- `input.png`, `parsed.png`, `resized-<size>.png`, `sizes.png`: renders",
        f"- `heatmap-<class>.png`: per-vertex change from {sizes[0]} to {sizes[-1]}",
        "- `parse-error-<class>.png`: per-vertex parsing error",
        "- `fit-<class>-<size>.png`: the fit map of each size (gap to the body, tight regions)",
        "- `meshes/`: the input, the parsed body and garments, every resized and draped size",
        "",
        "## Time (seconds)",
        "",
    ]
    lines += [f"- {stage}: {value:.1f}" for stage, value in run.seconds.items()]
    return "\n".join(lines) + "\n"


def run_demo(
    out: str | Path,
    seed: int = 7,
    outfit: Sequence[str] = DEMO_OUTFIT,
    sizes: Sequence[str] = SIZES,
) -> DemoResult:
    """Run the demo into `out` (created if missing): `compute_demo`, then
    the writers. `seed` picks the subject's shape, `outfit` the garments
    (one upper, one lower; shipped weights needed), `sizes` the sizes
    draped and predicted (M, the parsed one, always among them)."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    session = Session(default_body())
    run = compute_demo(seed, outfit, sizes, session)
    started = time.perf_counter()
    write_meshes(run, folder, session.body)
    write_renders(run, folder, session.body)
    write_viewer_page(run, folder, session.body)
    run.seconds["write meshes, renders, viewer"] = time.perf_counter() - started
    summary = demo_summary(run, session.body)
    (folder / "summary.md").write_text(summary)
    return DemoResult(folder, summary, run.seconds)
