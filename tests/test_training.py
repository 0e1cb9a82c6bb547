"""The training loop on the tiny preset: losses go down, logs and
checkpoints are written, a resumed run equals an uninterrupted one, two
DDP processes equal one, and bad configs or checkpoints are refused."""

from __future__ import annotations

import csv
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from sizer._atomic import temporary_name
from sizer.cli.train import main
from sizer.data import SampleEntry, write_manifest, write_sample
from sizer.training import TrainConfig, load_checkpoint, load_config, train
from sizer.training.config import preset_path

ROOT = Path(__file__).parents[1]


@pytest.mark.parametrize(
    ("task", "garment_class", "epochs", "drop"),
    [
        ("parser", "t-shirt", 8, 1.0),
        ("parser", "pants", 8, 1.0),
        ("parser", "body", 8, 1.0),
        # On the tiny preset's four sewn training samples the smoke SizerNet
        # moves slowly and noisily (one batch an epoch): its last five
        # epochs average 3-5 % below its first five.
        ("sizer", "t-shirt", 20, 0.97),
        ("poseshape", "", 8, 0.9),
    ],
)
def test_training_lowers_the_loss(
    tiny_dataset: Path, tmp_path: Path, task: str, garment_class: str, epochs: int, drop: float
) -> None:
    config = load_config(
        preset_path(f"{task}-smoke"),
        data=str(tiny_dataset),
        out=str(tmp_path),
        garment_class=garment_class,
        epochs=epochs,
        # With one training sample per size (as the tiny split can have) the
        # size prior is each pair's target exactly: the loss starts at
        # 2e-5 and can only rise. The loop is tested on the plain network.
        model={"size_prior": False} if task == "sizer" else None,
    )
    result = train(config)
    train_rows = [row for row in result.metrics if row.split == "train"]
    assert [row.epoch for row in train_rows] == list(range(epochs))
    losses = [row.loss for row in train_rows]
    assert losses[-1] < losses[0], losses
    if task == "sizer":
        # A trend, not single epochs: the window means and a fitted slope.
        assert np.mean(losses[-5:]) < drop * np.mean(losses[:5]), losses
        assert np.polyfit(np.arange(epochs), losses, 1)[0] < 0, losses
    else:
        # ParserNet leaves its exact cut-out start gradually (its softmax
        # branch learns first); the others move at once.
        assert losses[-1] < drop * losses[0], losses
    if task == "parser":
        # The schedule (4 + 4 of the 16 steps) has blended W into S.
        assert float(result.model.get_buffer("mix")) == 1.0
    with open(tmp_path / "metrics.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert {"epoch", "split", "loss", "v_err_mm"} <= set(rows[0])
    assert [(r["epoch"], r["split"]) for r in rows[:2]] == [("0", "train"), ("0", "test")]
    assert float(rows[-1]["v_err_mm"]) > 0
    assert list((tmp_path / "tensorboard").glob("events.out.tfevents.*"))
    checkpoint = load_checkpoint(tmp_path / "checkpoint.pt")
    assert checkpoint["epoch"] == epochs - 1
    assert checkpoint["config"]["task"] == task


def test_parser_schedule_goes_from_the_cut_out_to_the_softmax() -> None:
    from sizer import body
    from sizer.training.tasks import (
        BodyParserTask,
        FCParserTask,
        GarmentParserTask,
        ParserTask,
        make_task,
    )

    config = load_config(
        task="parser", data="d", out="o", garment_class="t-shirt", warmup_steps=3, ramp_steps=4
    )
    task = make_task(config, body.load("default"))
    assert isinstance(task, GarmentParserTask)
    mixes = [task.mix_at(step) for step in range(9)]
    assert mixes == [0.0, 0.0, 0.0, 0.25, 0.5, 0.75, 1.0, 1.0, 1.0]
    # One task per network: the FC baseline has no mix to schedule.
    fc = make_task(
        load_config(
            task="parser", data="d", out="o", garment_class="t-shirt", model={"arch": "fc"}
        ),
        body.load("default"),
    )
    assert isinstance(fc, FCParserTask)
    assert not fc.uses_mix
    body_config = load_config(task="parser", data="d", out="o", garment_class="body")
    assert isinstance(make_task(body_config, body.load("default")), BodyParserTask)
    assert issubclass(BodyParserTask, ParserTask)


def test_body_network_trains_on_the_regressors_smooth_body(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    base = {"data": str(tiny_dataset), "epochs": 1}
    train(load_config(preset_path("poseshape-smoke"), out=str(tmp_path / "poseshape"), **base))
    regressors = str(tmp_path / "poseshape" / "checkpoint.pt")
    config = load_config(
        preset_path("parser-smoke"),
        out=str(tmp_path / "body"),
        garment_class="body",
        regressors=regressors,
        **base,
    )
    rows = train(config).metrics
    assert all(np.isfinite(row.loss) for row in rows)
    assert {"vertex", "under"} <= set(rows[0].terms)
    with pytest.raises(ValueError, match="only the body network"):
        train(
            load_config(
                preset_path("parser-smoke"),
                out=str(tmp_path / "shirt"),
                garment_class="t-shirt",
                regressors=regressors,
                **base,
            )
        )
    with pytest.raises(ValueError, match="not a poseshape run"):
        train(
            load_config(
                preset_path("parser-smoke"),
                out=str(tmp_path / "again"),
                garment_class="body",
                regressors=str(tmp_path / "body" / "checkpoint.pt"),
                **base,
            )
        )


def test_body_truth_term_is_the_l1_to_the_true_body(tiny_dataset: Path) -> None:
    from torch.utils.data import default_collate

    from sizer import body
    from sizer.training.tasks import make_task

    # Only "truth" weighs: the loss is eq. 9 against the body under the cloth.
    weights = {"vertex": 0.0, "under": 0.0, "w": 0.0, "soft": 0.0, "truth": 1.0}
    config = load_config(
        task="parser", data=str(tiny_dataset), out="o", garment_class="body", weights=weights
    )
    task = make_task(config, body.load("default"))
    model = task.build_model()
    items = task.dataset("train")
    batch = default_collate([items[0], items[1]])
    result = task.step(model, batch)
    with torch.no_grad():
        smooth = task.body(batch["betas"], batch["pose"]).vertices
        predicted = model(batch["registration"], smooth_body=smooth, skin=batch["skin"]).vertices
    naive = (predicted - batch["body"]).abs().sum(dim=-1).mean()
    torch.testing.assert_close(result.loss.detach(), naive, rtol=1e-5, atol=0)
    assert result.terms["vertex"] == 0.0
    assert result.terms["truth"] > 0.0


def test_cosine_schedule_ends_near_zero(tiny_dataset: Path, tmp_path: Path) -> None:
    config = load_config(
        preset_path("sizer-smoke"),
        data=str(tiny_dataset),
        out=str(tmp_path),
        garment_class="t-shirt",
        epochs=2,
        batch_size=2,
        lr_schedule="cosine",
    )
    train(config)
    checkpoint = load_checkpoint(tmp_path / "checkpoint.pt")
    from sizer.data import SizePairs

    pairs = min(config.max_samples, len(SizePairs(tiny_dataset, "t-shirt", split="train")))
    steps = -(-pairs // config.batch_size) * config.epochs
    last = checkpoint["optimiser"]["param_groups"][0]["lr"]
    expected = config.lr * 0.5 * (1 + np.cos(np.pi * (steps - 1) / steps))
    assert last == pytest.approx(expected, rel=1e-9)
    assert last < 0.2 * config.lr


class _KilledError(Exception):
    pass


@pytest.mark.parametrize(
    ("preset", "options"),
    [("sizer-smoke", {}), ("parser-smoke", {"lr_schedule": "cosine", "batch_size": 2})],
)
def test_resume_equals_an_uninterrupted_run(
    tiny_dataset: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    preset: str,
    options: dict[str, object],
) -> None:
    from sizer.training import checkpoint, loop

    def config(out: Path) -> TrainConfig:
        return load_config(
            preset_path(preset),
            data=str(tiny_dataset),
            out=str(out),
            garment_class="t-shirt",
            epochs=3,
            **options,
        )

    whole = train(config(tmp_path / "whole"))
    # Killed right after epoch 0's checkpoint: it is all that is left.

    def save_then_die(path: Path, content: dict[str, object]) -> None:
        checkpoint.save_checkpoint(path, content)
        raise _KilledError

    monkeypatch.setattr(loop, "save_checkpoint", save_then_die)
    with pytest.raises(_KilledError):
        train(config(tmp_path / "parts"))
    monkeypatch.undo()
    (tmp_path / "parts" / "metrics.csv").write_text("epoch,split\n0,train\n")  # a torn log
    # The empty temporary a kill during torch.save leaves behind.
    dead = subprocess.Popen([sys.executable, "-c", ""])
    dead.wait()
    host = temporary_name(tmp_path / "x").name.split(".")[-4]
    leftover = tmp_path / "parts" / f".checkpoint.pt.{host}.{dead.pid}.1.tmp"
    leftover.write_bytes(b"")
    resumed = train(config(tmp_path / "parts"), resume=True)
    assert not leftover.exists()
    for name, value in whole.model.state_dict().items():
        assert torch.equal(value, resumed.model.state_dict()[name]), name
    assert resumed.metrics == whole.metrics
    assert (tmp_path / "parts" / "metrics.csv").read_text() == (
        tmp_path / "whole" / "metrics.csv"
    ).read_text()


def test_a_checkpoint_from_another_model_is_refused(tiny_dataset: Path, tmp_path: Path) -> None:
    base = {"data": str(tiny_dataset), "out": str(tmp_path), "epochs": 1}
    train(load_config(preset_path("parser-smoke"), garment_class="t-shirt", **base))
    with pytest.raises(
        ValueError,
        match="checkpoint is for garment_class 't-shirt', but this run's garment_class is 'pants'",
    ):
        train(load_config(preset_path("parser-smoke"), garment_class="pants", **base), resume=True)
    with pytest.raises(ValueError, match="checkpoint is for model"):
        train(
            load_config(
                preset_path("parser-smoke"), garment_class="t-shirt", model={"hidden": 16}, **base
            ),
            resume=True,
        )


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def test_two_ddp_processes_equal_one(tiny_dataset: Path, tmp_path: Path) -> None:
    arguments = [
        "--data",
        str(tiny_dataset),
        "--preset",
        "parser-smoke",
        "--garment-class",
        "t-shirt",
        "--epochs",
        "1",
    ]
    assert main("parser", [*arguments, "--out", str(tmp_path / "one")]) == 0
    environment = {**os.environ, "OMP_NUM_THREADS": "1"}
    subprocess.run(
        [
            sys.executable,
            "-m",
            "torch.distributed.run",
            "--nproc_per_node",
            "2",
            "--master_port",
            str(free_port()),
            str(ROOT / "training" / "train_parser.py"),
            *arguments,
            "--out",
            str(tmp_path / "two"),
        ],
        check=True,
        env=environment,
        capture_output=True,
    )
    one = load_checkpoint(tmp_path / "one" / "checkpoint.pt")
    two = load_checkpoint(tmp_path / "two" / "checkpoint.pt")
    # The same samples in every step, split over two ranks whose gradients
    # DDP averages: the same updates up to float summation order. Adam
    # divides by the gradient's scale, so where a gradient is near zero that
    # order shows: one weight of 476,700 was 1.5e-6 off, and on other data one
    # of 238,350 a whole step (8.8e-4: a near-zero gradient's sign flipped).
    # So: all but one in 10,000 weights close, none off by more than a few
    # of Adam's steps (each at most the learning rate).
    off, count = 0, 0
    for name, value in one["model"].items():
        close = torch.isclose(two["model"][name], value, atol=1e-5, rtol=1e-4)
        off += int((~close).sum())
        count += close.numel()
        assert (two["model"][name] - value).abs().max() < 1e-2, name
    assert off <= count // 10_000
    assert two["metrics"][0]["loss"] == pytest.approx(one["metrics"][0]["loss"], rel=1e-5)


class _RunsACommand:
    """A pickle payload that runs a shell command when unpickled."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return os.system, (f"touch {self.marker}",)


def test_a_crafted_checkpoint_cannot_run_code(tmp_path: Path) -> None:
    from sizer.training import load_model
    from sizer.training.export import export_weights

    marker = tmp_path / "ran"
    checkpoint = tmp_path / "run" / "checkpoint.pt"
    checkpoint.parent.mkdir()
    torch.save({"identity": {}, "config": _RunsACommand(marker)}, checkpoint)
    with pytest.raises(ValueError, match="unreadable checkpoint"):
        load_checkpoint(checkpoint)
    with pytest.raises(ValueError, match="unreadable checkpoint"):
        load_model(checkpoint, None)
    with pytest.raises(ValueError, match="unreadable checkpoint"):
        export_weights(checkpoint, tmp_path / "w.pt")
    assert not marker.exists()


def test_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="task: expected one of"):
        load_config(task="fitting", data="d", out="o")
    with pytest.raises(ValueError, match="needs a garment_class"):
        load_config(task="parser", data="d", out="o")
    with pytest.raises(ValueError, match="unknown preset 'huge'"):
        preset_path("huge")
    bad = tmp_path / "bad.toml"
    bad.write_text('task = "parser"\nepoch = 3\n')
    with pytest.raises(ValueError, match=r"unknown keys \['epoch'\]"):
        load_config(bad)
    with pytest.raises(ValueError, match=r"weights: unknown terms \['volume'\]"):
        train(
            load_config(
                task="sizer",
                garment_class="t-shirt",
                data="d",
                out=str(tmp_path),
                weights={"volume": 1.0},
            )
        )
    # A dataset made for another body model: its vertex count is named.
    entry = SampleEntry(
        id="a", subject="s0", garments={"t-shirt": "M"}, split="train", file="samples/a.npz", seed=0
    )
    arrays = {
        "registration": np.zeros((6890, 3), np.float32),
        "body": np.zeros((6890, 3), np.float32),
        "betas": np.zeros(10),
        "pose": np.zeros((24, 3)),
        "trans": np.zeros(3),
        "garment/t-shirt": np.zeros((10, 3), np.float32),
    }
    write_sample(tmp_path / "smpl", entry, arrays)  # type: ignore[arg-type]
    write_manifest(tmp_path / "smpl", "smpl", {}, [entry])
    config = load_config(
        preset_path("poseshape-smoke"), data=str(tmp_path / "smpl"), out=str(tmp_path / "run")
    )
    with pytest.raises(ValueError, match="registration has 6890 vertices, the body model 13348"):
        train(config)
    status = main(
        "parser", ["--data", "d", "--out", "o", "--garment-class", "t-shirt", "--preset", "huge"]
    )
    assert status == 2


def test_fc_baseline_starts_at_the_template_and_trains(tiny_dataset: Path, tmp_path: Path) -> None:
    from sizer import body, garments
    from sizer.baselines import FCParser

    model = body.load("default")
    template = garments.template("t-shirt", model)
    betas, pose = model.sample_betas(2, seed=1), torch.zeros(2, model.num_joints, 3)
    with torch.no_grad():
        start = FCParser(model, template, hidden=8)(model(betas, pose).vertices, betas, pose)
    expected = garments.garment_vertices(model, template, betas, pose)
    torch.testing.assert_close(start, expected)
    config = load_config(
        preset_path("parser-smoke"),
        data=str(tiny_dataset),
        out=str(tmp_path),
        garment_class="t-shirt",
        model={"arch": "fc"},
        # The ramp from the template to the network (steps 4-8) costs a
        # bump on the sewn garments, which lie far from the template.
        epochs=12,
    )
    losses = [row.loss for row in train(config).metrics if row.split == "train"]
    assert losses[-1] < 0.9 * losses[0], losses
