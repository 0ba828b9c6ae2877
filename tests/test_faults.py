"""Faults the harness contains, one reproduction each (fault injection through tests/fault_solvers.py)."""

from __future__ import annotations

import json
import math
import os
import sqlite3
import subprocess
import sys
import threading
import time

import numpy as np
import pandas as pd
import pytest
from helpers import ROOT, run_cli

from allocbench.analysis.audit import count_inconsistency, rescore
from allocbench.analysis.metrics import below_optimum
from allocbench.harness.store import ResultStore
from allocbench.harness.sweep import SweepConfig, run_sweep

TESTS = ROOT / "tests"
POISON_CASE = [[5, 1, 9], [1, 5, 9], [9, 9, 1]]  # optimum 3; the identity costs 11


@pytest.fixture
def poison_folder(tmp_path):
    folder = tmp_path / "inst"
    folder.mkdir()
    (folder / "p.json").write_text(json.dumps({"name": "poison-case", "costs": POISON_CASE}))
    return folder


def _sweep(instances, out, solvers, **options):
    config = SweepConfig(instances=str(instances), out=str(out), solvers=tuple(solvers), plots=False,
                         **{"runs": 2, "workers": 1, **options})
    outcome = run_sweep(config)
    return outcome, pd.read_csv(out / "results.csv")


def test_a_poisoned_worker_cannot_prove_a_wrong_optimum(poison_folder, tmp_path):
    """The user solver runs first in the only worker and patches scipy's LSA and the certificate; the
    lsa run after it gets a fresh process, and the parent re-verifies every proof on its own matrix."""
    outcome, rows = _sweep(poison_folder, tmp_path / "out", ["fault_solvers:poison_lsa", "lsa"], runs=1)
    lsa = rows[rows.solver == "lsa"].iloc[0]
    assert lsa.cost == 3 and bool(lsa.proven)  # a fresh process: the patches did not reach it
    poisoned = rows[rows.solver == "fault_solvers:poison_lsa"].iloc[0]
    assert poisoned.cost == 11 and not bool(poisoned.proven)  # its own patched "proof" was re-derived and dropped
    assert [p for p in outcome.problems if "does not hold" in p and "poison_lsa" in p]


def test_the_parent_drops_a_proof_that_does_not_hold():
    costs = np.array(POISON_CASE, dtype=float)
    record = dict(instance="p", model="matrix", solver="lsa", kind="exact", status="optimal", cost=11.0,
                  assignment=[0, 1, 2], proven=True, seed=0, nfe=0, nfe_to_best=0, history=[], budget=20000)
    problems = rescore([record], {("p", "matrix"): costs})
    assert record["proven"] is False and "does not hold" in problems[0]


def test_a_cost_below_the_proven_optimum_is_a_contradiction_not_a_success():
    frame = pd.DataFrame([dict(instance="i", model="m", solver="greedy", seed=1, cost=98.9, optimum=100.0)])
    assert "below the proven optimum" in below_optimum(frame)[0]


def test_resetting_the_count_is_detected(poison_folder, tmp_path):
    outcome, rows = _sweep(poison_folder, tmp_path / "out", ["fault_solvers:resets_count", "lsa"], runs=1,
                           budget=50)
    run = rows[rows.solver == "fault_solvers:resets_count"].iloc[0]
    assert run.status == "error" and "tampered" in run.message
    assert any("not counted as the harness counts" in p for p in outcome.problems)


def test_count_inconsistencies_by_hand():
    base = dict(nfe=10, nfe_to_best=5, budget=10, history=[[1, 9.0], [5, 4.0]])
    assert count_inconsistency(base) == ""
    assert "budget" in count_inconsistency({**base, "nfe": 11})
    assert "goes back" in count_inconsistency({**base, "history": [[5, 9.0], [1, 4.0]]})
    assert "rises" in count_inconsistency({**base, "history": [[1, 4.0], [5, 9.0]]})


