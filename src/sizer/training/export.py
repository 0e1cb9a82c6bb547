"""From a training run to shipped weights: the parameters a run learned,
packed as `sizer.models.pretrained` reads them, and the training data's
statistics a SizerNet file carries for `recommend`."""

from __future__ import annotations

import os
from pathlib import Path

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

__all__ = ["export_weights", "size_means", "typical_fits"]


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
    samples = SizerDataset(data, split="train", garment_class=garment_class)
    if not len(samples):
        raise ValueError(f"{data}: no training samples of {garment_class!r}")
    charted = garment_class in SIZE_TABLES
    offsets = torch.zeros(len(SIZES), tpl.num_vertices, 3, dtype=torch.float64)
    gaps: list[list[float]] = [[] for _ in SIZES]
    chart_offsets = torch.zeros(len(CHART_STEPS), tpl.num_vertices, 3, dtype=torch.float64)
    chart_gaps: list[list[float]] = [[] for _ in CHART_STEPS]
    faces = body.faces.numpy()
    for index in range(len(samples)):
        item = samples[index]
        size = SIZES.index(item["sizes"][garment_class])
        betas, pose, trans = item["betas"][None], item["pose"][None], item["trans"][None]
        garment = item["garments"][garment_class][None]
        with torch.no_grad():
            frame = garment_frame(body, tpl, betas, pose, trans, garment)
            rest_offsets = frame.unpose(garment)[0].double()
            smooth = body(betas, pose, trans=trans)
        vertices = smooth.vertices[0].numpy()
        gap = float(metrics.mean_gap(garment[0].numpy(), vertices, faces))
        offsets[size] += rest_offsets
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


def size_means(data: str | os.PathLike[str], garment_class: str, body: BodyModel) -> torch.Tensor:
    """(4, m, 3) the training split's mean offsets of each size
    (`typical_fits`), a size without samples taking the nearest size's (the
    smaller one on a tie): SizerNet's `size_means`."""
    typical = typical_fits(data, garment_class, body)
    means, present = typical["mean_offsets"], ~torch.isnan(typical["mean_gap_mm"])
    held = [index for index in range(len(SIZES)) if present[index]]

    def nearest(index: int) -> int:
        return min(held, key=lambda other: (abs(other - index), other))

    return means[[nearest(index) for index in range(len(SIZES))]].clone()
