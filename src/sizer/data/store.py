"""The on-disk dataset format: one `.npz` per sample and a manifest.

```
DIR/
  manifest.json         {"format": "sizer-dataset", "version": 1,
                         "body_model": ..., "generator": {...},
                         "samples": [{"id", "subject", "garments": {class: size},
                                      "split", "file", "sha256", "seed"}, ...]}
  timings.jsonl         one line per generated sample: {"id", "seconds"} and,
                        for a sample whose simulation failed, "failed": why
  samples/<id>.npz      uncompressed; arrays read lazily by key:
      registration (V, 3)   M(β, θ, D): the clothed single-mesh registration
      body (V, 3)           the body under the clothing (with personal detail)
      betas (S,), pose (J, 3), trans (3,)
      garment/<class> (m_g, 3)  each garment in its template's topology
      scan/vertices (N, 3), scan/faces (F, 3)   optional scan-like mesh
      meta                  the sample's manifest entry as JSON
```

Generator v2 writes every position on a grid of `QUANTUM` (0.1 mm,
`on_grid`): far below what the cloth or a scanner resolves, and what lets
a pack (`sizer.data.packing`) store a sample exactly.

Samples are written under a temporary name and renamed, so a killed run
never leaves half a file; the manifest is rebuilt from the sample files
(with their checksums) whenever a generation pass ends.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sizer._atomic import replacing
from sizer.sizes import size_index

logger = logging.getLogger(__name__)

__all__ = [
    "FORMAT",
    "QUANTUM",
    "VERSION",
    "Manifest",
    "Sample",
    "SampleEntry",
    "Timings",
    "from_grid_steps",
    "grid_steps",
    "load_sample",
    "on_grid",
    "open_sample",
    "read_manifest",
    "read_sample",
    "read_timings",
    "sha256",
    "write_manifest",
    "write_sample",
]

FORMAT = "sizer-dataset"
VERSION = 1
SPLITS = ("train", "test")
REQUIRED = ("registration", "body", "betas", "pose", "trans")  # every sample has these
QUANTUM = 1e-4  # m: the grid positions are stored on (generator v2, packs)


def grid_steps(values: NDArray[Any]) -> NDArray[np.int64]:
    """`values` (m) as whole numbers of `QUANTUM` (rounded)."""
    steps: NDArray[np.int64] = np.rint(np.asarray(values, dtype=np.float64) / QUANTUM).astype(
        np.int64
    )
    return steps


def from_grid_steps(steps: NDArray[np.int64], dtype: Any = np.float32) -> NDArray[Any]:
    """Whole numbers of `QUANTUM` as positions (m) of `dtype`."""
    values: NDArray[Any] = (np.asarray(steps, dtype=np.float64) * QUANTUM).astype(dtype)
    return values


def on_grid(values: NDArray[Any]) -> NDArray[Any]:
    """`values` (m) rounded to the nearest multiple of `QUANTUM`, in their
    dtype: what `from_grid_steps(grid_steps(values))` gives back exactly."""
    values = np.asarray(values)
    return from_grid_steps(grid_steps(values), values.dtype)


@dataclass(frozen=True)
class SampleEntry:
    """One sample in the manifest."""

    id: str
    subject: str
    garments: dict[str, str]
    split: str
    file: str
    seed: int
    sha256: str = ""

    def __post_init__(self) -> None:
        for name, size in self.garments.items():
            if not isinstance(size, str):  # the manifest holds labels, not indices
                raise ValueError(
                    f"sample {self.id}: size of {name}: expected a label, got {size!r}"
                )
            size_index(size, f"sample {self.id}: size of {name}")
        if self.split not in SPLITS:
            raise ValueError(f"sample {self.id}: split {self.split!r} is not one of {SPLITS}")
        # The manifest names files inside the dataset only: an absolute path
        # or `..` would read (or, when generating, write) anywhere.
        parts = PurePosixPath(self.file).parts
        if not parts or self.file.startswith(("/", "\\")) or ".." in parts or ":" in self.file:
            raise ValueError(
                f"sample {self.id}: file {self.file!r} is not a relative path inside the dataset"
            )


@dataclass(frozen=True)
class Manifest:
    """Attributes:
    body_model: identifies the body model the samples were made with.
    generator: the generator's settings (version, preset, seed, ...).
    samples: every sample, in id order.
    """

    body_model: str
    generator: dict[str, Any]
    samples: list[SampleEntry] = field(default_factory=list)


def sha256(path: str | os.PathLike[str]) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _atomic_replace(path: Path, write: Any) -> None:
    with replacing(path) as temporary:
        write(temporary)


def write_sample(
    root: str | os.PathLike[str],
    entry: SampleEntry,
    arrays: dict[str, NDArray[Any]],
) -> Path:
    """Write one sample file atomically; returns its path. `arrays` holds
    `registration`, `body`, `betas`, `pose`, `trans`, `garment/<class>` for
    each of `entry.garments`, and optionally `scan/vertices`, `scan/faces`."""
    missing = [key for key in REQUIRED if key not in arrays]
    missing += [f"garment/{name}" for name in entry.garments if f"garment/{name}" not in arrays]
    if missing:
        raise ValueError(f"sample {entry.id}: missing arrays {missing}")
    path = Path(root) / entry.file
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = json.dumps({k: v for k, v in entry.__dict__.items() if k != "sha256"})

    payload: dict[str, Any] = {"meta": np.array(meta), **arrays}

    def write(temporary: Path) -> None:
        # np.savez stamps each member with the current time; a fixed stamp
        # makes the same sample the same bytes (so reruns are checkable).
        with zipfile.ZipFile(temporary, "w", compression=zipfile.ZIP_STORED) as archive:
            for key, value in payload.items():
                member = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                with archive.open(member, "w", force_zip64=True) as handle:
                    np.lib.format.write_array(handle, np.asanyarray(value), allow_pickle=False)

    _atomic_replace(path, write)
    return path


@dataclass(frozen=True, eq=False)
class Sample:
    """One sample, typed: what every reader of the format (the datasets,
    the evaluation, the data card, the demo) takes from it.

    Attributes:
        registration: (V, 3) `M(β, θ, D)`, the clothed single-mesh registration.
        body: (V, 3) the body under the clothing.
        betas: (S,), pose: (J, 3), trans: (3,) its SMPL parameters.
        garments: class -> (m_g, 3) each garment in its template's topology.
        scan: the scan-like mesh (vertices (N, 3), faces (F, 3)), if stored.
        entry: its manifest entry (None for a sample not read from a dataset).
        arrays: every array as stored (raw drapes, stats, ...), by key.
    """

    registration: NDArray[Any]
    body: NDArray[Any]
    betas: NDArray[Any]
    pose: NDArray[Any]
    trans: NDArray[Any]
    garments: dict[str, NDArray[Any]]
    scan: tuple[NDArray[Any], NDArray[Any]] | None
    entry: SampleEntry | None
    arrays: dict[str, NDArray[Any]] = field(repr=False)

    @classmethod
    def from_arrays(
        cls, arrays: dict[str, NDArray[Any]], entry: SampleEntry | None = None
    ) -> Sample:
        """The sample of a file's (or the generator's) arrays; the garments
        are the entry's, or every `garment/<class>` array without one."""
        names = (
            list(entry.garments)
            if entry is not None
            else [key.removeprefix("garment/") for key in arrays if key.startswith("garment/")]
        )
        missing = [key for key in REQUIRED if key not in arrays]
        missing += [f"garment/{name}" for name in names if f"garment/{name}" not in arrays]
        if missing:
            where = f"sample {entry.id}" if entry is not None else "sample"
            raise ValueError(f"{where}: missing arrays {missing}")
        scan = None
        if "scan/vertices" in arrays and "scan/faces" in arrays:
            scan = (arrays["scan/vertices"], arrays["scan/faces"])
        return cls(
            registration=arrays["registration"],
            body=arrays["body"],
            betas=arrays["betas"],
            pose=arrays["pose"],
            trans=arrays["trans"],
            garments={name: arrays[f"garment/{name}"] for name in names},
            scan=scan,
            entry=entry,
            arrays=arrays,
        )


