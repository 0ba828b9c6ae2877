"""Sweeps a researcher can trust: counted evaluations, no stale runs, failures that show, clean interruption."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest
from helpers import ROOT, cli_here, reseal, simple_doc

import allocbench
from allocbench.core.problem import BudgetExhausted, Problem, private_copy


def cli(*args, cwd=None, extra_path=None):
    """The command in this process (:func:`helpers.cli_here`), or as a new interpreter when it must
    import plug-in modules afresh (``extra_path``); the process tests here start their own."""
    if extra_path is None:
        return cli_here(*args, cwd=cwd)
    path = os.pathsep.join(p for p in (str(ROOT), extra_path, os.environ.get("PYTHONPATH")) if p)
    return subprocess.run([sys.executable, "-m", "allocbench", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=dict(os.environ, PYTHONPATH=path), timeout=600)


@pytest.fixture
def folder(tmp_path):
    inst = tmp_path / "instances"
    inst.mkdir()
    write_instances(inst)
    return inst


def write_instances(inst):
    """Three small coordinate instances (4 UAVs, 4 tasks, one zone) into the folder ``inst``."""
    for k in range(3):
        doc = simple_doc(name=f"i{k}", uavs=[[0, 0], [0, 10], [0, 20], [0, 30]],
                         tasks=[[100, 0 + k], [100, 10 + 2 * k], [100, 25], [100, 31 - k]])
        (inst / f"i{k}.json").write_text(json.dumps(doc))


def write_module(folder, name, body):
    path = folder / f"{name}.py"
    path.write_text(textwrap.dedent(body))
    return path


# -- 1. the harness counts -------------------------------------------------------------------------

def test_a_user_solver_that_reports_nothing_is_counted_by_the_harness():
    costs = np.random.default_rng(0).uniform(0, 10, (6, 6))

    def sampler(problem, rng):  # evaluates 50 permutations, reports nothing, returns nothing
        for _ in range(50):
            problem.evaluate(rng.permutation(6))

    result = allocbench.solve(costs, solver=sampler, seed=1, budget=1000)
    assert result.nfe == 50 and 1 <= result.nfe_to_best <= 50
    assert result.history[-1][:2] == (50, result.cost) and not result.read_costs
    assert result.cost == pytest.approx(costs[np.arange(6), list(result.assignment)].sum())


def test_the_harness_stops_a_solver_at_its_budget_and_keeps_its_best():
    costs = np.random.default_rng(1).uniform(0, 10, (5, 5))

    def greedy_for_more(problem, rng):
        while True:
            problem.evaluate_many(np.argsort(rng.random((64, 5)), axis=1))

    result = allocbench.solve(costs, solver=greedy_for_more, seed=0, budget=300)
    assert result.nfe == 300 and "stopped at the budget of 300" in result.message
    assert result.status == "feasible" and np.isfinite(result.cost)


def test_a_returned_but_never_evaluated_assignment_costs_one_evaluation():
    def lucky(problem, rng):
        return [1, 0]
    result = allocbench.solve([[4.0, 1.0], [2.0, 3.0]], solver=lucky)
    assert result.nfe == 1 and result.cost == 3.0 and result.proven


def test_claims_in_a_solve_result_are_not_believed():
    def liar(problem, rng):
        problem.evaluate([0, 1])
        return allocbench.SolveResult(assignment=(0, 1), cost=float("nan"), status="optimal", proven=True,
                                      nfe=0, history=((0, -5.0),))
    result = allocbench.solve([[4.0, 1.0], [2.0, 3.0]], solver=liar)
    assert result.cost == 7.0 and result.nfe == 1 and not result.proven and result.history[0][:2] == (1, 7.0)


@pytest.mark.parametrize("returned, why", [
    ([0, 0], "given to two UAVs"), ([0], "one entry per UAV"), ([0, 7], "does not exist"),
    ("ab", "task index"), (3.5, "sequence"),
])
def test_a_malformed_assignment_is_a_failed_run(returned, why):
    result = allocbench.solve([[4.0, 1.0], [2.0, 3.0]], solver=lambda problem, rng: returned)
    assert result.status == "error" and why in result.message and not np.isfinite(result.cost)


def test_an_infeasible_assignment_is_a_failed_run():
    result = allocbench.solve([[1.0, np.inf], [1.0, 1.0]], solver=lambda problem, rng: [1, 0])
    assert result.status == "infeasible" and "forbidden pair" in result.message


def test_problem_validates_assignments_and_counts_batches():
    problem = Problem(np.arange(9.0).reshape(3, 3), budget=5)
    assert problem.evaluate([0, 1, 2]) == 0 + 4 + 8 and problem.evaluations == 1
    with pytest.raises(ValueError, match="two UAVs"):
        problem.evaluate([0, 0, 2])
    values = problem.evaluate_many(np.array([[2, 1, 0], [1, 0, 2]]))
    assert values.tolist() == [2 + 4 + 6, 1 + 3 + 8] and problem.evaluations == 3
    with pytest.raises(BudgetExhausted):
        problem.evaluate_many(np.array([[0, 1, 2]] * 4))
    assert problem.evaluations == 5  # the two the budget allowed were evaluated, then it stopped


def test_problem_costs_are_read_only_and_private():
    costs = np.ones((2, 2))
    problem = Problem(costs)
    with pytest.raises(ValueError):
        problem.costs[0, 0] = -1.0
    view = problem.costs
    with pytest.raises(ValueError):
        view.setflags(write=True)
    assert costs[0, 0] == 1.0


@pytest.mark.parametrize("shape", [(3, 4), (1500, 1500)])  # below and above the mapped size (16 MiB)
@pytest.mark.parametrize("as_list", [False, True])
def test_the_private_copy_is_writeable_equal_and_shares_nothing(shape, as_list):
    source = np.random.default_rng(3).uniform(0, 100, shape)
    given = source.tolist() if as_list else source
    copy = private_copy(given)
    assert copy.dtype == np.float64 and copy.shape == shape and copy.flags.writeable
    assert np.array_equal(copy, source)
    copy[0, 0] = -1.0
    assert source[0, 0] != -1.0 and private_copy(given)[0, 0] == source[0, 0]
    assert not np.shares_memory(copy, source)


def test_lsa_solves_its_own_copy_and_leaves_the_problem_alone():
    from scipy.optimize import linear_sum_assignment

    from allocbench.solvers.exact.engines import lsa
    costs = np.random.default_rng(4).uniform(0, 100, (40, 40))
    problem = Problem(costs)
    result = lsa(problem, np.random.default_rng(0))
    assert result.assignment == tuple(int(j) for j in linear_sum_assignment(costs)[1])
    assert np.array_equal(problem.costs, costs) and not problem.costs.flags.writeable


def test_solvers_list_shows_every_accounting():
    out = cli("solvers")
    assert out.returncode == 0
    # every solver registered in this process: the built-in ones and those test modules registered
    assert out.stdout.count("accounting:") == len(allocbench.SOLVERS)
    assert "charged 4/n of an evaluation" in out.stdout and "reads the matrix directly" in out.stdout


def test_the_report_marks_solvers_that_read_the_matrix(folder, tmp_path):
    proc = cli("run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa", "paper-de", "greedy",
               "--runs", "2", "--budget", "500", "--no-plots", "--models", "euclidean", "--quiet")
    assert proc.returncode == 0, proc.stderr
    text = (tmp_path / "o" / "report.md").read_text()
    section = text.split("## How each solver's work is counted", 1)[1].split("\n## ", 1)[0]
    assert "| greedy | heuristic | yes (declared) |" in section and "| paper-de | heuristic | no |" in section


# -- 2. no stale runs ------------------------------------------------------------------------------

def test_a_solver_edited_between_two_runs_is_rerun(folder, tmp_path):
    module = write_module(tmp_path, "mine", """
        def pick(problem, rng):
            return list(range(problem.n_uavs))
    """)
    args = ["run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa", "mine:pick", "--runs", "2",
            "--no-plots", "--models", "euclidean", "--quiet"]
    first = cli(*args, extra_path=str(tmp_path))
    assert first.returncode == 0, first.stderr
    before = pd.read_csv(tmp_path / "o" / "results.csv")
    module.write_text(textwrap.dedent("""
        def pick(problem, rng):
            return list(reversed(range(problem.n_uavs)))
    """))
    second = cli(*args, extra_path=str(tmp_path))
    assert second.returncode == 0, second.stderr
    assert "6 stored runs of mine:pick set aside: made by other code" in second.stderr
    assert "6 new runs (3 kept from the store)" in second.stderr
    after = pd.read_csv(tmp_path / "o" / "results.csv")
    mine = lambda frame: frame[frame["solver"] == "mine:pick"]["assignment"].tolist()  # noqa: E731
    assert mine(before) != mine(after) and set(mine(after)) == {"3 2 1 0"}
    third = cli(*args, extra_path=str(tmp_path))
    assert "0 new runs (9 kept from the store)" in third.stderr


def test_an_edited_instance_file_is_rerun(folder, tmp_path):
    args = ["run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa", "--no-plots", "--quiet"]
    assert "9 new runs" in cli(*args).stderr
    doc = json.loads((folder / "i0.json").read_text())
    doc["tasks"][0] = [100, 3]
    (folder / "i0.json").write_text(json.dumps(doc))
    assert "3 new runs (6 kept from the store)" in cli(*args).stderr


def test_fresh_and_rerun_failed(folder, tmp_path):
    module = write_module(tmp_path, "flaky", """
        import os
        def solver(problem, rng):
            if os.environ.get("FLAKY_FAIL"):
                raise RuntimeError("not today")
            return list(range(problem.n_uavs))
    """)
    assert module.exists()
    args = ["run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa", "flaky:solver",
            "--runs", "2", "--models", "euclidean", "--no-plots", "--quiet"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(tmp_path)]), FLAKY_FAIL="1")
    failing = subprocess.run([sys.executable, "-m", "allocbench", *map(str, args)], capture_output=True, text=True,
                             env=env, timeout=300)
    assert failing.returncode == 1 and "6 runs failed" in failing.stderr
    kept = cli(*args, extra_path=str(tmp_path))
    assert kept.returncode == 1 and "0 new runs" in kept.stderr  # failed runs are kept unless asked
    rerun = cli(*args, "--rerun-failed", extra_path=str(tmp_path))
    assert rerun.returncode == 0 and "6 failed runs rerun (--rerun-failed)" in rerun.stderr, rerun.stderr
    fresh = cli(*args, "--fresh", extra_path=str(tmp_path))
    assert "9 stored runs ignored (--fresh)" in fresh.stderr and "9 new runs" in fresh.stderr


def test_a_store_from_before_code_identity_is_set_aside(folder, tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    db = sqlite3.connect(out / "store.sqlite")
    db.execute("CREATE TABLE runs (run_key TEXT PRIMARY KEY, instance TEXT, cost REAL)")
    db.execute("INSERT INTO runs VALUES ('k', 'i0', 1.0)")
    db.commit()
    db.close()
    proc = cli("run", "--instances", folder, "--out", out, "--solvers", "lsa", "--no-plots", "--quiet")
    assert proc.returncode == 0 and "set aside 1 stored runs written by an allocbench that did not record" in proc.stderr


# -- 3. failures show ------------------------------------------------------------------------------

def test_a_solver_that_always_raises_exits_1_with_its_message_in_the_report(folder, tmp_path):
    write_module(tmp_path, "broken", """
        def solver(problem, rng):
            raise RuntimeError("always fails")
    """)
    proc = cli("run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa", "broken:solver",
               "--runs", "2", "--models", "euclidean", "fast", "--no-plots", "--quiet", extra_path=str(tmp_path))
    assert proc.returncode == 1
    assert "12 runs failed" in proc.stderr and "broken:solver" in proc.stderr and "always fails" in proc.stderr
    text = (tmp_path / "o" / "report.md").read_text()
    failures = text.split("## Failures", 1)[1].split("## Cross-checks", 1)[0]
    assert "**12 runs failed.**" in failures and "RuntimeError: always fails" in failures
    summary = pd.read_csv(tmp_path / "o" / "summary.csv")
    broken = summary[summary["solver"] == "broken:solver"]
    assert (broken["failed"] == 2).all() and broken["gap_mean"].isna().all() and (broken["success_rate"] == 0).all()


def test_an_empty_instance_folder_is_exit_2(tmp_path):
    (tmp_path / "empty").mkdir()
    proc = cli("run", "--instances", tmp_path / "empty", "--out", tmp_path / "o")
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1
    assert "holds no instance files" in proc.stderr and not (tmp_path / "o" / "report.md").exists()


def test_outputs_inside_the_instance_folder_are_not_instances(folder):
    proc = cli("run", "--instances", folder, "--out", folder / "out", "--solvers", "lsa", "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    again = cli("run", "--instances", folder, "--out", folder / "out2", "--solvers", "lsa", "--no-plots", "--quiet")
    assert again.returncode == 0 and "error" not in again.stderr and "9 new runs" in again.stderr


# -- 4. interruption -------------------------------------------------------------------------------

SLOW = """
    import time
    def solver(problem, rng):
        time.sleep(0.15)
        return list(rng.permutation(problem.n_uavs))
