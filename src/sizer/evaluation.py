"""The paper's resizing evaluation (Table 2) on the held-out split of a
sizer dataset: every method resizes a subject's garment from each of its
other sizes to a held-out one, scored by `V_err` (mm) and `A_err` (%).

Held-out targets are the test-split samples; inputs are the same subject's
other sizes of the same class, whichever split they are in (for unseen
sizes of seen subjects the input is a training sample, as in the paper).
"""

from __future__ import annotations

import os
from collections import defaultdict
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from sizer import metrics
from sizer.baselines import LinearScaling, average_prediction, error_margin
from sizer.body import BodyModel
from sizer.data import SIZES, SampleEntry, SizePairs, read_manifest, read_sample
from sizer.garments import template
from sizer.models import SizerNet

__all__ = ["RESIZING_METHODS", "ResizingRow", "resizing_markdown", "resizing_table"]

RESIZING_METHODS = ("error margin", "average", "linear scaling", "SizerNet")


@dataclass(frozen=True)
class ResizingRow:
    """One garment class: `scores[method] = (V_err mm, A_err %)` averaged
    over `pairs` held-out (input size, target size) pairs."""

    garment_class: str
    pairs: int
    scores: dict[str, tuple[float, float]]


def resizing_table(
    root: str | os.PathLike[str],
    body: BodyModel,
    classes: list[str] | None = None,
    sizer_nets: Mapping[str, SizerNet] | None = None,
) -> list[ResizingRow]:
    """Table 2 rows for `classes` (default: every class with held-out
    samples). `sizer_nets` maps a class to its trained SizerNet; classes
    without one get no SizerNet score.

    "average" is the mean of the subject's sizes other than the target
    (the target itself would leak the answer); "linear scaling" is fitted
    on the class's training pairs."""
    root = Path(root)
    manifest = read_manifest(root)
    outfits: dict[tuple[str, str], list[SampleEntry]] = defaultdict(list)
    for entry in manifest.samples:
        for name in entry.garments:
            outfits[(entry.subject, name)].append(entry)
    wanted = classes or sorted({name for (_, name) in outfits})
    rows = []
    for name in wanted:
        tpl = template(name, body)
        faces = tpl.faces
        scores: dict[str, list[tuple[float, float]]] = defaultdict(list)
        scaling: LinearScaling | None = None
        training = SizePairs(root, name, split="train")
        if len(training):
            scaling = LinearScaling.fit(
                tpl,
                (
                    (item["garment_in"], item["garment_out"], item["size_in"], item["size_out"])
                    for item in (training[i] for i in range(len(training)))
                ),
            )
        net = (sizer_nets or {}).get(name)
        count = 0
        for (_, garment_class), entries in sorted(outfits.items()):
            if garment_class != name:
                continue
            by_size = {entry.garments[name]: entry for entry in entries}
            if len(by_size) < 2 or all(e.split != "test" for e in by_size.values()):
                continue
            # Each sample once (read and checksummed), whatever pairs it is in.
            loaded = {size: read_sample(root, entry) for size, entry in by_size.items()}
            garments_of = {
                size: np.asarray(arrays[f"garment/{name}"], dtype=np.float64)
                for size, arrays in loaded.items()
            }
            for size_out, target_entry in by_size.items():
                if target_entry.split != "test":
                    continue
                target = garments_of[size_out]
                others = {s: g for s, g in garments_of.items() if s != size_out}
                average = average_prediction(np.stack(list(others.values())))
                for size_in, source in others.items():
                    predictions = {
                        "error margin": error_margin(source),
                        "average": average,
                    }
                    if scaling is not None and (
                        (SIZES.index(size_in), SIZES.index(size_out)) in scaling.ratios
                    ):
                        predictions["linear scaling"] = scaling.predict(source, size_in, size_out)
                    if net is not None:
                        arrays = loaded[size_in]
                        with torch.no_grad():
                            resized = net(
                                torch.tensor(source, dtype=torch.float32)[None],
                                torch.tensor(arrays["betas"], dtype=torch.float32)[None],
                                torch.tensor([SIZES.index(size_in)]),
                                torch.tensor([SIZES.index(size_out)]),
                                torch.tensor(arrays["pose"], dtype=torch.float32)[None],
                                torch.tensor(arrays["trans"], dtype=torch.float32)[None],
                            )
                        predictions["SizerNet"] = resized[0].double().numpy()
                    for method, prediction in predictions.items():
                        scores[method].append(
                            (
                                float(metrics.v_err(prediction, target)),
                                float(metrics.a_err(prediction, target, faces)),
                            )
                        )
                    count += 1
        if count:
            rows.append(
                ResizingRow(
                    name,
                    count,
                    {
                        method: (
                            float(np.mean([v for v, _ in values])),
                            float(np.mean([a for _, a in values])),
                        )
                        for method, values in scores.items()
                    },
                )
            )
    return rows


def resizing_markdown(rows: list[ResizingRow]) -> str:
    """Table 2 in the paper's layout: a row per class, `V_err / A_err` per
    method ("–" where a method has no score)."""
    header = "| garment | pairs | " + " | ".join(
        f"{method} V_err (mm) | {method} A_err (%)" for method in RESIZING_METHODS
    )
    lines = [header + " |", "|---|---:|" + "---:|" * (2 * len(RESIZING_METHODS))]
    for row in rows:
        cells = []
        for method in RESIZING_METHODS:
            if method in row.scores:
                v, a = row.scores[method]
                cells += [f"{v:.2f}", f"{a:.2f}"]
            else:
                cells += ["–", "–"]
        lines.append(f"| {row.garment_class} | {row.pairs} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
