"""From a training run to shipped weights: the parameters a run learned,
packed as `sizer.models.pretrained` reads them, and the training data's
statistics a SizerNet file carries for `recommend`."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import torch

from sizer import metrics
from sizer.body import BodyModel, default_body, measure
from sizer.data import SizerDataset
from sizer.garments import garment_frame, template
from sizer.models.pretrained import FORMAT, STORED
from sizer.models.registry import build_network, learned_names
from sizer.patterns.sizes import SIZE_TABLES, chart_size
from sizer.sizes import CHART_STEPS, SIZES
from sizer.training.checkpoint import load_checkpoint

__all__ = ["export_weights", "paired_size_means", "size_means", "typical_fits"]


def export_weights(
    checkpoint: str | os.PathLike[str],
    out: str | os.PathLike[str],
    extras: dict[str, torch.Tensor] | None = None,
) -> Path:
    """Write the shipped form of a training run's checkpoint to `out`:
    the learned parameters only (float16), no optimiser or random state,
    and the data and output paths of the machine it was trained on blanked."""
    content = load_checkpoint(checkpoint)
    network_state: dict[str, torch.Tensor] = content["model"]
    config = dict(content["config"], data="", out="")
    # Which names are learned depends on the network's structure only, not
    # on the body it is built on.
    fresh = build_network(
        config["task"], config.get("garment_class", ""), config.get("model", {}), default_body()
    )
    names = learned_names(fresh)
    parameters = {
        name: value.detach().to(STORED).clone()
        for name, value in network_state.items()
        if name in names
    }
    history = content.get("metrics", [])
    last_epoch = max((row["epoch"] for row in history), default=-1)
    shipped = {
        "format": FORMAT,
        "identity": content["identity"],
        "config": config,
        "parameters": parameters,
        "metrics": [row for row in history if row["epoch"] == last_epoch],
        "seconds": float(content.get("seconds", 0.0)),
        "extras": {name: value.to(STORED) for name, value in (extras or {}).items()},
    }
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    torch.save(shipped, target)
    return target


def _training_offsets(
    data: str | os.PathLike[str], garment_class: str, body: BodyModel
) -> Iterator[tuple[dict[str, Any], torch.Tensor]]:
    """Each training sample of `garment_class` in `data` with its garment's
    offsets `D` (m, 3) in the template's rest frame."""
    tpl = template(garment_class, body)
    samples = SizerDataset(data, split="train", garment_class=garment_class)
    if not len(samples):
        raise ValueError(f"{data}: no training samples of {garment_class!r}")
    for index in range(len(samples)):
        item = samples[index]
        garment = item["garments"][garment_class][None]
        with torch.no_grad():
            frame = garment_frame(
                body, tpl, item["betas"][None], item["pose"][None], item["trans"][None], garment
            )
            yield item, frame.unpose(garment)[0]


def typical_fits(
    data: str | os.PathLike[str], garment_class: str, body: BodyModel
) -> dict[str, torch.Tensor]:
    """What `recommend` needs from the training split of `data` for one
    class: "mean_offsets" (4, m, 3), the mean offsets `D` of each size in
    the template's rest frame (zero for a size with no samples), and
    "mean_gap_mm" (4,), each size's mean garment-to-body gap (NaN where
    none). For a class with a size table, also the same by the size
    relative to the wearer's chart size (`sizer.patterns.sizes.chart_size`
    of the body's measurements): "chart_offsets" (3, m, 3) and
    "chart_gap_mm" (3,) of the garments one size below the chart's, the
    chart's and one above (`CHART_STEPS`)."""

    tpl = template(garment_class, body)
    charted = garment_class in SIZE_TABLES
    offsets = torch.zeros(len(SIZES), tpl.num_vertices, 3, dtype=torch.float64)
    gaps: list[list[float]] = [[] for _ in SIZES]
    chart_offsets = torch.zeros(len(CHART_STEPS), tpl.num_vertices, 3, dtype=torch.float64)
    chart_gaps: list[list[float]] = [[] for _ in CHART_STEPS]
    faces = body.faces.numpy()
    for item, rest_offsets in _training_offsets(data, garment_class, body):
        size = SIZES.index(item["sizes"][garment_class])
        with torch.no_grad():
            smooth = body(item["betas"][None], item["pose"][None], trans=item["trans"][None])
        vertices = smooth.vertices[0].numpy()
        gap = float(metrics.mean_gap(item["garments"][garment_class].numpy(), vertices, faces))
        offsets[size] += rest_offsets.double()
        gaps[size].append(gap)
        if charted:
            measured = measure(
                vertices,
                faces,
                smooth.joints[0].numpy(),
                body.joint_names,
                body.region_labels.cpu().numpy(),
            )
            step = size - SIZES.index(chart_size(garment_class, measured))
            if step in CHART_STEPS:
                chart_offsets[CHART_STEPS.index(step)] += rest_offsets
                chart_gaps[CHART_STEPS.index(step)].append(gap)
    typical = {"mean_offsets": _means(offsets, gaps), "mean_gap_mm": _mean_gaps(gaps)}
    if charted:
        typical["chart_offsets"] = _means(chart_offsets, chart_gaps)
        typical["chart_gap_mm"] = _mean_gaps(chart_gaps)
    return typical


