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
    import os

    from allocbench.api import solve
    from allocbench.solvers import SOLVERS
    from allocbench.solvers.warmup import prepare
    work = [(spec, family) for spec in SOLVERS.values() if spec.compiled for family in spec.families]
    # On a cold cache each xdist worker would compile every kernel itself: worker k of n starts k/n of
    # the way down the list instead, so the workers compile different kernels at once and each loads
    # the rest from the cache the others wrote (numba writes a cache file whole, by a rename)
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    start = len(work) * int(worker.removeprefix("gw") or 0) // max(count, 1)
    for spec, family in work[start:] + work[:start]:
        prepare(spec, family, solve, n_tasks=10_000, say=lambda text: None)
    yield