def test_an_alarm_left_behind_does_not_crash_the_next_runs(poison_folder, tmp_path):
    outcome, rows = _sweep(poison_folder, tmp_path / "out", ["fault_solvers:sets_alarm", "paper-de"], runs=2,
                           budget=400)
    time.sleep(2.5)  # past the alarm
    assert set(rows[rows.solver == "paper-de"].status) == {"feasible"}


def test_an_object_sent_down_the_pipe_fails_that_run_only(poison_folder, tmp_path):
    outcome, rows = _sweep(poison_folder, tmp_path / "out", ["fault_solvers:writes_to_pipe", "lsa"], runs=2)
    mine = rows[rows.solver == "fault_solvers:writes_to_pipe"]
    assert set(mine.status) == {"crashed"} and mine.message.str.contains("not this run's record").all()
    assert rows[rows.solver == "lsa"].cost.iloc[0] == 3 and (tmp_path / "out" / "report.md").exists()


def test_rows_deleted_under_the_sweep_are_run_again(poison_folder, tmp_path, monkeypatch):
    monkeypatch.setenv("FAULT_STORE", str(tmp_path / "out" / "store.sqlite"))
    outcome, rows = _sweep(poison_folder, tmp_path / "out", ["lsa", "fault_solvers:deletes_rows"], runs=1)
    assert set(rows.solver) == {"lsa", "fault_solvers:deletes_rows"}


def test_a_store_locked_for_seconds_is_waited_for(tmp_path):
    path = tmp_path / "store.sqlite"
    ResultStore(path).close()
    locked, released = threading.Event(), threading.Event()

    def hold() -> None:  # another process's writer, as a thread with its own connection
        holder = sqlite3.connect(path, isolation_level=None)
        holder.execute("BEGIN EXCLUSIVE")
        locked.set()
        time.sleep(4.0)
        holder.execute("COMMIT")
        holder.close()
        released.set()
    threading.Thread(target=hold).start()
    locked.wait(10)
    with ResultStore(path) as store:
        store.add({"run_key": "k", "instance": "i", "solver": "s", "assignment": [0], "history": [], "params": {}})
        assert released.is_set() and store.count() == 1


def test_a_flipped_byte_in_a_stored_row_is_not_trusted(tmp_path):
    path = tmp_path / "store.sqlite"
    with ResultStore(path) as store:
        store.add({"run_key": "k", "instance": "i", "solver": "random-search", "assignment": [0], "history": [],
                   "params": {}, "cost": 1.0})
    with sqlite3.connect(path) as db:
        db.execute("UPDATE runs SET solver = 'rando\x05-search'")
    with ResultStore(path) as store:
        assert store.records() == [] and "failed their checksum" in store.notes[0]


def test_formulas_and_links_in_names_are_inert(tmp_path):
    folder = tmp_path / "inst"
    folder.mkdir()
    names = ["=SUM(1,2)", "+1+1", "@SUM(1)", "[x](javascript:alert(1))"]
    for k, name in enumerate(names):
        (folder / f"f{k}.json").write_text(json.dumps({"name": name, "costs": [[1, 2], [2, 1]]}))
    _sweep(folder, tmp_path / "out", ["lsa"])
    text = (tmp_path / "out" / "results.csv").read_text()
    for name in names[:3]:
        assert f"'{name}" in text and f"\n{name}," not in text
    assert "[x](javascript" not in (tmp_path / "out" / "report.md").read_text()


def test_an_instance_file_name_that_is_not_utf8_is_stored(tmp_path):
    folder = tmp_path / "inst"
    folder.mkdir()
    (folder / os.fsdecode(b"case-\xff.json")).write_text(json.dumps({"name": "latin", "costs": [[1, 2], [2, 1]]}))
    outcome, rows = _sweep(folder, tmp_path / "out", ["lsa"])
    assert rows.cost.iloc[0] == 2


