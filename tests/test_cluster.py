"""Generation on Ray (`sizer data synth --ray`): a local instance of two
CPUs makes samples of the tiny preset byte for byte as the process pool
does, and a task whose worker dies is run again."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from sizer.data import read_manifest, synthesize
from sizer.data.synth.cluster import ray_imap

ray = pytest.importorskip("ray")
pytest.importorskip("newton")
# Ray's workers cannot import a test module: its functions travel by value.
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])


def _dies_once(job: tuple[str, int]) -> tuple[int, str | None]:
    """Kills its own worker process the first time it sees job 3."""
    marker, value = job
    if value == 3 and not os.path.exists(marker):
        Path(marker).write_text("killed")
        os._exit(1)
    return value * value, os.environ.get("RAYON_NUM_THREADS")


def test_a_task_whose_worker_dies_runs_again(tmp_path: Path) -> None:
    marker = str(tmp_path / "killed")
    results = sorted(ray_imap(_dies_once, [(marker, value) for value in range(6)], cpus=2))
    assert results == [(value * value, "1") for value in range(6)]
    assert Path(marker).exists()  # it did die once
    # Stopping: no task starts once asked, those in flight finish.
    jobs = [(marker, value) for value in range(6)]
    started = list(ray_imap(_dies_once, jobs, cpus=2, stop=lambda: True))
    assert started == []


def test_ray_makes_the_samples_the_process_pool_makes(tiny_dataset: Path, tmp_path: Path) -> None:
    # Two of the plan's nine samples (a shard), one Ray task each, two at once.
    manifest = synthesize(tmp_path, "tiny", seed=0, workers=2, shard=(0, 5), ray="")
    made = [entry.id for entry in manifest.samples]
    assert len(made) == 2
    original = {entry.id: entry for entry in read_manifest(tiny_dataset).samples}
    for entry in manifest.samples:
        assert entry.sha256 == original[entry.id].sha256, entry.id
    lines = (tmp_path / "timings.jsonl").read_text().splitlines()
    assert len(lines) == 2
