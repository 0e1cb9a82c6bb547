"""The import graph of the package runs one way: no subpackage imports,
directly or through others, one that imports it back. Imports inside
functions count as well (hiding a cycle in a function does not remove it).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import sizer

PACKAGE = Path(sizer.__file__).parent


def _unit(module: str) -> str:
    """The first level below `sizer` (`sizer.models.parser` -> `models`)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _module_name(path: Path) -> str:
    parts = ("sizer", *path.relative_to(PACKAGE).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """Every `sizer.*` module or name `path` imports, anywhere in it."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module)
            # `from sizer import body` imports the subpackage `body`.
            if node.module == "sizer":
                found.update(f"sizer.{alias.name}" for alias in node.names)
    return {name for name in found if name == "sizer" or name.startswith("sizer.")}


def package_graph() -> dict[str, set[str]]:
    """Subpackage (or top-level module) -> the ones it imports. Private
    leaf modules (`_core`, `_arrays`, ...) import nothing of the package
    and are left out; so is the package root, which re-exports."""
    graph: dict[str, set[str]] = {}
    for path in PACKAGE.rglob("*.py"):
        source = _unit(_module_name(path))
        if not source:
            continue
        targets = {_unit(name) for name in _imports(path)}
        graph.setdefault(source, set()).update(
            target for target in targets if target and target != source
        )
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str]:
    """One cycle of `graph` as a path, or [] when there is none."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str]:
        state[node] = 1
        path.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                return [*path[path.index(target) :], target]
            if target not in state:
                found = visit(target)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return []

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return []


def test_the_cycle_finder_finds_cycles() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) == []
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]


def test_the_package_has_no_import_cycle() -> None:
    graph = package_graph()
    assert {"models", "training", "data", "apps", "body"} <= set(graph)
    assert _cycle(graph) == []


def test_networks_load_without_the_trainer() -> None:
    graph = package_graph()
    below_models: set[str] = set()
    frontier = {"models"}
    while frontier:
        below_models |= frontier
        frontier = {t for node in frontier for t in graph.get(node, ())} - below_models
    assert "training" not in below_models, sorted(below_models)


def _loaded_after(code: str) -> set[str]:
    """The top-level modules a fresh interpreter has loaded after `code`."""
    import subprocess
    import sys

    script = (
        f"{code}\nimport sys\nprint(' '.join(sorted({{m.split('.')[0] for m in sys.modules}})))"
    )
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    )
    return set(result.stdout.split())


def test_import_sizer_loads_no_torch_until_a_torch_feature_is_used() -> None:
    assert "torch" not in _loaded_after("import sizer")
    assert "torch" not in _loaded_after("import sizer; sizer.io.load_mesh")
    assert "torch" in _loaded_after("import sizer; sizer.body.load")


def test_the_command_line_builds_without_torch_or_numpy() -> None:
    loaded = _loaded_after("from sizer.cli import build_parser; build_parser()")
    assert not {"torch", "numpy"} & loaded, sorted({"torch", "numpy"} & loaded)


def test_lazy_names_are_the_modules_own() -> None:
    import sizer
    from sizer import geometry, io

    assert sizer.MeshBVH is geometry.MeshBVH
    assert sizer.load_mesh is io.load_mesh
    assert sizer.metrics.v_err is not None
    assert set(sizer.__all__) <= set(dir(sizer))
    with pytest.raises(AttributeError, match="no_such_name"):
        sizer.no_such_name  # noqa: B018