def test_a_helper_module_is_part_of_a_user_solvers_identity(tmp_path):
    code = tmp_path / "code"
    code.mkdir()
    (code / "helper.py").write_text("STEP = 1\n")
    (code / "mine.py").write_text("import helper\n\ndef solver(problem, rng):\n"
                                  "    problem.evaluate(list(range(problem.n_uavs)))\n")
    folder = tmp_path / "inst"
    folder.mkdir()
    (folder / "a.json").write_text(json.dumps({"name": "a", "costs": [[1, 2], [2, 1]]}))
    args = ("run", "--instances", folder, "--solvers", "mine:solver", "--runs", "1", "--no-plots", "--quiet",
            "--out", tmp_path / "out")
    env = {"PYTHONPATH": f"{code}{os.pathsep}{ROOT}"}
    assert run_cli(*args, env_extra=env).returncode == 0
    (code / "helper.py").write_text("STEP = 2\n")
    again = run_cli(*args, env_extra=env)
    assert "set aside: made by other code" in again.stderr


def test_a_solver_that_raises_in_solve_is_one_line_with_its_place(tmp_path):
    path = tmp_path / "a.json"
    path.write_text(json.dumps({"name": "a", "costs": [[1, 2], [2, 1]]}))
    proc = run_cli("solve", path, "--solver", "fault_solvers:always_raises",
                   env_extra={"PYTHONPATH": f"{TESTS}{os.pathsep}{ROOT}"})
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert "ZeroDivisionError: this solver always fails (at " in proc.stderr and "fault_solvers.py:" in proc.stderr


def test_a_huge_time_limit_reaches_or_tools_as_its_largest(tmp_path):
    path = tmp_path / "a.json"
    path.write_text(json.dumps({"name": "a", "costs": [[1, 2], [2, 1]]}))
    proc = run_cli("solve", path, "--solver", "milp-ortools", "--time-limit", "1e300", "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["cost"] == 2


def test_a_baseline_cannot_ask_for_more_than_the_command_line_allows(tmp_path):
    baseline = tmp_path / "b.json"
    baseline.write_text(json.dumps({"allocbench_output": "baseline", "cells": [],
                                    "config": {"instances": "x", "solvers": ["lsa"], "runs": 10 ** 8, "seed": 0,
                                               "budget": 100}}))
    proc = run_cli("check", "--baseline", baseline)
    assert proc.returncode == 2 and "config.runs: expected a whole number from 1 to 1000" in proc.stderr


def test_nearly_identical_concentric_zones_are_one_obstacle():
    from allocbench.geometry.shortest_paths import exact_matrix
    uavs, tasks = np.array([[-3.0, 0.2], [0.0, -5.0]]), np.array([[3.0, -0.1], [0.5, 4.0]])
    one = exact_matrix(uavs, tasks, np.array([[0.0, 0.0]]), np.array([1.0]))
    for radii in ([1.0, 1.0 + 1e-12], [1.0 + 1e-12, 1.0], [1.0, 1.0]):
        two = exact_matrix(uavs, tasks, np.zeros((2, 2)), np.array(radii))
        np.testing.assert_allclose(two, one, rtol=1e-9)


def test_a_spawned_process_does_not_hold_the_sweeps_stdout(poison_folder, tmp_path):
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "allocbench", "run", "--instances", str(poison_folder), "--solvers",
                           "fault_solvers:spawns_daemon", "--runs", "1", "--no-plots", "--quiet", "--out",
                           str(tmp_path / "out")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          env=dict(os.environ, PYTHONPATH=f"{TESTS}{os.pathsep}{ROOT}"), timeout=110)
    assert proc.returncode == 0, proc.stderr
    assert time.monotonic() - start < 100  # the daemon sleeps 120 s; the pipe closed with the sweep


def test_a_dask_worker_survives_a_solver_that_kills_or_hangs(poison_folder, tmp_path):
    distributed = pytest.importorskip("distributed")
    solvers = ["fault_solvers:exits_process", "fault_solvers:hangs", "lsa"]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        outcome, rows = _sweep(poison_folder, tmp_path / "out", solvers, runs=2, scheduler=cluster.scheduler_address,
                               time_limit_s=1.0)
    assert list(rows[rows.solver == solvers[0]].status) == ["crashed", "crashed"]
    assert list(rows[rows.solver == solvers[1]].status) == ["timeout", "timeout"]
    assert rows[rows.solver == "lsa"].cost.iloc[0] == 3 and math.isfinite(rows[rows.solver == "lsa"].cost.iloc[0])