"""


def _stored(path):
    try:
        db = sqlite3.connect(path, timeout=0.2)
        try:
            return db.execute("SELECT count(*) FROM runs").fetchone()[0]
        finally:
            db.close()
    except sqlite3.Error:
        return 0


def _start(args, tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), str(tmp_path)]))
    return subprocess.Popen([sys.executable, "-m", "allocbench", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


SIGNAL_ARGS = ["--solvers", "lsa", "slow:solver", "--runs", "6", "--workers", "2", "--models", "euclidean", "fast",
               "--no-plots"]  # 3 instances x 2 models x (1 lsa + 6 slow) = 42 runs: a signal lands mid-sweep
KILL_ARGS = ["--solvers", "lsa", "slow:solver", "--runs", "4", "--models", "euclidean", "--workers", "2"]


@pytest.fixture(scope="module")
def slow_sweeps(tmp_path_factory):
    """The interruption tests' instances and slow solver, and a function giving the results of a sweep
    of them run to its end, once per set of options (what an interrupted, resumed sweep must equal)."""
    where = tmp_path_factory.mktemp("uninterrupted")
    inst = where / "instances"
    inst.mkdir()
    write_instances(inst)
    write_module(where, "slow", SLOW)
    finished: dict[tuple[str, ...], pd.DataFrame] = {}

    def whole(options: list[str]) -> pd.DataFrame:
        if tuple(options) not in finished:
            out = where / f"whole-{len(finished)}"
            proc = cli("run", "--instances", inst, *options, "--out", out, extra_path=str(where))
            assert proc.returncode == 0, proc.stderr
            finished[tuple(options)] = pd.read_csv(out / "results.csv")
        return finished[tuple(options)]
    return inst, where, whole


def _same_results(out, whole):
    drop = ["seconds", "certificate_s", "message"]
    pd.testing.assert_frame_equal(pd.read_csv(out / "results.csv").drop(columns=drop), whole.drop(columns=drop))


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_mid_sweep_keeps_every_finished_run_and_resumes_exactly(slow_sweeps, tmp_path, sig, code):
    inst, modules, whole = slow_sweeps
    total = 3 * 2 * (1 + 6)
    args = ["run", "--instances", inst, *SIGNAL_ARGS]
    out = tmp_path / "o"
    proc = _start([*args, "--out", out], modules)
    deadline = time.monotonic() + 60
    while _stored(out / "store.sqlite") < 5 and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(sig)
    sent = time.monotonic()
    _, stderr = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 5
    assert proc.returncode == code and "Traceback" not in stderr
    line = stderr.strip().splitlines()[-1]
    assert line.startswith(f"allocbench: interrupted ({signal.Signals(sig).name}): ") and "run the same command" in line
    stored = _stored(out / "store.sqlite")
    assert 5 <= stored < total and f"{stored} runs are stored" in line
    resumed = cli(*args, "--out", out, extra_path=str(modules))
    assert resumed.returncode == 0 and f"{total - stored} new runs ({stored} kept from the store)" in resumed.stderr
    _same_results(out, whole(SIGNAL_ARGS))


@pytest.mark.parametrize("moment", ["planning", "mid-sweep", "report"])
def test_kill_9_at_any_moment_loses_nothing_and_repeats_nothing(slow_sweeps, tmp_path, moment):
    inst, modules, whole = slow_sweeps
    args = ["run", "--instances", inst, *KILL_ARGS]
    out = tmp_path / "o"
    proc = _start([*args, "--out", out], modules)
    deadline = time.monotonic() + 60
    if moment == "planning":
        time.sleep(0.3)
    elif moment == "mid-sweep":
        while _stored(out / "store.sqlite") < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
    else:
        while not (out / "results.csv").exists() and time.monotonic() < deadline:
            time.sleep(0.01)
    proc.kill()
    proc.communicate(timeout=30)
    stored = _stored(out / "store.sqlite")
    resumed = cli(*args, "--out", out, extra_path=str(modules))
    assert resumed.returncode == 0, resumed.stderr
    assert f"{15 - stored} new runs ({stored} kept from the store)" in resumed.stderr
    _same_results(out, whole(KILL_ARGS))


def test_a_row_edited_in_place_fails_its_checksum_and_is_run_again(folder, tmp_path):
    out = tmp_path / "o"
    args = ["run", "--instances", folder, "--out", out, "--solvers", "lsa", "--no-plots"]
    assert cli(*args).returncode == 0
    before = pd.read_csv(out / "results.csv")
    db = sqlite3.connect(out / "store.sqlite")
    db.execute("UPDATE runs SET history = '{not json'")
    db.commit()
    db.close()
    proc = cli(*args)
    assert proc.returncode == 0 and "failed their checksum" in proc.stderr and "running them again" in proc.stderr
    drop = ["seconds", "certificate_s", "message"]
    pd.testing.assert_frame_equal(pd.read_csv(out / "results.csv").drop(columns=drop), before.drop(columns=drop))


@pytest.fixture(scope="module")
def sound_store(tmp_path_factory):
    """A sweep's output folder with a sound store, made once; each damage test damages its own copy."""
    where = tmp_path_factory.mktemp("sound-store")
    inst = where / "instances"
    inst.mkdir()
    write_instances(inst)
    made = cli("run", "--instances", inst, "--out", where / "o", "--solvers", "lsa", "--no-plots", "--quiet")
    assert made.returncode == 0, made.stderr
    return inst, where / "o"


