"""Shared fixtures; hypothesis runs derandomized so every CI run checks the same examples."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile("deterministic", derandomize=True, database=None, deadline=None, max_examples=60,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("deterministic")


@pytest.fixture
def write_instance(tmp_path):
    """Write a JSON document (or raw text) as an instance file and return its path."""
    def write(doc, name: str = "case.json") -> Path:
        path = tmp_path / name
        path.write_text(doc if isinstance(doc, str) else json.dumps(doc))
        return path
    return write


@pytest.fixture(scope="session", autouse=True)
def warm_numba_cache():
    """Compile (or load) every compiled solver's kernels once per session, into numba's on-disk
    cache, so the CLI subprocesses the tests start load them instead of compiling (and so their
    stderr holds only what the test reads). A test of the cold path uses its own NUMBA_CACHE_DIR."""
    from allocbench.api import solve
    from allocbench.solvers import SOLVERS
    from allocbench.solvers.warmup import prepare
    for spec in SOLVERS.values():
        if spec.compiled:
            for family in spec.families:
                prepare(spec, family, solve, n_tasks=10_000, say=lambda text: None)
    yield
