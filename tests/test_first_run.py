"""The first ten minutes (issue 41): suites, the report of an interrupted sweep, export of its store,
an engine's refused incumbent at its limit, and the progress line's time left."""

from __future__ import annotations

import json
import math
import shutil
import sqlite3

import numpy as np
import pandas as pd
import pytest
from helpers import PAPER, ROOT, cli_here

ROUTING = ROOT / "instances" / "routing"


def _small_folder(tmp_path, names):
    folder = tmp_path / "instances"
    folder.mkdir()
    for path in names:
        shutil.copy(path, folder / path.name)
    return folder


def test_main_suite_runs_one_engine_on_gap_and_routing_and_says_what_it_leaves(tmp_path):
    folder = _small_folder(tmp_path, [ROOT / "instances" / "orlib" / "gap1-1.json",
                                      ROUTING / "routing-total-uniform-u3-t8-z2-s25-000.json",
                                      ROUTING / "eil51-m2.json", PAPER / "simple-r10.json"])
    out = tmp_path / "out"
    proc = cli_here("run", "--instances", folder, "--out", out, "--runs", "2", "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    results = pd.read_csv(out / "results.csv")
    exact = results[(results["kind"] == "exact") & (results["status"] != "skipped")]
    by_problem = exact.groupby("problem")["solver"].agg(lambda s: sorted(set(s)))
    assert by_problem["gap"] == ["gap-lagrange"]
    assert by_problem["routing"] == ["cpsat"]
    assert by_problem["lap"] == ["lsa", "milp-cvxpy", "milp-ortools", "ortools-lsa"]  # lap's agree, all of them
    assert not results["solver"].str.startswith("pyvrp").any()  # the wall-time study's, not the main job's
    assert exact["proven"].all()
    assert "eil51-m2" not in set(exact["instance"])  # its engine attempts are the engines suite's
    assert (results["instance"] == "eil51-m2").any()  # its heuristics are the main job's
    report = (out / "report.md").read_text()
    assert "time limit 60 s per run" in report  # the main suite's own limit
    assert "Suite `main`" in report and "--suite engines --out reports/engines" in report
    assert "ortools-routing" not in set(results["solver"])
    assert "--suite wall-time" in report


def test_engines_suite_runs_every_exact_engine_and_no_heuristic(tmp_path):
    folder = _small_folder(tmp_path, [ROOT / "instances" / "orlib" / "gap1-1.json"])
    out = tmp_path / "out"
    proc = cli_here("run", "--instances", folder, "--suite", "engines", "--out", out, "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    results = pd.read_csv(out / "results.csv")
    ran = results[results["status"] != "skipped"]
    assert set(ran["kind"]) == {"exact"}
    assert set(ran["solver"]) == {"cpsat", "gap-lagrange", "milp-cvxpy", "milp-ortools"}
    assert ran["cost"].nunique() == 1 and ran["proven"].all()  # every engine proves the same optimum


def test_run_takes_several_instance_folders(tmp_path):
    a = _small_folder(tmp_path, [PAPER / "simple-r10.json"])
    b = tmp_path / "more"
    b.mkdir()
    shutil.copy(PAPER / "simple-r5.json", b / "simple-r5.json")
    out = tmp_path / "out"
    proc = cli_here("run", "--instances", a, b, "--solvers", "lsa", "--out", out, "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert set(pd.read_csv(out / "results.csv")["instance"]) == {"paper-simple-r10", "paper-simple-r5"}
    missing = cli_here("run", "--instances", a, tmp_path / "nowhere", "--solvers", "lsa", "--out", out)
    assert missing.returncode == 2 and "nowhere: no such directory" in missing.stderr


def _drop_runs(store, keep):
    """An interrupted sweep's store: all but ``keep`` runs gone, and no results.csv beside it."""
    with sqlite3.connect(store) as db:
        keys = [row[0] for row in db.execute("SELECT run_key FROM runs ORDER BY rowid")]
        db.executemany("DELETE FROM runs WHERE run_key = ?", [(k,) for k in keys[keep:]])
    return len(keys)


def test_report_of_an_interrupted_sweep_says_what_is_missing_and_export_reads_it(tmp_path):
    folder = _small_folder(tmp_path, [PAPER / "simple-r10.json", PAPER / "simple-r5.json"])
    out = tmp_path / "out"
    proc = cli_here("run", "--instances", folder, "--solvers", "lsa", "random-search", "--runs", "3", "--out", out,
                    "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    planned = _drop_runs(out / "store.sqlite", keep=10)  # the exact runs start first: some heuristic runs too
    for name in ("results.csv", "report.md"):
        (out / name).unlink()
    exported = cli_here("export", out, "--format", "csv", "--to", tmp_path / "traces")
    assert exported.returncode == 0, exported.stderr  # export writes the partial results first
    traces = pd.read_csv(tmp_path / "traces" / "traces.csv")
    assert set(traces["solver"]) <= {"random-search"}
    rep = cli_here("report", out, "--no-plots")
    assert rep.returncode == 0, rep.stderr
    assert f"incomplete: {planned - 10} of {planned} planned runs are missing" in rep.stderr
    report = (out / "report.md").read_text()
    assert "## This sweep is incomplete" in report and f"**{planned - 10} of its {planned} planned runs" in report
    assert len(pd.read_csv(out / "results.csv").query("status != 'skipped'")) == 10
    # finished again: the report of the whole sweep has no banner
    again = cli_here("run", "--instances", folder, "--solvers", "lsa", "random-search", "--runs", "3", "--out", out,
                     "--no-plots", "--quiet")
    assert again.returncode == 0, again.stderr
    assert "This sweep is incomplete" not in (out / "report.md").read_text()


def test_report_refuses_a_folder_without_a_sweep(tmp_path):
    proc = cli_here("report", tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "holds no store.sqlite" in proc.stderr and "Traceback" not in proc.stderr


def test_an_engine_incumbent_refused_at_its_limit_is_time_limit_not_a_failure():
    """A built-in engine's incumbent at its time limit that misses a task (HiGHS's MTZ incumbent within
    tolerance): status time_limit with no cost, not a failed run."""
    from allocbench.api import finish
    from allocbench.core.problem import Problem
    from allocbench.core.result import SolveResult
    from allocbench.families import ProblemData
    from allocbench.solvers import resolve_solver
    rng = np.random.default_rng(3)
    costs = rng.uniform(1, 10, (3, 6))
    data = ProblemData("gap", costs, weights=np.ones((3, 6)), capacities=np.full(3, 2.0))
    spec = resolve_solver("milp-cvxpy")
    problem = Problem(data.costs, family="gap", weights=data.weights, capacities=data.capacities)
    over = SolveResult(assignment=(0, 0, 0, 1, 1, 2), cost=math.nan, status="time_limit", message="HiGHS user_limit")
    result = finish(data, spec, problem, over, 1.0, None)
    assert result.status == "time_limit" and math.isinf(result.cost)
    assert "no feasible incumbent within the limit" in result.message
    claimed_optimal = SolveResult(assignment=(0, 0, 0, 1, 1, 2), cost=math.nan, status="optimal")
    assert finish(data, spec, problem, claimed_optimal, 1.0, None).status == "infeasible"  # a real failure


def test_progress_lines_keep_their_form_and_never_leave_runs_untimed(tmp_path, capfd):
    from allocbench.harness.progress import stderr_progress, time_left_text
    report = stderr_progress(interval_s=0.0)
    report(3, 10, (120.0, 0))
    line = capfd.readouterr().err.strip()
    assert line.startswith("allocbench: 3/10 runs (30%), ") and line.endswith("s, about 2 min left")
    assert "not timed" not in time_left_text((12.0, 0))


def test_the_store_keeps_the_sweep_config_and_its_history(tmp_path):
    folder = _small_folder(tmp_path, [PAPER / "simple-r10.json"])
    out = tmp_path / "out"
    assert cli_here("run", "--instances", folder, "--solvers", "lsa", "--out", out, "--no-plots",
                    "--quiet").returncode == 0
    from allocbench.harness.store import ResultStore
    from allocbench.harness.sweep import SWEEP_META, SweepConfig
    with ResultStore(out / "store.sqlite") as store:
        meta = store.meta(SWEEP_META)
        history = store.history()
    config = SweepConfig.from_meta(meta["config"], str(out))
    assert config.solvers == ("lsa",) and config.instances == str(folder)
    assert json.loads(json.dumps(meta))["command"].startswith("allocbench run --instances")
    assert all(solver == "lsa" and all(s >= 0 for s in seconds) for (solver, _), seconds in history.items())


def test_export_counts_every_file_it_writes(tmp_path):
    folder = _small_folder(tmp_path, [PAPER / "simple-r10.json"])
    out = tmp_path / "out"
    assert cli_here("run", "--instances", folder, "--solvers", "lsa", "random-search", "--runs", "2", "--out", out,
                    "--no-plots", "--quiet").returncode == 0
    proc = cli_here("export", out, "--format", "ioh", "--to", tmp_path / "ioh")
    assert proc.returncode == 0, proc.stderr
    files = [p for p in (tmp_path / "ioh").rglob("*") if p.is_file()]
    assert f"wrote {len(files)} files under" in proc.stderr and len(files) >= 2


def test_maps_are_drawn_for_unproven_plans_in_one_colour_per_uav(tmp_path):
    """A routing instance without an exact engine still gets its map: the best plan any run found."""
    folder = _small_folder(tmp_path, [ROUTING / "routing-total-uniform-u3-t8-z2-s25-000.json"])
    out = tmp_path / "out"
    proc = cli_here("run", "--instances", folder, "--solvers", "greedy", "random-search", "--runs", "2", "--out", out,
                    "--quiet")
    assert proc.returncode == 0, proc.stderr
    maps = list((out / "plots").glob("map-*.png"))
    assert len(maps) == 1
    report = (out / "report.md").read_text()
    assert "one colour per UAV" in report
    from allocbench.instances.instance_file import load_instance
    from allocbench.report.plots import UAV_COLORS, uav_flights
    instance = load_instance(folder / "routing-total-uniform-u3-t8-z2-s25-000.json")
    legs = uav_flights(instance, (0, 1, -1, 2, 3, -1, 4, 5, 6, 7, -1))
    assert sorted({uav for uav, _, _ in legs}) == [0, 1, 2]  # each tour is its UAV's
    assert len(legs) == 3 + 3 + 5 and len(set(UAV_COLORS)) == len(UAV_COLORS)
    gap = load_instance(ROOT / "instances" / "random" / "gap-corridor-u5-t30-z2-k0.8-s21-000.json")
    plan = tuple(j % 5 for j in range(30))  # gap: the UAV of each task
    assert [uav for uav, _, _ in uav_flights(gap, plan)] == list(plan)
