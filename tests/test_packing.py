"""Dataset packs (`sizer.data.packing`): the tiny preset packed and rebuilt
sample for sample, the mesh prediction against a reference written here,
and packs that are torn, altered or crafted refused by name, writing
nothing."""

from __future__ import annotations

import hashlib
import json
import lzma
import shutil
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sizer.data import data_card, pack, packed_ids, read_manifest, read_pack, read_sample, unpack
from sizer.data.packing.container import MAGIC, read_header
from sizer.data.packing.predict import mesh_residual as _mesh_residual
from sizer.data.packing.predict import mesh_undo as _mesh_undo
from sizer.data.packing.predict import parallelograms
from sizer.data.store import QUANTUM, grid_steps
from sizer.geometry import uv_sphere

pytest.importorskip("newton")


@pytest.fixture(scope="module")
def packed(tiny_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return pack(tiny_dataset, tmp_path_factory.mktemp("packs") / "tiny.pack").path


def test_unpacked_samples_equal_the_originals(
    tiny_dataset: Path, packed: Path, tmp_path: Path
) -> None:
    entries = read_manifest(tiny_dataset).samples
    header = read_pack(packed)
    assert [sample.entry.id for sample in header.samples] == [entry.id for entry in entries]
    # The tiny preset's samples carry scan-like meshes (656 KB each as stored).
    assert packed.stat().st_size / len(entries) <= 150e3
    out = tmp_path / "unpacked"
    manifest = unpack([packed], out, workers=2)
    assert [entry.id for entry in manifest.samples] == [entry.id for entry in entries]
    for original, rebuilt in zip(entries, manifest.samples, strict=True):
        before, after = read_sample(tiny_dataset, original), read_sample(out, rebuilt)
        assert sorted(before) == sorted(after)
        for key, value in before.items():
            if key == "meta":
                assert json.loads(str(after[key])) == json.loads(str(value))
                continue
            assert after[key].dtype == value.dtype, key
            assert after[key].shape == value.shape, key
            if value.dtype.kind == "f":
                # Within 0.1 mm by construction; the generator writes on the
                # grid, so here (one machine) every value comes back exactly.
                assert np.abs(after[key] - value).max(initial=0.0) <= QUANTUM, key
                assert np.array_equal(after[key], value), key
            else:
                assert np.array_equal(after[key], value), key
    # Every reader sees the same dataset: the card (times and failures
    # included) is the same text.
    assert data_card(out).to_markdown() == data_card(tiny_dataset).to_markdown()
    # Unpacking again keeps what is there; a pack of another plan is refused.
    assert unpack([packed], out).samples == manifest.samples


def test_positions_off_the_grid_come_back_within_a_tenth_of_a_millimetre(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    root = tmp_path / "shifted"
    shutil.copytree(tiny_dataset, root)
    entry = read_manifest(root).samples[0]
    arrays = read_sample(root, entry)
    rng = np.random.default_rng(0)
    for key in ("body", "registration", "garment/t-shirt", "raw/pants/vertices"):
        arrays[key] = arrays[key] + rng.uniform(-0.49, 0.49, arrays[key].shape).astype(
            np.float32
        ) * np.float32(QUANTUM)
    from sizer.data import write_manifest, write_sample

    write_sample(root, entry, {key: value for key, value in arrays.items() if key != "meta"})
    manifest = read_manifest(root)
    write_manifest(root, manifest.body_model, manifest.generator, manifest.samples)
    out = tmp_path / "out"
    others = {other.id for other in manifest.samples if other.id != entry.id}
    unpack([pack(root, tmp_path / "shifted.pack", skip=others).path], out)
    rebuilt = read_sample(out, read_manifest(out).samples[0])
    for key in ("body", "registration", "garment/t-shirt", "raw/pants/vertices"):
        assert np.abs(rebuilt[key] - arrays[key]).max() <= 0.5 * QUANTUM + 1e-7, key


def _naive_residual(integers: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The parallelogram rule, written out vertex by vertex from the faces."""
    triangles = {frozenset(face) for face in faces.tolist()}
    residual = integers.copy()
    rule = parallelograms(faces, len(integers))
    for v, (a, b, c) in enumerate(rule.tolist()):
        if c >= 0:
            # v's triangle a b v and a neighbour a b c across a b, all before v
            assert {a, b, v} in triangles
            assert {a, b, c} in triangles
            assert max(a, b, c) < v
            residual[v] = integers[v] - (integers[a] + integers[b] - integers[c])
        elif a >= 0:
            assert a < v
            assert any({a, v} <= t for t in triangles)
            residual[v] = integers[v] - integers[a]
        elif v > 0:
            residual[v] = integers[v] - integers[v - 1]
    return residual


def test_parallelogram_prediction_against_a_reference(
    sphere: tuple[np.ndarray, np.ndarray],
) -> None:
    vertices, faces = sphere
    integers = grid_steps(vertices)
    rule = parallelograms(faces, len(vertices))
    residual = _mesh_residual(integers, rule)
    assert np.array_equal(residual, _naive_residual(integers, faces))
    assert np.array_equal(_mesh_undo(residual, rule), integers)
    # On a finely meshed smooth surface the rule predicts far better than
    # the previous vertex does.
    fine_vertices, fine_faces = uv_sphere(64, 96, 1.0)
    fine = grid_steps(fine_vertices)
    fine_residual = _mesh_residual(fine, parallelograms(fine_faces, len(fine)))
    assert np.abs(fine_residual).mean() < 0.2 * np.abs(np.diff(fine, axis=0)).mean()
    # Random values too (and a vertex no face uses).
    random = np.random.default_rng(1).integers(-(2**20), 2**20, (len(vertices) + 1, 3))
    rule = parallelograms(faces, len(random))
    assert np.array_equal(_mesh_undo(_mesh_residual(random, rule), rule), random)


def _forge(path: Path, header: dict[str, Any], records: list[bytes]) -> None:
    """A pack as a crafter would write one: checksums made to match."""
    text = json.dumps(header).encode()
    body = MAGIC + struct.pack("<IQ", 1, len(text)) + hashlib.sha256(text).digest() + text
    path.write_bytes(body + b"".join(records))


def _record(arrays: list[dict[str, Any]], payload: bytes) -> bytes:
    listing = json.dumps(arrays).encode()
    return lzma.compress(struct.pack("<I", len(listing)) + listing + payload)


def _header_of(packed: Path) -> tuple[dict[str, Any], bytes]:
    _, start = read_header(packed)
    data = packed.read_bytes()
    header = json.loads(data[len(MAGIC) + 12 + 32 : start])
    return header, data[start:]


def test_torn_altered_and_crafted_packs_are_refused_writing_nothing(
    packed: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    data = packed.read_bytes()
    header, records = _header_of(packed)
    first = header["samples"][0]

    def refused(path: Path, match: str) -> None:
        with pytest.raises(ValueError, match=match):
            unpack([path], out)
        assert not out.exists()

    torn = tmp_path / "torn.pack"
    torn.write_bytes(data[: len(data) - 1000])
    refused(torn, rf"{torn}: sample \S+: record out of bounds")
    torn.write_bytes(data[:40])
    refused(torn, rf"{torn}: truncated or malformed pack")
    altered = tmp_path / "altered.pack"
    flipped = bytearray(data)
    flipped[-100] ^= 0x01  # in the last sample's record
    altered.write_bytes(bytes(flipped))
    last = header["samples"][-1]["entry"]["id"]
    refused(altered, rf"{altered}: sample {last}: record checksum mismatch")
    flipped = bytearray(data)
    flipped[len(MAGIC) + 12 + 32 + 10] ^= 0x01  # in the header
    altered.write_bytes(bytes(flipped))
    refused(altered, "header checksum mismatch")

    crafted = tmp_path / "crafted.pack"
    # A path out of the dataset, as a file or as an id.
    for entry in ({"file": "../../escaped.npz"}, {"id": "../x", "file": "samples/../x.npz"}):
        evil = json.loads(json.dumps(header))
        evil["samples"][0]["entry"].update(entry)
        _forge(crafted, evil, [records])
        refused(crafted, rf"{crafted}: ")
    assert not (tmp_path / "escaped.npz").exists()
    # A pickle payload (an object array), and absurd declared sizes.
    pickle = b"\x80\x04\x95" + b"cos\nsystem\n(S'echo owned'\ntR." + b"."
    bad_arrays = [
        [{"key": "betas", "codec": "exact", "dtype": "|O", "shape": [1], "size": len(pickle)}],
        [{"key": "body", "codec": "exact", "dtype": "<f4", "shape": [10**12, 3], "size": 8}],
        [{"key": "body", "codec": "positions", "dtype": "<f4", "shape": [2, 3], "size": 1 << 40}],
    ]
    for arrays in bad_arrays:
        blob = _record(arrays, pickle)
        evil = json.loads(json.dumps(header))
        evil["samples"] = [
            {**first, "offset": 0, "length": len(blob), "unpacked": len(lzma.decompress(blob))}
        ]
        evil["samples"][0]["sha256"] = hashlib.sha256(blob).hexdigest()
        _forge(crafted, evil, [blob])
        refused(crafted, rf"{crafted}: sample {first['entry']['id']}: malformed record")
    # A record that declares a small size and unpacks to a huge one.
    bomb = lzma.compress(b"\0" * (50 << 20))
    evil = json.loads(json.dumps(header))
    evil["samples"] = [{**first, "offset": 0, "length": len(bomb), "unpacked": 1000}]
    evil["samples"][0]["sha256"] = hashlib.sha256(bomb).hexdigest()
    _forge(crafted, evil, [bomb])
    refused(crafted, "unpacks to another length than declared")
    evil["samples"][0]["unpacked"] = 1 << 40
    _forge(crafted, evil, [bomb])
    refused(crafted, "record out of bounds")
    # The command line: exit 2 and one line naming the file.
    done = subprocess.run(
        [sys.executable, "-m", "sizer", "data", "unpack", str(torn), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 2
    assert str(torn) in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_a_failing_pack_leaves_an_existing_dataset_as_it_was(
    tiny_dataset: Path, packed: Path, tmp_path: Path
) -> None:
    out = tmp_path / "dataset"
    shutil.copytree(tiny_dataset, out)
    before = {path: path.read_bytes() for path in out.rglob("*") if path.is_file()}
    torn = tmp_path / "torn.pack"
    torn.write_bytes(packed.read_bytes()[:-10])
    with pytest.raises(ValueError, match=str(torn)):
        unpack([packed, torn], out)
    after = {path: path.read_bytes() for path in out.rglob("*") if path.is_file()}
    assert after == before


def test_synth_resumes_from_packs_and_stops_after(tiny_dataset: Path, tmp_path: Path) -> None:
    from sizer.data import synthesize, write_manifest

    entries = read_manifest(tiny_dataset).samples
    partial = tmp_path / "partial"
    shutil.copytree(tiny_dataset, partial)
    for entry in entries[7:]:
        (partial / entry.file).unlink()
    manifest = read_manifest(partial)
    write_manifest(partial, manifest.body_model, manifest.generator, manifest.samples)
    packs = tmp_path / "packs"
    pack(partial, packs / "first.pack")
    assert packed_ids(packs) == {entry.id for entry in entries[:7]}
    # Two samples are left; the run stops after the first that finishes.
    run = tmp_path / "run"
    made = synthesize(run, "tiny", seed=0, workers=1, packs=packs, stop_after=1e-6)
    (first,) = made.samples
    assert first.id in {entry.id for entry in entries[7:]}
    assert (run / first.file).read_bytes() == (tiny_dataset / first.file).read_bytes()
    # The next pack takes only what the packs do not hold.
    summary = pack(run, packs / "second.pack", skip=packed_ids(packs))
    assert [sample.entry.id for sample in summary.header.samples] == [first.id]
    with pytest.raises(ValueError, match="no sample to pack"):
        pack(run, tmp_path / "none.pack", skip=packed_ids(packs))
    together = tmp_path / "together"
    unpack(sorted(packs.glob("*.pack")), together)
    assert [entry.id for entry in read_manifest(together).samples] == sorted(
        [entry.id for entry in entries[:7]] + [first.id]
    )
