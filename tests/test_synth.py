"""The synthetic dataset generator on the tiny preset (generator v2: sewn
garments draped with newton on the CPU, about three minutes on two cores).
Fit measures are checked against computations written here."""

from __future__ import annotations

import dataclasses
import json
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from sizer import body, garments
from sizer.data import (
    SampleEntry,
    SizePairs,
    SizerDataset,
    data_card,
    read_manifest,
    read_sample,
    synthesize,
)
from sizer.data.quality import OVERSTRETCHED
from sizer.data.synth import Outfit, dress, plan, scale_factors, scan_like
from sizer.geometry import MeshBVH
from sizer.sizes import SIZES

pytest.importorskip("newton")


@pytest.fixture
def tiny(tiny_dataset: Path) -> Path:
    return tiny_dataset


def stats_by_subject(root: Path) -> dict[tuple[str, str], list[dict[str, Any]]]:
    grouped = defaultdict(list)
    for entry in read_manifest(root).samples:
        with np.load(root / entry.file) as archive:
            for garment in json.loads(str(archive["stats"])):
                grouped[(entry.subject, garment["garment_class"])].append(garment)
    return grouped


def test_tiny_preset_plan_and_splits(tiny: Path) -> None:
    manifest = read_manifest(tiny)
    assert len(manifest.samples) == 9
    assert manifest.generator["preset"] == "tiny"
    splits: dict[str, set[str]] = {entry.subject: set() for entry in manifest.samples}
    for entry in manifest.samples:
        splits[entry.subject].add(entry.split)
    # One subject held out whole; the others keep one size each for testing.
    assert sorted(map(sorted, splits.values())) == [["test"], ["test", "train"], ["test", "train"]]
    assert len(SizerDataset(tiny, split="test")) == 5
    assert len(SizePairs(tiny, "t-shirt")) == 18


# Cloth caught on the body (docs/dataset.md: a known limit of generator
# v2's start on heavy bodies) stretches edges past this; such a garment
# says nothing of how sizes grade, and the tests count them apart.
CAUGHT = OVERSTRETCHED
STRETCHED = 1.05  # draped area over cut area of a garment stretched over its wearer


def test_area_and_gap_grow_with_size(tiny: Path) -> None:
    for (subject, name), garments_of in stats_by_subject(tiny).items():
        clean = [g for g in garments_of if g["max_stretch"] <= CAUGHT]
        ordered = sorted(clean, key=lambda g: SIZES.index(g["size"]))
        rest = [g["rest_area"] for g in ordered]  # each size in its own leg length
        gaps = [g["mean_gap"] for g in ordered]
        assert rest == sorted(rest), (subject, name, rest)
        assert gaps == sorted(gaps), (subject, name, gaps)
        # Draped, too, but for a size smaller than its wearer: stretched
        # over the body (the heaviest subject's M trousers cover 6.9 % more
        # than they were cut), it can cover more than the next size up.
        relaxed = [g for g in ordered if g["area"] < STRETCHED * g["rest_area"]]
        areas = [g["area"] for g in relaxed]
        assert areas == sorted(areas), (subject, name, areas)


def test_penetration_and_stretch_are_bounded(tiny: Path) -> None:
    for garments_of in stats_by_subject(tiny).values():
        for garment in garments_of:
            assert garment["inside_before_fix"] < 0.01
            assert garment["fit"]["inside"] < 0.005  # < 0.5 % more than 1 mm inside
            # 1.33 at most measured here: the pants one size below a heavy
            # subject's chart size (the sewing tests allow 1.35).
            assert garment["p99_stretch"] < 1.35
            # No cloth caught (2.67 measured: the heaviest subject's M
            # pants). Its tees were caught between arm and torso (21x, 32x)
            # until the plan raised its arms, and its M and XL pants (4.05x,
            # 3.19x) until the vertices a drape leaves inside the body
            # stepped out to its nearest point (docs/dataset.md); generator
            # v1 had edges at 6x in most garments.
            assert garment["max_stretch"] < 2.9, garment