def test_an_interrupt_while_the_report_is_written_counts_the_stored_runs(poison_folder, tmp_path, monkeypatch):
    import signal

    import allocbench.report.outputs
    from allocbench.harness.sweep import SweepInterrupted

    def interrupted(*args, **kwargs):
        raise SweepInterrupted(signal.SIGINT)
    monkeypatch.setattr(allocbench.report.outputs, "write_outputs", interrupted)
    with pytest.raises(SweepInterrupted) as caught:
        _sweep(poison_folder, tmp_path / "out", ["lsa", "greedy"], runs=1)
    assert caught.value.stored == 2 and caught.value.store == tmp_path / "out" / "store.sqlite"


def test_the_time_left_is_weighed_by_solver_and_size():
    from allocbench.harness.planning import RunSpec
    from allocbench.harness.progress import PRIOR_EVALUATIONS_PER_S, RUN_OVERHEAD_S, TimeLeft

    def spec(solver, key, kind="heuristic", budget=1000, limit=None, params=None):
        return RunSpec(run_key=f"{solver}{key}", instance="i", instance_hash="h", matrix_hash=key, path="p", model="m",
                       solver=solver, kind=kind, repetition=0, seed=0, budget=budget, time_limit_s=limit, code_id="c",
                       params=params or {}, problem="gap")
    small, large = np.zeros((10, 10)), np.zeros((100, 100))
    specs = [spec("a", "s"), spec("a", "s"), spec("a", "l"), spec("b", "s")]
    clock = TimeLeft(specs, {"s": small, "l": large}, workers=1)
    # before any run: a counted heuristic's budget at the prior rate, every run has an expectation
    prior = 1000 / PRIOR_EVALUATIONS_PER_S + RUN_OVERHEAD_S
    assert clock.remaining() == (pytest.approx(4 * prior), 0)
    clock.finished(specs[0], 2.0, nfe=1000)
    # a's other small run at its measured 2 s, its large one at a's time per unit of the longer side (a
    # counted heuristic: 2 s / 10 x 100); b, not run yet, at its budget and the rate measured so far
    # (a's 1000 evaluations in 2 s)
    assert clock.remaining() == (pytest.approx(2.0 + 20.0 + RUN_OVERHEAD_S + 2.0 + RUN_OVERHEAD_S), 0)
    a_again = spec("a", "x")  # a at a size of its own: per pair, or its budget at the rate it measured
    assert TimeLeft([a_again], {"x": np.zeros((0, 0))}, workers=1).expected(a_again) == pytest.approx(prior)
    clock.finished(specs[3], 1.0)
    assert clock.seconds_left() == pytest.approx(2.0 + 20.0 + RUN_OVERHEAD_S)
    # the longest expected run starts first
    assert [s.run_key for s in clock.order(specs[1:3])] == ["al", "as"]


def test_a_run_is_expected_from_its_limits_and_the_store():
    from allocbench.harness.planning import RunSpec
    from allocbench.harness.progress import RUN_OVERHEAD_S, TimeLeft

    def spec(solver, key, kind, params=None, problem="gap"):
        return RunSpec(run_key=f"{solver}{key}", instance="i", instance_hash="h", matrix_hash=key, path="p", model="m",
                       solver=solver, kind=kind, repetition=0, seed=0, budget=20000, time_limit_s=30.0, code_id="c",
                       params=params or {}, problem=problem)
    engine, lap_engine = spec("cpsat", "s", "exact"), spec("lsa", "s", "exact", problem="lap")
    wall = spec("pyvrp[seconds=0.3]", "s", "heuristic", params={"seconds": 0.3})
    clock = TimeLeft([engine, lap_engine, wall], {"s": np.zeros((5, 5))}, workers=1,
                     history={("lsa", "s"): [0.5, 1.5]})
    assert clock.expected(engine) == pytest.approx(30.0 + RUN_OVERHEAD_S)  # an engine: its time limit
    assert clock.expected(wall) == pytest.approx(0.3 + RUN_OVERHEAD_S)  # a wall-time solver: its seconds
    assert clock.expected(lap_engine) == pytest.approx(1.0 + RUN_OVERHEAD_S)  # the store's history of it


