"""Size advice on a bare person's own surface, every class at once
(`sizer.apps.advice`): the same answer as `recommend` class by class, the
fits measured against the surface given (not the smooth body), and the
writers' table, record and files."""

from __future__ import annotations

import json
import types
from pathlib import Path

import numpy as np
import pytest
import torch

from sizer import body, io
from sizer.apps import (
    Session,
    advice_record,
    advice_table,
    check_bare,
    recommend,
    recommend_all,
    save_advice,
)
from sizer.body.poses import named_pose, posed_subject, reposed
from sizer.cli import main
from sizer.data import read_manifest
from sizer.data.synth.capture import scanner_mesh
from sizer.data.synth.scan import scan_like
from sizer.garments import GARMENT_CLASSES
from sizer.geometry import vertex_normals
from sizer.sizes import SIZES


@pytest.fixture(scope="module")
def session() -> Session:
    return Session(body.default_body())


def _person(session: Session, seed: int, inflate: float = 0.0) -> types.SimpleNamespace:
    """A registration-like person: the body `seed` of the shape prior in
    the A-pose, its surface moved `inflate` (m) out along its normals."""
    model = session.body
    betas = model.sample_betas(1, seed=seed)[0].double().numpy()
    pose = named_pose(model, "a-pose")
    dtype = model.template.dtype
    with torch.no_grad():
        vertices = (
            model(
                betas=torch.as_tensor(betas, dtype=dtype)[None],
                pose=torch.as_tensor(pose, dtype=dtype)[None],
            )
            .vertices[0]
            .numpy()
        )
    faces = model.faces.numpy()
    surface = vertices + inflate * vertex_normals(vertices, faces)
    return types.SimpleNamespace(
        vertices=surface.astype(np.float32),
        betas=betas,
        pose=pose,
        body_residuals=np.zeros(1000, dtype=np.float32),  # bare: on the body it was fitted as
    )


def test_every_class_is_sized_as_recommend_sizes_it(session: Session) -> None:
    person = _person(session, seed=1)
    advice = recommend_all(person, session=session)
    assert list(advice.recommendations) == list(GARMENT_CLASSES)
    for name in ("t-shirt", "pants", "skirt"):
        alone = recommend(name, person.betas, person.pose, session=session, under=person.vertices)
        together = advice.recommendations[name]
        assert together.size == alone.size
        assert together.chart_size == alone.chart_size
        np.testing.assert_allclose(
            [item.mean_gap_mm for item in together.fits],
            [item.mean_gap_mm for item in alone.fits],
            rtol=1e-6,
        )


def test_the_fits_are_measured_on_the_persons_own_surface(session: Session) -> None:
    """The same body, its surface 5 mm further out: every garment (the same
    prediction: it depends on β and θ only) sits about 5 mm closer to it,
    and the tape measures the larger girths."""
    plain = recommend_all(_person(session, seed=2), ["t-shirt", "pants"], session=session)
    fuller = recommend_all(
        _person(session, seed=2, inflate=0.005), ["t-shirt", "pants"], session=session
    )
    for name in ("t-shirt", "pants"):
        for before, after in zip(
            plain.recommendations[name].fits, fuller.recommendations[name].fits, strict=True
        ):
            np.testing.assert_allclose(after.garment, before.garment, atol=1e-5)
            assert 3.5 < before.mean_gap_mm - after.mean_gap_mm < 6.5
    # A girth 5 mm further out all round grows by about 2π · 0.5 cm.
    assert 2.0 < fuller.measurements.chest - plain.measurements.chest < 4.5


def test_the_writers_render_what_was_computed_once(session: Session, tmp_path: Path) -> None:
    advice = recommend_all(_person(session, seed=3), ["t-shirt", "shorts"], session=session)
    table = advice_table(advice).splitlines()
    assert table[0].startswith("chest ")
    rows = {line.split()[0]: line.split()[1:3] for line in table[2:]}
    assert rows == {
        name: [item.size, item.chart_size or "-"] for name, item in advice.recommendations.items()
    }
    record = advice_record(advice)
    assert json.loads(json.dumps(record)) == record
    assert {name: entry["size"] for name, entry in record["classes"].items()} == advice.sizes()
    written = save_advice(tmp_path, advice, session)
    names = sorted(path.name for path in written)
    assert names == sorted(
        ["recommendation.json"]
        + [f"fit-{name}-{size}.png" for name in ("t-shirt", "shorts") for size in SIZES]
    )
    assert json.loads((tmp_path / "recommendation.json").read_text()) == record


def test_a_scan_off_its_body_is_not_bare(session: Session) -> None:
    person = _person(session, seed=0)
    person.body_residuals = np.r_[np.zeros(900), np.full(100, 0.02)]  # 10 % 2 cm off
    with pytest.raises(ValueError, match=r"does not look bare: 10\.0 %.*--wearing"):
        recommend_all(person, session=session)
    person.body_residuals = np.r_[np.zeros(980), np.full(20, 0.02)]  # 2 %: a hair bun's
    check_bare(person)


def test_bad_classes_and_fits_are_refused(session: Session) -> None:
    person = _person(session, seed=0)
    with pytest.raises(ValueError, match="sweater"):
        recommend_all(person, ["sweater"], session=session)
    with pytest.raises(ValueError, match="fit"):
        recommend_all(person, fit="baggy", session=session)


def test_the_command_sizes_a_bare_scan_and_refuses_a_clothed_one(
    session: Session, tiny_dataset: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = session.body
    faces = model.faces.numpy()
    subject = posed_subject(model, "a-pose", "mean")
    bare = scanner_mesh(*scan_like(subject.vertices, faces, seed=2), subject.joints, seed=2)
    io.save_mesh(tmp_path / "bare.ply", bare.vertices, bare.faces)
    out = tmp_path / "advice"
    args = ["recommend", "--mesh", str(tmp_path / "bare.ply"), "--bare", "--class", "t-shirt"]
    assert main([*args, "-o", str(out)]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[2].split()[0] == "t-shirt"
    assert table[2].split()[1] in SIZES
    record = json.loads((out / "recommendation.json").read_text())
    assert record["classes"]["t-shirt"]["size"] == table[2].split()[1]
    assert sorted(path.name for path in out.glob("fit-*.png")) == sorted(
        f"fit-t-shirt-{size}.png" for size in SIZES
    )
    # A sewn tee and trousers, said to be bare: refused, with what to say instead.
    sample = np.load(tiny_dataset / read_manifest(tiny_dataset).samples[0].file)
    clothed, _ = reposed(
        model, sample["betas"], sample["pose"], sample["registration"], sample["pose"]
    )
    capture = scanner_mesh(*scan_like(clothed.vertices, faces, seed=3), clothed.joints, seed=3)
    io.save_mesh(tmp_path / "clothed.ply", capture.vertices, capture.faces)
    assert main(["recommend", "--mesh", str(tmp_path / "clothed.ply"), "--bare"]) == 2
    error = capsys.readouterr().err.split("\r")[-1]
    assert "does not look bare" in error
    assert "--wearing" in error
