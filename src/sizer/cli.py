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
