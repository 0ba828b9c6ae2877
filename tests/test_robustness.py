"""Robustness: misbehaving solvers, hostile files and names, faults around the sweep, geometry at the edges."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pandas as pd
import pytest
from helpers import ROOT, cli_here, reseal, simple_doc

import allocbench
from allocbench.certify.certificate import certify, potentials, verify


def cli(*args, extra_path=None, cwd=None, timeout=600, env_extra=None):
    """The command in this process (:func:`helpers.cli_here`), or as a new interpreter for tests of its
    environment (``env_extra``) or of plug-in modules it must import (``extra_path``)."""
    if extra_path is None and env_extra is None:
        return cli_here(*args, cwd=cwd)
    path = os.pathsep.join(p for p in (str(ROOT), extra_path, os.environ.get("PYTHONPATH")) if p)
    return subprocess.run([sys.executable, "-m", "allocbench", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=dict(os.environ, PYTHONPATH=path, **(env_extra or {})), timeout=timeout)


@pytest.fixture
def folder(tmp_path):
    inst = tmp_path / "instances"
    inst.mkdir()
    for k in range(2):
        doc = simple_doc(name=f"i{k}", uavs=[[0, 0], [0, 10], [0, 20]], tasks=[[100, 0 + k], [100, 10 + 2 * k], [100, 21]])
        (inst / f"i{k}.json").write_text(json.dumps(doc))
    return inst


# -- 0. "proven" never stands beside a wrong answer ------------------------------------------------

BIG_M = np.array([[0, 1, 1e20], [1, 3, 1e20], [1e20, 1e20, 0]])


def test_a_big_entry_cannot_certify_a_wrong_assignment():
    assert potentials(BIG_M, (0, 1, 2)) is None                       # cost 3; the optimum is 2
    assert not verify(BIG_M, (0, 1, 2), np.array([0.0, 3, 0]), np.zeros(3)).proven
    assert certify(BIG_M, (1, 0, 2)).proven
    result = allocbench.solve(BIG_M, solver="ortools-lsa")
    assert not (result.proven and result.cost != 2.0)


@pytest.mark.parametrize("seed", range(6))
def test_the_certificate_accepts_every_optimum_and_rejects_every_swap_with_big_m(seed):
    from scipy.optimize import linear_sum_assignment
    rng = np.random.default_rng(seed)
    costs = rng.integers(0, 50, (25, 25)).astype(float)
    costs[rng.random((25, 25)) < 0.3] = 1e15
    rows, cols = linear_sum_assignment(costs)
    optimum = tuple(int(c) for c in cols)
    assert certify(costs, optimum).proven
    for _ in range(20):
        i, j = rng.choice(25, 2, replace=False)
        swapped = list(optimum)
        swapped[i], swapped[j] = swapped[j], swapped[i]
        worse = costs[np.arange(25), swapped].sum() > costs[rows, cols].sum()
        assert certify(costs, tuple(swapped)).proven == (not worse)


def test_big_m_in_run_is_never_called_proven(tmp_path):
    (tmp_path / "inst").mkdir()
    (tmp_path / "inst" / "m.json").write_text(json.dumps({"name": "bigm", "costs": BIG_M.tolist()}))
    proc = cli("run", "--instances", tmp_path / "inst", "--out", tmp_path / "o", "--solvers", "lsa", "ortools-lsa",
               "milp-ortools", "--no-plots", "--quiet")
    results = pd.read_csv(tmp_path / "o" / "results.csv")
    for _, row in results.iterrows():
        assert not (row["proven"] and row["cost"] != 2.0), row.to_dict()
    scip = results[results["solver"] == "milp-ortools"].iloc[0]
    assert scip["status"] == "error" and "1e+20 or more as infinite" in scip["message"]
    assert proc.returncode == 1  # a claimed optimum that failed its certificate fails the cross-check


def test_a_milp_stopped_by_its_time_limit_reports_no_cost(tmp_path):
    costs = np.random.default_rng(0).uniform(0, 1, (150, 150))
    (tmp_path / "m.json").write_text(json.dumps({"name": "m", "costs": costs.tolist()}))
    for solver in ("milp-cvxpy", "milp-ortools"):
        proc = cli("solve", tmp_path / "m.json", "--solver", solver, "--time-limit", "0.01", "--json")
        out = json.loads(proc.stdout)
        if out["status"] == "optimal":  # the machine was fast enough after all: nothing to check
            continue
        assert proc.returncode == 1 and out["cost"] is None and out["proven"] is False, out


def test_solver_warnings_become_the_runs_message(capfd):
    import warnings

    def noisy(problem, rng):
        warnings.warn("Solution may be inaccurate", UserWarning)
        return list(range(problem.n_uavs))
    result = allocbench.solve([[1.0, 2.0], [2.0, 1.0]], solver=noisy)
    assert "warning: UserWarning: Solution may be inaccurate" in result.message
    assert "inaccurate" not in capfd.readouterr().err


# -- 1. misbehaving solvers ------------------------------------------------------------------------

MISBEHAVING = """
    import os, sys, time
    import numpy as np
    import allocbench

    def writes_costs(problem, rng):
        problem.costs[0, 0] = -1e9
        return list(range(problem.n_uavs))

    def writes_private(problem, rng):
        problem._costs.setflags(write=True)
        problem._costs[:] = -1e9
        return list(range(problem.n_uavs))

    def hard_exit(problem, rng):
        os._exit(7)

    def soft_exit(problem, rng):
        sys.exit(3)

    def interrupt(problem, rng):
        raise KeyboardInterrupt

    def segfault(problem, rng):
        import ctypes
        ctypes.string_at(0)

    def hang(problem, rng):
        while True:
            time.sleep(0.05)

    def nan_cost(problem, rng):
        return allocbench.SolveResult(assignment=tuple(range(problem.n_uavs)), cost=float("nan"), status="feasible")

    def lies_proven(problem, rng):
        return allocbench.SolveResult(assignment=tuple(reversed(range(problem.n_uavs))), cost=-5.0,
                                      status="optimal", proven=True)