def load_sample(root: str | os.PathLike[str], entry: SampleEntry, verify: bool = True) -> Sample:
    """One sample of a dataset, typed (`read_sample` gives its raw arrays)."""
    return Sample.from_arrays(read_sample(root, entry, verify), entry)


def read_sample(
    root: str | os.PathLike[str],
    entry: SampleEntry,
    verify: bool = True,
    keys: tuple[str, ...] | None = None,
) -> dict[str, NDArray[Any]]:
    """The arrays of one sample, read whole from its `.npz` (`open_sample`);
    with `keys`, only those of them the file has.

    Raises:
        ValueError: the file is missing, truncated or does not match its
            manifest checksum (the message names the file).
    """
    path = Path(root) / entry.file
    if not path.is_file():
        raise ValueError(f"{path}: sample file missing (listed in the manifest)")
    if verify and entry.sha256 and sha256(path) != entry.sha256:
        raise ValueError(f"{path}: checksum mismatch (corrupt or truncated sample file)")
    return open_sample(path, keys)


# What reading a damaged .npz raises: a torn zip, a bad CRC, a torn member.
UNREADABLE = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile)


def open_sample(
    path: str | os.PathLike[str], keys: tuple[str, ...] | None = None
) -> dict[str, NDArray[Any]]:
    """Every array of a sample file (or those of `keys` it has), read now
    (ValueError naming the file when it is truncated or damaged)."""
    try:
        # Our own handle: np.load leaves its file open when the zip is torn.
        with open(path, "rb") as handle, np.load(handle, allow_pickle=False) as archive:
            if keys is None:
                return dict(archive.items())
            return {key: archive[key] for key in keys if key in archive}
    except UNREADABLE as error:
        raise ValueError(
            f"{path}: unreadable sample file ({type(error).__name__}: {error})"
        ) from None


