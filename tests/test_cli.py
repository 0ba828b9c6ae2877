"""The command line as a user meets it: exit codes, one-line errors, files written. The entry point and
the environment are tested in real processes; the rest call the same ``main`` in this process."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import pandas as pd
import pytest
from helpers import PAPER, ROOT, cli_here, simple_doc

EXACT = ["lsa", "ortools-lsa", "milp-cvxpy", "milp-ortools"]


def cli(*args, cwd=None, env_extra=None, process=False):
    if env_extra is None and not process:
        return cli_here(*args, cwd=cwd)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-m", "allocbench.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=600)


def assert_one_line_error(proc, pattern):
    import re
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("allocbench: error: ")
    assert re.search(pattern, lines[0]), lines[0]
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("solver", EXACT)
@pytest.mark.parametrize("doc", [
    simple_doc(),
    simple_doc(uavs=[[0, 0], [0, 10], [0, 20]]),
    simple_doc(tasks=[[100, 0], [100, 10], [100, 20]]),
    {"name": "m", "costs": [[4, 1, None], [2, 3, 9]]},
], ids=["square", "tall", "wide", "matrix-only"])
def test_solve_json_proven_and_equal_across_exact_solvers(write_instance, solver, doc):
    path = write_instance(doc)
    proc = cli("solve", path, "--solver", solver, "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert set(out) == {"instance", "model", "solver", "cost", "assignment", "proven", "nfe", "seconds", "seed",
                        "optimum", "gap", "status"}
    assert out["proven"] is True and out["solver"] == solver and out["gap"] == 0.0 and out["optimum"] == out["cost"]
    reference = json.loads(cli("solve", path, "--solver", "lsa", "--json").stdout)
    assert out["cost"] == pytest.approx(reference["cost"], rel=1e-12)
    assert len(out["assignment"]) == len(doc.get("uavs", doc.get("costs")))


def test_solve_json_uses_null_for_idle_uavs(write_instance):
    path = write_instance(simple_doc(uavs=[[0, 0], [0, 10], [0, 5000]]))
    out = json.loads(cli("solve", path, "--json", "--model", "euclidean").stdout)
    assert out["assignment"][2] is None and sorted(out["assignment"][:2]) == [0, 1]


def test_solve_paper_de_json_reproducible(write_instance):
    a = json.loads(cli("solve", PAPER / "simple-r5.json", "--solver", "paper-de", "--seed", "7", "--json",
                       process=True).stdout)
    b = json.loads(cli("solve", PAPER / "simple-r5.json", "--solver", "paper-de", "--seed", "7", "--json").stdout)
    assert a["cost"] == b["cost"] and a["assignment"] == b["assignment"] and a["nfe"] == 20000


def test_matrix_json_null_for_unreachable(write_instance):
    ring = [{"center": [200 * math.cos(a), 200 * math.sin(a)], "radius": 60}
            for a in [2 * math.pi * k / 12 for k in range(12)]]
    path = write_instance({"name": "ring", "uavs": [[500, 0], [0, 500]], "tasks": [[0, 0], [600, 600]],
                           "zones": ring})
    proc = cli("matrix", path, "--model", "exact", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["instance"] == "ring" and out["model"] == "exact"
    assert out["matrix"][0][0] is None and out["matrix"][1][0] is None
    assert out["matrix"][0][1] == pytest.approx(math.hypot(100, 600))
    # solve refuses it, naming the unreachable task
    assert_one_line_error(cli("solve", path), r"case\.json: tasks\[0\]: no UAV can reach this task under model 'exact'")


def test_matrix_csv_default(write_instance):
    proc = cli("matrix", write_instance(simple_doc()), "--model", "euclidean")
    rows = [list(map(float, line.split(","))) for line in proc.stdout.strip().splitlines()]
    assert rows[0][0] == pytest.approx(100.0) and len(rows) == 2 and len(rows[0]) == 2


@pytest.mark.parametrize("args, pattern", [
    (["solve", "MISSING"], r"MISSING: cannot read file"),
    (["solve", "BAD", "--solver", "nope"], r"unknown solver 'nope'"),
    (["matrix", "BAD", "--model", "warp"], r"--model: unknown model 'warp'"),
    (["solve", "BAD", "--solver", "no_such_module:fn"], r"cannot import module 'no_such_module'"),
    (["run"], r"the following arguments are required: --instances"),
    (["frobnicate"], r"invalid choice: 'frobnicate'"),
    (["run", "--instances", "DIR", "--scheduler", "bogus://nowhere", "--out", "OUT"],
     r"--scheduler: cannot connect to bogus://nowhere: unknown address scheme"),
    (["run", "--instances", "NOWHERE"], r"--instances: .*NOWHERE: no such directory"),
    (["run", "--instances", "DIR", "--runs", "0"], r"--runs: must be at least 1"),
    (["run", "--instances", "DIR", "--budget", "0"], r"--budget: must be at least 1"),
    (["solve", "BAD", "--solver", "paper-de", "--budget", "50"], r"budget 50 is smaller than the population 100"),
    (["solve", "BAD", "--solver", "random-search", "--budget", "0"], r"--budget: must be at least 1, got 0"),
    (["solve", "BROKEN"], r"broken\.json: uavs\[1\]: expected a number"),
])
def test_bad_usage_is_one_line_exit_2(write_instance, tmp_path, args, pattern):
    good = write_instance(simple_doc(), "good.json")
    broken = write_instance(simple_doc(uavs=[[0, 0], [0, "a"]]), "broken.json")
    folder = tmp_path / "dir"
    folder.mkdir()
    (folder / "one.json").write_text(json.dumps(simple_doc()))
    args = [{"BAD": good, "BROKEN": broken, "DIR": folder, "OUT": tmp_path / "out",
             "NOWHERE": tmp_path / "NOWHERE"}.get(a, a) for a in args]
    assert_one_line_error(cli(*args), pattern)


def test_run_skips_a_bad_file_completes_the_rest_and_resumes(tmp_path):
    folder = tmp_path / "instances"
    folder.mkdir()
    (folder / "good.json").write_text(json.dumps(simple_doc(name="good")))
    (folder / "bad.json").write_text(json.dumps(simple_doc(name="bad", zones=[{"center": [0, 0], "radius": -1}])))
    out = tmp_path / "out"
    args = ["run", "--instances", folder, "--runs", "3", "--out", out, "--solvers", "lsa", "paper-de",
            "--workers", "1", "--budget", "2000", "--no-plots"]
    first = cli(*args)
    assert first.returncode == 2
    errors = [line for line in first.stderr.splitlines() if line.startswith("allocbench: error:")]
    assert errors == [f"allocbench: error: {folder / 'bad.json'}: zones[0].radius: must be > 0, got -1"]
    results = pd.read_csv(out / "results.csv")
    assert set(results["instance"]) == {"good"}
    assert list(results.columns[:13]) == ["instance", "model", "solver", "seed", "cost", "optimum", "gap", "success",
                                          "nfe", "nfe_to_best", "seconds", "status", "message"]
    assert len(results) == 3 * (1 + 3)  # three models x (one lsa run + three paper-de runs)
    summary = pd.read_csv(out / "summary.csv")
    assert {"success_rate", "success_ci_low", "success_ci_high", "gap_mean", "gap_median", "gap_max", "ert_nfe",
            "seconds_mean", "runs"} <= set(summary.columns)
    assert (out / "report.md").read_text().startswith("# allocbench report")
    second = cli(*args)
    assert "0 new runs (12 kept from the store)" in second.stderr
    again = pd.read_csv(out / "results.csv")
    pd.testing.assert_frame_equal(results.drop(columns=["seconds", "certificate_s"]), again.drop(columns=["seconds", "certificate_s"]))
    # more runs: only the new repetitions execute
    third = cli(*[a if a != "3" else "5" for a in args])
    assert "6 new runs (12 kept from the store)" in third.stderr


def test_run_with_a_user_solver_module(tmp_path):
    (tmp_path / "mysolver.py").write_text(
        "import numpy as np\n"
        "def nearest(problem, rng):\n"
        "    taken, out = set(), []\n"
        "    for row in problem.costs:\n"
        "        j = next(int(j) for j in np.argsort(row) if j not in taken)\n"
        "        taken.add(j); out.append(j)\n"
        "    return out\n")
    folder = tmp_path / "inst"
    folder.mkdir()
    (folder / "a.json").write_text(json.dumps(simple_doc(name="a")))
    proc = cli("run", "--instances", folder, "--runs", "2", "--out", tmp_path / "o", "--solvers", "lsa",
               "mysolver:nearest", "--workers", "2", "--no-plots", "--models", "euclidean",
               env_extra={"PYTHONPATH": f"{tmp_path}{os.pathsep}{ROOT}"})
    assert proc.returncode == 0, proc.stderr
    results = pd.read_csv(tmp_path / "o" / "results.csv")
    mine = results[results["solver"] == "mysolver:nearest"]
    assert len(mine) == 2 and (mine["status"] == "feasible").all() and mine["success"].all()


def test_solvers_lists_every_solver_with_its_kind():
    proc = cli("solvers")
    assert proc.returncode == 0
    for name, kind in [("lsa", "exact"), ("ortools-lsa", "exact"), ("milp-cvxpy", "exact"), ("milp-ortools", "exact"),
                       ("paper-de", "heuristic"), ("memetic-de", "heuristic"), ("random-search", "heuristic"),
                       ("greedy", "heuristic")]:
        assert any(line.split()[:2] == [name, kind] for line in proc.stdout.splitlines()), name
    assert ("params: population=100, F=0.5, CR=0.9, tie_break=stable (stable|random), "
            "donors=exclude-target (exclude-target|include-target), generations=auto (auto|int)") in proc.stdout


def test_generate_is_seeded_and_records_its_parameters(tmp_path):
    args = ["generate", "--layout", "corridor", "--n-uavs", "6", "--n-tasks", "5", "--zones", "3", "--seed", "4",
            "--count", "2"]
    one, two = cli(*args, "--out", tmp_path / "a"), cli(*args, "--out", tmp_path / "b")
    assert one.returncode == 0 and two.returncode == 0
    files = sorted((tmp_path / "a").glob("*.json"))
    assert len(files) == 2
    for f in files:
        assert f.read_bytes() == (tmp_path / "b" / f.name).read_bytes()
        doc = json.loads(f.read_text())
        assert doc["generator"].items() >= {"layout": "corridor", "n_uavs": 6, "n_tasks": 5, "zones": 3, "seed": 4}.items()
        assert len(doc["uavs"]) == 6 and len(doc["tasks"]) == 5 and len(doc["zones"]) == 3
        assert max(p[0] for p in doc["uavs"]) < min(z["center"][0] for z in doc["zones"])  # UAVs on one side
        assert max(z["center"][0] for z in doc["zones"]) < min(p[0] for p in doc["tasks"])  # tasks on the other
    assert json.loads(files[0].read_text())["uavs"] != json.loads(files[1].read_text())["uavs"]
    assert_one_line_error(cli("generate", "--layout", "spiral", "--n-uavs", "2", "--n-tasks", "2", "--out", tmp_path),
                          r"invalid choice: 'spiral'")
    # --family, the layout's older name, writes the same files
    assert cli(*["--family" if a == "--layout" else a for a in args], "--out", tmp_path / "c").returncode == 0
    assert all(f.read_bytes() == (tmp_path / "c" / f.name).read_bytes() for f in files)


@pytest.mark.parametrize("verb", ["matrix", "solve"])
def test_matrix_and_solve_start_up_without_heavy_packages(verb):
    code = ("import sys, io, contextlib\n"
            "from allocbench.cli import main\n"
            f"with contextlib.redirect_stdout(io.StringIO()): main(['{verb}', r'{PAPER / 'simple-r5.json'}'])\n"
            "heavy = [m for m in ('cvxpy', 'ortools', 'matplotlib', 'pandas', 'distributed') if m in sys.modules]\n"
            "print(heavy)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert proc.stdout.strip() == "[]", proc.stdout + proc.stderr


def test_bare_allocbench_prints_the_usage_and_every_verb():
    proc = cli(process=True)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    for verb in ("run", "solve", "matrix", "generate", "check", "solvers", "compare", "export", "scaling"):
        assert verb in proc.stderr


def test_help_shows_defaults_of_zero():
    assert "(default: 0)" in cli("run", "--help").stdout
    text = cli("generate", "--help").stdout
    assert text.count("(default: 0)") >= 2  # --zones and --seed


@pytest.mark.parametrize("args, pattern", [
    (["check", "--baseline", "nosuch.json"],
     r"^allocbench: error: nosuch\.json: cannot read the baseline: No such file or directory$"),
    (["export", "OUT", "--format", "xml", "--to", "T"], r"invalid choice: 'xml' \(choose from 'ioh', 'csv'\)"),
    (["solve", "GOOD", "--solver", "paper-de[f=0.7]"], r"unknown parameter 'f'; did you mean 'F'\?"),
    (["generate", "--layout", "gap", "--n-uavs", "2", "--n-tasks", "2", "--out", "OUT"],
     r"'gap' is a problem family: give it as --problem gap"),
    (["run", "--instances", "DIR", "--reference", "nosuch"], r"--reference: unknown solver 'nosuch'"),
    (["run", "--instances", "DIR", "--reference", "lsa"], r"--reference: lsa is an exact solver"),
])
def test_more_bad_usage_is_one_line_exit_2(write_instance, tmp_path, args, pattern):
    good = write_instance(simple_doc(), "good.json")
    folder = tmp_path / "dir"
    folder.mkdir()
    (folder / "one.json").write_text(json.dumps(simple_doc()))
    args = [{"GOOD": good, "DIR": folder, "OUT": tmp_path / "out", "T": tmp_path / "t"}.get(a, a) for a in args]
    assert_one_line_error(cli(*args, cwd=tmp_path), pattern)


def test_solve_defaults_to_the_instances_own_model_and_says_which(write_instance):
    path = write_instance(simple_doc(models=["euclidean"]))
    out = json.loads(cli("solve", path, "--json").stdout)
    assert out["model"] == "euclidean"
    assert out["cost"] == pytest.approx(200.0)  # two straight flights of 100, not the detour around the zone
    assert "[euclidean, lap]" in cli("solve", path).stdout


def test_a_requested_solver_that_runs_on_no_instance_is_an_error_and_the_rest_runs(write_instance, tmp_path):
    folder = tmp_path / "dir"
    folder.mkdir()
    (folder / "one.json").write_text(json.dumps(simple_doc()))
    proc = cli("run", "--instances", folder, "--solvers", "lsa", "gap-tabu", "--runs", "1", "--no-plots", "--quiet",
               "--out", tmp_path / "out")
    assert proc.returncode == 2
    assert "allocbench: error: --solvers: gap-tabu runs on no instance of this sweep" in proc.stderr
    assert (tmp_path / "out" / "report.md").exists()


def test_open_readings_run_only_when_asked_and_are_said(tmp_path):
    folder = tmp_path / "dir"
    folder.mkdir()
    (folder / "p.json").write_text((PAPER / "simple-r5.json").read_text())
    base = ("run", "--instances", folder, "--models", "fast", "--runs", "1", "--budget", "200", "--no-plots")
    asked = cli(*base, "--solvers", "lsa", "paper-de", "--out", tmp_path / "a")
    assert asked.returncode == 0, asked.stderr
    assert set(pd.read_csv(tmp_path / "a" / "results.csv").solver) == {"lsa", "paper-de"}
    assert "every heuristic is tested against paper-de" in asked.stderr
    readings = cli(*base, "--solvers", "lsa", "paper-de", "--open-readings", "--out", tmp_path / "b")
    assert "also running paper-de's open readings" in readings.stderr
    solvers = set(pd.read_csv(tmp_path / "b" / "results.csv").solver)
    assert {"paper-de[tie_break=random]", "paper-de[donors=include-target]", "paper-de[budget=20100]"} <= solvers
    accounting = (tmp_path / "b" / "report.md").read_text()
    assert "an open reading of the paper's DE" in accounting


def test_without_the_reference_the_report_says_why_there_are_no_tests(tmp_path):
    folder = tmp_path / "dir"
    folder.mkdir()
    (folder / "one.json").write_text(json.dumps(simple_doc()))
    proc = cli("run", "--instances", folder, "--solvers", "lsa", "greedy", "--no-plots", "--out", tmp_path / "o")
    assert "no statistical tests: the reference paper-de runs on no instance" in proc.stderr
    assert "No tests: the reference paper-de ran on no instance" in (tmp_path / "o" / "report.md").read_text()
