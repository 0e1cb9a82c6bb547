"""The dataset format, its torch datasets, and the SIZER file readers, on
small files written here."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from sizer import data
from sizer.data import SampleEntry, SizePairs, SizerDataset, write_manifest, write_sample
from sizer.geometry import uv_sphere
from sizer.io import save_mesh
from sizer.sizes import SIZES

V, M_UPPER, M_LOWER = 40, 12, 9


def fake_arrays(rng: np.random.Generator, garments: dict[str, str]) -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {
        "registration": rng.normal(size=(V, 3)).astype(np.float32),
        "body": rng.normal(size=(V, 3)).astype(np.float32),
        "betas": rng.normal(size=20),
        "pose": rng.normal(size=(24, 3)) * 0.1,
        "trans": rng.normal(size=3),
    }
    for name, size in garments.items():
        count = M_UPPER if name == "t-shirt" else M_LOWER
        arrays[f"garment/{name}"] = (rng.normal(size=(count, 3)) * (1 + SIZES.index(size))).astype(
            np.float32
        )
    return arrays


def make_dataset(root: Path) -> list[SampleEntry]:
    """Three subjects: s0 in t-shirt S/M/L with shorts M, s1 in t-shirt M/XL,
    s2 (test) in t-shirt M with shorts L."""
    rng = np.random.default_rng(0)
    plan = [
        ("s0", "S", "M", "train"),
        ("s0", "M", "M", "train"),
        ("s0", "L", "M", "train"),
        ("s1", "M", None, "train"),
        ("s1", "XL", None, "train"),
        ("s2", "M", "L", "test"),
    ]
    entries = []
    for seed, (subject, upper, lower, split) in enumerate(plan):
        garments = {"t-shirt": upper} | ({"shorts": lower} if lower else {})
        entry = SampleEntry(
            id=f"{subject}_{upper}",
            subject=subject,
            garments=garments,
            split=split,
            file=f"samples/{subject}_{upper}.npz",
            seed=seed,
        )
        write_sample(root, entry, fake_arrays(rng, garments))
        entries.append(entry)
    write_manifest(root, "test-body", {"version": "test", "seed": 0}, entries)
    return entries


@pytest.fixture
def dataset_root(tmp_path: Path) -> Path:
    make_dataset(tmp_path)
    return tmp_path


def test_dataset_items_and_filters(dataset_root: Path) -> None:
    everything = SizerDataset(dataset_root)
    assert len(everything) == 6
    assert [e.id for e in everything.entries] == sorted(e.id for e in everything.entries)
    item = everything[[e.id for e in everything.entries].index("s0_S")]
    assert item["registration"].shape == (V, 3)
    assert item["registration"].dtype == torch.float32
    assert item["body"].shape == (V, 3)
    assert item["betas"].shape == (20,)
    assert item["pose"].shape == (24, 3)
    assert item["trans"].shape == (3,)
    assert set(item["garments"]) == {"t-shirt", "shorts"}
    assert item["garments"]["t-shirt"].shape == (M_UPPER, 3)
    assert item["sizes"] == {"t-shirt": "S", "shorts": "M"}
    assert item["subject"] == "s0"
    assert "scan" not in item
    assert len(SizerDataset(dataset_root, split="test")) == 1
    assert len(SizerDataset(dataset_root, garment_class="shorts")) == 4
    assert len(SizerDataset(dataset_root, garment_class="t-shirt", size="M")) == 3
    assert len(SizerDataset(dataset_root, size="L")) == 2  # s0 t-shirt L, s2 shorts L
    assert len(SizerDataset(dataset_root, garment_class="skirt")) == 0
    loader = torch.utils.data.DataLoader(
        SizerDataset(dataset_root, garment_class="shorts"), batch_size=2
    )
    batch = next(iter(loader))
    assert batch["garments"]["shorts"].shape == (2, M_LOWER, 3)


def test_size_pairs_are_every_ordered_pair_of_one_subject(dataset_root: Path) -> None:
    pairs = SizePairs(dataset_root, "t-shirt", split="train")
    # s0: S, M, L -> 6 ordered pairs; s1: M, XL -> 2.
    assert len(pairs) == 8
    seen = {
        (pairs[i]["subject"], pairs[i]["size_in"], pairs[i]["size_out"]) for i in range(len(pairs))
    }
    assert ("s0", 0, 2) in seen
    assert ("s1", 3, 1) in seen
    item = pairs[0]
    assert item["garment_in"].shape == item["garment_out"].shape == (M_UPPER, 3)
    assert item["size_in"] != item["size_out"]
    assert len(SizePairs(dataset_root, "shorts")) == 0  # s0's shorts are all M


def test_sample_round_trip_is_exact(tmp_path: Path) -> None:
    entries = make_dataset(tmp_path)
    first = next(e for e in data.read_manifest(tmp_path).samples if e.id == entries[0].id)
    arrays = data.read_sample(tmp_path, first)
    expected = fake_arrays(np.random.default_rng(0), entries[0].garments)
    np.testing.assert_array_equal(arrays["registration"], expected["registration"])
    np.testing.assert_array_equal(arrays["garment/t-shirt"], expected["garment/t-shirt"])


def test_a_typed_sample_holds_what_the_file_holds(tmp_path: Path) -> None:
    entries = make_dataset(tmp_path)
    entry = next(e for e in data.read_manifest(tmp_path).samples if e.id == entries[0].id)
    sample = data.load_sample(tmp_path, entry)
    arrays = data.read_sample(tmp_path, entry)
    assert sample.entry == entry
    assert set(sample.garments) == set(entry.garments)
    for name in ("registration", "body", "betas", "pose", "trans"):
        np.testing.assert_array_equal(getattr(sample, name), arrays[name])
    for name, garment in sample.garments.items():
        np.testing.assert_array_equal(garment, arrays[f"garment/{name}"])
    # Without an entry (the generator's arrays), the garments are the
    # arrays' own; a missing array is named.
    loose = data.Sample.from_arrays(arrays)
    assert set(loose.garments) == set(entry.garments)
    assert loose.scan is None
    del arrays["pose"]
    with pytest.raises(ValueError, match=r"missing arrays \['pose'\]"):
        data.Sample.from_arrays(arrays)


def test_corrupt_truncated_or_missing_files_are_named(dataset_root: Path) -> None:
    target = dataset_root / "samples" / "s0_M.npz"
    raw = bytearray(target.read_bytes())
    raw[-100] ^= 0xFF
    target.write_bytes(bytes(raw))
    dataset = SizerDataset(dataset_root)
    index = {e.id: i for i, e in enumerate(dataset.entries)}
    with pytest.raises(ValueError, match=r"s0_M\.npz: checksum mismatch"):
        dataset[index["s0_M"]]
    (dataset_root / "samples" / "s1_M.npz").write_bytes(b"PK")  # truncated
    with pytest.raises(ValueError, match=r"s1_M\.npz: checksum mismatch"):
        dataset[index["s1_M"]]
    (dataset_root / "samples" / "s2_M.npz").unlink()
    with pytest.raises(ValueError, match=r"s2_M\.npz: sample file missing"):
        dataset[index["s2_M"]]


def test_bad_dataset_input(tmp_path: Path, dataset_root: Path) -> None:
    with pytest.raises(ValueError, match="no manifest"):
        SizerDataset(tmp_path / "nothing")
    with pytest.raises(ValueError, match="split: expected one of"):
        SizerDataset(dataset_root, split="val")
    with pytest.raises(ValueError, match="garment_class: expected one of"):
        SizerDataset(dataset_root, garment_class="jeans")
    with pytest.raises(ValueError, match="size: expected one of"):
        SizerDataset(dataset_root, size="XXL")
    with pytest.raises(ValueError, match=r"size of t-shirt: expected one of .* got 'XXL'"):
        SampleEntry("a", "s", {"t-shirt": "XXL"}, "train", "a.npz", 0)
    with pytest.raises(ValueError, match=r"missing arrays \['garment/shorts'\]"):
        write_sample(
            tmp_path,
            SampleEntry("b", "s", {"shorts": "M"}, "train", "b.npz", 0),
            {
                "registration": np.zeros((2, 3)),
                "body": np.zeros((2, 3)),
                "betas": np.zeros(2),
                "pose": np.zeros((1, 3)),
                "trans": np.zeros(3),
            },
        )
    (dataset_root / "manifest.json").write_text("{not json")
    with pytest.raises(ValueError, match="malformed manifest"):
        SizerDataset(dataset_root)


def test_writes_are_atomic(tmp_path: Path) -> None:
    make_dataset(tmp_path)
    leftovers = [p for p in tmp_path.rglob("*") if p.name.endswith(".tmp")]
    assert leftovers == []


# The released SIZER files' layouts.


def test_registrations(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    np.savez(
        tmp_path / "singlemesh_neutral.npz",
        betas=rng.normal(size=(3, 10)),
        pose=rng.normal(size=(3, 72)),
        trans=rng.normal(size=(3, 3)),
        gar_class=np.array(["shirt", "hoodie", "coat"]),
        sub_scan=np.array(["rp_1/scan_0", "rp_1/scan_1", "rp_2/scan_0"]),
        vh=rng.normal(size=(3, 30, 3)),
    )
    registrations = data.load_registrations(tmp_path / "singlemesh_neutral.npz")
    assert registrations.vertices.shape == (3, 30, 3)
    assert registrations.pose.shape == (3, 24, 3)
    assert list(registrations.garment_classes) == ["shirt", "hoodie", "coat"]
    from sizer import body

    with pytest.raises(
        ValueError, match=r"vh has 30 vertices per mesh but the body model has 13348"
    ):
        data.load_registrations(tmp_path / "singlemesh_neutral.npz", body=body.load())


def test_parser_arrays_and_pickled_files(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    np.savez(
        tmp_path / "parser.npz",
        reg=rng.normal(size=(2, 30, 3)),
        UpperClothes=rng.normal(size=(2, 11, 3)),
        Pants=rng.normal(size=(2, 7, 3)),
        vn=rng.normal(size=(2, 30, 3)),
        name=np.array(["a", "b"]),
        betas=rng.normal(size=(2, 10)),
        pose=rng.normal(size=(2, 72)),
        trans=rng.normal(size=(2, 3)),
    )
    arrays = data.load_parser_arrays(tmp_path / "parser.npz")
    assert set(arrays.garments) == {"UpperClothes", "Pants"}
    assert arrays.normals is not None
    assert arrays.colors is None
    np.savez(
        tmp_path / "objects.npz",
        reg=np.array([None], dtype=object),
        name=np.array(["a"]),
        betas=np.zeros(1),
        pose=np.zeros(1),
        trans=np.zeros(1),
    )
    with pytest.raises(ValueError, match="pickled objects; pass allow_pickle=True"):
        data.load_parser_arrays(tmp_path / "objects.npz")
    np.savez(tmp_path / "partial.npz", reg=np.zeros((1, 3, 3)))
    with pytest.raises(ValueError, match="missing name, betas, pose, trans"):
        data.load_parser_arrays(tmp_path / "partial.npz")


def test_size_pairs_file(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    content: dict[str, Any] = {}
    for k in range(3):
        content |= {
            f"trans{k}": rng.normal(size=(4, 3)),
            f"betas{k}": rng.normal(size=(4, 10)),
            f"pose{k}": rng.normal(size=(4, 72)),
            f"size{k}": np.array([0, 1, 2, 3]),
            f"scan_name{k}": np.array(["a", "b", "c", "d"]),
        }
    np.savez(tmp_path / "pairs.npz", **content)
    pairs = data.load_size_pairs(tmp_path / "pairs.npz")
    assert pairs.sizes.shape == (4, 3)
    assert pairs.pose.shape == (4, 3, 24, 3)
    content["size1"] = np.array([0, 1, 2, 4])
    np.savez(tmp_path / "bad.npz", **content)
    with pytest.raises(ValueError, match=r"sizes must be 0\.\.3"):
        data.load_size_pairs(tmp_path / "bad.npz")
    with pytest.raises(FileNotFoundError):
        data.load_size_pairs(tmp_path / "none.npz")


def test_scan_layout(tmp_path: Path) -> None:
    folder = tmp_path / "scans" / "dataset" / "rp_1" / "scan_0"
    folder.mkdir(parents=True)
    vertices, faces = uv_sphere(4, 6)
    save_mesh(folder / "model_0.8.obj", vertices, faces)
    (folder / "model_0.8_segmentation.png").write_bytes(b"\x89PNG")
    mesh, image = data.load_scan(tmp_path, "rp_1", "scan_0")
    assert mesh.num_vertices == len(vertices)
    assert image is not None
    assert image.name.endswith(".png")


def test_failed_drapes_are_left_out_where_they_spoil(tmp_path: Path) -> None:
    """One subject in t-shirt and pants S..XL; the M t-shirt's drape and the
    L pants' drape failed (p99 edge stretch over the threshold)."""
    from sizer.data.quality import FAILED_STRETCH, drape_failed, spoiled

    rng = np.random.default_rng(1)
    failed = {("M", "t-shirt"), ("L", "pants")}
    entries = []
    for seed, size in enumerate(SIZES):
        garments = {"t-shirt": size, "pants": size}
        entry = SampleEntry(f"a_{size}", "a", garments, "train", f"samples/a_{size}.npz", seed)
        arrays = fake_arrays(rng, garments)
        stats = [
            {
                "garment_class": name,
                "size": size,
                "p99_stretch": 4.9 if (size, name) in failed else 1.2,
                "max_stretch": 20.0 if (size, name) in failed else 1.8,
                "mean_gap": 0.01,
                "area": 1.0,
                "fixed": 0,
                "settled": True,
            }
            for name in garments
        ]
        arrays["stats"] = np.array(json.dumps(stats))
        write_sample(tmp_path, entry, arrays)
        entries.append(entry)
    write_manifest(tmp_path, "test-body", {"version": "test", "seed": 0}, entries)

    everything = SizerDataset(tmp_path)
    assert [e.id for e in everything.entries] == ["a_S", "a_XL"]
    assert everything.failed == {"a_M": ["t-shirt"], "a_L": ["pants"]}
    assert len(SizerDataset(tmp_path, keep_failed=True)) == 4
    # The registration of every item is made from all garments.
    assert len(SizerDataset(tmp_path, garment_class="pants")) == 2
    # The t-shirt lies on the pants: the L pants spoil the L t-shirt too.
    assert len(SizePairs(tmp_path, "t-shirt")) == 2  # S <-> XL
    # A failed t-shirt over them leaves the pants as they were.
    pants = SizePairs(tmp_path, "pants")
    assert len(pants) == 6  # S, M, XL
    assert pants.failed == {"a_L": ["pants"]}
    assert len(SizePairs(tmp_path, "pants", keep_failed=True)) == 12

    assert drape_failed({"p99_stretch": float("nan")})
    assert not drape_failed({"p99_stretch": FAILED_STRETCH})
    assert spoiled("t-shirt", ["pants"])
    assert not spoiled("pants", ["t-shirt"])
    assert spoiled(None, ["t-shirt"])
    assert not spoiled(None, [])
    card = data.data_card(tmp_path)
    assert card.failed_drapes == {"a_M": ["t-shirt"], "a_L": ["pants"]}