"""


@pytest.fixture
def misbehaving(tmp_path):
    (tmp_path / "bad_solvers.py").write_text(textwrap.dedent(MISBEHAVING))
    return str(tmp_path)


def test_misbehaving_solvers_are_recorded_and_the_sweep_reaches_its_end(folder, tmp_path, misbehaving):
    names = ["writes_costs", "writes_private", "hard_exit", "soft_exit", "interrupt", "segfault", "hang",
             "nan_cost", "lies_proven"]
    proc = cli("run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa",
               *[f"bad_solvers:{n}" for n in names], "--runs", "1", "--models", "euclidean", "--workers", "2",
               "--time-limit", "1", "--no-plots", "--quiet", extra_path=misbehaving, timeout=300)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    results = pd.read_csv(tmp_path / "o" / "results.csv")
    by = {n: results[results["solver"] == f"bad_solvers:{n}"] for n in names}
    assert all(len(rows) == 2 for rows in by.values())  # every run recorded (2 instances), none lost
    assert (by["writes_costs"]["status"] == "error").all()
    assert by["writes_costs"]["message"].str.contains("read-only").all()
    assert (by["hard_exit"]["status"] == "crashed").all()
    assert by["hard_exit"]["message"].str.contains("exited with code 7").all()
    assert by["soft_exit"]["message"].str.contains(r"sys.exit\(3\)").all()
    assert by["interrupt"]["message"].str.contains("KeyboardInterrupt").all()
    assert by["segfault"]["message"].str.contains("killed by signal SIGSEGV").all()
    assert (by["hang"]["status"] == "timeout").all() and by["hang"]["message"].str.contains("time limit").all()
    # nothing a solver says is believed: costs are rescored, proofs come from the certificate
    lsa = results[results["solver"] == "lsa"]
    assert lsa["proven"].all() and (lsa["cost"] > 0).all()
    assert np.isfinite(by["nan_cost"]["cost"]).all()
    liar = by["lies_proven"]
    assert (liar["cost"] > 0).all() and not liar["proven"].any()
    private = by["writes_private"]
    assert not (private["proven"] & (private["cost"] < 0)).any()
    summary = pd.read_csv(tmp_path / "o" / "summary.csv")
    optimum = summary[summary["solver"] == "lsa"].set_index("instance")["optimum"]
    assert (optimum > 0).all()


def test_a_heuristic_is_stopped_at_its_time_limit_with_its_best(tmp_path):
    def endless(problem, rng):
        while True:
            problem.evaluate(rng.permutation(problem.n_uavs))
    start = time.monotonic()
    result = allocbench.solve(np.random.default_rng(0).uniform(0, 1, (8, 8)), solver=endless, budget=10**9,
                              time_limit_s=0.5)
    assert time.monotonic() - start < 5 and result.status == "time_limit" and np.isfinite(result.cost)


def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as handle:
            return [int(p) for p in handle.read().split()]
    except OSError:
        return []


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().split()[2] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killing_the_main_process_leaves_no_workers(folder, tmp_path, misbehaving, sig):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), misbehaving]))
    proc = subprocess.Popen([sys.executable, "-m", "allocbench", "run", "--instances", str(folder), "--out",
                             str(tmp_path / "o"), "--solvers", "bad_solvers:hang", "--runs", "4", "--workers", "2",
                             "--time-limit", "60", "--no-plots"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env=env)
    deadline = time.monotonic() + 60
    while len(_children(proc.pid)) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    workers = _children(proc.pid)
    assert len(workers) >= 2
    proc.send_signal(sig)
    proc.communicate(timeout=30)
    time.sleep(1.0)
    assert not any(_alive(pid) for pid in workers)


# -- 2. files and names ----------------------------------------------------------------------------

NAMES = ["a/b/../../../escape", "x" * 400, "$\\foo$ {bar}", "=HYPERLINK(\"http://x\")",
         "<script>alert(1)</script> | pipe", "ümlaut ✈ 无人机"]


def test_every_name_works_and_stays_inside_the_output_folder(tmp_path):
    """One sweep over an instance of each hostile name (one sweep: the report, the plots and the
    CSV files see every name side by side, as in a user's folder)."""
    inst = tmp_path / "inst"
    inst.mkdir()
    for k, name in enumerate(NAMES):
        (inst / f"n{k}.json").write_text(json.dumps(simple_doc(name=name)))
    out = tmp_path / "out"
    proc = cli("run", "--instances", inst, "--out", out, "--solvers", "lsa", "paper-de", "--runs", "2",
               "--budget", "200", "--quiet")
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    pngs = sorted(p.resolve() for p in tmp_path.rglob("*.png"))
    assert pngs and all(p.parent == (out / "plots").resolve() for p in pngs)
    report = (out / "report.md").read_text()
    assert "<script>" not in report
    results = (out / "results.csv").read_text()
    assert "\n=HYPERLINK" not in results and ",=HYPERLINK" not in results
    assert pd.read_csv(out / "results.csv")["instance"].nunique() == len(NAMES)  # every name kept, none merged


@pytest.mark.parametrize("name, why", [("a\ud800b", "unpaired surrogate"), ("nul\x00name", "control character")])
def test_names_that_are_not_text_are_one_line_errors(write_instance, name, why):
    path = write_instance(json.dumps(simple_doc(name=name)))
    proc = cli("solve", path)
    assert proc.returncode == 2 and why in proc.stderr and proc.stderr.count("\n") == 1


def test_a_baseline_file_never_imports_code(tmp_path):
    marker = tmp_path / "imported"
    (tmp_path / "evil.py").write_text(f"open({str(marker)!r}, 'w').write('x')\ndef solve(problem, rng): pass\n")
    baseline = {"allocbench_output": "baseline", "config": {"instances": str(ROOT / "instances" / "paper"),
                "solvers": ["lsa", "evil:solve"], "runs": 1, "seed": 0, "budget": 100}, "cells": []}
    (tmp_path / "b.json").write_text(json.dumps(baseline))
    proc = cli("check", "--baseline", tmp_path / "b.json", extra_path=str(tmp_path))
    assert proc.returncode == 2 and "'evil:solve' is not a registered solver" in proc.stderr
    assert not marker.exists()


# -- 3. faults around the sweep --------------------------------------------------------------------

def test_a_tcp_service_that_is_not_dask_is_one_line_not_a_hang(folder, tmp_path):
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    port = server.getsockname()[1]
    held = []
    stop = threading.Event()

    def accept():
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(server.accept()[0])  # accept and never speak
            except OSError:
                pass
    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        start = time.monotonic()
        # a short wait for the answer (10 s by default): the hard deadline is what is tested
        proc = cli("run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa",
                   "--scheduler", f"tcp://127.0.0.1:{port}", "--no-plots", timeout=120,
                   env_extra={"ALLOCBENCH_DASK_CONNECT_S": "2"})
        assert time.monotonic() - start < 40
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "--scheduler" in proc.stderr, proc.stderr
        assert held, "the service was never reached"
    finally:
        stop.set()
        thread.join()
        server.close()


@pytest.mark.parametrize("value", ["soon", "0", "-3", "nan"])
def test_a_bad_dask_connect_wait_is_one_line_naming_it(folder, tmp_path, monkeypatch, value):
    pytest.importorskip("distributed")
    monkeypatch.setenv("ALLOCBENCH_DASK_CONNECT_S", value)
    proc = cli_here("run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa",
                    "--scheduler", "tcp://127.0.0.1:9", "--no-plots")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "ALLOCBENCH_DASK_CONNECT_S must be a positive number of seconds" in proc.stderr
    assert repr(value) in proc.stderr


def test_tls_without_a_configuration_is_one_line(folder, tmp_path):
    proc = cli("run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa",
               "--scheduler", "tls://127.0.0.1:1", "--no-plots")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "cannot connect" in proc.stderr


def test_a_scheduler_with_no_workers_says_so(folder, tmp_path, monkeypatch, capsys):
    distributed = pytest.importorskip("distributed")
    from allocbench.harness import execution
    from allocbench.harness import sweep as harness
    monkeypatch.setattr(execution, "DASK_NO_WORKER_NOTICE_S", 1.0)
    with distributed.LocalCluster(n_workers=0, processes=True, dashboard_address=None) as cluster:
        timer = threading.Timer(3.0, lambda: cluster.scale(1))
        timer.start()
        outcome = harness.run_sweep(harness.SweepConfig(instances=str(folder), out=str(tmp_path / "o"),
                                                        solvers=("lsa",), scheduler=cluster.scheduler_address,
                                                        plots=False))
        timer.join()
    assert outcome.executed == 6
    assert "has no worker after 1 s; still waiting" in capsys.readouterr().err
    # the worker has two threads: its runs go one at a time (two at once hung one run in six to its deadline)
    assert set(pd.read_csv(tmp_path / "o" / "results.csv")["status"]) == {"optimal"}


def _wait_for_rows(store, count, limit_s=60.0):
    """Until the store holds ``count`` runs (or the limit passes): the sweep is well under way."""
    deadline = time.monotonic() + limit_s
    while time.monotonic() < deadline:
        try:
            if sqlite3.connect(store).execute("SELECT count(*) FROM runs").fetchone()[0] >= count:
                return
        except sqlite3.Error:
            pass
        time.sleep(0.1)


def _dask_processes(tmp_path):
    """A slow user solver, and a real Dask scheduler and worker as processes (to kill, or to interrupt)."""
    (tmp_path / "slow.py").write_text("import time\ndef solver(problem, rng):\n    time.sleep(0.3)\n"
                                      "    return list(range(problem.n_uavs))\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(tmp_path)]))
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    log = tmp_path / "dask-worker.log"
    with log.open("w") as said:
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                                   "--no-dashboard"], env=env, stdout=subprocess.DEVNULL, stderr=said)
    deadline = time.monotonic() + 60  # until the worker has registered with the scheduler (it says so)
    while "Registered to" not in log.read_text(errors="replace") and time.monotonic() < deadline:
        time.sleep(0.1)
    return env, address, scheduler, worker


