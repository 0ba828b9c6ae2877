"""Code identity and provenance: which code made a run (so a changed solver is never reused), and where."""

from __future__ import annotations

import functools
import hashlib
import inspect
import json
import os
import platform
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

PACKAGE = Path(__file__).resolve().parents[1]
# The folders whose code decides a run's result, and the solve() that runs it (distance code is
# covered by the matrix hash): the core, the families, the certificates and every solver.
_RUN_CODE = ("core", "families", "certify", "solvers", "api.py")


def _digest(*parts: bytes) -> str:
    h = hashlib.sha256()
    for part in parts:
        h.update(len(part).to_bytes(8, "little"))
        h.update(part)
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=1)
def run_code_hash() -> str:
    """Hash of the source of every allocbench module that decides a run's result."""
    files: list[Path] = []
    for name in _RUN_CODE:
        target = PACKAGE / name
        files += sorted(target.rglob("*.py")) if target.is_dir() else [target]
    return _digest(*(str(p.relative_to(PACKAGE)).encode() + b"\0" + p.read_bytes() for p in files))


def callable_source_hash(function: Any) -> str:
    """Hash of the source of a user callable's module and of the helper modules it has loaded from
    beside it (its folder, or its top package's): editing a helper makes a new solver too."""
    name = getattr(function, "__module__", "") or ""
    module = sys.modules.get(name)
    try:
        path = inspect.getsourcefile(module) if module is not None else inspect.getsourcefile(function)
        if path and os.path.exists(path):
            top = sys.modules.get(name.split(".")[0])
            top_file = getattr(top, "__file__", None) if "." in name else None
            root = Path(top_file).resolve().parent if top_file else Path(path).resolve().parent
            files = sorted({Path(path).resolve(), *_helpers(root)})
            return _digest(*(str(f.relative_to(root) if f.is_relative_to(root) else f).encode() + b"\0" + f.read_bytes()
                             for f in files))
        return _digest(inspect.getsource(function).encode())
    except (TypeError, OSError):
        # no source to hash (built in C, or typed at a prompt): an identity that never matches again
        return "unhashable-" + os.urandom(8).hex()


def _helpers(root: Path) -> list[Path]:
    """Source files of the loaded modules below ``root``, but for allocbench's own and installed ones."""
    found = []
    for module in list(sys.modules.values()):
        file = getattr(module, "__file__", None)
        if not file or not file.endswith(".py"):
            continue
        path = Path(file).resolve()
        if path.is_relative_to(root) and not path.is_relative_to(PACKAGE) and "site-packages" not in path.parts:
            found.append(path)
    return found


def code_identity(spec: Any) -> str:
    """The identity a stored run must match to be reused: version, run code, parameters, and for a
    user callable the source of its module."""
    from allocbench import __version__
    parts = [__version__.encode(), run_code_hash().encode(),
             json.dumps(spec.params, sort_keys=True, default=str).encode()]
    if not spec.builtin:
        parts.append(callable_source_hash(spec.function).encode())
    if getattr(spec, "requires", ()):  # another library's optimizer: its release decides the run
        from allocbench.solvers.libraries.common import library_version
        parts += [f"{library} {library_version(library)}".encode() for library in spec.requires]
    return _digest(*parts)


@functools.lru_cache(maxsize=1)
def git_state() -> tuple[str | None, bool | None]:
    """(commit, dirty) of the checkout allocbench runs from; dirty means the code differs from the
    commit (the package and pyproject; regenerated outputs do not count). (None, None) outside git."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=PACKAGE, capture_output=True, text=True,
                                timeout=5).stdout.strip() or None
        if not commit:
            return None, None
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".",
                                     "../pyproject.toml"], cwd=PACKAGE, capture_output=True, text=True,
                                    timeout=5).stdout.strip())
        return commit, dirty
    except (OSError, subprocess.SubprocessError):
        return None, None


def provenance(config: dict[str, Any]) -> dict[str, Any]:
    """Version, commit (and dirty flag), run-code hash, machine, library versions, UTC time, configuration."""
    from allocbench import __version__
    from allocbench.solvers.libraries.common import library_version
    libs = {lib: library_version(lib) for lib in ("numpy", "scipy", "pandas", "cvxpy", "highspy", "ortools",
                                                   "matplotlib", "numba", "pymoo", "nevergrad", "deap", "ioh")}
    commit, dirty = git_state()
    return dict(allocbench_output="provenance", allocbench=__version__, commit=commit, dirty=dirty,
                run_code=run_code_hash(), python=platform.python_version(),
                machine=f"{platform.system()} {platform.machine()}, {platform.processor() or 'cpu'}",
                cpus=os.cpu_count(), libraries=libs,
                utc=datetime.now(timezone.utc).isoformat(timespec="seconds"), config=config)