def write_manifest(
    root: str | os.PathLike[str],
    body_model: str,
    generator: dict[str, Any],
    entries: list[SampleEntry],
) -> Manifest:
    """Checksum every sample file and write `manifest.json` atomically."""
    root = Path(root)
    done = []
    for entry in sorted(entries, key=lambda e: e.id):
        path = root / entry.file
        if path.is_file():
            done.append(SampleEntry(**{**entry.__dict__, "sha256": sha256(path)}))
    manifest = Manifest(body_model, generator, done)
    content = {
        "format": FORMAT,
        "version": VERSION,
        "body_model": body_model,
        "generator": generator,
        "samples": [entry.__dict__ for entry in done],
    }
    _atomic_replace(root / "manifest.json", lambda p: p.write_text(json.dumps(content, indent=1)))
    return manifest


def read_manifest(root: str | os.PathLike[str]) -> Manifest:
    """Read `DIR/manifest.json` (ValueError naming the problem if absent or
    malformed)."""
    path = Path(root) / "manifest.json"
    if not path.is_file():
        raise ValueError(
            f"{path}: no manifest (not a sizer dataset, or its generation never finished a pass)"
        )
    try:
        content = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: malformed manifest ({error})") from None
    if content.get("format") != FORMAT or content.get("version") != VERSION:
        raise ValueError(f"{path}: not a {FORMAT} v{VERSION} manifest")
    try:
        samples = [SampleEntry(**sample) for sample in content["samples"]]
        return Manifest(content["body_model"], content["generator"], samples)
    except (KeyError, TypeError) as error:
        raise ValueError(f"{path}: malformed manifest ({error})") from None


@dataclass(frozen=True)
class Timings:
    """The generation log `timings.jsonl` (outside the checksummed samples:
    wall time differs between runs of the same seed).

    Attributes:
        seconds: sample id -> wall time of its latest run (s).
        failed: sample id -> why its simulation failed, for samples whose
            latest run failed (no file was written for them).
    """

    seconds: dict[str, float]
    failed: dict[str, str]


def read_timings(root: str | os.PathLike[str]) -> Timings:
    """Read `DIR/timings.jsonl` (empty when absent). A resumed run may have
    logged a sample more than once: its latest line counts."""
    path = Path(root) / "timings.jsonl"
    seconds: dict[str, float] = {}
    failed: dict[str, str] = {}
    if not path.is_file():
        return Timings(seconds, failed)
    lines = path.read_text(errors="replace").splitlines()
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
            sample, wall = str(record["id"]), float(record["seconds"])
        except (json.JSONDecodeError, TypeError, KeyError, ValueError) as error:
            if number == len(lines):
                # A writer killed mid-line: that sample is simply remade.
                logger.warning("%s:%d: ignoring a torn last line", path, number)
                continue
            raise ValueError(f"{path}:{number}: not a timing record ({error})") from None
        seconds[sample] = wall
        if "failed" in record:
            failed[sample] = str(record["failed"])
        else:
            failed.pop(sample, None)
    return Timings(seconds, failed)
