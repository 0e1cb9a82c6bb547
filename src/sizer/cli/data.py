"""The dataset and benchmark commands of `sizer`: showcase, data synth,
data card and eval (registered on the main parser by `add_commands`).
Each handler imports what it needs when it runs, so building the parser
stays free of torch."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from sizer._argtypes import integer, positive_float

__all__ = ["add_commands"]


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

    manifest = synthesize(
        args.out,
        args.preset,
        args.seed,
        args.workers,
        args.shard,
        device=args.device,
        packs=args.packs,
        stop_after=args.stop_after,
        ray=args.ray,
    )
    print(f"{len(manifest.samples)} samples in {args.out / 'manifest.json'}")
    return 0


def _pack(args: argparse.Namespace) -> int:
    from sizer.data import pack, packed_ids

    skip = packed_ids(args.skip_packed) if args.skip_packed is not None else set()
    summary = pack(args.dir, args.output, skip=skip, commit=args.commit, workers=args.workers)
    header = summary.header
    print(
        f"{len(header.samples)} samples ({len(header.failed)} failed) in {summary.path}: "
        f"{summary.bytes / 1e6:.2f} MB, {summary.bytes_per_sample / 1e3:.1f} KB per sample"
    )
    return 0


def _unpack(args: argparse.Namespace) -> int:
    from sizer.data import unpack

    manifest = unpack(args.packs, args.out, workers=args.workers)
    print(f"{len(manifest.samples)} samples in {args.out / 'manifest.json'}")
    return 0


def _register(args: argparse.Namespace) -> int:
    from sizer.data import register_dataset

    manifest, redone = register_dataset(args.dir, args.workers)
    print(f"{redone} garments registered again; {len(manifest.samples)} samples in {args.dir}")
    return 0


def _card(args: argparse.Namespace) -> int:
    from sizer.data import data_card

    text = data_card(args.dir).to_markdown()
    if args.out is not None:
        args.out.write_text(text)
    print(text, end="")
    return 0


def _eval_networks(args: argparse.Namespace, body: Any) -> dict[str, dict[str, Any]]:
    """Trained networks by Table 1/2 method and class: training runs under
    --models (any directory names; the checkpoints say what they are),
    then, with --pretrained, the shipped weights for classes not yet had."""
    from sizer.evaluation import table_method
    from sizer.models import load_network
    from sizer.models.body_parser import BODY
    from sizer.models.pretrained import load_pretrained, pretrained_classes
    from sizer.training import load_checkpoint

    nets: dict[str, dict[str, Any]] = {
        "SizerNet": {},
        "FC": {},
        "ParserNet dense": {},
        "ParserNet local": {},
    }
    if args.models is not None:
        if not args.models.is_dir():
            raise ValueError(f"{args.models}: not a directory of training runs")
        for checkpoint in sorted(args.models.glob("*/checkpoint.pt")):
            content = load_checkpoint(checkpoint)
            config = content["config"]
            method = table_method(config)
            if method is None:  # the regressors and the body network fill no column
                continue
            nets[method][config["garment_class"]] = load_network(
                config, content.get("identity", {}), content["model"], body, str(checkpoint)
            )
    if args.pretrained:
        for name in pretrained_classes("sizer"):
            if name not in nets["SizerNet"]:
                nets["SizerNet"][name] = load_pretrained("sizer", name, body)
        for name in pretrained_classes("parser"):
            if name != BODY and name not in nets["ParserNet local"]:
                nets["ParserNet local"][name] = load_pretrained("parser", name, body)
    return nets


def _write_csv(path: Path, header: list[str], rows: list[list[Any]]) -> None:
    import csv

    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)


def _eval(args: argparse.Namespace) -> int:
    from sizer import body
    from sizer.evaluation import (
        parsing_markdown,
        parsing_table,
        resizing_markdown,
        resizing_table,
    )

    model = body.default_body()
    nets = _eval_networks(args, model)
    args.out.mkdir(parents=True, exist_ok=True)
    written = []
    if "1" in args.tables:
        parsers = {method: found for method, found in nets.items() if method != "SizerNet"}
        parsing = parsing_table(args.data, model, args.classes, parsers)
        table = parsing_markdown(parsing)
        (args.out / "table1.md").write_text(table)
        _write_csv(
            args.out / "table1.csv",
            ["garment", "samples", "method", "v_err_mm"],
            [
                [row.garment_class, row.samples, method, f"{v_err:.4f}"]
                for row in parsing
                for method, v_err in row.scores.items()
            ],
        )
        print("Table 1: parsing, V_err (mm)\n\n" + table)
        written += ["table1.md", "table1.csv"]
    if "2" in args.tables:
        resizing = resizing_table(args.data, model, args.classes, nets["SizerNet"])
        table = resizing_markdown(resizing)
        (args.out / "table2.md").write_text(table)
        _write_csv(
            args.out / "table2.csv",
            ["garment", "pairs", "method", "v_err_mm", "a_err_percent"],
            [
                [row.garment_class, row.pairs, method, f"{v_err:.4f}", f"{a_err:.4f}"]
                for row in resizing
                for method, (v_err, a_err) in row.scores.items()
            ],
        )
        print("Table 2: resizing, V_err (mm) and A_err (%)\n\n" + table)
        written += ["table2.md", "table2.csv"]
    print(f"wrote {', '.join(written)} to {args.out}")
    return 0


def add_commands(commands: Any) -> None:
    """Register showcase, data and eval on the main parser's subcommands."""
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
    showcase.add_argument(
        "--queries", type=integer(1), default=7000, help="query points (default 7000)"
    )
    showcase.add_argument(
        "--repeats", type=integer(1), default=5, help="timing repeats (default 5)"
    )
    showcase.set_defaults(run=_showcase)

    data = commands.add_parser("data", help="datasets", description="Make and inspect datasets.")
    data_commands = data.add_subparsers(dest="data_command", required=True, metavar="COMMAND")
    synth = data_commands.add_parser(
        "synth",
        help="drape a synthetic SIZER-style dataset (needs the sim extra)",
        description="Sew garments from their size tables' patterns (generator v2), drape "
        "them on sampled subjects with newton's "
        "cloth solver and write samples and a manifest to OUT. Deterministic from --seed; "
        "reruns resume; --shard i/n splits the work between runs.",
    )
    synth.add_argument("--preset", default="tiny", help="tiny (minutes) or full (hours)")
    synth.add_argument("--out", type=Path, required=True, help="dataset directory")
    synth.add_argument("--seed", type=integer(0), default=0)
    synth.add_argument("--workers", type=integer(1), default=1, help="worker processes (default 1)")
    synth.add_argument(
        "--shard", type=_shard, default=(0, 1), help="make shard i of n (default 0/1)"
    )
    synth.add_argument(
        "--device",
        default="cpu",
        help="simulation device: cpu (default) or a CUDA device (cuda, cuda:0); generator v2",
    )
    synth.add_argument(
        "--packs",
        type=Path,
        help="a folder of packs (*.pack): samples held in them count as done",
    )
    synth.add_argument(
        "--stop-after",
        type=positive_float,
        metavar="MINUTES",
        help="start no new sample after this many minutes; finish those in flight and stop",
    )
    synth.add_argument(
        "--ray",
        nargs="?",
        const="",
        metavar="ADDRESS",
        help="run the samples as tasks on the Ray cluster at ADDRESS ('auto': the one this "
        "machine is in; none: a local instance of --workers CPUs); needs sizer[cluster]",
    )
    synth.set_defaults(run=_synth)
    packer = data_commands.add_parser(
        "pack",
        help="pack a dataset's finished samples into one compact, checksummed file",
        description="Write the finished samples of the dataset in DIR (and the failed ones "
        "its timings.jsonl lists) into one pack: positions to 0.05 mm as residuals of "
        "their predictions, lzma-compressed, every record checksummed; sewn faces and "
        "scan-like meshes rebuilt by recipe. `sizer data unpack` makes a dataset of it again.",
    )
    packer.add_argument("dir", type=Path, help="dataset directory")
    packer.add_argument("-o", "--output", type=Path, required=True, help="the pack to write")
    packer.add_argument(
        "--skip-packed",
        type=Path,
        metavar="FOLDER",
        help="leave out the samples held in the packs of FOLDER",
    )
    packer.add_argument(
        "--commit", help="the generator commit to record (default: this checkout's)"
    )
    packer.add_argument(
        "--workers", type=integer(1), default=1, help="worker processes (default 1)"
    )
    packer.set_defaults(run=_pack)
    unpacker = data_commands.add_parser(
        "unpack",
        help="rebuild a dataset directory from packs",
        description="Check every pack whole, then rebuild its samples into OUT (a dataset "
        "directory that data card, eval, training and the datasets read as a generated "
        "one); samples already in OUT are kept. A torn, altered or crafted pack is "
        "refused by name and leaves OUT as it was.",
    )
    unpacker.add_argument("packs", type=Path, nargs="+", help="pack files")
    unpacker.add_argument("--out", type=Path, required=True, help="dataset directory")
    unpacker.add_argument(
        "--workers", type=integer(1), default=1, help="worker processes (default 1)"
    )
    unpacker.set_defaults(run=_unpack)
    register = data_commands.add_parser(
        "register",
        help="register a v2 dataset's stored drapes into the class templates again",
        description="Register every garment drape stored in the generator-v2 dataset in DIR "
        "into its class template again, where the registration or the template changed "
        "since it was made (each garment's stats record how it was registered); rewrites "
        "those samples and the manifest. Reruns resume.",
    )
    register.add_argument("dir", type=Path, help="dataset directory")
    register.add_argument(
        "--workers", type=integer(1), default=1, help="worker processes (default 1)"
    )
    register.set_defaults(run=_register)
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
        help="the paper's Tables 1 (parsing) and 2 (resizing) on a held-out split",
        description="Score the parsing methods (cut-out, LASSO linear model, and trained FC, "
        "dense and local ParserNets) by V_err (mm), and the resizing baselines (error margin, "
        "average, linear scaling) and trained SizerNets by V_err (mm) and A_err (%), on the "
        "held-out split of DATA; write OUT/table1.md, table1.csv, table2.md, table2.csv. "
        "Trained networks: every MODELS/*/checkpoint.pt (as the training scripts write them) "
        "and, with --pretrained, the shipped weights.",
    )
    evaluate.add_argument("--data", type=Path, required=True, help="dataset directory")
    evaluate.add_argument("--out", type=Path, required=True, help="where the tables go")
    evaluate.add_argument("--models", type=Path, help="directory of training runs")
    evaluate.add_argument(
        "--pretrained", action="store_true", help="also score the shipped networks"
    )
    evaluate.add_argument("--classes", nargs="+", help="garment classes (default: all)")
    evaluate.add_argument(
        "--tables", nargs="+", choices=("1", "2"), default=["1", "2"], help="which tables"
    )
    evaluate.set_defaults(run=_eval)
