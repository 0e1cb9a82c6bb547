"""The body under the clothing as the pipeline makes it (paper Sec. 4.3):
the regressors' smooth body `M(β̂, θ̂)`, moved onto the visible skin, then
the body ParserNet `f^B` over it. Prints the mean per-vertex error (mm)
against the true body of each, over all vertices, the visible skin and the
covered vertices, and the clothed input's in the covered ones:

    python training/eval_body.py --data data/full [--split test] \
        [--body-parser runs/parser-body/checkpoint.pt] \
        [--regressors runs/poseshape/checkpoint.pt]

Without the checkpoint options it scores the shipped networks.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from sizer import body as body_models
from sizer.data import SizerDataset
from sizer.garments import visible_skin
from sizer.models import ParserNet, PoseRegressor, ShapeRegressor, regressed_smooth_body
from sizer.models.pretrained import load_pretrained
from sizer.training import load_model


def _networks(
    args: argparse.Namespace, body: body_models.BodyModel
) -> tuple[ParserNet, PoseRegressor, ShapeRegressor]:
    if args.body_parser:
        parser = load_model(args.body_parser, body)
    else:
        parser = load_pretrained("parser", "body", body)
    if args.regressors:
        both = load_model(args.regressors, body)
        pose, shape = both.pose, both.shape
    else:
        pose, shape = load_pretrained("pose", body=body), load_pretrained("shape", body=body)
    if not isinstance(parser, ParserNet) or parser.garment_class != "body":
        raise SystemExit(f"{args.body_parser}: not a body ParserNet")
    if not isinstance(pose, PoseRegressor) or not isinstance(shape, ShapeRegressor):
        raise SystemExit(f"{args.regressors}: not a poseshape run")
    return parser, pose, shape


def main() -> int:
    cli = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    cli.add_argument("--data", type=Path, required=True)
    cli.add_argument("--split", default="test")
    cli.add_argument("--body-parser", type=Path, help="a body ParserNet run's checkpoint")
    cli.add_argument("--regressors", type=Path, help="a poseshape run's checkpoint")
    args = cli.parse_args()
    body = body_models.load("default")
    parser, pose_net, shape_net = _networks(args, body)
    samples = SizerDataset(args.data, split=args.split)
    if not len(samples):
        raise SystemExit(f"{args.data}: no samples in split {args.split!r}")
    # Sums of per-vertex errors (mm) and vertex counts, per quantity.
    sums: dict[str, float] = {}
    counts: dict[str, int] = {}

    def add(name: str, error: torch.Tensor, mask: torch.Tensor) -> None:
        sums[name] = sums.get(name, 0.0) + float(error[mask].sum())
        counts[name] = counts.get(name, 0) + int(mask.sum())

    with torch.no_grad():
        for index in range(len(samples)):
            item = samples[index]
            registration = item["registration"].float()[None]  # (1, V, 3)
            truth = item["body"].float()
            skin = torch.from_numpy(visible_skin(item["garment_classes"], body))[None]  # (1, V)
            covered = ~skin[0]
            smooth = regressed_smooth_body(body, pose_net, shape_net, registration, skin).vertices
            under = parser(registration, smooth_body=smooth, skin=skin).vertices
            everywhere = torch.ones_like(covered)
            for name, vertices in (("smooth body", smooth[0]), ("body network", under[0])):
                error = 1000.0 * (vertices - truth).norm(dim=-1)  # (V,)
                add(f"{name}: all", error, everywhere)
                add(f"{name}: skin", error, ~covered)
                add(f"{name}: covered", error, covered)
            add("input: covered", 1000.0 * (registration[0] - truth).norm(dim=-1), covered)
    print(f"{len(samples)} samples of {args.data} ({args.split}); mean per-vertex error, mm")
    for name, total in sums.items():
        print(f"  {name:<22} {total / max(counts[name], 1):7.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