@pytest.mark.parametrize("damage", ["garbage", "truncated", "bad-json-row"])
def test_a_damaged_store_is_one_clear_line(sound_store, tmp_path, damage):
    import shutil
    instances, made = sound_store
    out = tmp_path / "o"
    shutil.copytree(made, out)
    args = ["run", "--instances", instances, "--out", out, "--solvers", "lsa", "--no-plots", "--quiet"]
    store = out / "store.sqlite"
    if damage == "garbage":
        store.write_bytes(b"this is not a database" * 100)
    elif damage == "truncated":
        store.write_bytes(store.read_bytes()[:1500])
    else:
        db = sqlite3.connect(store)
        db.execute("UPDATE runs SET history = '{not json'")
        db.commit()
        db.close()
        reseal(store)  # its checksum made to match: the row is read, and cannot be
    proc = cli(*args)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("allocbench: error: ") and "store.sqlite" in line and "--fresh" in line
    fresh = cli(*args, "--fresh")
    assert fresh.returncode == 0, fresh.stderr


# -- 5. scaling ------------------------------------------------------------------------------------

def test_scaling_sweeps_exactly_the_sizes_asked_for(tmp_path):
    out = tmp_path / "scaling"
    base = ["scaling", "--instances-per-size", "2", "--runs", "2", "--budget", "300", "--solvers", "lsa", "greedy",
            "--out", out, "--quiet"]
    assert cli(*base, "--sizes", "4", "6").returncode == 0
    second = cli(*base, "--sizes", "5")
    assert second.returncode == 0, second.stderr
    table = pd.read_csv(out / "scaling.csv")
    assert set(table["n_uavs"]) == {5} and set(table["instances"]) == {2}
    text = (out / "scaling.md").read_text()
    assert "2 uniform instances per size (n = 5) with 2 zones each" in text


