"""Table 2 on the tiny preset: the baselines score as their definitions
say, and an untrained SizerNet (which starts at the identity) scores as the
error margin."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from sizer import body, garments, metrics
from sizer.data import SizerDataset
from sizer.evaluation import resizing_markdown, resizing_table
from sizer.models import SizerNet


def test_resizing_table(tiny_dataset: Path) -> None:
    model = body.load("default")
    net = SizerNet(model, garments.template("t-shirt", model), hidden=16)
    rows = {
        row.garment_class: row
        for row in resizing_table(tiny_dataset, model, sizer_nets={"t-shirt": net})
    }
    assert sorted(rows) == ["pants", "t-shirt"]
    # Independent reference: every (other size -> held-out size) pair.
    dataset = SizerDataset(tiny_dataset)
    by_subject: dict[str, dict[str, tuple[np.ndarray, str]]] = defaultdict(dict)
    for index in range(len(dataset)):
        item = dataset[index]
        entry = dataset.entries[index]
        by_subject[item["subject"]][item["sizes"]["t-shirt"]] = (
            item["garments"]["t-shirt"].double().numpy(),
            entry.split,
        )
    margins, averages = [], []
    for sizes in by_subject.values():
        for size_out, (target, split) in sizes.items():
            if split != "test":
                continue
            others = [g for s, (g, _) in sizes.items() if s != size_out]
            for source in others:
                margins.append(float(metrics.v_err(source, target)))
                averages.append(float(metrics.v_err(np.mean(others, axis=0), target)))
    shirt = rows["t-shirt"]
    assert shirt.pairs == len(margins)
    assert shirt.scores["error margin"][0] == pytest.approx(np.mean(margins), rel=1e-6)
    assert shirt.scores["average"][0] == pytest.approx(np.mean(averages), rel=1e-6)
    assert shirt.scores["SizerNet"][0] == pytest.approx(shirt.scores["error margin"][0], abs=0.01)
    assert "SizerNet" not in rows["pants"].scores
    table = resizing_markdown(list(rows.values()))
    assert table.splitlines()[2].startswith("| pants |")
    assert "–" in table.splitlines()[2]


def test_sizer_eval_command(tiny_dataset: Path, tmp_path: Path) -> None:
    from sizer.cli import main
    from sizer.training import load_config, train
    from sizer.training.config import preset_path

    run = tmp_path / "runs" / "sizer-t-shirt"
    config = load_config(
        preset_path("sizer-smoke"),
        data=str(tiny_dataset),
        out=str(run),
        garment_class="t-shirt",
        epochs=1,
    )
    train(config)
    out = tmp_path / "tables"
    status = main(
        ["eval", "--data", str(tiny_dataset), "--out", str(out), "--models", str(tmp_path / "runs")]
    )
    assert status == 0
    table = (out / "table2.md").read_text()
    shirt = next(line for line in table.splitlines() if line.startswith("| t-shirt |"))
    assert "–" not in shirt  # the trained SizerNet was found and scored
    rows = (out / "table2.csv").read_text().splitlines()
    assert rows[0] == "garment,pairs,method,v_err_mm,a_err_percent"
    assert any(row.startswith("t-shirt,") and ",SizerNet," in row for row in rows)
    assert main(["eval", "--data", str(tmp_path / "nothing"), "--out", str(out)]) == 2


def test_a_run_config_says_which_column_its_network_fills() -> None:
    from sizer.evaluation import PARSING_METHODS, RESIZING_METHODS, table_method

    def config(task: str, garment_class: str = "t-shirt", **model: str) -> dict[str, object]:
        return {"task": task, "garment_class": garment_class, "model": model}

    assert table_method(config("sizer")) == "SizerNet"
    assert table_method(config("parser")) == "ParserNet local"
    assert table_method(config("parser", arch="dense")) == "ParserNet dense"
    assert table_method(config("parser", arch="fc")) == "FC"
    assert table_method(config("parser", "body")) is None
    assert table_method(config("poseshape", "")) is None
    methods = [config("sizer"), config("parser"), config("parser", arch="dense")]
    methods.append(config("parser", arch="fc"))
    for run in methods:
        assert table_method(run) in (*PARSING_METHODS, *RESIZING_METHODS)
