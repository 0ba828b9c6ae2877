"""The package's shape, held by tests: no import circle (imports inside functions too), no module
over 500 lines, and no module outside the families and their solvers that tests a family's name."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "allocbench"
MODULES = sorted(PACKAGE.rglob("*.py"))
BUILT_IN = ("lap", "gap", "bottleneck")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set[str]:
    """The allocbench modules ``path`` imports, anywhere in it (a package's __init__ is not counted
    for its own submodules: importing allocbench.x.y runs allocbench/__init__ for every module)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names if alias.name.startswith("allocbench")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("allocbench"):
                continue
            for alias in node.names:  # `from . import x` imports the module x
                found.add(f"{target}.{alias.name}" if f"{target}.{alias.name}" in KNOWN else target)
    return {m for m in found if m in KNOWN and m != name and m != "allocbench"}


KNOWN = {_module_name(p) for p in MODULES}


def _circle(graph: dict[str, set[str]]) -> list[str]:
    """A circle of ``graph`` (its nodes, the first repeated at the end), or [] if it has none."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(node: str) -> list[str]:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return []

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return []


def test_the_import_graph_has_no_circle() -> None:
    circle = _circle({_module_name(p): _imports(p) for p in MODULES})
    assert not circle, "import circle: " + " -> ".join(circle)


def _floor(module: str) -> str:
    """The folder a module lives in (solvers/ with its exact/, heuristics/ and libraries/ is one: its
    registry imports them), or the module itself at the top of the package."""
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (PACKAGE / parts[-1]).is_dir() else module


def test_the_folders_are_floors_no_folder_imports_one_that_imports_it() -> None:
    floors: dict[str, set[str]] = {}
    why: dict[tuple[str, str], str] = {}
    for path in MODULES:
        name = _module_name(path)
        for target in _imports(path):
            a, b = _floor(name), _floor(target)
            if a != b:
                floors.setdefault(a, set()).add(b)
                why.setdefault((a, b), f"{name} -> {target}")
    circle = _circle(floors)
    assert not circle, "folder circle: " + "; ".join(why[(x, y)] for x, y in zip(circle, circle[1:]))
    assert {"core", "geometry", "instances", "certify", "families", "solvers", "analysis", "report", "studies",
            "harness"} <= set(floors) | {b for bs in floors.values() for b in bs}


def test_the_circle_finder_finds_one() -> None:
    assert _circle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _circle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) == []


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_is_over_500_lines(path: Path) -> None:
    assert len(path.read_text().splitlines()) <= 500


def test_only_the_families_and_their_solvers_test_a_family_name() -> None:
    names = "|".join(BUILT_IN)
    pattern = re.compile(rf'(==|!=)\s*"({names})"|"({names})"\s*(==|!=)|\bin\s*\(\s*"({names})"|"({names})"\s+in\b')
    offenders = []
    for path in MODULES:
        relative = path.relative_to(PACKAGE)
        if relative.parts[0] in ("families", "solvers"):
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            if pattern.search(code):
                offenders.append(f"{relative}:{number}: {line.strip()}")
    assert not offenders, "\n".join(offenders)