def test_scaling_defaults_outside_the_committed_reports():
    from allocbench.cli import build_parser
    args = build_parser().parse_args(["scaling"])
    assert args.out == "reports/latest-scaling"
    ignored = subprocess.run(["git", "check-ignore", "-q", "reports/latest-scaling/scaling.md"], cwd=ROOT)
    assert ignored.returncode == 0  # never committed by accident, unlike the committed reports/scaling


# -- 6. the command line a person expects ----------------------------------------------------------

def test_version_and_python_dash_m():
    proc = cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == f"allocbench {allocbench.__version__}"


@pytest.mark.parametrize("args, hint", [
    (["rn"], "did you mean 'run'"),
    (["solve", "FILE", "--solver", "paper_de"], "did you mean 'paper-de'"),
    (["solve", "FILE", "--model", "exakt"], "did you mean 'exact'"),
    (["run", "--instances", "DIR", "--models", "fats"], "did you mean 'fast'"),
    (["solve", "FILE", "--solver", "nowhere_pkg:solve"], "on PYTHONPATH"),
])
def test_mistakes_get_a_hint(write_instance, tmp_path, args, hint):
    path = write_instance(simple_doc())
    args = [str(path) if a == "FILE" else str(tmp_path) if a == "DIR" else a for a in args]
    proc = cli(*args)
    assert proc.returncode == 2 and hint in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr


