"""The family registry: a family registered from a test module (lap with squared costs) runs through
solve, a sweep and the report like a built-in one; the registry refuses collisions and bad names."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import squared_family  # registers lap-squared (tests/ is on sys.path, as for fault_solvers)

import allocbench
from allocbench.harness.sweep import SweepConfig, run_sweep

HERE = Path(__file__).resolve().parent


def _brute_force(costs: np.ndarray) -> float:
    n_uavs, n_tasks = costs.shape
    return min(sum(costs[i, p[i]] ** 2 for i in range(n_uavs))
               for p in itertools.permutations(range(n_tasks), n_uavs))


@pytest.mark.parametrize("seed", range(4))
def test_registered_family_solves_to_the_enumerated_optimum(seed: int) -> None:
    costs = np.random.default_rng(seed).uniform(1, 10, (4, 5))
    result = allocbench.solve(costs, problem=squared_family.NAME)  # its default exact solver
    assert result.solver == "squared-lsa" and result.family == squared_family.NAME
    assert result.proven and result.cost == pytest.approx(_brute_force(costs), rel=1e-12)
    # the lap optimum of the same matrix is a different assignment in general; never better squared
    lap = allocbench.solve(costs, solver="lsa")
    assert sum(costs[i, j] ** 2 for i, j in enumerate(lap.assignment)) >= result.cost - 1e-9


def test_registered_family_heuristic_is_counted_and_reproducible() -> None:
    costs = np.random.default_rng(7).uniform(1, 10, (5, 5))
    first = allocbench.solve(costs, problem=squared_family.NAME, solver=squared_family.sampler, seed=3, budget=300)
    again = allocbench.solve(costs, problem=squared_family.NAME, solver=squared_family.sampler, seed=3, budget=300)
    assert first.nfe == 300 and first.assignment == again.assignment and first.cost == again.cost
    assert first.cost >= _brute_force(costs) - 1e-9
    assert first.cost == pytest.approx(sum(costs[i, j] ** 2 for i, j in enumerate(first.assignment)))


def test_a_lap_solver_does_not_run_on_the_registered_family() -> None:
    with pytest.raises(ValueError, match="does not solve problem 'lap-squared'"):
        allocbench.solve(np.ones((2, 2)), problem=squared_family.NAME, solver="lsa")


def test_the_registry_refuses_a_taken_name_and_a_non_family() -> None:
    with pytest.raises(ValueError, match="already registered"):
        allocbench.register_family(squared_family.FAMILY)
    with pytest.raises(TypeError, match="takes a Family"):
        allocbench.register_family("lap")
    with pytest.raises(ValueError, match=r"unknown problem 'nope' \(expected one of lap, gap, bottleneck"):
        allocbench.get_family("nope")


def _instances(folder: Path) -> None:
    folder.mkdir()
    rng = np.random.default_rng(11)
    for k in range(2):
        doc = {"name": f"squared-{k}", "problem": squared_family.NAME,
               "uavs": rng.uniform(0, 100, (4, 2)).round(3).tolist(),
               "tasks": rng.uniform(0, 100, (4, 2)).round(3).tolist(), "models": ["euclidean"]}
        (folder / f"squared-{k}.json").write_text(json.dumps(doc))


def test_registered_family_runs_through_a_sweep_and_the_report(tmp_path: Path) -> None:
    _instances(tmp_path / "in")
    outcome = run_sweep(SweepConfig(instances=str(tmp_path / "in"), out=str(tmp_path / "out"), runs=3,
                                    solvers=("squared-lsa", "squared_family:sampler"), budget=200, workers=1,
                                    plots=False))
    assert not outcome.problems and not outcome.errors
    results = pd.read_csv(tmp_path / "out" / "results.csv")
    assert set(results["problem"]) == {squared_family.NAME}
    exact = results[results["solver"] == "squared-lsa"]
    assert len(exact) == 2 and exact["proven"].all()
    heuristic = results[results["solver"] == "squared_family:sampler"]
    assert len(heuristic) == 6 and (heuristic["nfe"] == 200).all()
    assert (heuristic["cost"] >= heuristic["optimum"] - 1e-9).all()
    for _, row in exact.iterrows():
        doc = json.loads((tmp_path / "in" / f"{row['instance']}.json").read_text())
        uavs, tasks = np.array(doc["uavs"]), np.array(doc["tasks"])
        distances = np.hypot(*(uavs[:, None, :] - tasks[None, :, :]).transpose(2, 0, 1))
        assert row["cost"] == pytest.approx(_brute_force(distances), rel=1e-9)
    report = (tmp_path / "out" / "report.md").read_text()
    assert f"## Problem family: {squared_family.NAME}" in report
    assert squared_family.FAMILY.summary in report
    assert squared_family.FAMILY.evidence in report


def test_registered_family_through_the_command_line(tmp_path: Path) -> None:
    _instances(tmp_path / "in")
    env = {**os.environ, "PYTHONPATH": f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    # naming the module's callable imports it, which registers its family and its exact solver
    done = subprocess.run([sys.executable, "-m", "allocbench", "run", "--instances", str(tmp_path / "in"),
                           "--solvers", "squared_family:sampler", "squared-lsa", "--runs", "2", "--budget", "100",
                           "--no-plots", "--workers", "1", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    results = pd.read_csv(tmp_path / "out" / "results.csv")
    assert set(results["solver"]) == {"squared_family:sampler", "squared-lsa"}
    assert results.loc[results["solver"] == "squared-lsa", "proven"].all()


def test_an_instance_of_an_unregistered_family_is_one_line(tmp_path: Path) -> None:
    (tmp_path / "x.json").write_text(json.dumps({"name": "x", "problem": "tsp", "uavs": [[0, 0]],
                                                 "tasks": [[1, 1]]}))
    done = subprocess.run([sys.executable, "-m", "allocbench", "solve", str(tmp_path / "x.json")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 2
    line, = done.stderr.strip().splitlines()
    assert "problem: unknown problem \"tsp\" (expected one of lap, gap, bottleneck" in line
