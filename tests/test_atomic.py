"""Atomic replacement: a reader sees a whole old or new file, a failed write
leaves the target untouched, and the leftovers of killed writers (and only
theirs) are recognised and removed."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sizer._atomic import remove_stale, replacing, temporary_name


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", ""])
    child.wait()
    return child.pid


def test_a_failed_write_leaves_the_target_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "file.txt"
    target.write_text("old")

    def fail_half_way() -> None:
        with replacing(target) as temporary:
            temporary.write_text("half")
            raise RuntimeError

    with pytest.raises(RuntimeError):
        fail_half_way()
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]
    with replacing(target) as temporary:
        temporary.write_text("new")
    assert target.read_text() == "new"


def test_only_the_leftovers_of_gone_writers_are_removed(tmp_path: Path) -> None:
    mine = temporary_name(tmp_path / "a.npz")
    host = mine.name.split(".")[-4]
    dead = tmp_path / f".a.npz.{host}.{_dead_pid()}.7.tmp"
    alive = tmp_path / f".b.npz.{host}.{os.getpid()}.7.tmp"
    elsewhere = tmp_path / ".c.npz.otherhost.1.7.tmp"
    forgotten = tmp_path / ".d.npz.otherhost.1.7.tmp"
    legacy = tmp_path / ".e.npz.12345.tmp"  # how sizer 0.1 named them
    for path in (dead, alive, elsewhere, forgotten, legacy):
        path.write_bytes(b"")
    an_hour_ago = time.time() - 3700
    os.utime(forgotten, (an_hour_ago, an_hour_ago))
    assert sorted(remove_stale(tmp_path)) == sorted([dead, forgotten, legacy])
    assert alive.exists()
    assert elsewhere.exists()
    assert remove_stale(tmp_path / "missing") == []
