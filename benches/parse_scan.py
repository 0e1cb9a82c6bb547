"""How far `sizer parse` on a raw scan is from `sizer parse` on the scan's
true registration, and where the difference comes from.

For samples of a synthetic dataset (e.g. the tiny preset), each sample's
scan-like mesh is made into a scanner capture (millimetres, Y up, random
heading, floor, holes), registered and parsed with the shipped networks.
Garments are compared in the sample's own frame with those parsed from
the sample's true registration, vertex by vertex (V_err) and as surfaces
(mean distance of one's vertices to the other's surface), and both against
the true garments. Two references split the difference:

- "true frame": our registration moved into the true frame with the known
  capture transform, so the body frame's choice plays no part;
- "projected": the true registration's vertices projected onto the scan,
  the best any registration of this scan can do (the floor set by the
  scanner's noise), which keeps the true correspondence.

    python benches/parse_scan.py DATASET [--samples 0 4 8]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray

from sizer import body
from sizer.apps.parse import parse_mesh
from sizer.data.store import read_manifest
from sizer.data.synth.capture import Capture, scanner_mesh
from sizer.garments import template
from sizer.geometry import MeshBVH
from sizer.registration import register


def _vertex_error(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return 1000 * float(np.linalg.norm(a - b, axis=1).mean())


def _surface_error(
    a: NDArray[np.float64], b: NDArray[np.float64], faces: NDArray[np.int32]
) -> float:
    hits = MeshBVH(b.astype(np.float32), faces).closest_points(a.astype(np.float32))
    return 1000 * float(hits.distances.mean())


def _to_true_frame(capture: Capture, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Capture-frame points back in the sample's frame (metres)."""
    inverse = np.linalg.inv(capture.to_capture)
    moved: NDArray[np.float64] = points @ inverse[:3, :3].T + inverse[:3, 3]
    return moved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dataset", type=Path, help="a synthetic dataset with scans")
    parser.add_argument("--samples", nargs="+", type=int, default=[0, 4, 8])
    args = parser.parse_args()
    model = body.load()
    entries = read_manifest(args.dataset).samples
    print(
        "| sample | garment | registration error (mm) | V_err to parse of truth (mm) "
        "| in true frame | projected | surface distance (mm) | V_err to true garment: "
        "raw scan / true registration (mm) |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for index in args.samples:
        entry = entries[index]
        sample = np.load(args.dataset / entry.file)
        classes = list(entry.garments)
        with torch.no_grad():
            out = model(
                betas=torch.as_tensor(sample["betas"], dtype=torch.float32)[None],
                pose=torch.as_tensor(sample["pose"], dtype=torch.float32)[None],
            )
        joints = {n: out.joints[0, i].double().numpy() for i, n in enumerate(model.joint_names)}
        capture = scanner_mesh(
            sample["scan/vertices"], sample["scan/faces"], joints, seed=31 + index
        )
        registration = register(capture.vertices, capture.faces, body=model)
        truth = sample["registration"].astype(np.float64)
        ours = _to_true_frame(capture, registration.to_scan(registration.vertices))
        scan = MeshBVH(
            sample["scan/vertices"].astype(np.float32), sample["scan/faces"].astype(np.int32)
        )
        projected = scan.closest_points(truth.astype(np.float32)).points.astype(np.float64)
        on_truth = parse_mesh(truth.astype(np.float32), classes, model).garments
        on_raw = parse_mesh(registration.vertices, classes, model).garments
        in_true_frame = parse_mesh(ours.astype(np.float32), classes, model).garments
        on_projected = parse_mesh(projected.astype(np.float32), classes, model).garments
        for name in classes:
            faces = template(name, model).faces.astype(np.int32)
            raw = _to_true_frame(capture, registration.to_scan(on_raw[name]))
            true_garment = sample[f"garment/{name}"].astype(np.float64)
            print(
                f"| {index} | {name} | {_vertex_error(ours, truth):.1f} "
                f"| {_vertex_error(raw, on_truth[name]):.1f} "
                f"| {_vertex_error(in_true_frame[name], on_truth[name]):.1f} "
                f"| {_vertex_error(on_projected[name], on_truth[name]):.1f} "
                f"| {_surface_error(raw, on_truth[name], faces):.1f} "
                f"| {_vertex_error(raw, true_garment):.1f} / "
                f"{_vertex_error(on_truth[name], true_garment):.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
