"""The `sizer` command line: one parser whose subcommands live in
`sizer.cli.data` (showcase, data, eval) and `sizer.cli.apps` (register,
measure, parse, resize, resize-mesh, recommend, demo); `sizer.cli.train`
is the command line of the training scripts. Nothing heavy is imported
until a command runs: `sizer --help` never loads torch."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from sizer import __version__
from sizer.cli import apps, data

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sizer",
        description="Size-sensitive 3D clothing: garment parsing and resizing (SIZER).",
    )
    parser.add_argument("--version", action="version", version=f"sizer {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    data.add_commands(commands)
    apps.add_commands(commands)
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
    except (ValueError, OSError, ImportError) as error:
        # An ImportError here is a missing extra; its message says which.
        print(f"sizer {args.command}: error: {error}", file=sys.stderr)
        return 2
    return status


if __name__ == "__main__":
    sys.exit(main())