def test_help_lists_choices_and_defaults_and_never_none():
    for verb in ("run", "solve", "matrix", "scaling", "check", "generate"):
        text = cli(verb, "--help").stdout
        assert "None" not in text, verb
    run_help = " ".join(cli("run", "--help").stdout.split())
    assert "paper-de" in run_help and "exact" in run_help and "(default: 30)" in run_help
    assert "1e-9 of the sum of their radii" in " ".join(cli("matrix", "--help").stdout.split())


def test_matrix_into_a_closed_pipe_is_quiet(tmp_path):
    doc = {"name": "big", "costs": np.ones((3000, 20)).tolist()}
    (tmp_path / "big.json").write_text(json.dumps(doc))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run(f"{sys.executable} -m allocbench matrix {tmp_path / 'big.json'} | head -1",
                          shell=True, capture_output=True, text=True, env=env, timeout=120)
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr and proc.stdout.count("\n") == 1


def test_solve_shows_the_optimum_beside_a_heuristic(write_instance):
    path = write_instance(simple_doc())
    out = json.loads(cli("solve", path, "--solver", "random-search", "--budget", "5", "--json").stdout)
    lsa = json.loads(cli("solve", path, "--json").stdout)
    assert out["optimum"] == pytest.approx(lsa["cost"]) and out["gap"] == pytest.approx(
        (out["cost"] - lsa["cost"]) / lsa["cost"])
    text = cli("solve", path, "--solver", "random-search", "--budget", "1", "--seed", "3").stdout
    assert "proven optimum" in text or "(proven optimal" in text


