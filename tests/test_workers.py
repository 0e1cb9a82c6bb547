"""The generator's worker processes: killed with their generator, however
it is killed, and no named semaphore left behind."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("newton")


def _children(pid: int) -> list[int]:
    found = []
    for status in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = status.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(status.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_generator_leaves_no_worker_and_no_semaphore(tmp_path: Path) -> None:
    import signal
    import time

    main = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sizer",
            "data",
            "synth",
            "--preset",
            "tiny",
            "--out",
            str(tmp_path),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        workers: list[int] = []
        while time.monotonic() < deadline and not workers:
            time.sleep(0.5)
            workers = [
                pid
                for pid in _children(main.pid)
                if b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes()
            ]
        assert workers, "no worker started"
        time.sleep(5)  # the worker is draping now
        ours = [main.pid, *_children(main.pid)]
        # A named semaphore still linked (one already unlinked, such as
        # tqdm's lock, shows as "(deleted)" and goes with its process).
        mapped = [
            pid
            for pid in ours
            for line in Path(f"/proc/{pid}/maps").read_text().splitlines()
            if "/dev/shm/sem." in line and not line.endswith("(deleted)")
        ]
        assert not mapped, "named semaphores outlive a killed run"
    finally:
        main.send_signal(signal.SIGKILL)
        main.wait()
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.2)
    assert not any(_alive(pid) for pid in workers), "the worker outlived its generator"