def test_registration_lies_on_the_outer_surface(
    tiny: Path,
) -> None:
    model = body.load("default")
    faces = model.faces.numpy()
    dataset = SizerDataset(tiny)
    for index in (0, 4, 8):
        item = dataset[index]
        raw = read_sample(tiny, dataset.entries[index])
        registration = item["registration"].numpy()
        surfaces = [(item["body"].numpy(), faces)]
        surfaces += [
            (raw[f"raw/{name}/vertices"], raw[f"raw/{name}/faces"]) for name in item["garments"]
        ]
        # The garments in template topology lie on the draped garments.
        for name in item["garments"]:
            on_drape = MeshBVH(raw[f"raw/{name}/vertices"], raw[f"raw/{name}/faces"])
            # Both on the dataset's 0.1 mm grid: each point within half a step
            # per coordinate of where it was, so up to 0.17 mm apart.
            assert on_drape.closest_points(item["garments"][name].numpy()).distances.max() < 2e-4
        nearest = np.min(
            [MeshBVH(v, f).closest_points(registration).distances for v, f in surfaces], axis=0
        )
        assert nearest.max() < 2e-4
        # Covered skin moved: the registration is not the body under the clothes.
        assert np.linalg.norm(registration - item["body"].numpy(), axis=1).max() > 0.005


def test_scan_like_mesh(tiny: Path) -> None:
    model = body.load("default")
    item = SizerDataset(tiny)[2]
    registration = item["registration"].numpy()
    scan_vertices, scan_faces = (part.numpy() for part in item["scan"])
    # Its own connectivity, resampled at about a centimetre ...
    assert len(scan_faces) != model.faces.shape[0]
    assert 0.5 < len(scan_vertices) / len(registration) < 3
    # ... of the clothed surface: within the grid cell plus noise of it, both ways.
    to_surface = MeshBVH(registration, model.faces.numpy()).closest_points(scan_vertices)
    from_surface = MeshBVH(scan_vertices, scan_faces).closest_points(registration)
    assert np.median(to_surface.distances) < 0.002
    assert to_surface.distances.max() < 0.012
    assert np.percentile(from_surface.distances, 99) < 0.006
    again = scan_like(registration, model.faces.numpy(), seed=7)
    assert all(
        np.array_equal(a, b)
        for a, b in zip(again, scan_like(registration, model.faces.numpy(), seed=7), strict=True)
    )
    with pytest.raises(ValueError, match="expected vertices"):
        scan_like(registration[:, :2], model.faces.numpy(), seed=0)


def test_same_seed_same_files_and_resume_after_a_kill(tiny: Path, tmp_path: Path) -> None:
    entries = read_manifest(tiny).samples
    # One shard of nine makes just its sample (the plan's fifth; the
    # manifest lists them by name), the same bytes as the full run.
    synthesize(tmp_path, "tiny", seed=0, workers=1, shard=(4, 9))
    fifth, _ = plan("tiny", 0, body.load("default"))[4]
    assert [p.name for p in (tmp_path / "samples").iterdir()] == [Path(fifth.file).name]
    # A rerun keeps what is there, remakes what is missing (one more sample)
    # and clears what a killed writer left: a temporary file never renamed.
    for entry in entries:
        if entry.id != fifth.id and entry is not entries[7]:
            shutil.copy(tiny / entry.file, tmp_path / entry.file)
    (tmp_path / "samples" / f".{Path(entries[7].file).name}.12345.tmp").write_bytes(b"half")
    synthesize(tmp_path, "tiny", seed=0, workers=2)
    for name in ["manifest.json", *(e.file for e in entries)]:
        assert (tmp_path / name).read_bytes() == (tiny / name).read_bytes(), name
    assert not list((tmp_path / "samples").glob(".*.tmp"))
    with pytest.raises(ValueError, match="holds a dataset generated with"):
        synthesize(tmp_path, "tiny", seed=1)


