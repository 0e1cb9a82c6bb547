"""A data card for a dataset in our format: what is in it and how well the
garments are draped, measured from the per-garment statistics the
generator stores in each sample (`stats`) and its `timings.jsonl`."""

from __future__ import annotations

import itertools
import json
import os
import statistics
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sizer.data.quality import FAILED_STRETCH, OVERSTRETCHED, drape_failed
from sizer.data.store import load_sample, read_manifest, read_timings
from sizer.sizes import SIZES

__all__ = ["DataCard", "data_card"]

STEPS = tuple(itertools.pairwise(SIZES))  # S→M, M→L, L→XL


@dataclass(frozen=True)
class DataCard:
    """Attributes:
    samples, subjects: totals; splits: split -> samples.
    counts: class -> size -> samples wearing that class in that size.
    area_change: class -> (size, next size) -> mean relative change of the
        draped area from one size to the next (same subject and outfit;
        garments with an edge over `OVERSTRETCHED` left out: caught cloth
        inflates the area, the heavier subject's L t-shirt of the tiny
        preset by 30 %).
    mean_gap: class -> size -> mean signed vertex-to-body distance (m).
    penetration: share of all garment vertices that ended the simulation
        inside the body (moved back out by the generator).
    garments_with_penetration: share of draped garments with any such vertex.
    max_stretch, p99_stretch: the largest edge stretch (length over rest
        length) of any garment, and the median over garments of each one's
        99th percentile.
    unsettled: draped garments that hit the frame limit before settling.
    seconds_per_sample: median wall time per sample (one worker process)
        from `timings.jsonl`, None where it is missing.
    vertex_step: class -> (size, next size) -> mean per-vertex distance
        between the two sizes' garments (template topology, m).
    fit: class -> size -> mean of each fit measure the generator recorded
        (generator v2, `sizer.fit`): "ease_<landmark>" (cm), "off_skin"
        (share of vertices > 20 mm off the skin), "fold_amplitude" (mm),
        "gap_below_knee" (mm), "inside" (share > 1 mm inside); empty for v1.
    registration_error: class -> mean distances (m) template -> drape and
        drape -> registered template (generator v2).
    overstretched: garments with an edge over `OVERSTRETCHED` times its
        rest length (cloth caught on the body).
    failed_drapes: sample id -> classes whose drape failed
        (`sizer.data.quality.drape_failed`; the torch datasets and the
        tables leave them out).
    fits: class -> design fit (slim / regular / loose) -> garments
        (generator v2 with design variation; empty otherwise).
    cloths: cloth kind (knit / woven) -> garments (generator v2 with
        cloth variation).
    failed: sample id -> why its simulation failed (not in the dataset).
    """

    root: str
    generator: dict[str, object]
    samples: int
    subjects: int
    splits: dict[str, int]
    counts: dict[str, dict[str, int]]
    area_change: dict[str, dict[tuple[str, str], float]]
    mean_gap: dict[str, dict[str, float]]
    penetration: float
    garments_with_penetration: float
    max_stretch: float
    p99_stretch: float
    unsettled: int
    seconds_per_sample: float | None
    vertex_step: dict[str, dict[tuple[str, str], float]]
    fit: dict[str, dict[str, dict[str, float]]]
    registration_error: dict[str, tuple[float, float]]
    overstretched: int = 0
    fits: dict[str, dict[str, int]] = field(default_factory=dict)
    cloths: dict[str, int] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)
    failed_drapes: dict[str, list[str]] = field(default_factory=dict)

    def to_markdown(self) -> str:
        """The card as Markdown tables."""
        preset = self.generator.get("preset", "?")
        splits = ", ".join(f"{count} {split}" for split, count in sorted(self.splits.items()))
        lines = [
            f"**{self.samples} samples** of {self.subjects} subjects ({splits}); "
            f"preset `{preset}`, seed {self.generator.get('seed', '?')}, "
            f"generator v{self.generator.get('version', '?')}.",
            "",
            "| class | "
            + " | ".join(SIZES)
            + " | area S→M | area M→L | area L→XL | "
            + " | ".join(f"gap {size} (mm)" for size in SIZES)
            + " |",
            "|---|" + "---:|" * (2 * len(SIZES) + len(STEPS)),
        ]
        for name in sorted(self.counts):
            counts = [str(self.counts[name].get(size, 0)) for size in SIZES]
            changes = [
                f"{100 * self.area_change[name][step]:+.1f} %"
                if step in self.area_change[name]
                else "–"
                for step in STEPS
            ]
            gaps = [
                f"{1000 * self.mean_gap[name][size]:.1f}" if size in self.mean_gap[name] else "–"
                for size in SIZES
            ]
            lines.append(f"| {name} | " + " | ".join(counts + changes + gaps) + " |")
        seconds = (
            f"{self.seconds_per_sample:.1f} s" if self.seconds_per_sample is not None else "unknown"
        )
        failed = "; ".join(
            f"{key}: {', '.join(classes)}" for key, classes in sorted(self.failed_drapes.items())
        )
        lines += [
            "",
            f"- Garment vertices inside the body after draping: {100 * self.penetration:.3f} % "
            f"(in {100 * self.garments_with_penetration:.1f} % of garments; moved back out).",
            f"- Edge stretch: worst edge {self.max_stretch:.2f}× its rest length; "
            f"median 99th percentile {self.p99_stretch:.2f}×.",
            f"- Garments with an edge over {OVERSTRETCHED:g}× its rest length: "
            f"{self.overstretched}.",
            f"- Failed drapes (99th percentile edge stretch over {FAILED_STRETCH:g}×; left out "
            f"of training and the tables): {sum(map(len, self.failed_drapes.values()))}"
            + (f" ({failed})." if failed else "."),
            f"- Garments that did not settle within the frame limit: {self.unsettled}.",
            f"- Generation time: {seconds} per sample (median, one worker process).",
        ]
        if self.failed:
            lines.append(
                f"- Samples left out because their simulation failed: {len(self.failed)} ("
                + "; ".join(f"{key}: {why}" for key, why in sorted(self.failed.items()))
                + ")."
            )
        steps = [
            f"{name} "
            + ", ".join(f"{a}→{b} {1000 * v:.1f} mm" for (a, b), v in sorted(by_step.items()))
            for name, by_step in sorted(self.vertex_step.items())
            if by_step
        ]
        if steps:
            lines.append("- Mean per-vertex change per size step: " + "; ".join(steps) + ".")
        if self.fits:
            designs = "; ".join(
                f"{name} " + ", ".join(f"{fit} {count}" for fit, count in sorted(by_fit.items()))
                for name, by_fit in sorted(self.fits.items())
            )
            cloths = ", ".join(f"{kind} {count}" for kind, count in sorted(self.cloths.items()))
            lines.append(f"- Designs by fit: {designs}; cloth: {cloths}.")
        if any(self.fit.values()):
            lines += ["", *self._fit_table()]
        return "\n".join(lines) + "\n"

    def _fit_table(self) -> list[str]:
        columns = ("ease_chest", "ease_waist", "ease_hip", "ease_knee")
        lines = [
            "| class | size | "
            + " | ".join(f"ease {c.removeprefix('ease_')} (cm)" for c in columns)
            + " | > 20 mm off skin | folds (mm) | gap below knee (mm) | > 1 mm inside |"
            + " registration (mm) |",
            "|---|---|" + "---:|" * (len(columns) + 5),
        ]
        for name in sorted(self.fit):
            error = self.registration_error.get(name)
            registration = (
                f"{1000 * error[0]:.1f} / {1000 * error[1]:.1f}" if error is not None else "–"
            )
            for size in SIZES:
                if size not in self.fit[name]:
                    continue
                values = self.fit[name][size]
                cells = [_cell(values, c) for c in columns]
                cells += [
                    f"{_cell(values, 'off_skin', 100)} %",
                    _cell(values, "fold_amplitude"),
                    _cell(values, "gap_below_knee"),
                    f"{_cell(values, 'inside', 100, 2)} %",
                    registration,
                ]
                lines.append(f"| {name} | {size} | " + " | ".join(cells) + " |")
        lines += [
            "",
            "Ease: garment minus body tape girth at the body's landmark; registration: "
            "template to drape / drape to the registered template.",
        ]
        return lines


