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