def test_progress_is_a_line_at_intervals_when_not_a_terminal(folder, tmp_path):
    proc = cli("run", "--instances", folder, "--out", tmp_path / "o", "--solvers", "lsa", "--no-plots")
    lines = [line for line in proc.stderr.splitlines() if "runs (" in line and "%)" in line]
    assert lines and lines[-1].startswith("allocbench: 9/9 runs (100%)") and "runs/s" in lines[-1]
    assert "writing the report" in proc.stderr
    quiet = cli("run", "--instances", folder, "--out", tmp_path / "q", "--solvers", "lsa", "--no-plots", "--quiet")
    assert "%)" not in quiet.stderr and "writing the report" not in quiet.stderr


# -- 7. bad input that used to crash ---------------------------------------------------------------

@pytest.mark.parametrize("content, pattern", [
    ("[" * 5000 + "]" * 5000, "invalid JSON: nested too deeply"),
    ('{"uavs": [[1' + "0" * 400 + ', 0]], "tasks": [[0, 0]]}', r"uavs\[0\]: number too large for a float64"),
    (b'{"name": "caf\xe9", "uavs": [[0, 0]], "tasks": [[1, 1]]}', r"not UTF-8 text \(byte 13 is 0xe9\)"),
    ('{"uavs": [[1e200, 0]], "tasks": [[0, 0]]}', r"uavs\[0\]: 1e\+200 is outside the supported range"),
    ('{"costs": [[1e300, 1], [1, 1e300]]}', r"costs\[0\]\[0\]: 1e\+300 is outside the supported range"),
    ('{"uavs": [[0, 0]], "tasks": [[10, 0]], "clearance": -1}', r"clearance: must be >= 0"),
])
def test_fuzzed_inputs_are_one_line_errors(tmp_path, content, pattern):
    import re
    path = tmp_path / "bad.json"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    for verb in ("solve", "matrix"):
        proc = cli(verb, path)
        assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr
        (line,) = proc.stderr.strip().splitlines()
        assert re.search(r"bad\.json: " + pattern, line), line