def test_damaged_files_are_remade_or_named_never_a_traceback(
    tiny: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    from sizer.data.store import read_timings
    from sizer.data.synth import generate

    copy = tmp_path / "copy"
    shutil.copytree(tiny, copy)
    first, second, third = read_manifest(copy).samples[:3]
    truncated, flipped = copy / first.file, copy / second.file
    truncated.write_bytes(truncated.read_bytes()[: truncated.stat().st_size // 2])
    damaged = bytearray(flipped.read_bytes())
    damaged[len(damaged) // 2] ^= 0xFF  # inside a member: a CRC error on reading it
    flipped.write_bytes(bytes(damaged))
    # A restart remakes both instead of stopping at the first.
    assert not generate._is_complete(truncated)
    assert not generate._is_complete(flipped)
    assert generate._is_complete(copy / third.file)
    for entry in (first, second):
        unverified = dataclasses.replace(entry, sha256="")
        with pytest.raises(ValueError, match=rf"{entry.file}: unreadable sample file"):
            read_sample(copy, unverified)
    with pytest.raises(ValueError, match=rf"{first.file}"):
        data_card(copy)
    # The generation log: a torn last line (a killed writer) is skipped, a
    # line that is not a record is an error naming the file and line.
    log = copy / "timings.jsonl"
    log.write_text('{"id": "a", "seconds": 1.5}\n{"id": "b", "sec')
    assert read_timings(copy).seconds == {"a": 1.5}
    assert "torn last line" in caplog.text
    log.write_text('{"id": "a", "seconds": 1.5}\n[1, 2]\n{"id": "b", "seconds": 2}\n')
    with pytest.raises(ValueError, match=r"timings\.jsonl:2: not a timing record"):
        read_timings(copy)


@pytest.mark.parametrize("file", ["../outside.npz", "/etc/passwd", "samples/../../x.npz", ""])
def test_manifest_files_stay_inside_the_dataset(file: str) -> None:
    with pytest.raises(ValueError, match="not a relative path inside the dataset"):
        SampleEntry(id="a", subject="s", garments={}, split="train", file=file, seed=0)


def test_data_card(tiny: Path, tmp_path: Path) -> None:
    card = data_card(tiny)
    entries = read_manifest(tiny).samples
    assert (card.samples, card.subjects) == (9, 3)
    for name in ("t-shirt", "pants"):
        expected: dict[str, int] = defaultdict(int)
        for entry in entries:
            expected[entry.garments[name]] += 1
        assert card.counts[name] == expected
        assert card.area_change[name]
        assert all(v > 0 for v in card.area_change[name].values())
        # Means over the subjects wearing each size (which subjects wear a
        # size depends on their chart size, so these need not be ordered;
        # each subject's own gaps are, see test_area_and_gap_grow_with_size).
        grouped: dict[str, list[float]] = defaultdict(list)
        for garments_of in stats_by_subject(tiny).values():
            for garment in garments_of:
                if garment["garment_class"] == name:
                    grouped[garment["size"]].append(garment["mean_gap"])
        assert card.mean_gap[name] == pytest.approx({k: np.mean(v) for k, v in grouped.items()})
        steps = card.vertex_step[name]
        assert steps
        assert all(0.002 < value < 0.05 for value in steps.values())
        assert set(card.fit[name]) == set(grouped)
    assert 0 <= card.penetration < 0.01
    assert card.seconds_per_sample is not None
    assert card.seconds_per_sample > 0
    out = tmp_path / "card.md"
    result = sizer_cli("data", "card", str(tiny), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert result.stdout == out.read_text() == card.to_markdown()
    assert "| t-shirt |" in result.stdout
    assert "ease waist (cm)" in result.stdout  # generator v2 records the fit
    # A damaged sample is an error naming it, never a card without it.
    copy = tmp_path / "copy"
    shutil.copytree(tiny, copy)
    damaged = copy / entries[3].file
    damaged.write_bytes(damaged.read_bytes()[:-100])
    with pytest.raises(ValueError, match=f"{damaged.name}: checksum mismatch"):
        data_card(copy)


def test_body_model_without_head_labels_is_refused() -> None:
    model = body.load("default")
    unlabelled = body.BodyModel(
        dataclasses.replace(model.data, region_labels=np.zeros(model.num_vertices, np.int8))
    )
    outfit = Outfit("s0", np.zeros(model.num_betas), np.zeros((model.num_joints, 3)), {}, 0)
    with pytest.raises(ValueError, match="no vertex is labelled 'head'"):
        dress(unlabelled, outfit)
    with pytest.raises(ValueError, match="at most one upper and one lower"):
        dress(model, dataclasses.replace(outfit, garments={"t-shirt": "M", "polo": "M"}))


def sizer_cli(*arguments: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sizer", *arguments], capture_output=True, text=True, check=False
    )


def test_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown preset 'huge'"):
        synthesize(tmp_path, "huge")
    with pytest.raises(ValueError, match="shard"):
        synthesize(tmp_path, "tiny", shard=(3, 3))
    with pytest.raises(ValueError, match="size: expected one of"):
        scale_factors("t-shirt", "XXL", 1.0, 1.0)
    result = sizer_cli(
        "data", "synth", "--preset", "tiny", "--out", str(tmp_path), "--shard", "2/2"
    )
    assert result.returncode == 2
    assert "expected 0 <= i < n" in result.stderr
    result = sizer_cli("data", "synth", "--preset", "huge", "--out", str(tmp_path))
    assert result.returncode == 2
    assert "unknown preset 'huge'" in result.stderr
    assert "Traceback" not in result.stderr


def hull_perimeter(points: np.ndarray) -> float:
    """Convex-hull perimeter by Qhull (scipy), independent of sizer.geometry."""
    from scipy.spatial import ConvexHull

    return float(ConvexHull(points).area)  # in 2-D, "area" is the perimeter


def plane_girth(vertices: np.ndarray, faces: np.ndarray, up: np.ndarray, height: float) -> float:
    """Tape girth of the cut across `up` (unit) at `height` along it, edge
    by edge. Along the body's own up axis, as the generator measures: the
    spine's pose jitter tilts it from z by up to several degrees."""
    a, b = (
        vertices[faces].transpose(1, 0, 2),
        vertices[np.roll(faces, -1, axis=1)].transpose(1, 0, 2),
    )
    a, b = a.reshape(-1, 3), b.reshape(-1, 3)
    ha, hb = a @ up, b @ up
    cut = (ha >= height) != (hb >= height)
    t = (height - ha[cut]) / (hb[cut] - ha[cut])
    points = a[cut] + t[:, None] * (b[cut] - a[cut])
    across = np.linalg.svd(np.eye(3) - np.outer(up, up))[0][:, :2]  # (3, 2) basis of the plane
    return hull_perimeter(points @ across)


def test_sewn_garments_have_ease_folds_and_grade_by_size(tiny: Path) -> None:
    model = body.load("default")
    by_subject: dict[str, dict[str, dict[str, dict[str, Any]]]] = defaultdict(
        lambda: defaultdict(dict)
    )
    for entry in read_manifest(tiny).samples:
        arrays = read_sample(tiny, entry)
        for garment in json.loads(str(arrays["stats"])):
            by_subject[entry.subject][garment["garment_class"]][garment["size"]] = garment
        if entry.garments["t-shirt"] != "M":
            continue
        # Waist ease of the t-shirt at M, recomputed from the raw drape and
        # the body in its pose (the torso panels only: a sleeve does not
        # reach the waist).
        out = model(
            *(torch.tensor(arrays[key][None], dtype=torch.float32) for key in ("betas", "pose")),
            trans=torch.tensor(arrays["trans"][None], dtype=torch.float32),
        )
        fitted = body.measure(
            out.vertices[0], model.faces, out.joints[0], model.joint_names, model.region_labels
        )
        tee = by_subject[entry.subject]["t-shirt"]["M"]
        waist = plane_girth(
            arrays["raw/t-shirt/vertices"],
            arrays["raw/t-shirt/faces"],
            np.asarray(fitted.landmarks.up, dtype=np.float64),
            fitted.landmarks.waist,
        )
        ease = waist * 100 - fitted.waist
        assert ease == pytest.approx(tee["fit"]["ease"]["waist"], abs=0.5)
        assert ease >= 10.0
    for subject, classes in by_subject.items():
        for name, sizes in classes.items():
            # The middle of the subject's three sizes is its chart size (a
            # heavy subject wears M, L, XL, and its M is tight).
            worn = sorted(sizes, key=SIZES.index)
            medium = sizes[worn[len(worn) // 2]]["fit"]
            assert medium["fold_amplitude"] >= 2.5, (subject, name)
            if name == "t-shirt":
                assert medium["off_skin"] >= 0.15, subject
            else:
                assert medium["ease"]["knee"] >= 6.0, subject
                assert medium["gap_below_knee"] >= 15.0, subject
            ordered = [
                sizes[size]["fit"]
                for size in SIZES
                if size in sizes and sizes[size]["max_stretch"] <= CAUGHT
            ]
            landmark = "waist" if name == "t-shirt" else "knee"
            steps = np.diff([fit["ease"][landmark] for fit in ordered])
            # Looser with every size: 4 cm of waist per size for tops.
            assert (steps >= (4.0 if name == "t-shirt" else 0.5)).all(), (subject, name, steps)
            gaps = [fit["mean_gap"] for fit in ordered]
            assert gaps == sorted(gaps), (subject, name)


def test_register_dataset_redoes_only_stale_garments(tiny: Path, tmp_path: Path) -> None:
    from sizer.data import register_dataset, write_manifest, write_sample

    root = tmp_path / "copy"
    shutil.copytree(tiny, root)
    manifest = read_manifest(root)
    # The generator stamps every garment: nothing to do.
    assert register_dataset(root)[1] == 0
    assert (root / "manifest.json").read_bytes() == (tiny / "manifest.json").read_bytes()
    # A sample registered the old way (no stamp, the garment as it was
    # truncated: here its template fitted to the body) is done again.
    entry = manifest.samples[0]
    arrays = read_sample(root, entry)
    stats = json.loads(str(arrays["stats"]))
    name = stats[0]["garment_class"]
    kept = arrays[f"garment/{name}"].copy()
    model = body.default_body()
    tpl = garments.template(name, model)
    with torch.no_grad():
        fitted = garments.garment_vertices(
            model,
            tpl,
            torch.from_numpy(arrays["betas"])[None].float(),
            torch.from_numpy(arrays["pose"])[None].float(),
        )[0].numpy()
    stats[0].pop("registered")
    arrays["stats"] = np.array(json.dumps(stats))
    arrays[f"garment/{name}"] = fitted
    write_sample(root, entry, {k: v for k, v in arrays.items() if k != "meta"})
    write_manifest(root, manifest.body_model, manifest.generator, manifest.samples)
    new_manifest, redone = register_dataset(root, workers=1)
    assert redone == 1
    again = read_sample(root, new_manifest.samples[0])  # checksums match the manifest
    # The generator registered the float64 drape, this the stored float32 one.
    gap = np.linalg.norm(again[f"garment/{name}"] - kept, axis=1)
    assert gap.mean() < 5e-4, gap.mean()
    assert gap.max() < 0.01, gap.max()
    from sizer.data.synth.sewn import registration_stamp

    assert json.loads(str(again["stats"]))[0]["registered"] == registration_stamp(tpl)
    # Every other sample is the same bytes, and a rerun has nothing to do.
    for other in manifest.samples[1:]:
        assert (root / other.file).read_bytes() == (tiny / other.file).read_bytes()
    assert register_dataset(root)[1] == 0
    # Generator v1 stores no drapes.
    v1 = tmp_path / "v1"
    v1.mkdir()
    write_manifest(v1, manifest.body_model, {**manifest.generator, "version": "1"}, [])
    with pytest.raises(ValueError, match="stores no drapes"):
        register_dataset(v1)
