"""Registration time of a raw scan, split by phase (preparation, facing
search, coarse and fine pose/shape fit, offsets), on scanner-like meshes of
sampled adults at several resolutions, with the error against the known
answer. Both cores, as `sizer register` runs.

    python benches/registration.py [--subjects 2] [--cells 0.008 0.0025]

The goal is at most 30 s for a 300 k-vertex scan on a 2-core machine.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from sizer import body
from sizer.data.synth.capture import scanner_mesh
from sizer.data.synth.scan import _subdivide, scan_like
from sizer.registration import register

PHASES = ("prepare", "facing", "coarse", "fine", "offsets")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--subjects", type=int, default=2, help="sampled adults")
    parser.add_argument(
        "--cells",
        nargs="+",
        type=float,
        default=[0.008, 0.0022],
        help="scan resolutions (m): 0.008 gives about 40 k vertices, 0.0022 about 265 k",
    )
    args = parser.parse_args()
    model = body.load()
    faces = model.faces.numpy()
    shapes = model.sample_betas(args.subjects, seed=11)
    print(
        "| subject | scan vertices | "
        + " | ".join(PHASES)
        + " | total (s) | mean error (mm) | scan to registration (mm) |"
    )
    print("|---|---:|" + "---:|" * (len(PHASES) + 3))
    for index, betas in enumerate(shapes):
        with torch.no_grad():
            out = model(betas=betas[None])
        vertices = out.vertices[0].double().numpy()
        joints = {n: out.joints[0, i].double().numpy() for i, n in enumerate(model.joint_names)}
        # Two subdivisions first, so fine cells still find vertices to merge.
        dense, dense_faces = _subdivide(*_subdivide(vertices, faces.astype(np.int64)))
        for cell in args.cells:
            scan_vertices, scan_faces = scan_like(dense, dense_faces, seed=index, cell=cell)
            capture = scanner_mesh(scan_vertices, scan_faces, joints, seed=index)
            started = time.perf_counter()
            registration = register(capture.vertices, capture.faces, body=model)
            total = time.perf_counter() - started
            mapped = registration.to_scan(registration.vertices)
            error = np.linalg.norm(mapped - capture.from_body(vertices), axis=1).mean()
            phases = " | ".join(f"{registration.seconds.get(p, 0.0):.1f}" for p in PHASES)
            print(
                f"| {index} | {len(capture.vertices)} | {phases} | {total:.1f} | {error:.1f} | "
                f"{1000 * registration.residuals.mean():.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