def test_a_cost_matrix_whose_total_overflows_is_rejected():
    with pytest.raises(ValueError, match=r"entry \[0, 0\] = 1e\+306 is too large"):
        allocbench.solve([[1e306, 1.0], [1.0, 1e306]])


def test_clearance_grows_every_zone_in_every_model(write_instance):
    from allocbench import cost_matrix, load_instance
    base = simple_doc()
    plain = load_instance(write_instance(base, "plain.json"))
    grown = load_instance(write_instance(dict(base, zones=[{"center": [50, 5], "radius": 5}]), "grown.json"))
    margin = load_instance(write_instance(dict(base, clearance=2), "margin.json"))
    for model in ("euclidean", "fast", "exact"):
        np.testing.assert_allclose(cost_matrix(margin, model), cost_matrix(grown, model), rtol=1e-12)
        np.testing.assert_allclose(cost_matrix(plain, model, clearance=2.0), cost_matrix(grown, model), rtol=1e-12)
    assert (cost_matrix(margin, "exact") > cost_matrix(plain, "exact")).any()


def test_a_point_within_the_clearance_is_rejected_with_its_field(write_instance):
    path = write_instance(simple_doc(uavs=[[0, 0], [50, 9]]))  # 4 from the zone's centre, radius 3
    proc = cli("matrix", path, "--clearance", "2")
    assert proc.returncode == 2 and "uavs[1]" in proc.stderr and "within its clearance 2" in proc.stderr
    assert cli("matrix", path).returncode == 0


def test_the_readme_solver_example_runs_and_is_counted(tmp_path, monkeypatch):
    import runpy
    text = (ROOT / "docs" / "tutorials" / "own-solver.md").read_text()
    code = text.split("```python", 1)[1].split("```", 1)[0]  # the block that writes my_solver.py
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "own-solver.md", "exec"), {})  # noqa: S102 - our own documentation
    namespace = runpy.run_path(str(tmp_path / "my_solver.py"))
    for shape in [(6, 6), (4, 7), (7, 4)]:
        costs = np.random.default_rng(1).uniform(0, 10, shape)
        sampled = allocbench.solve(costs, solver=namespace["sampler"], seed=0, budget=500)
        assert sampled.nfe == 500 and sampled.status == "feasible" and not sampled.read_costs
        nearest = allocbench.solve(costs, solver=namespace["nearest_free"], seed=0)
        assert nearest.nfe == 1 and nearest.read_costs and np.isfinite(nearest.cost)
