"""The command line the training scripts share:

    python training/train_parser.py --data DIR --out DIR --epochs N
        [--garment-class CLASS] [--preset NAME | --config FILE] [--resume]
        [--batch-size B] [--lr LR] [--lr-schedule constant|cosine] [--seed S]
        [--device auto|cpu|cuda] [--max-samples N]

Presets are TOML files shipped in `sizer/training/presets/`: NAME is
`<task>` (the default), `<task>-smoke` or, for ParserNet, `parser-dense`
and `parser-fc` (the FC baseline).
Run under `torchrun --nproc_per_node N` for data-parallel training.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from sizer._argtypes import finite_float, integer

__all__ = ["main"]


def _parser(task: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=f"Train the {task} task on a sizer dataset.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("--data", type=Path, required=True, help="dataset directory")
    parser.add_argument("--out", type=Path, required=True, help="run directory")
    parser.add_argument("--epochs", type=integer(1), help="epochs (default: the preset's)")
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--preset", default=task, help="a shipped preset")
    source.add_argument("--config", type=Path, help="a TOML config file instead")
    if task != "poseshape":
        parser.add_argument(
            "--garment-class", required=True, help="garment class (ParserNet: or 'body')"
        )
    parser.add_argument("--resume", action="store_true", help="continue OUT/checkpoint.pt")
    parser.add_argument("--batch-size", type=integer(1))
    parser.add_argument("--lr", type=finite_float)
    parser.add_argument("--lr-schedule", choices=("constant", "cosine"))
    parser.add_argument("--seed", type=integer(0))
    parser.add_argument("--device", choices=("auto", "cpu", "cuda"))
    parser.add_argument("--max-samples", type=integer(1), help="use the first N training samples")
    if task == "parser":
        parser.add_argument(
            "--regressors",
            help="body network: a poseshape checkpoint (or 'pretrained') for the smooth body",
        )
    return parser


def main(task: str, argv: Sequence[str] | None = None) -> int:
    """Parse `argv`, train, print the last epoch's metrics; 2 on bad input."""
    args = _parser(task).parse_args(argv)
    from sizer.training.config import load_config, preset_path
    from sizer.training.loop import train

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        path = args.config if args.config is not None else preset_path(args.preset)
        config = load_config(
            path,
            task=task,
            data=str(args.data),
            out=str(args.out),
            garment_class=getattr(args, "garment_class", None),
            epochs=args.epochs,
            batch_size=args.batch_size,
            lr=args.lr,
            seed=args.seed,
            device=args.device,
            max_samples=args.max_samples,
            lr_schedule=args.lr_schedule,
            regressors=getattr(args, "regressors", None),
        )
        result = train(config, resume=args.resume)
    except ValueError as error:
        print(f"train {task}: error: {error}", file=sys.stderr)
        return 2
    for row in result.metrics[-2:]:
        print(f"epoch {row.epoch} {row.split}: loss {row.loss:.5g}, v_err {row.v_err_mm:.2f} mm")
    return 0
