"""A kernel's first compile never counts against a run: cold and warm caches give the same runs."""

from __future__ import annotations

import json
import shutil
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pytest
from helpers import PAPER, run_cli

import allocbench
from allocbench.core import compiled
from allocbench.solvers import SOLVERS, warmup


def test_a_cold_cache_changes_no_result_in_run_or_solve(tmp_path):
    """The README's main job on a cold numba cache under a short time limit: the compile happens
    before any run's clock, so every paper-de run spends its whole budget, and `solve` on the warm
    cache reproduces each stored run from its seed."""
    cache = tmp_path / "numba-cache"
    instances = tmp_path / "instances"
    instances.mkdir()
    shutil.copy(PAPER / "complex-two-zones.json", instances)
    env = {"NUMBA_CACHE_DIR": str(cache)}
    proc = run_cli("run", "--instances", instances, "--solvers", "paper-de", "--models", "fast", "--runs", "2",
                   "--time-limit", "2", "--workers", "2", "--no-plots", "--no-open-readings", "--out", tmp_path / "out",
                   env_extra=env)
    assert proc.returncode == 0, proc.stderr
    assert "compiled" in proc.stderr and "paper-de for lap ready after" in proc.stderr  # the compile is said
    rows = pd.read_csv(tmp_path / "out" / "results.csv")
    rows = rows[rows.solver == "paper-de"]
    assert len(rows) == 2 and set(rows.status) == {"feasible"} and set(rows.nfe) == {20_000}
    for row in rows.itertuples():
        warm = run_cli("solve", instances / "complex-two-zones.json", "--model", "fast", "--solver", "paper-de",
                       "--seed", int(row.seed), "--time-limit", "2", "--json", env_extra=env)
        assert warm.returncode == 0, warm.stderr
        assert "compiled" not in warm.stderr  # loaded from the cache the sweep filled
        out = json.loads(warm.stdout)
        assert out["nfe"] == 20_000 and out["cost"] == pytest.approx(row.cost, rel=1e-12)


def test_solve_on_a_cold_cache_spends_its_budget(tmp_path):
    """The case of the report: on a cold cache `solve --time-limit` stopped paper-de after 100
    evaluations, because the compile ran inside the run's time limit."""
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cold")}
    args = ("solve", PAPER / "complex-two-zones.json", "--model", "fast", "--solver", "paper-de", "--seed", "7",
            "--time-limit", "1", "--json")
    cold = run_cli(*args, env_extra=env)
    warm = run_cli(*args, env_extra=env)
    assert cold.returncode == 0 and warm.returncode == 0, cold.stderr + warm.stderr
    assert "compiled" in cold.stderr and "compiled" not in warm.stderr
    first, second = json.loads(cold.stdout), json.loads(warm.stdout)
    assert first["nfe"] == second["nfe"] == 20_000
    assert first["cost"] == second["cost"] and first["assignment"] == second["assignment"]
    assert first["seconds"] < 30  # the compile is not part of the run's time


def test_a_kernel_that_cannot_compile_falls_back_to_numpy_with_a_warning(monkeypatch):
    import numba.core.errors

    import allocbench.solvers.heuristics.paper_de_kernel as kernel_module
    costs = np.random.default_rng(3).uniform(1, 100, (9, 9))
    reference = allocbench.solve(costs, solver="paper-de", seed=11, budget=3_000)

    def broken(*args, **kwargs):
        raise numba.core.errors.TypingError("cannot type this on this platform")
    monkeypatch.setattr(kernel_module, "de_generations", broken)
    monkeypatch.setattr(compiled, "_OFF", [])
    monkeypatch.setattr(warmup, "_READY", set())
    said: list[str] = []
    warmup.prepare(SOLVERS["paper-de"], "lap", allocbench.solve, say=said.append)
    assert compiled.switched_off() and any(text.startswith("warning: numba could not compile paper-de") for text in said)
    fallback = allocbench.solve(costs, solver="paper-de", seed=11, budget=3_000)
    assert (fallback.cost, fallback.assignment, fallback.nfe) == (reference.cost, reference.assignment, reference.nfe)


@dataclass(frozen=True)
class _Spec:
    name: str
    matrix_hash: str = "m"


def test_a_run_deadline_starts_after_its_preparation():
    """A worker that spends longer preparing than its run may take is not killed for it; one that
    overruns its run is killed, and the message says it was the run, not a compile."""
    from allocbench.harness.workers import WorkerPool

    def prepare(spec, matrix):
        time.sleep(1.5 if spec.name == "slow-compile" else 0.0)

    def execute(spec, matrix):
        if spec.name == "hang":
            time.sleep(30)
        return {"spec": spec.name}

    def failed(spec, status, message, seconds):
        return {"spec": spec.name, "status": status, "message": message}
    pool = WorkerPool(1, {"m": np.zeros((1, 1))}, execute, failed, kill_after=lambda spec: 1.0, prepare=prepare)
    records = list(pool.map([_Spec("slow-compile"), _Spec("hang")]))
    assert records[0] == {"spec": "slow-compile"}
    assert records[1]["status"] == "timeout" and "the run (not a compile)" in records[1]["message"]
