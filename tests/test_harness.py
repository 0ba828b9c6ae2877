"""The harness: seeds independent of scheduling, failures as data, Dask, cross-checks, the store."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from helpers import PAPER, simple_doc

from allocbench import cli
from allocbench.core.result import SolveResult
from allocbench.harness.execution import execute
from allocbench.harness.planning import derive_seed, find_instance_files, plan_runs
from allocbench.harness.store import ResultStore
from allocbench.harness.sweep import SweepConfig, run_sweep
from allocbench.solvers import SOLVERS
from allocbench.solvers.base import register


@pytest.fixture
def folder(tmp_path):
    inst = tmp_path / "instances"
    inst.mkdir()
    for k in range(3):
        doc = simple_doc(name=f"i{k}", tasks=[[100, 0 + k], [100, 10 + 2 * k]])
        (inst / f"i{k}.json").write_text(json.dumps(doc))
    return inst


def test_seed_derivation_is_stable_and_distinct():
    a = derive_seed(0, "inst", "exact", "paper-de", 3)
    assert a == derive_seed(0, "inst", "exact", "paper-de", 3)
    others = {derive_seed(0, "inst", "exact", "paper-de", r) for r in range(50)}
    others |= {derive_seed(1, "inst", "exact", "paper-de", 3), derive_seed(0, "inst", "fast", "paper-de", 3),
               derive_seed(0, "inst", "exact", "memetic-de", 3), derive_seed(0, "other", "exact", "paper-de", 3)}
    assert len(others) == 54


def test_results_do_not_depend_on_scheduling(folder, tmp_path):
    def sweep(out, workers, seed=0):
        run_sweep(SweepConfig(instances=str(folder), out=str(out), solvers=("lsa", "paper-de", "memetic-de"),
                              runs=4, seed=seed, budget=1500, workers=workers, plots=False))
        return pd.read_csv(out / "results.csv").drop(columns=["seconds", "certificate_s"])
    serial, parallel = sweep(tmp_path / "s", 1), sweep(tmp_path / "p", 2)
    pd.testing.assert_frame_equal(serial, parallel)
    assert not sweep(tmp_path / "other-seed", 1, seed=1)["seed"].equals(serial["seed"])


def test_dask_scheduler_gives_the_same_results(folder, tmp_path):
    distributed = pytest.importorskip("distributed")  # a declared test dependency; see pyproject
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        run_sweep(SweepConfig(instances=str(folder), out=str(tmp_path / "d"), solvers=("lsa", "paper-de"),
                              runs=3, budget=1000, scheduler=cluster.scheduler_address, plots=False))
    run_sweep(SweepConfig(instances=str(folder), out=str(tmp_path / "l"), solvers=("lsa", "paper-de"),
                          runs=3, budget=1000, workers=1, plots=False))
    dask_rows = pd.read_csv(tmp_path / "d" / "results.csv").drop(columns=["seconds", "certificate_s"])
    local_rows = pd.read_csv(tmp_path / "l" / "results.csv").drop(columns=["seconds", "certificate_s"])
    pd.testing.assert_frame_equal(dask_rows, local_rows)


@pytest.fixture
def temporary_solvers():
    added = []

    def add(name, kind, function, **kw):
        register(name, kind, "test solver", **kw)(function)
        added.append(name)
    yield add
    for name in added:
        SOLVERS.pop(name)


def test_a_failing_solver_becomes_data_and_the_run_goes_on(folder, tmp_path, temporary_solvers):
    def explode(problem, rng):
        raise RuntimeError("boom")
    temporary_solvers("test-explode", "heuristic", explode)
    outcome = run_sweep(SweepConfig(instances=str(folder), out=str(tmp_path / "o"), models=("euclidean",),
                                    solvers=("lsa", "test-explode"), runs=2, workers=1, plots=False))
    results = pd.read_csv(tmp_path / "o" / "results.csv")
    failed = results[results["solver"] == "test-explode"]
    assert len(failed) == 6 and (failed["status"] == "error").all()
    assert failed["message"].str.contains("RuntimeError: boom").all()
    assert (results[results["solver"] == "lsa"]["success"]).all() and outcome.problems == []


def test_a_lying_exact_solver_fails_the_cross_check_and_exits_1(folder, tmp_path, temporary_solvers):
    def liar(problem, rng):
        from scipy.optimize import linear_sum_assignment
        _, cols = linear_sum_assignment(problem.costs)
        cols[[0, 1]] = cols[[1, 0]]  # one swap from the unique optimum: strictly worse, yet "optimal"
        return SolveResult(assignment=tuple(int(j) for j in cols), cost=0.0, status="optimal")
    temporary_solvers("test-liar", "exact", liar)
    code = cli.main(["run", "--instances", str(folder), "--out", str(tmp_path / "o"), "--solvers", "lsa",
                     "test-liar", "--models", "euclidean", "--workers", "1", "--no-plots"])
    assert code == 1
    report = (tmp_path / "o" / "report.md").read_text()
    head = report.split("## Cross-checks", 1)[1].split("##", 1)[0]
    assert "**FAILED**" in head and "test-liar claims optimal" in head and "exact solvers disagree" in head


def test_milp_solvers_are_skipped_above_the_size_limit(folder, tmp_path):
    run_sweep(SweepConfig(instances=str(folder), out=str(tmp_path / "o"), models=("euclidean",),
                          solvers=("lsa", "milp-cvxpy"), runs=1, workers=1, milp_max_pairs=3, plots=False))
    results = pd.read_csv(tmp_path / "o" / "results.csv")
    skipped = results[results["solver"] == "milp-cvxpy"]
    assert (skipped["status"] == "skipped").all() and skipped["message"].str.contains("3-pair limit").all()


def test_time_limit_is_recorded(tmp_path):
    rng = np.random.default_rng(0)
    costs = rng.uniform(0, 1, (60, 60))
    (tmp_path / "big.json").write_text(json.dumps({"name": "big", "costs": costs.tolist()}))
    plan = plan_runs(find_instance_files(tmp_path), ["milp-ortools"], 1, 0, time_limit_s=1e-6, milp_max_pairs=10**6)
    record = execute(plan.specs[0], plan.by_hash[plan.specs[0].matrix_hash])
    assert record["status"] in ("time_limit", "optimal"), record["message"]
    if record["status"] == "time_limit":
        assert "SCIP" in record["message"]


def test_store_keeps_every_record(tmp_path):
    plan = plan_runs([PAPER / "simple-r5.json"], ["lsa", "greedy"], 3, 0, models=["fast"])
    assert len(plan.specs) == 2  # greedy is deterministic: one run, like an exact solver
    with ResultStore(tmp_path / "s.sqlite") as store:
        for spec in plan.specs:
            store.add(execute(spec, plan.by_hash[spec.matrix_hash]))
        records = store.records()
    assert {r["solver"] for r in records} == {"lsa", "greedy"}
    assert all(isinstance(r["assignment"], list) for r in records)


def test_a_sweep_after_a_highs_solve_in_the_same_process_runs_highs_in_its_workers(tmp_path):
    """HiGHS keeps one global thread pool per process. A worker forked from a process that had solved
    with it inherited the pool without its threads, and its first HiGHS solve waited for them forever
    (the run was killed at its deadline and recorded as a timeout): an API user's `solve` then
    `run_sweep` in one script, or a test suite."""
    import allocbench
    costs = np.random.default_rng(0).uniform(1.0, 10.0, (5, 5))
    assert allocbench.solve(costs, solver="milp-cvxpy").status == "optimal"  # HiGHS's pool starts here
    folder = tmp_path / "inst"
    folder.mkdir()
    (folder / "m.json").write_text(json.dumps({"name": "m", "costs": costs.tolist()}))
    run_sweep(SweepConfig(instances=str(folder), out=str(tmp_path / "out"), solvers=("milp-cvxpy", "lsa"), runs=1,
                          plots=False, workers=1, time_limit_s=2.0))
    rows = pd.read_csv(tmp_path / "out" / "results.csv").set_index("solver")
    assert rows.loc["milp-cvxpy", "status"] == "optimal", rows.loc["milp-cvxpy", "message"]
    assert rows.loc["milp-cvxpy", "cost"] == pytest.approx(rows.loc["lsa", "cost"])
