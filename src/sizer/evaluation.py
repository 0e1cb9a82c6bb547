"""The paper's evaluation on the held-out split of a sizer dataset.

Parsing (Table 1): every method extracts a class's garment from the test
samples' registrations, scored by `V_err` (mm).

Resizing (Table 2): every method resizes a subject's garment from each of
its other sizes to a held-out one, scored by `V_err` (mm) and `A_err` (%).
Held-out targets are the test-split samples; inputs are the same subject's
other sizes of the same class, whichever split they are in (for unseen
sizes of seen subjects the input is a training sample, as in the paper).
"""

from __future__ import annotations

import os
from collections import defaultdict
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from sizer import metrics
from sizer.baselines import LinearScaling, average_prediction, error_margin
from sizer.body import BodyModel
from sizer.data import SampleEntry, SizePairs, load_sample, read_manifest
from sizer.data.quality import failed_drapes, spoiled
from sizer.garments import GarmentTemplate, template
from sizer.models import FCParser, ParserInput, ParserNet, SizerNet
from sizer.models.body_parser import BODY
from sizer.sizes import size_index

__all__ = [
    "PARSING_METHODS",
    "RESIZING_METHODS",
    "ParsingRow",
    "ResizingRow",
    "parsing_markdown",
    "parsing_table",
    "resizing_markdown",
    "resizing_table",
    "table_method",
]

RESIZING_METHODS = ("error margin", "average", "linear scaling", "SizerNet")
# "cut-out" (W = I^g, the template's body weights over the input, where
# ParserNet starts) is ours; the others are the paper's Table 1 columns.
PARSING_METHODS = ("cut-out", "linear", "FC", "ParserNet dense", "ParserNet local")


def table_method(config: Mapping[str, Any]) -> str | None:
    """The Table 1 or 2 column a network trained with `config` (a training
    run's resolved config) fills: "SizerNet", "FC", "ParserNet local" or
    "ParserNet dense"; None for the regressors and the body network."""
    if config["task"] == "sizer":
        return "SizerNet"
    if config["task"] != "parser" or config.get("garment_class") == BODY:
        return None
    arch = config.get("model", {}).get("arch", "local")
    return "FC" if arch == "fc" else f"ParserNet {arch}"


@dataclass(frozen=True)
class ParsingRow:
    """One garment class: `scores[method]` the mean `V_err` (mm) over
    `samples` held-out samples."""

    garment_class: str
    samples: int
    scores: dict[str, float]


def parsing_table(
    root: str | os.PathLike[str],
    body: BodyModel,
    classes: list[str] | None = None,
    networks: Mapping[str, Mapping[str, ParserNet | FCParser]] | None = None,
) -> list[ParsingRow]:
    """Table 1 rows for `classes` (default: every class with held-out
    samples). `networks[method][class]` holds trained parsers for the
    methods "FC", "ParserNet dense" and "ParserNet local"; "cut-out" and
    "linear" (LASSO, fitted here on the class's training split) need none.
    The FC baseline gets the samples' reference β, θ (its template
    `T^g(β, θ, 0)`), as in training."""
    from sizer.baselines import LassoParser
    from sizer.data import SizerDataset

    root = Path(root)
    manifest = read_manifest(root)
    wanted = classes or sorted(
        {name for entry in manifest.samples if entry.split == "test" for name in entry.garments}
    )
    rows = []
    for name in wanted:
        tpl = template(name, body)
        test = SizerDataset(root, split="test", garment_class=name)
        if not len(test):
            continue
        training = SizerDataset(root, split="train", garment_class=name)
        predictors: dict[str, Callable[[dict[str, Any]], np.ndarray]] = {}
        predictors["cut-out"] = _cut_out_predictor(tpl)
        if len(training):
            lasso = LassoParser.fit(
                tpl,
                (
                    (item["registration"], item["garments"][name])
                    for item in (training[i] for i in range(len(training)))
                ),
            )
            predictors["linear"] = _lasso_predictor(lasso)
        for method, nets in (networks or {}).items():
            if method not in PARSING_METHODS:
                raise ValueError(f"unknown parsing method {method!r}; expected {PARSING_METHODS}")
            if name in nets:
                predictors[method] = _network_predictor(nets[name])
        scores: dict[str, list[float]] = defaultdict(list)
        for index in range(len(test)):
            item = test[index]
            target = item["garments"][name].double().numpy()
            for method, predict in predictors.items():
                scores[method].append(float(metrics.v_err(predict(item), target)))
        rows.append(ParsingRow(name, len(test), {m: float(np.mean(v)) for m, v in scores.items()}))
    return rows