def _crafted_folders(root, good):
    """Output folders damaged in the ways a reader meets them: each must be one line, exit 2."""
    import shutil
    cases = {}

    def case(name, results=None, store=None):
        folder = root / name
        shutil.copytree(good, folder)
        if results is not None:
            (folder / "results.csv").write_bytes(results)
        if store is not None:
            (folder / "store.sqlite").write_bytes(store)
        cases[name] = folder
    text = (good / "results.csv").read_bytes()
    case("empty-results", results=b"")
    case("not-utf8", results=b"\xff\xfe\x00garbage\n\x81\x82")
    case("no-kind-column", results=text.replace(b"kind,", b"knid,", 1))
    case("not-a-number", results=text.replace(b"\n", b"\nx,", 1))
    case("truncated-store", store=(good / "store.sqlite").read_bytes()[:-1000])
    case("not-a-store", store=b"SQLite format 3\x00" + b"\x00" * 100)
    case("header-only", results=text.split(b"\n")[0] + b"\n")
    return cases


def test_export_and_compare_on_damaged_folders_are_one_line(poison_folder, tmp_path, capsys):
    from allocbench.cli import main  # in this process: an exception that escaped would fail the test here
    good = tmp_path / "good"
    _sweep(poison_folder, good, ["lsa", "greedy", "random-search"], runs=2, budget=50)
    for name, folder in _crafted_folders(tmp_path, good).items():
        for args in (("export", folder, "--format", "csv", "--to", tmp_path / f"e-{name}"),
                     ("export", folder, "--format", "ioh", "--to", tmp_path / f"i-{name}"),
                     ("compare", good, folder, "--out", tmp_path / f"c-{name}"),
                     ("compare", folder, good, "--out", tmp_path / f"d-{name}")):
            code = main([str(a) for a in args])
            err = capsys.readouterr().err
            if code != 0:
                lines = err.strip().splitlines()
                assert code == 2 and len(lines) == 1 and lines[0].startswith("allocbench: error: "), (name, args, err)


def test_long_engine_runs_are_spaced_out_by_the_other_runs():
    from allocbench.harness.planning import RunSpec
    from allocbench.harness.progress import TimeLeft

    def spec(solver, key, kind, budget=20000):
        return RunSpec(run_key=f"{solver}{key}", instance="i", instance_hash="h", matrix_hash=key, path="p", model="m",
                       solver=solver, kind=kind, repetition=0, seed=0, budget=budget, time_limit_s=30.0, code_id="c",
                       params={}, problem="routing")
    engines = [spec("cpsat", str(k), "exact") for k in range(3)]
    runs = [spec("paper-de", f"h{k}", "heuristic") for k in range(1000)]
    matrices = {s.matrix_hash: np.zeros((3, 8)) for s in engines + runs}
    clock = TimeLeft(engines + runs, matrices, workers=2)
    ordered = clock.order(runs + engines)
    assert sorted(s.run_key for s in ordered) == sorted(s.run_key for s in engines + runs)  # nothing lost
    where = [i for i, s in enumerate(ordered) if s.kind == "exact"]
    assert where[0] == 0  # the long ones still start first
    gaps = np.diff(where) - 1
    per_engine = 30.0 / clock.expected(runs[0])  # the other worker's share while one engine runs
    assert all(gap >= per_engine - 1 for gap in gaps)
    assert TimeLeft(engines + runs, matrices, workers=1).order(runs + engines)[:3] == engines  # one worker: longest first
