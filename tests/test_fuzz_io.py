"""Mutated mesh files through `sizer.load_mesh`, in a child process (an
abort must fail the test, not end the run): each case is a ValueError
naming the file, or a mesh equal to what an independent reader written
here makes of the same bytes. `SIZER_FUZZ_CASES` sets the count (`make
fuzz` runs many more); the Rust readers have their own fuzzer
(`fuzz/readers.rs`)."""

from __future__ import annotations

import json
import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

ROOT = Path(__file__).parents[1]
CORPUS = ROOT / "fuzz" / "corpus"
CASES = int(os.environ.get("SIZER_FUZZ_CASES", "1500"))

TOKENS = [b"4294967295", b"-1", b"0", b"nan", b"1e39", b"\r", b"\xef\xbb\xbf", b"\x00", b"//"]
TOKENS += [b"f 1 2 3\n", b"v 1 2 3\n", b"element vertex 99999999\n", b"\xff\xff\xff\xff"]


def mutate(data: bytes, rng: np.random.Generator) -> bytes:
    """One to four random edits of `data`."""
    out = bytearray(data)
    for _ in range(int(rng.integers(1, 5))):
        at = int(rng.integers(0, len(out) + 1))
        match int(rng.integers(0, 6)):
            case 0 if len(out) > at:
                out[at] ^= 1 << int(rng.integers(0, 8))
            case 1:
                out[at:at] = TOKENS[int(rng.integers(0, len(TOKENS)))]
            case 2:
                del out[at : at + int(rng.integers(1, 16))]
            case 3:
                copy = out[at : at + int(rng.integers(1, 32))]
                to = int(rng.integers(0, len(out) + 1))
                out[to:to] = copy
            case 4:
                runs = [m.span() for m in re.finditer(rb"\d+", bytes(out))]
                if runs:
                    start, end = runs[int(rng.integers(0, len(runs)))]
                    out[start:end] = TOKENS[int(rng.integers(0, 4))]
            case _:
                del out[at:]
    return bytes(out)


# --- the independent readers: as lenient as ours or more, never stricter ---


class RefusedError(Exception):
    pass


Reference = tuple[NDArray[np.float32], NDArray[np.int64]]


def _f32(token: bytes) -> np.float32:
    try:
        value = np.float32(float(token))
    except (ValueError, OverflowError):
        raise RefusedError from None
    if not np.isfinite(value):
        raise RefusedError
    return value


def _fan(polygon: list[int], faces: list[list[int]]) -> None:
    if len(polygon) < 3:
        raise RefusedError
    faces.extend([polygon[0], polygon[i], polygon[i + 1]] for i in range(1, len(polygon) - 1))


def reference_obj(data: bytes) -> Reference:
    data = data.removeprefix(b"\xef\xbb\xbf").replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    vertices: list[list[np.float32]] = []
    faces: list[list[int]] = []
    for line in data.split(b"\n"):
        words = [w for w in re.split(rb"[ \t]+", line) if w]
        if not words:
            continue
        if words[0] == b"v":
            if len(words) < 4:
                raise RefusedError
            vertices.append([_f32(w) for w in words[1:4]])
        elif words[0] == b"f":
            polygon = []
            for corner in words[1:]:
                try:
                    raw = int(corner.split(b"/")[0])
                except ValueError:
                    raise RefusedError from None
                polygon.append(raw - 1 if raw > 0 else len(vertices) + raw)
            _fan(polygon, faces)
    return _checked(vertices, faces)


def _checked(vertices: list[list[np.float32]], faces: list[list[int]]) -> Reference:
    if not vertices or any(not 0 <= i < len(vertices) for face in faces for i in face):
        raise RefusedError
    return np.array(vertices, np.float32), np.array(faces, np.int64).reshape(-1, 3)


PLY_TYPES = {
    "char": "b", "int8": "b", "uchar": "B", "uint8": "B", "short": "h", "int16": "h",
    "ushort": "H", "uint16": "H", "int": "i", "int32": "i", "uint": "I", "uint32": "I",
    "float": "f", "float32": "f", "double": "d", "float64": "d",
}  # fmt: skip


