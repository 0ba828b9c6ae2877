"""Statistical comparisons (tests.csv) and sweep-vs-sweep comparison (allocbench compare)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest
from helpers import ROOT, cli_here, simple_doc
from scipy.stats import fisher_exact, mannwhitneyu

from allocbench.analysis.significance import a12, cell_stream, compare_samples, holm


def cli(*args, extra_path=None):
    """The command in this process, or as a new interpreter when it must import plug-in modules."""
    if extra_path is None:
        return cli_here(*args)
    path = os.pathsep.join(p for p in (str(ROOT), extra_path, os.environ.get("PYTHONPATH")) if p)
    return subprocess.run([sys.executable, "-m", "allocbench", *map(str, args)], capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=path), timeout=600)


def test_a12_on_hand_computed_cases():
    assert a12(np.array([1, 2]), np.array([3, 4])) == 1.0          # always smaller
    assert a12(np.array([3, 4]), np.array([1, 2])) == 0.0
    assert a12(np.array([1, 2]), np.array([1, 2])) == 0.5          # 1 tie-pair each way: (0 + 1 + 0.5*2) / 4
    assert a12(np.array([1, 3]), np.array([2])) == 0.5
    assert a12(np.array([1.0, np.inf]), np.array([np.inf])) == 0.75  # a failed run (inf) ties a failed run


def test_holm_matches_the_step_down_by_hand():
    p = np.array([0.01, 0.04, 0.03, np.nan, 0.005])
    # sorted 0.005, 0.01, 0.03, 0.04 -> 4x, 3x, 2x, 1x = 0.02, 0.03, 0.06, 0.04 -> running max 0.02, 0.03, 0.06, 0.06
    np.testing.assert_allclose(holm(p), [0.03, 0.06, 0.06, np.nan, 0.02])
    assert (holm(np.array([0.9, 0.8])) == 1.0).all()


def test_the_tests_agree_with_scipy():
    rng = np.random.default_rng(0)
    gaps, reference = rng.exponential(1, 25), rng.exponential(2, 30)
    wins, reference_wins = gaps < 0.3, reference < 0.3
    mwu, fisher = compare_samples(gaps, wins, reference, reference_wins)
    expected = mannwhitneyu(gaps, reference, alternative="two-sided")
    assert mwu["p"] == pytest.approx(expected.pvalue) and mwu["statistic"] == pytest.approx(expected.statistic)
    assert mwu["effect"] == pytest.approx(a12(gaps, reference))
    table = [[int(wins.sum()), 25 - int(wins.sum())], [int(reference_wins.sum()), 30 - int(reference_wins.sum())]]
    assert fisher["p"] == pytest.approx(fisher_exact(table)[1])


def test_tests_csv_can_be_recomputed_from_results_csv(tmp_path):
    inst = tmp_path / "inst"
    inst.mkdir()
    for k in range(2):
        (inst / f"i{k}.json").write_text(json.dumps(simple_doc(name=f"i{k}", uavs=[[0, 0], [0, 10], [0, 20]],
                                                               tasks=[[100, k], [100, 10], [100, 20 + k]])))
    proc = cli("run", "--instances", inst, "--out", tmp_path / "o", "--solvers", "lsa", "paper-de", "random-search",
               "--runs", "6", "--budget", "200", "--models", "euclidean", "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    tests = pd.read_csv(tmp_path / "o" / "tests.csv")
    assert list(tests.columns[:9]) == ["instance", "model", "solver", "reference", "test", "statistic", "p",
                                       "p_holm", "effect"]
    assert set(tests["test"]) == {"mann-whitney-u", "fisher-exact"} and (tests["reference"] == "paper-de").all()
    results = pd.read_csv(tmp_path / "o" / "results.csv")
    for _, row in tests.iterrows():
        cell = results[(results["instance"] == row["instance"]) & (results["model"] == row["model"])]
        mine, base = cell[cell["solver"] == row["solver"]], cell[cell["solver"] == "paper-de"]
        rng = cell_stream(row["instance"], row["model"], row["solver"], "paper-de")
        again = {t["test"]: t for t in compare_samples(mine["gap"].to_numpy(float), mine["success"].to_numpy(bool),
                                                        base["gap"].to_numpy(float), base["success"].to_numpy(bool),
                                                        rng=rng)}
        assert again[row["test"]]["p"] == pytest.approx(row["p"])
    np.testing.assert_allclose(holm(tests["p"].to_numpy(float)), tests["p_holm"].to_numpy(float))
    assert "## Statistical comparisons against paper-de" in (tmp_path / "o" / "report.md").read_text()


SOLVER = """
    import numpy as np
    def solver(problem, rng):
        budget = {budget}
        for _ in range(budget):
            problem.evaluate(rng.permutation(problem.n_tasks)[: problem.n_uavs])
