"""Render the README's pictures into docs/images/ (headless).

python docs/make_figures.py
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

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


# Every class once: each upper garment over a lower one.
OUTFITS = (
    ("t-shirt", "pants"),
    ("polo", "shorts"),
    ("shirt", "skirt"),
    ("dress-shirt", "pants"),
    ("hoodie", "shorts"),
    ("vest", "skirt"),
    ("coat", "pants"),
)


def _drape(
    job: tuple[int, np.ndarray, str, str, str, Path],
) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """One outfit sewn and draped, kept in `cache` so a killed run resumes."""
    index, shape, upper, lower, size, cache = job
    names = (upper, lower)
    stored = cache / f"s{index}_{upper}_{lower}_{size}.npz"
    if not stored.is_file():
        os.environ["RAYON_NUM_THREADS"] = "1"
        torch.set_num_threads(1)
        from sizer.data.synth import Outfit
        from sizer.data.synth.sewn import dress_sewn

        model = body.load("default")
        outfit = Outfit(
            f"s{index}", shape, np.zeros((model.num_joints, 3)), {upper: size, lower: size}, index
        )
        arrays, _ = dress_sewn(model, outfit)
        keys = ["body"] + [f"raw/{n}/{part}" for n in names for part in ("vertices", "faces")]
        partial = stored.with_suffix(".tmp.npz")
        kept: dict[str, Any] = {key.replace("/", "."): arrays[key] for key in keys}
        np.savez(partial, **kept)
        partial.replace(stored)
    with np.load(stored) as arrays:
        return arrays["body"], {
            name: (arrays[f"raw.{name}.vertices"], arrays[f"raw.{name}.faces"]) for name in names
        }


def sewn_grid(
    sizes: tuple[str, ...] = ("S", "XL"), spacing: float = 0.95, workers: int = 2
) -> None:
    """Generator v2: every class sewn in each of `sizes` (the same patterns
    for everyone) on a slim, an average and a heavy adult, one outfit per
    row. Needs the sim extra (about a minute an outfit and worker); the
    drapes are kept in $SIZER_FIGURE_CACHE (default: a temporary folder;
    delete it after changing the generator)."""
    import multiprocessing
    import tempfile

    from PIL import Image, ImageDraw

    model = body.load("default")
    betas = spread_of_shapes(model, 3).double().numpy()
    faces = model.faces.numpy()
    cache = Path(os.environ.get("SIZER_FIGURE_CACHE", Path(tempfile.gettempdir()) / "sewn_grid"))
    cache.mkdir(parents=True, exist_ok=True)
    jobs = [
        (index, shape, upper, lower, size, cache)
        for upper, lower in OUTFITS
        for index, shape in enumerate(betas)
        for size in sizes
    ]
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        # One job at a time: cached jobs return at once, so default chunks
        # would hand one worker all the outfits still to drape.
        drapes = pool.map(_drape, jobs, chunksize=1)
    rows = []
    per_row = len(betas) * len(sizes)
    for row, (upper, lower) in enumerate(OUTFITS):
        layers = []
        for column in range(per_row):
            body_vertices, garments_draped = drapes[row * per_row + column]
            shift = np.array([column * spacing, 0.0, 0.0])
            layers.append(viz.Layer(body_vertices + shift, faces, SKIN))
            for name, layer in ((lower, "lower"), (upper, "upper")):
                vertices, garment_faces = garments_draped[name]
                layers.append(viz.Layer(vertices + shift, garment_faces, CLOTH[layer]))
        image = viz.render(layers, "front", size=1400)
        pixels = np.asarray(image)
        used = np.argwhere((pixels != 255).any(axis=2))
        (top, left), (bottom, right) = used.min(0) - 8, used.max(0) + 8
        image = image.crop((left, top, right, bottom))
        ImageDraw.Draw(image).text((6, 4), f"{upper} over {lower}", fill=(0, 0, 0))
        rows.append(image)
    width = max(image.width for image in rows)
    header = 18
    sheet = Image.new("RGB", (width, header + sum(image.height for image in rows)), "white")
    draw = ImageDraw.Draw(sheet)
    for column in range(per_row):
        shape, size = ("slim", "average", "heavy")[column // len(sizes)], sizes[column % len(sizes)]
        draw.text((int((column + 0.4) * width / per_row), 3), f"{shape} {size}", fill=(0, 0, 0))
    top = header
    for image in rows:
        sheet.paste(image, (0, top))
        top += image.height
    sheet.save(OUT / "sewn_sizes.png")


def registration_figure(seed: int = 4) -> None:
    """A raw capture registered: an average adult sewn into a shirt over
    trousers (needs the sim extra), its scan-like mesh made a scanner's
    (holes, floor, a random heading, millimetres, Y up), registered and
    drawn by `sizer register`'s writer."""
    import tempfile

    from sizer.apps.register import write_registration
    from sizer.data.synth import Outfit
    from sizer.data.synth.capture import scanner_mesh
    from sizer.data.synth.sewn import dress_sewn
    from sizer.registration import register

    model = body.load("default")
    betas = spread_of_shapes(model, 3).double().numpy()[1]
    outfit = Outfit("scan", betas, np.zeros((model.num_joints, 3)), {"shirt": "L", "pants": "L"}, 0)
    arrays, _ = dress_sewn(model, outfit, scan=True)
    with torch.no_grad():
        out = model(betas=torch.as_tensor(betas, dtype=torch.float32)[None])
    joints = {name: out.joints[0, i].double().numpy() for i, name in enumerate(model.joint_names)}
    capture = scanner_mesh(arrays["scan/vertices"], arrays["scan/faces"], joints, seed=seed)
    registration = register(capture.vertices, capture.faces, model)
    with tempfile.TemporaryDirectory() as folder:
        write_registration(folder, registration, capture.vertices, capture.faces, model)
        (OUT / "registration.png").write_bytes((Path(folder) / "registration.png").read_bytes())


