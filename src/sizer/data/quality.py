"""Which draped garments of a dataset are usable: the quality thresholds on
the generator's per-garment statistics (`stats` in each sample), and the
samples whose drape failed.

Two measures of edge stretch (draped edge length over its rest length):

- the worst edge: over `OVERSTRETCHED`, some cloth is caught on the body
  (a few sliver triangles across an armpit, say). The rest of such a drape
  can be fine, so it only counts in the data card;
- the 99th percentile: over `FAILED_STRETCH`, the cloth as a whole did not
  come out right (on the sewn trial's heaviest subject the L and XL
  t-shirts were at 5.1x and 4.9x, tangled across the chest). Such a
  garment is no ground truth: the torch datasets leave its samples out.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from sizer.data.store import SampleEntry, read_sample
from sizer.garments import spec

__all__ = ["FAILED_STRETCH", "OVERSTRETCHED", "drape_failed", "failed_drapes", "spoiled"]

OVERSTRETCHED = 3.0  # an edge this many times its rest length: cloth caught on the body
# p99 edge stretch of a failed drape: of the sewn trial's 96 garments, 92
# stay under 1.31 (the tiny preset's all under 1.35), one with a crease
# across the chest reached 1.42, and the three tangled ones 1.69, 4.9, 5.1.
FAILED_STRETCH = 1.5


def drape_failed(stats: Mapping[str, Any]) -> bool:
    """Whether one garment's statistics (an entry of a sample's `stats`)
    say its drape failed (p99 edge stretch over `FAILED_STRETCH`, or not
    finite)."""
    p99 = float(stats["p99_stretch"])
    return not np.isfinite(p99) or p99 > FAILED_STRETCH


def failed_drapes(
    root: str | os.PathLike[str], entries: Iterable[SampleEntry]
) -> dict[str, list[str]]:
    """Sample id -> the classes of its garments whose drape failed, for
    those of the dataset's samples `entries` that have any. Samples without
    `stats` (not made by our generator) have nothing to judge by and count
    as usable. Only each file's `stats` member is read (no checksum: the
    datasets check each file when its item is first read).

    Raises:
        ValueError: a sample file is missing or unreadable (`read_sample`).
    """
    failed: dict[str, list[str]] = {}
    for entry in entries:
        arrays = read_sample(root, entry, verify=False, keys=("stats",))
        if "stats" not in arrays:
            continue
        stats = json.loads(str(arrays["stats"]))
        classes = [garment["garment_class"] for garment in stats if drape_failed(garment)]
        if classes:
            failed[entry.id] = classes
    return failed


def spoiled(garment_class: str | None, failed_classes: Iterable[str]) -> bool:
    """Whether a sample whose drapes of `failed_classes` failed is unusable
    for `garment_class`: when that drape failed, or the lower garment's
    under an upper one (draped first, it is what the upper one lies on).
    For the whole sample (None: its clothed registration is made from every
    garment), any failed drape spoils it."""
    failed = set(failed_classes)
    if garment_class is None or spec(garment_class).layer == "upper":
        return bool(failed)
    return garment_class in failed