def test_a_scheduler_killed_mid_sweep_keeps_finished_runs_and_resumes(folder, tmp_path, misbehaving):
    env, address, scheduler, worker = _dask_processes(tmp_path)
    out = tmp_path / "o"
    try:
        sweep = subprocess.Popen([sys.executable, "-m", "allocbench", "run", "--instances", str(folder), "--out",
                                  str(out), "--solvers", "lsa", "slow:solver", "--runs", "8", "--models",
                                  "euclidean", "--scheduler", address, "--no-plots"], env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        _wait_for_rows(out / "store.sqlite", 4)
        scheduler.kill()
        _, stderr = sweep.communicate(timeout=90)
    finally:
        scheduler.kill()
        worker.kill()
        worker.wait()
    assert sweep.returncode == 2 and "Traceback" not in stderr, stderr
    assert "lost the connection" in stderr.strip().splitlines()[-1]
    db = sqlite3.connect(out / "store.sqlite")
    statuses = dict(db.execute("SELECT status, count(*) FROM runs GROUP BY status").fetchall())
    assert set(statuses) <= {"optimal", "feasible"}  # cancelled work is not stored as failures
    resumed = cli("run", "--instances", folder, "--out", out, "--solvers", "lsa", "slow:solver", "--runs", "8",
                  "--models", "euclidean", "--no-plots", "--quiet", extra_path=str(tmp_path))
    assert resumed.returncode == 0 and f"({sum(statuses.values())} kept from the store)" in resumed.stderr


def test_a_second_run_on_the_same_output_folder_refuses_at_once(folder, tmp_path, misbehaving):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), misbehaving]))
    first = subprocess.Popen([sys.executable, "-m", "allocbench", "run", "--instances", str(folder), "--out",
                              str(tmp_path / "o"), "--solvers", "bad_solvers:hang", "--time-limit", "30",
                              "--no-plots"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while not (tmp_path / "o" / "store.sqlite").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        start = time.monotonic()
        second = cli("run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa", "--no-plots")
        assert time.monotonic() - start < 30
        assert second.returncode == 2 and "another allocbench run" in second.stderr
        assert second.stderr.count("\n") == 1
    finally:
        first.kill()
        first.communicate()


def test_a_store_edited_to_a_wrong_cost_is_caught_by_rescoring(folder, tmp_path):
    args = ["run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa", "--models", "euclidean",
            "--no-plots", "--quiet"]
    assert cli(*args).returncode == 0
    db = sqlite3.connect(tmp_path / "o" / "store.sqlite")
    db.execute("UPDATE runs SET cost = 1.0 WHERE instance = 'i0'")
    db.commit()
    db.close()
    edited = cli(*args[:-1])  # an edit alone fails the row's checksum: the run is made again
    assert edited.returncode == 0 and "failed their checksum" in edited.stderr, edited.stderr
    db = sqlite3.connect(tmp_path / "o" / "store.sqlite")
    db.execute("UPDATE runs SET cost = 1.0 WHERE instance = 'i0'")
    db.commit()
    db.close()
    reseal(tmp_path / "o" / "store.sqlite")  # a consistent forgery: the checksum holds, the rescoring does not
    proc = cli(*args)
    assert proc.returncode == 1 and "is not the cost of its assignment" in proc.stderr
    results = pd.read_csv(tmp_path / "o" / "results.csv")
    assert (results["cost"] > 1.0).all()


@pytest.mark.parametrize("args, pattern", [
    (["run", "--instances", "DIR", "--out", "FILE"], r"--out: .* is a file"),
    (["run", "--instances", "DIR", "--seed", "-1"], r"--seed: must be at least 0"),
    (["run", "--instances", "DIR", "--time-limit", "inf"], r"--time-limit: must be a finite number"),
    (["run", "--instances", "DIR", "--time-limit", "nan"], r"--time-limit: must be a finite number"),
    (["solve", "DOC", "--time-limit", "-1"], r"--time-limit: must be a finite number"),
    (["scaling", "--sizes", "0"], r"--sizes: must be at least 2"),
    (["generate", "--layout", "uniform", "--n-uavs", "2", "--n-tasks", "2", "--out", "FILE"], r"--out: .* is a file"),
    (["generate", "--layout", "uniform", "--n-uavs", "2", "--n-tasks", "2", "--seed", "-3", "--out", "DIR"],
     r"--seed: must be at least 0"),
    (["check", "--write", "--baseline", "DIR", "--instances", "DIR"], r"--baseline: .* is a folder"),
    (["run", "--instances", "DIR", "--workers", "-2"], r"--workers: must be at least 0"),
])
def test_command_line_misuse_is_one_line_exit_2(tmp_path, write_instance, args, pattern):
    import re
    (tmp_path / "file.txt").write_text("x")
    doc = write_instance(simple_doc())
    args = [str(tmp_path / "file.txt") if a == "FILE" else str(tmp_path) if a == "DIR" else str(doc) if a == "DOC"
            else a for a in args]
    proc = cli(*args)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert re.search(pattern, line), line


def test_workers_are_capped_at_the_cpus(folder, tmp_path):
    proc = cli("run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa", "--workers", "100000",
               "--no-plots", "--quiet")
    assert proc.returncode == 0 and "--workers 100000 capped at the" in proc.stderr


# -- 4. geometry at the edges ----------------------------------------------------------------------

def _single_circle_closed_form(u, t, r):
    """U -> tangent -> arc -> tangent -> T around one circle at the origin, well conditioned."""
    du, dt = math.hypot(*u), math.hypot(*t)
    lu, lt = math.sqrt(max(du - r, 0) * (du + r)), math.sqrt(max(dt - r, 0) * (dt + r))
    au, at = math.atan2(lu, r), math.atan2(lt, r)
    between = math.atan2(abs(u[0] * t[1] - u[1] * t[0]), u[0] * t[0] + u[1] * t[1])
    return lu + lt + r * (between - au - at)


def test_boundary_points_match_the_closed_form_to_1e_12():
    from allocbench.geometry.shortest_paths import exact_matrix
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(200):
        r = rng.uniform(1, 100)
        theta = rng.uniform(0, 2 * math.pi)
        u = np.array([r * math.cos(theta), r * math.sin(theta)])   # on the boundary
        t = -u * rng.uniform(1.5, 4) + rng.normal(0, 1e-3, 2)      # behind the zone
        got = exact_matrix(u[None], t[None], np.zeros((1, 2)), np.array([r]))[0, 0]
        worst = max(worst, abs(got / _single_circle_closed_form(u, t, r) - 1))
    assert worst < 1e-12


def test_a_point_at_the_contact_of_two_touching_zones_is_rejected(write_instance):
    doc = {"uavs": [[100, 0]], "tasks": [[0, 500]],
           "zones": [{"center": [0, 0], "radius": 100}, {"center": [200, 0], "radius": 100}]}
    proc = cli("matrix", write_instance(doc))
    assert proc.returncode == 2 and "contact point of touching zones[0] and zones[1]" in proc.stderr


@pytest.mark.parametrize("power", [-300, -120, -40, 0, 40, 120, 300])
def test_distances_are_scale_invariant_at_extreme_magnitudes(power):
    from allocbench.instances.instance_file import parse_instance
    base = {"uavs": [[0, 300], [30, -300]], "tasks": [[60, -300], [400, 20]],
            "zones": [{"center": [0, 0], "radius": 100}, {"center": [150, 40], "radius": 60}]}
    factor = 2.0 ** power * 1.37

    def scaled(f):
        return parse_instance({"uavs": (np.array(base["uavs"]) * f).tolist(),
                               "tasks": (np.array(base["tasks"]) * f).tolist(),
                               "zones": [{"center": (np.array(z["center"]) * f).tolist(), "radius": z["radius"] * f}
                                         for z in base["zones"]]}, "x")
    try:
        inst = scaled(factor)
    except allocbench.InstanceError as exc:  # beyond the supported range: a clear error, not a wrong matrix
        assert "outside the supported range" in str(exc)
        return
    for model in ("euclidean", "fast", "exact"):
        np.testing.assert_allclose(allocbench.cost_matrix(inst, model) / factor,
                                   allocbench.cost_matrix(scaled(1.37), model) / 1.37, rtol=1e-13)


def test_too_many_zones_for_the_exact_model_is_a_clear_limit(write_instance):
    zones = [{"center": [float(10 * k), 1000.0], "radius": 1.0} for k in range(501)]
    path = write_instance({"uavs": [[0, 0]], "tasks": [[5, 0]], "zones": zones})
    proc = cli("matrix", path)
    assert proc.returncode == 2 and "at most 500 zones" in proc.stderr
    assert cli("matrix", path, "--model", "fast").returncode == 0


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_mid_sweep_on_dask_keeps_finished_runs_and_exits_at_once(folder, tmp_path, sig, code):
    env, address, scheduler, worker = _dask_processes(tmp_path)
    out = tmp_path / "o"
    args = ["run", "--instances", str(folder), "--solvers", "lsa", "slow:solver", "--runs", "8", "--models",
            "euclidean", "--scheduler", address, "--no-plots"]  # 18 runs: the signal lands after 4
    try:
        sweep = subprocess.Popen([sys.executable, "-m", "allocbench", *args, "--out", str(out)], env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        _wait_for_rows(out / "store.sqlite", 4)
        sweep.send_signal(sig)
        sent = time.monotonic()
        _, stderr = sweep.communicate(timeout=60)
        took = time.monotonic() - sent
        stored = sqlite3.connect(out / "store.sqlite").execute("SELECT count(*) FROM runs").fetchone()[0]
        resumed = subprocess.run([sys.executable, "-m", "allocbench", *args, "--out", str(out), "--quiet"],
                                 env=env, capture_output=True, text=True, timeout=300)
    finally:
        scheduler.kill()
        worker.kill()
        worker.wait()
    assert sweep.returncode == code and took < 5 and "Traceback" not in stderr, stderr
    assert f"{stored} runs are stored" in stderr.strip().splitlines()[-1]
    assert resumed.returncode == 0 and f"({stored} kept from the store)" in resumed.stderr
