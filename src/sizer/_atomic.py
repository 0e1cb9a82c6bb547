"""Atomic file replacement: write beside the target under a temporary name,
then rename over it, so a reader sees the old file or the new one, whole.

The temporary name is unique per host, process and thread (writers of one
path in several threads or on several machines sharing a directory must not
share one), and starts with a dot and ends in `.tmp` so that the leftovers
of a killed writer can be recognised and removed by `remove_stale`.
"""

from __future__ import annotations

import contextlib
import os
import re
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

__all__ = ["remove_stale", "replacing", "temporary_name"]

# A write of any file this package makes takes seconds; a temporary this old
# belongs to a writer that is gone, whatever machine it ran on.
_STALE_SECONDS = 3600.0


# What `temporary_name` makes: .<name>.<host>.<pid>.<thread>.tmp
_TEMPORARY = re.compile(r"^\.(?P<name>.+)\.(?P<host>[^.]+)\.(?P<pid>\d+)\.(?P<thread>\d+)\.tmp$")


def _host() -> str:
    return socket.gethostname().replace(".", "-") or "host"


def temporary_name(path: Path) -> Path:
    """Where `replacing(path)` writes first."""
    return path.with_name(f".{path.name}.{_host()}.{os.getpid()}.{threading.get_native_id()}.tmp")


@contextlib.contextmanager
def replacing(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path to write; on leaving without an error it is
    renamed onto `path`; on an error it is removed and `path` is untouched."""
    target = Path(path)
    temporary = temporary_name(target)
    try:
        yield temporary
        os.replace(temporary, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def remove_stale(directory: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporaries in `directory` left by writers that are gone:
    a process of this host that no longer runs, any writer silent for an
    hour, and temporaries named as older versions of sizer named them (by
    pid alone). Returns what was removed."""
    folder = Path(directory)
    if not folder.is_dir():
        return []
    removed = []
    host, now = _host(), time.time()
    for candidate in folder.glob(".*.tmp"):
        match = _TEMPORARY.match(candidate.name)
        gone = match is None or (match["host"] == host and not _alive(int(match["pid"])))
        try:
            old = now - candidate.stat().st_mtime > _STALE_SECONDS
        except FileNotFoundError:
            continue
        if gone or old:
            with contextlib.suppress(FileNotFoundError):
                candidate.unlink()
            removed.append(candidate)
    return removed
