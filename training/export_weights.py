"""Pack training runs into the package's shipped weights and write the
model card:

    python training/export_weights.py --runs runs --data data/full \
        [--out src/sizer/models/weights] [--card docs/models.md]

Every RUNS/<name>/checkpoint.pt of the ParserNet (local architecture),
SizerNet and pose/shape tasks becomes OUT/<task>-<class>.pt (the
regressors: OUT/poseshape.pt); SizerNet files also get the training split's
typical fits per size (`sizer.training.export.typical_fits`). Runs of
other architectures (dense, FC: the Table 1 comparison) and runs named by
`--hold` are listed in the card but not shipped.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from sizer import body as body_models
from sizer.data import SizePairs, SizerDataset
from sizer.models.pretrained import read_pretrained
from sizer.training import load_checkpoint
from sizer.training.export import export_weights, typical_fits


def _parameters(path: Path) -> int:
    shipped = read_pretrained(path)
    return sum(value.numel() for value in shipped.parameters.values())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=Path, required=True, help="directory of training runs")
    parser.add_argument("--data", type=Path, required=True, help="the dataset they trained on")
    parser.add_argument("--out", type=Path, default=Path("src/sizer/models/weights"))
    parser.add_argument("--card", type=Path, default=Path("docs/models.md"))
    parser.add_argument(
        "--hold", nargs="*", default=[], metavar="RUN", help="runs to list but not ship"
    )
    args = parser.parse_args()
    body = body_models.load("default")
    rows = []
    for checkpoint in sorted(args.runs.glob("*/checkpoint.pt")):
        content = load_checkpoint(checkpoint)
        config, identity = content["config"], content["identity"]
        task, garment_class = config["task"], config["garment_class"]
        arch = config["model"].get("arch", "local") if task == "parser" else "-"
        shipped = (task != "parser" or arch == "local") and checkpoint.parent.name not in args.hold
        name = "poseshape.pt" if task == "poseshape" else f"{task}-{garment_class}.pt"
        target = args.out / name if shipped else args.runs / checkpoint.parent.name / name
        extras = typical_fits(args.data, garment_class, body) if task == "sizer" else None
        export_weights(checkpoint, target, extras)
        if identity["body_model"] != read_pretrained(target).identity["body_model"]:
            raise SystemExit(f"{target}: identity lost in export")
        last = content["metrics"][-1]
        if task == "sizer":
            train_items = len(SizePairs(args.data, garment_class, split="train"))
        else:
            name_filter = garment_class if garment_class not in ("", "body") else None
            train_items = len(SizerDataset(args.data, split="train", garment_class=name_filter))
        if config["max_samples"]:
            train_items = min(train_items, config["max_samples"])
        rows.append(
            "| "
            + " | ".join(
                [
                    f"`{name}`" if shipped else f"run {checkpoint.parent.name} (not shipped)",
                    task if task != "parser" else f"parser ({arch})",
                    garment_class or "-",
                    f"{_parameters(target):,}",
                    f"{target.stat().st_size / 1e6:.2f} MB",
                    str(train_items),
                    str(content["epoch"] + 1),
                    f"{config['lr']:g}"
                    + (" cosine" if config.get("lr_schedule") == "cosine" else ""),
                    str(config["batch_size"]),
                    f"{last['v_err_mm']:.2f}",
                    f"{content.get('seconds', 0.0) / 60:.1f}",
                ]
            )
            + " |"
        )
        print(f"exported {checkpoint} -> {target}")
    header = (
        "| file | model | class | parameters | size | training items | epochs | lr | batch "
        "| validation V_err (mm) | training time (min) |\n"
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    )
    card = args.card.read_text() if args.card.is_file() else ""
    marker = "<!-- table: training/export_weights.py -->"
    if marker not in card:
        raise SystemExit(f"{args.card}: put the line {marker!r} where the table goes")
    before, _, rest = card.partition(marker)
    _, _, after = rest.partition("<!-- end table -->")
    args.card.write_text(
        f"{before}{marker}\n{header}" + "\n".join(rows) + f"\n<!-- end table -->{after}"
    )
    print(f"wrote {args.card}; torch {torch.__version__}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
