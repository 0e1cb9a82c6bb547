"""Drape time of generator v2 per outfit and worker process, split by
phase (pattern and sewn mesh, building the cloth scene, seam closing,
settling, registration into the template), on the default body and
sampled adults, in sizes S to XL.
One thread, as each worker of `sizer data synth` runs.

    python benches/sewing.py [--subjects 2] [--sizes S XL] [--device cpu]

The goal is at most 20 s per outfit (t-shirt over trousers) per process,
with two such processes at once as `--workers 2` runs.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("RAYON_NUM_THREADS", "1")

import numpy as np
import torch

from sizer import body
from sizer.data.synth import Outfit
from sizer.data.synth.sewn import dress_sewn

PHASES = ("sewing", "scene", "closing", "settling", "registration")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--subjects", type=int, default=2, help="sampled adults besides β = 0")
    parser.add_argument("--sizes", nargs="+", default=["S", "M", "L", "XL"])
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    torch.set_num_threads(1)
    model = body.load()
    shapes = [np.zeros(model.num_betas)]
    shapes += list(model.sample_betas(args.subjects, seed=5).double().numpy())
    # Warm-up: warp compiles its kernels once per process (cached on disk).
    warm = Outfit("warm", shapes[0], np.zeros((model.num_joints, 3)), {"t-shirt": "M"}, 0)
    dress_sewn(model, warm, device=args.device)
    print(
        "| subject | size | garment | sewing | scene | closing | settling | registration | total |"
    )
    print("|---|---|---|---:|---:|---:|---:|---:|---:|")
    outfits = []
    for index, betas in enumerate(shapes):
        for size in args.sizes:
            garments = {"t-shirt": size, "pants": size}
            outfit = Outfit(f"s{index}", betas, np.zeros((model.num_joints, 3)), garments, index)
            started = time.perf_counter()
            _, stats = dress_sewn(model, outfit, device=args.device)
            outfits.append(time.perf_counter() - started)
            for garment in stats:
                phases = [garment.seconds[phase] for phase in PHASES]
                cells = " | ".join(f"{value:.1f}" for value in phases)
                print(
                    f"| s{index} | {size} | {garment.garment_class} | {cells} | {sum(phases):.1f} |"
                )
    print(
        f"\nPer outfit (t-shirt over trousers, with building the sample): median "
        f"{statistics.median(outfits):.1f} s, max {max(outfits):.1f} s over {len(outfits)} "
        f"outfits on {args.device}."
    )


if __name__ == "__main__":
    main()