def data_card(root: str | os.PathLike[str]) -> DataCard:
    """Measure the dataset in `root` (every sample is read and checked
    against its manifest checksum)."""
    root = Path(root)
    manifest = read_manifest(root)
    counts: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    gaps: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    # (subject, outfit without sizes, class) -> size -> draped area
    areas: dict[tuple[str, tuple[str, ...], str], dict[str, float]] = defaultdict(dict)
    inside = vertices = with_penetration = garments = unsettled = overstretched = 0
    design_fits: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    cloths: dict[str, int] = defaultdict(int)
    max_stretch = 0.0
    p99_stretch: list[float] = []
    failed_drapes: dict[str, list[str]] = defaultdict(list)
    # (subject, outfit without sizes, class) -> size -> garment vertices
    shapes: dict[tuple[str, tuple[str, ...], str], dict[str, np.ndarray]] = defaultdict(dict)
    fits: dict[str, dict[str, list[dict[str, float]]]] = defaultdict(lambda: defaultdict(list))
    registration: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for entry in manifest.samples:
        sample = load_sample(root, entry)
        if "stats" not in sample.arrays:
            raise ValueError(f"{root / entry.file}: no `stats` (not made by sizer data synth)")
        outfit = tuple(sorted(entry.garments))
        for stats in json.loads(str(sample.arrays["stats"])):
            name, size = stats["garment_class"], stats["size"]
            counts[name][size] += 1
            gaps[name][size].append(stats["mean_gap"])
            if stats["max_stretch"] <= OVERSTRETCHED:  # caught cloth is not the size's area
                areas[(entry.subject, outfit, name)][size] = stats["area"]
            shapes[(entry.subject, outfit, name)][size] = sample.garments[name]
            inside += stats["fixed"]
            # v2 repairs the raw drape, v1 the garment in template topology.
            vertices += stats.get("drape_vertices", len(sample.garments[name]))
            if "fit" in stats:
                fits[name][size].append(_flat_fit(stats["fit"]))
                registration[name].append(
                    (stats["registration_to_drape"], stats["drape_to_registration"])
                )
            with_penetration += stats["fixed"] > 0
            garments += 1
            unsettled += not stats["settled"]
            overstretched += stats["max_stretch"] > OVERSTRETCHED
            if drape_failed(stats):
                failed_drapes[entry.id].append(name)
            if stats.get("cloth"):
                design_fits[name][stats["design"]["fit"]] += 1
                cloths[stats["cloth"]["kind"]] += 1
            max_stretch = max(max_stretch, stats["max_stretch"])
            p99_stretch.append(stats["p99_stretch"])
    changes: dict[str, dict[tuple[str, str], list[float]]] = defaultdict(lambda: defaultdict(list))
    for (_, _, name), by_size in areas.items():
        for step in STEPS:
            if all(size in by_size for size in step):
                changes[name][step].append(by_size[step[1]] / by_size[step[0]] - 1.0)
    moves: dict[str, dict[tuple[str, str], list[float]]] = defaultdict(lambda: defaultdict(list))
    for (_, _, name), by_size_shape in shapes.items():
        for a, b in STEPS:
            if a in by_size_shape and b in by_size_shape:
                step = np.linalg.norm(by_size_shape[b] - by_size_shape[a], axis=1).mean()
                moves[name][(a, b)].append(float(step))
    timings = read_timings(root)
    listed = {entry.id for entry in manifest.samples}
    seconds = [value for key, value in timings.seconds.items() if key in listed]
    failed = {key: why for key, why in timings.failed.items() if key not in listed}
    splits: dict[str, int] = defaultdict(int)
    for entry in manifest.samples:
        splits[entry.split] += 1
    return DataCard(
        root=str(root),
        generator=dict(manifest.generator),
        samples=len(manifest.samples),
        subjects=len({entry.subject for entry in manifest.samples}),
        splits=dict(splits),
        counts={name: dict(by_size) for name, by_size in counts.items()},
        area_change={
            name: {step: float(np.mean(values)) for step, values in by_step.items()}
            for name, by_step in changes.items()
        }
        | {name: {} for name in counts if name not in changes},
        mean_gap={
            name: {size: float(np.mean(values)) for size, values in by_size.items()}
            for name, by_size in gaps.items()
        },
        penetration=inside / max(vertices, 1),
        garments_with_penetration=with_penetration / max(garments, 1),
        max_stretch=max_stretch,
        p99_stretch=statistics.median(p99_stretch) if p99_stretch else 0.0,
        unsettled=unsettled,
        seconds_per_sample=statistics.median(seconds) if seconds else None,
        vertex_step={
            name: {step: float(np.mean(values)) for step, values in by_step.items()}
            for name, by_step in moves.items()
        },
        fit={
            name: {size: _mean_fit(values) for size, values in by_size.items()}
            for name, by_size in fits.items()
        },
        registration_error={
            name: (
                float(np.mean([a for a, _ in values])),
                float(np.mean([b for _, b in values])),
            )
            for name, values in registration.items()
        },
        overstretched=overstretched,
        failed_drapes=dict(failed_drapes),
        fits={name: dict(by_fit) for name, by_fit in design_fits.items()},
        cloths=dict(cloths),
        failed=failed,
    )


def _cell(values: dict[str, float], key: str, scale: float = 1.0, digits: int = 1) -> str:
    value = values.get(key)
    if value is None or not np.isfinite(value):
        return "–"
    return f"{scale * value:.{digits}f}"


def _flat_fit(fit: dict[str, object]) -> dict[str, float]:
    """`sizer.fit.Fit.as_dict()` flattened: ease per landmark as ease_<name>."""
    flat = {f"ease_{k}": float(v) for k, v in dict(fit["ease"]).items()}  # type: ignore[call-overload]
    flat |= {k: float(v) for k, v in fit.items() if k != "ease"}  # type: ignore[arg-type]
    return flat


def _mean_fit(values: list[dict[str, float]]) -> dict[str, float]:
    keys = sorted({key for value in values for key in value})
    return {
        key: float(np.nanmean([v.get(key, np.nan) for v in values]))
        if any(np.isfinite(v.get(key, np.nan)) for v in values)
        else float("nan")
        for key in keys
    }
