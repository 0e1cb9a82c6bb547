"""What the generator does with a sample whose simulation fails: a blow-up
is logged once and never retried (it is deterministic); a garment over its
wall-time budget is left unlogged for the next run (load, not the seed)."""

from __future__ import annotations

import logging
import shutil
from pathlib import Path
from typing import Any

import pytest

from sizer import body
from sizer.data import data_card, read_manifest, synthesize
from sizer.data.store import SampleEntry, read_timings
from sizer.data.synth import (
    PRESETS,
    SimulationFailedError,
    SimulationOverBudgetError,
    generate,
    plan,
)


@pytest.fixture
def tiny(tiny_dataset: Path) -> Path:
    return tiny_dataset


def _make_raising(
    error: Exception,
    entry: SampleEntry,
    position: int,
    out: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> generate.Made:
    """`generate._make` of the plan's sample at `position` with a simulator
    that raises `error`."""
    model = body.load("default")
    _, outfit = plan("tiny", 0, model)[position]

    def raising(*args: Any, **kwargs: Any) -> None:
        raise error

    monkeypatch.setattr(generate, "dress_sewn", raising)
    monkeypatch.setitem(generate._WORKER, "body", model)
    return generate._make((str(out), entry, outfit, PRESETS["tiny"], "cpu"))


def test_a_failed_sample_is_logged_left_out_and_not_retried(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    entries = read_manifest(tiny).samples
    failing = entries[7]
    # A simulation that blows up writes no file and reports why.
    error = SimulationFailedError("non-finite positions in the settling phase (step 3)")
    made = _make_raising(error, failing, 7, tmp_path, monkeypatch)
    assert made.id == failing.id
    assert made.failed == "non-finite positions in the settling phase (step 3)"
    assert made.unfinished is None
    assert not (tmp_path / failing.file).exists()
    generate._log_timings(tmp_path, iter([made]))
    # A rerun has the other eight to copy and does not try the failed one
    # again (it would need the simulator, which is patched to blow up).
    (tmp_path / "samples").mkdir()
    for entry in entries:
        if entry is not failing:
            shutil.copy(tiny / entry.file, tmp_path / entry.file)
    synthesize(tmp_path, "tiny", seed=0, workers=1)
    assert [e.id for e in read_manifest(tmp_path).samples] == [
        e.id for e in entries if e is not failing
    ]
    card = data_card(tmp_path)
    assert card.failed == {failing.id: made.failed}
    assert f"failed: 1 ({failing.id}: non-finite" in card.to_markdown()


def test_a_sample_over_its_time_budget_is_left_for_the_next_run(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    entries = read_manifest(tiny).samples
    slow = entries[4]
    error = SimulationOverBudgetError("over the 600 s budget in the closing phase (step 40)")
    with caplog.at_level(logging.WARNING, logger="sizer.data.synth.generate"):
        made = _make_raising(error, slow, 4, tmp_path, monkeypatch)
    assert made.id == slow.id
    assert made.failed is None
    assert "600 s budget" in str(made.unfinished)
    assert "the next run remakes it" in caplog.text
    assert not (tmp_path / slow.file).exists()
    # Machine load is no property of the sample: nothing is logged, so it is
    # neither failed on the card nor skipped by the next run.
    generate._log_timings(tmp_path, iter([made]))
    assert read_timings(tmp_path).failed == {}
    assert read_timings(tmp_path).seconds == {}
    (tmp_path / "samples").mkdir()
    for entry in entries:
        if entry is not slow:
            shutil.copy(tiny / entry.file, tmp_path / entry.file)
    caplog.clear()
    # The plan is all this checks: the pool is replaced by one that drapes nothing.
    monkeypatch.setattr(generate, "imap_unordered", lambda *args, **kwargs: iter(()))
    with caplog.at_level(logging.INFO, logger="sizer.data.synth.generate"):
        synthesize(tmp_path, "tiny", seed=0, workers=1)
    assert "1 to make (0 failed before)" in caplog.text
    assert slow.id not in {e.id for e in read_manifest(tmp_path).samples}
    assert data_card(tmp_path).failed == {}


def test_a_fault_in_the_code_leaves_the_sample_for_the_run_after_the_fix(
    tiny: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    """Not a simulation failure: an exception of the sample-making code
    (an empty body section once) is logged with its traceback, ends
    nothing and is not logged as failed."""
    entries = read_manifest(tiny).samples
    broken = entries[2]
    error = ValueError("zero-size array to reduction operation maximum which has no identity")
    with caplog.at_level(logging.ERROR, logger="sizer.data.synth.generate"):
        made = _make_raising(error, broken, 2, tmp_path, monkeypatch)
    assert made.failed is None
    assert made.unfinished == f"ValueError: {error}"
    assert "Traceback" in caplog.text
    assert "not made" in caplog.text
    assert not (tmp_path / broken.file).exists()
    generate._log_timings(tmp_path, iter([made]))
    assert read_timings(tmp_path).failed == {}