"""


def test_compare_finds_a_worse_solver_and_lists_unmatched_cells(tmp_path):
    inst = tmp_path / "inst"
    inst.mkdir()
    rng = np.random.default_rng(1)
    for k in range(3):
        (inst / f"m{k}.json").write_text(json.dumps({"name": f"m{k}", "costs": rng.uniform(0, 100, (8, 8)).tolist()}))
    args = ["--instances", inst, "--solvers", "lsa", "mine:solver", "--runs", "10", "--no-plots", "--quiet"]
    (tmp_path / "mine.py").write_text(textwrap.dedent(SOLVER.format(budget=1000)))
    assert cli("run", *args, "--out", tmp_path / "a", extra_path=str(tmp_path)).returncode == 0
    (tmp_path / "mine.py").write_text(textwrap.dedent(SOLVER.format(budget=3)))  # a regression: far fewer samples
    (inst / "extra.json").write_text(json.dumps({"name": "extra", "costs": [[1, 2], [2, 1]]}))
    assert cli("run", *args, "--out", tmp_path / "b", extra_path=str(tmp_path)).returncode == 0
    proc = cli_here("compare", tmp_path / "a", tmp_path / "b", "--out", tmp_path / "c", "--fail-on-worse")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "mine:solver: worse" in proc.stdout and "lsa: no change: the same mean gap in all" in proc.stdout
    assert "2 cells only in OUT_B" in proc.stdout
    text = (tmp_path / "c" / "compare.md").read_text()
    assert "- **mine:solver**: worse" in text and "extra / matrix / lsa" in text
    cells = pd.read_csv(tmp_path / "c" / "compare.csv")
    assert (cells.loc[cells["solver"] == "mine:solver", "change"] == "worse").any()
    assert cli_here("compare", tmp_path / "a", tmp_path / "b", "--out", tmp_path / "c").returncode == 0  # no gate


@pytest.fixture(scope="module")
def sweeps_to_compare(tmp_path_factory):
    """Two finished sweeps with no cell in common, and an empty folder (made once for the cases below)."""
    root = tmp_path_factory.mktemp("sweeps")
    for name, solver in (("a", "lsa"), ("other", "ortools-lsa")):
        inst = root / f"inst-{name}"
        inst.mkdir()
        (inst / "m.json").write_text(json.dumps({"name": "m", "costs": [[1, 2], [2, 1]]}))
        assert cli("run", "--instances", inst, "--out", root / name, "--solvers", solver, "--no-plots",
                   "--quiet").returncode == 0
    (root / "empty").mkdir()
    return root


@pytest.mark.parametrize("make, message", [
    (lambda t: (t / "nowhere", t / "a"), "no such folder"),
    (lambda t: (t / "a", t / "empty"), "holds no results.csv"),
    (lambda t: (t / "a", t / "other"), "no instance x model x solver cell in common"),
])
def test_compare_bad_input_is_one_line_exit_2(sweeps_to_compare, tmp_path, make, message):
    first, second = make(sweeps_to_compare)
    proc = cli_here("compare", first, second, "--out", tmp_path / "c")
    assert proc.returncode == 2 and message in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr


# -- export ---------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    inst = root / "inst"
    inst.mkdir()
    rng = np.random.default_rng(2)
    for k in range(2):
        (inst / f"m{k}.json").write_text(json.dumps({"name": f"m{k}", "costs": rng.uniform(0, 50, (7, 6)).tolist()}))
    proc = cli("run", "--instances", inst, "--out", root / "o", "--solvers", "lsa", "paper-de", "greedy", "--runs", "4",
               "--budget", "600", "--no-plots", "--quiet")
    assert proc.returncode == 0, proc.stderr
    return root / "o"


def test_export_ioh_round_trips_through_iohinspector(sweep, tmp_path):
    import warnings

    iohinspector = pytest.importorskip(
        "iohinspector", reason="iohinspector is the optional `ioh` extra (pip install -e '.[ioh]'), left out of the "
                               "test extra to keep its install short; .ci/run installs it, so CI runs this test")
    proc = cli_here("export", sweep, "--format", "ioh", "--to", tmp_path / "ioh")
    assert proc.returncode == 0, proc.stderr
    manager = iohinspector.DataManager()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a file iohinspector cannot read would only warn: make it fail
        manager.add_folder(str(tmp_path / "ioh"))
    overview = manager.overview.to_pandas()
    results = pd.read_csv(sweep / "results.csv")
    heuristic = results[results["kind"] == "heuristic"]
    gaps = heuristic["gap"].where(heuristic["gap"] > 1e-9, 0.0)  # raw_y: the relative gap to the optimum
    assert len(overview) == len(heuristic) == 2 * (4 + 1)  # paper-de x 4 runs + greedy x 1, on 2 instances
    assert sorted(overview["best_y"].round(9)) == sorted(gaps.round(9))
    assert set(overview["algorithm_name"]) == {"paper-de", "greedy"} and set(overview["dimension"]) == {7}
    assert sorted(set(overview["optimum"].round(9))) == sorted(set(heuristic["optimum"].round(9)))
    assert set(overview["raw_y_is"]) == {0}
    traces = manager.load(monotonic=True, include_meta_data=True)
    frame = traces.to_pandas()
    final = frame.sort_values("evaluations").groupby("data_id")["raw_y"].last()
    assert sorted(final.round(9)) == sorted(gaps.round(9))
    last_cost = frame.sort_values("evaluations").groupby("data_id")["cost"].last()
    assert sorted(last_cost.round(9)) == sorted(heuristic["cost"].round(9))
    assert (frame.groupby("data_id")["evaluations"].min() == 1).all()
    # iohinspector's own README recipe works on the export: load with meta data, then the ECDF
    import matplotlib
    matplotlib.use("Agg")
    _, ecdf = iohinspector.plot_ecdf(traces)
    assert set(ecdf["algorithm_name"]) == {"paper-de", "greedy"} and ecdf["eaf"].between(0, 1).all()


def test_export_csv_is_the_long_trace_table(sweep, tmp_path):
    assert cli_here("export", sweep, "--format", "csv", "--to", tmp_path / "csv").returncode == 0
    traces = pd.read_csv(tmp_path / "csv" / "traces.csv")
    assert list(traces.columns) == ["instance", "model", "solver", "run", "evaluations", "best_cost", "best_gap",
                                    "seconds"]
    results = pd.read_csv(sweep / "results.csv")
    for (name, solver, run), trace in traces.groupby(["instance", "solver", "run"]):
        row = results[(results["instance"] == name) & (results["solver"] == solver) & (results["repetition"] == run)]
        assert trace["best_cost"].iloc[-1] == pytest.approx(row["cost"].item())
        assert trace["evaluations"].is_monotonic_increasing and trace["best_cost"].is_monotonic_decreasing
        assert (trace["best_gap"] >= -1e-12).all()


@pytest.mark.parametrize("args, message", [
    (["NOWHERE", "--format", "ioh"], "no such folder"),
    (["EMPTY", "--format", "ioh"], "not an allocbench run output"),
    (["SWEEP", "--format", "iho"], "invalid choice: 'iho' (choose from 'ioh', 'csv') - did you mean 'ioh'?"),
])
def test_export_bad_input_is_one_line_exit_2(sweep, tmp_path, args, message):
    (tmp_path / "empty").mkdir()
    args = [str(tmp_path / "nowhere") if a == "NOWHERE" else str(tmp_path / "empty") if a == "EMPTY"
            else str(sweep) if a == "SWEEP" else a for a in args]
    proc = cli_here("export", *args, "--to", tmp_path / "x")
    assert proc.returncode == 2 and message in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr


def test_a_single_run_never_gives_a_significant_rank_sum():
    """One run against 30 tied ones: the normal approximation said p = 1.2e-7; no split of 31 runs
    gives less than 1/31, so the test is exact and Holm over two tests can never reject."""
    tied = np.zeros(30)
    for single in (np.array([0.1]), np.array([-0.1]), np.array([0.0])):
        mwu = compare_samples(single, single < 0, tied, tied < 0)[0]
        assert mwu["test"] == "mann-whitney-u" and mwu["method"] == "exact"
        assert mwu["p"] >= 1 / 31 - 1e-12
        assert holm(np.array([mwu["p"], 0.5]))[0] > 0.05
    spread = np.random.default_rng(4).random(30)
    mwu = compare_samples(np.array([2.0]), np.zeros(1, bool), spread, spread < 0)[0]
    assert mwu["p"] == pytest.approx(2 / 31)  # the worst of all 31: as extreme as it gets, two splits in 31


def test_a_deterministic_single_run_gets_the_exact_sign_test():
    from scipy.stats import binomtest
    sample = np.array([0.0] * 20 + [0.5] * 3 + [0.2] * 4)  # 20 below 0.2, 3 above, 4 tied (dropped)
    sign = compare_samples(sample, sample == 0, np.array([0.2]), np.zeros(1, bool), deterministic=(False, True))[0]
    assert sign["test"] == "sign" and sign["method"] == "exact"
    assert sign["p"] == pytest.approx(binomtest(20, 23, 0.5).pvalue) and sign["statistic"] == 20
    assert sign["effect"] == pytest.approx(a12(sample, np.array([0.2])))


def test_small_samples_get_a_permutation_p_close_to_the_exact_one():
    rng = np.random.default_rng(7)
    a, b = rng.random(10), rng.random(12) + 0.3
    mwu = compare_samples(a, a < 0.5, b, b < 0.5, rng=np.random.default_rng(0))[0]
    assert mwu["method"] == "permutation"
    exact = mannwhitneyu(a, b, method="exact").pvalue
    assert abs(mwu["p"] - exact) < 4 * np.sqrt(exact * (1 - exact) / 9999) + 1e-4
    small = compare_samples(a[:4], a[:4] < 0.5, b[:5], b[:5] < 0.5)[0]
    assert small["method"] == "exact"  # 126 splits, every one enumerated
    assert small["p"] == pytest.approx(mannwhitneyu(a[:4], b[:5], method="exact").pvalue)
