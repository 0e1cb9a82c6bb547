"""The `sizer` command line."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from sizer import __version__

__all__ = ["main"]


def _showcase(args: argparse.Namespace) -> int:
    from sizer.showcase import run_showcase

    steps = run_showcase(args.out, args.mesh, queries=args.queries, repeats=args.repeats)
    width = max(len(step.name) for step in steps)
    for step in steps:
        print(f"{step.name:<{width}}  {step.milliseconds:9.2f} ms  {step.result}")
    print(f"\nwrote {args.out / 'summary.md'}")
    return 0


def _shard(text: str) -> tuple[int, int]:
    try:
        index, count = (int(part) for part in text.split("/"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected i/n, got {text!r}") from None
    if not 0 <= index < count:
        raise argparse.ArgumentTypeError(f"expected 0 <= i < n, got {text!r}")
    return index, count


def _synth(args: argparse.Namespace) -> int:
    from sizer.data import synthesize

    manifest = synthesize(args.out, args.preset, args.seed, args.workers, args.shard)
    print(f"{len(manifest.samples)} samples in {args.out / 'manifest.json'}")
    return 0


def _card(args: argparse.Namespace) -> int:
    from sizer.data import data_card

    text = data_card(args.dir).to_markdown()
    if args.out is not None:
        args.out.write_text(text)
    print(text, end="")
    return 0


def _eval(args: argparse.Namespace) -> int:
    import csv

    from sizer import body
    from sizer.evaluation import resizing_markdown, resizing_table
    from sizer.training import load_model

    model = body.load("default")
    from sizer.models import SizerNet

    nets: dict[str, SizerNet] = {}
    if args.models is not None:
        for checkpoint in sorted(args.models.glob("sizer-*/checkpoint.pt")):
            net = load_model(checkpoint, model)
            if not isinstance(net, SizerNet):
                raise ValueError(f"{checkpoint}: not a SizerNet checkpoint")
            nets[net.garment_class] = net
    rows = resizing_table(args.data, model, args.classes, nets)
    args.out.mkdir(parents=True, exist_ok=True)
    table = resizing_markdown(rows)
    (args.out / "table2.md").write_text(table)
    with open(args.out / "table2.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["garment", "pairs", "method", "v_err_mm", "a_err_percent"])
        for row in rows:
            for method, (v_err, a_err) in row.scores.items():
                writer.writerow(
                    [row.garment_class, row.pairs, method, f"{v_err:.4f}", f"{a_err:.4f}"]
                )
    print(table, end="")
    print(f"\nwrote {args.out / 'table2.md'} and {args.out / 'table2.csv'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sizer",
        description="Size-sensitive 3D clothing: garment parsing and resizing (SIZER).",
    )
    parser.add_argument("--version", action="version", version=f"sizer {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    showcase = commands.add_parser(
        "showcase",
        help="run every mesh kernel on a body-sized mesh and print timings",
        description="Load a mesh (or generate a body-sized surrogate), build the BVH, "
        "query closest points and signed distances, measure area and normals, find "
        "geodesic neighbourhoods and gather-sum over them; print timings and write "
        "OUT/summary.md.",
    )
    showcase.add_argument("--mesh", type=Path, help="an .obj or .ply to use instead")
    showcase.add_argument("--out", type=Path, default=Path("demo_output"), help="output directory")
    showcase.add_argument("--queries", type=int, default=7000, help="query points (default 7000)")
    showcase.add_argument("--repeats", type=int, default=5, help="timing repeats (default 5)")
    showcase.set_defaults(run=_showcase)

    data = commands.add_parser("data", help="datasets", description="Make and inspect datasets.")
    data_commands = data.add_subparsers(dest="data_command", required=True, metavar="COMMAND")
    synth = data_commands.add_parser(
        "synth",
        help="drape a synthetic SIZER-style dataset (needs the sim extra)",
        description="Drape graded garments on sampled subjects with newton's cloth solver and "
        "write samples and a manifest to OUT. Deterministic from --seed; reruns resume; "
        "--shard i/n splits the work between runs.",
    )
    synth.add_argument("--preset", default="tiny", help="tiny (minutes) or full (hours)")
    synth.add_argument("--out", type=Path, required=True, help="dataset directory")
    synth.add_argument("--seed", type=int, default=0)
    synth.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    synth.add_argument(
        "--shard", type=_shard, default=(0, 1), help="make shard i of n (default 0/1)"
    )
    synth.set_defaults(run=_synth)
    card = data_commands.add_parser(
        "card",
        help="summarise a dataset as a Markdown data card",
        description="Read every sample of the dataset in DIR (checking checksums) and print "
        "counts per class and size, area change per size step, mean gap per size, "
        "penetration, stretch and generation time.",
    )
    card.add_argument("dir", type=Path, help="dataset directory")
    card.add_argument("--out", type=Path, help="also write the card to this file")
    card.set_defaults(run=_card)

    evaluate = commands.add_parser(
        "eval",
        help="the paper's resizing table on a dataset's held-out split",
        description="Score the resizing baselines (error margin, average, linear scaling) and "
        "any trained SizerNets (MODELS/sizer-<class>/checkpoint.pt, as the training scripts "
        "write them) on the held-out split of DATA by V_err (mm) and A_err (%); write "
        "OUT/table2.md and OUT/table2.csv.",
    )
    evaluate.add_argument("--data", type=Path, required=True, help="dataset directory")
    evaluate.add_argument("--out", type=Path, required=True, help="where the tables go")
    evaluate.add_argument("--models", type=Path, help="directory of training runs")
    evaluate.add_argument("--classes", nargs="+", help="garment classes (default: all)")
    evaluate.set_defaults(run=_eval)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status. Errors a user can fix print one
    line on stderr and exit 2, without a traceback."""
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        status: int = args.run(args)
    except (ValueError, OSError) as error:
        print(f"sizer {args.command}: error: {error}", file=sys.stderr)
        return 2
    return status


if __name__ == "__main__":
    sys.exit(main())