def reference_ply(data: bytes) -> Reference:
    data = data.removeprefix(b"\xef\xbb\xbf")
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise RefusedError
    body = data[data.index(b"\n", end) + 1 :] if b"\n" in data[end:] else b""
    binary: bool | None = None
    elements: list[tuple[str, int, list[list[str]]]] = []
    for line in data[:end].decode("latin1").split("\n"):
        words = line.split()
        if words[:2] == ["format", "ascii"]:
            binary = False
        elif words[:2] == ["format", "binary_little_endian"]:
            binary = True
        elif words[:1] == ["element"] and len(words) == 3 and words[2].isdigit():
            elements.append((words[1], int(words[2]), []))
        elif words[:1] == ["property"] and elements:
            elements[-1][2].append(words[1:])
    if binary is None:
        raise RefusedError
    values = iter(body.split()) if not binary else None
    offset = 0

    def read(kind: str) -> float:
        nonlocal offset
        if kind not in PLY_TYPES:
            raise RefusedError
        if values is not None:
            token = next(values, None)
            if token is None:
                raise RefusedError
            try:
                return float(token)
            except ValueError:
                raise RefusedError from None
        size = struct.calcsize("<" + PLY_TYPES[kind])
        if offset + size > len(body):
            raise RefusedError
        (value,) = struct.unpack_from("<" + PLY_TYPES[kind], body, offset)
        offset += size
        return float(value)

    vertices: list[list[np.float32]] = []
    faces: list[list[int]] = []
    for name, count, properties in elements:
        for _ in range(count):
            row: dict[str, float] = {}
            for prop in properties:
                if prop[0] == "list" and len(prop) == 4:
                    items = [read(prop[2]) for _ in range(int(read(prop[1])))]
                    if name == "face" and prop[3] in ("vertex_indices", "vertex_index"):
                        _fan([int(i) for i in items], faces)
                elif len(prop) == 2:
                    row[prop[1]] = read(prop[0])
            if name == "vertex":
                try:
                    vertices.append([_f32(str(row[axis]).encode()) for axis in "xyz"])
                except KeyError:
                    raise RefusedError from None
    return _checked(vertices, faces)


CHILD = """
import json, sys
import numpy as np
from sizer.io import load_mesh
with open(sys.argv[1]) as listing, open(sys.argv[2], "w") as results:
    for path in listing.read().split():
        results.write(json.dumps({"path": path, "outcome": "started"}) + "\\n")
        results.flush()
        try:
            mesh = load_mesh(path)
        except ValueError as error:
            record = {"outcome": "refused", "message": str(error)}
        except Exception as error:
            record = {"outcome": type(error).__name__, "message": str(error)}
        else:
            np.savez(path + ".npz", vertices=mesh.vertices, faces=mesh.faces)
            record = {"outcome": "parsed"}
        results.write(json.dumps({"path": path, **record}) + "\\n")
        results.flush()
"""


def test_mutated_files_are_refused_by_name_or_read_as_the_reference_reads_them(
    tmp_path: Path,
) -> None:
    rng = np.random.default_rng(int(os.environ.get("SIZER_FUZZ_SEED", "0")))
    seeds = sorted(CORPUS.iterdir())
    assert len(seeds) >= 6
    paths = []
    for case in range(CASES):
        seed = seeds[case % len(seeds)]
        path = tmp_path / f"case{case}{seed.suffix}"
        path.write_bytes(mutate(seed.read_bytes(), rng))
        paths.append(path)
    listing, results = tmp_path / "cases.txt", tmp_path / "results.jsonl"
    listing.write_text("\n".join(map(str, paths)))
    child = subprocess.run(
        [sys.executable, "-c", CHILD, str(listing), str(results)],
        capture_output=True,
        text=True,
        check=False,
    )
    records = [json.loads(line) for line in results.read_text().splitlines()]
    last = records[-1] if records else {}
    assert child.returncode == 0, (
        f"the reader crashed on {last.get('path')}: {child.stderr[-2000:]}"
    )
    outcomes = {r["path"]: r for r in records if r["outcome"] != "started"}
    assert len(outcomes) == CASES
    counts = {"parsed": 0, "refused": 0}
    for path in paths:
        record = outcomes[str(path)]
        data = path.read_bytes()
        if record["outcome"] == "refused":
            assert record["message"].startswith(str(path)), record
            counts["refused"] += 1
            continue
        assert record["outcome"] == "parsed", record
        counts["parsed"] += 1
        reader = reference_obj if path.suffix == ".obj" else reference_ply
        try:
            vertices, faces = reader(data)
        except RefusedError:
            raise AssertionError(
                f"{path}: read, but the reference reader refuses {data!r}"
            ) from None
        with np.load(f"{path}.npz") as ours:
            np.testing.assert_allclose(ours["vertices"], vertices, rtol=1e-7, err_msg=str(data))
            np.testing.assert_array_equal(ours["faces"], faces, err_msg=str(data))
    # Both kinds of outcome occur, or the mutations test nothing.
    assert counts["parsed"] > CASES // 20, counts
    assert counts["refused"] > CASES // 20, counts
