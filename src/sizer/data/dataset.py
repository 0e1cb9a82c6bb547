"""Torch datasets over a directory in the sizer dataset format."""

from __future__ import annotations

import itertools
import logging
import os
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from sizer.data.quality import failed_drapes, spoiled
from sizer.data.store import SPLITS, Manifest, Sample, SampleEntry, load_sample, read_manifest
from sizer.garments import GARMENT_CLASSES
from sizer.sizes import size_index

__all__ = ["SizePairs", "SizerDataset"]

logger = logging.getLogger(__name__)


def _log_failed(root: Path, failed: dict[str, list[str]]) -> None:
    if failed:
        logger.info(
            "%s: left out %d samples with a failed drape (%s)",
            root,
            len(failed),
            ", ".join(sorted(failed)),
        )


def _check_filters(split: str | None, garment_class: str | None, size: str | None) -> None:
    if split is not None and split not in SPLITS:
        raise ValueError(f"split: expected one of {SPLITS}, got {split!r}")
    if garment_class is not None and garment_class not in GARMENT_CLASSES:
        raise ValueError(
            f"garment_class: expected one of {list(GARMENT_CLASSES)}, got {garment_class!r}"
        )
    if size is not None:
        size_index(size)


class _Samples:
    """Reads samples, verifying each file's checksum the first time."""

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        self.manifest: Manifest = read_manifest(self.root)
        self._verified: set[str] = set()

    def sample(self, entry: SampleEntry) -> Sample:
        verify = entry.file not in self._verified
        sample = load_sample(self.root, entry, verify=verify)
        self._verified.add(entry.file)
        return sample


def _tensor(array: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.array(array, dtype=np.float32))


class SizerDataset(Dataset[dict[str, Any]]):
    """Samples of a sizer dataset, optionally filtered.

    Args:
        root: the dataset directory.
        split: "train" or "test" (None: both).
        garment_class: keep samples wearing this class.
        size: keep samples whose `garment_class` garment (or, without a
            class, any garment) has this size.
        keep_failed: keep samples with a failed drape
            (`sizer.data.quality`); by default they are left out, since
            every item carries the clothed registration, made from all of
            the sample's garments. `failed` lists what was left out.

    Each item is a dict: `registration (V, 3)`, `body (V, 3)`, `betas (S,)`,
    `pose (J, 3)`, `trans (3,)` (float32 tensors), `garments` (class →
    `(m_g, 3)` tensor), `garment_classes` (list), `sizes` (class → "S" ...
    "XL"), `subject` (str), and `scan` (`(vertices, faces)`) when present.
    Files are read when an item is asked for; a missing, truncated or
    altered file raises ValueError naming it.
    """

    def __init__(
        self,
        root: str | os.PathLike[str],
        split: str | None = None,
        garment_class: str | None = None,
        size: str | None = None,
        keep_failed: bool = False,
    ) -> None:
        _check_filters(split, garment_class, size)
        self._samples = _Samples(root)
        entries = [
            entry
            for entry in self._samples.manifest.samples
            if (split is None or entry.split == split)
            and (garment_class is None or garment_class in entry.garments)
            and (
                size is None
                or (
                    entry.garments.get(garment_class) == size
                    if garment_class
                    else size in entry.garments.values()
                )
            )
        ]
        # sample id -> classes whose drape failed
        self.failed: dict[str, list[str]] = (
            {} if keep_failed else failed_drapes(self._samples.root, entries)
        )
        _log_failed(self._samples.root, self.failed)
        self.entries = [entry for entry in entries if entry.id not in self.failed]

    @property
    def manifest(self) -> Manifest:
        return self._samples.manifest

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, index: int) -> dict[str, Any]:
        entry = self.entries[index]
        sample = self._samples.sample(entry)
        item: dict[str, Any] = {
            "registration": _tensor(sample.registration),
            "body": _tensor(sample.body),
            "betas": _tensor(sample.betas),
            "pose": _tensor(sample.pose),
            "trans": _tensor(sample.trans),
            "garments": {name: _tensor(garment) for name, garment in sample.garments.items()},
            "garment_classes": list(entry.garments),
            "sizes": dict(entry.garments),
            "subject": entry.subject,
        }
        if sample.scan is not None:
            vertices, faces = sample.scan
            item["scan"] = (_tensor(vertices), torch.from_numpy(np.array(faces)))
        return item


class SizePairs(Dataset[dict[str, Any]]):
    """SizerNet's view: the same subject in the same garment class at two
    different sizes, every ordered (size_in, size_out) pair.

    Each item: `garment_in`, `garment_out` (`(m_g, 3)`), `size_in`,
    `size_out` (indices into ("S", "M", "L", "XL")), `betas`, `pose`,
    `trans` (of the `size_in` sample), `subject`.

    Samples whose `garment_class` drape failed (`sizer.data.quality`), or
    that of a garment under it (draped first, it is what the class lies
    on), are left out unless `keep_failed`; `failed` lists them.
    """

    def __init__(
        self,
        root: str | os.PathLike[str],
        garment_class: str,
        split: str | None = None,
        keep_failed: bool = False,
    ) -> None:
        _check_filters(split, garment_class, None)
        self.garment_class = garment_class
        self._samples = _Samples(root)
        entries = [
            entry
            for entry in self._samples.manifest.samples
            if garment_class in entry.garments and (split is None or entry.split == split)
        ]
        self.failed: dict[str, list[str]] = (
            {}
            if keep_failed
            else {
                sample: classes
                for sample, classes in failed_drapes(self._samples.root, entries).items()
                if spoiled(garment_class, classes)
            }
        )
        _log_failed(self._samples.root, self.failed)
        by_subject: dict[str, list[SampleEntry]] = {}
        for entry in entries:
            if entry.id not in self.failed:
                by_subject.setdefault(entry.subject, []).append(entry)
        self.pairs = [
            (first, second)
            for subject in sorted(by_subject)
            for first, second in itertools.permutations(by_subject[subject], 2)
            if first.garments[garment_class] != second.garments[garment_class]
        ]

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, index: int) -> dict[str, Any]:
        first, second = self.pairs[index]
        source, target = self._samples.sample(first), self._samples.sample(second)
        name = self.garment_class
        return {
            "garment_in": _tensor(source.garments[name]),
            "garment_out": _tensor(target.garments[name]),
            "size_in": size_index(first.garments[name]),
            "size_out": size_index(second.garments[name]),
            "betas": _tensor(source.betas),
            "pose": _tensor(source.pose),
            "trans": _tensor(source.trans),
            "subject": first.subject,
        }