def real_scans_figure(seed: int = 0) -> None:
    """Two captures as real scans come, registered and drawn by `sizer
    register`'s writer: one depth camera's cloud of a person bending
    forward (occlusion, ray noise, millimetres, Y up), and a scanner mesh of
    a heavy bare body (+4 σ of girth), both registered with `bare=True`."""
    import tempfile

    from sizer.apps.register import write_registration
    from sizer.body.poses import posed_subject
    from sizer.data.synth.capture import camera_cloud, scanner_mesh
    from sizer.data.synth.scan import scan_like
    from sizer.registration import register

    model = body.load("default")
    faces = model.faces.numpy().astype(np.int64)
    for name, pose, shape in (
        ("registration_bent_cloud.png", "bend-forward", "mean"),
        ("registration_heavy.png", "a-pose", "heavier"),
    ):
        subject = posed_subject(model, pose, shape)
        vertices = subject.vertices
        if pose == "bend-forward":
            capture = camera_cloud(vertices, faces, seed=seed)
        else:
            capture = scanner_mesh(
                *scan_like(vertices, faces, seed=seed), subject.joints, seed=seed
            )
        registration = register(capture.vertices, capture.faces, model, bare=True)
        with tempfile.TemporaryDirectory() as folder:
            write_registration(folder, registration, capture.vertices, capture.faces, model)
            (OUT / name).write_bytes((Path(folder) / "registration.png").read_bytes())


def size_advice_figure(seed: int = 1) -> str:
    """Size advice from a bare scan, as `sizer recommend --mesh SCAN --bare`
    gives it: a scanner mesh of a heavy bare body (+3 σ of girth), every
    class sized on its own surface; the t-shirt's fit maps in every size,
    two by two. Returns the table the command prints."""
    import tempfile

    from PIL import Image

    from sizer.apps import Session, advice_table, recommend_all, save_advice
    from sizer.body.poses import posed_subject
    from sizer.data.synth.capture import scanner_mesh
    from sizer.data.synth.scan import scan_like
    from sizer.registration import register
    from sizer.sizes import SIZES

    model = body.load("default")
    faces = model.faces.numpy().astype(np.int64)
    subject = posed_subject(model, "a-pose", "heavy")
    capture = scanner_mesh(
        *scan_like(subject.vertices, faces, seed=seed), subject.joints, seed=seed
    )
    registration = register(capture.vertices, capture.faces, model, bare=True)
    session = Session(model)
    advice = recommend_all(registration, session=session)
    with tempfile.TemporaryDirectory() as folder:
        save_advice(folder, advice, session)
        tiles = [Image.open(Path(folder) / f"fit-t-shirt-{size}.png") for size in SIZES]
        width, height = tiles[0].size
        sheet = Image.new("RGB", (2 * width, 2 * height), "white")
        for index, tile in enumerate(tiles):
            sheet.paste(tile, ((index % 2) * width, (index // 2) * height))
        sheet.save(OUT / "size_advice.png")
    return advice_table(advice)


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    garment_grid()
    sewn_grid()
    registration_figure()
    real_scans_figure()
    # The table beside the picture in the README.
    sys.stdout.write(size_advice_figure() + "\n")


if __name__ == "__main__":
    main()
