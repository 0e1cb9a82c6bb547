"""The pack file: a checksummed header and one compressed record per
sample, read so that nothing a stranger's file declares is trusted.

```
b"SIZERPACK\\n"            magic (10 bytes)
u32                       format version (1)
u64                       header length (bytes)
32 bytes                  SHA-256 of the header
header                    JSON, UTF-8: see `PackHeader`
records                   one per sample, at the offsets the header gives:
                          lzma(u32 length, JSON list of ArrayRecord, payload)
```

Every declared size is bounded and checked against the file before it is
used: the header's length, each record's offset, length and unpacked
length, each array's shape and payload; each record's SHA-256 is checked
before it is decompressed, and decompression stops at the declared
length. Sample ids are plain names and files are `samples/<id>.npz`, so
no header can name a path outside the dataset. No pickle anywhere: arrays
are raw bytes of a whitelisted dtype.
"""

from __future__ import annotations

import hashlib
import json
import lzma
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

from sizer.data.packing.codecs import DTYPES, MAX_ELEMENTS, ArrayRecord
from sizer.data.store import SampleEntry

__all__ = [
    "FORMAT",
    "MAGIC",
    "VERSION",
    "PackHeader",
    "PackedSample",
    "read_header",
    "read_record",
    "write_pack",
]

MAGIC = b"SIZERPACK\n"
VERSION = 1
FORMAT = "sizer-pack"
_PREFIX = struct.Struct("<IQ")
_START = len(MAGIC) + _PREFIX.size + 32
MAX_HEADER = 64 << 20  # bytes
MAX_RECORD = 256 << 20  # bytes, packed or unpacked
SAMPLE_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,199}$")
ARRAY_KEY = re.compile(r"^[a-z0-9_-]+(/[a-z0-9_-]+){0,2}$")


@dataclass(frozen=True)
class PackedSample:
    """One sample in a pack: its manifest entry, where its record lies,
    the record's SHA-256 and unpacked length, and its generation time."""

    entry: SampleEntry
    offset: int
    length: int
    sha256: str
    unpacked: int
    seconds: float | None = None


@dataclass(frozen=True)
class PackHeader:
    """Attributes:
    body_model, generator: the dataset's manifest fields (the generator's
        version, preset, seed and settings).
    source: where the samples came from (sizer version, generator commit).
    templates: class -> fingerprint of the template `garment/<class>` was
        predicted from.
    samples: the samples packed; failed: id -> why the generator left it
        out, with its `seconds`, for samples whose simulation failed.
    """

    body_model: str
    generator: dict[str, Any]
    source: dict[str, Any]
    templates: dict[str, str]
    samples: list[PackedSample] = field(default_factory=list)
    failed: dict[str, dict[str, Any]] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "body_model": self.body_model,
            "generator": self.generator,
            "source": self.source,
            "templates": self.templates,
            "samples": [
                {
                    "entry": {k: v for k, v in sample.entry.__dict__.items() if k != "sha256"},
                    "offset": sample.offset,
                    "length": sample.length,
                    "sha256": sample.sha256,
                    "unpacked": sample.unpacked,
                    "seconds": sample.seconds,
                }
                for sample in self.samples
            ],
            "failed": self.failed,
        }


def _record_bytes(records: list[ArrayRecord], payload: bytes) -> bytes:
    listing = json.dumps([record.to_json() for record in records]).encode()
    return struct.pack("<I", len(listing)) + listing + payload


def write_pack(
    handle: BinaryIO,
    header: PackHeader,
    records: list[tuple[SampleEntry, float | None, list[ArrayRecord], bytes]],
) -> PackHeader:
    """Write a pack of the samples' coded arrays to `handle` (opened for
    writing at its start); returns the header written."""
    blobs = []
    for entry, seconds, arrays, payload in records:
        raw = _record_bytes(arrays, payload)
        blobs.append((entry, seconds, lzma.compress(raw, preset=9 | lzma.PRESET_EXTREME), len(raw)))
    # Offsets count from the end of the header, so the header can be sized
    # before it is written.
    samples, offset = [], 0
    for entry, seconds, blob, unpacked in blobs:
        digest = hashlib.sha256(blob).hexdigest()
        samples.append(PackedSample(entry, offset, len(blob), digest, unpacked, seconds))
        offset += len(blob)
    written = PackHeader(
        header.body_model,
        header.generator,
        header.source,
        header.templates,
        samples,
        header.failed,
    )
    text = json.dumps(written.to_json(), sort_keys=True).encode()
    handle.write(MAGIC + _PREFIX.pack(VERSION, len(text)) + hashlib.sha256(text).digest() + text)
    for _, _, blob, _ in blobs:
        handle.write(blob)
    return written


