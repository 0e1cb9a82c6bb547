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


# Options whose values start with a sign ("--up -z"): argparse would take
# the value for an option of its own.
SIGNED_OPTIONS = ("--up",)


def _signed_values(argv: Sequence[str]) -> list[str]:
    """`argv` with each signed option joined to its value (`--up=-z`)."""
    joined: list[str] = []
    words = iter(argv)
    for word in words:
        if word in SIGNED_OPTIONS:
            value = next(words, None)
            joined.append(word if value is None else f"{word}={value}")
        else:
            joined.append(word)
    return joined


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status. Errors a user can fix print one
    line on stderr and exit 2, without a traceback."""
    args = build_parser().parse_args(_signed_values(sys.argv[1:] if argv is None else argv))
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
    except MemoryError:
        print(
            f"sizer {args.command}: error: out of memory; give a smaller input "
            "(fewer points or vertices) or run it on a machine with more memory",
            file=sys.stderr,
        )
        return 2
    return status


if __name__ == "__main__":
    sys.exit(main())
