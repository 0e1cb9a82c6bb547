"""Register the stored drapes of a generator-v2 dataset into the class
templates again (`sizer data register`), without simulating again: for a
dataset made before the registration (`register_to_template`) or a class
template changed.

Each garment's stats record how it was registered (`registration_stamp`:
the rounds, the fits per round and the template's fingerprint), so a rerun
skips every garment that is current and an interrupted run resumes. Only
`garment/<class>` and the stats' registration fields change; the drapes,
the body, the single-mesh `registration` and the scan stay as they are.
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch

from sizer.body import default_body
from sizer.data.store import (
    Manifest,
    SampleEntry,
    read_manifest,
    read_sample,
    write_manifest,
    write_sample,
)
from sizer.data.synth.generate import _progress, _start_worker
from sizer.data.synth.sewn import register_to_template, registration_stamp
from sizer.data.synth.workers import imap_unordered
from sizer.garments import garment_vertices, template

__all__ = ["register_dataset", "register_stale"]

logger = logging.getLogger(__name__)


def register_stale(arrays: dict[str, Any], model: Any) -> int:
    """Register again, in place, each garment of a sample's arrays whose
    stats do not carry the current `registration_stamp` (its
    `garment/<class>` and the stats' registration fields); returns how
    many. The sample must store its drapes (`raw/<class>/...`)."""
    stats = json.loads(str(arrays["stats"]))
    betas = torch.from_numpy(np.asarray(arrays["betas"]))[None].to(model.template.dtype)
    pose = torch.from_numpy(np.asarray(arrays["pose"]))[None].to(model.template.dtype)
    trans = torch.from_numpy(np.asarray(arrays["trans"]))[None].to(model.template.dtype)
    redone = 0
    for garment in stats:
        name = garment["garment_class"]
        tpl = template(name, model)
        stamp = registration_stamp(tpl)
        if garment.get("registered") == stamp:
            continue
        with torch.no_grad():
            fitted = garment_vertices(model, tpl, betas, pose, trans)[0].double().cpu().numpy()
        registered, to_drape, from_drape = register_to_template(
            fitted, tpl.faces, arrays[f"raw/{name}/vertices"], arrays[f"raw/{name}/faces"]
        )
        arrays[f"garment/{name}"] = registered.astype(np.float32)
        garment.update(
            registration_to_drape=to_drape, drape_to_registration=from_drape, registered=stamp
        )
        redone += 1
    if redone:
        arrays["stats"] = np.array(json.dumps(stats))
    return redone


def _register(job: tuple[str, SampleEntry]) -> tuple[str, int]:
    """Register one sample's stale garments again; (its id, how many)."""
    root, entry = job
    arrays = read_sample(root, entry, verify=False)
    redone = register_stale(arrays, default_body())
    if redone:
        write_sample(root, entry, {key: value for key, value in arrays.items() if key != "meta"})
    return entry.id, redone


def register_dataset(root: str | os.PathLike[str], workers: int = 1) -> tuple[Manifest, int]:
    """Register every garment of the dataset in `root` whose stats do not
    carry the current `registration_stamp` (a generator-v2 dataset: its
    drapes are stored); rewrite those samples atomically and the manifest's
    checksums. Returns the new manifest and the garments registered."""
    if workers < 1:
        raise ValueError(f"workers: expected at least 1, got {workers}")
    root = Path(root)
    manifest = read_manifest(root)
    if str(manifest.generator.get("version")) == "1":
        raise ValueError(
            f"{root}: a generator v1 dataset stores no drapes to register (its garments "
            "are the templates themselves)"
        )
    jobs = [(str(root), entry) for entry in manifest.samples]
    if workers == 1:
        results: Iterator[tuple[str, int]] = map(_register, jobs)
    else:
        results = imap_unordered(_register, jobs, workers, _start_worker)
    redone = sum(count for _, count in _progress(results, len(jobs), "registering"))
    logger.info("%s: %d garments registered again", root, redone)
    return write_manifest(root, manifest.body_model, manifest.generator, manifest.samples), redone