def _fail(path: Path, what: str) -> ValueError:
    return ValueError(f"{path}: {what}")


def _expect(condition: bool, path: Path, what: str) -> None:
    if not condition:
        raise _fail(path, what)


def _integer(value: Any, low: int, high: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


def read_header(path: str | Path) -> tuple[PackHeader, int]:
    """The validated header of the pack at `path` and where its records
    start (ValueError naming the file for anything torn or malformed)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such pack")
    size = path.stat().st_size
    with open(path, "rb") as handle:
        start = handle.read(_START)
        _expect(
            bool(start) and start[: len(MAGIC)] == MAGIC[: len(start)], path, "not a sizer pack"
        )
        _expect(len(start) == _START, path, f"truncated or malformed pack ({size} bytes)")
        version, length = _PREFIX.unpack_from(start, len(MAGIC))
        _expect(version == VERSION, path, f"pack format version {version}, expected {VERSION}")
        _expect(
            length <= MAX_HEADER and _START + length <= size,
            path,
            f"truncated or malformed pack (header of {length} bytes in a {size}-byte file)",
        )
        text = handle.read(length)
    _expect(
        hashlib.sha256(text).digest() == start[-32:], path, "header checksum mismatch (altered)"
    )
    try:
        content = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise _fail(path, f"malformed header ({error})") from None
    header = _parse_header(path, content, size - _START - length)
    return header, _START + length


def _parse_header(path: Path, content: Any, records_size: int) -> PackHeader:
    _expect(isinstance(content, dict), path, "malformed header (not an object)")
    _expect(content.get("format") == FORMAT, path, "malformed header (not a sizer pack)")
    for key, kind in (
        ("body_model", str),
        ("generator", dict),
        ("source", dict),
        ("templates", dict),
        ("samples", list),
        ("failed", dict),
    ):
        _expect(isinstance(content.get(key), kind), path, f"malformed header ({key!r})")
    samples, end, seen = [], 0, set()
    for number, item in enumerate(content["samples"]):
        where = f"sample {number}"
        _expect(isinstance(item, dict), path, f"malformed header ({where})")
        try:
            entry = SampleEntry(**item["entry"])
        except (KeyError, TypeError, ValueError) as error:
            raise _fail(path, f"malformed header ({where}: {error})") from None
        where = f"sample {entry.id}"
        _expect(
            bool(SAMPLE_ID.match(entry.id)) and entry.file == f"samples/{entry.id}.npz",
            path,
            f"{where}: not a plain sample name and file",
        )
        _expect(entry.id not in seen, path, f"{where}: listed twice")
        seen.add(entry.id)
        offset, length, unpacked = item.get("offset"), item.get("length"), item.get("unpacked")
        _expect(
            _integer(offset, end, records_size)
            and _integer(length, 1, MAX_RECORD)
            and _integer(unpacked, 4, MAX_RECORD)
            and offset + length <= records_size,
            path,
            f"{where}: record out of bounds (truncated or altered pack)",
        )
        end = offset + length
        digest, seconds = item.get("sha256"), item.get("seconds")
        _expect(
            isinstance(digest, str) and bool(re.fullmatch(r"[0-9a-f]{64}", digest)),
            path,
            f"{where}: malformed checksum",
        )
        _expect(seconds is None or isinstance(seconds, int | float), path, f"{where}: bad seconds")
        samples.append(PackedSample(entry, offset, length, digest, unpacked, seconds))
    for sample_id, failure in content["failed"].items():
        _expect(
            bool(SAMPLE_ID.match(sample_id))
            and isinstance(failure, dict)
            and isinstance(failure.get("failed"), str)
            and isinstance(failure.get("seconds"), int | float),
            path,
            f"malformed header (failed sample {sample_id!r})",
        )
    return PackHeader(
        content["body_model"],
        content["generator"],
        content["source"],
        {str(k): str(v) for k, v in content["templates"].items()},
        samples,
        content["failed"],
    )


def read_record(
    path: Path, handle: BinaryIO, records_start: int, sample: PackedSample
) -> tuple[list[ArrayRecord], bytes]:
    """One sample's array records and payload, checked (its checksum, its
    unpacked length, every declared shape against the payload)."""
    where = f"sample {sample.entry.id}"
    handle.seek(records_start + sample.offset)
    blob = handle.read(sample.length)
    _expect(len(blob) == sample.length, path, f"{where}: truncated record")
    _expect(
        hashlib.sha256(blob).hexdigest() == sample.sha256,
        path,
        f"{where}: record checksum mismatch (altered or damaged)",
    )
    decompressor = lzma.LZMADecompressor(format=lzma.FORMAT_XZ)
    try:
        raw = decompressor.decompress(blob, max_length=sample.unpacked + 1)
    except lzma.LZMAError as error:
        raise _fail(path, f"{where}: undecodable record ({error})") from None
    _expect(
        len(raw) == sample.unpacked and decompressor.eof,
        path,
        f"{where}: record unpacks to another length than declared",
    )
    (listing_length,) = struct.unpack_from("<I", raw)
    _expect(4 + listing_length <= len(raw), path, f"{where}: malformed record")
    try:
        listing = json.loads(raw[4 : 4 + listing_length])
        records = [_array_record(item) for item in listing]
    except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError, ValueError) as error:
        raise _fail(path, f"{where}: malformed record ({error})") from None
    payload = raw[4 + listing_length :]
    _expect(
        sum(record.size for record in records) == len(payload),
        path,
        f"{where}: record payload of another length than its arrays declare",
    )
    keys = [record.key for record in records]
    _expect(len(keys) == len(set(keys)), path, f"{where}: an array listed twice")
    return records, payload


_CODECS = ("text", "exact", "columns", "positions", "sewn-faces", "scan")
_BYTES = {"positions": 4, "columns": 4}


def _array_record(item: Any) -> ArrayRecord:
    if not isinstance(item, dict):
        raise ValueError("an array record is not an object")
    key, codec, dtype, shape = item["key"], item["codec"], item["dtype"], item["shape"]
    size, params = item["size"], item.get("params", {})
    if not (isinstance(key, str) and ARRAY_KEY.match(key)):
        raise ValueError(f"array key {key!r}")
    if codec not in _CODECS or not isinstance(params, dict):
        raise ValueError(f"array {key!r}: codec {codec!r}")
    if not (
        isinstance(shape, list)
        and len(shape) <= 3
        and all(_integer(n, 0, MAX_ELEMENTS) for n in shape)
    ):
        raise ValueError(f"array {key!r}: shape {shape!r}")
    count = 1
    for n in shape:
        count *= n
    if count > MAX_ELEMENTS or not _integer(size, 0, MAX_RECORD):
        raise ValueError(f"array {key!r}: declared size out of bounds")
    if codec in ("exact", "columns", "positions", "sewn-faces") and dtype not in DTYPES:
        raise ValueError(f"array {key!r}: dtype {dtype!r}")
    if codec == "exact" and size != count * int(dtype[-1]):
        raise ValueError(f"array {key!r}: {size} bytes for shape {shape}")
    if codec in _BYTES and size != count * _BYTES[codec]:
        raise ValueError(f"array {key!r}: {size} bytes for shape {shape}")
    if codec == "positions" and (
        len(shape) != 2 or shape[1] != 3 or not isinstance(params.get("sums"), list)
    ):
        raise ValueError(f"array {key!r}: positions of shape {shape}")
    if codec in ("sewn-faces", "scan") and size != 0:
        raise ValueError(f"array {key!r}: a rebuilt array with a payload")
    return ArrayRecord(key, codec, dtype, tuple(shape), size, params)
