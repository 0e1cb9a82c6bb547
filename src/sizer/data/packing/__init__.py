"""Dataset packs: the finished samples of a dataset directory in one
compact, checksummed, versioned file (`pack`), and a dataset directory
made again from packs (`unpack`) that every reader of the format reads
as it reads a generated one.

A pack holds all a sample file holds, the raw drapes included, so a
later change of a class template is registered again from the pack
(`sizer data register`, or at unpacking) instead of draping again.
Positions are stored to `sizer.data.store.QUANTUM` (0.1 mm: a rebuilt
sample is within 0.05 mm of its original, and equal to it where the
generator wrote it on that grid, as generator v2 does) as residuals of a prediction
(`sizer.data.packing.predict`, `codecs`); a sewn garment's faces and a scan-like mesh
are rebuilt by their recipes. The file layout and what reading it checks:
`sizer.data.packing.container`.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sizer._atomic import replacing
from sizer.data.packing.codecs import decode_arrays, encode_arrays
from sizer.data.packing.container import PackedSample, PackHeader, read_header, read_record
from sizer.data.packing.container import write_pack as _write_pack
from sizer.data.packing.predict import Predictor
from sizer.data.store import (
    Manifest,
    SampleEntry,
    read_manifest,
    read_sample,
    read_timings,
    write_manifest,
    write_sample,
)

__all__ = ["PackHeader", "PackSummary", "pack", "packed_ids", "read_pack", "unpack"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class PackSummary:
    """What `pack` wrote: the pack, its header, and its size per sample."""

    path: Path
    header: PackHeader
    bytes: int

    @property
    def bytes_per_sample(self) -> float:
        return self.bytes / max(len(self.header.samples), 1)


def _commit() -> str | None:
    """The git commit of this sizer checkout (with -dirty for uncommitted
    changes), or None outside a checkout."""
    source = Path(__file__).resolve().parents[3]
    try:
        described = subprocess.run(
            ["git", "-C", str(source), "describe", "--always", "--dirty", "--abbrev=40"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return described.stdout.strip() or None


def _templates(body: Any, entries: Iterable[SampleEntry]) -> dict[str, str]:
    from sizer.garments import template
    from sizer.garments.template import template_fingerprint

    names = sorted({name for entry in entries for name in entry.garments})
    return {name: template_fingerprint(template(name, body)) for name in names}


def _spacing(generator: dict[str, Any]) -> float | None:
    spacing = generator.get("settings", {}).get("spacing")
    return float(spacing) if isinstance(spacing, int | float) else None


def packed_ids(folder: str | os.PathLike[str]) -> set[str]:
    """The ids of every sample held in a pack of `folder` (`*.pack`),
    failed ones included: what a generator resuming from packs skips."""
    ids: set[str] = set()
    for path in sorted(Path(folder).glob("*.pack")):
        header, _ = read_header(path)
        ids.update(sample.entry.id for sample in header.samples)
        ids.update(header.failed)
    return ids


def read_pack(path: str | os.PathLike[str]) -> PackHeader:
    """The validated header of a pack: what it holds and where from."""
    return read_header(Path(path))[0]


def pack(
    root: str | os.PathLike[str],
    out: str | os.PathLike[str],
    skip: set[str] | None = None,
    commit: str | None = None,
    workers: int = 1,
) -> PackSummary:
    """Write the finished samples of the dataset in `root` (with the
    failed ones its `timings.jsonl` names) into the pack `out`, leaving
    out the ids in `skip` (e.g. `packed_ids` of the packs made before),
    coding the samples in `workers` processes.

    Raises:
        ValueError: `root` is not a dataset, a sample cannot be read, or
            there is nothing to pack.
    """
    from sizer.body import default_body
    from sizer.data.synth.generate import _start_worker
    from sizer.data.synth.workers import imap_unordered

    if workers < 1:
        raise ValueError(f"workers: expected at least 1, got {workers}")
    root, out = Path(root), Path(out)
    manifest = read_manifest(root)
    skip = skip or set()
    entries = [entry for entry in manifest.samples if entry.id not in skip]
    timings = read_timings(root)
    planned = {entry.id for entry in manifest.samples}
    failed = {
        sample_id: {"failed": why, "seconds": timings.seconds.get(sample_id, 0.0)}
        for sample_id, why in sorted(timings.failed.items())
        if sample_id not in skip and sample_id not in planned
    }
    if not entries and not failed:
        raise ValueError(f"{root}: no sample to pack (all {len(skip)} skipped or none finished)")
    jobs = [(str(root), entry, _spacing(manifest.generator)) for entry in entries]
    if workers == 1 or len(jobs) < 2:
        coded: Iterator[tuple[SampleEntry, list[Any], bytes]] = map(_encode, jobs)
    else:
        coded = imap_unordered(_encode, jobs, workers, _start_worker)
    by_id = {
        entry.id: (records, payload)
        for entry, records, payload in _progress(coded, len(jobs), "packing")
    }
    records = [(entry, timings.seconds.get(entry.id), *by_id[entry.id]) for entry in entries]
    source = {"sizer": _version(), "commit": commit if commit is not None else _commit()}
    header = PackHeader(
        manifest.body_model,
        manifest.generator,
        source,
        _templates(default_body(), entries),
        failed=failed,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    with replacing(out) as temporary, open(temporary, "wb") as handle:
        written = _write_pack(handle, header, records)
    size = out.stat().st_size
    logger.info(
        "%s: %d samples, %.1f KB per sample", out, len(entries), size / 1e3 / max(len(entries), 1)
    )
    return PackSummary(out, written, size)


# Each process's predictors, by sewing spacing: their mesh rules are made
# once, not per sample.
_PREDICTORS: dict[float | None, Predictor] = {}


def _encode(job: tuple[str, SampleEntry, float | None]) -> tuple[SampleEntry, list[Any], bytes]:
    """One sample of a dataset, coded (in a worker process, or this one)."""
    from sizer.body import default_body

    root, entry, spacing = job
    if spacing not in _PREDICTORS:
        _PREDICTORS[spacing] = Predictor(default_body(), spacing)
    arrays = read_sample(root, entry)
    # The generator draws a scan-like mesh from the sample's seed + 1.
    scan_seed = entry.seed + 1 if "scan/vertices" in arrays else None
    records, payload = encode_arrays(arrays, _PREDICTORS[spacing], entry.seed, scan_seed)
    return entry, records, payload


def _version() -> str:
    from sizer import __version__

    return __version__


def _progress(items: Iterable[Any], total: int, desc: str) -> Iterator[Any]:
    from sizer.data.synth.generate import _progress as progress

    yield from progress(iter(items), total, desc)


def _same_plan(headers: list[tuple[Path, PackHeader]], existing: Manifest | None) -> None:
    """Packs (and a dataset already in the output) of one plan only."""
    keys = ("version", "preset", "seed")
    reference = existing.generator if existing is not None else headers[0][1].generator
    body_model = existing.body_model if existing is not None else headers[0][1].body_model
    wanted = {key: reference.get(key) for key in keys}
    for path, header in headers:
        found = {key: header.generator.get(key) for key in keys}
        if found != wanted or header.body_model != body_model:
            raise ValueError(
                f"{path}: samples of another plan ({found}, body {header.body_model}) than "
                f"{wanted}, body {body_model}; unpack it into another directory"
            )


def _decode(job: tuple[str, int, PackedSample, PackHeader, str]) -> str:
    """Rebuild one sample from its pack into the staging directory."""
    from sizer.body import default_body
    from sizer.data.synth.register import register_stale

    path, start, sample, header, staging = job
    body = default_body()
    with open(path, "rb") as handle:
        records, payload = read_record(Path(path), handle, start, sample)
    spacing = _spacing(header.generator)
    if spacing not in _PREDICTORS:
        _PREDICTORS[spacing] = Predictor(body, spacing)
    predictor = _PREDICTORS[spacing]
    current = _templates(body, [sample.entry])
    changed = {name for name, print_ in header.templates.items() if current.get(name) != print_}
    # A garment predicted from a template this sizer no longer has is
    # registered again from its drape instead.
    stale = [
        record.key.startswith("garment/") and record.key.removeprefix("garment/") in changed
        for record in records
    ]
    kept = [record for record, drop in zip(records, stale, strict=True) if not drop]
    if any(stale):
        payload = _without(records, payload, stale)
    try:
        arrays = decode_arrays(kept, payload, predictor, sample.entry.seed)
        if changed:
            register_stale(arrays, body)
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f"{path}: sample {sample.entry.id}: {error}") from None
    write_sample(staging, sample.entry, arrays)
    return sample.entry.id


def _without(records: list[Any], payload: bytes, dropped: list[bool]) -> bytes:
    """The payload of `records` without those `dropped`."""
    parts, position = [], 0
    for record, drop in zip(records, dropped, strict=True):
        if not drop:
            parts.append(payload[position : position + record.size])
        position += record.size
    return b"".join(parts)


def unpack(
    packs: Iterable[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    workers: int = 1,
) -> Manifest:
    """Rebuild the samples of `packs` into the dataset directory `out`
    (created; samples already there are kept, and packs must come from
    the same plan as they do), with their generation times and failures
    in `timings.jsonl`, and write the manifest.

    Every pack is checked whole before anything is written, and samples
    are rebuilt in a staging directory inside `out` first: a pack that is
    torn, altered or crafted is a ValueError naming it and the sample,
    and leaves `out` as it was.
    """
    from sizer.data.synth.generate import _start_worker
    from sizer.data.synth.workers import imap_unordered

    if workers < 1:
        raise ValueError(f"workers: expected at least 1, got {workers}")
    paths = [Path(p) for p in packs]
    if not paths:
        raise ValueError("no pack given")
    out = Path(out)
    headers = [(path, *read_header(path)) for path in paths]
    existing = read_manifest(out) if (out / "manifest.json").is_file() else None
    _same_plan([(path, header) for path, header, _ in headers], existing)
    jobs, seen = [], {entry.id for entry in existing.samples} if existing else set()
    for path, header, start in headers:
        with open(path, "rb") as handle:
            for sample in header.samples:
                read_record(path, handle, start, sample)  # every record checks out first
                if sample.entry.id in seen:
                    logger.info("%s: %s is already in %s; kept", path, sample.entry.id, out)
                    continue
                seen.add(sample.entry.id)
                jobs.append((str(path), start, sample, header))
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".unpacking-", dir=out))
    try:
        tasks = [(*job, str(staging)) for job in jobs]
        if workers == 1 or len(tasks) < 2:
            done: Iterator[str] = map(_decode, tasks)
        else:
            done = imap_unordered(_decode, tasks, workers, _start_worker)
        for _ in _progress(done, len(tasks), "unpacking"):
            pass
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        if created:
            shutil.rmtree(out, ignore_errors=True)
        raise
    (out / "samples").mkdir(exist_ok=True)
    for _, _, sample, _ in jobs:
        os.replace(staging / sample.entry.file, out / sample.entry.file)
    shutil.rmtree(staging, ignore_errors=True)
    _append_timings(out, [(header, sample) for _, _, sample, header in jobs], headers)
    first = headers[0][1]
    body_model = existing.body_model if existing else first.body_model
    generator = existing.generator if existing else first.generator
    entries = (existing.samples if existing else []) + [sample.entry for _, _, sample, _ in jobs]
    return write_manifest(out, body_model, generator, entries)


def _append_timings(
    out: Path,
    unpacked: list[tuple[PackHeader, PackedSample]],
    headers: list[tuple[Path, PackHeader, int]],
) -> None:
    """Each unpacked sample's generation time, and each failed sample of the
    packs not already logged, appended to `timings.jsonl`."""
    logged = read_timings(out)
    lines = [
        {"id": sample.entry.id, "seconds": sample.seconds}
        for _, sample in unpacked
        if sample.seconds is not None
    ]
    for _, header, _ in headers:
        for sample_id, failure in header.failed.items():
            if sample_id not in logged.failed:
                lines.append(
                    {"id": sample_id, "seconds": failure["seconds"], "failed": failure["failed"]}
                )
    if lines:
        with open(out / "timings.jsonl", "a") as log:
            log.writelines(json.dumps(line) + "\n" for line in lines)