def _lasso_predictor(lasso: Any) -> Callable[[dict[str, Any]], np.ndarray]:
    def predict(item: dict[str, Any]) -> np.ndarray:
        result: np.ndarray = lasso.predict(item["registration"])
        return result

    return predict


def _cut_out_predictor(tpl: GarmentTemplate) -> Callable[[dict[str, Any]], np.ndarray]:
    """`I^g M`: each garment vertex at its cut-out point of the input."""
    weights = torch.as_tensor(tpl.body_barycentric, dtype=torch.float64)
    indices = torch.as_tensor(tpl.body_indices)

    def predict(item: dict[str, Any]) -> np.ndarray:
        mesh = item["registration"].double()
        result: np.ndarray = (weights[:, :, None] * mesh[indices]).sum(1).numpy()
        return result

    return predict


def _network_predictor(net: ParserNet | FCParser) -> Callable[[dict[str, Any]], np.ndarray]:
    def predict(item: dict[str, Any]) -> np.ndarray:
        inputs = ParserInput(
            item["registration"][None], item["betas"][None], item["pose"][None], item["trans"][None]
        )
        with torch.no_grad():
            out = net.parse(inputs)
        result: np.ndarray = out[0].double().numpy()
        return result

    return predict


def parsing_markdown(rows: list[ParsingRow]) -> str:
    """Table 1: a row per class, `V_err` (mm) per method ("–" where a
    method has no score)."""
    header = "| garment | samples | " + " | ".join(PARSING_METHODS) + " |"
    lines = [header, "|---|---:|" + "---:|" * len(PARSING_METHODS)]
    for row in rows:
        cells = [f"{row.scores[m]:.2f}" if m in row.scores else "–" for m in PARSING_METHODS]
        lines.append(f"| {row.garment_class} | {row.samples} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class ResizingRow:
    """One garment class: `scores[method] = (V_err mm, A_err %)` averaged
    over `pairs` held-out (input size, target size) pairs."""

    garment_class: str
    pairs: int
    scores: dict[str, tuple[float, float]]


@dataclass(frozen=True)
class ResizePair:
    """One held-out resizing question: a subject's garment of one class in
    `size_in` (`source`, (m, 3)) to be predicted in `size_out`; `others`
    every size of that garment but the target's (what "average" may
    see); `betas`, `pose`, `trans` the body of the input sample."""

    source: NDArray[np.float64]
    size_in: str
    size_out: str
    others: dict[str, NDArray[np.float64]]
    betas: NDArray[np.float64]
    pose: NDArray[np.float64]
    trans: NDArray[np.float64]


ResizePredictor = Callable[[ResizePair], "NDArray[np.float64] | None"]


def _held_out_pairs(
    root: Path, entries_by_outfit: Mapping[tuple[str, str], list[SampleEntry]], name: str
) -> Iterator[tuple[ResizePair, NDArray[np.float64]]]:
    """Every (pair, target garment) of class `name` whose target is a test
    sample; each sample read (and checksummed) once."""
    for (_, garment_class), entries in sorted(entries_by_outfit.items()):
        if garment_class != name:
            continue
        by_size = {entry.garments[name]: entry for entry in entries}
        if len(by_size) < 2 or all(e.split != "test" for e in by_size.values()):
            continue
        loaded = {size: load_sample(root, entry) for size, entry in by_size.items()}
        garments_of = {
            size: np.asarray(sample.garments[name], dtype=np.float64)
            for size, sample in loaded.items()
        }
        for size_out, target_entry in by_size.items():
            if target_entry.split != "test":
                continue
            others = {s: g for s, g in garments_of.items() if s != size_out}
            for size_in, source in others.items():
                body = loaded[size_in]
                pair = ResizePair(
                    source,
                    size_in,
                    size_out,
                    others,
                    np.asarray(body.betas, dtype=np.float64),
                    np.asarray(body.pose, dtype=np.float64),
                    np.asarray(body.trans, dtype=np.float64),
                )
                yield pair, garments_of[size_out]


def _resizing_predictors(
    scaling: LinearScaling | None, net: SizerNet | None
) -> dict[str, ResizePredictor]:
    """Table 2's methods, each a function of a pair (None: no answer for
    that pair, e.g. linear scaling for a size step it was not fitted on)."""

    def average(pair: ResizePair) -> NDArray[np.float64]:
        return average_prediction(np.stack(list(pair.others.values())))

    predictors: dict[str, ResizePredictor] = {
        "error margin": lambda pair: error_margin(pair.source),
        "average": average,
    }
    if scaling is not None:
        fitted = scaling

        def linear(pair: ResizePair) -> NDArray[np.float64] | None:
            step = (size_index(pair.size_in), size_index(pair.size_out))
            if step not in fitted.ratios:
                return None
            prediction: NDArray[np.float64] = fitted.predict(
                pair.source, pair.size_in, pair.size_out
            )
            return prediction

        predictors["linear scaling"] = linear
    if net is not None:
        network = net

        def sizer_net(pair: ResizePair) -> NDArray[np.float64]:
            with torch.no_grad():
                resized = network(
                    torch.tensor(pair.source, dtype=torch.float32)[None],
                    torch.tensor(pair.betas, dtype=torch.float32)[None],
                    torch.tensor([size_index(pair.size_in)]),
                    torch.tensor([size_index(pair.size_out)]),
                    torch.tensor(pair.pose, dtype=torch.float32)[None],
                    torch.tensor(pair.trans, dtype=torch.float32)[None],
                )
            result: NDArray[np.float64] = resized[0].double().numpy()
            return result

        predictors["SizerNet"] = sizer_net
    return predictors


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
    on the class's training pairs. Samples with a failed drape of the class
    (`sizer.data.quality.spoiled`) are no ground truth and are left out, as
    in training."""
    root = Path(root)
    manifest = read_manifest(root)
    failed = failed_drapes(root, manifest.samples)
    outfits: dict[tuple[str, str], list[SampleEntry]] = defaultdict(list)
    for entry in manifest.samples:
        for name in entry.garments:
            if not spoiled(name, failed.get(entry.id, ())):
                outfits[(entry.subject, name)].append(entry)
    wanted = classes or sorted({name for (_, name) in outfits})
    rows = []
    for name in wanted:
        tpl = template(name, body)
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
        predictors = _resizing_predictors(scaling, (sizer_nets or {}).get(name))
        scores: dict[str, list[tuple[float, float]]] = defaultdict(list)
        count = 0
        for pair, target in _held_out_pairs(root, outfits, name):
            for method, predict in predictors.items():
                prediction = predict(pair)
                if prediction is not None:
                    scores[method].append(
                        (
                            float(metrics.v_err(prediction, target)),
                            float(metrics.a_err(prediction, target, tpl.faces)),
                        )
                    )
            count += 1
        if count:
            means = {
                method: (
                    float(np.mean([v for v, _ in values])),
                    float(np.mean([a for _, a in values])),
                )
                for method, values in scores.items()
            }
            rows.append(ResizingRow(name, count, means))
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
