"""The applications and their commands on the tiny preset, with smoke-trained
weights: shipped-weights round trip, parse, resize, resize-mesh,
recommend, the demo, and bad input on the command line."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from sizer import body, garments, io
from sizer.apps import SizeFit, parse_mesh, resize_garment
from sizer.apps.recommend import MAX_INSIDE, MAX_TIGHT, _stand_in, choose_size, target_gap_mm
from sizer.cli import main
from sizer.data import SizerDataset
from sizer.models import BodyParserNet, SizerNet, pretrained
from sizer.models.pretrained import load_pretrained, pretrained_classes, read_pretrained
from sizer.patterns.sizes import chart_size
from sizer.sizes import CHART_STEPS, SIZES
from sizer.training import load_model
from sizer.training.export import export_weights, paired_size_means, size_means, typical_fits


@pytest.fixture
def weights(smoke_weights: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("SIZER_WEIGHTS", str(smoke_weights))
    return smoke_weights


@pytest.fixture(scope="module")
def model() -> body.BodyModel:
    return body.load("default")


@pytest.fixture(scope="module")
def sample(tiny_dataset: Path) -> dict[str, Any]:
    return SizerDataset(tiny_dataset, split="test")[0]


def _mesh_file(tmp_path: Path, vertices: torch.Tensor, faces: np.ndarray, name: str) -> Path:
    path = tmp_path / name
    io.save_mesh(path, vertices.numpy(), faces)
    return path


def test_exported_weights_rebuild_the_trained_network(
    tiny_dataset: Path, tmp_path: Path, model: body.BodyModel
) -> None:
    from sizer.training import load_config, train
    from sizer.training.config import preset_path

    config = load_config(
        preset_path("parser-smoke"),
        data=str(tiny_dataset),
        out=str(tmp_path / "run"),
        garment_class="t-shirt",
        epochs=1,
    )
    train(config)
    checkpoint = tmp_path / "run" / "checkpoint.pt"
    shipped = export_weights(checkpoint, tmp_path / "parser-t-shirt.pt")
    content = read_pretrained(shipped)
    assert content.config["data"] == ""
    assert content.config["out"] == ""
    assert content.seconds > 0
    assert {row["split"] for row in content.metrics} == {"train", "test"}
    # Only learned parameters travel; buffers are rebuilt from the template.
    assert "neighbours" not in content.parameters
    assert "mix" in content.parameters
    assert shipped.stat().st_size < checkpoint.stat().st_size
    trained = load_model(checkpoint, model)
    rebuilt = content.build(model)
    # The file holds each learned tensor rounded to float16, nothing else.
    learned = dict(trained.state_dict())
    for name, value in rebuilt.state_dict().items():
        stored = learned[name].half().float() if name in content.parameters else learned[name]
        torch.testing.assert_close(value, stored, rtol=0, atol=0)
    registration = SizerDataset(tiny_dataset, split="test")[0]["registration"][None]
    with torch.no_grad():
        expected = trained(registration).vertices
        found = rebuilt(registration).vertices
    torch.testing.assert_close(found, expected, rtol=0, atol=1e-4)


def test_typical_fits_are_each_sizes_mean(tiny_dataset: Path, model: body.BodyModel) -> None:
    fits = typical_fits(tiny_dataset, "t-shirt", model)
    tpl = garments.template("t-shirt", model)
    training = SizerDataset(tiny_dataset, split="train", garment_class="t-shirt")
    by_size: dict[str, list[torch.Tensor]] = {}
    by_step: dict[int, list[torch.Tensor]] = {}
    by_wearer: dict[str, dict[int, torch.Tensor]] = {}
    for index in range(len(training)):
        item = training[index]
        offsets = garments.garment_offsets(
            model,
            tpl,
            item["garments"]["t-shirt"][None],
            item["betas"][None],
            item["pose"][None],
            item["trans"][None],
        )[0]
        size = item["sizes"]["t-shirt"]
        by_size.setdefault(size, []).append(offsets)
        by_wearer.setdefault(item["subject"], {})[SIZES.index(size)] = offsets
        # The wearer's chart size, from the body it was draped on.
        smooth = model(item["betas"][None], item["pose"][None], trans=item["trans"][None])
        measured = body.measure(
            smooth.vertices[0].numpy(),
            model.faces.numpy(),
            smooth.joints[0].numpy(),
            model.joint_names,
            model.region_labels.numpy(),
        )
        step = SIZES.index(size) - SIZES.index(chart_size("t-shirt", measured))
        by_step.setdefault(step, []).append(offsets)
    assert fits["mean_offsets"].shape == (len(SIZES), tpl.num_vertices, 3)
    for size, found in by_size.items():
        expected = torch.stack(found).mean(0)
        torch.testing.assert_close(
            fits["mean_offsets"][SIZES.index(size)], expected.float(), atol=1e-5, rtol=0
        )
        assert np.isfinite(float(fits["mean_gap_mm"][SIZES.index(size)]))
    # The same by the size relative to the wearer's chart size.
    assert fits["chart_offsets"].shape == (len(CHART_STEPS), tpl.num_vertices, 3)
    assert set(by_step) & set(CHART_STEPS)
    for step in CHART_STEPS:
        gap = float(fits["chart_gap_mm"][CHART_STEPS.index(step)])
        if step not in by_step:
            assert np.isnan(gap)
            continue
        expected = torch.stack(by_step[step]).mean(0)
        torch.testing.assert_close(
            fits["chart_offsets"][CHART_STEPS.index(step)], expected.float(), atol=1e-5, rtol=0
        )
        assert np.isfinite(gap)
    # SizerNet's size prior: from one size to the next, the same wearer's
    # mean change (the tiny preset has one outfit per subject).
    means = size_means(tiny_dataset, "t-shirt", model)
    for index in range(len(SIZES) - 1):
        changes = [
            sizes[index + 1] - sizes[index]
            for sizes in by_wearer.values()
            if index in sizes and index + 1 in sizes
        ]
        if changes:
            torch.testing.assert_close(
                means[index + 1] - means[index], torch.stack(changes).mean(0), atol=1e-5, rtol=0
            )


def test_paired_size_means_follow_the_wearer_not_the_crowd() -> None:
    """Each wearer's offsets grow by `step` a size from their own base, and
    larger wearers (smaller offsets) wear larger sizes, as sizes round the
    chart size: the plain means of the sizes hardly grow, the paired ones
    grow by `step` exactly and keep the overall mean."""
    step = torch.full((5, 3), 0.004)
    wearers = []
    for first, base in [(0, 0.012), (0, 0.010), (1, 0.006), (1, 0.004), (2, 0.0), (2, -0.002)]:
        wearers.append(
            {size: torch.full((5, 3), base) + size * step for size in (first, first + 1)}
        )
    means = paired_size_means(wearers)
    assert means.shape == (len(SIZES), 5, 3)
    for index in range(len(SIZES) - 1):
        torch.testing.assert_close(means[index + 1] - means[index], step, atol=1e-7, rtol=0)
    everything = torch.stack([offsets for sizes in wearers for offsets in sizes.values()])
    weights = torch.tensor([sum(index in sizes for sizes in wearers) for index in range(4)])
    torch.testing.assert_close(
        (weights[:, None, None] * means).sum(0) / weights.sum(),
        everything.mean(0),
        atol=1e-7,
        rtol=0,
    )
    plain = [
        torch.stack([sizes[index] for sizes in wearers if index in sizes]).mean(0)
        for index in range(4)
    ]
    assert float((plain[3] - plain[0]).mean()) < 0.5 * float(3 * step.mean())
    with pytest.raises(ValueError, match="no garments"):
        paired_size_means([])


def test_load_pretrained_finds_and_checks(
    weights: Path, model: body.BodyModel, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Only the smoke weights: what ships changes as classes are trained.
    monkeypatch.setattr(pretrained, "WEIGHTS", tmp_path)
    assert pretrained_classes("sizer") == ["pants", "t-shirt"]
    assert "body" in pretrained_classes("parser")
    net = load_pretrained("sizer", "t-shirt")
    assert isinstance(net, SizerNet)
    assert not net.training
    assert set(net.typical) == {"mean_offsets", "mean_gap_mm", "chart_offsets", "chart_gap_mm"}
    # The smoke preset's size prior travels with the weights: on the tiny
    # split (one garment a size, each wearer's pair consistent) the paired
    # means are the sizes' means, up to their float16 storage.
    assert net.size_prior
    present = torch.isfinite(net.typical["mean_gap_mm"])
    assert present.any()
    torch.testing.assert_close(
        net.size_means[present], net.typical["mean_offsets"][present], atol=1e-4, rtol=0
    )
    assert isinstance(load_pretrained("parser", "body"), BodyParserNet)
    assert load_pretrained("pose")(torch.zeros(1, model.num_vertices, 3)).shape == (
        1,
        model.num_joints,
        3,
    )
    with pytest.raises(ValueError, match="kind"):
        load_pretrained("dresser", "t-shirt")
    with pytest.raises(ValueError, match=r"no shipped sizer weights for 'coat'.*t-shirt"):
        load_pretrained("sizer", "coat")
    # Another body model (the rest shape moved): refused before any use.
    other = body.BodyModel(dataclasses.replace(model.data, template=model.data.template + 0.01))
    with pytest.raises(ValueError, match="trained on body model"):
        load_pretrained("sizer", "t-shirt", other)


def test_parse_command_matches_the_networks(
    weights: Path, tmp_path: Path, sample: dict[str, Any], model: body.BodyModel
) -> None:
    mesh = _mesh_file(tmp_path, sample["registration"], model.faces.numpy(), "clothed.obj")
    out = tmp_path / "parsed"
    assert main(["parse", str(mesh), "-o", str(out), "--classes", "t-shirt", "pants"]) == 0
    registration = io.load_mesh(mesh).vertices
    parser = load_pretrained("parser", "t-shirt")
    with torch.no_grad():
        expected = parser(torch.from_numpy(registration)[None]).vertices[0].numpy()
    shirt = io.load_mesh(out / "t-shirt.obj")
    np.testing.assert_allclose(shirt.vertices, expected, atol=1e-5)
    assert (
        io.load_mesh(out / "pants.obj").num_vertices
        == garments.template("pants", model).num_vertices
    )
    assert io.load_mesh(out / "body.obj").num_vertices == model.num_vertices
    params = json.loads((out / "parse.json").read_text())
    assert len(params["betas"]) == model.num_betas
    assert len(params["trans"]) == 3
    assert np.asarray(params["pose"]).shape == (model.num_joints, 3)
    parsed = parse_mesh(registration, ["t-shirt", "pants"], model)
    np.testing.assert_allclose(parsed.garments["t-shirt"], expected, atol=1e-5)


def test_parsing_follows_a_moved_mesh(
    weights: Path, sample: dict[str, Any], model: body.BodyModel
) -> None:
    # Regressors see centred meshes and W rows are convex, so moving the
    # input moves every output by as much.
    registration = sample["registration"].double().numpy()
    shift = np.array([0.4, -0.3, 0.2])
    here = parse_mesh(registration, ["t-shirt", "pants"], model)
    there = parse_mesh(registration + shift, ["t-shirt", "pants"], model)
    np.testing.assert_allclose(there.trans - here.trans, shift, atol=1e-4)
    np.testing.assert_allclose(there.betas, here.betas, atol=1e-4)
    for name in ("t-shirt", "pants"):
        np.testing.assert_allclose(there.garments[name], here.garments[name] + shift, atol=1e-4)
    np.testing.assert_allclose(there.body, here.body + shift, atol=1e-4)
    moved = resize_garment(
        there.garments["t-shirt"], "t-shirt", "M", ["L"], there.betas, there.pose, trans=there.trans
    )
    still = resize_garment(
        here.garments["t-shirt"], "t-shirt", "M", ["L"], here.betas, here.pose, trans=here.trans
    )
    np.testing.assert_allclose(moved["L"], still["L"] + shift, atol=1e-3)


def test_resize_commands(
    weights: Path, tmp_path: Path, sample: dict[str, Any], model: body.BodyModel
) -> None:
    tpl = garments.template("t-shirt", model)
    garment = _mesh_file(tmp_path, sample["garments"]["t-shirt"], tpl.faces, "shirt.obj")
    betas = [f"{value:.6f}" for value in sample["betas"].tolist()]
    out = tmp_path / "resized"
    args = ["resize", str(garment), "--class", "t-shirt", "--from", "M", "--to", "S", "XL"]
    assert main([*args, "--betas", *betas, "-o", str(out)]) == 0
    net = load_pretrained("sizer", "t-shirt")
    assert isinstance(net, SizerNet)
    with torch.no_grad():
        expected = net(
            torch.from_numpy(io.load_mesh(garment).vertices)[None],
            torch.tensor([[float(b) for b in betas]]),
            torch.tensor([SIZES.index("M")]),
            torch.tensor([SIZES.index("XL")]),
        )[0].numpy()
    np.testing.assert_allclose(io.load_mesh(out / "t-shirt-XL.obj").vertices, expected, atol=1e-5)
    assert (out / "t-shirt-S.obj").is_file()
    found = resize_garment(io.load_mesh(garment).vertices, "t-shirt", "M", ["XL"], betas, None)
    np.testing.assert_allclose(found["XL"], expected, atol=1e-5)

    clothed = _mesh_file(tmp_path, sample["registration"], model.faces.numpy(), "clothed.obj")
    tandem = tmp_path / "tandem"
    tandem_args = ["resize-mesh", str(clothed), "--classes", "t-shirt", "pants"]
    assert main([*tandem_args, "--to", "L", "-o", str(tandem)]) == 0
    for name in ("body", "t-shirt", "t-shirt-L", "pants", "pants-L"):
        assert (tandem / f"{name}.obj").is_file()


def test_choose_size_follows_its_rule() -> None:
    empty = np.zeros((1, 3))

    def fit(size: str, gap: float, tight: float = 0.0, inside: float = 0.0) -> SizeFit:
        return SizeFit(size, empty, gap, tight, inside)

    fits = [fit("S", 4.0, inside=2 * MAX_INSIDE), fit("M", 7.0), fit("L", 12.0), fit("XL", 20.0)]
    chosen = choose_size(fits, 10.0)
    assert chosen.size == "L"  # nearest 10 mm among the sizes that fit
    assert "cut into the body" in chosen.reasons[0]
    assert choose_size(fits, 5.0).size == "M"  # S is nearer but cuts in
    tight = [fit("S", 9.0, tight=2 * MAX_TIGHT), fit("M", 12.0)]
    assert choose_size(tight, 9.0).size == "M"
    assert "too tight" in choose_size(tight, 9.0).reasons[0]
    none = [fit("S", 1.0, inside=0.5), fit("M", 2.0, inside=0.5)]
    result = choose_size(none, 9.0)
    assert result.size == "M"
    assert "largest" in result.reasons[-1]


def test_fit_targets_come_from_the_chart_relative_fits(model: body.BodyModel) -> None:
    net = SizerNet(model, garments.template("polo", model), hidden=8)
    net.typical["mean_gap_mm"] = torch.tensor([5.0, 10.0, 15.0, 20.0])
    # Weights without chart fits (generator v1): the gap of S, M or L.
    assert [target_gap_mm(net, fit) for fit in ("slim", "regular", "loose")] == [5, 10, 15]
    # With them: one size below the wearer's chart size, the chart's, one above.
    net.typical["chart_gap_mm"] = torch.tensor([float("nan"), 12.0, 18.0])
    assert target_gap_mm(net, "regular") == 12.0
    assert target_gap_mm(net, "loose") == 18.0
    with pytest.raises(ValueError, match="no 'slim' fit"):
        target_gap_mm(net, "slim")
    with pytest.raises(ValueError, match="fit: expected one of"):
        target_gap_mm(net, "baggy")
    # Without the person's garment, the typical garment of the chart's size
    # stands in where the training data has one, else that of `size_in`.
    count = net.num_vertices
    net.typical["mean_offsets"] = torch.arange(4.0)[:, None, None].expand(4, count, 3)
    net.typical["chart_offsets"] = 10 + torch.arange(3.0)[:, None, None].expand(3, count, 3)
    offsets, size = _stand_in(net, "L", SIZES.index("S"))
    assert size == SIZES.index("L")
    torch.testing.assert_close(offsets, net.typical["chart_offsets"][1])
    net.typical["chart_gap_mm"] = torch.tensor([8.0, float("nan"), 18.0])
    offsets, size = _stand_in(net, "L", SIZES.index("S"))
    assert size == SIZES.index("S")
    torch.testing.assert_close(offsets, net.typical["mean_offsets"][0])
    assert _stand_in(net, None, 1)[1] == 1  # a class without a size chart


def test_recommend_command(
    weights: Path,
    tmp_path: Path,
    sample: dict[str, Any],
    model: body.BodyModel,
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["recommend", "--class", "t-shirt", "--betas", "0.5", "-0.2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split(": ")[1] in SIZES
    assert [line.strip().split(":")[0] for line in lines[1:5]] == list(SIZES)
    clothed = _mesh_file(tmp_path, sample["registration"], model.faces.numpy(), "clothed.obj")
    args = ["recommend", "--class", "t-shirt", "--mesh", str(clothed), "--wearing", "pants"]
    assert main([*args, "--fit", "loose"]) == 0
    assert "loose fit" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["resize", "{shirt}", "--class", "t-shirt", "--to", "XXL", "-o", "{out}"], "'XXL'"),
        (["resize", "{shirt}", "--class", "sweater", "--to", "L", "-o", "{out}"], "'sweater'"),
        # A mesh of another topology is registered first: a lone shirt is no person.
        (
            ["parse", "{shirt}", "-o", "{out}", "--classes", "t-shirt"],
            "does not look like a person",
        ),
        (["resize", "{clothed}", "--class", "t-shirt", "--to", "L", "-o", "{out}"], "template"),
        (["parse", "{missing}", "-o", "{out}", "--classes", "t-shirt"], "no such file"),
        (["parse", "{broken}", "-o", "{out}", "--classes", "t-shirt"], "broken.obj"),
        (["parse", "{clothed}", "-o", "{out}"], "--classes"),
        (["recommend", "--class", "t-shirt", "--betas", *["0"] * 30], "betas"),
        (["recommend", "--class", "t-shirt", "--betas", "1e30"], "finite values within ±10"),
        (["recommend", "--class", "t-shirt", "--params", "{scalar}"], "expected a list"),
        (["recommend", "--class", "t-shirt", "--params", "{posed}"], "expected pose"),
        # A scan is bare or clothed, and the command must be told which.
        (["recommend", "--class", "t-shirt", "--mesh", "{clothed}"], "say whether the scan"),
        (["recommend", "--class", "t-shirt", "--bare"], "go with --mesh"),
        (["recommend", "--mesh", "{clothed}", "--wearing", "pants"], "give --class"),
    ],
)
def test_bad_input_is_one_line(
    weights: Path,
    tmp_path: Path,
    sample: dict[str, Any],
    model: body.BodyModel,
    capsys: pytest.CaptureFixture[str],
    args: list[str],
    message: str,
) -> None:
    files = {
        "shirt": _mesh_file(
            tmp_path,
            sample["garments"]["t-shirt"],
            garments.template("t-shirt", model).faces,
            "shirt.obj",
        ),
        "clothed": _mesh_file(tmp_path, sample["registration"], model.faces.numpy(), "c.obj"),
        "missing": tmp_path / "missing.obj",
        "broken": tmp_path / "broken.obj",
        "out": tmp_path / "out",
    }
    files["broken"].write_text("v 1 2\nf 1 2 3\n")
    zero_pose = np.zeros((len(model.joint_names), 3)).tolist()
    for name, betas, pose in [("scalar", 0.5, zero_pose), ("posed", [0.5], [[0.0, 0.0]])]:
        files[name] = tmp_path / f"{name}.json"
        files[name].write_text(json.dumps({"betas": betas, "pose": pose, "trans": [0, 0, 0]}))
    assert main([arg.format(**files) for arg in args]) == 2
    # Progress bars (registration) redraw with carriage returns; the error
    # itself is one line.
    error = capsys.readouterr().err.split("\r")[-1]
    assert len(error.strip().splitlines()) == 1, error
    assert message in error
    assert "Traceback" not in error


def test_demo_writes_everything(weights: Path, tmp_path: Path) -> None:
    from sizer.apps.demo import run_demo

    result = run_demo(tmp_path / "demo", outfit=("t-shirt", "pants"), sizes=("M", "L"))
    for name in (
        "summary.md",
        "viewer.html",
        "input.png",
        "parsed.png",
        "resized-M.png",
        "resized-L.png",
        "sizes.png",
        "heatmap-t-shirt.png",
        "parse-error-pants.png",
        "meshes/t-shirt-L.obj",
        "meshes/pants-M-draped.obj",
        "meshes/body.obj",
        # The fit map of every size, whichever sizes were draped.
        *(f"fit-{name}-{size}.png" for name in ("t-shirt", "pants") for size in SIZES),
    ):
        assert (result.out / name).is_file(), name
    summary = (result.out / "summary.md").read_text()
    assert "| t-shirt | L |" in summary
    assert "**pants:" in summary
    # The physics' own advice (over the draped sizes) stands beside SizerNet's.
    assert summary.count("the draped garments give") == 2
    viewer = (result.out / "viewer.html").read_text()
    assert "http://" not in viewer
    assert "https://" not in viewer
    # The size switch over both draped sizes, each with its fit map as heat.
    assert '"size":"M"' in viewer
    assert '"size":"L"' in viewer
    assert '"heat":[' in viewer
