"""The README's Python examples run as written."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

README = Path(__file__).parents[1] / "README.md"


def test_quick_start_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, tiny_dataset: Path
) -> None:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "the README has no Python example"
    monkeypatch.chdir(tmp_path)
    # The data example makes the tiny preset; the session has made it
    # already, so `synthesize` finds every sample done.
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "tiny").symlink_to(tiny_dataset)
    for block in blocks:
        exec(compile(block, str(README), "exec"), {})
    assert os.path.exists("body.obj")


def test_the_layout_section_names_every_module_and_script() -> None:
    """Every module and subpackage of `src/sizer`, every benchmark, training
    script and doc appears (by its name) in the README's layout section."""
    text = README.read_text()
    layout = text[text.index("## Layout") :]
    layout = layout[: layout.index("\n## ", 1)]
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", layout))
    root = README.parent
    package = root / "src" / "sizer"
    names = {
        path.stem
        for path in package.rglob("*.py")
        if path.stem not in ("__init__", "__main__") and "weights" not in path.parts
    }
    names |= {path.name for path in package.iterdir() if (path / "__init__.py").is_file()}
    names |= {path.stem for path in (root / "benches").iterdir() if path.suffix in (".py", ".rs")}
    names |= {path.stem for path in (root / "training").glob("*.py")}
    names |= {path.stem for path in (root / "docs").glob("*.md")}
    missing = sorted(name for name in names if name not in words)
    assert not missing, f"the README's layout does not name {missing}"