def _means(sums: torch.Tensor, gaps: list[list[float]]) -> torch.Tensor:
    counts = torch.tensor([max(len(g), 1) for g in gaps], dtype=torch.float64)
    return (sums / counts[:, None, None]).float()


def _mean_gaps(gaps: list[list[float]]) -> torch.Tensor:
    return torch.tensor([sum(g) / len(g) if g else float("nan") for g in gaps], dtype=torch.float32)


def paired_size_means(wearers: list[dict[int, torch.Tensor]]) -> torch.Tensor:
    """(4, m, 3) size means whose differences are the same wearer's mean
    change between sizes: `A_s = C + P_s`, with `P_s` the running sum of
    the mean change from each size to the next over the wearers who have
    both (the difference of the two sizes' means where none has), and `C`
    the count-weighted mean of `mean_s - P_s`. `wearers`: per garment
    (wearer and outfit), size index -> rest offsets (m, 3).

    Where sizes round each wearer's chart size (generator v2), the plain
    mean of a large size is a garment on large bodies, no looser than the
    mean of a small one; the same wearer's next size is. Where every
    wearer has every size, the two agree. A size nobody has gets its
    place in the running sum."""
    worn = [sizes for sizes in wearers if sizes]
    if not worn:
        raise ValueError("paired_size_means: no garments")
    shape = next(iter(worn[0].values())).shape
    sums = torch.zeros(len(SIZES), *shape, dtype=torch.float64)
    counts = torch.zeros(len(SIZES), dtype=torch.float64)
    for sizes in worn:
        for index, offsets in sizes.items():
            sums[index] += offsets.double()
            counts[index] += 1
    means = sums / counts.clamp(min=1)[:, None, None]
    running = torch.zeros_like(sums)
    for index in range(len(SIZES) - 1):
        changes = [
            sizes[index + 1].double() - sizes[index].double()
            for sizes in worn
            if index in sizes and index + 1 in sizes
        ]
        if changes:
            step = torch.stack(changes).mean(0)
        elif counts[index] and counts[index + 1]:
            step = means[index + 1] - means[index]
        else:
            step = torch.zeros(shape, dtype=torch.float64)
        running[index + 1] = running[index] + step
    anchor = (counts[:, None, None] * (means - running)).sum(0) / counts.sum()
    return (anchor + running).float()


def size_means(data: str | os.PathLike[str], garment_class: str, body: BodyModel) -> torch.Tensor:
    """(4, m, 3) SizerNet's `size_means` from the training split of `data`:
    `paired_size_means` of its garments' rest offsets, one wearer being a
    subject in one outfit."""
    wearers: dict[tuple[str, tuple[str, ...]], dict[int, torch.Tensor]] = {}
    for item, rest_offsets in _training_offsets(data, garment_class, body):
        key = (item["subject"], tuple(sorted(item["sizes"])))
        wearers.setdefault(key, {})[SIZES.index(item["sizes"][garment_class])] = rest_offsets
    return paired_size_means(list(wearers.values()))
